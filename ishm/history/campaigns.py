"""Campaigns from crossings: grouped by bridge and time window, identified in parallel, returned to the caller.

A crossing names its bridge and time in its metadata (``extra``): :data:`BRIDGE_KEY` (the bridge id),
:data:`TIME_KEY` (the time of its first sample, ISO 8601, UTC unless it says otherwise) and,
optionally, :data:`TEMPERATURE_KEY` (°C).  :func:`plan_campaigns` groups crossings of one bridge
into campaigns: a campaign starts with a bridge's earliest crossing not yet in one and holds its
crossings within ``window_h`` hours of it.  :func:`identify_campaigns` identifies each campaign on
local worker processes or a Dask cluster (:func:`sim.execute.execute`) and returns the
:class:`~ishm.history.HistoryRecord` of each to the caller, which stores them: the workers write
nothing, so no shared filesystem is needed (on Dask the crossings travel with the job).
"""

from __future__ import annotations

import datetime as _dt
import logging
from dataclasses import dataclass
from pathlib import Path

from ishm import __version__
from ishm.errors import IshmError
from ishm.history.record import HistoryRecord, format_utc, parse_utc, record_from_identification
from ishm.methods import DEFAULT_METHOD
from ishm.refers_to import LOADED

__all__ = ["CampaignJob", "plan_campaigns", "identify_campaigns", "identify_job", "BRIDGE_KEY", "TIME_KEY",
           "TEMPERATURE_KEY", "DEFAULT_WINDOW_H"]

log = logging.getLogger(__name__)

BRIDGE_KEY = "bridge_id"
TIME_KEY = "start_time"          # as `ishm cut` writes it
TEMPERATURE_KEY = "temperature_c"
DEFAULT_WINDOW_H = 24.0


@dataclass(frozen=True)
class CampaignJob:
    """One campaign to identify: its bridge, its crossing files (in time order) and their metadata.

    ``crossings`` is None for local workers (they read the files) and the crossings themselves for a
    Dask cluster (whose workers may not see this machine's files).
    """

    bridge_id: str
    files: tuple
    start_utc: _dt.datetime
    end_utc: _dt.datetime
    trains: tuple
    temperature_c: float | None
    options: dict
    crossings: tuple | None = None


def _crossing_time(crossing, path) -> tuple:
    extra = crossing.extra or {}
    bridge = extra.get(BRIDGE_KEY)
    if bridge in (None, ""):
        raise IshmError(f"{path}: the crossing names no bridge (metadata {BRIDGE_KEY!r}); give --bridge ID for "
                        "crossings of one bridge")
    if extra.get(TIME_KEY) in (None, ""):
        raise IshmError(f"{path}: the crossing has no time (metadata {TIME_KEY!r}, ISO 8601 UTC of its first sample); "
                        "campaigns are grouped by it")
    start = parse_utc(extra[TIME_KEY], what=f"{path}: {TIME_KEY}")
    return str(bridge), start, start + _dt.timedelta(seconds=crossing.duration_s)


def plan_campaigns(files, *, bridge_id: str | None = None, window_h: float = DEFAULT_WINDOW_H,
                   options: dict | None = None) -> list:
    """The campaigns of crossing ``files``: grouped by bridge and ``window_h`` (hours), in time order.

    ``bridge_id`` names the bridge of crossings that do not name one.  Each file is read once for its
    metadata (the samples are not kept).

    Raises
    ------
    IshmError
        A file that cannot be read, or a crossing without a bridge or a time.
    """
    from ishm.io import read_crossing

    if not window_h > 0:
        raise IshmError(f"--window {window_h:g} must be a positive number of hours")
    seen = []
    for path in files:
        c = read_crossing(path)
        if bridge_id is not None and not (c.extra or {}).get(BRIDGE_KEY):
            c = c.replace(extra={**c.extra, BRIDGE_KEY: bridge_id})
        bridge, start, end = _crossing_time(c, path)
        name = None if c.train is None else c.train.name
        seen.append((bridge, start, end, str(path), name, (c.extra or {}).get(TEMPERATURE_KEY)))
    seen.sort()
    jobs, current = [], []
    for item in seen:
        if current and (item[0] != current[0][0] or item[1] - current[0][1] > _dt.timedelta(hours=window_h)):
            jobs.append(_job(current, options or {}))
            current = []
        current.append(item)
    if current:
        jobs.append(_job(current, options or {}))
    log.info("%d crossing(s) in %d campaign(s) of %d bridge(s)", len(seen), len(jobs), len({j.bridge_id for j in jobs}))
    return jobs


def _job(items, options) -> CampaignJob:
    temps = [float(t) for *_, t in items if t is not None]
    return CampaignJob(items[0][0], tuple(i[3] for i in items), items[0][1], max(i[2] for i in items),
                       tuple(i[4] or "unknown" for i in items), sum(temps) / len(temps) if temps else None, options)


def identify_job(job: CampaignJob, stop_event: str | None = None) -> HistoryRecord:
    """Identify one campaign (in a worker) and return its record; the worker writes nothing.

    A campaign the identification rejects (:class:`~ishm.errors.IshmError`, e.g. a crossing whose speed
    varies too much) becomes a refusal whose reason is ``"not identified: <the error>"``, so one bad
    campaign does not stop the others; such a refusal's ``refers_to`` is the loaded frequency (the one
    the bogies see), as nothing was identified.  A crossing that cannot be read still raises.
    """
    from ishm.identification import identify
    from ishm.io import read_crossing

    crossings = list(job.crossings) if job.crossings is not None else [read_crossing(f) for f in job.files]
    speeds = [c.speed_kmh for c in crossings]
    temperature_from = None if job.temperature_c is None else "the crossings' metadata"
    try:
        result = identify(crossings, files=[Path(f).name for f in job.files], **job.options)
    except IshmError as exc:
        log.warning("%s %s: not identified: %s", job.bridge_id, format_utc(job.start_utc), exc)
        return HistoryRecord(job.bridge_id, job.start_utc, job.end_utc, None, None, f"not identified: {exc}", LOADED,
                             job.options.get("method", DEFAULT_METHOD), __version__, 0, 0, len(job.files),
                             trains=job.trains, speeds_kmh=() if None in speeds else speeds,
                             temperature_c=job.temperature_c, temperature_from=temperature_from,
                             identification={"error": str(exc), "files": [Path(f).name for f in job.files]})
    return record_from_identification(result.to_dict(), bridge_id=job.bridge_id, start_utc=job.start_utc,
                                      end_utc=job.end_utc, trains=job.trains, speeds_kmh=speeds,
                                      temperature_c=job.temperature_c, temperature_from=temperature_from)


def _with_crossings(job: CampaignJob) -> CampaignJob:
    from dataclasses import replace

    from ishm.io import read_crossing

    return replace(job, crossings=tuple(read_crossing(f) for f in job.files))


def identify_campaigns(jobs, *, workers: int | None = 1, scheduler: str | None = None, chunk: int | None = None,
                       progress=None) -> list:
    """Identify ``jobs`` (:func:`plan_campaigns`) in parallel; their records, in the order of ``jobs``.

    Parameters
    ----------
    jobs : sequence of CampaignJob
    workers : int or None
        Local processes (None: one per core); ignored with ``scheduler``.
    scheduler : str or None
        A Dask scheduler's address: the crossings are read here and sent with each job.
    chunk : int or None
        Campaigns sent at a time (bounds the memory the crossings take; default 4 per worker, 16 on Dask).
    progress : callable(done, total) or None
    """
    from sim.execute import execute, worker_count

    jobs = list(jobs)
    size = chunk or (16 if scheduler else 4 * worker_count(workers))
    records = []
    for first in range(0, len(jobs), size):
        part = jobs[first:first + size]
        if scheduler is not None:
            part = [_with_crossings(j) for j in part]
        done = len(records)
        records += execute(identify_job, part, workers=workers, scheduler=scheduler,
                           progress=None if progress is None else (lambda d, t: progress(done + d, len(jobs))))
        log.info("identified %d of %d campaign(s); last %s %s", len(records), len(jobs), part[-1].bridge_id,
                 format_utc(part[-1].start_utc))
    return records
