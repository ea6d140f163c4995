"""A speed column that varies, read as the crossing's speed profile.

The leading axle's position is the integral of the speed column (km/h read as
m/s, linear between rows: the trapezoid rule) over the export's row times
(the crossing's clock), counted from the entry time, so it is 0 m at the
entry.  The :class:`~ishm.crossing.SpeedProfile` holds it at knots at most
:data:`KNOT_INTERVAL_S` apart, one of them at the entry time; each knot's
speed is the slope of that position over one knot interval either side
(central difference, one-sided at the record's ends), so the knots' positions
and speeds agree.  The crossing's ``speed_kmh`` is then the representative
speed the cutter gives: the mean while the train is on the bridge.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ishm.crossing import SpeedProfile, TrainGeometry
from ishm.errors import CrossingFormatError, ParameterError
from ishm.io.exports.messages import ReadLog, one_line
from ishm.io.exports.runinfo import Speed
from ishm.io.exports.timebase import TimeBase

__all__ = ["KNOT_INTERVAL_S", "read_speed_profile"]

#: Largest interval between a speed profile's knots, s.
KNOT_INTERVAL_S = 0.1


def read_speed_profile(speed: Speed, timebase: TimeBase, entry_s: float, span_m: float | None,
                       train: TrainGeometry | None, src: str, log: ReadLog) -> tuple:
    """(speed_kmh, SpeedProfile or None) of the crossing.

    A speed read as constant (``speed.varies`` false) is returned as it is,
    without a profile.  A varying one gives a profile covering the crossing's
    record and, as ``speed_kmh``, the mean speed while the train is on the
    bridge: (span + the last axle's distance) over the time the leading axle
    takes from 0 m to there.  Without a span or a train that time is not
    known, and if the last axle is still on the bridge when the record ends it
    is not in the record: the column's mean, or the mean from the entry to
    the record's end, is used instead, and the history says so (and it is
    warned).

    Parameters
    ----------
    speed : Speed
        The speed as read by :func:`~ishm.io.exports.runinfo.read_speed`.
    timebase : TimeBase
        The export's time axis (row times in s on the crossing's clock).
    entry_s : float
        Time at which the leading axle reaches the bridge, s, same clock.
    span_m : float or None
        Bridge span, m.
    train : TrainGeometry or None
        The train's axles in arrival order.
    src : str
        The export, for messages.
    log : ReadLog
        Receives the history note.

    Raises
    ------
    CrossingFormatError
        If the entry time lies outside the record's times.
    """
    if not speed.varies:
        return speed.kmh, None
    times = timebase.times_s
    if not times[0] <= entry_s <= times[-1]:
        raise CrossingFormatError(
            f"{src}, column {speed.name!r}: the speed varies, but the entry time {entry_s:.6g} s lies outside the "
            f"record ({times[0]:.6g} to {times[-1]:.6g} s), so the distance travelled cannot be counted from the "
            "bridge; cut the export to include the entry, or give a constant speed_kmh"
        )
    profile = _profile(speed.values_kmh / 3.6, timebase, entry_s, src, speed.name, log)
    kmh, how, known = _representative_kmh(profile, entry_s, span_m, train, speed.kmh)
    v = speed.values_kmh
    low, high = float(np.min(v)), float(np.max(v))
    note = (f"speed varies {100 * (high - low) / speed.kmh:.3g} % over the record (from {low:.4g} to {high:.4g} km/h "
            f"in column {speed.name!r}): read as a speed profile (knots every {KNOT_INTERVAL_S:g} s, one at the entry "
            f"time); representative speed {kmh:.6g} km/h, {how}")
    if not known:                         # a warning: it names its file
        note = f"{Path(src).name}: {note}"
    (log.note if known else log.assume)(note)
    return kmh, profile


def _profile(speeds_m_s: np.ndarray, timebase: TimeBase, entry_s: float, src: str, name: str,
             log: ReadLog) -> SpeedProfile:
    """The leading axle's position (m from the bridge) and speed (m/s) at knots over the crossing's record."""
    times = timebase.times_s
    first, end = float(times[0]), max(float(times[-1]), timebase.last_sample_s)
    if end - times[-1] > 1e-6 / timebase.fs_hz:
        log.note(f"the uniform sampling's last sample is {end - times[-1]:.3g} s after the last row's time: the "
                 "speed profile reaches it at the last row's speed")
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (speeds_m_s[1:] + speeds_m_s[:-1]) * np.diff(times))])

    def position_m(t):
        return _travelled_m(t, times, cumulative, speeds_m_s) - _travelled_m(entry_s, times, cumulative, speeds_m_s)

    knots = _knot_times(first, end, entry_s)
    try:
        return SpeedProfile(knots, position_m(knots), _knot_speeds_m_s(position_m, knots, first, end))
    except ParameterError as exc:
        raise CrossingFormatError(one_line(f"{src}, column {name!r}: {exc}")) from None


def _travelled_m(t, times_s: np.ndarray, cumulative_m: np.ndarray, speeds_m_s: np.ndarray) -> np.ndarray:
    """Distance from the first row at ``t`` (s), m: the speed linear between rows, the last row's speed after them."""
    t = np.asarray(t, dtype=float)
    k = np.clip(np.searchsorted(times_s, t, side="right") - 1, 0, times_s.size - 2)
    tau = t - times_s[k]
    slope = (speeds_m_s[k + 1] - speeds_m_s[k]) / (times_s[k + 1] - times_s[k])
    inside = cumulative_m[k] + speeds_m_s[k] * tau + 0.5 * slope * tau ** 2
    after = cumulative_m[-1] + speeds_m_s[-1] * (t - times_s[-1])
    return np.where(t > times_s[-1], after, inside)


def _knot_times(first_s: float, end_s: float, entry_s: float) -> np.ndarray:
    """Knot times (s) from ``first_s`` to ``end_s`` included, :data:`KNOT_INTERVAL_S` apart through the entry.

    The entry is a knot; the intervals at the ends are shorter (a grid knot
    on an end, within float noise, is the end itself).
    """
    step = KNOT_INTERVAL_S
    k = np.arange(np.floor((first_s - entry_s) / step), np.ceil((end_s - entry_s) / step) + 1)
    grid = entry_s + step * k
    noise = 1e-9 * step
    inner = grid[(grid > first_s + noise) & (grid < end_s - noise)]
    return np.concatenate([[first_s], inner, [end_s]])


def _knot_speeds_m_s(position_m, knots_s: np.ndarray, first_s: float, end_s: float) -> np.ndarray:
    """Slope (m/s) of ``position_m`` over one interval h either side of each knot; one-sided near the ends.

    h is :data:`KNOT_INTERVAL_S`, or a quarter of the record if that is
    shorter; the differences are second order (exact for a speed linear in
    time).
    """
    h = min(KNOT_INTERVAL_S, 0.25 * (end_s - first_s))
    t = knots_s
    forward, backward = t - h < first_s, t + h > end_s
    central = ~(forward | backward)
    v = np.empty_like(t)
    tc, tf, tb = t[central], t[forward], t[backward]
    v[central] = (position_m(tc + h) - position_m(tc - h)) / (2 * h)
    v[forward] = (-3 * position_m(tf) + 4 * position_m(tf + h) - position_m(tf + 2 * h)) / (2 * h)
    v[backward] = (3 * position_m(tb) - 4 * position_m(tb - h) + position_m(tb - 2 * h)) / (2 * h)
    # a standstill's differences round to a few 1e-16 m/s either side of zero: that is zero
    v[(v < 0) & (v > -1e-12 * max(float(np.max(np.abs(v))), 1.0))] = 0.0
    return v


def _representative_kmh(profile: SpeedProfile, entry_s: float, span_m: float | None, train: TrainGeometry | None,
                        mean_kmh: float) -> tuple:
    """(speed km/h, what it is, whether it is the mean on the bridge) of a crossing with ``profile``."""
    if span_m is None or train is None:
        missing = " and ".join(n for n, v in (("span_m", span_m), ("a train", train)) if v is None)
        return mean_kmh, (f"the column's mean over the record: the map gives no {missing}, so the time on the "
                          "bridge is not known"), False
    off_m = span_m + train.length_m
    end_s, end_m = float(profile.times_s[-1]), float(profile.position_m[-1])
    if end_m >= off_m:
        return 3.6 * off_m / (float(profile.time_at_position_s(off_m)) - entry_s), \
            "the mean while the train is on the bridge", True
    if end_s > entry_s:
        return 3.6 * end_m / (end_s - entry_s), (
            f"the mean from the entry to the record's end: the record ends before the last axle leaves the bridge "
            f"(the leading axle at {end_m:.4g} m of the {off_m:.4g} m to there)"), False
    return mean_kmh, "the column's mean over the record: the record ends as the train reaches the bridge", False
