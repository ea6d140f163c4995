"""Simulate journeys along a line and write them as a logger would: recordings, GPS logs and the bridge register.

:func:`simulate_journeys_to_folder` runs ``n`` journeys over one line (one
irregularity profile; journey ``k`` on day ``k`` with its own speeds, sensor
noise, GPS errors and, with a scatter, its own trainset) and writes into one
folder:

``journey_01.mf4`` (or ``.tdms``, ``.h5``), ...
    The recordings (:func:`ishm.journey.formats.write_recording`), with the
    GPS stream as latitude/longitude channels unless it goes into a log.
``journey_01.nmea`` (or ``.gpx``), ...
    With ``gps_log``: each journey's GPS fixes beside its recording.
``register.csv``
    The bridge register (support coordinates, span, frequency, mass, track).
``journeys.json``
    Written last: every journey's files, start time, speeds and true entry
    times.  A folder without it is unfinished.

Every file is written under a temporary name and renamed into place.
:func:`estimate_journeys` says beforehand how long the recordings are, how
many bytes they take and roughly how long the simulation runs.
"""

from __future__ import annotations

import csv
import datetime as _dt
import io
import json
import logging
from dataclasses import dataclass, replace
from pathlib import Path

from ishm.errors import ParameterError
from ishm.interrupt import Interrupted, signal_of
from ishm.io.atomic import atomic_write
from sim.estimate import RUN_STEP_COST_PER_DOF_S, STEP_COST_S, duration_text, size_text
from sim.journey import JourneySettings, plan_journey, register_rows, simulate_journey
from sim.line import Line, with_speeds
from sim.train import Train

__all__ = ["JourneysEstimate", "estimate_journeys", "simulate_journeys_to_folder", "journey_settings",
           "RECORDING_FORMATS", "GPS_LOGS", "JOURNEYS_FORMAT"]

logger = logging.getLogger(__name__)

#: ``file_format`` -> suffix of the recordings.
RECORDING_FORMATS = {"mf4": ".mf4", "tdms": ".tdms", "h5": ".h5"}
#: ``gps_log`` -> suffix of the GPS logs (None: GPS channels in the recording).
GPS_LOGS = {"nmea": ".nmea", "gpx": ".gpx"}
#: The ``format`` of ``journeys.json``.
JOURNEYS_FORMAT = "ishm-journeys"
_BYTES_PER_SAMPLE = 8.0              # float64 in every format
_SEED_STRIDE = 1000                  # journey k of seed s has noise/GPS seed s * 1000 + k


@dataclass(frozen=True)
class JourneysEstimate:
    """Size and duration of a set of journeys, before they are simulated.

    Attributes
    ----------
    n_journeys, n_bridges, n_channels : int
    record_s : float
        Length of all recordings together, s.
    bytes : float
        Disk space of the recordings, bytes (the GPS and register are small).
    seconds : float
        Rough wall-clock time of the simulation on one core, s.
    """

    n_journeys: int
    n_bridges: int
    n_channels: int
    record_s: float
    fs_hz: float
    bytes: float
    seconds: float

    def describe(self) -> str:
        return (f"{self.n_journeys} journey(s) past {self.n_bridges} bridge(s), {self.record_s / 60:.1f} min of "
                f"records, {self.n_channels} channels at {self.fs_hz:g} Hz: about {size_text(self.bytes)}, "
                f"about {duration_text(self.seconds)}")


def journey_settings(line: Line, base: JourneySettings, k: int, start_time: _dt.datetime) -> JourneySettings:
    """The settings of journey ``k`` (0-based): day ``k`` after ``start_time``, its own noise and GPS seed."""
    return replace(base, origin=line.origin, bearing_deg=line.bearing_deg, line_end_m=line.end_m,
                   start_time=start_time + _dt.timedelta(days=k), seed=base.seed * _SEED_STRIDE + k)


def estimate_journeys(line: Line, train: Train, speeds, settings: JourneySettings) -> JourneysEstimate:
    """What :func:`simulate_journeys_to_folder` will write and roughly take (a priori; checks the line too)."""
    record_s = seconds = 0.0
    n_channels = 0
    samples = 0
    for k, v in enumerate(speeds):
        plan = plan_journey(with_speeds(line, v), train, replace(settings, line_end_m=line.end_m))
        record_s += plan.duration_s
        samples += plan.n_samples * plan.n_channels
        n_channels = plan.n_channels
        seconds += plan.integration_steps * (STEP_COST_S + RUN_STEP_COST_PER_DOF_S * plan.vehicle_dofs)
    return JourneysEstimate(len(speeds), len(line.bridges), n_channels, record_s, settings.fs_hz,
                            samples * _BYTES_PER_SAMPLE, seconds)


def simulate_journeys_to_folder(line: Line, train: Train, speeds, folder, settings: JourneySettings | None = None, *,
                                file_format: str = "mf4", gps_log: str | None = None, scatter: float = 0.0,
                                before_start=None, report=None) -> Path:
    """Simulate one journey per entry of ``speeds`` and write them, the GPS logs and the register into ``folder``.

    Parameters
    ----------
    line : Line
    train : Train
    speeds : sequence of tuples
        Each journey's speed over each bridge, km/h (:func:`sim.line.journey_speeds`).
    folder : path
        Created if missing.
    settings : JourneySettings
        The recording and GPS; its ``start_time`` is journey 1's, each next
        journey a day later; its ``seed`` seeds the noise and GPS errors.
    file_format : {"mf4", "tdms", "h5"}
    gps_log : {None, "nmea", "gpx"}
        None: the GPS stream as channels of the recording; else a log beside it.
    scatter : float
        Relative std of the trainset's masses and suspension, drawn per journey (0: the same train).
    before_start : callable(JourneysEstimate) or None
        Called with the estimate before anything is simulated.
    report : callable(str) or None
        Called with a one-line summary of each file written.

    Returns
    -------
    Path
        ``journeys.json``.

    Raises
    ------
    ParameterError
        A bad format or GPS log kind, or a line the journeys cannot run on.
    ishm.interrupt.Interrupted
        On SIGINT/SIGTERM, saying what was written (never ``journeys.json``).
    """
    st = settings or JourneySettings()
    if file_format not in RECORDING_FORMATS:
        raise ParameterError(f"file_format={file_format!r} must be one of {', '.join(RECORDING_FORMATS)}")
    if gps_log is not None and gps_log not in GPS_LOGS:
        raise ParameterError(f"gps_log={gps_log!r} must be one of {', '.join(GPS_LOGS)} (or None: in the recording)")
    if not 0.0 <= scatter <= 0.2:
        raise ParameterError(f"scatter={scatter:g} must be a relative standard deviation in [0, 0.2]")
    speeds = [tuple(v) for v in speeds]
    estimate = estimate_journeys(line, train, speeds, st)
    if before_start is not None:
        before_start(estimate)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "journeys.json").unlink(missing_ok=True)
    say = report or (lambda line_: logger.info("%s", line_))
    entries = []
    try:
        for k, v in enumerate(speeds):
            entries.append(_one_journey(line, train, v, k, st, folder, file_format, gps_log, scatter, say))
            if k == 0:
                _write_register(line, journey_settings(line, st, 0, st.start_time), folder, say)
    except KeyboardInterrupt as exc:            # SIGINT, or SIGTERM as ishm.interrupt.Interrupted
        raise Interrupted(signal_of(exc), f"{len(entries)} of {len(speeds)} journeys written to {folder}, "
                                          "no journeys.json") from None
    doc = {"format": JOURNEYS_FORMAT, "version": 1, "line": line.source, "register": "register.csv",
           "train": train.name, "fs_hz": st.fs_hz,
           "gps_rate_hz": st.gps_rate_hz, "gps_sigma_m": st.gps_sigma_m, "journeys": entries}
    with atomic_write(folder / "journeys.json", "w", encoding="utf-8") as fh:
        fh.write(json.dumps(doc, indent=1, allow_nan=False))
    say(f"wrote journeys.json: {len(entries)} journey(s), their speeds and true entry times")
    return folder / "journeys.json"


def _one_journey(line, train, speeds_kmh, k, st, folder, file_format, gps_log, scatter, say) -> dict:
    """Simulate journey ``k`` and write its recording (and GPS log); its entry of journeys.json."""
    from ishm.journey.formats import write_recording
    import numpy as np

    from ishm.journey.gps import Fixes, write_gpx, write_nmea
    from ishm.journey.recording import Recording

    settings = journey_settings(line, st, k, st.start_time)
    running = train.with_scatter(scatter, seed=settings.seed) if scatter > 0 else train
    journey = simulate_journey(with_speeds(line, speeds_kmh), running, settings)
    rec = journey.recording
    stem = f"journey_{k + 1:02d}"
    entry = {"recording": stem + RECORDING_FORMATS[file_format], "start_time": _iso(settings.start_time),
             "duration_s": round(rec.duration_s, 3), "seed": settings.seed,
             "bridges": [{"id": b.id, "speed_kmh": b.speed_kmh, "entry_time_s": journey.entry_times_s[b.id]}
                         for b in journey.bridges]}
    gps_where = "GPS channels lat/lon in the file"
    if gps_log is not None:
        lat, lon = rec.position_channels()["latitude"], rec.position_channels()["longitude"]
        fixes = Fixes(lat.times(), lat.values, lon.values, None, np.full(lat.n_samples, float(st.gps_sigma_m)),
                      rec.source)                 # the simulation's own error, 0 for exact fixes
        log_name = stem + GPS_LOGS[gps_log]
        (write_nmea if gps_log == "nmea" else write_gpx)(fixes, rec.start_time, folder / log_name)
        say(f"wrote {log_name}: {fixes.times_s.size} GPS fixes at {st.gps_rate_hz:g} Hz, sigma "
            f"{st.gps_sigma_m:g} m" + _dropout_text(st))
        entry["gps_log"] = log_name
        gps_where = f"GPS in {log_name}"
        rec = Recording(rec.start_time, [c for c in rec.channels if c.quantity not in ("latitude", "longitude")],
                        train=rec.train, extra=rec.extra, source=rec.source)
    path = write_recording(rec, folder / entry["recording"])
    n_acc = len(rec.acceleration_channels())
    speeds_text = ", ".join(f"{b.id} {b.speed_kmh:.0f}" for b in journey.bridges)
    say(f"wrote {path.name}: {_iso(rec.start_time)}, {rec.duration_s:.0f} s, {n_acc} channels at "
        f"{st.fs_hz:g} Hz, {gps_where}; km/h {speeds_text} ({size_text(path.stat().st_size)})")
    return entry


def _write_register(line: Line, settings: JourneySettings, folder: Path, say) -> None:
    """``register.csv``: every bridge by its supports' coordinates (the GPS stream's kind)."""
    rows = register_rows(line.bridges, settings)
    table = io.StringIO()
    w = csv.DictWriter(table, list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    with atomic_write(folder / "register.csv", "w", encoding="utf-8", newline="") as fh:
        fh.write(table.getvalue())
    say(f"wrote register.csv: {len(rows)} bridge(s) by their supports' coordinates ("
        + ", ".join(f"{b.id} {b.bridge.span_m:g} m" for b in line.bridges) + ")")


def _dropout_text(st: JourneySettings) -> str:
    if not st.gps_dropouts_s:
        return ""
    return ", dropouts " + ", ".join(f"{a:g}-{a + d:g} s" for a, d in st.gps_dropouts_s)


def _iso(t: _dt.datetime) -> str:
    return t.astimezone(_dt.timezone.utc).isoformat().replace("+00:00", "Z")


