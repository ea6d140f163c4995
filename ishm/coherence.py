"""Magnitude-squared coherence of crossing channels and of the axle excitation.

Reference: Reiterer et al. (2023) §3.2 — "a magnitude-squared coherence
analysis of the output signal (the structural acceleration) and the input
signal (the external excitation by the train's axle loads) can help to
identify the natural frequency".  This module provides

* :func:`channel_coherence` — coherence between two channels of one crossing
  (e.g. ``b2_front`` and ``b2_rear`` on one bogie frame, or a bogie channel and
  ``bridge_mid``), optionally restricted to a :class:`ishm.windows.Window`;
* :func:`axle_excitation` — the input signal implied by the axle pattern, the
  speed and the entry time (no measurement needed);
* :func:`excitation_coherence` — coherence between a response channel and that
  input signal;
* :func:`excitation_frequencies` — the frequencies ``i v / s`` at which a
  regular axle-group spacing ``s`` excites the bridge (the inverse of
  :func:`ishm.speeds.resonance_speeds`).

All spectra come from the one Welch engine, :func:`ishm.spectral.coherence`.

Coherence estimate and its significance
---------------------------------------
``C(f) = |Pab|^2 / (Paa Pbb)`` from ``K`` Welch segments of ``nperseg``
samples overlapping by ``noverlap``.  For two signals without any linear
relation and ``n_d`` *independent* segments the estimate exceeds

.. math:: C_\\alpha = 1 - \\alpha^{1 / (n_d - 1)}

with probability ``alpha`` (the distribution of the estimate under zero true
coherence is ``P(C <= c) = 1 - (1 - c)^(n_d - 1)``; Carter, Knapp & Nuttall
1973).  Overlapping segments are *not* independent, so ``n_d`` is the
effective number of segments of Welch (1967) / Percival & Walden (1993,
Eq. 292b)::

    n_eff = K / (1 + 2 * sum_{m=1}^{K-1} (1 - m/K) * rho(m)**2),
    rho(m) = sum_n w[n] w[n + m*step] / sum_n w[n]**2,   step = nperseg - noverlap

(``n_eff = K`` without overlap; Hann with 50 % overlap: ``rho(1) = 1/6``,
``n_eff ~ 0.95 K``).  The threshold is reported for that ``n_eff``; bins above
it are evidence of a linear relation at the ``1 - alpha`` level (point-wise —
among many bins about a fraction ``alpha`` exceed it by chance).

Default segment length
----------------------
A bogie's on-bridge window is short (1.1-1.3 s on the 33 m reference
bridge at 160 km/h, i.e. 1300 samples at 1 kHz), so a fixed Welch default
such as 256 samples is wrong in both directions for short and long records.
The default here is ``nperseg = 2 * (n // 8)`` (even, about ``n / 4``) with
50 % overlap, i.e. exactly :data:`DEFAULT_SEGMENTS` = 7 half-overlapping Hann
segments in any record of ``n >= 64`` samples (``n_eff = 6.68``,
``C_0.05 = 0.41``): 324 samples (0.324 s, 3.1 Hz resolution) for the 1.3 s
window at 1 kHz, 2.0 s segments (0.49 Hz) for an 8.2 s crossing.  Coherence
needs several segments, so resolution is the price; ``nfft > nperseg``
zero-pads each segment to interpolate the spectrum on a finer grid (it does
not sharpen the resolution ``fs / nperseg``).

Units: coherence is dimensionless in [0, 1]; frequencies in Hz; times in s.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ishm.crossing import Crossing
from ishm.errors import ParameterError
from ishm.spectral._welch import _resolve_segments
from ishm.spectral import coherence as _welch_coherence
from ishm.speeds import KMH_PER_M_S, _orders, _positive
from ishm.windows import Window

__all__ = [
    "DEFAULT_ALPHA",
    "DEFAULT_SEGMENTS",
    "EXCITATION_KINDS",
    "CAMPAIGN_WINDOWS",
    "CampaignCoherence",
    "CoherenceEvidence",
    "CoherenceResult",
    "axle_excitation",
    "campaign_coherence",
    "channel_coherence",
    "coherence_evidence",
    "coherence_significance",
    "default_nperseg",
    "effective_segments",
    "excitation_coherence",
    "excitation_frequencies",
]

#: Default significance level alpha (a 95 % threshold).
DEFAULT_ALPHA = 0.05
#: Number of half-overlapping segments the default ``nperseg = 2 * (n // 8)`` gives.
DEFAULT_SEGMENTS = 7
#: Kinds of axle excitation (see :func:`axle_excitation`).
EXCITATION_KINDS = ("modal-load", "impulses")
_AT_NAMES = ("entry", "midspan", "exit")


# ---------------------------------------------------------------------------
# result
# ---------------------------------------------------------------------------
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
        Effective number of independent segments ``n_eff`` (see the module
        docstring; ``== K`` without overlap).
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
                f"frequency_hz={frequency_hz!r} must lie in [0, {self.f_hz[-1]:g}] Hz"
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


# ---------------------------------------------------------------------------
# significance
# ---------------------------------------------------------------------------
def _check_alpha(alpha: Any) -> float:
    try:
        a = float(alpha)
    except (TypeError, ValueError):
        a = math.nan
    if isinstance(alpha, (bool, np.bool_)) or not (0.0 < a < 1.0):
        raise ParameterError(f"alpha={alpha!r} must be a significance level in (0, 1), e.g. 0.05")
    return a


def coherence_significance(n_effective: float, alpha: float = DEFAULT_ALPHA) -> float:
    """Coherence exceeded with probability ``alpha`` by unrelated signals.

    ``C_alpha = 1 - alpha ** (1 / (n_d - 1))`` for ``n_d`` independent Welch
    segments (Carter, Knapp & Nuttall 1973).  Pass the *effective* number of
    segments (:func:`effective_segments`) when segments overlap.

    Parameters
    ----------
    n_effective : float
        Number of independent segments ``n_d`` (may be fractional).
    alpha : float, default 0.05
        Significance level in (0, 1).

    Returns
    -------
    float
        Threshold, dimensionless; 1.0 when ``n_effective <= 1`` (a single
        segment has coherence identically 1).
    """
    a = _check_alpha(alpha)
    n = float(n_effective)
    if not math.isfinite(n) or n <= 0:
        raise ParameterError(f"n_effective={n_effective!r} must be a finite number of segments > 0")
    if n <= 1.0:
        return 1.0
    return float(1.0 - a ** (1.0 / (n - 1.0)))


def _effective(n_segments: int, w: np.ndarray, step: int) -> float:
    K = int(n_segments)
    if K <= 1:
        return float(K)
    w = np.asarray(w, dtype=float)
    norm = float(np.sum(w * w))
    total = 0.0
    for m in range(1, K):
        lag = m * step
        if lag >= w.size:
            break
        rho = float(np.sum(w[: w.size - lag] * w[lag:])) / norm
        total += (1.0 - m / K) * rho * rho
    return float(K / (1.0 + 2.0 * total))


def effective_segments(n_segments: int, nperseg: int, noverlap: int | None = None,
                       taper: Any = "hann") -> float:
    """Effective number of independent Welch segments (Percival & Walden 1993, Eq. 292b).

    ``n_eff = K / (1 + 2 sum_{m=1}^{K-1} (1 - m/K) rho(m)^2)`` with
    ``rho(m)`` the normalised overlap correlation of the taper shifted by
    ``m (nperseg - noverlap)`` samples.

    Parameters
    ----------
    n_segments : int
        Number of segments ``K`` (>= 1).
    nperseg : int
        Segment length, samples.
    noverlap : int, optional
        Overlap, samples; default ``nperseg // 2``.
    taper : str, tuple or array_like, default "hann"
        Segment taper as for :func:`ishm.spectral.psd_welch`.

    Returns
    -------
    float
        ``n_eff`` (``== K`` without overlap).
    """
    if isinstance(n_segments, (bool, np.bool_)) or not isinstance(n_segments, (int, np.integer)) \
            or n_segments < 1:
        raise ParameterError(f"n_segments={n_segments!r} must be a positive integer")
    if isinstance(nperseg, (bool, np.bool_)) or not isinstance(nperseg, (int, np.integer)) or nperseg < 1:
        raise ParameterError(f"nperseg={nperseg!r} must be a positive integer")
    w, nperseg_, noverlap_, _ = _resolve_segments(int(nperseg), taper, int(nperseg), noverlap, None,
                                                  stacklevel=2)
    return _effective(int(n_segments), w, nperseg_ - noverlap_)


def default_nperseg(n_samples: int) -> int:
    """Default Welch segment length, samples: ``2 * (n_samples // 8)`` (even, about ``n / 4``).

    With the default 50 % overlap (``noverlap = nperseg // 2``) this gives
    exactly :data:`DEFAULT_SEGMENTS` (7) segments in any record of
    ``n_samples >= 64`` (e.g. 324 samples for a 1.3 s window at 1 kHz), and
    7 to 10 segments for shorter ones (16 <= n < 64).
    """
    n = int(n_samples)
    if n < 16:
        raise ParameterError(
            f"the record or window has {n} samples; coherence needs at least 16 (several segments)"
        )
    return 2 * (n // 8)


# ---------------------------------------------------------------------------
# core
# ---------------------------------------------------------------------------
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
            raise ParameterError(f"nperseg={nperseg!r} must be an integer >= 2 (samples)")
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
    """
    x = crossing.samples(a)
    y = crossing.samples(b)
    sl = _window_slice(crossing, window)
    return _coherence(crossing, x, y, sl, name_a=a, name_b=b, window=window, nperseg=nperseg,
                      noverlap=noverlap, nfft=nfft, taper=taper, detrend=detrend, alpha=alpha)


# ---------------------------------------------------------------------------
# excitation
# ---------------------------------------------------------------------------
def _check_mode(mode: Any) -> int:
    if isinstance(mode, (bool, np.bool_)) or not isinstance(mode, (int, np.integer)) or mode < 1:
        raise ParameterError(f"mode={mode!r} must be a bending mode number 1, 2, 3, ...")
    return int(mode)


def _check_kind(kind: Any) -> str:
    if kind not in EXCITATION_KINDS:
        raise ParameterError(f"kind={kind!r} must be one of {', '.join(map(repr, EXCITATION_KINDS))}")
    return kind


def _need_span(crossing: Crossing, what: str) -> float:
    if crossing.span_m is None:
        raise ParameterError(f"{what} needs the span: set span_m (m) for this crossing")
    return crossing.span_m


def _position(crossing: Crossing, at: Any) -> float:
    """Position x (m) on the bridge at which impulses are placed."""
    if at is None or at == "entry":
        return 0.0
    if isinstance(at, str):
        if at not in _AT_NAMES:
            raise ParameterError(
                f"at={at!r} must be 'entry', 'midspan', 'exit' or a position in m on the span"
            )
        L = _need_span(crossing, f"impulses at {at!r}")
        return 0.5 * L if at == "midspan" else L
    try:
        x = float(at)
    except (TypeError, ValueError):
        x = math.nan
    if isinstance(at, (bool, np.bool_)) or not math.isfinite(x):
        raise ParameterError(f"at={at!r} must be 'entry', 'midspan', 'exit' or a position in m on the span")
    L = _need_span(crossing, "impulses at a position")
    if not 0.0 <= x <= L:
        raise ParameterError(f"at={at!r} m must lie on the span, 0 <= x <= span_m = {L:g} m")
    return x


def axle_excitation(crossing: Crossing, *, kind: str = "modal-load", mode: int = 1,
                    at: str | float | None = None) -> np.ndarray:
    """The excitation implied by the axle pattern, sampled at the crossing's times.

    Axle ``j`` reaches the bridge's first support at ``t_j`` (from
    :meth:`Crossing.axle_entry_times_s`: entry time, speed, train geometry)
    and is at ``x_j(t) = v (t - t_j)`` (m) while on the span ``0 <= x_j <= L``.

    ``kind="modal-load"``
        The generalised force of bending mode ``i = mode`` produced by unit
        axle loads,

        .. math:: f_i(t) = \\sum_j \\varphi_i(x_j(t)), \\qquad
                  \\varphi_i(x) = \\sin(i \\pi x / L) \\text{ for } 0 \\le x \\le L,
                  \\; 0 \\text{ otherwise}.

        Dimensionless (N of generalised force per N of axle load).  For
        constant axle loads ``P`` the modal equation of the bridge is
        ``M q_i'' + C q_i' + K q_i = P f_i(t)``, so bridge responses are linear
        filters of ``f_i`` (exactly, for moving forces) — the input of the
        output/input coherence of Reiterer et al. (2023) §3.2.  Its spectrum
        has lines at the passing frequencies ``k v / s`` of a regular axle
        group spacing ``s``, weighted by the spectrum of one axle's half-sine
        pulse of duration ``L / v``.
    ``kind="impulses"``
        A train of unit pulses: 1 at the sample nearest the instant each axle
        passes the point ``at`` of the bridge (``"entry"``, the default:
        ``x = 0``; ``"midspan"``: ``L / 2``; ``"exit"``: ``L``; or a position
        in m), 0 elsewhere; axles falling on the same sample add, axles passing
        outside the record are dropped.  Dimensionless (axle count per sample).
        Its spectrum is the flat-topped comb of the axle pattern, without the
        span's pulse-shape weighting.

    Parameters
    ----------
    crossing : Crossing
        Needs ``speed_kmh``, ``entry_time_s`` and ``train``; ``span_m`` for
        ``"modal-load"`` and for impulses away from the entry.
    kind : {"modal-load", "impulses"}, default "modal-load"
        See above.
    mode : int, default 1
        Mode number ``i`` of the modal load (ignored for impulses).
    at : {"entry", "midspan", "exit"} or float, optional
        Where impulses are placed (only for ``kind="impulses"``).

    Returns
    -------
    ndarray, shape (n_samples,)
        Excitation at :attr:`Crossing.times_s`, dimensionless.

    Raises
    ------
    ishm.errors.ParameterError
        Missing speed, entry time, train or span; unknown ``kind``; bad
        ``mode`` or ``at``.
    """
    kind = _check_kind(kind)
    mode = _check_mode(mode)
    if kind == "modal-load" and at is not None:
        raise ParameterError("at= applies only to kind='impulses'; the modal load covers the whole span")
    t_in = crossing.axle_entry_times_s()
    v = crossing.speed_m_s
    t = crossing.times_s
    fs, t0, n = crossing.fs_hz, crossing.t0_s, crossing.n_samples
    out = np.zeros(n)
    if kind == "impulses":
        x_ref = _position(crossing, at)
        t_pass = t_in + x_ref / v
        idx = np.rint((t_pass - t0) * fs).astype(np.int64)
        idx = idx[(idx >= 0) & (idx < n)]
        np.add.at(out, idx, 1.0)
        return out
    L = _need_span(crossing, "the modal-load excitation")
    k = mode * np.pi / L
    for tj in t_in:
        i0 = max(0, math.floor((tj - t0) * fs) - 1)
        i1 = min(n, math.ceil((tj + L / v - t0) * fs) + 2)
        if i1 <= i0:
            continue
        x = v * (t[i0:i1] - tj)
        on = (x >= 0.0) & (x <= L)
        out[i0:i1] += np.where(on, np.sin(k * x), 0.0)
    return out


def excitation_coherence(
    crossing: Crossing,
    channel: str,
    *,
    kind: str = "modal-load",
    mode: int = 1,
    at: str | float | None = None,
    window: Window | None = None,
    nperseg: int | None = None,
    noverlap: int | None = None,
    nfft: int | None = None,
    taper: Any = "hann",
    detrend: str | None | bool = "constant",
    alpha: float = DEFAULT_ALPHA,
) -> CoherenceResult:
    """Coherence between a response channel and the axle excitation (output/input coherence).

    The input is :func:`axle_excitation` (``kind``, ``mode``, ``at``); the
    output a measured or simulated channel, e.g. ``bridge_mid`` or a bogie
    accelerometer.  High coherence at a frequency means the response there is
    a linear function of the axle excitation (Reiterer et al. 2023 §3.2).

    Parameters
    ----------
    crossing : Crossing
        Needs the run geometry (speed, entry time, train; span for the modal
        load).
    channel : str
        Response channel name.
    kind, mode, at
        See :func:`axle_excitation`.
    window, nperseg, noverlap, nfft, taper, detrend, alpha
        See :func:`channel_coherence`.

    Returns
    -------
    CoherenceResult
        ``channel_a`` is the channel, ``channel_b`` the excitation label
        (``"excitation:modal-load:mode=1"``, ``"excitation:impulses:at=entry"``);
        ``excitation`` records kind, mode and position.

    Raises
    ------
    ishm.errors.ParameterError
        As :func:`channel_coherence` and :func:`axle_excitation`, and when no
        axle excites the bridge inside the window.
    """
    x = crossing.samples(channel)
    e = axle_excitation(crossing, kind=kind, mode=mode, at=at)
    sl = _window_slice(crossing, window)
    if not np.any(e[sl] != 0.0):
        raise ParameterError(
            f"the {kind} excitation is zero throughout "
            + ("the record" if window is None else f"the {window.kind} window")
            + ": no axle is on the span (or passes the impulse point) there"
        )
    if kind == "impulses":
        where = "entry" if at is None else at
        label = f"excitation:impulses:at={where}"
        info = {"kind": kind, "mode": None, "at": where}
    else:
        label = f"excitation:modal-load:mode={mode}"
        info = {"kind": kind, "mode": int(mode), "at": None}
    return _coherence(crossing, x, e, sl, name_a=channel, name_b=label, window=window, nperseg=nperseg,
                      noverlap=noverlap, nfft=nfft, taper=taper, detrend=detrend, alpha=alpha,
                      excitation=info)


def excitation_frequencies(speed_kmh: float, spacing_m: float,
                           orders: int | Iterable[int] | None = None, *,
                           max_frequency_hz: float | None = None) -> np.ndarray:
    """Passing frequencies ``f_i = i v / s`` of regularly spaced axle groups, Hz.

    The frequencies at which axle groups (bogies, coaches) at spacing ``s``
    excite the bridge at speed ``v`` — the lines of the
    :func:`axle_excitation` spectrum.  Inverse of
    :func:`ishm.speeds.resonance_speeds`: ``f_i = n_1`` exactly at
    ``v = v_crit,i = s n_1 / i``.

    Parameters
    ----------
    speed_kmh : float
        Train speed, km/h (> 0).
    spacing_m : float
        Regular spacing ``s`` of the axle groups, m (> 0), e.g.
        ``crossing.train.bogie_spacing_m``.
    orders : int or iterable of int, optional
        Orders ``i >= 1``: an int ``n`` means ``1..n``; default ``1..10`` (as
        in :mod:`ishm.speeds`).
    max_frequency_hz : float, optional
        Keep only frequencies ``<= max_frequency_hz``.

    Returns
    -------
    ndarray
        Frequencies in Hz, by increasing order.
    """
    v = _positive(speed_kmh, "speed_kmh", "km/h") / KMH_PER_M_S
    s = _positive(spacing_m, "spacing_m", "m")
    fmax = math.inf if max_frequency_hz is None else _positive(max_frequency_hz, "max_frequency_hz", "Hz")
    f = np.array([i * v / s for i in _orders(orders)], dtype=float)
    return f[f <= fmax]


# ---------------------------------------------------------------------------
# a campaign: coherence averaged across runs
# ---------------------------------------------------------------------------
#: Windows of :func:`campaign_coherence`.
CAMPAIGN_WINDOWS = ("on-bridge", "approach", "whole")
#: Half-overlapping segments the default segment length fits into the shortest analysed window.
SEGMENTS_IN_SHORTEST = 5
#: Share of a window's samples in which axles must load the span for a run to count (excitation only).
MIN_LOADED_SHARE = 0.25
#: Zero padding of each segment for :func:`campaign_coherence` (interpolates, does not sharpen).
CAMPAIGN_PADDING = 4


@dataclass(frozen=True, eq=False)
class CampaignCoherence:
    """Magnitude-squared coherence of two signals averaged across the runs of a campaign.

    The auto- and cross-spectra of every Welch segment of every run are
    averaged together (runs weighted by their number of segments) before the
    ratio ``|Pab|^2 / (Paa Pbb)`` is taken, so the estimate rests on the
    segments of all runs and the chance level falls with their number.

    Attributes
    ----------
    f_hz : ndarray
        Frequencies, Hz (spacing ``fs_hz / nfft``).
    coherence : ndarray
        Coherence, dimensionless, in [0, 1].
    channel_a, channel_b : str
        The two signals (``channel_b`` is a label such as
        ``"excitation:modal-load:mode=1"`` for the axle excitation).
    window : str
        ``"on-bridge"``, ``"approach"`` or ``"whole"``.
    bogie : int or None
        Bogie whose passage defines the windows (``None`` for ``"whole"``).
    fs_hz : float
        Sampling rate of every run, Hz.
    nperseg, nfft : int
        Segment length and DFT length, samples (half-overlapping Hann segments).
    n_runs : int
        Runs averaged.
    n_segments : int
        Segments of all runs together.
    n_effective : float
        Effective number of independent segments (the runs' effective numbers
        summed: segments of different runs are independent).
    alpha : float
        Significance level.
    significance : float
        ``1 - alpha ** (1 / (n_effective - 1))``: the coherence unrelated
        signals exceed with probability ``alpha``.
    skipped : tuple of str
        Runs left out, each with the reason (window not recorded, no axle on
        the span in it, too short for a segment).
    """

    f_hz: np.ndarray
    coherence: np.ndarray
    channel_a: str
    channel_b: str
    window: str
    bogie: int | None
    fs_hz: float
    nperseg: int
    nfft: int
    n_runs: int
    n_segments: int
    n_effective: float
    alpha: float
    significance: float
    skipped: tuple = ()

    @property
    def resolution_hz(self) -> float:
        """Frequency resolution of one segment, ``fs_hz / nperseg``, Hz."""
        return self.fs_hz / self.nperseg

    @property
    def segment_s(self) -> float:
        """Segment duration, s."""
        return self.nperseg / self.fs_hz

    def at(self, frequency_hz: float) -> float:
        """Coherence at the bin nearest ``frequency_hz`` (Hz)."""
        f = float(frequency_hz)
        if not (math.isfinite(f) and self.f_hz[0] <= f <= self.f_hz[-1]):
            raise ParameterError(f"frequency_hz={frequency_hz!r} must lie in [0, {self.f_hz[-1]:g}] Hz")
        return float(self.coherence[int(np.argmin(np.abs(self.f_hz - f)))])

    def to_dict(self, *, spectrum: bool = True) -> dict[str, Any]:
        """JSON-ready dict; ``spectrum=False`` leaves out the arrays ``f_hz`` and ``coherence``."""
        d = {
            "channel_a": self.channel_a, "channel_b": self.channel_b, "window": self.window,
            "bogie": None if self.bogie is None else int(self.bogie), "fs_hz": float(self.fs_hz),
            "nperseg": int(self.nperseg), "nfft": int(self.nfft), "segment_s": float(self.segment_s),
            "resolution_hz": float(self.resolution_hz), "n_runs": int(self.n_runs),
            "n_segments": int(self.n_segments), "n_effective": float(self.n_effective),
            "alpha": float(self.alpha), "significance": float(self.significance),
            "skipped": list(self.skipped),
        }
        if spectrum:
            d["f_hz"] = [float(v) for v in self.f_hz]
            d["coherence"] = [float(v) for v in self.coherence]
        return d


def _run_name(crossing: Crossing, k: int, files) -> str:
    if files is not None:
        return str(files[k])
    src = (crossing.extra or {}).get("source_file")
    speed = "" if crossing.speed_kmh is None else f" at {crossing.speed_kmh:g} km/h"
    return f"run {k + 1}{speed}" if not src else f"{src}{speed}"


def _analysed_window(crossing: Crossing, window: str, bogie: int | None) -> Window | None:
    """The window to analyse (``None``: the whole record); raises ParameterError if it cannot be made."""
    if window == "whole":
        return None
    from ishm.windows import approach_window, bogie_window

    make = bogie_window if window == "on-bridge" else approach_window
    w = make(crossing, bogie)
    if not w.covered_by(crossing):
        raise ParameterError(f"its {window} window of b{bogie} ({w.start_s:.2f}-{w.end_s:.2f} s) is not inside "
                             f"the record ({crossing.times_s[0]:.2f}-{crossing.times_s[-1]:.2f} s)")
    return w


def _window_bogie(crossings, channel_a: str, window: str, bogie: int | None) -> int | None:
    if window == "whole":
        if bogie is not None:
            raise ParameterError(f"bogie={bogie!r} applies only to the on-bridge and approach windows")
        return None
    if bogie is not None:
        return int(bogie)
    ch = crossings[0].channel(channel_a)
    if ch.body != "bogie" or ch.index is None:
        raise ParameterError(f"the {window} window is a bogie's: channel {channel_a!r} is on a {ch.body}, so name "
                             "the bogie (bogie=, --bogie) or use the whole record")
    return int(ch.index)


def campaign_coherence(
    crossings,
    channel_a: str,
    channel_b: str | None = None,
    *,
    excitation: bool = False,
    window: str = "on-bridge",
    bogie: int | None = None,
    nperseg: int | None = None,
    alpha: float = DEFAULT_ALPHA,
    files=None,
    min_runs: int = 2,
) -> CampaignCoherence:
    """Coherence of two channels, or of a channel and the axle excitation, averaged across runs.

    Parameters
    ----------
    crossings : sequence of Crossing
        The runs; all at one sampling rate.
    channel_a : str
        Response channel, e.g. ``"b3_front"``.
    channel_b : str, optional
        Second channel; exactly one of ``channel_b`` and ``excitation``.
    excitation : bool, default False
        Use the axle excitation of bending mode 1 (:func:`axle_excitation`,
        ``kind="modal-load"``) as the second signal: the generalised force the
        axles put on the bridge, from the axle pattern, the speed and the
        entry time (Reiterer et al. 2023 §3.2: output/input coherence).
    window : {"on-bridge", "approach", "whole"}, default "on-bridge"
        Part of each record: the bogie on the bridge
        (:func:`ishm.windows.bogie_window`), the same bogie on the approach
        just before (:func:`ishm.windows.approach_window`), or the whole record.
    bogie : int, optional
        Bogie whose passage defines the windows; default the bogie
        ``channel_a`` sits on.
    nperseg : int, optional
        Segment length, samples (Hann, half-overlapping, padded to
        :data:`CAMPAIGN_PADDING` times its length); default: the length that
        fits :data:`SEGMENTS_IN_SHORTEST` (5) segments into the shortest
        analysed window, i.e. a third of it.
    alpha : float, default 0.05
        Significance level of the chance level ``significance``.
    files : sequence of str, optional
        Names of the runs for messages and ``skipped``.  With ``excitation``,
        a run whose window has axles on the span in fewer than
        :data:`MIN_LOADED_SHARE` (25 %) of its samples is left out (and listed
        in ``skipped``): its segments would hold no input.
    min_runs : int, default 2
        Fewest runs that must contribute.

    Returns
    -------
    CampaignCoherence

    Raises
    ------
    ishm.errors.ParameterError
        Unknown channel or window, both or neither of ``channel_b`` and
        ``excitation``, differing sampling rates, fewer than ``min_runs``
        usable runs (the message gives each left-out run's reason).
    """
    crossings = list(crossings)
    if (channel_b is None) == (not excitation):
        raise ParameterError("give a second channel (channel_b=, -b CHANNEL) or excitation=True (--excitation), "
                             "exactly one of them")
    if window not in CAMPAIGN_WINDOWS:
        raise ParameterError(f"window={window!r} must be one of {', '.join(CAMPAIGN_WINDOWS)}")
    if len(crossings) < min_runs:
        raise ParameterError(f"coherence is averaged across runs: give at least {min_runs} crossings "
                             f"(got {len(crossings)})")
    a = _check_alpha(alpha)
    for k, c in enumerate(crossings):
        for name in (channel_a,) if channel_b is None else (channel_a, channel_b):
            if name not in c.channel_names:
                raise ParameterError(f"{_run_name(c, k, files)} has no channel {name!r}; it has "
                                     f"{', '.join(c.channel_names)}")
    fs = {float(c.fs_hz) for c in crossings}
    if len(fs) > 1:
        raise ParameterError(f"the crossings are sampled at different rates ({', '.join(f'{f:g}' for f in sorted(fs))} "
                             "Hz); coherence across runs needs one rate: resample them first")
    fs_hz = fs.pop()
    b = _window_bogie(crossings, channel_a, window, bogie)
    label_b = "excitation:modal-load:mode=1" if excitation else channel_b
    pairs, skipped = [], []
    for k, c in enumerate(crossings):
        try:
            w = _analysed_window(c, window, b)
            sl = _window_slice(c, w)
            x = c.samples(channel_a)[sl]
            y = (axle_excitation(c) if excitation else c.samples(channel_b))[sl]
        except ParameterError as exc:
            skipped.append(f"{_run_name(c, k, files)}: {exc}")
            continue
        loaded = float(np.mean(y != 0.0)) if excitation else 1.0
        if loaded < MIN_LOADED_SHARE:
            skipped.append(f"{_run_name(c, k, files)}: " + (
                f"no axle is on the span in its {window} window" if loaded == 0.0 else
                f"axles are on the span in only {100 * loaded:.0f} % of its {window} window "
                f"(at least {100 * MIN_LOADED_SHARE:.0f} % needed)"))
            continue
        pairs.append((k, x, y))
    n_min = min((x.size for _, x, _ in pairs), default=0)
    if nperseg is None:
        nper = 2 * (n_min // (SEGMENTS_IN_SHORTEST + 1))     # n = 3 nperseg holds 5 half-overlapping segments
    else:
        if isinstance(nperseg, (bool, np.bool_)) or not isinstance(nperseg, (int, np.integer)) or nperseg < 8:
            raise ParameterError(f"nperseg={nperseg!r} must be an integer >= 8 (samples)")
        nper = int(nperseg)
    used = []
    for k, x, y in pairs:
        if nper < 8 or x.size < nper + nper // 2:
            skipped.append(f"{_run_name(crossings[k], k, files)}: its {window} window holds {x.size} samples, "
                           f"fewer than two segments of {max(nper, 8)}")
            continue
        used.append((x, y))
    if len(used) < min_runs:
        why = "; ".join(skipped[:3]) + (f"; and {len(skipped) - 3} more" if len(skipped) > 3 else "") \
            if skipped else "no run to average"
        raise ParameterError(f"coherence of {channel_a} and {label_b} ({window}) needs at least {min_runs} usable "
                             f"runs, got {len(used)}: {why}")
    f_hz, coh, n_seg, n_eff, nfft = _pooled(used, fs_hz, nper)
    return CampaignCoherence(f_hz=f_hz, coherence=coh, channel_a=channel_a, channel_b=label_b, window=window,
                             bogie=b, fs_hz=fs_hz, nperseg=nper, nfft=nfft, n_runs=len(used),
                             n_segments=n_seg, n_effective=n_eff, alpha=a,
                             significance=coherence_significance(n_eff, a), skipped=tuple(skipped))


def _pooled(pairs, fs_hz: float, nperseg: int):
    """Segment-weighted mean of the runs' Welch spectra -> (f_hz, coherence, segments, n_eff, nfft)."""
    from ishm.spectral._welch import _welch_cross

    nfft = CAMPAIGN_PADDING * nperseg
    w = _resolve_segments(nperseg, "hann", nperseg, None, None, stacklevel=2)[0]
    step = nperseg - nperseg // 2
    sxx = syy = sxy = 0.0
    total, n_eff = 0, 0.0
    for x, y in pairs:
        f_hz, pxx, pyy, pxy, k = _welch_cross(x, y, fs_hz, nperseg, None, "hann", nfft, "constant", -1,
                                              stacklevel=2)
        sxx, syy, sxy = sxx + k * pxx, syy + k * pyy, sxy + k * pxy
        total += int(k)
        n_eff += _effective(int(k), w, step)
    den = sxx * syy
    with np.errstate(divide="ignore", invalid="ignore"):
        coh = np.where(den > 0.0, np.abs(sxy) ** 2 / np.where(den > 0.0, den, 1.0), 0.0)
    f_hz, coh = np.array(f_hz), np.clip(coh, 0.0, 1.0)
    f_hz.setflags(write=False)
    coh.setflags(write=False)
    return f_hz, coh, total, float(n_eff), nfft


# ---------------------------------------------------------------------------
# evidence for an identified frequency
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CoherenceEvidence:
    """Output/input coherence at an identified frequency, on the bridge and, as the control, on the approach.

    Attributes
    ----------
    frequency_hz : float
        The frequency examined, Hz.
    channel : str
        The bogie channel (the output).
    on_bridge, approach : CampaignCoherence
        Coherence of ``channel`` with the axle excitation of mode 1 across
        the runs, with the bogie on the bridge and on the approach.
    """

    frequency_hz: float
    channel: str
    on_bridge: CampaignCoherence
    approach: CampaignCoherence

    @staticmethod
    def _part(c: CampaignCoherence, f_hz: float) -> dict[str, Any]:
        value = c.at(f_hz)
        return {"coherence": value, "significance": float(c.significance),
                "significant": bool(value > c.significance), "n_runs": int(c.n_runs),
                "n_segments": int(c.n_segments), "n_effective": float(c.n_effective)}

    @property
    def significant_on_bridge(self) -> bool:
        """Coherence at the frequency above the chance level with the bogie on the bridge."""
        return self.on_bridge.at(self.frequency_hz) > self.on_bridge.significance

    @property
    def significant_on_approach(self) -> bool:
        """The same on the approach, where the bogie cannot feel the bridge."""
        return self.approach.at(self.frequency_hz) > self.approach.significance

    @property
    def supports_bridge(self) -> bool:
        """Significant on the bridge and not on the approach."""
        return self.significant_on_bridge and not self.significant_on_approach

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (Python floats, ints and bools; no arrays)."""
        ob = self.on_bridge
        return {
            "frequency_hz": float(self.frequency_hz),
            "channel": self.channel,
            "reference": ob.channel_b,
            "bogie": None if ob.bogie is None else int(ob.bogie),
            "alpha": float(ob.alpha),
            "segment_s": float(ob.segment_s),
            "resolution_hz": float(ob.resolution_hz),
            "on_bridge": self._part(ob, self.frequency_hz),
            "approach": self._part(self.approach, self.frequency_hz),
            "supports_bridge": bool(self.supports_bridge),
            "skipped": list(ob.skipped) + [s for s in self.approach.skipped if s not in ob.skipped],
        }


def _evidence_channel(crossings) -> str:
    """The first bogie acceleration channel, common to all runs, of a bogie that neither leads nor trails."""
    first = crossings[0]
    for ch in first.channels:
        if ch.body != "bogie" or ch.quantity != "acceleration" or ch.index is None:
            continue
        if not all(ch.name in c.channel_names for c in crossings):
            continue
        inner = all(c.train is not None and ch.index in c.train.bogies[1:-1] for c in crossings)
        if inner:
            return ch.name
    raise ParameterError("coherence evidence needs a bogie acceleration channel, in every crossing, of a bogie that "
                         "neither leads nor trails the train (so that axles ahead load the bridge during its approach "
                         "and a following axle closes its on-bridge window); name one with channel=")


def coherence_evidence(crossings, frequency_hz: float, *, channel: str | None = None,
                       alpha: float = DEFAULT_ALPHA, nperseg: int | None = None,
                       files=None) -> CoherenceEvidence:
    """Is a bogie's response at ``frequency_hz`` linearly driven by the train's load on the bridge?

    The magnitude-squared coherence, averaged across the runs
    (:func:`campaign_coherence`), between a bogie accelerometer (the
    output) and the generalised force that the axles put on the bridge's
    first bending mode (the input, :func:`axle_excitation`: known from the
    axle pattern, the speed and the entry time, no measurement needed), as
    Reiterer et al. (2023) §3.2 suggest — once with the bogie on the bridge,
    once with the same bogie on the approach just before, as the control.

    Why this pairing: the bridge's response is a linear filter of that input,
    and a bogie on the span rides on it, so at the bridge frequency a bogie
    on the bridge is coherent with the input; on the approach the bogie
    rides on plain track while the axles ahead load the span, so the same
    input explains nothing of its motion there.  A bogie's front and rear
    sensors would not tell the two apart: the track drives both through one
    rigid frame, so they are coherent on the approach too.  Runs of the
    residual are not paired either: they run at different speeds on
    different time bases, with no common phase between runs.

    The chance level is ``1 - alpha ** (1 / (n_eff - 1))`` for the effective
    number of segments of all runs together: the coherence that an unrelated
    pairing exceeds with probability ``alpha``.  It treats segments of
    different runs as independent; the approach is the empirical check.
    Segments are short (a third of the shortest on-bridge window, e.g. 0.3 s
    and a resolution of 3.3 Hz on the 33 m bridge at 200 km/h), so the
    coherence "at" the frequency is that of a band a few Hz wide: it says
    that the bogie feels the load on the span there, not which frequency in
    the band is the bridge's.

    Parameters
    ----------
    crossings : sequence of Crossing
        The runs (at least 2), with train geometry, speed, entry time and span.
    frequency_hz : float
        The identified frequency, Hz (the loaded one is what the bogies see).
    channel : str, optional
        The bogie channel; default the first bogie acceleration channel of a
        bogie that neither leads nor trails the train (axles ahead of it load
        the span during its approach; a following axle closes its on-bridge
        window).
    alpha : float, default 0.05
        Significance level.
    nperseg : int, optional
        Segment length, samples; default a third of the shortest on-bridge
        window (5 half-overlapping segments in it), the same for both windows.
    files : sequence of str, optional
        Names of the runs for ``skipped``.

    Returns
    -------
    CoherenceEvidence

    Raises
    ------
    ishm.errors.ParameterError
        Bad frequency, no suitable channel, fewer than 2 usable runs.
    """
    f = float(frequency_hz) if isinstance(frequency_hz, (int, float, np.number)) \
        and not isinstance(frequency_hz, (bool, np.bool_)) else math.nan
    if not (math.isfinite(f) and f > 0):
        raise ParameterError(f"frequency_hz={frequency_hz!r} must be a positive frequency in Hz")
    crossings = list(crossings)
    name = channel if channel is not None else _evidence_channel(crossings)
    on = campaign_coherence(crossings, name, excitation=True, window="on-bridge", nperseg=nperseg, alpha=alpha,
                            files=files)
    app = campaign_coherence(crossings, name, excitation=True, window="approach", nperseg=on.nperseg, alpha=alpha,
                             files=files)
    for part in (on, app):
        if f > part.f_hz[-1]:
            raise ParameterError(f"frequency_hz={f:g} is above the Nyquist frequency {part.f_hz[-1]:g} Hz")
    return CoherenceEvidence(frequency_hz=f, channel=name, on_bridge=on, approach=app)
