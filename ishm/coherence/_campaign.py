"""Coherence of two signals averaged across the runs of a campaign."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ishm.coherence._excitation import axle_excitation
from ishm.coherence._pair import _window_slice
from ishm.coherence._significance import DEFAULT_ALPHA, _check_alpha, _effective, coherence_significance
from ishm.crossing import Crossing
from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.spectral._welch import _resolve_segments, _welch_cross
from ishm.windows import Window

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
            raise ParameterError(f"frequency_hz={plain(frequency_hz)} must lie in [0, {self.f_hz[-1]:g}] Hz")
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

    Examples
    --------
    Three runs where ``b`` is ``a`` with 10 % noise (coherence 1/(1 + 0.1²) ≈ 0.99):

    >>> import numpy as np
    >>> import ishm
    >>> rng = np.random.default_rng(1)
    >>> runs = []
    >>> for speed in (100.0, 120.0, 140.0):
    ...     x = rng.normal(size=2000)
    ...     runs.append(ishm.Crossing(np.column_stack([x, x + 0.1 * rng.normal(size=2000)]), 200.0,
    ...                               [ishm.Channel("a"), ishm.Channel("b")], speed_kmh=speed))
    >>> coh = ishm.campaign_coherence(runs, "a", "b", window="whole", nperseg=256)
    >>> round(float(coh.at(20.0)), 2), coh.n_runs
    (0.99, 3)
    """
    crossings = list(crossings)
    a, fs_hz = _check_campaign(crossings, channel_a, channel_b, excitation, window, min_runs, alpha, files)
    b = _window_bogie(crossings, channel_a, window, bogie)
    label_b = "excitation:modal-load:mode=1" if excitation else channel_b
    pairs, skipped = _window_pairs(crossings, channel_a, channel_b, excitation, window, b, files)
    nper = _campaign_nperseg(pairs, nperseg)
    used = _long_enough(pairs, nper, crossings, window, files, skipped)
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


def _check_campaign(crossings, channel_a, channel_b, excitation, window, min_runs, alpha, files):
    """Check the arguments of :func:`campaign_coherence`; return ``(alpha, fs_hz)``."""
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
    return a, fs.pop()


def _window_pairs(crossings, channel_a, channel_b, excitation, window, bogie, files):
    """The two signals of each run inside its window -> ``([(k, x, y)], skipped)``.

    A run whose window cannot be made, or (with the excitation) whose window
    has axles on the span in fewer than :data:`MIN_LOADED_SHARE` of its
    samples, is listed in ``skipped`` with the reason.
    """
    pairs, skipped = [], []
    for k, c in enumerate(crossings):
        try:
            w = _analysed_window(c, window, bogie)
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
    return pairs, skipped


def _campaign_nperseg(pairs, nperseg) -> int:
    """Segment length, samples: ``nperseg``, or a third of the shortest window (5 half-overlapping segments)."""
    n_min = min((x.size for _, x, _ in pairs), default=0)
    if nperseg is None:
        return 2 * (n_min // (SEGMENTS_IN_SHORTEST + 1))     # n = 3 nperseg holds 5 half-overlapping segments
    if isinstance(nperseg, (bool, np.bool_)) or not isinstance(nperseg, (int, np.integer)) or nperseg < 8:
        raise ParameterError(f"nperseg={plain(nperseg)} must be an integer >= 8 (samples)")
    return int(nperseg)


def _long_enough(pairs, nper: int, crossings, window, files, skipped: list) -> list:
    """The ``(x, y)`` of runs whose window holds two segments of ``nper``; the others are added to ``skipped``."""
    used = []
    for k, x, y in pairs:
        if nper < 8 or x.size < nper + nper // 2:
            skipped.append(f"{_run_name(crossings[k], k, files)}: its {window} window holds {x.size} samples, "
                           f"fewer than two segments of {max(nper, 8)}")
            continue
        used.append((x, y))
    return used

def _pooled(pairs, fs_hz: float, nperseg: int):
    """Segment-weighted mean of the runs' Welch spectra -> (f_hz, coherence, segments, n_eff, nfft)."""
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

