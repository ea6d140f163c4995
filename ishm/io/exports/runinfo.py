"""What an export says about its run: the train, its speed, and when it reaches the bridge.

Each comes from the column map — a constant or a column of the export (a speed
column, read as its mean when it varies by at most
:data:`CONSTANT_SPEED_SPREAD` and kept for a speed profile otherwise
(:mod:`~ishm.io.exports.speedprofile`), a position column crossed with the
bridge's start, an entry time given as a timestamp).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ishm.crossing import TrainGeometry
from ishm.errors import CrossingFormatError, IshmError
from ishm.io.exports.cells import DATETIME, TIME_OF_DAY
from ishm.io.exports.columnmap import ColumnMap
from ishm.io.exports.messages import ReadLog, one_line
from ishm.io.exports.table import Table
from ishm.io.exports.timebase import TimeBase

__all__ = ["CONSTANT_SPEED_SPREAD", "Speed", "read_entry_time", "read_speed", "train_geometry"]

#: Largest (max − min)/mean of a speed column read as its mean speed (0.01 = 1 %): below it, reading
#: each sample at the mean speed misplaces it by well under a metre over a few hundred metres of
#: track, and the crossing stays the simple constant-speed case (no speed profile).
CONSTANT_SPEED_SPREAD = 0.01


def train_geometry(cm: ColumnMap, src: str, log: ReadLog) -> TrainGeometry | None:
    """The train the map names (a preset, a train file or a geometry), in its direction; None without one."""
    if cm.train is None and cm.train_file is None:
        return None
    direction = cm.direction
    if direction is None:
        direction = "forward"
        log.assume("column map gives no direction: assumed 'forward' (bogie b1 leads); set direction = 'forward' "
                   "or 'reverse' in the map")
    if isinstance(cm.train, TrainGeometry):
        return cm.train
    from ishm.trains import train_geometry as named_train_geometry

    try:
        if cm.train is not None:
            return named_train_geometry(cm.train, direction=direction)
        path = Path(cm.train_file)
        if not path.is_absolute() and cm.source and Path(cm.source).is_file():
            path = Path(cm.source).parent / path
        if path.suffix.lower() != ".toml":
            raise IshmError(f"train_file {path} must be a .toml train file")
        return named_train_geometry(str(path), direction=direction)
    except IshmError as exc:
        raise CrossingFormatError(one_line(f"{src}: {exc}")) from None


@dataclass(frozen=True)
class Speed:
    """The train speed of an export.

    Attributes
    ----------
    kmh : float
        Speed, km/h: the map's constant or the speed column's mean.
    column : int or None
        Index of the speed column, None for a constant.
    extra : dict
        ``speed_kmh_min``, ``speed_kmh_max``, ``speed_kmh_std`` of a speed column, km/h.
    name : str or None
        Header of the speed column, None for a constant.
    values_kmh : ndarray or None
        The speed column, km/h, one value per row, when it varies by more than
        :data:`CONSTANT_SPEED_SPREAD` (to be read as a speed profile); None
        for a speed read as constant.
    """

    kmh: float | None
    column: int | None = None
    extra: dict | None = None
    name: str | None = None
    values_kmh: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def varies(self) -> bool:
        """True if the speed is to be read as a speed profile."""
        return self.values_kmh is not None


def _column_in_units(table: Table, column: str, units: str | None, kind: str, choices: str) -> tuple:
    """(index, values in km/h for ``kind="speed"`` or m for ``"position"``) of a column whose unit must be given."""
    j = table.find(column, f"{kind} column")
    u, factor, _ = table.unit_of(j, units, kind, f"{kind}_units")
    if u is None:
        raise CrossingFormatError(
            f"{table.source}, column {table.header[j]!r}: the header gives no {kind} unit; set {kind}_units = "
            f"{choices} in the column map"
        )
    return j, table.floats(j) * factor


def read_speed(table: Table, cm: ColumnMap, log: ReadLog) -> Speed:
    """The map's constant speed, or its speed column (km/h): its mean, and its values if they vary.

    A column whose (max − min)/mean is at most :data:`CONSTANT_SPEED_SPREAD`
    is read as its mean (noted in the history); up to
    ``cm.max_speed_variation`` its values are kept for a speed profile;
    beyond, or with a negative value, the file is refused.
    """
    if cm.speed_column is None:
        return Speed(cm.speed_kmh)
    src = table.source
    j, speeds = _column_in_units(table, cm.speed_column, cm.speed_units, "speed", '"km/h" or "m/s"')
    _refuse_negative(table, j, speeds)
    mean = float(np.mean(speeds))
    if not mean > 0:
        raise CrossingFormatError(f"{src}, column {table.header[j]!r}: the mean speed is {mean:.4g} km/h; "
                                  "the train must move (speed > 0)")
    low, high = float(np.min(speeds)), float(np.max(speeds))
    spread = (high - low) / mean
    if spread > cm.max_speed_variation:
        limit = 100 * _identify_limit()
        raise CrossingFormatError(
            f"{src}, column {table.header[j]!r}: the speed varies from {low:.4g} to {high:.4g} km/h "
            f"({100 * spread:.3g} % of its mean {mean:.4g} km/h), more than the "
            f"{100 * cm.max_speed_variation:g} % allowed: ishm identify reads a changing speed up to {limit:g} % "
            f"of the mean; cut the file to the bridge passage (or raise max_speed_variation, which identify "
            f"will still refuse beyond {limit:g} %)"
        )
    extra = dict(speed_kmh_min=low, speed_kmh_max=high, speed_kmh_std=float(np.std(speeds)))
    if spread > CONSTANT_SPEED_SPREAD:
        return Speed(mean, j, extra, table.header[j], speeds)
    log.note(f"speed {mean:.6g} km/h: mean of column {table.header[j]!r} (spread {100 * spread:.3g} % of the mean)")
    return Speed(mean, j, extra)


def _refuse_negative(table: Table, j: int, speeds_kmh: np.ndarray) -> None:
    """Refuse a speed column with a negative value: the train must run forwards."""
    bad = np.flatnonzero(speeds_kmh < 0)
    if bad.size:
        k = int(bad[0])
        raise CrossingFormatError(
            f"{table.source}, line {table.linenos[k]}, column {table.header[j]!r}: the speed {speeds_kmh[k]:.4g} km/h "
            "is negative; the train must run forwards over the record: repair that row, or give a constant "
            "speed_kmh"
        )


def _identify_limit() -> float:
    """The largest speed variation ``ishm identify`` takes, (max − min)/mean (imported only to say it)."""
    from ishm.identification.validate import MAX_SPEED_VARIATION

    return MAX_SPEED_VARIATION


def read_entry_time(table: Table, cm: ColumnMap, timebase: TimeBase, log: ReadLog) -> tuple:
    """(entry time in s on the export's clock, index of the position column or None).

    From the map's ``entry_time_s`` (s, or a timestamp compared with the time
    column's first), or where the position column reaches ``bridge_start_m``.
    """
    if cm.position_column is not None:
        return _entry_from_position(table, cm, timebase, log)
    if isinstance(cm.entry_time_s, str):
        return _entry_from_stamp(cm, timebase.origin, table.source), None
    return cm.entry_time_s, None


def _entry_from_position(table: Table, cm: ColumnMap, timebase: TimeBase, log: ReadLog) -> tuple:
    src = table.source
    j, pos = _column_in_units(table, cm.position_column, cm.position_units, "position", '"m" or "km"')
    entry = _reach_time(timebase.times_s, pos - cm.bridge_start_m)
    if entry is None:
        raise CrossingFormatError(
            f"{src}, column {table.header[j]!r}: the position runs from {np.min(pos):.6g} to {np.max(pos):.6g} m "
            f"and never reaches bridge_start_m = {cm.bridge_start_m:g} m; check bridge_start_m or the file"
        )
    log.note(f"entry time {entry:.6g} s: where column {table.header[j]!r} reaches "
             f"bridge_start_m = {cm.bridge_start_m:g} m (interpolated)")
    return entry, j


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


def _entry_from_stamp(cm: ColumnMap, origin: str | None, src: str) -> float:
    """Entry time in s from the first sample, for an entry time given as a timestamp."""
    import pandas as pd

    if origin is None:
        raise CrossingFormatError(
            f"{src}: entry_time_s = {cm.entry_time_s!r} is a timestamp but the time column does not hold "
            "timestamps; give entry_time_s in s"
        )
    text = cm.entry_time_s.strip().replace(",", ".")
    first = origin.replace(",", ".")
    try:
        if DATETIME.match(first) and DATETIME.match(text):
            a, b = pd.to_datetime([text, first], utc=True)
        elif TIME_OF_DAY.match(first) and TIME_OF_DAY.match(text):
            a, b = pd.to_timedelta([text, first])
        else:
            raise ValueError("give it in the same form as the time column")
        return float((a - b).total_seconds())
    except (ValueError, TypeError, OverflowError) as exc:
        raise CrossingFormatError(one_line(
            f"{src}: entry_time_s = {cm.entry_time_s!r} cannot be compared with the time column's first "
            f"timestamp {origin!r} ({exc}); give it in the same form or in s"
        )) from None

