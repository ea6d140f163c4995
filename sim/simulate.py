"""Simulate train crossings over a sweep of speeds.

:func:`simulate` runs the coupled model of :mod:`sim.solver` for every speed
and returns one :class:`ishm.Crossing` per speed, with the same channels and
metadata as a recorded crossing; :func:`simulate_to_folder` writes them as
crossing CSVs (one per speed) plus a manifest, running batches of speeds on
all cores or on a Dask cluster (:mod:`sim.execute`).  An interrupted run stops
all its workers and leaves only complete crossing files, without a manifest;
:mod:`sim.estimate` tells the size and time of a sweep before it starts.
The settings are :mod:`sim.settings`'s, the recorded channels and crossing
metadata :mod:`sim.outputs`'s, and the plan of a sweep (lead-in, track,
batches) :mod:`sim.planning`'s; the dependency runs one way, from here to them.
"""

from __future__ import annotations

import dataclasses

import json
import logging
import math
import os
import time
from pathlib import Path
from typing import Callable

import numpy as np
from scipy import signal
from threadpoolctl import threadpool_limits

from ishm.crossing import Crossing
from ishm.errors import ParameterError
from ishm.interrupt import Interrupted, signal_of, signals_deferred
from ishm.io.atomic import atomic_write, remove_temporaries
from sim.bridge import Bridge
from sim.estimate import estimate_sweep
from sim.execute import execute, stop_requested, worker_count
from sim.outputs import OutputMap, simulated_crossing
from sim.motion import check_moving, start_speed_m_s
from sim.planning import SweepJob, batch_count, batch_tracks, plan_sweep, speed_batches
from sim.settings import (CHANNEL_GROUPS, Irregularity, SimulationSettings, WheelOutOfRound, check_output_options,
                          check_speeds)
from sim.solver import CoupledModel, integrate_batch
from sim.train import Train

__all__ = ["Irregularity", "WheelOutOfRound", "SimulationSettings", "OutputMap", "simulate", "simulate_to_folder",
           "parse_speeds", "check_speeds", "check_output_options", "crossing_filename", "run_speed_kmh",
           "CHANNEL_GROUPS"]

log = logging.getLogger(__name__)

#: The plan of a sweep under its former private name, which tests/test_reference_solver.py imports.
_plan = plan_sweep


# =========================================================================== sweeps
def parse_speeds(text: str) -> np.ndarray:
    """Speeds in km/h from ``"135"``, ``"135,150,160"`` or ``"60:420:1"`` (start:stop:step, stop included)."""
    text = str(text).strip()
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) not in (2, 3):
                raise ValueError
            start, stop = parts[0], parts[1]
            step = parts[2] if len(parts) == 3 else 1.0
            if not step > 0 or stop < start:
                raise ParameterError(f"speed range {text!r} needs start <= stop and a step > 0 (km/h)")
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            speeds = start + step * np.arange(n)
        else:
            speeds = np.array([float(p) for p in text.split(",") if p.strip()])
    except ParameterError:
        raise
    except ValueError:
        raise ParameterError(
            f"cannot read speeds {text!r}; give km/h as 135, as a list 135,150,160 or as a range 60:420:1"
        ) from None
    return check_speeds(speeds)


def _run_job(job: SweepJob, stop_event: str | None = None):
    """Simulate one batch of speeds; return crossings, or write them and return summaries.

    ``stop_event`` names the Dask event of the run (:func:`sim.execute.stop_requested`):
    once it is set, no further file is written.  With a payload or a trainset
    per run (:attr:`SimulationSettings.runs_one_by_one`), each run is
    integrated on its own with its own train
    (:meth:`SimulationSettings.run_train`).
    """
    st = job.settings
    speeds = np.asarray(job.speeds_kmh, dtype=float)       # in the order they are integrated (speed_batches)
    acc = np.zeros(speeds.shape) if job.accelerations_m_s2 is None else np.asarray(job.accelerations_m_s2, float)
    if not st.runs_one_by_one:
        runs = [(job.train, speeds, acc, job.track)]
    else:
        runs = [(st.run_train(job.train, s), speeds[i:i + 1], acc[i:i + 1], job.track.run(i))
                for i, s in enumerate(speeds)]
    results = []
    for train, run_speeds, run_acc, track in runs:
        for crossing in _integrate(job, train, run_speeds, track, run_acc):
            if job.folder is None:
                results.append(crossing)
            elif stop_requested(stop_event):
                return results
            else:
                results.append(_summary(crossing, _write(crossing, job).name))
    return results


def _integrate(job: SweepJob, train: Train, speeds: np.ndarray, track, accelerations: np.ndarray):
    """The crossings of ``train`` at ``speeds`` (km/h) over ``track``, integrated in lock-step.

    ``speeds`` are the runs' speeds at the bridge, in the order they are
    integrated (record length non-increasing), ``accelerations`` theirs, m/s².
    """
    st = job.settings
    ax = train.axle_x_m
    lead = job.lead_in_m + (ax - ax[0])
    k = st.oversampling(job.bridge, train)
    dt = 1.0 / (st.fs_hz * k)
    model = CoupledModel(job.bridge, train, dt)
    outputs = OutputMap(job.bridge, train, st)
    if np.any(accelerations):
        v = start_speed_m_s(speeds / 3.6, accelerations, job.lead_in_m)
        t_end = check_moving(speeds / 3.6, accelerations, v, lead[-1] + job.bridge.span_m, st.lead_out_s)
        moving = {"accelerations_m_s2": accelerations}
    else:
        v = speeds / 3.6
        t_end = (lead[-1] + job.bridge.span_m) / v + st.lead_out_s
        moving = {}
    n_out = np.floor(t_end * st.fs_hz + 1e-9).astype(int) + 1
    n_steps = (n_out - 1) * k
    store = 1 if (k > 1 and st.anti_alias) else k
    # one BLAS thread: the step's matrix products are too small to gain from
    # threads, which cost 2-4x in synchronisation (and oversubscribe the cores
    # when several workers run)
    with threadpool_limits(limits=1, user_api="blas"):
        records = integrate_batch(model, v, lead, n_steps, track, outputs, store_every=store, **moving)
    for i, (s_kmh, rec) in enumerate(zip(speeds, records)):
        data = rec
        if store == 1 and k > 1:
            sos = signal.butter(8, 0.4 * st.fs_hz, fs=st.fs_hz * k, output="sos")
            data = signal.sosfiltfilt(sos, rec, axis=0)[::k]
        data = _add_sensor_effects(data, outputs.channels, st, s_kmh)
        yield simulated_crossing(job.bridge, train, st, outputs.channels, dt, job.lead_in_m, float(s_kmh),
                                 data[: n_out[i]], acceleration_m_s2=float(accelerations[i]))


def _write(crossing: Crossing, job: SweepJob) -> Path:
    from ishm.io import write_crossing, write_crossing_npz

    path = Path(job.folder) / crossing_filename(run_speed_kmh(crossing), job.file_format)
    if job.file_format == "npz":
        return write_crossing_npz(crossing, path)
    return write_crossing(crossing, path, precision=job.precision)


def crossing_filename(speed_kmh: float, file_format: str = "csv") -> str:
    """File name of the crossing at ``speed_kmh``: ``crossing_0135p00kmh.csv`` (or ``.npz``)."""
    return f"crossing_{speed_kmh:07.2f}".replace(".", "p") + f"kmh.{file_format}"


def run_speed_kmh(crossing: Crossing) -> float:
    """The speed, km/h, that keys a simulated run (its file name, its seeds): its speed at the bridge.

    That is ``crossing.speed_kmh`` at constant speed; an accelerating run's
    ``speed_kmh`` is its mean on the bridge, and its key
    ``extra["entry_speed_kmh"]``.
    """
    return float(crossing.extra.get("entry_speed_kmh", crossing.speed_kmh))


def _summary(crossing: Crossing, filename: str) -> dict:
    peaks = {c.name: float(np.max(np.abs(crossing.data[:, i]))) for i, c in enumerate(crossing.channels)}
    summary = {"file": filename, "speed_kmh": crossing.speed_kmh, "entry_time_s": crossing.entry_time_s,
               "n_samples": crossing.n_samples, "peak_abs": peaks}
    if "entry_speed_kmh" in crossing.extra:      # an accelerating run: speed_kmh is its mean on the bridge
        summary.update(entry_speed_kmh=crossing.extra["entry_speed_kmh"],
                       acceleration_m_s2=crossing.extra["acceleration_m_s2"])
    return summary


def _add_sensor_effects(data: np.ndarray, channels, st: SimulationSettings, speed_kmh: float) -> np.ndarray:
    acc = [i for i, c in enumerate(channels) if c.quantity == "acceleration"]
    if not acc or (st.noise_rms_m_s2 == 0 and st.quantisation_m_s2 is None):
        return data
    data = np.array(data, copy=True)
    if st.noise_rms_m_s2 > 0:
        rng = np.random.default_rng([int(st.seed), int(round(speed_kmh * 1000))])
        data[:, acc] += st.noise_rms_m_s2 * rng.standard_normal((data.shape[0], len(acc)))
    if st.quantisation_m_s2 is not None:
        q = st.quantisation_m_s2
        data[:, acc] = np.round(data[:, acc] / q) * q
    return data


def simulate(bridge: Bridge, train: Train, speeds_kmh, settings: SimulationSettings | None = None, *,
             workers: int | None = 1, scheduler: str | None = None, n_batches: int | None = None,
             progress: Callable | None = None) -> list:
    """Simulate one crossing per speed.

    Parameters
    ----------
    bridge : Bridge
    train : Train
    speeds_kmh : float or sequence of float
        Train speeds, km/h: at the bridge's first support, when the runs
        accelerate (``settings.acceleration_m_s2``, one value or one per
        speed in this order).
    settings : SimulationSettings
    workers : int or None
        Processes; ``None`` uses all cores.
    scheduler : str or None
        Address of a Dask scheduler to run the batches on instead.
    n_batches : int or None
        Groups of speeds integrated in lock-step (default: 2 per worker, one
        in-process batch when ``workers`` is 1).
    progress : callable(done, total) or None
        Called with the crossings done and their total: 0 at the start, then
        as each batch finishes.

    Returns
    -------
    list of Crossing
        In the order of ``speeds_kmh``.  An accelerating run's crossing
        carries its speed profile, and its ``speed_kmh`` is its mean speed on
        the bridge (:func:`sim.outputs.simulated_crossing`).
    """
    settings = settings or SimulationSettings()
    speeds = check_speeds(speeds_kmh)
    worker_count(workers)
    running, lead_in, track, duration = plan_sweep(bridge, train, settings, speeds)
    groups = speed_batches(speeds, batch_count(n_batches, workers, scheduler), duration,
                           lock_step=not settings.runs_one_by_one)
    tracks = batch_tracks(bridge, train, settings, speeds, groups, track)
    jobs = [SweepJob(bridge, running, settings, b, t, lead_in, accelerations_m_s2=_accelerations(duration, b))
            for b, t in zip(groups, tracks)]
    batches = execute(_run_job, jobs, workers=workers, scheduler=scheduler, progress=progress,
                      weights=[g.size for g in groups])
    results = [c for batch in batches for c in batch]
    by_speed = {run_speed_kmh(c): c for c in results}
    return [by_speed[float(s)] for s in speeds]


def _accelerations(duration, speeds_kmh: np.ndarray):
    """The accelerations (m/s²) of a batch's runs, or None when they all run at constant speed."""
    return duration.accelerations_m_s2(speeds_kmh) if duration.accelerates else None


def _check_folder(folder: Path) -> None:
    """Raise ParameterError unless ``folder`` is, or can be created as, a writable folder (creates nothing)."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ParameterError(f"cannot create output folder {folder}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        what = "output folder" if existing == folder else "folder"
        raise ParameterError(f"{what} {existing} is not writable; choose another output folder with --out")


def simulate_to_folder(bridge: Bridge, train: Train, speeds_kmh, folder, settings: SimulationSettings | None = None,
                       *, workers: int | None = None, scheduler: str | None = None, n_batches: int | None = None,
                       precision: int | None = 10, file_format: str = "csv",
                       progress: Callable | None = None, before_start: Callable | None = None) -> Path:
    """Simulate and write one crossing file per speed plus ``manifest.json`` into ``folder``.

    ``file_format`` is ``"csv"`` (the crossing CSV) or ``"npz"`` (compact
    binary, :func:`ishm.io.write_crossing_npz`); :func:`ishm.io.read_crossing`
    reads both.

    The manifest is written last, so a folder without one is an unfinished run;
    each crossing file is written to a temporary file and renamed, so it is
    either complete under its final name or absent.  Returns the manifest's
    path.

    ``before_start``, if given, is called with the run's
    :class:`sim.estimate.SweepEstimate` once every argument and the folder
    have been checked and before anything is created or started; it may raise
    (an :class:`ishm.errors.IshmError`) to refuse the run.

    Raises
    ------
    ishm.interrupt.Interrupted
        On SIGINT (and SIGTERM where it is turned into an exception, as
        ``ishm`` does): the workers are stopped, temporary files and the
        manifest removed, and the message says how many crossings were
        written.
    """
    settings = settings or SimulationSettings()
    speeds = check_speeds(speeds_kmh)
    check_output_options(file_format, precision)
    worker_count(workers)
    running, lead_in, track, duration = plan_sweep(bridge, train, settings, speeds)   # validates before any write
    folder = Path(folder)
    _check_folder(folder)
    if before_start is not None:
        before_start(estimate_sweep(bridge, train, speeds, settings, file_format=file_format, precision=precision,
                                    workers=workers, scheduler=scheduler, n_batches=n_batches))
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"cannot create output folder {folder}: {exc.strerror}") from None
    manifest = folder / "manifest.json"
    if manifest.exists():
        manifest.unlink()
    names = [crossing_filename(float(v), file_format) for v in speeds]
    remove_temporaries(folder, names + [manifest.name])     # left by a run that was killed outright
    groups = speed_batches(speeds, batch_count(n_batches, workers, scheduler), duration,
                           lock_step=not settings.runs_one_by_one)
    tracks = batch_tracks(bridge, train, settings, speeds, groups, track)
    # on a Dask cluster the workers return the crossings and this process writes them: a worker's
    # disk is not the user's (no shared file system is assumed)
    worker_folder = None if scheduler is not None else str(folder)
    jobs = [SweepJob(bridge, running, settings, b, t, lead_in, worker_folder, precision, file_format,
                     _accelerations(duration, b)) for b, t in zip(groups, tracks)]
    started_s = time.time()
    try:
        batches = execute(_run_job, jobs, workers=workers, scheduler=scheduler, progress=progress,
                          weights=[g.size for g in groups])
        if scheduler is not None:
            here = dataclasses.replace(jobs[0], folder=str(folder))
            batches = [[_summary(c, _write(c, here).name) for c in batch] for batch in batches]
        summaries = sorted((s for batch in batches for s in batch),
                           key=lambda s: s.get("entry_speed_kmh", s["speed_kmh"]))
        doc = {
            "format": "ishm-simulation-manifest",
            "version": 1,
            "bridge": bridge.to_dict(),
            "train": running.to_dict(),
            "settings": settings.to_dict(),
            "crossings": summaries,
        }
        with atomic_write(manifest, "w", encoding="utf-8") as fh:
            fh.write(json.dumps(doc, indent=1))
    except KeyboardInterrupt as exc:            # SIGINT, or SIGTERM as ishm.interrupt.Interrupted
        with signals_deferred():
            written = _abandon(folder, names, started_s)
        raise Interrupted(signal_of(exc), f"{written} of {len(names)} crossings written to "
                                          f"{folder}{os.sep}, no manifest") from None
    except BaseException:
        _abandon(folder, names, started_s)
        raise
    return manifest


def _abandon(folder: Path, names: list, started_s: float) -> int:
    """Clean up a stopped run: remove temporaries and any manifest; return how many crossing files it wrote."""
    remove_temporaries(folder, names + ["manifest.json"])
    (folder / "manifest.json").unlink(missing_ok=True)
    written = 0
    for name in names:
        try:
            # a second of slack for file systems whose time stamps lag the clock
            written += (folder / name).stat().st_mtime >= started_s - 1.0
        except FileNotFoundError:
            continue
    return written
