"""Read a logger export as a crossing: detect its layout, read time, channels, speed and entry, assemble."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ishm.crossing import Crossing
from ishm.errors import CrossingFormatError, IshmError
from ishm.io.exports.channels import read_channels
from ishm.io.exports.columnmap import ColumnMap, as_column_map
from ishm.io.exports.detect import parse_table, read_text
from ishm.io.exports.messages import ReadLog, flattened, one_line
from ishm.io.exports.runinfo import read_entry_time, read_speed, train_geometry
from ishm.io.exports.speedprofile import read_speed_profile
from ishm.io.exports.table import Table
from ishm.io.exports.timebase import TimeBase, read_timebase
from ishm.io.native import is_native

__all__ = ["read_export", "read_export_quietly"]


def read_export(path, column_map) -> Crossing:
    """Read a data-logger export (CSV/TXT table) as a :class:`~ishm.crossing.Crossing`.

    Parameters
    ----------
    path : str or Path
        The export, as the logger software wrote it.
    column_map : ColumnMap or str or Path or dict
        Which columns are which channels, plus speed, entry time, span and
        train (see the :mod:`ishm.io.exports` docstring); a path is read with
        :func:`~ishm.io.exports.columnmap.load_column_map`.

    Returns
    -------
    Crossing
        Samples in SI units (m/s² for accelerations), uniformly sampled at
        fs_hz = 1/median interval (see :mod:`ishm.io.exports.timebase`);
        ``history`` says how the file was read and ``extra`` holds the source
        file, detected format, ignored columns and the column map.  A speed
        column that varies gives a ``speed_profile``
        (:mod:`ishm.io.exports.speedprofile`).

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
        crossing, warned = read_export_quietly(Path(path), as_column_map(column_map))
    except CrossingFormatError as exc:
        raise flattened(exc) from None
    for msg in warned:
        warnings.warn(msg, stacklevel=2)
    return crossing


def read_export_quietly(path: Path, cm: ColumnMap, text: str | None = None) -> tuple:
    """:func:`read_export` without warning: (crossing, the warnings' messages).

    ``text`` is the export's decoded text when the caller has read it already.
    """
    src = str(path)
    if text is None:
        text = read_text(path)
    if is_native(text):
        raise CrossingFormatError(f"{src} is an ishm crossing CSV, not a logger export; read it with read_crossing "
                                  "or read_any")
    _check_map_complete(cm, src)
    log = ReadLog()
    table = parse_table(text, src, cm.delimiter, cm.decimal)
    timebase = read_timebase(table, cm, path, log)
    geometry = train_geometry(cm, src, log)
    columns, values, channels = read_channels(table, cm, geometry, [timebase.column], log)
    speed = read_speed(table, cm, log)
    entry_s, position_column = read_entry_time(table, cm, timebase, log)
    speed_kmh, profile = read_speed_profile(speed, timebase, entry_s, cm.span_m, geometry, src, log)
    used = {timebase.column, *columns, speed.column, position_column}
    data = np.column_stack(values)
    if timebase.resampled:
        data = np.column_stack([np.interp(timebase.grid_s, timebase.times_s, v) for v in values])
    extra = dict(speed.extra or {})
    extra.update(_export_extra(path, table, cm, timebase, used))
    try:
        crossing = Crossing(
            data=data, fs_hz=timebase.fs_hz, channels=tuple(channels), t0_s=timebase.t0_s, speed_kmh=speed_kmh,
            entry_time_s=entry_s, span_m=cm.span_m,
            direction=cm.direction or ("forward" if geometry is not None else None), train=geometry,
            history=(_read_note(path, table, cm),) + tuple(log.notes), extra=extra, speed_profile=profile,
        )
    except IshmError as exc:
        raise CrossingFormatError(one_line(f"{src}: {exc}")) from None
    return crossing, log.warnings


def _check_map_complete(cm: ColumnMap, src: str) -> None:
    """Refuse a map that lacks what every export needs: channels, time, speed, entry time."""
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


def _export_extra(path: Path, table: Table, cm: ColumnMap, timebase: TimeBase, used: set) -> dict:
    """The crossing's ``extra`` for an export: source, detected format, ignored columns, map, timing."""
    extra = dict(
        source="logger-export",
        source_file=path.name,
        export_format={"delimiter": {"\t": "tab"}.get(table.delimiter, table.delimiter), "decimal": table.decimal,
                       "header_line": table.header_line,
                       "preamble_lines": table.header_line - 1 - (1 if table.units_row else 0),
                       "units_row": table.units_row, "rows": len(table.rows)},
        ignored_columns=[h for j, h in enumerate(table.header) if j not in used],
        column_map=cm.to_dict(),
        time_jitter=timebase.jitter,
        resampled=timebase.resampled,
    )
    if timebase.origin is not None:
        extra["time_origin"] = timebase.origin
    return extra


def _read_note(path: Path, table: Table, cm: ColumnMap) -> str:
    """The first history line: which file, how it was split, with which map."""
    with_map = f"column map {cm.source}" if cm.source else "a column map"
    return (f"read from logger export {path.name} (delimiter {table.delimiter_shown}, decimal '{table.decimal}', "
            f"header at line {table.header_line}) with {with_map}")
