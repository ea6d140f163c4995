"""Interpolated spectral peak in a frequency band."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ishm.errors import ParameterError
from ishm.messages import plain


@dataclass(frozen=True)
class PeakEstimate:
    """Interpolated spectral peak.

    Attributes
    ----------
    frequency_hz : float
        Interpolated peak frequency in Hz.
    amplitude : float
        Interpolated peak value, in the units of the spectrum passed in.
    index : int
        Index of the highest bin in the band (in the full input array).
    bin_frequency_hz : float
        Frequency of that bin in Hz.
    interpolation : str
        Method actually applied: ``"gaussian"``, ``"parabolic"`` or
        ``"none"`` (bin at the array edge or not a local maximum).
    """

    frequency_hz: float
    amplitude: float
    index: int
    bin_frequency_hz: float
    interpolation: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "frequency_hz": self.frequency_hz,
            "amplitude": self.amplitude,
            "index": self.index,
            "bin_frequency_hz": self.bin_frequency_hz,
            "interpolation": self.interpolation,
        }


_INTERPOLATIONS = ("gaussian", "parabolic", "none")


def peak_frequency(
    f_hz: Any,
    spectrum: Any,
    fmin_hz: float | None = None,
    fmax_hz: float | None = None,
    *,
    interpolation: str = "gaussian",
) -> PeakEstimate:
    """Frequency and value of the highest spectral bin in a band, interpolated.

    The highest bin ``k`` with ``fmin_hz <= f_hz[k] <= fmax_hz`` is refined
    with a three-point fit through bins ``k-1, k, k+1`` (neighbours may lie
    just outside the band): a parabola through the values
    (``"parabolic"``) or through their logarithms (``"gaussian"``, exact for
    a Gaussian peak and accurate for Hann/flattop amplitude spectra).
    Interpolation is skipped (``interpolation="none"`` in the result) when
    ``k`` is the first/last array element or not a local maximum (the true
    maximum lies outside the band); ``"gaussian"`` falls back to
    ``"parabolic"`` if a neighbour is <= 0.  A uniform local bin spacing is
    assumed.

    Parameters
    ----------
    f_hz : array_like, shape (m,)
        Strictly increasing, finite frequencies in Hz.
    spectrum : array_like, shape (m,)
        Real, finite spectrum values (amplitude, PSD, coherence, ...).
    fmin_hz, fmax_hz : float, optional
        Inclusive band limits in Hz; default the whole array.
    interpolation : {"gaussian", "parabolic", "none"}, default "gaussian"
        Peak refinement.

    Returns
    -------
    PeakEstimate

    Raises
    ------
    ishm.errors.ParameterError
        (a ValueError) For mismatched/invalid arrays, ``fmin_hz > fmax_hz``, an empty band
        or an unknown interpolation.
    """
    f = np.asarray(f_hz, dtype=np.float64)
    y = np.asarray(spectrum)
    if np.iscomplexobj(y):
        raise ParameterError("spectrum is complex; must be real (pass np.abs(X) or a PSD)")
    y = y.astype(np.float64)
    if f.ndim != 1 or f.size == 0:
        raise ParameterError(f"f_hz has shape {f.shape}; must be a non-empty 1-D array")
    if y.shape != f.shape:
        raise ParameterError(f"spectrum has shape {y.shape}; must match f_hz shape {f.shape}")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(y))):
        raise ParameterError("f_hz and spectrum must contain only finite values (no NaN/inf)")
    if f.size > 1 and np.any(np.diff(f) <= 0.0):
        raise ParameterError("f_hz must be strictly increasing")
    if interpolation not in _INTERPOLATIONS:
        raise ParameterError(f"interpolation={interpolation!r} must be one of {_INTERPOLATIONS}")
    lo = -np.inf if fmin_hz is None else float(fmin_hz)
    hi = np.inf if fmax_hz is None else float(fmax_hz)
    if math.isnan(lo) or math.isnan(hi):
        raise ParameterError(f"fmin_hz={plain(fmin_hz)} and fmax_hz={plain(fmax_hz)} must not be NaN")
    if lo > hi:
        raise ParameterError(f"fmin_hz={plain(fmin_hz)} must be <= fmax_hz={plain(fmax_hz)}")
    in_band = np.flatnonzero((f >= lo) & (f <= hi))
    if in_band.size == 0:
        raise ParameterError(
            f"band [fmin_hz={plain(fmin_hz)}, fmax_hz={plain(fmax_hz)}] contains no bins of f_hz "
            f"(range {f[0]:g}..{f[-1]:g} Hz)"
        )
    k = int(in_band[np.argmax(y[in_band])])
    fk, yk = float(f[k]), float(y[k])
    method = interpolation
    if method != "none" and (k == 0 or k == f.size - 1 or y[k - 1] > yk or y[k + 1] > yk):
        method = "none"
    if method == "gaussian" and (y[k - 1] <= 0.0 or yk <= 0.0 or y[k + 1] <= 0.0):
        method = "parabolic"
    if method == "none":
        return PeakEstimate(fk, yk, k, fk, "none")
    a, b, c = y[k - 1], yk, y[k + 1]
    if method == "gaussian":
        a, b, c = np.log(a), np.log(b), np.log(c)
    den = a - 2.0 * b + c
    delta = 0.0 if den == 0.0 else float(0.5 * (a - c) / den)
    peak = float(b - 0.25 * (a - c) * delta)
    if method == "gaussian":
        peak = float(np.exp(peak))
    df = 0.5 * float(f[k + 1] - f[k - 1])
    return PeakEstimate(fk + delta * df, peak, k, fk, method)
