"""Continuous wavelet scalogram (PyWavelets), normalised to the amplitude of a sine."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.spectral._checks import _as_signal, _check_fs, _freeze


@dataclass(frozen=True, eq=False)
class Scalogram:
    """Amplitude-normalised continuous wavelet power.

    Attributes
    ----------
    time_s : ndarray, shape (n_time,)
        Sample times in s, ``arange(n) / fs_hz``.
    frequency_hz : ndarray, shape (n_freq,)
        Analysed frequencies in Hz (as requested).
    power : ndarray, shape (..., n_freq, n_time)
        ``|c|**2`` of the normalised coefficients; leading axes are the
        non-time axes of the input.  A sine of amplitude ``A`` at frequency
        ``f`` gives ``power ~ A**2`` in the row of ``f`` away from the edges.
    wavelet : str
        PyWavelets wavelet name.
    scales : ndarray, shape (n_freq,)
        PyWavelets scales used, one per frequency.
    """

    time_s: np.ndarray
    frequency_hz: np.ndarray
    power: np.ndarray
    wavelet: str
    scales: np.ndarray

    @property
    def amplitude(self) -> np.ndarray:
        """Normalised coefficient magnitude ``sqrt(power)`` in [x]."""
        return np.sqrt(self.power)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (arrays as nested lists)."""
        return {
            "time_s": self.time_s.tolist(),
            "frequency_hz": self.frequency_hz.tolist(),
            "power": self.power.tolist(),
            "wavelet": self.wavelet,
            "scales": self.scales.tolist(),
        }


def _wavelet_gain(wav, fc: float, precision: int = 12) -> float:
    """``|Psi_hat(2 pi fc)|``: magnitude of the mother wavelet's Fourier transform
    at its (PyWavelets) centre frequency, larger of the two sign conventions."""
    import scipy.integrate

    psi, u = wav.wavefun(level=precision)
    psi = np.asarray(psi)
    g = [abs(scipy.integrate.trapezoid(psi * np.exp(s * 2j * np.pi * fc * u), u)) for s in (1.0, -1.0)]
    return float(max(g))


def scalogram(
    x: Any,
    fs_hz: float,
    *,
    frequencies_hz: Any,
    wavelet: str = "cmor1.5-1.0",
    axis: int = -1,
) -> Scalogram:
    """Continuous wavelet scalogram at requested frequencies (PyWavelets).

    Scales are ``s = fc * fs_hz / f`` with ``fc = pywt.scale2frequency(wavelet, 1)``
    (the PyWavelets centre frequency), so ``pywt.cwt`` analyses exactly the
    requested frequencies.  The coefficients are then normalised by

    .. math:: c_{norm} = c \\,\\frac{2}{\\sqrt{s}\\,|\\hat\\psi(2\\pi f_c)|\\,
              \\mathrm{sinc}(f / f_s)}

    where :math:`\\sqrt{s}\\,|\\hat\\psi(2\\pi f_c)|` is the gain of a
    ``pywt.cwt`` scale for a complex exponential at its frequency (computed
    numerically from ``wavefun``), the factor 2 converts the positive-
    frequency half of a real sine back to its amplitude, and
    :math:`\\mathrm{sinc}(f/f_s)` (numpy's normalised sinc) undoes the
    one-sample box average of PyWavelets' integrate-then-differentiate
    implementation.  Hence a sine ``A sin(2 pi f t)`` gives ``|c_norm| ~ A``
    at frequency ``f`` away from the edges (within 0.5 % for ``cmor`` up
    to 0.3 fs, about 0.2 % up to 0.2 fs; see the tests).  Within about ``sqrt(B) * fc / f`` seconds of
    the ends (cone of influence; ``B`` the cmor bandwidth) the values are
    biased low by zero padding.  The signal mean is not removed.

    Only complex (analytic-type) wavelets are accepted (``cmor``, ``cgau``,
    ``fbsp``, ``shan``), because only their modulus is a smooth envelope;
    the normalisation is exact for ``cmor``/``fbsp`` and has a few-percent
    ripple for ``cgau``, whose negative-frequency response is not zero.

    Parameters
    ----------
    x : array_like
        Real, finite signal; time along ``axis``.
    fs_hz : float
        Sampling rate in Hz (> 0).
    frequencies_hz : array_like
        1-D frequencies in Hz, each in ``(0, fs_hz / 2]``.
    wavelet : str, default "cmor1.5-1.0"
        PyWavelets complex continuous wavelet name with parameters.
    axis : int, default -1
        Time axis.

    Returns
    -------
    Scalogram
        Frozen result; ``power`` has shape ``(..., n_freq, n_time)``.
    """
    fs = _check_fs(fs_hz)
    xt = _as_signal(x, "x", axis)
    try:
        if isinstance(frequencies_hz, (str, bytes)):
            raise TypeError
        freqs = np.asarray(frequencies_hz, dtype=np.float64)
    except (TypeError, ValueError):
        freqs = np.array([np.nan])
    if freqs.ndim == 0:
        freqs = freqs.reshape(1)
    nyq = fs / 2.0
    if (
        freqs.ndim != 1
        or freqs.size == 0
        or not np.all(np.isfinite(freqs))
        or np.any(freqs <= 0.0)
        or np.any(freqs > nyq)
    ):
        raise ParameterError(
            f"frequencies_hz={plain(frequencies_hz)} must be a non-empty 1-D array of "
            f"finite values in (0, fs_hz/2 = {nyq:g}] Hz"
        )
    if not isinstance(wavelet, str):
        raise ParameterError(f"wavelet={wavelet!r} must be a PyWavelets continuous wavelet name")
    import pywt

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", FutureWarning)
            wav = pywt.ContinuousWavelet(wavelet)
    except (ValueError, FutureWarning):
        raise ParameterError(
            f"wavelet={wavelet!r} is not valid; must be a parameterised complex continuous "
            "wavelet such as 'cmor1.5-1.0', 'cgau4', 'fbsp2-1.0-1.0' or 'shan1.5-1.0'"
        ) from None
    if not wav.complex_cwt:
        raise ParameterError(
            f"wavelet={wavelet!r} is real-valued; must be a complex continuous wavelet "
            "(cmor, cgau, fbsp, shan) so that |coef| is an amplitude envelope"
        )
    fc = float(pywt.scale2frequency(wav, 1.0))
    scales = fc * fs / freqs
    coef, _ = pywt.cwt(xt, scales, wav, sampling_period=1.0 / fs, method="fft", axis=-1)
    # pywt output: (n_freq, ..., n_time) -> (..., n_freq, n_time)
    coef = np.moveaxis(coef, 0, -2)
    gain = 0.5 * np.sqrt(scales) * _wavelet_gain(wav, fc) * np.sinc(freqs / fs)
    power = (np.abs(coef) / gain[:, None]) ** 2
    time_s = np.arange(xt.shape[-1]) / fs
    return Scalogram(
        time_s=_freeze(time_s),
        frequency_hz=_freeze(freqs),
        power=_freeze(power),
        wavelet=wavelet,
        scales=_freeze(scales),
    )
