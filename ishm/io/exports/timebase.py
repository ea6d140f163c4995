"""The time axis of an export: a time column (s, ms, … or timestamps) or a sample index with a rate.

The crossing needs uniform sampling: intervals within 1 % of the median
interval (and no drift of more than half an interval from the uniform grid)
are taken as uniform at fs = 1/median interval; times rounded to their written
digits bias the median, and then the least-squares interval is used if it
meets the same limits.  More irregular times are resampled linearly onto the
median grid only when the map allows it (``resample = true``), bridging gaps of
at most 3 intervals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ishm.errors import CrossingFormatError
from ishm.io.exports.cells import DATETIME, TIME_OF_DAY, is_timestamp
from ishm.io.exports.columnmap import ColumnMap
from ishm.io.exports.messages import ReadLog, one_line
from ishm.io.exports.table import Table

__all__ = ["DRIFT_LIMIT", "GAP_LIMIT", "JITTER_LIMIT", "TimeBase", "read_timebase"]

#: Largest interval deviation taken as uniform sampling, as a fraction of the interval.
JITTER_LIMIT = 0.01
#: Largest distance from the uniform grid taken as uniform sampling, in intervals.
DRIFT_LIMIT = 0.5
#: Longest interval resampling bridges, in median intervals.
GAP_LIMIT = 3.0


@dataclass(frozen=True)
class TimeBase:
    """An export's time axis as read.

    Attributes
    ----------
    column : int
        Index of the time (or sample-index) column.
    times_s : ndarray
        The sample times as written, s.
    t0_s : float
        Time of the first sample, s (0 for timestamps: they count from the first sample).
    fs_hz : float
        Sampling rate of the crossing, Hz.
    grid_s : ndarray or None
        The uniform times the samples are resampled onto, s; None when the times are taken as uniform.
    jitter : float
        Largest interval deviation from the interval, as a fraction of it.
    origin : str or None
        The first timestamp as written (timestamps only).
    """

    column: int
    times_s: np.ndarray
    t0_s: float
    fs_hz: float
    grid_s: np.ndarray | None
    jitter: float
    origin: str | None = None

    @property
    def resampled(self) -> bool:
        """True if the samples are resampled onto :attr:`grid_s`."""
        return self.grid_s is not None

    @property
    def last_sample_s(self) -> float:
        """Time of the crossing's last sample, s: the grid's last, or t0 + (rows − 1)/fs when taken as uniform."""
        if self.grid_s is not None:
            return float(self.grid_s[-1])
        return float(self.t0_s + (self.times_s.size - 1) / self.fs_hz)


def read_timebase(table: Table, cm: ColumnMap, path: Path, log: ReadLog) -> TimeBase:
    """Read the map's time column (or sample index) and decide the crossing's uniform sampling.

    Raises
    ------
    CrossingFormatError
        If the times do not strictly increase, are irregular beyond the limits
        (and ``resample`` is not set), disagree with ``fs_hz``, or hold a gap
        too long to resample across.
    """
    if cm.time_column is not None:
        column, times, t0, origin = _time_column(table, cm, path, log)
    else:
        column, times, t0, origin = _sample_index(table, cm, log)
    if not np.all(np.isfinite(times)) or not np.isfinite(times[-1] - times[0]):
        raise CrossingFormatError(f"{table.source}, column {table.header[column]!r}: the times are too large to use; "
                                  "check the time column and its unit")
    median = float(np.median(np.diff(times)))
    step, uniform, jitter, drift = _interval(times, median, log)
    # rounded to 12 digits: removes the float noise of decimal times, far below any jitter
    fs = float(f"{1.0 / step:.12g}")
    _check_rate(table, cm, column, step, fs, log)
    if uniform:
        if jitter > 1e-6:
            log.note(f"sampling intervals vary by up to {100 * jitter:.3g} % of {step:.6g} s: "
                     f"taken as uniform at {fs:.9g} Hz")
        grid = None
    elif not cm.resample:
        _raise_irregular(table, cm, times, median, jitter, drift)
    else:
        grid = _resample_grid(table, times, median, fs, path, log)
    return TimeBase(column, times, t0, fs, grid, jitter, origin)


def _time_column(table: Table, cm: ColumnMap, path: Path, log: ReadLog) -> tuple:
    """(column, times in s, t0 in s, first timestamp or None) from a time column."""
    j = table.find(cm.time_column, "time column")
    if is_timestamp(table.rows[0][j]):
        if cm.time_units is not None:
            raise CrossingFormatError(f"{table.source}, column {table.header[j]!r}: time_units is given but the "
                                      "column holds timestamps; remove time_units")
        times, origin = _timestamps_s(table, j)
        log.note(f"time from timestamps in column {table.header[j]!r}, in s from the first sample ({origin})")
        _check_increasing(times, table, j)
        return j, times, 0.0, origin
    values = table.floats(j)
    u, factor, written = table.unit_of(j, cm.time_units, "time", "time_units")
    if u is None:
        factor = 1.0
        log.assume(f"time column {table.header[j]!r} of {path.name} gives no unit: assumed seconds; "
                   "set time_units in the column map")
    elif factor != 1.0:
        log.note(f"time column {table.header[j]!r} converted from {written} to s")
    times = values * factor
    _check_increasing(times, table, j)
    return j, times, float(times[0]), None


def _sample_index(table: Table, cm: ColumnMap, log: ReadLog) -> tuple:
    """(column, times in s, t0 in s, None) from a sample-index column at the map's fs_hz."""
    j = table.find(cm.time_index, "time index column")
    idx = table.floats(j)
    if np.any(idx != np.round(idx)):
        k = int(np.flatnonzero(idx != np.round(idx))[0])
        raise CrossingFormatError(
            f"{table.source}, line {table.linenos[k]}, column {table.header[j]!r}: sample index "
            f"{table.rows[k][j]!r} is not a whole number; use time_column for times"
        )
    times = idx / cm.fs_hz
    _check_increasing(times, table, j)
    log.note(f"time from sample index column {table.header[j]!r} at fs_hz = {cm.fs_hz:g} Hz")
    return j, times, float(times[0]), None


def _interval(times: np.ndarray, median: float, log: ReadLog) -> tuple:
    """(interval in s, uniform?, jitter, drift): the median interval, or the least-squares one for rounded times."""
    jitter, drift = _fit(times, median)
    if jitter < JITTER_LIMIT and drift <= DRIFT_LIMIT:
        return median, True, jitter, drift
    # Times rounded to the written digits (0.000416/0.000417 s at 2400 Hz) bias the median; the
    # least-squares slope of time against sample number is then the record's interval.
    k = np.arange(times.size) - 0.5 * (times.size - 1)
    mean = float(np.dot(k, times - times.mean()) / np.dot(k, k))
    j_mean, d_mean = _fit(times, mean) if mean > 0 else (np.inf, np.inf)
    if j_mean < JITTER_LIMIT and d_mean <= DRIFT_LIMIT:
        d = np.diff(times)
        log.note(f"the written times are rounded (intervals {np.min(d):.6g} to {np.max(d):.6g} s): interval "
                 f"{mean:.9g} s from a least-squares fit of the times, as the median {median:.6g} s drifts from them")
        return mean, True, j_mean, d_mean
    return median, False, jitter, drift


def _fit(times: np.ndarray, step: float) -> tuple:
    """Largest interval deviation (relative to ``step``) and largest distance (in steps) from the uniform grid."""
    d = np.diff(times)
    jitter = float(np.max(np.abs(d - step)) / step)
    drift = float(np.max(np.abs(times - (times[0] + step * np.arange(times.size)))) / step)
    return jitter, drift


def _check_rate(table: Table, cm: ColumnMap, column: int, step: float, fs: float, log: ReadLog) -> None:
    """Compare the rate found with the map's fs_hz: a note for a sample index, an error for a time column."""
    if cm.time_index is not None and abs(fs / cm.fs_hz - 1.0) > 1e-9:
        log.note(f"the sample index steps by {cm.fs_hz * step:.6g}: the data rate is {fs:.9g} Hz, "
                 f"not fs_hz = {cm.fs_hz:g} Hz")
    if cm.time_column is not None and cm.fs_hz is not None and abs(fs / cm.fs_hz - 1.0) > 0.01:
        raise CrossingFormatError(
            f"{table.source}, column {table.header[column]!r}: the times give a sampling rate of {fs:.6g} Hz but "
            f"fs_hz = {cm.fs_hz:g} Hz in {cm.source or 'the column map'}; fix fs_hz or remove it"
        )


def _raise_irregular(table: Table, cm: ColumnMap, times: np.ndarray, median: float, jitter: float,
                     drift: float) -> None:
    k = int(np.argmax(np.abs(np.diff(times) - median)))
    raise CrossingFormatError(
        f"{table.source}, line {table.linenos[k + 1]}: the sampling is irregular (interval "
        f"{times[k + 1] - times[k]:.6g} s where the median is {median:.6g} s; up to {100 * jitter:.3g} % jitter, "
        f"{drift:.3g} intervals of drift, the limits are {100 * JITTER_LIMIT:g} % and {DRIFT_LIMIT:g}); set "
        f"resample = true in {cm.source or 'the column map'} to resample linearly onto a uniform grid (or, if the "
        "times are only rounded, use time_index with fs_hz)"
    )


def _resample_grid(table: Table, times: np.ndarray, median: float, fs: float, path: Path,
                   log: ReadLog) -> np.ndarray:
    """The uniform grid at the median interval, s; refuses a gap longer than :data:`GAP_LIMIT` intervals."""
    d = np.diff(times)
    dmax = float(np.max(d))
    if dmax > GAP_LIMIT * median:
        k = int(np.argmax(d))
        raise CrossingFormatError(
            f"{table.source}, line {table.linenos[k + 1]}: a gap of {dmax:.6g} s after line {table.linenos[k]} "
            f"({dmax / median:.3g} median intervals of {median:.6g} s); resampling bridges at most "
            f"{GAP_LIMIT:g} intervals: cut the file at the gap"
        )
    n_grid = int(math.floor((times[-1] - times[0]) / median + 1e-9)) + 1
    log.assume(f"{path.name}: irregular sampling (intervals {np.min(d):.6g} to {dmax:.6g} s, median "
               f"{median:.6g} s) resampled linearly onto a uniform grid at {fs:.9g} Hz ({times.size} -> {n_grid} "
               "samples), as resample = true asks")
    return times[0] + median * np.arange(n_grid)


def _check_increasing(times: np.ndarray, table: Table, j: int) -> None:
    d = np.diff(times)
    bad = np.flatnonzero(~(d > 0))
    if bad.size:
        k = int(bad[0])
        what = "repeats the time of" if d[k] == 0 else "is earlier than"
        cells = table.column(j)
        raise CrossingFormatError(
            f"{table.source}, line {table.linenos[k + 1]}, column {table.header[j]!r}: the time {what} line "
            f"{table.linenos[k]} ({cells[k + 1]!r} after {cells[k]!r}); times must strictly increase: remove "
            "duplicated rows or sort the file"
        )


def _timestamps_s(table: Table, j: int) -> tuple:
    """Seconds from the first sample, and the first timestamp as written."""
    import pandas as pd

    raw = table.column(j)
    cells = [c.replace(",", ".") for c in raw]
    kind = DATETIME if DATETIME.match(cells[0]) else TIME_OF_DAY
    bad = next((k for k, c in enumerate(cells) if not kind.match(c)), None)
    if bad is not None:
        raise CrossingFormatError(one_line(
            f"{table.source}, line {table.linenos[bad]}, column {table.header[j]!r}: {raw[bad]!r} is not a "
            f"timestamp like the first row's {raw[0]!r}; repair or delete that row"
        ))
    try:
        if kind is DATETIME:
            kw = {"format": "ISO8601"} if int(pd.__version__.split(".")[0]) >= 2 else {}
            stamps = pd.to_datetime(pd.Series(cells), utc=True, errors="coerce", **kw)
        else:
            stamps = pd.to_timedelta(pd.Series(cells), errors="coerce")
        missing = stamps.isna().to_numpy()
        seconds = None if missing.any() else (stamps - stamps.iloc[0]).dt.total_seconds().to_numpy(dtype=float)
    except (ValueError, OverflowError, TypeError) as exc:
        raise CrossingFormatError(one_line(
            f"{table.source}, column {table.header[j]!r}: cannot read the timestamps ({exc}); repair them"
        )) from None
    if seconds is None:
        k = int(np.flatnonzero(missing)[0])
        raise CrossingFormatError(
            f"{table.source}, line {table.linenos[k]}, column {table.header[j]!r}: {raw[k]!r} is not a "
            "valid timestamp; repair or delete that row"
        )
    return seconds, raw[0]

