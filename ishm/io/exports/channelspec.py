"""How one export column becomes a crossing channel (a column map's ``[channels."COLUMN"]`` table)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ishm.crossing import BODIES, QUANTITY_UNITS
from ishm.io.exports.messages import bad_map, shown
from ishm.io.exports.units import is_unit, known_units, split_header

__all__ = ["CHANNEL_KEYS", "ChannelSpec", "is_number"]

#: The keys of a ``[channels."COLUMN"]`` table.
CHANNEL_KEYS = ("body", "index", "position", "offset_m", "units", "quantity", "name")


def is_number(v) -> bool:
    """True for a finite int or float, Python or numpy (not a bool)."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and math.isfinite(v)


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
            raise bad_map(src, f"a channel's column {self.column!r} must be a non-empty string")
        what = f"channel {self.column!r}"
        if self.body not in BODIES:
            raise bad_map(src, f"{what}: body = {shown(self.body)} is not one of {', '.join(BODIES)}")
        if self.index is not None and (isinstance(self.index, bool) or not isinstance(self.index, (int, np.integer))):
            raise bad_map(src, f"{what}: index = {shown(self.index)} must be an integer (bogie b2 is index = 2)")
        if self.body == "bogie" and self.index is None:
            raise bad_map(src, f"{what}: a bogie channel needs index = <bogie number> (b2 is index = 2)")
        for key in ("position", "units", "name"):
            v = getattr(self, key)
            if v is not None and (not isinstance(v, str) or not v.strip()):
                raise bad_map(src, f"{what}: {key} = {shown(v)} must be a non-empty string")
        if self.offset_m is not None and not is_number(self.offset_m):
            raise bad_map(src, f"{what}: offset_m = {shown(self.offset_m)} must be a number in m")
        if self.quantity not in QUANTITY_UNITS:
            raise bad_map(src, f"{what}: quantity = {shown(self.quantity)} is not one of {', '.join(QUANTITY_UNITS)}")
        if self.units is not None and self.quantity != "other":
            if not is_unit(self.units, self.quantity):
                raise bad_map(src, f"{what}: units = {shown(self.units)} is not a known {self.quantity} unit "
                                   f"({known_units(self.quantity)})")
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
        return {k: getattr(self, k) for k in CHANNEL_KEYS if getattr(self, k) is not None}

    @classmethod
    def from_option(cls, text: str) -> "ChannelSpec":
        """Parse a command-line channel: ``COLUMN=BODY[:INDEX[:POSITION[:OFFSET_M]]]``.

        ``"AI 1/AI 1=bogie:2:front:1.05"`` maps column ``AI 1/AI 1`` to the front
        sensor of bogie b2, 1.05 m ahead of its centre.
        """
        column, sep, spec = str(text).rpartition("=")
        if not sep or not column.strip() or not spec.strip():
            raise bad_map(None, f"--channel {text!r} must read COLUMN=BODY[:INDEX[:POSITION[:OFFSET_M]]], "
                                "e.g. 'AI 1/AI 1=bogie:2:front:1.05'")
        parts = [p.strip() for p in spec.split(":")]
        if len(parts) > 4:
            raise bad_map(None, f"--channel {text!r}: at most BODY:INDEX:POSITION:OFFSET_M after '='")
        kwargs: dict = {"column": column.strip(), "body": parts[0]}
        try:
            if len(parts) > 1 and parts[1]:
                kwargs["index"] = int(parts[1])
            if len(parts) > 3 and parts[3]:
                kwargs["offset_m"] = float(parts[3])
        except ValueError:
            raise bad_map(None, f"--channel {text!r}: INDEX must be an integer and OFFSET_M a number in m") from None
        if len(parts) > 2 and parts[2]:
            kwargs["position"] = parts[2]
        return cls(**kwargs)


