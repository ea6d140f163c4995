"""The channels of an export: the mapped columns, checked against the train and converted to SI units."""

from __future__ import annotations

import numpy as np

from ishm.crossing import QUANTITY_UNITS, Channel, TrainGeometry
from ishm.errors import CrossingFormatError
from ishm.io.exports.channelspec import ChannelSpec
from ishm.io.exports.columnmap import ColumnMap
from ishm.io.exports.messages import ReadLog, one_line
from ishm.io.exports.table import Table
from ishm.io.exports.units import known_units

__all__ = ["read_channels"]


def read_channels(table: Table, cm: ColumnMap, geometry: TrainGeometry | None, taken: list,
                  log: ReadLog) -> tuple:
    """Read the map's channel columns.

    Parameters
    ----------
    table : Table
    cm : ColumnMap
    geometry : TrainGeometry or None
        The train, to check the bogie and wheelset numbers against.
    taken : list of int
        Columns already read (the time column): mapping one again is an error.
    log : ReadLog

    Returns
    -------
    (columns, values, channels)
        The column indices, the samples of each in SI units (m/s² for
        accelerations), and the crossing channels.
    """
    columns, values, channels = [], [], []
    for spec in cm.channels:
        j = table.find(spec.column, "channel")
        if j in taken or j in columns:
            raise CrossingFormatError(f"{table.source}: column {table.header[j]!r} is mapped twice (as the time and "
                                      "as a channel, or as two channels); map it once")
        _check_body(spec, geometry, table.source)
        columns.append(j)
        values.append(_si_values(table, j, spec, log))
        channels.append(Channel(spec.channel_name, spec.body, spec.index, spec.position, spec.offset_m,
                                spec.quantity, QUANTITY_UNITS[spec.quantity]))
    names = [c.name for c in channels]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise CrossingFormatError(f"{table.source}: channel name(s) {dup} given to two columns in "
                                  f"{cm.source or 'the column map'}; give each channel its own position or name")
    return columns, values, channels


def _check_body(spec: ChannelSpec, geometry: TrainGeometry | None, src: str) -> None:
    """Refuse a bogie or wheelset number the train does not have."""
    if geometry is None:
        return
    if spec.body == "bogie" and spec.index not in geometry.bogies:
        raise CrossingFormatError(one_line(
            f"{src}: channel {spec.column!r} is on bogie b{spec.index}, which train {geometry.name or ''} does "
            f"not have (its bogies are {', '.join(f'b{b}' for b in sorted(geometry.bogies)) or 'none'}): a "
            "channel that names no bogie cannot be windowed; fix index in the column map"
        ))
    if spec.body == "wheelset" and spec.index is not None and not 1 <= spec.index <= geometry.n_axles:
        raise CrossingFormatError(
            f"{src}: channel {spec.column!r} is on wheelset w{spec.index}, but the train has "
            f"{geometry.n_axles} wheelsets; fix index in the column map"
        )


def _si_values(table: Table, j: int, spec: ChannelSpec, log: ReadLog) -> np.ndarray:
    """Column ``j`` in the SI unit of the channel's quantity (the map's unit or the header's)."""
    values = table.floats(j)
    u, factor, written = table.unit_of(j, spec.units, spec.quantity, "units")
    if u is None and spec.quantity != "other":
        raise CrossingFormatError(one_line(
            f"{table.source}, column {table.header[j]!r}: the header gives no unit; give units = \"…\" for this "
            f"channel in the column map (or --units COLUMN=UNIT): {spec.quantity} units are "
            f"{known_units(spec.quantity)}"
        ))
    if factor not in (None, 1.0):
        values = values * factor
        log.note(f"column {table.header[j]!r} converted from {written} to "
                 f"{QUANTITY_UNITS[spec.quantity]} (x {factor:.9g})")
    return values
