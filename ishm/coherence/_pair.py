"""Magnitude-squared coherence of two signals of one crossing, with its chance level."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ishm.coherence._significance import (
    DEFAULT_ALPHA,
    _check_alpha,
    _effective,
    coherence_significance,
    default_nperseg,
)
from ishm.crossing import Crossing
from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.spectral import coherence as _welch_coherence
from ishm.spectral._welch import _resolve_segments
from ishm.windows import Window


@dataclass(frozen=True, eq=False)
class CoherenceResult:
    """Magnitude-squared coherence of two signals of one crossing.

    Attributes
    ----------
    f_hz : ndarray, shape (nfft // 2 + 1,)
        Frequencies, Hz (spacing ``fs_hz / nfft``).
    coherence : ndarray, shape (nfft // 2 + 1,)
        Magnitude-squared coherence, dimensionless, in [0, 1].
    channel_a, channel_b : str
        The two signals: channel names, or for the excitation a label such as
        ``"excitation:modal-load:mode=1"``.
    window : Window or None
        Time window analysed (``None``: the whole record).
    start_s, end_s : float
        Times of the first and last sample analysed, s.
    fs_hz : float
        Sampling rate, Hz.
    n_samples : int
        Samples analysed.
    nperseg, noverlap, nfft : int
        Welch segment length, overlap and DFT length, samples.
    n_segments : int
        Number of Welch segments ``K``.
    n_effective : float
        Effective number of independent segments ``n_eff`` (see
        :mod:`ishm.coherence`; ``== K`` without overlap).
    alpha : float
        Significance level.
    significance : float
        Threshold ``1 - alpha ** (1 / (n_eff - 1))``, dimensionless; bins above
        it indicate a linear relation at the ``1 - alpha`` level.
    taper : str
        Segment taper (``repr`` of the specification).
    excitation : dict or None
        For :func:`excitation_coherence`: ``{"kind", "mode", "at"}``.
    """

    f_hz: np.ndarray
    coherence: np.ndarray
    channel_a: str
    channel_b: str
    window: Window | None
    start_s: float
    end_s: float
    fs_hz: float
    n_samples: int
    nperseg: int
    noverlap: int
    nfft: int
    n_segments: int
    n_effective: float
    alpha: float
    significance: float
    taper: str
    excitation: dict | None = None

    @property
    def resolution_hz(self) -> float:
        """Frequency resolution of one segment, ``fs_hz / nperseg``, Hz."""
        return self.fs_hz / self.nperseg

    @property
    def significant(self) -> np.ndarray:
        """Boolean mask of the bins whose coherence exceeds :attr:`significance`."""
        return self.coherence > self.significance

    def at(self, frequency_hz: float) -> float:
        """Coherence at the bin nearest ``frequency_hz`` (Hz)."""
        f = float(frequency_hz)
        if not (math.isfinite(f) and self.f_hz[0] <= f <= self.f_hz[-1]):
            raise ParameterError(
                f"frequency_hz={plain(frequency_hz)} must lie in [0, {self.f_hz[-1]:g}] Hz"
            )
        return float(self.coherence[int(np.argmin(np.abs(self.f_hz - f)))])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (arrays as lists)."""
        return {
            "f_hz": self.f_hz.tolist(),
            "coherence": self.coherence.tolist(),
            "channel_a": self.channel_a,
            "channel_b": self.channel_b,
            "window": None if self.window is None else self.window.to_dict(),
            "start_s": self.start_s,
            "end_s": self.end_s,
            "fs_hz": self.fs_hz,
            "n_samples": self.n_samples,
            "nperseg": self.nperseg,
            "noverlap": self.noverlap,
            "nfft": self.nfft,
            "n_segments": self.n_segments,
            "n_effective": self.n_effective,
            "alpha": self.alpha,
            "significance": self.significance,
            "taper": self.taper,
            "excitation": None if self.excitation is None else dict(self.excitation),
        }


def _window_slice(crossing: Crossing, window: Window | None) -> slice:
    if window is None:
        return slice(0, crossing.n_samples)
    if not isinstance(window, Window):
        raise ParameterError(
            f"window={window!r} must be an ishm.windows.Window (e.g. from bogie_window) or None"
        )
    t = crossing.times_s
    if not window.end_s > window.start_s:
        raise ParameterError(
            f"window {window.start_s:.3f}-{window.end_s:.3f} s is empty: end_s must be after start_s"
        )
    if not window.covered_by(crossing):
        raise ParameterError(
            f"the {window.kind} window ({window.start_s:.3f}-{window.end_s:.3f} s) is not inside "
            f"the record ({t[0]:.3f}-{t[-1]:.3f} s)"
        )
    return window.indices(crossing)


def _coherence(crossing: Crossing, x: np.ndarray, y: np.ndarray, sl: slice, *, name_a: str, name_b: str,
               window: Window | None, nperseg, noverlap, nfft, taper, detrend, alpha,
               excitation: dict | None = None) -> CoherenceResult:
    a = _check_alpha(alpha)
    xs, ys = x[sl], y[sl]
    n = int(xs.shape[0])
    where = "the record" if window is None else f"the {window.kind} window"
    if nperseg is None:
        nperseg_ = int(np.shape(taper)[0]) if np.ndim(taper) == 1 and not isinstance(taper, (str, tuple)) \
            else default_nperseg(n)
    else:
        if isinstance(nperseg, (bool, np.bool_)) or not isinstance(nperseg, (int, np.integer)) or nperseg < 2:
            raise ParameterError(f"nperseg={plain(nperseg)} must be an integer >= 2 (samples)")
        nperseg_ = int(nperseg)
        if nperseg_ > n:
            raise ParameterError(
                f"nperseg={nperseg_} is larger than {where} ({n} samples); choose nperseg <= {n // 2} "
                "so that there are several segments"
            )
    w, nperseg_, noverlap_, nfft_ = _resolve_segments(n, taper, nperseg_, noverlap, nfft, stacklevel=3)
    step = nperseg_ - noverlap_
    n_seg = (n - nperseg_) // step + 1
    if n_seg < 2:
        raise ParameterError(
            f"nperseg={nperseg_}, noverlap={noverlap_} give a single segment in {where} ({n} samples); "
            "coherence of one segment is identically 1: use a smaller nperseg "
            "(the default gives 7 segments)"
        )
    f_hz, c = _welch_coherence(xs, ys, crossing.fs_hz, nperseg=nperseg_, noverlap=noverlap_, window=w,
                               nfft=nfft_, detrend=detrend)
    n_eff = _effective(n_seg, w, step)
    t = crossing.times_s[sl]
    f_hz = np.array(f_hz)
    c = np.clip(np.array(c), 0.0, 1.0)
    f_hz.setflags(write=False)
    c.setflags(write=False)
    return CoherenceResult(
        f_hz=f_hz,
        coherence=c,
        channel_a=name_a,
        channel_b=name_b,
        window=window,
        start_s=float(t[0]),
        end_s=float(t[-1]),
        fs_hz=crossing.fs_hz,
        n_samples=n,
        nperseg=nperseg_,
        noverlap=noverlap_,
        nfft=nfft_,
        n_segments=int(n_seg),
        n_effective=n_eff,
        alpha=a,
        significance=coherence_significance(n_eff, a),
        taper=taper if isinstance(taper, str) else repr(taper) if isinstance(taper, tuple) else "array",
        excitation=excitation,
    )


def channel_coherence(
    crossing: Crossing,
    a: str,
    b: str,
    *,
    window: Window | None = None,
    nperseg: int | None = None,
    noverlap: int | None = None,
    nfft: int | None = None,
    taper: Any = "hann",
    detrend: str | None | bool = "constant",
    alpha: float = DEFAULT_ALPHA,
) -> CoherenceResult:
    """Magnitude-squared coherence between two channels of one crossing.

    Parameters
    ----------
    crossing : Crossing
        The crossing.
    a, b : str
        Channel names (e.g. ``"b2_front"`` and ``"b2_rear"``, or a bogie
        channel and ``"bridge_mid"``).
    window : Window, optional
        Analyse only the samples in this time window (e.g.
        :func:`ishm.windows.bogie_window`); it must lie inside the record.
        Default: the whole record.
    nperseg : int, optional
        Welch segment length, samples; default ``2 * (n // 8)`` of the ``n``
        samples analysed (7 half-overlapping segments, see
        :func:`default_nperseg`).
        Must leave at least 2 segments.
    noverlap : int, optional
        Segment overlap, samples; default ``nperseg // 2``.
    nfft : int, optional
        DFT length per segment (>= ``nperseg``, zero padding); default
        ``nperseg``.
    taper : str, tuple or array_like, default "hann"
        Segment taper (the ``window`` of :func:`ishm.spectral.coherence`).
    detrend : {"constant", "linear", None, False}, default "constant"
        Per-segment detrending.
    alpha : float, default 0.05
        Significance level of the reported threshold.

    Returns
    -------
    CoherenceResult
        Coherence (dimensionless) on ``f_hz`` (Hz) with segmentation and the
        threshold ``1 - alpha ** (1 / (n_eff - 1))``.

    Raises
    ------
    ishm.errors.ParameterError
        Unknown channel, window not inside the record, ``nperseg`` larger than
        the samples analysed or leaving a single segment, invalid
        ``noverlap``/``nfft``/``taper``/``alpha``.

    Examples
    --------
    A channel and a scaled copy of it are fully coherent:

    >>> import numpy as np
    >>> import ishm
    >>> x = np.random.default_rng(0).normal(size=2000)
    >>> c = ishm.Crossing(np.column_stack([x, 2 * x]), 200.0, [ishm.Channel("a"), ishm.Channel("b")])
    >>> r = ishm.channel_coherence(c, "a", "b", nperseg=256)
    >>> bool(np.allclose(r.coherence, 1.0))
    True
    """
    x = crossing.samples(a)
    y = crossing.samples(b)
    sl = _window_slice(crossing, window)
    return _coherence(crossing, x, y, sl, name_a=a, name_b=b, window=window, nperseg=nperseg,
                      noverlap=noverlap, nfft=nfft, taper=taper, detrend=detrend, alpha=alpha)

