"""Welch estimators: power and cross spectral density and magnitude-squared coherence.

All three share one segmentation and one core, built on
:func:`ishm.spectral.fourier`, as :func:`scipy.signal.coherence` is built on
``welch`` and ``csd``.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.spectral._checks import (
    _as_signal,
    _check_detrend,
    _check_fs,
    _check_positive_int,
    _get_window,
    _one_sided_factor,
    _resolve_nfft,
)
from ishm.spectral._fourier import fourier

#: Default Welch segment length (samples), as in :func:`scipy.signal.welch`.
DEFAULT_NPERSEG = 256


def _resolve_segments(
    n: int,
    window: Any,
    nperseg: int | None,
    noverlap: int | None,
    nfft: int | None,
    stacklevel: int,
) -> tuple[np.ndarray, int, int, int]:
    """Validate Welch segmentation; return (window, nperseg, noverlap, nfft).

    An explicit ``nperseg`` (or window array) longer than the signal is
    shrunk to the signal length with a :class:`UserWarning`; the default
    ``nperseg`` is ``min(256, n)`` without warning.
    """
    window_is_array = not isinstance(window, (str, tuple))
    if nperseg is None:
        if window_is_array:
            nperseg_ = int(np.asarray(window).shape[0]) if np.ndim(window) == 1 else -1
            if nperseg_ < 1:
                raise ParameterError(
                    f"window array with shape {np.shape(window)} is not valid; must be 1-D and non-empty"
                )
        else:
            nperseg_ = min(DEFAULT_NPERSEG, n)
    else:
        nperseg_ = _check_positive_int(nperseg, "nperseg")
    if nperseg_ > n:
        if window_is_array:
            raise ParameterError(
                f"window array length {nperseg_} exceeds the signal length n={n}; "
                "must be <= n"
            )
        warnings.warn(
            f"nperseg={nperseg_} is greater than the signal length n={n}; using nperseg={n}",
            UserWarning,
            stacklevel=stacklevel,
        )
        nperseg_ = n
    if noverlap is None:
        noverlap_ = nperseg_ // 2
    else:
        if isinstance(noverlap, (bool, np.bool_)) or not isinstance(noverlap, (int, np.integer)):
            raise ParameterError(f"noverlap={plain(noverlap)} must be an integer in [0, nperseg={nperseg_})")
        noverlap_ = int(noverlap)
        if not 0 <= noverlap_ < nperseg_:
            raise ParameterError(f"noverlap={plain(noverlap)} must be an integer in [0, nperseg={nperseg_})")
    nfft_ = _resolve_nfft(nfft, nperseg_, "nperseg")
    w = _get_window(window, nperseg_)
    return w, nperseg_, noverlap_, nfft_


def _segment_spectra(
    xt: np.ndarray,
    fs: float,
    w: np.ndarray,
    nperseg: int,
    noverlap: int,
    nfft: int,
    detrend: str | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-segment one-sided DFTs via :func:`fourier`; shape (..., nseg, nbins)."""
    step = nperseg - noverlap
    segs = np.lib.stride_tricks.sliding_window_view(xt, nperseg, axis=-1)[..., ::step, :]
    f_hz, X = fourier(segs, fs, window=w, nfft=nfft, detrend=detrend, axis=-1)
    return f_hz, X


def _welch_cross(
    x: Any,
    y: Any | None,
    fs_hz: float,
    nperseg: int | None,
    noverlap: int | None,
    window: Any,
    nfft: int | None,
    detrend: str | None | bool,
    axis: int,
    stacklevel: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None, int]:
    """Shared Welch core.

    Returns ``(f_hz, Pxx, Pyy, Pxy, nseg)`` with the time axis last
    (``Pyy``/``Pxy`` are None when ``y`` is None).  Density scaling
    ``1 / (fs * sum(w**2))`` with one-sided folding, mean over segments.
    """
    fs = _check_fs(fs_hz)
    det = _check_detrend(detrend)
    xt = _as_signal(x, "x", axis)
    yt = None
    if y is not None:
        yt = _as_signal(y, "y", axis)
        if xt.shape[-1] != yt.shape[-1]:
            raise ParameterError(
                f"y has {yt.shape[-1]} samples along axis={axis} but x has {xt.shape[-1]}; "
                "must be equal"
            )
        try:
            xt, yt = np.broadcast_arrays(xt, yt)
        except ValueError:
            raise ParameterError(
                f"x shape {np.shape(x)} and y shape {np.shape(y)} must be broadcast-compatible"
            ) from None
    n = xt.shape[-1]
    w, nperseg_, noverlap_, nfft_ = _resolve_segments(
        n, window, nperseg, noverlap, nfft, stacklevel=stacklevel + 1
    )
    scale = _one_sided_factor(nfft_) / (fs * np.sum(w**2))
    f_hz, X = _segment_spectra(xt, fs, w, nperseg_, noverlap_, nfft_, det)
    nseg = X.shape[-2]
    Pxx = np.mean(np.abs(X) ** 2, axis=-2) * scale
    if yt is None:
        return f_hz, Pxx, None, None, nseg
    _, Y = _segment_spectra(yt, fs, w, nperseg_, noverlap_, nfft_, det)
    Pyy = np.mean(np.abs(Y) ** 2, axis=-2) * scale
    Pxy = np.mean(np.conj(X) * Y, axis=-2) * scale
    return f_hz, Pxx, Pyy, Pxy, nseg


def psd_welch(
    x: Any,
    fs_hz: float,
    *,
    nperseg: int | None = None,
    noverlap: int | None = None,
    window: Any = "hann",
    nfft: int | None = None,
    detrend: str | None | bool = "constant",
    axis: int = -1,
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Welch power spectral density in units**2 / Hz.

    Segments of ``nperseg`` samples overlapping by ``noverlap`` are
    detrended, windowed and transformed with :func:`fourier`; the squared
    magnitudes are scaled by ``1 / (fs_hz * sum(w**2))`` (density scaling),
    doubled except at DC/Nyquist and averaged (mean).  Trailing samples that
    do not fill a segment are dropped.  ``sum(Pxx) * df`` equals the
    window-weighted mean square of ``x``, so the PSD of a sine of amplitude
    ``A`` integrates to ``A**2 / 2`` and that of white noise to its
    variance.  Numerically identical to ``scipy.signal.welch`` with the same
    options (``average="mean"``).

    Parameters
    ----------
    x : array_like
        Real, finite signal; time along ``axis``.
    fs_hz : float
        Sampling rate in Hz (> 0).
    nperseg : int, optional
        Segment length.  Default ``min(256, n)`` (or the length of an array
        ``window``).  An explicit value larger than the signal length ``n``
        is shrunk to ``n`` with a ``UserWarning`` (never silently).
    noverlap : int, optional
        Overlap in samples, ``0 <= noverlap < nperseg``; default
        ``nperseg // 2``.
    window : str, tuple or array_like, default "hann"
        See :func:`fourier`; an array must have length ``nperseg``.
    nfft : int, optional
        DFT length per segment (>= ``nperseg``); default ``nperseg``.
    detrend : {"constant", "linear", None, False}, default "constant"
        Per-segment detrending.
    axis : int, default -1
        Time axis.

    Returns
    -------
    f_hz : ndarray
        Frequencies in Hz, spacing ``fs_hz / nfft``.
    Pxx : ndarray
        PSD in [x]**2 / Hz, frequency along ``axis``.
    """
    f_hz, Pxx, _, _, _ = _welch_cross(
        x, None, fs_hz, nperseg, noverlap, window, nfft, detrend, axis, stacklevel=3
    )
    return f_hz, np.moveaxis(Pxx, -1, axis)


def csd_welch(
    x: Any,
    y: Any,
    fs_hz: float,
    *,
    nperseg: int | None = None,
    noverlap: int | None = None,
    window: Any = "hann",
    nfft: int | None = None,
    detrend: str | None | bool = "constant",
    axis: int = -1,
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Welch cross spectral density ``Pxy = <conj(X) Y>`` in [x][y] / Hz.

    Same segmentation, windowing and scaling as :func:`psd_welch` (and the
    same sign convention as :func:`scipy.signal.csd`): for
    ``y = x`` delayed by ``tau`` the phase of ``Pxy`` is ``-2 pi f tau``.
    ``x`` and ``y`` must have the same number of samples along ``axis``;
    other axes broadcast.

    Returns
    -------
    f_hz : ndarray
        Frequencies in Hz.
    Pxy : ndarray of complex
        Cross spectral density, frequency along ``axis``.

    See Also
    --------
    psd_welch : parameter descriptions.
    """
    f_hz, _, _, Pxy, _ = _welch_cross(
        x, y, fs_hz, nperseg, noverlap, window, nfft, detrend, axis, stacklevel=3
    )
    return f_hz, np.moveaxis(Pxy, -1, axis)


def coherence(
    x: Any,
    y: Any,
    fs_hz: float,
    *,
    nperseg: int | None = None,
    noverlap: int | None = None,
    window: Any = "hann",
    nfft: int | None = None,
    detrend: str | None | bool = "constant",
    axis: int = -1,
) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude-squared coherence ``Cxy = |Pxy|**2 / (Pxx Pyy)``.

    All three spectra come from the same Welch segments (see
    :func:`psd_welch`), so ``0 <= Cxy <= 1`` up to rounding and
    ``coherence(x, x) == 1``.  For independent signals the estimate is
    biased upwards by roughly ``1 / K`` where ``K`` is the effective
    number of independent segments; with a single segment it is
    identically 1, so use many segments.  For ``y = h * x + noise`` the
    expectation is ``SNR / (1 + SNR)`` with
    ``SNR(f) = |H(f)|**2 Pxx(f) / Pnn(f)``.  Bins where ``Pxx`` or ``Pyy``
    is exactly zero are returned as 0 (no evidence of a linear relation).

    Returns
    -------
    f_hz : ndarray
        Frequencies in Hz.
    Cxy : ndarray
        Coherence in [0, 1], frequency along ``axis``.

    See Also
    --------
    psd_welch : parameter descriptions.
    """
    f_hz, Pxx, Pyy, Pxy, _ = _welch_cross(
        x, y, fs_hz, nperseg, noverlap, window, nfft, detrend, axis, stacklevel=3
    )
    den = Pxx * Pyy
    with np.errstate(divide="ignore", invalid="ignore"):
        Cxy = np.where(den > 0.0, np.abs(Pxy) ** 2 / np.where(den > 0.0, den, 1.0), 0.0)
    return f_hz, np.moveaxis(Cxy, -1, axis)
