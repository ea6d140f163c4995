"""Position fixes: GPS (WGS84 latitude/longitude) or chainage, from NMEA and GPX logs or a recording's own channels.

:class:`Fixes` holds the fixes on the recording's clock (s since its start)
with each fix's stated 1-sigma horizontal error, m.  :func:`read_nmea` reads
``$GPRMC``/``$GPGGA`` sentences (and their ``$GN``/``$GL`` twins),
:func:`read_gpx` a GPX track, :func:`fixes_from_recording` the latitude and
longitude (or chainage) channels of a recording.  :func:`to_local_m` projects
latitude and longitude onto a plane in metres: with ``pyproj`` an azimuthal
equidistant projection of the WGS84 ellipsoid centred on a given origin;
without it, a local tangent plane (east, north) of the same ellipsoid, whose
distances are within 0.1 % of the true ones up to about 30 km from the
origin (the message says which was used).
"""

from __future__ import annotations

import datetime as _dt
import logging
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ishm.errors import CrossingFormatError, ParameterError

__all__ = ["Fixes", "read_nmea", "read_gpx", "read_position_log", "fixes_from_recording", "write_nmea", "write_gpx",
           "to_local_m",
           "from_local_m", "DEFAULT_SIGMA_M", "UERE_M"]

logger = logging.getLogger(__name__)

#: Stated 1-sigma horizontal error of a fix that states none, m.
DEFAULT_SIGMA_M = 5.0
#: User equivalent range error, m: a fix's 1-sigma horizontal error is HDOP x UERE.
UERE_M = 3.0
_A = 6378137.0                      # WGS84 semi-major axis, m
_F = 1 / 298.257223563
_E2 = _F * (2 - _F)


@dataclass(frozen=True, eq=False)
class Fixes:
    """Position fixes on a recording's clock.

    Attributes
    ----------
    times_s : ndarray
        s since the recording's start, strictly increasing.
    lat_deg, lon_deg : ndarray or None
        WGS84 latitude and longitude, degrees (GPS fixes).
    chainage_m : ndarray or None
        Position along the line, m (odometer or chainage streams).
    sigma_m : ndarray
        Stated 1-sigma horizontal error of each fix, m.
    source : str
    """

    times_s: np.ndarray
    lat_deg: np.ndarray | None
    lon_deg: np.ndarray | None
    chainage_m: np.ndarray | None
    sigma_m: np.ndarray
    source: str = "<fixes>"

    def __post_init__(self):
        t = np.asarray(self.times_s, dtype=float)
        if t.size < 2:
            raise CrossingFormatError(f"{self.source}: {t.size} position fix(es); at least 2 are needed")
        order = np.argsort(t, kind="stable")
        if np.any(np.diff(t[order]) <= 0):
            k = int(np.flatnonzero(np.diff(t[order]) <= 0)[0])
            raise CrossingFormatError(f"{self.source}: two position fixes at the same time ({t[order][k]:.3f} s "
                                      "after the start); remove the repeated one")
        object.__setattr__(self, "times_s", t[order])
        for name in ("lat_deg", "lon_deg", "chainage_m", "sigma_m"):
            a = getattr(self, name)
            if a is not None:
                a = np.asarray(a, dtype=float)[order]
                if not np.all(np.isfinite(a)):
                    raise CrossingFormatError(f"{self.source}: a position fix has a non-finite {name}")
                object.__setattr__(self, name, a)
        if (self.lat_deg is None) == (self.chainage_m is None):
            raise CrossingFormatError(f"{self.source}: give either latitude/longitude or chainage")

    @property
    def is_gps(self) -> bool:
        return self.lat_deg is not None


# ------------------------------------------------------------------ projection
def to_local_m(lat_deg, lon_deg, origin: tuple) -> tuple:
    """East and north of WGS84 points in a plane centred on ``origin`` = (lat, lon) degrees, m."""
    lat, lon = np.asarray(lat_deg, dtype=float), np.asarray(lon_deg, dtype=float)
    transformer = _pyproj_transformer(origin)
    if transformer is not None:
        east, north = transformer.transform(lon, lat)
        return np.asarray(east), np.asarray(north)
    x, y, z = _ecef(lat, lon)
    x0, y0, z0 = _ecef(np.array(origin[0]), np.array(origin[1]))
    sl, cl = math.sin(math.radians(origin[0])), math.cos(math.radians(origin[0]))
    so, co = math.sin(math.radians(origin[1])), math.cos(math.radians(origin[1]))
    dx, dy, dz = x - x0, y - y0, z - z0
    return -so * dx + co * dy, -sl * co * dx - sl * so * dy + cl * dz


def from_local_m(east_m, north_m, origin: tuple) -> tuple:
    """Latitude and longitude (degrees) of plane points east/north (m) of :func:`to_local_m`'s plane."""
    e, n = np.asarray(east_m, dtype=float), np.asarray(north_m, dtype=float)
    transformer = _pyproj_transformer(origin)
    if transformer is not None:
        lon, lat = transformer.transform(e, n, direction="INVERSE")
        return np.asarray(lat), np.asarray(lon)
    lat, lon = np.full(e.shape, float(origin[0])), np.full(e.shape, float(origin[1]))
    for _ in range(8):                      # Newton on the forward map (its Jacobian ~ identity scaled by radii)
        e1, n1 = to_local_m(lat, lon, origin)
        m_per_deg_lat = math.radians(1) * _A * (1 - _E2) / (1 - _E2 * np.sin(np.radians(lat)) ** 2) ** 1.5
        m_per_deg_lon = math.radians(1) * _A * np.cos(np.radians(lat)) / np.sqrt(1 - _E2 * np.sin(np.radians(lat)) ** 2)
        lat = lat + (n - n1) / m_per_deg_lat
        lon = lon + (e - e1) / m_per_deg_lon
    return lat, lon


def _ecef(lat: np.ndarray, lon: np.ndarray) -> tuple:
    phi, lam = np.radians(lat), np.radians(lon)
    nu = _A / np.sqrt(1 - _E2 * np.sin(phi) ** 2)
    return nu * np.cos(phi) * np.cos(lam), nu * np.cos(phi) * np.sin(lam), nu * (1 - _E2) * np.sin(phi)


_TRANSFORMERS: dict = {}
_ANNOUNCED = []


def _pyproj_transformer(origin: tuple):
    """An azimuthal equidistant transformer centred on ``origin``, or None (and a note once) without pyproj."""
    try:
        import pyproj
    except ImportError:
        if not _ANNOUNCED:
            logger.warning("pyproj is not installed (pip install 'ishm[gps]'): latitude/longitude are projected on "
                           "a local tangent plane of the WGS84 ellipsoid (distances within 0.1 %% up to ~30 km)")
            _ANNOUNCED.append(True)
        return None
    key = (round(float(origin[0]), 9), round(float(origin[1]), 9))
    if key not in _TRANSFORMERS:
        crs = pyproj.CRS.from_proj4(f"+proj=aeqd +lat_0={key[0]} +lon_0={key[1]} +ellps=WGS84 +units=m")
        _TRANSFORMERS[key] = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    return _TRANSFORMERS[key]


# ------------------------------------------------------------------ logs
def read_position_log(path, start_time: _dt.datetime, *, sigma_m: float | None = None) -> Fixes:
    """An NMEA (``.nmea``, ``.txt``, ``.log``) or GPX (``.gpx``) log, on the clock of a recording started at ``start_time``."""
    path = Path(path)
    if not path.is_file():
        raise CrossingFormatError(f"{path}: no such GPS log")
    if path.suffix.lower() == ".gpx":
        return read_gpx(path, start_time, sigma_m=sigma_m)
    return read_nmea(path, start_time, sigma_m=sigma_m)


def _nmea_ok(line: str) -> bool:
    if "*" not in line:
        return False
    body, _, check = line[1:].partition("*")
    total = 0
    for ch in body:
        total ^= ord(ch)
    return check[:2].upper() == f"{total:02X}"


def _nmea_angle(value: str, hemi: str, degree_digits: int) -> float:
    deg = float(value[:degree_digits]) + float(value[degree_digits:]) / 60.0
    return -deg if hemi in ("S", "W") else deg


def read_nmea(path, start_time: _dt.datetime, *, sigma_m: float | None = None) -> Fixes:
    """Fixes of ``$..RMC`` and ``$..GGA`` sentences; times relative to ``start_time`` (UTC).

    A sentence with a wrong checksum, an RMC with status V or a GGA with fix
    quality 0 is no fix; how many there were is logged.  A fix's error is
    ``sigma_m`` if given, else HDOP x :data:`UERE_M` (GGA), else
    :data:`DEFAULT_SIGMA_M`.  GGA sentences carry no date: it comes from the
    last RMC sentence, or from ``start_time`` (the day of the recording); a
    fix more than 12 h before the previous one (or, for the first, before
    ``start_time``) is past midnight and taken on the next day.
    """
    path = Path(path)
    start = start_time.astimezone(_dt.timezone.utc)
    fixes: dict = {}
    bad = no_fix = 0
    date = previous = None
    for lineno, raw in enumerate(path.read_text(encoding="ascii", errors="replace").splitlines(), start=1):
        line = raw.strip()
        if not line.startswith("$") or line[3:6] not in ("RMC", "GGA"):
            continue
        if not _nmea_ok(line):
            bad += 1
            continue
        f = line[1:line.index("*")].split(",")
        try:
            if f[0][2:] == "RMC":
                if len(f[9]) == 6:
                    date = _dt.date(2000 + int(f[9][4:6]), int(f[9][2:4]), int(f[9][0:2]))
                if f[2] != "A":
                    no_fix += 1
                    continue
                lat, lon, hdop = _nmea_angle(f[3], f[4], 2), _nmea_angle(f[5], f[6], 3), None
            else:
                if f[6] in ("", "0"):
                    no_fix += 1
                    continue
                lat, lon = _nmea_angle(f[2], f[3], 2), _nmea_angle(f[4], f[5], 3)
                hdop = float(f[8]) if f[8] else None
            hh, mm, ss = int(f[1][0:2]), int(f[1][2:4]), float(f[1][4:])
        except (ValueError, IndexError):
            raise CrossingFormatError(f"{path}, line {lineno}: cannot read the NMEA sentence {line[:40]!r}") from None
        day = date or start.date()
        t = _dt.datetime(day.year, day.month, day.day, hh, mm, tzinfo=_dt.timezone.utc) + _dt.timedelta(seconds=ss)
        if t < (previous or start) - _dt.timedelta(hours=12):
            t += _dt.timedelta(days=1)                  # past midnight, before a sentence with the new date
        previous = t
        key = round((t - start).total_seconds(), 6)
        prev = fixes.get(key)
        if prev is None or (prev[2] is None and hdop is not None):
            fixes[key] = (lat, lon, hdop)
    if bad or no_fix:
        logger.warning("%s: %d sentence(s) with a wrong checksum and %d without a fix left out", path, bad, no_fix)
    if not fixes:
        raise CrossingFormatError(f"{path}: no GPS fix in it (no valid $GPRMC or $GPGGA sentence)")
    return _fixes(fixes, sigma_m, str(path))


def _stated_sigma_m(sigma_m) -> float | None:
    """``sigma_m`` (m) as a float, checked finite and > 0; None stays None."""
    if sigma_m is None:
        return None
    v = float(sigma_m)
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(f"sigma_m={v:g} must be a finite number > 0 m (the 1-sigma error of each fix)")
    return v


def _fixes(by_time: dict, sigma_m, source: str) -> Fixes:
    t = np.array(sorted(by_time))
    lat = np.array([by_time[k][0] for k in t])
    lon = np.array([by_time[k][1] for k in t])
    hdop = [by_time[k][2] for k in t]
    if _stated_sigma_m(sigma_m) is not None:
        sigma = np.full(t.size, float(sigma_m))
    else:
        sigma = np.array([DEFAULT_SIGMA_M if h is None else h * UERE_M for h in hdop])
    return Fixes(t, lat, lon, None, sigma, source)


def read_gpx(path, start_time: _dt.datetime, *, sigma_m: float | None = None) -> Fixes:
    """Fixes of a GPX file's track points (``trkpt`` with ``time``; ``hdop`` if present)."""
    path = Path(path)
    start = start_time.astimezone(_dt.timezone.utc)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise CrossingFormatError(f"{path}: not a GPX file ({exc})") from None
    fixes: dict = {}
    for pt in root.iter():
        if not pt.tag.endswith("trkpt"):
            continue
        children = {c.tag.rsplit("}", 1)[-1]: (c.text or "").strip() for c in pt}
        if "time" not in children:
            raise CrossingFormatError(f"{path}: a track point has no <time>; the cut needs time-stamped fixes")
        try:
            t = _dt.datetime.fromisoformat(children["time"].replace("Z", "+00:00"))
            lat, lon = float(pt.attrib["lat"]), float(pt.attrib["lon"])
            hdop = float(children["hdop"]) if children.get("hdop") else None
        except (KeyError, ValueError):
            raise CrossingFormatError(f"{path}: a track point has no valid lat, lon or time") from None
        if t.tzinfo is None:
            t = t.replace(tzinfo=_dt.timezone.utc)
        fixes[round((t - start).total_seconds(), 6)] = (lat, lon, hdop)
    if not fixes:
        raise CrossingFormatError(f"{path}: no track point (trkpt) in it")
    return _fixes(fixes, sigma_m, str(path))


# ------------------------------------------------------------------ writing logs
def _nmea_sentence(body: str) -> str:
    check = 0
    for ch in body:
        check ^= ord(ch)
    return f"${body}*{check:02X}"


def _nmea_coordinate(value: float, positive: str, negative: str, degree_digits: int) -> tuple:
    """ddmm.mmmmmm (or dddmm.mmmmmm) and its hemisphere letter; minutes to 1e-6 (about 2 mm)."""
    hemi = positive if value >= 0 else negative
    v = abs(float(value))
    deg = int(v)
    minutes = round((v - deg) * 60.0, 6)
    if minutes >= 60.0:
        deg, minutes = deg + 1, 0.0
    return f"{deg:0{degree_digits}d}{minutes:09.6f}", hemi


def write_nmea(fixes: Fixes, start_time: _dt.datetime, path) -> Path:
    """Write GPS ``fixes`` as an NMEA log: an ``$GPRMC`` (date) and a ``$GPGGA`` (HDOP) sentence per fix.

    Times are ``start_time`` + the fix's ``times_s`` (UTC, to 1 ms); each
    fix's HDOP is its ``sigma_m`` / :data:`UERE_M`, so that :func:`read_nmea`
    gives the same errors back.  Written atomically.
    """
    from ishm.io.atomic import atomic_write

    if not fixes.is_gps:
        raise ParameterError(f"{fixes.source}: an NMEA log holds GPS fixes (latitude/longitude), not chainage")
    start = start_time.astimezone(_dt.timezone.utc)
    lines = []
    for t, lat, lon, sigma in zip(fixes.times_s, fixes.lat_deg, fixes.lon_deg, fixes.sigma_m):
        when = start + _dt.timedelta(seconds=round(float(t), 3))
        hms = f"{when:%H%M%S}.{when.microsecond // 1000:03d}"
        la, ns = _nmea_coordinate(lat, "N", "S", 2)
        lo, ew = _nmea_coordinate(lon, "E", "W", 3)
        lines.append(_nmea_sentence(f"GPRMC,{hms},A,{la},{ns},{lo},{ew},,,{when:%d%m%y},,"))
        lines.append(_nmea_sentence(f"GPGGA,{hms},{la},{ns},{lo},{ew},1,08,{float(sigma) / UERE_M:.3f},0.0,M,,M,,"))
    path = Path(path)
    with atomic_write(path, "w", encoding="ascii", newline="\r\n") as fh:
        fh.write("\n".join(lines) + "\n")
    return path


def write_gpx(fixes: Fixes, start_time: _dt.datetime, path) -> Path:
    """Write GPS ``fixes`` as a GPX 1.1 track (times to 1 ms, HDOP = ``sigma_m`` / :data:`UERE_M`), atomically."""
    from ishm.io.atomic import atomic_write

    if not fixes.is_gps:
        raise ParameterError(f"{fixes.source}: a GPX track holds GPS fixes (latitude/longitude), not chainage")
    start = start_time.astimezone(_dt.timezone.utc)
    points = []
    for t, lat, lon, sigma in zip(fixes.times_s, fixes.lat_deg, fixes.lon_deg, fixes.sigma_m):
        when = (start + _dt.timedelta(seconds=round(float(t), 3))).isoformat(timespec="milliseconds")
        points.append(f'<trkpt lat="{float(lat):.9f}" lon="{float(lon):.9f}"><time>{when.replace("+00:00", "Z")}'
                      f"</time><hdop>{float(sigma) / UERE_M:.3f}</hdop></trkpt>")
    text = ('<?xml version="1.0" encoding="UTF-8"?>\n<gpx version="1.1" creator="ishm" '
            'xmlns="http://www.topografix.com/GPX/1/1"><trk><trkseg>\n' + "\n".join(points)
            + "\n</trkseg></trk></gpx>\n")
    path = Path(path)
    with atomic_write(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return path


def fixes_from_recording(recording, *, sigma_m: float | None = None) -> Fixes:
    """The recording's own position stream: latitude and longitude channels, or a chainage channel.

    Raises ParameterError when it has none (give a GPS log with ``--gps``).
    """
    pos = recording.position_channels()
    sigma = DEFAULT_SIGMA_M if sigma_m is None else _stated_sigma_m(sigma_m)
    if "latitude" in pos and "longitude" in pos:
        lat, lon = pos["latitude"], pos["longitude"]
        if lat.n_samples != lon.n_samples or not np.array_equal(lat.times(), lon.times()):
            raise CrossingFormatError(f"{recording.source}: the latitude and longitude channels have different "
                                      "time stamps; they must be sampled together")
        s = np.full(lat.n_samples, lat.meta.get("sigma_m", sigma) if sigma_m is None else sigma, dtype=float)
        return Fixes(lat.times(), lat.values, lon.values, None, s, recording.source)
    if "chainage" in pos:
        c = pos["chainage"]
        return Fixes(c.times(), None, None, c.values, np.full(c.n_samples, sigma), recording.source)
    raise ParameterError(f"{recording.source} has no position stream (no latitude/longitude, chainage or "
                         "travelled-distance channel); give a GPS log beside it with --gps FILE.nmea|FILE.gpx")
