"""How the train moves along the track in a simulated run: at a constant speed or a constant acceleration.

A run is keyed by the speed at which its leading axle reaches the bridge's
first support (km/h: its file name, its seeds) and runs at a constant
acceleration a (m/s², negative when braking, 0 at constant speed).  At t = 0
the leading axle is ``lead_in_m`` before the bridge, at the speed v0 with
v0² = v_entry² − 2·a·lead_in_m; afterwards

    s(t) = v0·t + a·t²/2     (distance run, m),      v(t) = v0 + a·t     (m/s),

and the distance s is run at t = 2·s / (v0 + √(v0² + 2·a·s)), which is s/v0
at a = 0 and stays accurate for small |a|.  At a = 0 every expression here is
the constant-speed one, to the last bit.  The train must neither stop nor
reverse within a record: :func:`check_moving` refuses a run whose speed would
reach 0 before its record ends.
"""

from __future__ import annotations

import numpy as np

from ishm.errors import ParameterError

__all__ = ["start_speed_m_s", "time_at_distance_s", "distance_m", "speed_m_s", "check_moving"]


def start_speed_m_s(entry_speed_m_s, acceleration_m_s2, lead_in_m: float) -> np.ndarray:
    """Speed at t = 0, m/s, of runs that reach the bridge ``lead_in_m`` (m) later at ``entry_speed_m_s`` (m/s).

    ParameterError for an accelerating run that would have been at rest within the lead-in.
    """
    ve = np.asarray(entry_speed_m_s, dtype=float)
    a = np.broadcast_to(np.asarray(acceleration_m_s2, dtype=float), ve.shape)
    square = ve * ve - 2.0 * a * lead_in_m
    bad = np.flatnonzero(np.atleast_1d(square <= 0.0))
    if bad.size:
        i = int(bad[0])
        v, acc = float(np.atleast_1d(ve)[i]), float(np.atleast_1d(a)[i])
        raise ParameterError(
            f"a run reaching the bridge at {3.6 * v:g} km/h after accelerating at {acc:g} m/s² would have been at "
            f"rest {v * v / (2 * acc):.4g} m before the bridge, within the lead-in of {lead_in_m:g} m; give a higher "
            "speed, a smaller acceleration or a shorter lead_in_m")
    return np.where(a == 0.0, ve, np.sqrt(np.maximum(square, 0.0)))


def time_at_distance_s(start_speed, acceleration_m_s2, distance) -> np.ndarray:
    """Time, s, at which runs starting at ``start_speed`` (m/s) have run ``distance`` (m); nan if they stop before."""
    v0 = np.asarray(start_speed, dtype=float)
    a = np.asarray(acceleration_m_s2, dtype=float)
    d = np.asarray(distance, dtype=float)
    square = v0 * v0 + 2.0 * a * d
    with np.errstate(invalid="ignore", divide="ignore"):
        accelerated = 2.0 * d / (v0 + np.sqrt(square))
        return np.where(a == 0.0, d / v0, np.where(square > 0.0, accelerated, np.nan))


def distance_m(start_speed, acceleration_m_s2, t_s) -> np.ndarray:
    """Distance run by time ``t_s`` (s), m: v0·t + a·t²/2 (v0·t exactly at a = 0)."""
    v0, a, t = (np.asarray(x, dtype=float) for x in (start_speed, acceleration_m_s2, t_s))
    return np.where(a == 0.0, v0 * t, v0 * t + 0.5 * a * t * t)


def speed_m_s(start_speed, acceleration_m_s2, t_s) -> np.ndarray:
    """Speed at time ``t_s`` (s), m/s: v0 + a·t."""
    v0, a, t = (np.asarray(x, dtype=float) for x in (start_speed, acceleration_m_s2, t_s))
    return v0 + a * t


def check_moving(entry_speed_m_s, acceleration_m_s2, start_speed, distance_on_m, lead_out_s: float) -> np.ndarray:
    """Record lengths, s: until the leading axle has run ``distance_on_m`` (m) from t = 0, plus ``lead_out_s``.

    ParameterError, naming the run, if a braking train would stop before the
    end of its record: before its last axle leaves the bridge, or within the
    ``lead_out_s`` recorded afterwards.
    """
    ve = np.atleast_1d(np.asarray(entry_speed_m_s, dtype=float))
    a = np.broadcast_to(np.atleast_1d(np.asarray(acceleration_m_s2, dtype=float)), ve.shape)
    v0 = np.broadcast_to(np.atleast_1d(np.asarray(start_speed, dtype=float)), ve.shape)
    t_off = time_at_distance_s(v0, a, distance_on_m)
    for i in range(ve.size):
        if a[i] >= 0:
            continue
        where = None
        if not np.isfinite(t_off[i]):
            where = (f"before its last axle leaves the bridge (after running {v0[i] ** 2 / (-2 * a[i]):.4g} m of the "
                     f"{distance_on_m:.4g} m to there)", "a higher speed or a gentler braking")
        elif v0[i] + a[i] * (t_off[i] + lead_out_s) <= 0.0:
            where = (f"{(v0[i] + a[i] * t_off[i]) / -a[i]:.4g} s after its last axle leaves the bridge, within the "
                     f"lead_out_s={lead_out_s:g} s recorded", "a higher speed, a gentler braking or a shorter lead_out_s")
        if where is not None:
            raise ParameterError(
                f"the run at {3.6 * ve[i]:g} km/h braking at {a[i]:g} m/s² would stop {where[0]}; the train must not "
                f"stop within the record: give {where[1]}")
    return t_off + lead_out_s
