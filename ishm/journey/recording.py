"""A journey recording: a train's continuous record along a line, as its logger wrote it.

A :class:`Recording` holds channels that each have their own time base — the
accelerometers uniformly sampled at 0.5–5 kHz, a GPS or odometer stream at
1–10 Hz with time stamps of its own — all on one clock: seconds since the
recording's absolute ``start_time`` (UTC).  Samples are kept in SI units, as
converted from the unit the file states for each channel (acceleration in
m/s², latitude and longitude in degrees, chainage and travelled distance in
m); a channel whose unit does not fit its quantity is refused, never guessed.

Position quantities: ``latitude`` and ``longitude`` (WGS84), ``chainage``
(a position along the line: names ``chainage``, ``chainage_m``,
``chainage_km``, and ``odometer``, ``odometer_m``, ``odometer_km``, which
have always meant chainage here) and ``distance``, the distance the train has
travelled from an arbitrary origin (``distance``, ``distance_m``,
``distance_km``, ``travelled``, ``travelled_m``, ``travelled_km``,
``travelled_distance``; any other channel in m or km with
:func:`with_distance_channel`), which needs an anchor on the line
(:mod:`ishm.journey.odometer`).
"""

from __future__ import annotations

import datetime as _dt
import json
import re
from dataclasses import dataclass, field

import numpy as np

from ishm.crossing import BODIES, Channel
from ishm.errors import CrossingFormatError, ParameterError

__all__ = ["RecordedChannel", "Recording", "acceleration_factor", "with_distance_channel", "POSITION_QUANTITIES",
           "DISTANCE_NAMES", "STANDARD_GRAVITY"]

#: Standard gravity, m/s² (1 g).
STANDARD_GRAVITY = 9.80665

#: Quantities of position channels: latitude and longitude (deg, WGS84), chainage along the line (m), and the
#: distance travelled from an arbitrary origin (m), which needs an anchor on the line.
POSITION_QUANTITIES = ("latitude", "longitude", "chainage", "distance")
#: Channel names read as travelled distance (quantity ``distance``), in m or km.
DISTANCE_NAMES = ("distance", "distance_m", "distance_km", "travelled", "travelled_m", "travelled_km",
                  "travelled_distance", "travelled_distance_m", "travelled_distance_km")

_ACCELERATION_UNITS = {"m/s2": 1.0, "m/s^2": 1.0, "m/s²": 1.0, "m s-2": 1.0, "m/s/s": 1.0, "m*s^-2": 1.0,
                       "mm/s2": 1e-3, "mm/s^2": 1e-3, "mm/s²": 1e-3,
                       "g": STANDARD_GRAVITY, "gn": STANDARD_GRAVITY, "g0": STANDARD_GRAVITY}
_DEGREE_UNITS = ("deg", "°", "degree", "degrees", "deg n", "deg e", "°n", "°e")
_LENGTH_UNITS = {"m": 1.0, "km": 1000.0}
_NAME_QUANTITY = {"lat": "latitude", "latitude": "latitude", "gps_lat": "latitude",
                  "lon": "longitude", "long": "longitude", "longitude": "longitude", "gps_lon": "longitude",
                  "chainage": "chainage", "chainage_km": "chainage", "chainage_m": "chainage",
                  "odometer": "chainage", "odometer_m": "chainage", "odometer_km": "chainage"}
_NAME_QUANTITY.update({k: "distance" for k in DISTANCE_NAMES})
_NAME_QUANTITY.update({k: "temperature" for k in ("temperature", "temperature_c", "temp", "air_temperature",
                                                   "ambient_temperature", "rail_temperature")})
#: Temperature units and their conversion to °C: (factor, offset), °C = value·factor + offset.
_TEMPERATURE_UNITS = {"degc": (1.0, 0.0), "°c": (1.0, 0.0), "c": (1.0, 0.0), "celsius": (1.0, 0.0),
                      "k": (1.0, -273.15), "kelvin": (1.0, -273.15)}
_BODY_NAME = re.compile(r"^([bcw])(\d+)(?:_(\w+))?$")
_BODY_OF = {"b": "bogie", "c": "carbody", "w": "wheelset"}


def acceleration_factor(unit: str) -> float | None:
    """Factor from ``unit`` to m/s² (``g`` -> 9.80665), or None if it is no acceleration unit."""
    key = str(unit).strip().lower()
    return _ACCELERATION_UNITS.get(key, _ACCELERATION_UNITS.get(key.replace(" ", "")))


@dataclass(frozen=True, eq=False)
class RecordedChannel:
    """One channel of a recording, on the recording's clock.

    Parameters
    ----------
    name : str
    values : ndarray
        Samples in SI units: m/s² for accelerations, degrees for latitude and
        longitude, m for chainage and travelled distance; as stored for other
        quantities.
    quantity : str
        ``acceleration``, one of :data:`POSITION_QUANTITIES`, or ``other``.
    unit : str
        The unit the file states (before conversion), for the record.
    fs_hz : float or None
        Sampling rate, Hz, of a uniformly sampled channel (with ``t0_s``);
        None for a stream with its own time stamps (``times_s``).
    t0_s : float
        Time of the first sample of a uniform channel, s since the start.
    times_s : ndarray or None
        Time stamps, s since the recording's start (strictly increasing), of
        a stream that is not uniformly sampled.
    meta : dict
        Where the sensor sits (``body``, ``index``, ``position``,
        ``offset_m``), for the crossing's :class:`ishm.Channel`.
    """

    name: str
    values: np.ndarray
    quantity: str = "acceleration"
    unit: str = "m/s2"
    fs_hz: float | None = None
    t0_s: float = 0.0
    times_s: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        v = np.asarray(self.values)
        if v.ndim != 1 or v.size < 1:
            raise CrossingFormatError(f"channel {self.name!r}: samples must be a non-empty 1-D series")
        object.__setattr__(self, "values", v)
        if (self.fs_hz is None) == (self.times_s is None):
            raise CrossingFormatError(f"channel {self.name!r}: give either a sampling rate (fs_hz) or time stamps, "
                                      "not both or neither")
        if self.fs_hz is not None and not (np.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise CrossingFormatError(f"channel {self.name!r}: sampling rate {float(self.fs_hz):g} Hz must be > 0")
        if self.times_s is not None:
            t = np.asarray(self.times_s, dtype=float)
            if t.shape != v.shape:
                raise CrossingFormatError(f"channel {self.name!r}: {t.size} time stamps for {v.size} samples")
            if np.any(~np.isfinite(t)) or np.any(np.diff(t) <= 0):
                raise CrossingFormatError(f"channel {self.name!r}: time stamps must be finite and strictly increase")
            object.__setattr__(self, "times_s", t)

    @property
    def n_samples(self) -> int:
        return int(self.values.size)

    def times(self) -> np.ndarray:
        """Time of every sample, s since the recording's start."""
        if self.times_s is not None:
            return self.times_s
        return self.t0_s + np.arange(self.n_samples) / self.fs_hz

    @property
    def end_s(self) -> float:
        """Time of the last sample, s since the start."""
        return float(self.times_s[-1]) if self.times_s is not None else self.t0_s + (self.n_samples - 1) / self.fs_hz

    def crossing_channel(self) -> Channel:
        """This channel's description as a crossing :class:`ishm.Channel` (SI units)."""
        m = self.meta
        return Channel(self.name, m.get("body", "other"), m.get("index"), m.get("position"), m.get("offset_m"),
                       "acceleration", "m/s2")

    def to_meta(self) -> dict:
        """JSON-ready description written beside the samples (quantity and sensor place)."""
        return {"quantity": self.quantity, **self.meta}


def described_channel(name: str, values, unit: str, *, fs_hz=None, t0_s=0.0, times_s=None,
                      described: dict | None = None, source: str = "") -> RecordedChannel:
    """A channel from a file: its quantity from ``described`` (ishm's own metadata) or its name and unit, in SI units.

    Raises CrossingFormatError for a sensor channel (named like ``b2_front``,
    or described as an acceleration) whose unit is no acceleration unit, and
    for a position channel in a unit that does not fit it.
    """
    described = dict(described or {})
    quantity = described.pop("quantity", None) or _quantity_from(name, unit)
    where = f"{source}: channel {name!r}" if source else f"channel {name!r}"
    values = np.asarray(values)
    if quantity == "acceleration":
        factor = acceleration_factor(unit)
        if factor is None:
            raise CrossingFormatError(f"{where} has unit {unit!r}, which is not an acceleration unit (m/s², g); "
                                      "fix the channel's unit in the logger set-up or leave the channel out")
        values = values.astype(float) * factor if factor != 1.0 else values.astype(float)
        meta = {**_body_from(name), **{k: described[k] for k in ("body", "index", "position", "offset_m")
                                      if k in described}}
        if meta.get("body", "other") not in BODIES:
            raise CrossingFormatError(f"{where}: body {meta['body']!r} is not one of {', '.join(BODIES)}")
    elif quantity in ("latitude", "longitude"):
        if str(unit).strip().lower() not in _DEGREE_UNITS:
            raise CrossingFormatError(f"{where} ({quantity}) has unit {unit!r}; give it in degrees (deg, WGS84)")
        values, meta = values.astype(float), {k: described[k] for k in ("sigma_m",) if k in described}
    elif quantity == "temperature":
        conversion = _TEMPERATURE_UNITS.get(str(unit).strip().lower().replace(" ", ""))
        if conversion is None:
            raise CrossingFormatError(f"{where} (temperature) has unit {unit!r}; give it in °C (degC) or K")
        values, meta = values.astype(float) * conversion[0] + conversion[1], {}
    elif quantity in ("chainage", "distance"):
        factor = _LENGTH_UNITS.get(str(unit).strip().lower())
        if factor is None:
            raise CrossingFormatError(f"{where} ({'travelled distance' if quantity == 'distance' else quantity}) "
                                      f"has unit {unit!r}; give it in km or m")
        values, meta = values.astype(float) * factor, {}
    else:
        quantity, meta = "other", {}
    return RecordedChannel(name, values, quantity, str(unit), fs_hz=fs_hz, t0_s=float(t0_s), times_s=times_s,
                           meta=meta)


def _quantity_from(name: str, unit: str) -> str:
    key = name.strip().lower()
    if key in _NAME_QUANTITY:
        return _NAME_QUANTITY[key]
    if _BODY_NAME.match(key) or acceleration_factor(unit) is not None:
        return "acceleration"
    return "other"


def _body_from(name: str) -> dict:
    """``b2_front`` -> bogie 2, position front (also ``c3_rear``, ``w5``); else body ``other``."""
    m = _BODY_NAME.match(name.strip().lower())
    if not m:
        return {"body": "other"}
    return {"body": _BODY_OF[m.group(1)], "index": int(m.group(2)), "position": m.group(3)}


@dataclass(frozen=True, eq=False)
class Recording:
    """A journey recording: channels with their own time bases on one absolute clock.

    Parameters
    ----------
    start_time : datetime.datetime
        Absolute time (time-zone aware; kept in UTC) of t = 0 of every channel.
    channels : sequence of RecordedChannel
    train : dict or None
        The train's description in the train-file schema, when the file says.
    extra : dict
        Further metadata (source file, simulation truth, …), JSON-ready.
    source : str
        Where it was read from, for messages.
    """

    start_time: _dt.datetime
    channels: tuple
    train: dict | None = None
    extra: dict = field(default_factory=dict)
    source: str = "<recording>"

    def __post_init__(self):
        if not isinstance(self.start_time, _dt.datetime) or self.start_time.tzinfo is None:
            raise ParameterError(f"{self.source}: the recording's start time must be an absolute, time-zone aware "
                                 "date and time")
        object.__setattr__(self, "start_time", self.start_time.astimezone(_dt.timezone.utc))
        channels = tuple(self.channels)
        names = [c.name for c in channels]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise CrossingFormatError(f"{self.source}: duplicate channel names {dup}")
        if not channels:
            raise CrossingFormatError(f"{self.source}: the recording has no channel")
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "extra", dict(self.extra))

    @property
    def channel_names(self) -> tuple:
        return tuple(c.name for c in self.channels)

    def channel(self, name: str) -> RecordedChannel:
        for c in self.channels:
            if c.name == name:
                return c
        raise ParameterError(f"{self.source}: no channel named {name!r}; it has {', '.join(self.channel_names)}")

    def acceleration_channels(self) -> tuple:
        return tuple(c for c in self.channels if c.quantity == "acceleration")

    def temperature_channel(self):
        """The temperature channel (°C), or None; ParameterError if there are several."""
        found = [c for c in self.channels if c.quantity == "temperature"]
        if len(found) > 1:
            raise ParameterError(f"{self.source}: several temperature channels ({', '.join(c.name for c in found)}); "
                                 "keep one")
        return found[0] if found else None

    def position_channels(self) -> dict:
        """The position streams by quantity (``latitude``, ``longitude``, ``chainage``, ``distance``).

        Raises ParameterError when a quantity has several channels (keep one).
        """
        found: dict = {}
        for c in self.channels:
            if c.quantity in POSITION_QUANTITIES:
                if c.quantity in found:
                    raise ParameterError(f"{self.source}: several {c.quantity} channels ({found[c.quantity].name}, "
                                         f"{c.name}); keep one")
                found[c.quantity] = c
        return found

    @property
    def duration_s(self) -> float:
        return max(c.end_s for c in self.channels)

    def absolute_time(self, t_s: float) -> _dt.datetime:
        """The absolute (UTC) time of ``t_s`` s after the start."""
        return self.start_time + _dt.timedelta(seconds=float(t_s))

    def train_json(self) -> str | None:
        return None if self.train is None else json.dumps(self.train, allow_nan=False)


def with_distance_channel(recording: Recording, name: str) -> Recording:
    """``recording`` with its channel ``name`` taken as the travelled distance (quantity ``distance``, m).

    For a channel whose name says nothing of what it counts — an ``odometer``
    that counts travelled distance rather than chainage, a logger's
    ``pulse_distance``.  Its samples are in m already when the channel was
    read as a chainage or distance; a channel of no known quantity is
    converted from its stated unit (m or km).

    Raises
    ------
    ParameterError
        No channel ``name``; a channel that is an acceleration, a latitude or
        longitude or a temperature; another channel is the travelled distance
        already; a unit that is no length.
    """
    ch = recording.channel(name)
    if ch.quantity in ("chainage", "distance"):
        values = ch.values
    elif ch.quantity == "other":
        factor = _LENGTH_UNITS.get(str(ch.unit).strip().lower())
        if factor is None:
            raise ParameterError(f"{recording.source}: channel {name!r} has unit {ch.unit!r}; a travelled distance "
                                 "is given in m or km")
        values = np.asarray(ch.values, dtype=float) * factor
    else:
        raise ParameterError(f"{recording.source}: channel {name!r} is a {ch.quantity} channel, not a travelled "
                             "distance")
    others = [c.name for c in recording.channels if c.quantity == "distance" and c.name != name]
    if others:
        raise ParameterError(f"{recording.source}: channel {others[0]!r} is the travelled distance already; name "
                             "one distance channel")
    new = RecordedChannel(ch.name, values, "distance", ch.unit, fs_hz=ch.fs_hz, t0_s=ch.t0_s, times_s=ch.times_s)
    channels = tuple(new if c.name == name else c for c in recording.channels)
    return Recording(recording.start_time, channels, train=recording.train, extra=recording.extra,
                     source=recording.source)
