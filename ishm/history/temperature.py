"""The temperature at each campaign: from a separate series (CSV of time and °C) or the records' own.

A series is read from a CSV with a header: ``time`` (ISO 8601, UTC unless it says otherwise),
``temperature_c`` (°C) and, optionally, ``bridge_id`` (a series per bridge; rows without one, or a
file without the column, serve every bridge).  :meth:`TemperatureSeries.at` interpolates linearly
and refuses (None, with the reason) a time farther than ``max_gap_s`` from the nearest sample.
"""

from __future__ import annotations

import csv
import datetime as _dt
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ishm.errors import IshmError
from ishm.history.record import format_utc, parse_utc

__all__ = ["TemperatureSeries", "read_temperature_csv", "attach_temperatures", "MAX_GAP_S"]

#: How far (s) a campaign may be from the nearest temperature sample before no temperature is given.
MAX_GAP_S = 3 * 3600.0


@dataclass(frozen=True)
class TemperatureSeries:
    """Temperatures (°C) at times (s since 1970-01-01 UTC), per bridge (key None: every bridge)."""

    series: dict
    source: str

    def at(self, bridge_id: str, when, *, max_gap_s: float = MAX_GAP_S):
        """``(temperature_c, None)`` at ``when`` (UTC), or ``(None, reason)`` when the series cannot say."""
        times, values = self.series.get(bridge_id, self.series.get(None, (np.empty(0), np.empty(0))))
        t = parse_utc(when).timestamp()
        if times.size == 0:
            return None, f"{self.source} has no temperatures for bridge {bridge_id}"
        gap = float(np.min(np.abs(times - t)))
        shown = format_utc(parse_utc(when))
        if t < times[0] or t > times[-1]:
            return None, (f"{self.source}: {shown} is outside the series ({format_utc(_utc(times[0]))} to "
                          f"{format_utc(_utc(times[-1]))}; the nearest sample is {gap / 3600:.1f} h away): "
                          "a temperature is interpolated, never extrapolated")
        if gap > max_gap_s:
            return None, (f"{self.source}: no temperature within {max_gap_s / 3600:g} h of {shown} "
                          f"(nearest {gap / 3600:.1f} h away)")
        return float(np.interp(t, times, values)), None


def _utc(seconds: float) -> _dt.datetime:
    """A time in s since 1970-01-01 UTC as a datetime."""
    return _dt.datetime.fromtimestamp(float(seconds), _dt.timezone.utc)


def read_temperature_csv(path) -> TemperatureSeries:
    """Read a temperature series (columns ``time``, ``temperature_c``, optional ``bridge_id``).

    Raises
    ------
    IshmError
        The file, the row and what is wrong with it.
    """
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
            header = rows[0].keys() if rows else []
    except OSError as exc:
        raise IshmError(f"--temperature {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise IshmError(f"--temperature {path}: not a text (CSV) file") from None
    if not rows or not {"time", "temperature_c"} <= set(header):
        raise IshmError(f"--temperature {path}: needs a header with the columns time,temperature_c (°C) "
                        "[,bridge_id] and at least one row")
    by_bridge: dict = {}
    for line, row in enumerate(rows, start=2):
        try:
            t = parse_utc(row["time"], what="time").timestamp()
        except IshmError as exc:
            raise IshmError(f"--temperature {path}, line {line}: {exc}") from None
        try:
            value = float(row["temperature_c"])
        except (TypeError, ValueError):
            raise IshmError(f"--temperature {path}, line {line}: temperature_c {row['temperature_c']!r} "
                            "is not a number, °C") from None
        if not math.isfinite(value):
            raise IshmError(f"--temperature {path}, line {line}: temperature_c must be a finite number, °C")
        bridge = (row.get("bridge_id") or "").strip() or None
        by_bridge.setdefault(bridge, []).append((t, value))
    series = {}
    for bridge, pairs in by_bridge.items():
        pairs.sort()
        times = np.array([p[0] for p in pairs])
        if np.any(np.diff(times) == 0):
            raise IshmError(f"--temperature {path}: two rows at the same time" +
                            ("" if bridge is None else f" for bridge {bridge}"))
        series[bridge] = (times, np.array([p[1] for p in pairs]))
    return TemperatureSeries(series, f"temperature series {path.name}")


def attach_temperatures(records, series: TemperatureSeries | None, *, max_gap_s: float = MAX_GAP_S) -> tuple:
    """``records`` with the temperature at each campaign's middle, and the notes on those left without one.

    With a series, the series' temperature replaces the record's own; without one, the record's own stays.
    Returns ``(records, notes)``.
    """
    out, notes = [], []
    for r in records:
        if series is None:
            out.append(r)
            continue
        value, why = series.at(r.bridge_id, r.mid_utc, max_gap_s=max_gap_s)
        if value is None and r.temperature_c is not None:
            notes.append(f"{why}; the record's own {r.temperature_c:.1f} °C ({r.temperature_from}) is used")
            out.append(r)
        else:
            if why:
                notes.append(why)
            out.append(r.with_temperature(value, series.source))
    return out, notes

