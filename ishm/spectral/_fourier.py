"""The one transform behind every estimator, and the amplitude spectrum built on it.

:func:`fourier` validates the input, removes a trend, applies a window and
evaluates a zero-padded one-sided DFT; :func:`amplitude_spectrum` scales it
to the amplitude of a sinusoid in the units of the signal.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.numerics import pow2_at_least
from ishm.spectral._checks import (
    _apply_detrend,
    _as_signal,
    _check_detrend,
    _check_fs,
    _get_window,
    _one_sided_factor,
    _resolve_nfft,
)


def fourier(
    x: Any,
    fs_hz: float,
    *,
    window: Any = "boxcar",
    nfft: int | None = None,
    detrend: str | None | bool = None,
    axis: int = -1,
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided, unnormalised DFT of the detrended, windowed signal.

    This is the single engine behind every estimator in this module:

    .. math:: X[k] = \\sum_{n=0}^{N-1} w[n]\\,\\tilde x[n]\\,e^{-2\\pi i k n / N_{fft}},
              \\qquad k = 0, \\dots, \\lfloor N_{fft}/2 \\rfloor

    where :math:`\\tilde x` is ``x`` after ``detrend`` and the signal is
    zero-padded from ``N`` to ``nfft`` samples.  No scaling is applied, so
    with the default ``window="boxcar"`` and ``detrend=None`` Parseval reads
    ``sum(x**2) == sum(c * |X|**2) / nfft`` with ``c = 2`` for all bins
    except DC and (even ``nfft``) Nyquist, where ``c = 1``.

    Parameters
    ----------
    x : array_like
        Real, finite signal; time runs along ``axis``.
    fs_hz : float
        Sampling rate in Hz (> 0).
    window : str, tuple or array_like, default "boxcar"
        Window specification for :func:`scipy.signal.get_window` (periodic)
        or a 1-D array with one weight per sample.
    nfft : int, optional
        DFT length (>= number of samples); defaults to the number of samples.
    detrend : {"constant", "linear", None, False}, default None
        Trend removed before windowing.
    axis : int, default -1
        Time axis of ``x``.

    Returns
    -------
    f_hz : ndarray, shape (nfft // 2 + 1,)
        Bin frequencies in Hz, spacing ``fs_hz / nfft``.
    X : ndarray of complex
        One-sided DFT, same shape as ``x`` with ``axis`` replaced by the
        frequency axis (at the same position).

    Raises
    ------
    ishm.errors.ParameterError
        (a ValueError) For ``fs_hz <= 0``, empty/non-finite/complex input, ``nfft`` smaller
        than the number of samples, unknown window or detrend option.
    """
    fs = _check_fs(fs_hz)
    xt = _as_signal(x, "x", axis)
    n = xt.shape[-1]
    nfft_ = _resolve_nfft(nfft, n, "the number of samples n")
    w = _get_window(window, n)
    xt = _apply_detrend(xt, _check_detrend(detrend))
    X = np.fft.rfft(xt * w, n=nfft_, axis=-1)
    f_hz = np.fft.rfftfreq(nfft_, d=1.0 / fs)
    return f_hz, np.moveaxis(X, -1, axis)


def amplitude_spectrum(
    x: Any,
    fs_hz: float,
    *,
    window: Any = "hann",
    nfft: int | None = None,
    pad_to_resolution_hz: float | None = None,
    detrend: str | None | bool = "constant",
    axis: int = -1,
) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum with coherent-gain correction.

    ``amplitude = c * |X| / sum(w)`` with ``X`` from :func:`fourier`,
    ``c = 2`` except at DC and (even ``nfft``) Nyquist where ``c = 1``.
    Dividing by the window sum (``N`` times the coherent gain) makes a
    sinusoid ``A sin(2 pi f0 t)`` whose frequency lies on a bin of the
    (padded) grid show a peak of exactly ``A`` whatever the window and
    whatever the zero padding.  Off-bin sinusoids suffer the window's
    scalloping loss (up to ~36 % boxcar, ~15 % hann, < 0.12 % flattop).
    Use ``window="flattop"`` for amplitudes; use ``"hann"`` with
    :func:`peak_frequency`'s interpolation (and/or zero padding) for
    frequencies -- flattop's flat top has a +0.03 % ripple whose maxima lie
    ~0.27 bin either side of the true frequency, so its argmax is a poor
    frequency estimate.

    Parameters
    ----------
    x : array_like
        Real, finite signal; time runs along ``axis``.
    fs_hz : float
        Sampling rate in Hz (> 0).
    window : str, tuple or array_like, default "hann"
        See :func:`fourier`.
    nfft : int, optional
        DFT length (>= number of samples ``n``).  Mutually exclusive with
        ``pad_to_resolution_hz``.  Defaults to ``n``.
    pad_to_resolution_hz : float, optional
        Target bin spacing in Hz.  ``nfft`` is set to the smallest power of
        two that is >= ``n`` and gives a bin spacing ``fs_hz / nfft`` of at
        most this value.  Zero padding interpolates the spectrum; it does not
        improve the true resolution ``~ fs_hz / n``.
    detrend : {"constant", "linear", None, False}, default "constant"
        Trend removed before windowing.
    axis : int, default -1
        Time axis of ``x``.

    Returns
    -------
    f_hz : ndarray
        Bin frequencies in Hz.
    amplitude : ndarray
        Amplitude in the units of ``x``, frequency along ``axis``.
    """
    fs = _check_fs(fs_hz)
    xt = _as_signal(x, "x", axis)
    n = xt.shape[-1]
    if pad_to_resolution_hz is not None:
        if nfft is not None:
            raise ParameterError(
                f"nfft={plain(nfft)} and pad_to_resolution_hz={plain(pad_to_resolution_hz)} "
                "are mutually exclusive; give at most one"
            )
        try:
            res = float(pad_to_resolution_hz)
        except (TypeError, ValueError):
            res = float("nan")
        if not math.isfinite(res) or res <= 0.0:
            raise ParameterError(
                f"pad_to_resolution_hz={plain(pad_to_resolution_hz)} must be a finite number > 0 (Hz)"
            )
        nfft = pow2_at_least(max(n, math.ceil(fs / res)))
    w = _get_window(window, n)
    f_hz, X = fourier(xt, fs, window=w, nfft=nfft, detrend=detrend, axis=-1)
    nfft_used = n if nfft is None else int(nfft)
    amp = np.abs(X) * _one_sided_factor(nfft_used) / abs(w.sum())
    return f_hz, np.moveaxis(amp, -1, axis)
