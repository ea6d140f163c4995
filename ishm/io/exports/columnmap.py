"""The column map: what a logger export does not say (which column is which sensor, speed, entry, train).

Read from a TOML file (:func:`load_column_map`, schema in :mod:`ishm.io.exports`),
a dict (:meth:`ColumnMap.from_dict`) or command-line options
(:meth:`ColumnMap.from_options`).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ishm.crossing import TrainGeometry
from ishm.errors import CrossingFormatError
from ishm.io.exports.cells import DATETIME, TIME_OF_DAY
from ishm.io.exports.channelspec import CHANNEL_KEYS, ChannelSpec, is_number
from ishm.io.exports.messages import bad_map, one_line, shown
from ishm.io.exports.units import is_unit, known_units

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["MAP_KEYS", "ColumnMap", "as_column_map", "load_column_map"]

#: The top-level keys of a column map.
MAP_KEYS = ("time_column", "time_index", "time_units", "fs_hz", "speed_kmh", "speed_column", "speed_units",
            "max_speed_variation", "entry_time_s", "position_column", "position_units", "bridge_start_m",
            "span_m", "train", "train_file", "direction", "resample", "delimiter", "decimal", "channels")
_DELIMITER_NAMES = {"tab": "\t", "\\t": "\t", "\t": "\t", ";": ";", ",": ",", "semicolon": ";", "comma": ","}


@dataclass(frozen=True)
class ColumnMap:
    """What a logger export does not say: columns, speed, entry time, train.

    The TOML form is documented in the module docstring (:mod:`ishm.io.exports`);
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
        Column holding the speed: read as its mean over the file when it
        varies little, else as a speed profile (:mod:`ishm.io.exports.runinfo`).
    speed_units : str or None
        Unit of the speed column when its header gives none (``km/h``, ``m/s``).
    max_speed_variation : float
        Largest allowed (max − min)/mean of the speed column (0.10 = 10 %,
        the most ``ishm identify`` takes:
        :data:`ishm.identification.validate.MAX_SPEED_VARIATION`).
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
    max_speed_variation: float = 0.10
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
                raise bad_map(src, f"channels must be ChannelSpec objects, not {type(ch).__name__}")
        cols = [" ".join(c.column.split()) for c in chans]
        dup = sorted({c for c in cols if cols.count(c) > 1})
        if dup:
            raise bad_map(src, f"column(s) {dup} are mapped twice; map each column once")
        object.__setattr__(self, "channels", tuple(chans))
        for key in ("time_column", "time_index", "time_units", "speed_column", "speed_units", "position_column",
                    "position_units", "train_file", "direction"):
            v = getattr(self, key)
            if v is not None and (not isinstance(v, str) or not v.strip()):
                raise bad_map(src, f"{key} = {shown(v)} must be a non-empty string")
        for key, positive in (("fs_hz", True), ("speed_kmh", True), ("span_m", True), ("bridge_start_m", False),
                              ("max_speed_variation", True)):
            v = getattr(self, key)
            if v is None:
                continue
            if not is_number(v) or (positive and not v > 0):
                raise bad_map(src, f"{key} = {shown(v)} must be a {'positive ' if positive else ''}number")
            object.__setattr__(self, key, float(v))
        e = self.entry_time_s
        if isinstance(e, (_dt.datetime, _dt.time)):
            object.__setattr__(self, "entry_time_s", e.isoformat(sep=" ") if isinstance(e, _dt.datetime)
                               else e.isoformat())
        elif e is not None and not isinstance(e, str):
            if not is_number(e):
                raise bad_map(src, f"entry_time_s = {shown(e)} must be a time in s (or a timestamp)")
            object.__setattr__(self, "entry_time_s", float(e))
        if isinstance(self.entry_time_s, str) and not (DATETIME.match(self.entry_time_s.strip())
                                                       or TIME_OF_DAY.match(self.entry_time_s.strip())):
            raise bad_map(src, f"entry_time_s = {shown(self.entry_time_s)} must be a time in s or an ISO 8601 "
                               "timestamp like '2024-05-03 10:15:04.525'")
        if self.train is not None and not isinstance(self.train, (str, TrainGeometry)):
            raise bad_map(src, f"train = {shown(self.train)} must be a train preset name")
        if not isinstance(self.resample, (bool, np.bool_)):
            raise bad_map(src, f"resample = {shown(self.resample)} must be true or false")
        object.__setattr__(self, "resample", bool(self.resample))
        if self.direction is not None and self.direction not in ("forward", "reverse"):
            raise bad_map(src, f"direction = {shown(self.direction)} must be 'forward' (bogie b1 leads) or 'reverse'")
        if self.delimiter is not None:
            if self.delimiter not in _DELIMITER_NAMES:
                raise bad_map(src, f"delimiter = {shown(self.delimiter)} must be ',', ';' or 'tab'")
            object.__setattr__(self, "delimiter", _DELIMITER_NAMES[self.delimiter])
        if self.decimal is not None and self.decimal not in (".", ","):
            raise bad_map(src, f"decimal = {shown(self.decimal)} must be '.' or ','")
        for a, b in (("time_column", "time_index"), ("speed_kmh", "speed_column"), ("train", "train_file"),
                     ("entry_time_s", "position_column")):
            if getattr(self, a) is not None and getattr(self, b) is not None:
                raise bad_map(src, f"give {a} or {b}, not both")
        if self.time_index is not None and self.fs_hz is None:
            raise bad_map(src, "time_index needs fs_hz (the sampling rate in Hz)")
        if (self.position_column is None) != (self.bridge_start_m is None):
            raise bad_map(src, "position_column and bridge_start_m go together: give both or neither")
        for key, kind in (("time_units", "time"), ("speed_units", "speed"), ("position_units", "position")):
            v = getattr(self, key)
            if v is not None and not is_unit(v, kind):
                raise bad_map(src, f"{key} = {shown(v)} is not one of {known_units(kind)}")

    # ------------------------------------------------------------------ building
    @classmethod
    def from_dict(cls, spec: Mapping, *, source: str | None = None) -> "ColumnMap":
        """Build a map from the TOML schema (a dict as read by :mod:`tomllib`)."""
        if not isinstance(spec, Mapping):
            raise bad_map(source, "must be a table of keys (see ishm.io.exports)")
        unknown = sorted(set(spec) - set(MAP_KEYS))
        if unknown:
            raise bad_map(source, f"unknown key(s) {unknown}; valid keys are {', '.join(MAP_KEYS)}")
        kwargs = {k: v for k, v in spec.items() if k != "channels"}
        raw = spec.get("channels", {})
        chans = []
        if isinstance(raw, Mapping):
            items = list(raw.items())
        elif isinstance(raw, (list, tuple)):
            items = [(None, c) for c in raw]
        else:
            raise bad_map(source, "channels must be tables [channels.\"COLUMN\"]")
        for column, entry in items:
            if isinstance(entry, ChannelSpec):
                chans.append(entry)
                continue
            if not isinstance(entry, Mapping):
                raise bad_map(source, f"[channels.{column!r}] must be a table of body, index, position, …")
            entry = dict(entry)
            if column is None:
                column = entry.pop("column", None)
            bad = sorted(set(entry) - set(CHANNEL_KEYS))
            if bad:
                raise bad_map(source, f"[channels.{column!r}]: unknown key(s) {bad}; valid keys are "
                                      f"{', '.join(CHANNEL_KEYS)}")
            try:
                chans.append(ChannelSpec(column=column, **entry))
            except CrossingFormatError as exc:
                raise bad_map(source, str(exc).removeprefix("column map: ")) from None
        try:
            return cls(channels=tuple(chans), source=source, **kwargs)
        except CrossingFormatError:
            raise
        except TypeError as exc:  # pragma: no cover - guarded by the key check
            raise bad_map(source, str(exc)) from None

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
        changes["channels"] = _option_channels(base.channels, channel, units)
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
            if v is None or (f.name in ("resample", "max_speed_variation") and v == f.default):
                continue
            if isinstance(v, TrainGeometry):
                v = v.to_dict()
            if f.name == "delimiter":
                v = {"\t": "tab"}.get(v, v)
            out[f.name] = v
        out["channels"] = {c.column: c.to_dict() for c in self.channels}
        return out


def _option_channels(channels: tuple, channel: Sequence[str], units: Sequence[str]) -> tuple:
    """A map's channels with the ``--channel`` options (replacing the same column) and ``--units`` applied."""
    chans = {" ".join(c.column.split()): c for c in channels}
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
            raise bad_map(None, f"--units {text!r} names column {column!r}, which is not a mapped channel "
                                f"({', '.join(c.column for c in chans) or 'none'})")
        for k in targets:
            chans[k] = _replace_spec(chans[k], units=unit)
    return tuple(chans)


def _replace_spec(spec: ChannelSpec, **changes) -> ChannelSpec:
    try:
        return dataclasses.replace(spec, **changes)
    except CrossingFormatError as exc:
        raise CrossingFormatError(one_line(str(exc))) from None


def load_column_map(path) -> ColumnMap:
    """Read a column-map TOML file (schema in the :mod:`ishm.io.exports` docstring).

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
        raise CrossingFormatError(one_line(f"cannot read column map {path}: {exc.strerror}")) from None
    try:
        spec = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CrossingFormatError(one_line(f"column map {path} is not valid TOML: {exc}")) from None
    return ColumnMap.from_dict(spec, source=str(path))


def as_column_map(column_map) -> ColumnMap:
    """``column_map`` as a :class:`ColumnMap`: a map itself, a TOML file path, or a dict in the TOML schema."""
    if isinstance(column_map, ColumnMap):
        return column_map
    if isinstance(column_map, (str, Path)):
        return load_column_map(column_map)
    if isinstance(column_map, Mapping):
        return ColumnMap.from_dict(column_map)
    raise CrossingFormatError(
        f"column_map must be a ColumnMap, a TOML file path or a dict, not {type(column_map).__name__}"
    )

