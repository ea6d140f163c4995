"""Units of export columns: the bracketed suffix of a header, and its factor to SI."""

from __future__ import annotations

import re

__all__ = ["STANDARD_GRAVITY_M_S2", "UNITS", "ALL_UNITS", "canonical_unit", "is_unit", "known_units",
           "split_header", "unit_factor"]

#: Standard gravity, m/s² (1 g).
STANDARD_GRAVITY_M_S2 = 9.80665

#: Factor to the SI unit (km/h for speeds) of each known unit, by kind.
UNITS = {
    "acceleration": {"m/s2": 1.0, "mm/s2": 1e-3, "cm/s2": 1e-2, "g": STANDARD_GRAVITY_M_S2,
                     "mg": 1e-3 * STANDARD_GRAVITY_M_S2},
    "velocity": {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2},
    "displacement": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6},
    "force": {"n": 1.0, "kn": 1e3},
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "min": 60.0, "h": 3600.0},
    "speed": {"km/h": 1.0, "m/s": 3.6},
    "position": {"m": 1.0, "km": 1e3},
}
#: Every known unit of every kind, canonical form.
ALL_UNITS = {u for table in UNITS.values() for u in table}

_SHOWN = {"n": "N", "kn": "kN"}
_HEADER_UNIT = re.compile(r"^(?P<name>.*?)\s*(?:\((?P<u1>[^()\[\]]*)\)|\[(?P<u2>[^()\[\]]*)\])\s*$")


def canonical_unit(text: str) -> str:
    """The unit as the tables spell it: ``"m/s^2"``, ``"m/s²"``, ``"m s-2"`` → ``"m/s2"``."""
    u = str(text).strip().replace("µ", "u").replace("μ", "u").replace("²", "2").replace("**", "^")
    u = "".join(u.split()).replace("^", "").replace("·", "").replace("*", "").lower()
    u = re.sub(r"sec\b|sec(?=\d|/|$)", "s", u)
    u = re.sub(r"^(m|mm|cm)/s/s$", r"\1/s2", u)
    u = re.sub(r"^(m|mm|cm)s-2$", r"\1/s2", u)
    u = re.sub(r"^(m|mm|cm|km)s-1$", r"\1/s", u)
    if u in ("kmh", "kph", "km/hr", "kmh-1"):
        u = "km/h"
    return u


def is_unit(text: str, kind: str) -> bool:
    """True if ``text`` is one of the known units of ``kind``."""
    return canonical_unit(text) in UNITS[kind]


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
    return UNITS[kind][canonical_unit(unit)]


def known_units(kind: str) -> str:
    """The known units of ``kind``, for messages: ``"m/s2, mm/s2, cm/s2, g, mg"``."""
    return ", ".join(_SHOWN.get(u, u) for u in UNITS[kind])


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
