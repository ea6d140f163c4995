"""Spectral analysis engine for drive-by bridge monitoring.

Every estimator in this module is built on one lower-level transform,
:func:`fourier`, which validates the input, removes a trend, applies a
window and evaluates a zero-padded one-sided DFT.  The public estimators
are thin, documented scalings of that transform:

========================  ==========================================  ==============
function                  quantity                                    units
========================  ==========================================  ==============
:func:`fourier`           raw one-sided DFT of the windowed signal    [x]
:func:`amplitude_spectrum` single-sided amplitude spectrum            [x]
:func:`psd_welch`         Welch power spectral density (one-sided)    [x]^2 / Hz
:func:`csd_welch`         Welch cross spectral density (one-sided)    [x][y] / Hz
:func:`coherence`         magnitude-squared coherence                 dimensionless
:func:`scalogram`         amplitude-normalised CWT power (PyWavelets) [x]^2
:func:`peak_frequency`    interpolated spectral peak in a band        Hz, [spectrum]
========================  ==========================================  ==============

Conventions (scipy.signal style)
--------------------------------
* Arrays in, ``fs_hz`` keyword for the sampling rate in Hz, ``axis=-1``
  selects the time axis; every other axis is treated as independent
  channels.
* Functions return ``(f_hz, values)`` tuples or small frozen result
  dataclasses whose arrays are read-only.
* Invalid arguments raise :class:`ishm.errors.ParameterError` (a
  :class:`ValueError` subclass) with a one-line message naming the
  parameter, its value and what is valid.
* Windows are anything :func:`scipy.signal.get_window` accepts
  (``"hann"``, ``"boxcar"``, ``"flattop"``, ``("tukey", 0.25)``, ...)
  evaluated DFT-even (periodic, ``fftbins=True``) as usual for spectral
  analysis, or an explicit 1-D array of the segment length.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.numerics import pow2_at_least

__all__ = [
    "PeakEstimate",
    "Scalogram",
    "amplitude_spectrum",
    "coherence",
    "csd_welch",
    "fourier",
    "peak_frequency",
    "psd_welch",
    "scalogram",
]

#: Default Welch segment length (samples), as in :func:`scipy.signal.welch`.
DEFAULT_NPERSEG = 256

_VALID_DETREND = "'constant', 'linear', None or False"
_WINDOW_HELP = (
    "a name or tuple accepted by scipy.signal.get_window "
    "(e.g. 'hann', 'boxcar', 'flattop', 'hamming', 'blackman', ('tukey', 0.25)) "
    "or a 1-D finite array of length {n}"
)


# ---------------------------------------------------------------------------
# Validation helpers
# ---------------------------------------------------------------------------
def _check_fs(fs_hz: Any) -> float:
    """Return ``fs_hz`` as a float after checking it is finite and > 0."""
    try:
        fs = float(fs_hz)
    except (TypeError, ValueError):
        raise ParameterError(f"fs_hz={plain(fs_hz)} must be a finite real number > 0") from None
    if not math.isfinite(fs) or fs <= 0.0:
        raise ParameterError(f"fs_hz={plain(fs_hz)} must be a finite real number > 0")
    return fs


def _as_signal(x: Any, name: str, axis: int) -> np.ndarray:
    """Return ``x`` as a float64 array with the time axis moved last.

    Raises ParameterError for non-numeric, complex, 0-d, empty or non-finite input.
    """
    arr = np.asarray(x)
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_
    ):
        raise ParameterError(f"{name} has dtype {arr.dtype!s}; must be a real numeric array")
    if np.iscomplexobj(arr):
        raise ParameterError(f"{name} has complex dtype {arr.dtype!s}; must be real-valued")
    if arr.ndim == 0:
        raise ParameterError(f"{name} is a scalar (shape ()); must have at least one axis")
    arr = np.moveaxis(arr.astype(np.float64, copy=False), axis, -1)
    if arr.shape[-1] == 0 or arr.size == 0:
        raise ParameterError(f"{name} with shape {np.shape(x)} is empty along axis={axis}; need >= 1 sample")
    if not np.all(np.isfinite(arr)):
        n_bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ParameterError(f"{name} contains {n_bad} NaN/inf value(s); all samples must be finite")
    return arr


def _check_positive_int(value: Any, name: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{name}={plain(value)} must be a positive integer")
    if value < 1:
        raise ParameterError(f"{name}={plain(value)} must be a positive integer")
    return int(value)


def _check_detrend(detrend: Any) -> str | None:
    if detrend is None or detrend is False:
        return None
    if isinstance(detrend, str) and detrend in ("constant", "linear"):
        return detrend
    raise ParameterError(f"detrend={detrend!r} must be one of {_VALID_DETREND}")


def _apply_detrend(x: np.ndarray, detrend: str | None) -> np.ndarray:
    """Detrend along the last axis (``x`` already validated)."""
    if detrend is None:
        return x
    if detrend == "constant":
        return x - x.mean(axis=-1, keepdims=True)
    import scipy.signal  # imported when used: scipy.signal costs most of a second to import

    return scipy.signal.detrend(x, axis=-1, type=detrend)


def _get_window(window: Any, n: int) -> np.ndarray:
    """Return a DFT-even window of length ``n`` as float64."""
    if isinstance(window, str) and window == "hann":    # the common case, without importing scipy.signal
        return np.ones(1) if n == 1 else 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)
    if isinstance(window, (str, tuple)):
        import scipy.signal

        try:
            w = scipy.signal.get_window(window, n, fftbins=True)
        except (ValueError, TypeError):
            raise ParameterError(
                f"window={window!r} is not valid; must be " + _WINDOW_HELP.format(n=n)
            ) from None
        return np.asarray(w, dtype=np.float64)
    w = np.asarray(window)
    if (
        w.dtype == object
        or not np.issubdtype(w.dtype, np.number)
        or np.iscomplexobj(w)
        or w.ndim != 1
        or w.shape[0] != n
        or not np.all(np.isfinite(w))
    ):
        raise ParameterError(
            f"window array with shape {w.shape} is not valid; must be " + _WINDOW_HELP.format(n=n)
        )
    w = w.astype(np.float64)
    if w.sum() == 0.0:
        raise ParameterError("window array sums to 0; must have a non-zero coherent gain")
    return w


def _one_sided_factor(nfft: int) -> np.ndarray:
    """Per-bin weight that folds negative frequencies onto the one-sided grid.

    Bins other than DC and (for even ``nfft``) Nyquist have a mirror image
    at negative frequency, so both their power (for PSDs) and their
    amplitude (for amplitude spectra) are doubled.
    """
    factor = np.full(nfft // 2 + 1, 2.0)
    factor[0] = 1.0
    if nfft % 2 == 0:
        factor[-1] = 1.0
    return factor


def _freeze(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


# ---------------------------------------------------------------------------
# Core transform
# ---------------------------------------------------------------------------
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
    if nfft is None:
        nfft_ = n
    else:
        nfft_ = _check_positive_int(nfft, "nfft")
        if nfft_ < n:
            raise ParameterError(f"nfft={plain(nfft)} must be >= the number of samples n={n}")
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


# ---------------------------------------------------------------------------
# Welch machinery
# ---------------------------------------------------------------------------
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
    if nfft is None:
        nfft_ = nperseg_
    else:
        nfft_ = _check_positive_int(nfft, "nfft")
        if nfft_ < nperseg_:
            raise ParameterError(f"nfft={plain(nfft)} must be >= nperseg={nperseg_}")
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


# ---------------------------------------------------------------------------
# Continuous wavelet transform
# ---------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------
# Peak picking
# ---------------------------------------------------------------------------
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
