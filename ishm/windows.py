"""Time windows of a crossing: each bogie on the bridge, its approach, the free decay.

Reference: Reiterer et al. (2023) §3.1 — a bogie's window spans the time in
which both of its wheelsets *and the first wheelset of the following bogie*
enter and leave the bridge: from the bogie's first axle reaching the first
support to the next bogie's first axle passing the second support.  All
windows follow from the train's axle geometry and the leading axle's position
over time (:meth:`ishm.Crossing.time_at_position_s`): ``entry + distance /
speed`` at constant speed, the crossing's speed profile when its speed changes.
The approach and exit windows cover the same length of track as the on-bridge
window, so at a changing speed they differ from it in duration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ishm.crossing import Crossing
from ishm.errors import ParameterError

__all__ = ["Window", "bogie_window", "approach_window", "exit_window", "free_decay_window", "bogie_windows"]


@dataclass(frozen=True)
class Window:
    """A time interval of a crossing, s (start inclusive, end inclusive)."""

    kind: str               # "on-bridge", "approach", "exit" or "free-decay"
    start_s: float
    end_s: float
    bogie: int | None = None

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    def indices(self, crossing: Crossing) -> slice:
        """Samples whose times lie in [start_s, end_s]."""
        fs, t0 = crossing.fs_hz, crossing.t0_s
        i0 = max(0, math.ceil((self.start_s - t0) * fs - 1e-9))
        i1 = min(crossing.n_samples, math.floor((self.end_s - t0) * fs + 1e-9) + 1)
        return slice(i0, max(i0, i1))

    def covered_by(self, crossing: Crossing) -> bool:
        """True if the whole window lies inside the record."""
        t = crossing.times_s
        return bool(self.start_s >= t[0] - 1e-9 and self.end_s <= t[-1] + 1e-9)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "bogie": self.bogie, "start_s": self.start_s, "end_s": self.end_s}


def bogie_window(crossing: Crossing, bogie: int, *, include_next_axle: bool = True) -> Window:
    """The on-bridge window of ``bogie``.

    From the time its first axle reaches the bridge to the time the last axle
    that must be on it has left: the first axle of the next bogie in arrival
    order when ``include_next_axle`` (reference 004), else the bogie's own last
    axle.
    """
    geo = crossing.train
    if geo is None:
        raise ParameterError("bogie windows need the train's axle geometry (a train preset or train file)")
    axles = geo.axles_of_bogie(bogie)
    t_in = crossing.axle_entry_times_s()
    t_out = crossing.axle_exit_times_s()
    last = axles[-1]
    if include_next_axle:
        last = _next_bogie_axle(geo, bogie, last)
    return Window("on-bridge", float(t_in[axles[0]]), float(t_out[last]), bogie)


def _next_bogie_axle(geo, bogie: int, last: int) -> int:
    """The first axle of the bogie after ``bogie`` in arrival order, or ``last`` when there is none."""
    later = [j for j in range(last + 1, geo.n_axles) if geo.axle_bogies[j] not in (None, bogie)]
    return later[0] if later else last


def _window_track_m(crossing: Crossing, bogie: int, include_next_axle: bool) -> tuple:
    """Leading-axle positions (m) at the start and end of ``bogie``'s on-bridge window."""
    geo = crossing.train
    if geo is None:
        raise ParameterError("bogie windows need the train's axle geometry (a train preset or train file)")
    if crossing.span_m is None:
        raise ParameterError("bogie windows need the span: set span_m (m) for this crossing")
    axles = geo.axles_of_bogie(bogie)
    last = _next_bogie_axle(geo, bogie, axles[-1]) if include_next_axle else axles[-1]
    return float(geo.axle_distances_m[axles[0]]), float(geo.axle_distances_m[last]) + crossing.span_m


def approach_window(crossing: Crossing, bogie: int, *, include_next_axle: bool = True) -> Window:
    """The same bogie on the approach track: the on-bridge window's length of track, ending when it reaches the bridge.

    At constant speed it is as long in time as the on-bridge window.
    """
    x0, x1 = _window_track_m(crossing, bogie, include_next_axle)
    start, end = (float(t) for t in crossing.time_at_position_s([x0 - (x1 - x0), x0]))
    return Window("approach", start, end, bogie)


def exit_window(crossing: Crossing, bogie: int, *, include_next_axle: bool = True) -> Window:
    """The same bogie just after its on-bridge window, over the same length of track, back on plain track.

    Whatever the bogie does there — ringing at its own frequencies after the
    bridge, its response to the track — is not the bridge.
    """
    x0, x1 = _window_track_m(crossing, bogie, include_next_axle)
    start, end = (float(t) for t in crossing.time_at_position_s([x1, x1 + (x1 - x0)]))
    return Window("exit", start, end, bogie)


def free_decay_window(crossing: Crossing, duration_s: float | None = None) -> Window:
    """From the last axle leaving the bridge to the end of the record (or ``duration_s`` long)."""
    start = float(crossing.axle_exit_times_s()[-1])
    end = crossing.times_s[-1] if duration_s is None else start + duration_s
    if end <= start:
        raise ParameterError("the record ends before the last axle leaves the bridge: no free-decay window")
    return Window("free-decay", start, float(end))


def bogie_windows(crossing: Crossing, kind: str = "on-bridge", **kwargs) -> list:
    """Windows of every bogie, in arrival order."""
    make = {"on-bridge": bogie_window, "approach": approach_window}.get(kind)
    if make is None:
        raise ParameterError(f"kind={kind!r} must be 'on-bridge' or 'approach'")
    return [make(crossing, b, **kwargs) for b in crossing.train.bogies]


def window_samples(crossing: Crossing, window: Window, channel: str) -> np.ndarray:
    """Samples of ``channel`` inside ``window`` (raises if the window is not fully recorded)."""
    if not window.covered_by(crossing):
        raise ParameterError(
            f"the {window.kind} window of bogie {window.bogie} ({window.start_s:.3f}-{window.end_s:.3f} s) "
            f"is not inside the record ({crossing.times_s[0]:.3f}-{crossing.times_s[-1]:.3f} s)"
        )
    return crossing.samples(channel)[window.indices(crossing)]
