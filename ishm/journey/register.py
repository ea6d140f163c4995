"""The bridge register: the infrastructure manager's list of bridges, read from CSV or TOML and checked.

One row (CSV) or one ``[[bridge]]`` table (TOML) per bridge:

==================  =========================================================
``id``              unique name of the bridge (required)
``support1_km``,    chainage of the two supports along the line, km; or
``support2_km``
``support1_lat``,   WGS84 latitude and longitude of each support, degrees
``support1_lon``,   (one of the two kinds for every bridge of a register)
``support2_lat``,
``support2_lon``
``span_m``          span, m (required); must agree with the supports' distance
``type``            free label (steel truss, concrete slab, ...)
``mass_kg_m``       mass per length, kg/m
``frequency_hz``    design first bending frequency, Hz
``track``           the track the bridge carries (bridges of different
                    tracks may overlap; of one track they may not)
==================  =========================================================
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from ishm.errors import ParameterError

__all__ = ["RegisteredBridge", "BridgeRegister", "read_register", "row_number", "csv_rows", "toml_document", "SPAN_TOLERANCE_M", "SPAN_TOLERANCE"]

#: The supports' distance may differ from the span by this much (m) plus :data:`SPAN_TOLERANCE` of it.
SPAN_TOLERANCE_M = 2.0
SPAN_TOLERANCE = 0.05
_FIELDS = ("id", "support1_km", "support2_km", "support1_lat", "support1_lon", "support2_lat", "support2_lon",
           "span_m", "type", "mass_kg_m", "frequency_hz", "track")
_NUMBERS = ("support1_km", "support2_km", "support1_lat", "support1_lon", "support2_lat", "support2_lon",
            "span_m", "mass_kg_m", "frequency_hz")


@dataclass(frozen=True)
class RegisteredBridge:
    """One bridge of the register (positions as given; chainage in km, coordinates in degrees)."""

    id: str
    span_m: float
    support1_km: float | None = None
    support2_km: float | None = None
    support1_latlon: tuple | None = None
    support2_latlon: tuple | None = None
    type: str | None = None
    mass_kg_m: float | None = None
    frequency_hz: float | None = None
    track: str | None = None

    @property
    def by_chainage(self) -> bool:
        return self.support1_km is not None

    def to_dict(self) -> dict:
        d = {"id": self.id, "span_m": self.span_m, "type": self.type, "mass_kg_m": self.mass_kg_m,
             "frequency_hz": self.frequency_hz, "track": self.track}
        if self.by_chainage:
            d.update(support1_km=self.support1_km, support2_km=self.support2_km)
        else:
            d.update(support1_latlon=list(self.support1_latlon), support2_latlon=list(self.support2_latlon))
        return d


@dataclass(frozen=True)
class BridgeRegister:
    """The checked bridges of a register, in the order given."""

    bridges: tuple
    source: str = "<register>"

    @property
    def by_chainage(self) -> bool:
        return self.bridges[0].by_chainage

    def bridge(self, bridge_id: str) -> RegisteredBridge:
        for b in self.bridges:
            if b.id == bridge_id:
                return b
        raise ParameterError(f"{self.source}: no bridge {bridge_id!r}")


def read_register(path) -> BridgeRegister:
    """Read and check a bridge register (``.csv`` or ``.toml``).

    Raises
    ------
    ParameterError
        Naming the file, the bridge and the problem: a missing field, a
        value that is no number, a repeated id, a span that disagrees with
        the supports' distance, two bridges of one track that overlap, a
        register that mixes chainage and coordinates.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{path}: no such bridge register")
    rows = _toml_rows(path) if path.suffix.lower() == ".toml" else csv_rows(path, _FIELDS)
    if not rows:
        raise ParameterError(f"{path}: the register lists no bridge")
    bridges = tuple(_bridge(row, f"{path}, {where}") for where, row in rows)
    _check_register(bridges, str(path))
    return BridgeRegister(bridges, str(path))


def csv_rows(path: Path, fields, whose: str = "the register's") -> list:
    """The rows of a CSV table with a header of ``fields`` (comment lines ``#`` and blank lines skipped):
    ``[(where, {column: text})]``, empty cells left out.  Raises ParameterError for a file that is not
    UTF-8 text, an unknown column, or a row with more cells than the header has columns."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{path}: not UTF-8 text (a byte 0x{exc.object[exc.start]:02x} where UTF-8 allows "
                             "none); save it as UTF-8") from None
    reader = csv.DictReader(lines)
    unknown = [f for f in (reader.fieldnames or []) if f.strip() not in fields]
    if unknown:
        raise ParameterError(f"{path}: unknown column(s) {unknown}; {whose} columns are {', '.join(fields)}")
    rows = []
    for k, row in enumerate(reader, start=2):
        if row.get(None):
            raise ParameterError(f"{path}, row {k}: {len(reader.fieldnames) + len(row[None])} cells but the header "
                                 f"has {len(reader.fieldnames)} columns; remove the extra cells or add their "
                                 "column to the header")
        rows.append((f"row {k}", {key.strip(): (v.strip() if isinstance(v, str) else v) for key, v in row.items()
                                  if v not in (None, "")}))
    return rows


def toml_document(path: Path) -> dict:
    """A TOML file as a dict.  Raises ParameterError where it is not valid TOML."""
    try:
        import tomllib
    except ImportError:                        # Python < 3.11
        import tomli as tomllib
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{path}: not valid TOML ({exc})") from None


def _toml_rows(path: Path) -> list:
    doc = toml_document(path)
    tables = doc.get("bridge")
    if set(doc) - {"bridge"} or not isinstance(tables, list):
        raise ParameterError(f"{path}: a TOML register holds [[bridge]] tables only")
    rows = []
    for k, t in enumerate(tables, start=1):
        unknown = sorted(set(t) - set(_FIELDS))
        if unknown:
            raise ParameterError(f"{path}, bridge {k}: unknown key(s) {unknown}; the keys are {', '.join(_FIELDS)}")
        rows.append((f"bridge {k}", t))
    return rows


def row_number(row: dict, key: str, where: str, *, required: bool = False) -> float | None:
    """The finite number ``row[key]`` of a register or line file row (``where`` names the row for a
    message); None where the key is absent and not ``required``.  Raises ParameterError otherwise."""
    if key not in row:
        if required:
            raise ParameterError(f"{where}: {key} is missing")
        return None
    try:
        v = float(row[key])
    except (TypeError, ValueError):
        raise ParameterError(f"{where}: {key}={row[key]!r} is not a number") from None
    if not math.isfinite(v):
        raise ParameterError(f"{where}: {key} must be finite")
    return v


def _bridge(row: dict, where: str) -> RegisteredBridge:
    bid = str(row.get("id", "")).strip()
    if not bid:
        raise ParameterError(f"{where}: the bridge has no id")
    where = f"{where} (bridge {bid})"
    n = {k: row_number(row, k, where) for k in _NUMBERS}
    if n["span_m"] is None:
        raise ParameterError(f"{where}: span_m (m) is missing")
    if not n["span_m"] > 0:
        raise ParameterError(f"{where}: span_m={n['span_m']:g} must be > 0 m")
    for key in ("mass_kg_m", "frequency_hz"):
        if n[key] is not None and not n[key] > 0:
            raise ParameterError(f"{where}: {key}={n[key]:g} must be > 0")
    chain = [n["support1_km"], n["support2_km"]]
    coords = [n["support1_lat"], n["support1_lon"], n["support2_lat"], n["support2_lon"]]
    if all(v is not None for v in chain):
        distance = abs(chain[1] - chain[0]) * 1000.0
        kw = {"support1_km": chain[0], "support2_km": chain[1]}
    elif all(v is not None for v in coords):
        if not all(-90 <= coords[i] <= 90 for i in (0, 2)) or not all(-180 <= coords[i] <= 180 for i in (1, 3)):
            raise ParameterError(f"{where}: a support's latitude/longitude is outside -90..90 / -180..180 degrees")
        distance = _geodesic_m(coords[0], coords[1], coords[2], coords[3])
        kw = {"support1_latlon": (coords[0], coords[1]), "support2_latlon": (coords[2], coords[3])}
    else:
        raise ParameterError(f"{where}: the supports' positions are missing or incomplete; give support1_km and "
                             "support2_km, or support1_lat, support1_lon, support2_lat and support2_lon")
    if abs(distance - n["span_m"]) > SPAN_TOLERANCE_M + SPAN_TOLERANCE * n["span_m"]:
        raise ParameterError(f"{where}: span_m={n['span_m']:g} m disagrees with the supports, {distance:.1f} m "
                             f"apart (tolerance {SPAN_TOLERANCE_M:g} m + {100 * SPAN_TOLERANCE:g} %); fix the span "
                             "or the supports' positions")
    text = {k: (None if row.get(k) in (None, "") else str(row[k])) for k in ("type", "track")}
    return RegisteredBridge(bid, n["span_m"], mass_kg_m=n["mass_kg_m"], frequency_hz=n["frequency_hz"], **text, **kw)


def _geodesic_m(lat1, lon1, lat2, lon2) -> float:
    """Distance between two WGS84 points, m (local projection; exact to mm over a bridge's length)."""
    from ishm.journey.gps import to_local_m

    e, n = to_local_m([lat2], [lon2], (lat1, lon1))
    return float(math.hypot(e[0], n[0]))


def _check_register(bridges: tuple, source: str) -> None:
    ids = [b.id for b in bridges]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ParameterError(f"{source}: bridge id(s) {dup} appear more than once; ids must be unique")
    kinds = {b.by_chainage for b in bridges}
    if len(kinds) > 1:
        raise ParameterError(f"{source}: the register mixes chainage and coordinates; give every bridge's supports "
                             "the same way")
    for i, a in enumerate(bridges):
        for b in bridges[i + 1:]:
            if a.track == b.track and _overlap(a, b):
                track = f" on track {a.track}" if a.track else ""
                raise ParameterError(f"{source}: bridges {a.id} and {b.id} overlap{track}; fix their supports' "
                                     "positions, or give each the track it carries")


def _overlap(a: RegisteredBridge, b: RegisteredBridge) -> bool:
    """True if the two bridges share more than 1 m of line (chainage), or a support lies inside the other (coordinates)."""
    if a.by_chainage:
        a0, a1 = sorted((a.support1_km * 1000.0, a.support2_km * 1000.0))
        b0, b1 = sorted((b.support1_km * 1000.0, b.support2_km * 1000.0))
        return min(a1, b1) - max(a0, b0) > 1.0
    from ishm.journey.gps import to_local_m

    pts = [a.support1_latlon, a.support2_latlon, b.support1_latlon, b.support2_latlon]
    e, n = to_local_m([p[0] for p in pts], [p[1] for p in pts], a.support1_latlon)
    p = [(float(e[k]), float(n[k])) for k in range(4)]
    return any(_inside(p[k], p[0], p[1]) for k in (2, 3)) or any(_inside(p[k], p[2], p[3]) for k in (0, 1))


def _inside(p, a, b) -> bool:
    """``p`` lies within 3 m of segment a-b and more than 1 m from both its ends, along it."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dx, dy)
    along = ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / max(length, 1e-9)
    across = abs((p[1] - a[1]) * dx - (p[0] - a[0]) * dy) / max(length, 1e-9)
    return across < 3.0 and 1.0 < along < length - 1.0
