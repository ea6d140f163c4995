"""The crossing: one train passage over a bridge, recorded or simulated.

A :class:`Crossing` holds uniformly sampled channels (samples in SI units),
their sampling rate and the run metadata that the analysis needs to cut each
bogie's passage out of the record: the train speed, the time at which the
leading axle reaches the bridge, the span and the train's axle geometry.
Simulated crossings (:mod:`sim`) and recorded ones (:mod:`ishm.io`) are the
same type, so one pipeline serves both.

Conventions
-----------
* time in s, speed in km/h (``speed_kmh``; ``speed_m_s`` is derived),
  lengths in m, accelerations in m/s², displacements in m, forces in N.
* Positions along the track are measured in the direction of travel from the
  bridge's first support (x = 0) to its second (x = span_m).
* ``entry_time_s`` is the time, on the crossing's own clock, at which the
  *leading axle* reaches x = 0.
* Train geometry lists each axle's distance behind the leading axle, in the
  order the axles reach the bridge, so that axle j reaches x = 0 when the
  leading axle is at x = ``axle_distances_m[j]``: at
  ``entry_time_s + axle_distances_m[j] / speed_m_s`` at constant speed.
* A crossing whose speed changes carries a :class:`SpeedProfile` (the
  leading axle's position over time); every position and axle time then
  follows from it (:meth:`Crossing.positions_m`,
  :meth:`Crossing.time_at_position_s`) instead of ``entry + distance/speed``.
  A constant speed stays the simple case: no profile, ``speed_kmh`` alone.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Iterable, Mapping

import numpy as np

from ishm.errors import CrossingFormatError, ParameterError
from ishm.messages import plain

__all__ = ["Channel", "TrainGeometry", "SpeedProfile", "Crossing", "BODIES", "QUANTITY_UNITS"]

#: Bodies a channel may sit on.
BODIES = ("bogie", "carbody", "wheelset", "bridge", "other")

#: SI unit of each physical quantity a channel may carry.
QUANTITY_UNITS = {
    "acceleration": "m/s2",
    "velocity": "m/s",
    "displacement": "m",
    "force": "N",
    "other": "",
}


@dataclass(frozen=True)
class Channel:
    """Metadata of one measured or simulated channel.

    Parameters
    ----------
    name : str
        Column name, unique within a crossing (e.g. ``"b2_front"``).
    body : str
        One of :data:`BODIES`.
    index : int or None
        Label number of the body: bogie ``b<index>``, car body ``c<index>``,
        wheelset ``w<index>``, counted from the train's first end as in the
        train definition.  ``None`` for bridge and other channels.
    position : str or None
        Free label of the sensor on the body (``"front"``, ``"rear"``,
        ``"centre"``, ``"midspan"``, …).
    offset_m : float or None
        Longitudinal sensor position, m: on a vehicle body, the distance from
        the body's centre, positive towards the direction of travel; on the
        bridge, the distance x from the first support.
    quantity : str
        One of the keys of :data:`QUANTITY_UNITS`.
    units : str
        Units of the samples; always the SI unit of ``quantity`` inside a
        :class:`Crossing` (readers convert, e.g. from g).

    Examples
    --------
    >>> from ishm import Channel
    >>> ch = Channel("b2_front", "bogie", 2, "front")
    >>> ch.quantity, ch.units
    ('acceleration', 'm/s2')
    """

    name: str
    body: str = "other"
    index: int | None = None
    position: str | None = None
    offset_m: float | None = None
    quantity: str = "acceleration"
    units: str = "m/s2"

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise ParameterError(f"channel name={self.name!r} must be a non-empty string")
        if self.body not in BODIES:
            raise ParameterError(
                f"channel {self.name!r}: body={self.body!r} is not one of {', '.join(BODIES)}"
            )
        if self.quantity not in QUANTITY_UNITS:
            raise ParameterError(
                f"channel {self.name!r}: quantity={self.quantity!r} is not one of "
                f"{', '.join(QUANTITY_UNITS)}"
            )
        if self.index is not None and not isinstance(self.index, (int, np.integer)):
            raise ParameterError(f"channel {plain(self.name)}: index={plain(self.index)} must be an integer or None")
        if self.offset_m is not None and (isinstance(self.offset_m, bool) or not isinstance(self.offset_m, (int, float, np.number))
                                          or not np.isfinite(self.offset_m)):
            raise ParameterError(f"channel {plain(self.name)}: offset_m={plain(self.offset_m)} must be a finite "
                                 "distance in m or None")

    def to_dict(self) -> dict:
        """Metadata as a JSON-ready dict (without the name)."""
        d = dataclasses.asdict(self)
        d.pop("name")
        if d["index"] is not None:
            d["index"] = int(d["index"])
        return d


@dataclass(frozen=True)
class TrainGeometry:
    """Axle layout of a train as it runs over the bridge.

    Parameters
    ----------
    axle_distances_m : sequence of float, m
        Distance of each axle behind the leading axle, in arrival order
        (first entry 0, non-decreasing).
    axle_bogies : sequence of int or None
        Label of the bogie each axle belongs to (``None`` for axles that belong
        to no bogie, e.g. a single-axle vehicle).
    bogie_spacing_m : float or None
        Characteristic bogie (or car) spacing s, m, that sets the excitation
        frequencies v·i/s; ``None`` if not defined.
    name : str or None
        Train name, for the record.
    model : dict or None
        The train's description in the train-file schema (README, "Train
        files"): its nominal design — masses, suspension, axle loads — as
        known to whoever ran it, not the particular vehicles' scattered
        values.  :func:`ishm.identification.identify` weighs the train's mass with it
        for the unloaded estimate when no other masses are given; ``None``
        when the crossing does not say.

    Examples
    --------
    Two bogies of two axles 2.5 m apart, 17.5 m between the bogies' first axles:

    >>> from ishm import TrainGeometry
    >>> t = TrainGeometry([0.0, 2.5, 17.5, 20.0], (1, 1, 2, 2), bogie_spacing_m=17.5)
    >>> t.n_axles, t.bogies, t.length_m
    (4, (1, 2), 20.0)
    """

    axle_distances_m: np.ndarray
    axle_bogies: tuple = ()
    bogie_spacing_m: float | None = None
    name: str | None = None
    model: dict | None = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        d = np.asarray(self.axle_distances_m, dtype=float)
        if d.ndim != 1 or d.size == 0:
            raise ParameterError("train geometry: axle_distances_m must be a non-empty 1-D list of distances in m")
        if not np.all(np.isfinite(d)) or abs(d[0]) > 1e-9 or np.any(np.diff(d) < 0):
            raise ParameterError(
                "train geometry: axle_distances_m must start at 0 (the leading axle) and not decrease"
            )
        object.__setattr__(self, "axle_distances_m", d)
        bogies = tuple(None if b is None else int(b) for b in self.axle_bogies) or (None,) * d.size
        if len(bogies) != d.size:
            raise ParameterError(
                f"train geometry: axle_bogies has {len(bogies)} entries but there are {d.size} axles"
            )
        object.__setattr__(self, "axle_bogies", bogies)
        if self.bogie_spacing_m is not None and not self.bogie_spacing_m > 0:
            raise ParameterError(f"train geometry: bogie_spacing_m={plain(self.bogie_spacing_m)} must be > 0")
        if self.model is not None:
            if not isinstance(self.model, Mapping):
                raise ParameterError("train geometry: model must be a train description (a table in the train-file "
                                     f"schema), not {type(self.model).__name__}")
            try:            # a JSON-ready copy: the metadata are written as JSON
                model = json.loads(json.dumps(dict(self.model), allow_nan=False))
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"train geometry: model is not JSON-ready ({exc})") from None
            object.__setattr__(self, "model", model)

    @property
    def n_axles(self) -> int:
        return int(self.axle_distances_m.size)

    @property
    def length_m(self) -> float:
        """Distance from the leading to the trailing axle, m."""
        return float(self.axle_distances_m[-1])

    @property
    def bogies(self) -> tuple:
        """Bogie labels in order of arrival."""
        seen = []
        for b in self.axle_bogies:
            if b is not None and b not in seen:
                seen.append(b)
        return tuple(seen)

    def axles_of_bogie(self, bogie: int) -> np.ndarray:
        """Indices (arrival order) of the axles of ``bogie``."""
        idx = np.flatnonzero([b == bogie for b in self.axle_bogies])
        if idx.size == 0:
            raise ParameterError(
                f"bogie {plain(bogie)} is not in the train; its bogies are {list(self.bogies)}"
            )
        return idx

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "axle_distances_m": [float(x) for x in self.axle_distances_m],
            "axle_bogies": list(self.axle_bogies),
            "bogie_spacing_m": self.bogie_spacing_m,
            **({} if self.model is None else {"model": self.model}),
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> "TrainGeometry":
        unknown = set(d) - {"name", "axle_distances_m", "axle_bogies", "bogie_spacing_m", "model"}
        if unknown:
            raise ParameterError(f"train geometry: unknown keys {sorted(unknown)}")
        return cls(
            axle_distances_m=d["axle_distances_m"],
            axle_bogies=tuple(d.get("axle_bogies") or ()),
            bogie_spacing_m=d.get("bogie_spacing_m"),
            name=d.get("name"),
            model=d.get("model"),
        )


@dataclass(frozen=True, eq=False)
class SpeedProfile:
    """The leading axle's position over time, for a crossing whose speed changes.

    Parameters
    ----------
    times_s : sequence of float, s
        Knot times on the crossing's own clock, strictly increasing (at least 2).
    position_m : sequence of float, m
        Position of the leading axle at each knot, measured from the bridge's
        first support in the direction of travel; non-decreasing.
    speed_m_s : sequence of float, m/s
        Speed at each knot, >= 0.
    position_sigma_m : sequence of float or None, m
        Stated 1-sigma uncertainty of each knot's position (e.g. from GPS),
        or ``None`` when not known.

    Between knots the position is the cubic Hermite interpolant of the knots'
    positions and speeds (position and speed continuous); outside the knots
    it is not defined (no extrapolation).

    Examples
    --------
    Braking from 30 m/s at 1 m/s² for 4 s, the bridge reached at t = 2 s:

    >>> import numpy as np
    >>> from ishm.crossing import SpeedProfile
    >>> t = np.linspace(0.0, 4.0, 9)
    >>> p = SpeedProfile(t, 30 * (t - 2) - 0.5 * (t**2 - 4), 30 - t)
    >>> float(p.time_at_position_s(0.0)), round(float(p.speed_at_m_s(3.0)), 9)
    (2.0, 27.0)
    """

    times_s: np.ndarray
    position_m: np.ndarray
    speed_m_s: np.ndarray
    position_sigma_m: np.ndarray | None = None

    def __post_init__(self):
        t, x, v = (np.asarray(a, dtype=float) for a in (self.times_s, self.position_m, self.speed_m_s))
        if t.ndim != 1 or t.size < 2 or x.shape != t.shape or v.shape != t.shape:
            raise ParameterError("speed profile: times_s, position_m and speed_m_s must be 1-D lists of the same "
                                 f"length >= 2 (got {t.size}, {x.size}, {v.size})")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
            raise ParameterError("speed profile: times_s, position_m and speed_m_s must be finite")
        if np.any(np.diff(t) <= 0):
            raise ParameterError("speed profile: times_s must strictly increase")
        if np.any(v < 0) or np.any(np.diff(x) < 0):
            raise ParameterError("speed profile: the train must not run backwards (speed_m_s >= 0, position_m "
                                 "non-decreasing)")
        for name, a in (("times_s", t), ("position_m", x), ("speed_m_s", v)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if self.position_sigma_m is not None:
            s = np.asarray(self.position_sigma_m, dtype=float)
            if s.shape != t.shape or not np.all(np.isfinite(s) & (s >= 0)):
                raise ParameterError("speed profile: position_sigma_m must be one finite value >= 0 m per knot, "
                                     "or None")
            s.setflags(write=False)
            object.__setattr__(self, "position_sigma_m", s)
        fine = self.position_at_m(np.linspace(t[0], t[-1], 8 * t.size))
        if np.any(np.diff(fine) < -1e-9 * max(1.0, float(np.max(np.abs(x))))):
            raise ParameterError("speed profile: the knots' positions and speeds are inconsistent (the interpolated "
                                 "position goes backwards between knots); give denser knots")

    def _interval(self, t: np.ndarray) -> tuple:
        t0, t1 = self.times_s[0], self.times_s[-1]
        tol = 1e-9 * max(1.0, abs(t0), abs(t1))
        if np.any((t < t0 - tol) | (t > t1 + tol)):
            raise ParameterError(f"speed profile: a time outside the profile's {t0:.6g}-{t1:.6g} s was asked for")
        k = np.clip(np.searchsorted(self.times_s, t, side="right") - 1, 0, self.times_s.size - 2)
        h = self.times_s[k + 1] - self.times_s[k]
        return k, h, (t - self.times_s[k]) / h

    def position_at_m(self, times_s) -> np.ndarray:
        """Leading-axle position at ``times_s`` (crossing clock, s), m."""
        t = np.asarray(times_s, dtype=float)
        k, h, u = self._interval(t)
        x0, x1, v0, v1 = self.position_m[k], self.position_m[k + 1], self.speed_m_s[k], self.speed_m_s[k + 1]
        h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
        return h00 * x0 + h10 * h * v0 + h01 * x1 + h11 * h * v1

    def speed_at_m_s(self, times_s) -> np.ndarray:
        """Speed at ``times_s`` (crossing clock, s), m/s."""
        t = np.asarray(times_s, dtype=float)
        k, h, u = self._interval(t)
        x0, x1, v0, v1 = self.position_m[k], self.position_m[k + 1], self.speed_m_s[k], self.speed_m_s[k + 1]
        d00, d10, d01, d11 = 6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, 3 * u**2 - 2 * u
        return (d00 * x0 + d01 * x1) / h + d10 * v0 + d11 * v1

    def time_at_position_s(self, position_m) -> np.ndarray:
        """Time (crossing clock, s) at which the leading axle reaches ``position_m`` (m); the first such time.

        Raises ParameterError for a position the profile does not reach.
        """
        x = np.asarray(position_m, dtype=float)
        lo_x, hi_x = self.position_m[0], self.position_m[-1]
        tol = 1e-9 * max(1.0, abs(lo_x), abs(hi_x))
        if np.any((x < lo_x - tol) | (x > hi_x + tol)):
            raise ParameterError(f"speed profile: position outside the profile's {lo_x:.6g}-{hi_x:.6g} m was asked "
                                 "for (the record does not reach it)")
        k = np.clip(np.searchsorted(self.position_m, x, side="left") - 1, 0, self.times_s.size - 2)
        lo, hi = self.times_s[k].astype(float), self.times_s[k + 1].astype(float)
        for _ in range(60):                     # bisection: the position is non-decreasing in each interval
            mid = 0.5 * (lo + hi)
            below = self.position_at_m(mid) < x
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        return 0.5 * (lo + hi)

    def to_dict(self) -> dict:
        d = {"times_s": self.times_s.tolist(), "position_m": self.position_m.tolist(),
             "speed_m_s": self.speed_m_s.tolist()}
        if self.position_sigma_m is not None:
            d["position_sigma_m"] = self.position_sigma_m.tolist()
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> "SpeedProfile":
        if not isinstance(d, Mapping):
            raise ParameterError("speed profile must be a table with times_s, position_m and speed_m_s")
        unknown = set(d) - {"times_s", "position_m", "speed_m_s", "position_sigma_m"}
        missing = {"times_s", "position_m", "speed_m_s"} - set(d)
        if unknown or missing:
            raise ParameterError(f"speed profile: unknown keys {sorted(unknown)}, missing keys {sorted(missing)}")
        return cls(d["times_s"], d["position_m"], d["speed_m_s"], d.get("position_sigma_m"))


@dataclass(frozen=True, eq=False)
class Crossing:
    """One train crossing: uniformly sampled channels plus run metadata.

    Parameters
    ----------
    data : ndarray, shape (n_samples, n_channels)
        Samples in SI units (see each channel's ``units``).
    fs_hz : float
        Sampling rate, Hz.
    channels : sequence of Channel
        One per column of ``data``.
    t0_s : float
        Time of the first sample, s.
    speed_kmh : float or None
        Train speed, km/h: the constant speed, or, with a ``speed_profile``,
        the representative speed (the cutter gives the mean while the train
        is on the bridge).
    entry_time_s : float or None
        Time at which the leading axle reaches the bridge's first support, s.
    span_m : float or None
        Bridge span, m.
    direction : str or None
        Free label of the running direction (e.g. ``"forward"`` when bogie b1
        leads, ``"reverse"`` when the last bogie leads).
    train : TrainGeometry or None
        Axle layout in arrival order.
    history : tuple of str
        Processing history, oldest first.
    extra : dict
        Any further metadata (bridge preset, seed, source file, …); must be
        JSON-serialisable to be written to a crossing CSV.  Crossings cut from
        a journey (:mod:`ishm.journey`) carry ``bridge_id``, ``start_time``
        (ISO 8601, UTC, of t = 0 of the crossing's clock),
        ``entry_time_uncertainty_s`` and ``position_uncertainty_m`` (1 sigma).
    speed_profile : SpeedProfile or None
        The leading axle's position over time when the speed changes; it must
        cover the whole record, and ``entry_time_s`` is the time at which it
        reaches 0 (derived from it when not given).  ``None``: constant speed.

    Examples
    --------
    >>> import numpy as np
    >>> from ishm import Channel, Crossing
    >>> c = Crossing(np.zeros((500, 1)), 100.0, [Channel("b2_front", "bogie", 2, "front")],
    ...              speed_kmh=72.0, entry_time_s=1.0, span_m=33.3)
    >>> c.duration_s, c.speed_m_s, c.channel_names
    (4.99, 20.0, ('b2_front',))
    """

    data: np.ndarray
    fs_hz: float
    channels: tuple
    t0_s: float = 0.0
    speed_kmh: float | None = None
    entry_time_s: float | None = None
    span_m: float | None = None
    direction: str | None = None
    train: TrainGeometry | None = None
    history: tuple = ()
    extra: dict = field(default_factory=dict)
    speed_profile: SpeedProfile | None = None

    def __post_init__(self):
        data = np.asarray(self.data, dtype=float)
        channels = tuple(self.channels)
        if data.ndim == 1:
            data = data[:, None]
        if data.ndim != 2:
            raise CrossingFormatError(f"crossing data must be 2-D (samples x channels), got shape {data.shape}")
        if data.shape[1] != len(channels):
            raise CrossingFormatError(
                f"crossing has {data.shape[1]} data columns but {len(channels)} channel descriptions"
            )
        if data.shape[1] == 0:
            raise CrossingFormatError("crossing has no channel: give at least one data column")
        if data.shape[0] < 2:
            raise CrossingFormatError(
                f"crossing has {data.shape[0]} sample(s); at least 2 are needed to define a sampling rate"
            )
        if not np.all(np.isfinite(data)):
            col = int(np.flatnonzero(~np.all(np.isfinite(data), axis=0))[0])
            row = int(np.flatnonzero(~np.isfinite(data[:, col]))[0])
            raise CrossingFormatError(
                f"channel {channels[col].name!r} has a non-finite value (NaN or inf) at sample {row}; "
                "remove or repair it before analysis"
            )
        names = [c.name for c in channels]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise CrossingFormatError(f"duplicate channel names {sorted(dup)}: channel names must be unique")
        if not (np.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise ParameterError(f"fs_hz={plain(self.fs_hz)} must be a positive sampling rate in Hz")
        if self.speed_kmh is not None and not (np.isfinite(self.speed_kmh) and self.speed_kmh > 0):
            raise ParameterError(f"speed_kmh={plain(self.speed_kmh)} must be a positive speed in km/h")
        if self.span_m is not None and not (np.isfinite(self.span_m) and self.span_m > 0):
            raise ParameterError(f"span_m={plain(self.span_m)} must be a positive span in m")
        if self.entry_time_s is not None and not np.isfinite(self.entry_time_s):
            raise ParameterError(f"entry_time_s={plain(self.entry_time_s)} must be a finite time in s")
        data.setflags(write=False)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "fs_hz", float(self.fs_hz))
        object.__setattr__(self, "t0_s", float(self.t0_s))
        object.__setattr__(self, "history", tuple(self.history))
        object.__setattr__(self, "extra", dict(self.extra))
        for name in ("speed_kmh", "entry_time_s", "span_m"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, float(value))
        if self.speed_profile is not None:
            self._check_profile()

    def _check_profile(self):
        """The profile covers the record and agrees with ``entry_time_s`` (derived from it when None)."""
        p = self.speed_profile
        if not isinstance(p, SpeedProfile):
            raise ParameterError("speed_profile must be a SpeedProfile or None")
        t = self.times_s
        if p.times_s[0] > t[0] + 1e-6 / self.fs_hz or p.times_s[-1] < t[-1] - 1e-6 / self.fs_hz:
            raise ParameterError(f"the speed profile covers {p.times_s[0]:.6g}-{p.times_s[-1]:.6g} s but the record "
                                 f"{t[0]:.6g}-{t[-1]:.6g} s: it must cover the whole record")
        entry = float(p.time_at_position_s(0.0))
        if self.entry_time_s is None:
            object.__setattr__(self, "entry_time_s", entry)
        elif abs(float(p.position_at_m(self.entry_time_s))) > 1e-3:
            raise ParameterError(f"entry_time_s={self.entry_time_s:.6g} s disagrees with the speed profile, which "
                                 f"reaches the bridge at {entry:.6g} s; leave entry_time_s out to derive it")

    # ---------------------------------------------------------------- derived
    @property
    def n_samples(self) -> int:
        return int(self.data.shape[0])

    @property
    def delta_s(self) -> float:
        """Sampling interval, s."""
        return 1.0 / self.fs_hz

    @property
    def times_s(self) -> np.ndarray:
        """Sample times, s."""
        return self.t0_s + np.arange(self.n_samples) / self.fs_hz

    @property
    def duration_s(self) -> float:
        return (self.n_samples - 1) / self.fs_hz

    @property
    def speed_m_s(self) -> float | None:
        """Train speed, m/s (derived from ``speed_kmh``)."""
        return None if self.speed_kmh is None else self.speed_kmh / 3.6

    @property
    def channel_names(self) -> tuple:
        return tuple(c.name for c in self.channels)

    def positions_m(self, times_s=None) -> np.ndarray:
        """Leading-axle position at ``times_s`` (default: every sample's time), m from the first support.

        From the speed profile when there is one, else ``(t - entry_time_s)·speed_m_s``.
        """
        t = self.times_s if times_s is None else np.asarray(times_s, dtype=float)
        if self.speed_profile is not None:
            return self.speed_profile.position_at_m(t)
        self._require_speed_and_entry("positions")
        return (t - self.entry_time_s) * self.speed_m_s

    def time_at_position_s(self, position_m) -> np.ndarray:
        """Time (s, crossing clock) at which the leading axle is at ``position_m`` (m from the first support)."""
        x = np.asarray(position_m, dtype=float)
        if self.speed_profile is not None:
            return self.speed_profile.time_at_position_s(x)
        self._require_speed_and_entry("times at positions")
        return self.entry_time_s + x / self.speed_m_s

    def speeds_m_s(self, times_s=None) -> np.ndarray:
        """Train speed at ``times_s`` (default: every sample's time), m/s."""
        t = self.times_s if times_s is None else np.asarray(times_s, dtype=float)
        if self.speed_profile is not None:
            return self.speed_profile.speed_at_m_s(t)
        if self.speed_kmh is None:
            raise ParameterError("speeds need speed_kmh or a speed profile: give them in the crossing metadata")
        return np.full(np.shape(t), self.speed_m_s)

    def speed_variation(self, start_s: float | None = None, end_s: float | None = None) -> float:
        """Relative speed range (max - min) / mean over [start_s, end_s] (default: the record); 0 at constant speed."""
        if self.speed_profile is None:
            return 0.0
        t = self.times_s
        lo = t[0] if start_s is None else max(float(start_s), t[0])
        hi = t[-1] if end_s is None else min(float(end_s), t[-1])
        v = self.speeds_m_s(np.linspace(lo, hi, 201))
        return float((v.max() - v.min()) / max(v.mean(), 1e-12))

    def axle_entry_times_s(self) -> np.ndarray:
        """Time at which each axle reaches the bridge's first support, s."""
        self._require_run_geometry("axle entry times")
        return self.time_at_position_s(self.train.axle_distances_m)

    def axle_exit_times_s(self) -> np.ndarray:
        """Time at which each axle leaves the bridge over its second support, s."""
        self._require_run_geometry("axle exit times")
        if self.span_m is None:
            raise ParameterError("axle exit times need the span: set span_m (m) for this crossing")
        return self.time_at_position_s(self.train.axle_distances_m + self.span_m)

    def _require_speed_and_entry(self, what: str):
        missing = [n for n in ("speed_kmh", "entry_time_s") if getattr(self, n) is None]
        if missing:
            raise ParameterError(f"{what} need {', '.join(missing)} (or a speed profile): give them in the crossing "
                                 "metadata")

    def _require_run_geometry(self, what: str):
        missing = [n for n in ("speed_kmh", "entry_time_s", "train") if getattr(self, n) is None]
        if missing:
            raise ParameterError(f"{what} need {', '.join(missing)}: give them in the crossing metadata")

    # ---------------------------------------------------------------- access
    def channel_index(self, name: str) -> int:
        try:
            return self.channel_names.index(name)
        except ValueError:
            raise ParameterError(
                f"no channel named {name!r}; this crossing has {', '.join(self.channel_names)}"
            ) from None

    def channel(self, name: str) -> Channel:
        return self.channels[self.channel_index(name)]

    def samples(self, name: str) -> np.ndarray:
        """Samples of channel ``name`` (read-only view), in its SI units."""
        return self.data[:, self.channel_index(name)]

    def find_channels(self, *, body: str | None = None, index: int | None = None,
                      quantity: str | None = None) -> tuple:
        """Channels matching all given attributes."""
        return tuple(
            c for c in self.channels
            if (body is None or c.body == body)
            and (index is None or c.index == index)
            and (quantity is None or c.quantity == quantity)
        )

    def select(self, names: Iterable[str]) -> "Crossing":
        """A crossing with only the named channels, in the given order."""
        names = list(names)
        cols = [self.channel_index(n) for n in names]
        return self.replace(
            data=self.data[:, cols],
            channels=tuple(self.channels[i] for i in cols),
            note=f"selected channels {', '.join(names)}",
        )

    def replace(self, *, note: str | None = None, **changes) -> "Crossing":
        """A copy with some fields changed; ``note`` is appended to the history."""
        if note is not None:
            changes["history"] = tuple(changes.get("history", self.history)) + (note,)
        return dataclasses.replace(self, **changes)

    def metadata(self) -> dict:
        """Run metadata as a JSON-ready dict (no samples, no channels)."""
        return {
            "fs_hz": self.fs_hz,
            "t0_s": self.t0_s,
            "speed_kmh": self.speed_kmh,
            "entry_time_s": self.entry_time_s,
            "span_m": self.span_m,
            "direction": self.direction,
            "train": None if self.train is None else self.train.to_dict(),
            "history": list(self.history),
            "extra": dict(self.extra),
            **({} if self.speed_profile is None else {"speed_profile": self.speed_profile.to_dict()}),
        }

    def equals(self, other: "Crossing", *, rtol: float = 0.0, atol: float = 0.0) -> bool:
        """True if samples (within tolerance), channels and metadata agree."""
        if not isinstance(other, Crossing) or self.data.shape != other.data.shape:
            return False
        if self.channels != other.channels:
            return False
        a, b = self.metadata(), other.metadata()
        ta, tb = a.pop("train"), b.pop("train")
        if a != b or (ta is None) != (tb is None):
            return False
        if ta is not None and ta != tb:
            return False
        return bool(np.allclose(self.data, other.data, rtol=rtol, atol=atol)) if (rtol or atol) \
            else bool(np.array_equal(self.data, other.data))

    def __repr__(self) -> str:
        parts = [f"{self.n_samples} samples at {self.fs_hz:g} Hz", f"{len(self.channels)} channels"]
        if self.speed_kmh is not None:
            parts.append(f"{self.speed_kmh:g} km/h" + (" (varying)" if self.speed_profile is not None else ""))
        if self.span_m is not None:
            parts.append(f"span {self.span_m:g} m")
        return f"Crossing({', '.join(parts)})"

