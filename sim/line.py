"""A line to simulate journeys on: its bridges, where they are, and the speeds journeys run over them.

A line description is a CSV (one row per bridge) or a TOML file (one
``[[bridge]]`` table per bridge, and an optional ``[line]`` table):

==================  =========================================================
``id``              unique name of the bridge (required)
``chainage_m``      chainage of its first support, m (required)
``span_m``          span, m (required)
``frequency_hz``    first bending frequency, Hz (required)
``mass_kg_m``       mass per length, kg/m (default 8000)
``damping``         damping ratio (default 0.02 = 2 %)
``modes``           bending modes simulated (default 3)
``speed_kmh``       the train's speed over it, km/h (optional; ``--speed``
                    overrides it)
``track``           the track it carries (default ``1``)
==================  =========================================================

``[line]`` (TOML only) may give ``origin_lat``, ``origin_lon`` (WGS84 of
chainage 0, degrees), ``bearing_deg`` (0 = north, 90 = east) and ``end_m``
(chainage where the journeys end).

:func:`journey_speeds` turns a speed specification into each journey's
speed over each bridge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ishm.errors import ParameterError
from ishm.journey.register import csv_rows, row_number, toml_document
from sim.bridge import Bridge
from sim.journey import LineBridge

__all__ = ["Line", "read_line", "line_preset", "LINE_PRESETS", "journey_speeds", "with_speeds", "DEFAULT_SPEEDS"]

_FIELDS = ("id", "chainage_m", "span_m", "frequency_hz", "mass_kg_m", "damping", "modes", "speed_kmh", "track")
_LINE_KEYS = ("origin_lat", "origin_lon", "bearing_deg", "end_m")
_DEFAULTS = {"mass_kg_m": 8000.0, "damping": 0.02, "modes": 3, "track": "1"}
#: The speeds of journeys on a line that states none: a range, km/h (see :func:`journey_speeds`).
DEFAULT_SPEEDS = "80:130"


@dataclass(frozen=True)
class Line:
    """The bridges of a line (in chainage order) and where the line lies.

    Attributes
    ----------
    bridges : tuple of LineBridge
        Their ``speed_kmh`` is the line's own speed (NaN where it states none).
    origin : tuple
        WGS84 (lat, lon) of chainage 0, degrees.
    bearing_deg : float
        The line's bearing, degrees (0 = north, 90 = east).
    end_m : float or None
        Chainage where journeys end, m (None: just past the last bridge).
    source : str
    """

    bridges: tuple
    origin: tuple = (47.0, 8.0)
    bearing_deg: float = 60.0
    end_m: float | None = None
    source: str = "<line>"

    @property
    def length_m(self) -> float:
        """Chainage of the last bridge's far support, or ``end_m``, m."""
        last = self.bridges[-1]
        return float(self.end_m if self.end_m is not None else last.chainage_m + last.bridge.span_m)


#: Presets: name -> (description, rows as in a line file).
LINE_PRESETS = {
    "demo-line": ("3 bridges on 3 km: a 33.3 m steel bridge (4.52 Hz), a 20 m bridge (6.5 Hz), an 11 m bridge "
                  "(11.5 Hz)",
                  ({"id": "BR01", "chainage_m": 600.0, "span_m": 33.3, "frequency_hz": 4.52, "mass_kg_m": 7188.0,
                    "damping": 0.0188},
                   {"id": "BR02", "chainage_m": 1500.0, "span_m": 20.0, "frequency_hz": 6.5, "mass_kg_m": 9000.0},
                   {"id": "BR03", "chainage_m": 2400.0, "span_m": 11.0, "frequency_hz": 11.5, "mass_kg_m": 7253.0,
                    "damping": 0.0163}),
                  {"end_m": 3000.0}),
}


def line_preset(name: str) -> Line:
    """One of :data:`LINE_PRESETS`."""
    if name not in LINE_PRESETS:
        raise ParameterError(f"unknown line preset {name!r}; choose {', '.join(LINE_PRESETS)} or give a line "
                             "description (.csv or .toml)")
    _, rows, line = LINE_PRESETS[name]
    bridges = tuple(_bridge(dict(r), f"preset {name}, bridge {r['id']}") for r in rows)
    return _checked(bridges, f"preset {name}", line)


def read_line(path) -> Line:
    """Read and check a line description (``.csv`` or ``.toml``).

    Raises
    ------
    ParameterError
        Naming the file, the bridge and the problem: an unknown column, a
        missing or non-numeric value, a repeated id, bridges that overlap.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{path}: no such line description (give a .csv or .toml file, or the preset "
                             f"{', '.join(LINE_PRESETS)})")
    if path.suffix.lower() == ".toml":
        rows, line = _toml_rows(path)
    else:
        rows, line = csv_rows(path, _FIELDS, "a line's"), {}
    if not rows:
        raise ParameterError(f"{path}: the line lists no bridge")
    bridges = tuple(_bridge(row, f"{path}, {where}") for where, row in rows)
    return _checked(bridges, str(path), line)


def _toml_rows(path: Path) -> tuple:
    doc = toml_document(path)
    extra = sorted(set(doc) - {"bridge", "line"})
    if extra or not isinstance(doc.get("bridge"), list):
        raise ParameterError(f"{path}: a line description holds [[bridge]] tables and an optional [line] table"
                             + (f" (not {extra})" if extra else ""))
    line = doc.get("line", {})
    unknown = sorted(set(line) - set(_LINE_KEYS))
    if unknown:
        raise ParameterError(f"{path}: unknown key(s) {unknown} in [line]; its keys are {', '.join(_LINE_KEYS)}")
    rows = []
    for k, t in enumerate(doc["bridge"], start=1):
        unknown = sorted(set(t) - set(_FIELDS))
        if unknown:
            raise ParameterError(f"{path}, bridge {k}: unknown key(s) {unknown}; the keys are {', '.join(_FIELDS)}")
        rows.append((f"bridge {k}", t))
    return rows, line


def _bridge(row: dict, where: str) -> LineBridge:
    bid = str(row.get("id", "")).strip()
    if not bid:
        raise ParameterError(f"{where}: the bridge has no id")
    where = f"{where} (bridge {bid})" if bid not in where else where
    n = {k: row_number(row, k, where, required=k in ("chainage_m", "span_m", "frequency_hz"))
         for k in ("chainage_m", "span_m", "frequency_hz", "mass_kg_m", "damping", "modes", "speed_kmh")}
    n = {k: (_DEFAULTS[k] if v is None and k in _DEFAULTS else v) for k, v in n.items()}
    if not (0 <= n["damping"] < 1):
        raise ParameterError(f"{where}: damping={n['damping']:g} must be a ratio in [0, 1) (0.02 = 2 %)")
    if n["modes"] != int(n["modes"]) or n["modes"] < 1:
        raise ParameterError(f"{where}: modes={n['modes']:g} must be a whole number >= 1")
    if n["speed_kmh"] is not None and not n["speed_kmh"] > 0:
        raise ParameterError(f"{where}: speed_kmh={n['speed_kmh']:g} must be > 0 km/h")
    try:
        bridge = Bridge.from_frequency(n["span_m"], n["frequency_hz"], n["mass_kg_m"], n["damping"], int(n["modes"]),
                                       name=bid)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    speed = math.nan if n["speed_kmh"] is None else n["speed_kmh"]
    return LineBridge(bid, bridge, n["chainage_m"], speed, str(row.get("track", _DEFAULTS["track"])))


def _checked(bridges: tuple, source: str, line: dict) -> Line:
    ids = [b.id for b in bridges]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ParameterError(f"{source}: bridge id(s) {dup} appear more than once; ids must be unique")
    bridges = tuple(sorted(bridges, key=lambda b: b.chainage_m))
    for a, b in zip(bridges, bridges[1:]):
        if b.chainage_m < a.chainage_m + a.bridge.span_m:
            raise ParameterError(f"{source}: bridges {a.id} and {b.id} overlap ({a.id} ends at "
                                 f"{a.chainage_m + a.bridge.span_m:g} m, {b.id} starts at {b.chainage_m:g} m)")
    kw = {}
    for key in _LINE_KEYS:
        if key in line:
            kw[key] = row_number(line, key, f"{source}, [line]")
    out = Line(bridges, origin=(kw.get("origin_lat", 47.0), kw.get("origin_lon", 8.0)),
               bearing_deg=kw.get("bearing_deg", 60.0), end_m=kw.get("end_m"), source=source)
    if not (-90 <= out.origin[0] <= 90 and -180 <= out.origin[1] <= 180):
        raise ParameterError(f"{source}: [line] origin_lat/origin_lon must be within -90..90 / -180..180 degrees")
    last = bridges[-1]
    if out.end_m is not None and out.end_m < last.chainage_m + last.bridge.span_m:
        raise ParameterError(f"{source}: [line] end_m={out.end_m:g} m is before the last bridge's far support")
    return out


def journey_speeds(line: Line, spec: str | None, n_journeys: int) -> list:
    """Each journey's speed over each bridge, km/h: a list (one per journey) of tuples (one per bridge).

    ``spec`` is one speed (``"100"``: every bridge, every journey), one per
    bridge in chainage order (``"90,110,100"``: every journey), or a range
    ``"START:STOP"``: ``n_journeys`` evenly spaced speeds from START to STOP
    (its middle for one journey), journey ``k`` running over bridge ``i`` at
    the ``(k + i) mod n``-th of them, so that every bridge is passed once at
    every speed and the train changes speed between bridges.  ``None`` takes
    the line's own ``speed_kmh`` where every bridge states one, else the
    range :data:`DEFAULT_SPEEDS`.

    Raises
    ------
    ParameterError
        A speed that is no positive number, a list of the wrong length, a
        range with STOP <= START, a line that states speeds for some bridges only.
    """
    n_b = len(line.bridges)
    if n_journeys < 1:
        raise ParameterError(f"--journeys {n_journeys} must be a whole number >= 1")
    if spec is None:
        missing = [b.id for b in line.bridges if math.isnan(b.speed_kmh)]
        if len(missing) == n_b:
            return journey_speeds(line, DEFAULT_SPEEDS, n_journeys)
        if missing:
            raise ParameterError(f"{line.source}: bridge(s) {missing} state no speed_kmh; give --speed KM/H, one per "
                                 "bridge (90,110,100) or a range for the journeys (80:130)")
        return [tuple(b.speed_kmh for b in line.bridges)] * n_journeys
    text = spec.strip()
    try:
        if ":" in text:
            lo, hi = (float(x) for x in text.split(":"))
            values = None
        else:
            values = [float(x) for x in text.split(",")]
    except ValueError:
        raise ParameterError(f"--speed {spec!r} must be km/h: 100, one per bridge like 90,110,100, or a range "
                             "like 80:130") from None
    if values is None:
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise ParameterError(f"--speed {spec!r}: a range START:STOP needs 0 < START < STOP, km/h")
        grid = np.linspace(lo, hi, n_journeys) if n_journeys > 1 else np.array([0.5 * (lo + hi)])
        return [tuple(float(grid[(k + i) % n_journeys]) for i in range(n_b)) for k in range(n_journeys)]
    if not all(math.isfinite(v) and v > 0 for v in values):
        raise ParameterError(f"--speed {spec!r}: speeds must be positive, km/h")
    if len(values) not in (1, n_b):
        raise ParameterError(f"--speed {spec!r} gives {len(values)} speeds for {n_b} bridges; give one, or one per "
                             "bridge in chainage order")
    return [tuple(values * (n_b // len(values)))] * n_journeys


def with_speeds(line: Line, speeds_kmh) -> tuple:
    """The line's bridges with the given speeds (km/h, one per bridge in chainage order)."""
    return tuple(replace(b, speed_kmh=float(v)) for b, v in zip(line.bridges, speeds_kmh))
