"""Plain data-logger exports (Dewesoft, HBM catman, phyphox, …) read as a crossing.

A data logger writes a text table: perhaps some preamble lines, a row of
column names (often with the unit in brackets), and rows of numbers.  What the
table does not say — which column is which sensor, the train speed, the time
at which the train reaches the bridge, the train — comes from a **column map**,
a small TOML file (or command-line options), so the export is read as it is,
without editing it::

    # dewesoft.toml: how to read dewesoft.csv as a crossing
    time_column = "Time (s)"        # or time_index = "Sample" + fs_hz
    # fs_hz = 2400.0                # Hz; required with time_index, else a cross-check
    speed_kmh = 135.0               # constant, or speed_column = "GPS speed (km/h)"
    entry_time_s = 12.40            # or position_column = "Odometer (m)" + bridge_start_m = 1520.0
    span_m = 33.3
    train = "articulated-004"       # preset, or train_file = "my_train.toml"
    direction = "forward"           # forward: bogie b1 leads; reverse: last bogie leads
    # resample = true               # allow linear resampling of irregular times

    [channels."AI 1/AI 1"]          # the column name without its unit, or the full header
    body = "bogie"                  # bogie | carbody | wheelset | bridge | other
    index = 2                       # bogie b2
    position = "front"
    offset_m = 1.05                 # optional, m from the body centre, + towards travel
    units = "m/s2"                  # optional: overrides the unit in the header
    # name = "b2_front"             # optional: channel name (default b<index>_<position>)
    # quantity = "acceleration"     # acceleration | velocity | displacement | force | other

Further optional keys: ``time_units``, ``speed_units``, ``position_units``
(when a header gives none), ``max_speed_variation`` (default 0.05: the speed
column may vary by 5 % of its mean), ``delimiter`` and ``decimal`` (to
override the detection).  Relative ``train_file`` paths are relative to the
map's folder.

:func:`read_any` reads either kind of file: an ishm crossing CSV (first line
``# ishm-crossing``) through :func:`ishm.io.native.read_crossing`, anything
else as a logger export with the given column map or, if none is given, with a
sidecar next to it: ``<file name>.toml`` (``dewesoft.csv.toml``),
``<stem>.toml`` (``dewesoft.toml``) or ``<stem>.ishm.toml``.

Detection (nothing to edit in the export)
-----------------------------------------
* Encoding: UTF-8 (with or without BOM), UTF-16 with BOM, else Latin-1.
* Delimiter: tab, ``;`` or ``,`` — the first that splits the last rows of the
  file consistently into two or more fields.
* Decimal comma: with ``;`` or tab delimiters, numbers written as ``1,234``.
* Header: the last non-numeric row (two or more fields) right above the first
  numeric row; everything above it is preamble (catman, Dewesoft).  If that row
  holds only units (``s``, ``g``, …) the row above it holds the names.
* Units: the bracketed suffix of a header — ``Time (s)``, ``AI 1 [g]``,
  ``Acceleration z (m/s^2)``, ``(mm/s2)``, ``[m/s²]``, ``[ms]`` — converted to
  SI (g = 9.80665 m/s²).  A map ``units`` key overrides it.
* Time: seconds or other time units; ISO 8601 timestamps
  (``2024-05-03 10:15:02.125``) or times of day, counted in s from the first
  sample; or a sample-index column with ``fs_hz``.  The crossing needs uniform
  sampling: intervals within 1 % of the median interval (and no drift of more
  than half an interval from the uniform grid) are taken as uniform at
  fs = 1/median interval (times rounded to their written digits, e.g.
  0.000416/0.000417 s at 2400 Hz, bias the median: then the least-squares
  interval is used if it meets the same limits, and the history says so); more irregular
  times are resampled linearly onto the median grid only with
  ``resample = true`` (recorded in the history, and warned), bridging gaps of
  at most 3 intervals.

Only the columns named in the map are read; the others are listed in
``extra["ignored_columns"]``.  Every problem raises
:class:`~ishm.errors.CrossingFormatError` with a one-line message naming the
file, the line or column, and the fix.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime as _dt
import math
import re
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ishm.crossing import BODIES, QUANTITY_UNITS, Channel, Crossing, TrainGeometry
from ishm.errors import CrossingFormatError, IshmError
from ishm.io.native import MAGIC, FORMAT_VERSION, is_native, parse_native, read_crossing

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "ChannelSpec", "ColumnMap", "load_column_map", "read_export", "read_any", "read_many", "find_sidecar",
    "STANDARD_GRAVITY_M_S2", "split_header", "unit_factor",
]

#: Standard gravity, m/s² (1 g).
STANDARD_GRAVITY_M_S2 = 9.80665

# factor to the SI unit (km/h for speeds) of each known unit, by kind
_UNITS = {
    "acceleration": {"m/s2": 1.0, "mm/s2": 1e-3, "cm/s2": 1e-2, "g": STANDARD_GRAVITY_M_S2,
                     "mg": 1e-3 * STANDARD_GRAVITY_M_S2},
    "velocity": {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2},
    "displacement": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6},
    "force": {"n": 1.0, "kn": 1e3},
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "min": 60.0, "h": 3600.0},
    "speed": {"km/h": 1.0, "m/s": 3.6},
    "position": {"m": 1.0, "km": 1e3},
}
_SHOWN = {"n": "N", "kn": "kN"}
_ALL_UNITS = {u for table in _UNITS.values() for u in table}

_MAP_KEYS = ("time_column", "time_index", "time_units", "fs_hz", "speed_kmh", "speed_column", "speed_units",
             "max_speed_variation", "entry_time_s", "position_column", "position_units", "bridge_start_m",
             "span_m", "train", "train_file", "direction", "resample", "delimiter", "decimal", "channels")
_CHANNEL_KEYS = ("body", "index", "position", "offset_m", "units", "quantity", "name")
_DELIMITERS = {"\t": "tab", ";": "';'", ",": "','"}
_DELIMITER_NAMES = {"tab": "\t", "\\t": "\t", "\t": "\t", ";": ";", ",": ",", "semicolon": ";", "comma": ","}

_NUMBER = re.compile(r"[+-]?(?:\d+(?:[.,]\d*)?|[.,]\d+)(?:[eE][+-]?\d+)?\Z")
_DECIMAL_COMMA = re.compile(r"[+-]?\d*,\d+(?:[eE][+-]?\d+)?\Z")
_DATETIME = re.compile(r"\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}(?::\d{2}(?:[.,]\d+)?)?(?:Z|[+-]\d{2}:?\d{2})?\Z")
_TIME_OF_DAY = re.compile(r"\d{1,2}:\d{2}:\d{2}(?:[.,]\d+)?\Z")
_MISSING = {"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity",
            "na", "n/a", "#n/a", "null", "none"}
_HEADER_UNIT = re.compile(r"^(?P<name>.*?)\s*(?:\((?P<u1>[^()\[\]]*)\)|\[(?P<u2>[^()\[\]]*)\])\s*$")

_JITTER_LIMIT = 0.01       # of the median interval
_DRIFT_LIMIT = 0.5         # of the median interval
_GAP_LIMIT = 3.0           # longest interval resampling bridges, in median intervals


# =============================================================================== units
def _canonical_unit(text: str) -> str:
    u = str(text).strip().replace("µ", "u").replace("μ", "u").replace("²", "2").replace("**", "^")
    u = "".join(u.split()).replace("^", "").replace("·", "").replace("*", "").lower()
    u = re.sub(r"sec\b|sec(?=\d|/|$)", "s", u)
    u = re.sub(r"^(m|mm|cm)/s/s$", r"\1/s2", u)
    u = re.sub(r"^(m|mm|cm)s-2$", r"\1/s2", u)
    u = re.sub(r"^(m|mm|cm|km)s-1$", r"\1/s", u)
    if u in ("kmh", "kph", "km/hr", "kmh-1"):
        u = "km/h"
    return u


def _shown(unit: str) -> str:
    return _SHOWN.get(unit, unit)


def unit_factor(unit: str, kind: str) -> float:
    """Factor from ``unit`` to the SI unit of ``kind`` (km/h for ``"speed"``).

    Parameters
    ----------
    unit : str
        Unit as written, e.g. ``"g"``, ``"m/s^2"``, ``"mm/s²"``, ``"ms"``.
    kind : str
        ``acceleration``, ``velocity``, ``displacement``, ``force``, ``time``,
        ``speed`` or ``position``.

    Raises
    ------
    KeyError
        If the unit is not one of that kind's known units.
    """
    return _UNITS[kind][_canonical_unit(unit)]


def _known(kind: str) -> str:
    return ", ".join(_shown(u) for u in _UNITS[kind])


def split_header(header: str) -> tuple:
    """Split a column header into its name and its bracketed unit.

    ``"AI 1/AI 1 (m/s2)"`` → ``("AI 1/AI 1", "m/s2")``; ``"Time [s]"`` →
    ``("Time", "s")``; ``"Speed"`` → ``("Speed", None)``.
    """
    h = " ".join(str(header).split())
    m = _HEADER_UNIT.match(h)
    if not m or not m.group("name"):
        return h, None
    unit = m.group("u1") if m.group("u1") is not None else m.group("u2")
    return m.group("name"), unit.strip()


# =============================================================================== map
def _bad_map(source, message: str) -> CrossingFormatError:
    where = f"column map {source}" if source else "column map"
    return CrossingFormatError(_one_line(f"{where}: {message}"))


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class ChannelSpec:
    """How one export column becomes a crossing channel.

    Parameters
    ----------
    column : str
        Column name in the export, without its unit (``"AI 1/AI 1"``) or the
        full header (``"AI 1/AI 1 (m/s2)"``).
    body : str
        One of :data:`ishm.crossing.BODIES`.
    index : int or None
        Body label number (bogie ``b<index>`` …); required for bogies.
    position : str or None
        Sensor label on the body (``"front"``, ``"rear"``, …).
    offset_m : float or None
        Sensor position, m, as in :class:`ishm.crossing.Channel`.
    units : str or None
        Units of the column, overriding the header's.
    quantity : str
        One of :data:`ishm.crossing.QUANTITY_UNITS`.
    name : str or None
        Channel name in the crossing; default ``b<index>_<position>`` for a
        bogie (``c…``, ``w…`` for car bodies and wheelsets), ``bridge_<position>``
        for the bridge, else the column name.
    """

    column: str
    body: str = "other"
    index: int | None = None
    position: str | None = None
    offset_m: float | None = None
    units: str | None = None
    quantity: str = "acceleration"
    name: str | None = None

    def __post_init__(self):
        src = None
        if not isinstance(self.column, str) or not self.column.strip():
            raise _bad_map(src, f"a channel's column {self.column!r} must be a non-empty string")
        what = f"channel {self.column!r}"
        if self.body not in BODIES:
            raise _bad_map(src, f"{what}: body = {self.body!r} is not one of {', '.join(BODIES)}")
        if self.index is not None and (isinstance(self.index, bool) or not isinstance(self.index, (int, np.integer))):
            raise _bad_map(src, f"{what}: index = {self.index!r} must be an integer (bogie b2 is index = 2)")
        if self.body == "bogie" and self.index is None:
            raise _bad_map(src, f"{what}: a bogie channel needs index = <bogie number> (b2 is index = 2)")
        for key in ("position", "units", "name"):
            v = getattr(self, key)
            if v is not None and (not isinstance(v, str) or not v.strip()):
                raise _bad_map(src, f"{what}: {key} = {v!r} must be a non-empty string")
        if self.offset_m is not None and not _is_number(self.offset_m):
            raise _bad_map(src, f"{what}: offset_m = {self.offset_m!r} must be a number in m")
        if self.quantity not in QUANTITY_UNITS:
            raise _bad_map(src, f"{what}: quantity = {self.quantity!r} is not one of {', '.join(QUANTITY_UNITS)}")
        if self.units is not None and self.quantity != "other":
            if _canonical_unit(self.units) not in _UNITS[self.quantity]:
                raise _bad_map(src, f"{what}: units = {self.units!r} is not a known {self.quantity} unit "
                                    f"({_known(self.quantity)})")
        if self.index is not None:
            object.__setattr__(self, "index", int(self.index))
        if self.offset_m is not None:
            object.__setattr__(self, "offset_m", float(self.offset_m))

    @property
    def channel_name(self) -> str:
        """Name of the channel in the crossing."""
        if self.name:
            return self.name
        prefix = {"bogie": "b", "carbody": "c", "wheelset": "w"}.get(self.body)
        if prefix and self.index is not None:
            return f"{prefix}{self.index}" + (f"_{self.position}" if self.position else "")
        if self.body == "bridge" and self.position:
            return f"bridge_{self.position}"
        return split_header(self.column)[0]

    def to_dict(self) -> dict:
        """JSON-ready dict of the set fields (without the column)."""
        return {k: getattr(self, k) for k in _CHANNEL_KEYS if getattr(self, k) is not None}

    @classmethod
    def from_option(cls, text: str) -> "ChannelSpec":
        """Parse a command-line channel: ``COLUMN=BODY[:INDEX[:POSITION[:OFFSET_M]]]``.

        ``"AI 1/AI 1=bogie:2:front:1.05"`` maps column ``AI 1/AI 1`` to the front
        sensor of bogie b2, 1.05 m ahead of its centre.
        """
        column, sep, spec = str(text).rpartition("=")
        if not sep or not column.strip() or not spec.strip():
            raise _bad_map(None, f"--channel {text!r} must read COLUMN=BODY[:INDEX[:POSITION[:OFFSET_M]]], "
                                 "e.g. 'AI 1/AI 1=bogie:2:front:1.05'")
        parts = [p.strip() for p in spec.split(":")]
        if len(parts) > 4:
            raise _bad_map(None, f"--channel {text!r}: at most BODY:INDEX:POSITION:OFFSET_M after '='")
        kwargs: dict = {"column": column.strip(), "body": parts[0]}
        try:
            if len(parts) > 1 and parts[1]:
                kwargs["index"] = int(parts[1])
            if len(parts) > 3 and parts[3]:
                kwargs["offset_m"] = float(parts[3])
        except ValueError:
            raise _bad_map(None, f"--channel {text!r}: INDEX must be an integer and OFFSET_M a number in m") from None
        if len(parts) > 2 and parts[2]:
            kwargs["position"] = parts[2]
        return cls(**kwargs)


@dataclass(frozen=True)
class ColumnMap:
    """What a logger export does not say: columns, speed, entry time, train.

    The TOML form is documented in the module docstring (:mod:`ishm.io.logger`);
    each key is a field of this class.

    Parameters
    ----------
    channels : tuple of ChannelSpec
        The columns to read as channels, in output order.
    time_column : str or None
        Column holding the time (s, ms, … from its header, or timestamps).
    time_index : str or None
        Column holding a sample index instead; needs ``fs_hz``.
    time_units : str or None
        Unit of the time column when its header gives none.
    fs_hz : float or None
        Sampling rate, Hz: required with ``time_index``; with ``time_column`` a
        cross-check of the rate found from the times (1 % tolerance).
    speed_kmh : float or None
        Constant train speed, km/h.
    speed_column : str or None
        Column holding the speed; its mean over the file is used.
    speed_units : str or None
        Unit of the speed column when its header gives none (``km/h``, ``m/s``).
    max_speed_variation : float
        Largest allowed (max − min)/mean of the speed column (0.05 = 5 %).
    entry_time_s : float or str or None
        Time at which the leading axle reaches the bridge, s, on the export's
        clock (seconds from the first sample for timestamps, or a timestamp).
    position_column : str or None
        Column holding the leading axle's position along the track.
    position_units : str or None
        Unit of the position column when its header gives none (``m``, ``km``).
    bridge_start_m : float or None
        Position of the bridge's first support on the same track coordinate, m.
    span_m : float or None
        Bridge span, m.
    train : str or TrainGeometry or None
        Train preset name (:data:`sim.train.TRAIN_PRESETS`) or a geometry.
    train_file : str or None
        Train TOML file (relative to the map's folder).
    direction : str or None
        ``forward`` (bogie b1 leads) or ``reverse`` (last bogie leads).
    resample : bool
        Allow linear resampling of irregular times onto a uniform grid.
    delimiter, decimal : str or None
        Override the detected delimiter (``,``, ``;``, ``tab``) and decimal
        sign (``.`` or ``,``).
    source : str or None
        Where the map came from (for messages); not compared.
    """

    channels: tuple = ()
    time_column: str | None = None
    time_index: str | None = None
    time_units: str | None = None
    fs_hz: float | None = None
    speed_kmh: float | None = None
    speed_column: str | None = None
    speed_units: str | None = None
    max_speed_variation: float = 0.05
    entry_time_s: float | str | None = None
    position_column: str | None = None
    position_units: str | None = None
    bridge_start_m: float | None = None
    span_m: float | None = None
    train: str | TrainGeometry | None = None
    train_file: str | None = None
    direction: str | None = None
    resample: bool = False
    delimiter: str | None = None
    decimal: str | None = None
    source: str | None = field(default=None, compare=False)

    def __post_init__(self):
        src = self.source
        chans = []
        for ch in tuple(self.channels):
            if isinstance(ch, ChannelSpec):
                chans.append(ch)
            else:
                raise _bad_map(src, f"channels must be ChannelSpec objects, not {type(ch).__name__}")
        cols = [" ".join(c.column.split()) for c in chans]
        dup = sorted({c for c in cols if cols.count(c) > 1})
        if dup:
            raise _bad_map(src, f"column(s) {dup} are mapped twice; map each column once")
        object.__setattr__(self, "channels", tuple(chans))
        for key in ("time_column", "time_index", "time_units", "speed_column", "speed_units", "position_column",
                    "position_units", "train_file", "direction"):
            v = getattr(self, key)
            if v is not None and (not isinstance(v, str) or not v.strip()):
                raise _bad_map(src, f"{key} = {v!r} must be a non-empty string")
        for key, positive in (("fs_hz", True), ("speed_kmh", True), ("span_m", True), ("bridge_start_m", False),
                              ("max_speed_variation", True)):
            v = getattr(self, key)
            if v is None:
                continue
            if not _is_number(v) or (positive and not v > 0):
                raise _bad_map(src, f"{key} = {v!r} must be a {'positive ' if positive else ''}number")
            object.__setattr__(self, key, float(v))
        e = self.entry_time_s
        if isinstance(e, (_dt.datetime, _dt.time)):
            object.__setattr__(self, "entry_time_s", e.isoformat(sep=" ") if isinstance(e, _dt.datetime)
                               else e.isoformat())
        elif e is not None and not isinstance(e, str):
            if not _is_number(e):
                raise _bad_map(src, f"entry_time_s = {e!r} must be a time in s (or a timestamp)")
            object.__setattr__(self, "entry_time_s", float(e))
        if isinstance(self.entry_time_s, str) and not (_DATETIME.match(self.entry_time_s.strip())
                                                       or _TIME_OF_DAY.match(self.entry_time_s.strip())):
            raise _bad_map(src, f"entry_time_s = {self.entry_time_s!r} must be a time in s or an ISO 8601 "
                                "timestamp like '2024-05-03 10:15:04.525'")
        if self.train is not None and not isinstance(self.train, (str, TrainGeometry)):
            raise _bad_map(src, f"train = {self.train!r} must be a train preset name")
        if not isinstance(self.resample, bool):
            raise _bad_map(src, f"resample = {self.resample!r} must be true or false")
        if self.direction is not None and self.direction not in ("forward", "reverse"):
            raise _bad_map(src, f"direction = {self.direction!r} must be 'forward' (bogie b1 leads) or 'reverse'")
        if self.delimiter is not None:
            if self.delimiter not in _DELIMITER_NAMES:
                raise _bad_map(src, f"delimiter = {self.delimiter!r} must be ',', ';' or 'tab'")
            object.__setattr__(self, "delimiter", _DELIMITER_NAMES[self.delimiter])
        if self.decimal is not None and self.decimal not in (".", ","):
            raise _bad_map(src, f"decimal = {self.decimal!r} must be '.' or ','")
        for a, b in (("time_column", "time_index"), ("speed_kmh", "speed_column"), ("train", "train_file"),
                     ("entry_time_s", "position_column")):
            if getattr(self, a) is not None and getattr(self, b) is not None:
                raise _bad_map(src, f"give {a} or {b}, not both")
        if self.time_index is not None and self.fs_hz is None:
            raise _bad_map(src, "time_index needs fs_hz (the sampling rate in Hz)")
        if (self.position_column is None) != (self.bridge_start_m is None):
            raise _bad_map(src, "position_column and bridge_start_m go together: give both or neither")
        for key, kind in (("time_units", "time"), ("speed_units", "speed"), ("position_units", "position")):
            v = getattr(self, key)
            if v is not None and _canonical_unit(v) not in _UNITS[kind]:
                raise _bad_map(src, f"{key} = {v!r} is not one of {_known(kind)}")

    # ------------------------------------------------------------------ building
    @classmethod
    def from_dict(cls, spec: Mapping, *, source: str | None = None) -> "ColumnMap":
        """Build a map from the TOML schema (a dict as read by :mod:`tomllib`)."""
        if not isinstance(spec, Mapping):
            raise _bad_map(source, "must be a table of keys (see ishm.io.logger)")
        unknown = sorted(set(spec) - set(_MAP_KEYS))
        if unknown:
            raise _bad_map(source, f"unknown key(s) {unknown}; valid keys are {', '.join(_MAP_KEYS)}")
        kwargs = {k: v for k, v in spec.items() if k != "channels"}
        raw = spec.get("channels", {})
        chans = []
        if isinstance(raw, Mapping):
            items = list(raw.items())
        elif isinstance(raw, (list, tuple)):
            items = [(None, c) for c in raw]
        else:
            raise _bad_map(source, "channels must be tables [channels.\"COLUMN\"]")
        for column, entry in items:
            if isinstance(entry, ChannelSpec):
                chans.append(entry)
                continue
            if not isinstance(entry, Mapping):
                raise _bad_map(source, f"[channels.{column!r}] must be a table of body, index, position, …")
            entry = dict(entry)
            if column is None:
                column = entry.pop("column", None)
            bad = sorted(set(entry) - set(_CHANNEL_KEYS))
            if bad:
                raise _bad_map(source, f"[channels.{column!r}]: unknown key(s) {bad}; valid keys are "
                                       f"{', '.join(_CHANNEL_KEYS)}")
            try:
                chans.append(ChannelSpec(column=column, **entry))
            except CrossingFormatError as exc:
                raise _bad_map(source, str(exc).removeprefix("column map: ")) from None
        try:
            return cls(channels=tuple(chans), source=source, **kwargs)
        except CrossingFormatError:
            raise
        except TypeError as exc:  # pragma: no cover - guarded by the key check
            raise _bad_map(source, str(exc)) from None

    @classmethod
    def from_options(cls, *, map_file=None, time_column: str | None = None, time_index: str | None = None,
                     fs_hz: float | None = None, channel: Sequence[str] = (), speed=None, entry_time=None,
                     units: Sequence[str] = (), span_m: float | None = None, train: str | None = None,
                     direction: str | None = None, position_column: str | None = None,
                     bridge_start_m: float | None = None, resample: bool | None = None) -> "ColumnMap":
        """Build a map from command-line style options.

        Parameters
        ----------
        map_file : path or None
            ``--map FILE.toml``: start from this map; the other options override it.
        time_column, time_index : str or None
            ``--time-column``, ``--time-index`` (with ``--fs``).
        fs_hz : float or None
            ``--fs``, Hz.
        channel : sequence of str
            ``--channel COLUMN=BODY[:INDEX[:POSITION[:OFFSET_M]]]`` (repeatable),
            see :meth:`ChannelSpec.from_option`; replaces a map channel of the
            same column.
        speed : float or str or None
            ``--speed``: a number is km/h; anything else names the speed column.
        entry_time : float or str or None
            ``--entry-time``: s on the export's clock, or a timestamp.
        units : sequence of str
            ``--units UNIT`` (every channel) or ``--units COLUMN=UNIT`` (repeatable).
        span_m : float or None
            ``--span``, m.
        train : str or None
            ``--train``: a preset name, or a path ending in ``.toml`` (train file).
        direction, position_column, bridge_start_m, resample
            As the :class:`ColumnMap` fields.
        """
        base = load_column_map(map_file) if map_file is not None else cls()
        changes: dict = {}
        for key, value in (("time_column", time_column), ("time_index", time_index), ("fs_hz", fs_hz),
                           ("span_m", span_m), ("direction", direction), ("position_column", position_column),
                           ("bridge_start_m", bridge_start_m), ("resample", resample)):
            if value is not None:
                changes[key] = value
        if time_column is not None:
            changes["time_index"] = None
        if time_index is not None:
            changes["time_column"] = None
        if speed is not None:
            try:
                changes["speed_kmh"], changes["speed_column"] = float(speed), None
            except (TypeError, ValueError):
                changes["speed_kmh"], changes["speed_column"] = None, str(speed)
        if entry_time is not None:
            try:
                changes["entry_time_s"] = float(entry_time)
            except (TypeError, ValueError):
                changes["entry_time_s"] = str(entry_time)
            changes["position_column"], changes["bridge_start_m"] = None, None
        if position_column is not None:
            changes["entry_time_s"] = None
        if train is not None:
            if str(train).endswith(".toml") or Path(str(train)).is_file():
                changes["train_file"], changes["train"] = str(train), None
            else:
                changes["train"], changes["train_file"] = str(train), None
        chans = {" ".join(c.column.split()): c for c in base.channels}
        for text in channel:
            spec = ChannelSpec.from_option(text)
            chans[" ".join(spec.column.split())] = spec
        chans = list(chans.values())
        for text in units:
            column, sep, unit = str(text).rpartition("=")
            unit = unit.strip()
            targets = [k for k, c in enumerate(chans)
                       if not sep or " ".join(c.column.split()) == " ".join(column.split())]
            if sep and not targets:
                raise _bad_map(None, f"--units {text!r} names column {column!r}, which is not a mapped channel "
                                     f"({', '.join(c.column for c in chans) or 'none'})")
            for k in targets:
                chans[k] = _replace_spec(chans[k], units=unit)
        changes["channels"] = tuple(chans)
        source = base.source if map_file is not None else None
        merged = {f.name: getattr(base, f.name) for f in dataclasses.fields(cls)}
        merged.update(changes)
        merged["source"] = (source + " + options") if source else "command-line options"
        return cls(**merged)

    def to_dict(self) -> dict:
        """JSON-ready dict in the TOML schema (unset keys left out)."""
        out: dict = {}
        for f in dataclasses.fields(self):
            if f.name in ("channels", "source"):
                continue
            v = getattr(self, f.name)
            if v is None or (f.name == "resample" and v is False) or (f.name == "max_speed_variation" and v == 0.05):
                continue
            if isinstance(v, TrainGeometry):
                v = v.to_dict()
            if f.name == "delimiter":
                v = {"\t": "tab"}.get(v, v)
            out[f.name] = v
        out["channels"] = {c.column: c.to_dict() for c in self.channels}
        return out


def _replace_spec(spec: ChannelSpec, **changes) -> ChannelSpec:
    try:
        return dataclasses.replace(spec, **changes)
    except CrossingFormatError as exc:
        raise CrossingFormatError(_one_line(str(exc))) from None


def load_column_map(path) -> ColumnMap:
    """Read a column-map TOML file (schema in the :mod:`ishm.io.logger` docstring).

    Raises
    ------
    CrossingFormatError
        If the file is missing, not TOML, or has unknown or invalid keys.
    """
    path = Path(path)
    if path.is_dir():
        raise CrossingFormatError(f"column map {path} is a directory; give a TOML file")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise CrossingFormatError(f"column map {path}: no such file") from None
    except UnicodeDecodeError:
        raise CrossingFormatError(f"column map {path} is not UTF-8 text; save it as UTF-8") from None
    except OSError as exc:
        raise CrossingFormatError(_one_line(f"cannot read column map {path}: {exc.strerror}")) from None
    try:
        spec = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CrossingFormatError(_one_line(f"column map {path} is not valid TOML: {exc}")) from None
    return ColumnMap.from_dict(spec, source=str(path))


def _as_map(column_map) -> ColumnMap:
    if isinstance(column_map, ColumnMap):
        return column_map
    if isinstance(column_map, (str, Path)):
        return load_column_map(column_map)
    if isinstance(column_map, Mapping):
        return ColumnMap.from_dict(column_map)
    raise CrossingFormatError(
        f"column_map must be a ColumnMap, a TOML file path or a dict, not {type(column_map).__name__}"
    )


# =============================================================================== files
def find_sidecar(path) -> Path | None:
    """The column-map sidecar next to ``path``, or None.

    Looks for ``<name>.toml`` (``dewesoft.csv.toml``), ``<stem>.toml``
    (``dewesoft.toml``) and ``<stem>.ishm.toml``.  Two or more of them is an
    error (which one is meant is not clear).
    """
    path = Path(path)
    names = [path.name + ".toml", path.stem + ".toml", path.stem + ".ishm.toml"]
    found = []
    for n in dict.fromkeys(names):
        p = path.with_name(n)
        if p != path and p.is_file():
            found.append(p)
    if len(found) > 1:
        raise CrossingFormatError(
            f"{path}: several column-map sidecars next to it ({', '.join(p.name for p in found)}); "
            "keep one or give the map explicitly (--map FILE.toml)"
        )
    return found[0] if found else None


def _read_text(path: Path) -> str:
    if path.is_dir():
        raise CrossingFormatError(f"{path} is a directory, not a data-logger export; give one of the files inside it")
    if not path.exists():
        raise CrossingFormatError(f"{path}: no such file; check the path")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CrossingFormatError(_one_line(f"cannot read {path}: {exc.strerror or exc}")) from None
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        try:
            raw_text = raw.decode("utf-16")
        except UnicodeDecodeError:
            raise CrossingFormatError(f"{path} starts with a UTF-16 mark but is not UTF-16 text; "
                                      "export it again as text") from None
        if "\x00" in raw_text:
            raise CrossingFormatError(f"{path} looks binary (contains NUL characters); export the recording as text")
        text = raw_text
    else:
        if b"\x00" in raw:
            raise CrossingFormatError(
                f"{path} looks binary (contains NUL bytes); export the recording from the logger software "
                "as text (CSV or TXT)"
            )
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError:
            text = raw.decode("latin-1")
    text = text.lstrip("\ufeff")
    if not text.strip():
        raise CrossingFormatError(
            f"{path} is empty; a logger export needs a header row and at least two data rows"
        )
    return text


def _lines(text: str) -> list:
    if "\n" not in text and "\r" in text:
        return text.split("\r")
    return [line[:-1] if line.endswith("\r") else line for line in text.split("\n")]


def _split(line: str, delimiter: str, src: str, lineno: int) -> list:
    if '"' not in line:
        return [c.strip() for c in line.split(delimiter)]
    try:
        row = next(csv.reader([line], delimiter=delimiter, quotechar='"', skipinitialspace=True, strict=False), [])
    except csv.Error as exc:
        raise CrossingFormatError(_one_line(f"{src}, line {lineno}: cannot split the row ({exc})")) from None
    return [c.strip() for c in row]


def _numeric_cell(c: str) -> bool:
    return bool(_NUMBER.match(c) or _DATETIME.match(c) or _TIME_OF_DAY.match(c))


def _numeric_row(cells: list) -> bool:
    """True for a data-like row: most of its cells are numbers, timestamps or missing values.

    Some cells may be text (an event or status column); a header row has
    (almost) no numbers.
    """
    values = numeric = 0
    for c in cells:
        if _numeric_cell(c):
            values += 1
            numeric += 1
        elif not c or c.lower() in _MISSING:
            numeric += 1
    return values > 0 and numeric > 0.5 * len(cells)


def _detect_delimiter(lines: list, src: str) -> str:
    tail = [(k, ln) for k, ln in enumerate(lines) if ln.strip()][-50:]
    if not tail:
        raise CrossingFormatError(f"{src} is empty; a logger export needs a header row and at least two data rows")
    for d in ("\t", ";", ","):
        counts = [len(_split(ln, d, src, k + 1)) for k, ln in tail]
        values, freq = np.unique(counts, return_counts=True)
        mode = int(values[np.argmax(freq)])
        if mode >= 2 and freq.max() >= 0.8 * len(counts):
            return d
    raise CrossingFormatError(
        f"{src}: no delimiter found: the last rows do not split consistently into two or more columns at tab, ';' "
        "or ','; a logger export needs a time column and at least one channel column (or set delimiter in the map)"
    )


@dataclass
class _Table:
    source: str
    delimiter: str
    decimal: str
    header: list              # full header strings
    header_line: int          # 1-based line of the header row
    rows: list                # data rows (lists of cells)
    linenos: list             # 1-based line of each data row
    units_row: bool = False

    def column(self, j: int) -> list:
        return [r[j] for r in self.rows]


def _parse_table(text: str, src: str, cm: ColumnMap) -> _Table:
    lines = _lines(text)
    delimiter = cm.delimiter or _detect_delimiter(lines, src)
    rows, linenos = [], []
    for k, line in enumerate(lines):
        if line.strip():
            rows.append(_split(line, delimiter, src, k + 1))
            linenos.append(k + 1)
    header_at = _find_header(rows)
    if header_at is None:
        if rows and _numeric_row(rows[0]):
            raise CrossingFormatError(
                f"{src}: no header row: the file starts with numbers; a logger export needs a row of column "
                "names above the data"
            )
        raise CrossingFormatError(
            f"{src}: no data rows found under a header: no numeric row follows a row of column names "
            f"(split at {_DELIMITERS[delimiter]}); export the data with its header"
        )
    header = rows[header_at]
    units_row = False
    if header_at >= 1 and not _numeric_row(rows[header_at - 1]) and len(rows[header_at - 1]) == len(header) \
            and any(header) and all((not c) or _canonical_unit(c) in _ALL_UNITS for c in header):
        names = rows[header_at - 1]
        header = [f"{n} [{u}]" if u else n for n, u in zip(names, header)]
        units_row = True
    header = [" ".join(h.split()) for h in header]
    data, data_lines = rows[header_at + 1:], linenos[header_at + 1:]
    n = len(header)
    if data and all(len(r) == n + 1 and r[-1] == "" for r in data):
        data = [r[:-1] for r in data]          # a trailing delimiter on every data row
    for r, ln in zip(data, data_lines):
        if len(r) != n:
            raise CrossingFormatError(
                f"{src}, line {ln}: {len(r)} field(s) where the header (line {linenos[header_at]}) has {n}; "
                "repair or delete that row (ragged or truncated row)"
            )
    if len(data) < 2:
        raise CrossingFormatError(
            f"{src}: only {len(data)} data row under the header (line {linenos[header_at]}); "
            "a crossing needs at least 2 samples"
        )
    decimal = cm.decimal or _detect_decimal(data, delimiter)
    return _Table(src, delimiter, decimal, header, linenos[header_at], data, data_lines, units_row)


def _find_header(rows: list) -> int | None:
    """Index of the header row: the last non-numeric row above the block of numeric rows.

    Candidates are non-numeric rows of two or more fields followed by a numeric
    row.  The first candidate whose following rows (two or more, or up to the
    end of the file) are numeric with its number of fields wins; failing that,
    the first with one such row; failing that, the first candidate (whose
    ragged data is then reported).
    """
    cache: dict = {}

    def numeric(k: int) -> bool:
        if k not in cache:
            cache[k] = _numeric_row(rows[k])
        return cache[k]

    candidates = []
    for h in range(len(rows) - 1):
        if len(rows[h]) < 2 or numeric(h) or not numeric(h + 1):
            continue
        n = len(rows[h])
        run = 0
        while h + 1 + run < len(rows) and run < 2 and len(rows[h + 1 + run]) == n and numeric(h + 1 + run):
            run += 1
        to_end = h + 1 + run == len(rows)
        if run >= 2 or (run >= 1 and to_end):
            return h                     # the common case: stop scanning at the data block
        candidates.append((h, run))
    for h, run in candidates:
        if run >= 1:
            return h
    return candidates[0][0] if candidates else None


def _detect_decimal(rows: list, delimiter: str) -> str:
    if delimiter == ",":
        return "."
    for r in rows[:200] + rows[-200:]:
        for c in r:
            if _DECIMAL_COMMA.match(c):
                return ","
    return "."


# =============================================================================== columns
def _match(table: _Table, column: str, what: str) -> int:
    want = " ".join(str(column).split())
    full = [j for j, h in enumerate(table.header) if h == want]
    if len(full) == 1:
        return full[0]
    base = [j for j, h in enumerate(table.header) if split_header(h)[0] == want]
    hits = full or base
    if len(hits) == 1:
        return hits[0]
    if len(hits) > 1:
        raise CrossingFormatError(
            f"{table.source}: {what} {column!r} matches several columns ({', '.join(table.header[j] for j in hits)}); "
            "name the full header in the column map"
        )
    raise CrossingFormatError(_one_line(
        f"{table.source}: {what} {column!r} is not a column of this file; its columns are "
        f"{', '.join(repr(h) for h in table.header)} (header at line {table.header_line})"
    ))


def _unit_of(table: _Table, j: int, override: str | None, kind: str, key: str) -> tuple:
    """(canonical unit, factor to SI, unit as written) of column j."""
    written = override if override is not None else split_header(table.header[j])[1]
    if written is None or not written.strip():
        return None, None, None
    if kind == "other":
        return written, 1.0, written
    u = _canonical_unit(written)
    if u not in _UNITS[kind]:
        raise CrossingFormatError(_one_line(
            f"{table.source}, column {table.header[j]!r}: unknown {kind} unit {written!r}; known units are "
            f"{_known(kind)}; give {key} = \"…\" in the column map"
            + (" (or --units COLUMN=UNIT)" if key == "units" else "") + " to override it"
        ))
    return u, _UNITS[kind][u], written


def _floats(table: _Table, j: int) -> np.ndarray:
    cells = table.column(j)
    wrong = "." if table.decimal == "," else ","
    bad = next((k for k, c in enumerate(cells) if wrong in c), None)
    if bad is not None:
        raise CrossingFormatError(
            f"{table.source}, line {table.linenos[bad]}, column {table.header[j]!r}: {cells[bad]!r} mixes "
            f"decimal {'points' if wrong == '.' else 'commas'} into a file that uses decimal "
            f"{'commas' if wrong == '.' else 'points'}; repair that value (or set decimal in the map)"
        )
    if table.decimal == ",":
        cells = [c.replace(",", ".") for c in cells]
    try:
        values = np.array(cells, dtype=float)
    except (ValueError, OverflowError):
        for k, c in enumerate(cells):
            try:
                float(c)
            except (ValueError, OverflowError):
                what = "is empty" if not c else f"is {table.column(j)[k]!r}, not a number"
                raise CrossingFormatError(_one_line(
                    f"{table.source}, line {table.linenos[k]}, column {table.header[j]!r}: the cell {what}; "
                    "repair or delete that row"
                )) from None
        values = np.array([float(c) for c in cells])
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        k = int(bad[0])
        raise CrossingFormatError(
            f"{table.source}, line {table.linenos[k]}, column {table.header[j]!r}: the cell is "
            f"{table.column(j)[k]!r} (NaN or inf); repair or delete that row"
        )
    return values


def _timestamps_s(table: _Table, j: int) -> tuple:
    """Seconds from the first sample, and the first timestamp as written."""
    import pandas as pd

    raw = table.column(j)
    cells = [c.replace(",", ".") for c in raw]
    kind = _DATETIME if _DATETIME.match(cells[0]) else _TIME_OF_DAY
    bad = next((k for k, c in enumerate(cells) if not kind.match(c)), None)
    if bad is not None:
        raise CrossingFormatError(_one_line(
            f"{table.source}, line {table.linenos[bad]}, column {table.header[j]!r}: {raw[bad]!r} is not a "
            f"timestamp like the first row's {raw[0]!r}; repair or delete that row"
        ))
    try:
        if kind is _DATETIME:
            kw = {"format": "ISO8601"} if int(pd.__version__.split(".")[0]) >= 2 else {}
            stamps = pd.to_datetime(pd.Series(cells), utc=True, errors="coerce", **kw)
        else:
            stamps = pd.to_timedelta(pd.Series(cells), errors="coerce")
        missing = stamps.isna().to_numpy()
        seconds = None if missing.any() else (stamps - stamps.iloc[0]).dt.total_seconds().to_numpy(dtype=float)
    except (ValueError, OverflowError, TypeError) as exc:
        raise CrossingFormatError(_one_line(
            f"{table.source}, column {table.header[j]!r}: cannot read the timestamps ({exc}); repair them"
        )) from None
    if seconds is None:
        k = int(np.flatnonzero(missing)[0])
        raise CrossingFormatError(
            f"{table.source}, line {table.linenos[k]}, column {table.header[j]!r}: {raw[k]!r} is not a "
            "valid timestamp; repair or delete that row"
        )
    return seconds, raw[0]


# =============================================================================== time axis
def _check_increasing(times: np.ndarray, table: _Table, j: int | None) -> None:
    d = np.diff(times)
    bad = np.flatnonzero(~(d > 0))
    if bad.size:
        k = int(bad[0])
        what = "repeats the time of" if d[k] == 0 else "is earlier than"
        col = f", column {table.header[j]!r}" if j is not None else ""
        cells = table.column(j) if j is not None else None
        shown = f" ({cells[k + 1]!r} after {cells[k]!r})" if cells else ""
        raise CrossingFormatError(
            f"{table.source}, line {table.linenos[k + 1]}{col}: the time {what} line {table.linenos[k]}{shown}; "
            "times must strictly increase: remove duplicated rows or sort the file"
        )


def _fit(times: np.ndarray, step: float) -> tuple:
    """Largest interval deviation (relative to ``step``) and largest distance (in steps) from the uniform grid."""
    d = np.diff(times)
    jitter = float(np.max(np.abs(d - step)) / step)
    drift = float(np.max(np.abs(times - (times[0] + step * np.arange(times.size)))) / step)
    return jitter, drift


# =============================================================================== train
def _train_geometry(cm: ColumnMap, src: str, notes: list, warn: list):
    if cm.train is None and cm.train_file is None:
        return None
    direction = cm.direction
    if direction is None:
        direction = "forward"
        msg = ("column map gives no direction: assumed 'forward' (bogie b1 leads); set direction = 'forward' "
               "or 'reverse' in the map")
        notes.append(msg)
        warn.append(msg)
    if isinstance(cm.train, TrainGeometry):
        return cm.train
    from ishm.trains import train_geometry

    try:
        if cm.train is not None:
            return train_geometry(cm.train, direction=direction)
        path = Path(cm.train_file)
        if not path.is_absolute() and cm.source and Path(cm.source).is_file():
            path = Path(cm.source).parent / path
        if path.suffix.lower() != ".toml":
            raise IshmError(f"train_file {path} must be a .toml train file")
        return train_geometry(str(path), direction=direction)
    except IshmError as exc:
        raise CrossingFormatError(_one_line(f"{src}: {exc}")) from None


# =============================================================================== reading
def read_export(path, column_map) -> Crossing:
    """Read a data-logger export (CSV/TXT table) as a :class:`~ishm.crossing.Crossing`.

    Parameters
    ----------
    path : str or Path
        The export, as the logger software wrote it.
    column_map : ColumnMap or str or Path or dict
        Which columns are which channels, plus speed, entry time, span and
        train (see the :mod:`ishm.io.logger` docstring); a path is read with
        :func:`load_column_map`.

    Returns
    -------
    Crossing
        Samples in SI units (m/s² for accelerations), uniformly sampled at
        fs_hz = 1/median interval (see the module docstring); ``history`` says how the file was read and
        ``extra`` holds the source file, detected format, ignored columns and
        the column map.

    Raises
    ------
    CrossingFormatError
        One-line message naming the file, the line or column, and the fix.

    Warns
    -----
    UserWarning
        When an assumption was made (time in s without a unit, no direction)
        or the times were resampled (``resample = true``).
    """
    try:
        crossing, warn = _read_export(Path(path), _as_map(column_map))
    except CrossingFormatError as exc:
        raise _flattened(exc) from None
    for msg in warn:
        warnings.warn(msg, stacklevel=2)
    return crossing


def read_any(path, column_map=None) -> Crossing:
    """Read an ishm crossing CSV or a data-logger export.

    Parameters
    ----------
    path : str or Path
    column_map : ColumnMap or str or Path or dict or None
        For a logger export; ``None`` uses a sidecar next to the file
        (:func:`find_sidecar`).  Ignored for a crossing CSV.

    Raises
    ------
    CrossingFormatError
        For a logger export without a column map (the message says how to give
        one), and for every problem :func:`read_export` reports.
    """
    try:
        crossing, warn = _read_any(Path(path), column_map)
    except CrossingFormatError as exc:
        raise _flattened(exc) from None
    for msg in warn:
        warnings.warn(msg, stacklevel=2)
    return crossing


def read_many(paths, column_map=None) -> list:
    """:func:`read_any` for several files, parsed in parallel; the first bad file (in order) raises."""
    from ishm._threads import thread_map

    def guarded(path):
        try:
            return _read_any(Path(path), column_map), None
        except CrossingFormatError as exc:
            return None, _flattened(exc)

    out = []
    for result, exc in thread_map(guarded, paths):
        if exc is not None:                       # the good files before it have had their warnings
            raise exc from None
        crossing, warn = result
        for msg in warn:
            warnings.warn(msg, stacklevel=2)
        out.append(crossing)
    return out


def _flattened(exc: CrossingFormatError) -> CrossingFormatError:
    """The same error, guaranteed on one line."""
    return exc if "\n" not in str(exc) and "\r" not in str(exc) else CrossingFormatError(_one_line(str(exc)))


def _read_any(path: Path, column_map) -> tuple:
    if path.suffix == ".npz" and path.is_file():
        return read_crossing(path), []
    text = _read_text(path)
    if is_native(text):
        return parse_native(text, source=str(path)), []
    if column_map is None:
        sidecar = find_sidecar(path)
        if sidecar is None:
            raise CrossingFormatError(
                f"{path} is not an ishm crossing CSV (its first line is not '# {MAGIC} {FORMAT_VERSION}'); to read it "
                "as a data-logger export give a column map: --time-column, --channel, --speed, --entry-time and "
                f"--units, or --map FILE.toml (or put {path.name}.toml, {path.stem}.toml or {path.stem}.ishm.toml "
                "next to it)"
            )
        cm = load_column_map(sidecar)
    else:
        cm = _as_map(column_map)
    return _read_export(path, cm, text=text)


def _read_export(path: Path, cm: ColumnMap, text: str | None = None) -> tuple:
    src = str(path)
    if text is None:
        text = _read_text(path)
    if is_native(text):
        raise CrossingFormatError(f"{src} is an ishm crossing CSV, not a logger export; read it with read_crossing "
                                  "or read_any")
    mapname = cm.source or "the column map"
    if not cm.channels:
        raise CrossingFormatError(
            f"{src}: {mapname} names no channel; add [channels.\"COLUMN\"] tables with body, index and position "
            "(or --channel 'COLUMN=bogie:2:front')"
        )
    if cm.time_column is None and cm.time_index is None:
        raise CrossingFormatError(
            f"{src}: {mapname} names no time column; give time_column = \"…\" (--time-column), or "
            "time_index = \"…\" with fs_hz"
        )
    if cm.speed_kmh is None and cm.speed_column is None:
        raise CrossingFormatError(
            f"{src}: {mapname} gives no train speed; give speed_kmh = … (--speed KMH) or speed_column = \"…\""
        )
    if cm.entry_time_s is None and cm.position_column is None:
        raise CrossingFormatError(
            f"{src}: {mapname} gives no entry time; give entry_time_s = … (--entry-time S), or position_column "
            "and bridge_start_m"
        )
    notes: list = []
    warn: list = []
    table = _parse_table(text, src, cm)
    used: list = []

    # ------------------------------------------------------------------ time
    if cm.time_column is not None:
        jt = _match(table, cm.time_column, "time column")
        used.append(jt)
        first = table.rows[0][jt]
        if _DATETIME.match(first) or _TIME_OF_DAY.match(first):
            if cm.time_units is not None:
                raise CrossingFormatError(f"{src}, column {table.header[jt]!r}: time_units is given but the column "
                                          "holds timestamps; remove time_units")
            times, origin = _timestamps_s(table, jt)
            t0 = 0.0
            notes.append(f"time from timestamps in column {table.header[jt]!r}, in s from the first sample ({origin})")
            time_origin = origin
        else:
            values = _floats(table, jt)
            u, factor, written = _unit_of(table, jt, cm.time_units, "time", "time_units")
            if u is None:
                factor = 1.0
                msg = (f"time column {table.header[jt]!r} of {path.name} gives no unit: assumed seconds; "
                       "set time_units in the column map")
                notes.append(msg)
                warn.append(msg)
            elif factor != 1.0:
                notes.append(f"time column {table.header[jt]!r} converted from {written} to s")
            times = values * factor
            t0 = float(times[0])
            time_origin = None
        _check_increasing(times, table, jt)
    else:
        jt = _match(table, cm.time_index, "time index column")
        used.append(jt)
        idx = _floats(table, jt)
        if np.any(idx != np.round(idx)):
            k = int(np.flatnonzero(idx != np.round(idx))[0])
            raise CrossingFormatError(
                f"{src}, line {table.linenos[k]}, column {table.header[jt]!r}: sample index {table.rows[k][jt]!r} "
                "is not a whole number; use time_column for times"
            )
        times = idx / cm.fs_hz
        _check_increasing(times, table, jt)
        t0 = float(times[0])
        time_origin = None
        notes.append(f"time from sample index column {table.header[jt]!r} at fs_hz = {cm.fs_hz:g} Hz")

    if not np.all(np.isfinite(times)) or not np.isfinite(times[-1] - times[0]):
        raise CrossingFormatError(f"{src}, column {table.header[jt]!r}: the times are too large to use; "
                                  "check the time column and its unit")
    med = float(np.median(np.diff(times)))
    jitter, drift = _fit(times, med)
    step, uniform = med, jitter < _JITTER_LIMIT and drift <= _DRIFT_LIMIT
    if not uniform:
        # Times rounded to the written digits (0.000416/0.000417 s at 2400 Hz) bias the median; the
        # least-squares slope of time against sample number is then the record's interval.
        k = np.arange(times.size) - 0.5 * (times.size - 1)
        mean = float(np.dot(k, times - times.mean()) / np.dot(k, k))
        j_mean, d_mean = _fit(times, mean) if mean > 0 else (np.inf, np.inf)
        if j_mean < _JITTER_LIMIT and d_mean <= _DRIFT_LIMIT:
            step, uniform, jitter, drift = mean, True, j_mean, d_mean
            notes.append(f"the written times are rounded (intervals {np.min(np.diff(times)):.6g} to "
                         f"{np.max(np.diff(times)):.6g} s): interval {mean:.9g} s from a least-squares fit of the "
                         f"times, as the median {med:.6g} s drifts from them")
    # rounded to 12 digits: removes the float noise of decimal times, far below any jitter
    fs = float(f"{1.0 / step:.12g}")
    if cm.time_index is not None and abs(fs / cm.fs_hz - 1.0) > 1e-9:
        notes.append(f"the sample index steps by {cm.fs_hz * step:.6g}: the data rate is {fs:.9g} Hz, "
                     f"not fs_hz = {cm.fs_hz:g} Hz")
    if cm.time_column is not None and cm.fs_hz is not None and abs(fs / cm.fs_hz - 1.0) > 0.01:
        raise CrossingFormatError(
            f"{src}, column {table.header[jt]!r}: the times give a sampling rate of {fs:.6g} Hz but fs_hz = "
            f"{cm.fs_hz:g} Hz in {mapname}; fix fs_hz or remove it"
        )
    resampled = False
    if uniform:
        if jitter > 1e-6:
            notes.append(f"sampling intervals vary by up to {100 * jitter:.3g} % of {step:.6g} s: "
                         f"taken as uniform at {fs:.9g} Hz")
        grid = None
    elif not cm.resample:
        k = int(np.argmax(np.abs(np.diff(times) - med)))
        raise CrossingFormatError(
            f"{src}, line {table.linenos[k + 1]}: the sampling is irregular (interval {times[k + 1] - times[k]:.6g} s "
            f"where the median is {med:.6g} s; up to {100 * jitter:.3g} % jitter, {drift:.3g} intervals of drift, "
            f"the limits are {100 * _JITTER_LIMIT:g} % and {_DRIFT_LIMIT:g}); set resample = true in {mapname} "
            "to resample linearly onto a uniform grid (or, if the times are only rounded, use time_index with fs_hz)"
        )
    else:
        dmax = float(np.max(np.diff(times)))
        if dmax > _GAP_LIMIT * med:
            k = int(np.argmax(np.diff(times)))
            raise CrossingFormatError(
                f"{src}, line {table.linenos[k + 1]}: a gap of {dmax:.6g} s after line {table.linenos[k]} "
                f"({dmax / med:.3g} median intervals of {med:.6g} s); resampling bridges at most "
                f"{_GAP_LIMIT:g} intervals: cut the file at the gap"
            )
        n_grid = int(math.floor((times[-1] - times[0]) / med + 1e-9)) + 1
        grid = times[0] + med * np.arange(n_grid)
        resampled = True
        msg = (f"{path.name}: irregular sampling (intervals {np.min(np.diff(times)):.6g} to "
               f"{np.max(np.diff(times)):.6g} s, median {med:.6g} s) resampled linearly onto a uniform grid at "
               f"{fs:.9g} Hz ({times.size} -> {n_grid} samples), as resample = true asks")
        notes.append(msg)
        warn.append(msg)

    # ------------------------------------------------------------------ channels
    geometry = _train_geometry(cm, src, notes, warn)
    columns, channels = [], []
    for spec in cm.channels:
        j = _match(table, spec.column, "channel")
        if j in used:
            raise CrossingFormatError(f"{src}: column {table.header[j]!r} is mapped twice (as the time and as a "
                                      "channel, or as two channels); map it once")
        used.append(j)
        if spec.body == "bogie" and geometry is not None and spec.index not in geometry.bogies:
            raise CrossingFormatError(_one_line(
                f"{src}: channel {spec.column!r} is on bogie b{spec.index}, which train {geometry.name or ''} does "
                f"not have (its bogies are {', '.join(f'b{b}' for b in sorted(geometry.bogies)) or 'none'}): a "
                "channel that names no bogie cannot be windowed; fix index in the column map"
            ))
        if spec.body == "wheelset" and geometry is not None and spec.index is not None \
                and not 1 <= spec.index <= geometry.n_axles:
            raise CrossingFormatError(
                f"{src}: channel {spec.column!r} is on wheelset w{spec.index}, but the train has "
                f"{geometry.n_axles} wheelsets; fix index in the column map"
            )
        values = _floats(table, j)
        u, factor, written = _unit_of(table, j, spec.units, spec.quantity, "units")
        if u is None and spec.quantity != "other":
            raise CrossingFormatError(_one_line(
                f"{src}, column {table.header[j]!r}: the header gives no unit; give units = \"…\" for this channel "
                f"in the column map (or --units COLUMN=UNIT): {spec.quantity} units are {_known(spec.quantity)}"
            ))
        if factor not in (None, 1.0):
            values = values * factor
            notes.append(f"column {table.header[j]!r} converted from {written} to "
                         f"{QUANTITY_UNITS[spec.quantity]} (x {factor:.9g})")
        columns.append(values)
        units = QUANTITY_UNITS[spec.quantity]
        channels.append(Channel(spec.channel_name, spec.body, spec.index, spec.position, spec.offset_m,
                                spec.quantity, units))
    names = [c.name for c in channels]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise CrossingFormatError(f"{src}: channel name(s) {dup} given to two columns in {mapname}; give each "
                                  "channel its own position or name")

    extra: dict = {}
    # ------------------------------------------------------------------ speed
    if cm.speed_column is not None:
        js = _match(table, cm.speed_column, "speed column")
        used.append(js)
        u, factor, written = _unit_of(table, js, cm.speed_units, "speed", "speed_units")
        if u is None:
            raise CrossingFormatError(
                f"{src}, column {table.header[js]!r}: the header gives no speed unit; set speed_units = \"km/h\" "
                "or \"m/s\" in the column map"
            )
        speeds = _floats(table, js) * factor
        mean = float(np.mean(speeds))
        if not mean > 0:
            raise CrossingFormatError(f"{src}, column {table.header[js]!r}: the mean speed is {mean:.4g} km/h; "
                                      "the train must move (speed > 0)")
        spread = float((np.max(speeds) - np.min(speeds)) / mean)
        if spread > cm.max_speed_variation:
            raise CrossingFormatError(
                f"{src}, column {table.header[js]!r}: the speed varies from {np.min(speeds):.4g} to "
                f"{np.max(speeds):.4g} km/h ({100 * spread:.3g} % of its mean {mean:.4g} km/h), more than the "
                f"{100 * cm.max_speed_variation:g} % allowed: the windowing assumes a constant speed; cut the file "
                "to the bridge passage or raise max_speed_variation"
            )
        speed_kmh = mean
        extra.update(speed_kmh_min=float(np.min(speeds)), speed_kmh_max=float(np.max(speeds)),
                     speed_kmh_std=float(np.std(speeds)))
        notes.append(f"speed {mean:.6g} km/h: mean of column {table.header[js]!r} "
                     f"(spread {100 * spread:.3g} % of the mean)")
    else:
        speed_kmh = cm.speed_kmh

    # ------------------------------------------------------------------ entry time
    if cm.position_column is not None:
        jp = _match(table, cm.position_column, "position column")
        used.append(jp)
        u, factor, written = _unit_of(table, jp, cm.position_units, "position", "position_units")
        if u is None:
            raise CrossingFormatError(
                f"{src}, column {table.header[jp]!r}: the header gives no position unit; set position_units = "
                "\"m\" or \"km\" in the column map"
            )
        pos = _floats(table, jp) * factor
        entry = _reach_time(times, pos - cm.bridge_start_m)
        if entry is None:
            raise CrossingFormatError(
                f"{src}, column {table.header[jp]!r}: the position runs from {np.min(pos):.6g} to {np.max(pos):.6g} m "
                f"and never reaches bridge_start_m = {cm.bridge_start_m:g} m; check bridge_start_m or the file"
            )
        notes.append(f"entry time {entry:.6g} s: where column {table.header[jp]!r} reaches "
                     f"bridge_start_m = {cm.bridge_start_m:g} m (interpolated)")
    elif isinstance(cm.entry_time_s, str):
        entry = _entry_from_stamp(cm, table, jt if cm.time_column is not None else None, time_origin, src)
    else:
        entry = cm.entry_time_s

    # ------------------------------------------------------------------ assemble
    data = np.column_stack(columns)
    if grid is not None:
        data = np.column_stack([np.interp(grid, times, col) for col in columns])
    ignored = [h for j, h in enumerate(table.header) if j not in used]
    delim_name = {"\t": "tab"}.get(table.delimiter, table.delimiter)
    shown_delim = _DELIMITERS[table.delimiter] if table.delimiter in _DELIMITERS else repr(table.delimiter)
    extra.update(
        source="logger-export",
        source_file=path.name,
        export_format={"delimiter": delim_name, "decimal": table.decimal, "header_line": table.header_line,
                       "preamble_lines": table.header_line - 1 - (1 if table.units_row else 0),
                       "units_row": table.units_row, "rows": len(table.rows)},
        ignored_columns=ignored,
        column_map=cm.to_dict(),
        time_jitter=jitter,
        resampled=resampled,
    )
    if time_origin is not None:
        extra["time_origin"] = time_origin
    with_map = f"column map {cm.source}" if cm.source else "a column map"
    history = (f"read from logger export {path.name} (delimiter {shown_delim}, decimal '{table.decimal}', header at "
               f"line {table.header_line}) with {with_map}",) + tuple(notes)
    try:
        crossing = Crossing(
            data=data, fs_hz=fs, channels=tuple(channels), t0_s=t0, speed_kmh=speed_kmh, entry_time_s=entry,
            span_m=cm.span_m, direction=cm.direction or ("forward" if geometry is not None else None),
            train=geometry, history=history, extra=extra,
        )
    except IshmError as exc:
        raise CrossingFormatError(_one_line(f"{src}: {exc}")) from None
    return crossing, warn


def _reach_time(times: np.ndarray, rel: np.ndarray) -> float | None:
    """First time at which ``rel`` (position − bridge start) reaches 0, linearly interpolated."""
    if rel[0] == 0:
        return float(times[0])
    s = np.sign(rel)
    k = np.flatnonzero((s[:-1] != s[1:]) & (s[1:] != 0) | (s[1:] == 0))
    if k.size == 0:
        return None
    k = int(k[0])
    if rel[k + 1] == 0:
        return float(times[k + 1])
    frac = rel[k] / (rel[k] - rel[k + 1])
    return float(times[k] + frac * (times[k + 1] - times[k]))


def _entry_from_stamp(cm: ColumnMap, table: _Table, jt: int | None, origin, src: str) -> float:
    """Entry time in s from the first sample, for an entry time given as a timestamp."""
    import pandas as pd

    if jt is None or origin is None:
        raise CrossingFormatError(
            f"{src}: entry_time_s = {cm.entry_time_s!r} is a timestamp but the time column does not hold "
            "timestamps; give entry_time_s in s"
        )
    text = cm.entry_time_s.strip().replace(",", ".")
    first = origin.replace(",", ".")
    try:
        if _DATETIME.match(first) and _DATETIME.match(text):
            a, b = pd.to_datetime([text, first], utc=True)
        elif _TIME_OF_DAY.match(first) and _TIME_OF_DAY.match(text):
            a, b = pd.to_timedelta([text, first])
        else:
            raise ValueError("give it in the same form as the time column")
        return float((a - b).total_seconds())
    except (ValueError, TypeError, OverflowError) as exc:
        raise CrossingFormatError(_one_line(
            f"{src}: entry_time_s = {cm.entry_time_s!r} cannot be compared with the time column's first "
            f"timestamp {origin!r} ({exc}); give it in the same form or in s"
        )) from None
