"""How big and how long a sweep of simulated crossings will be, before running it.

:func:`estimate_sweep` works a priori, in well under a second even for
100,000 speeds: the record length at each speed follows from the train's
length, the span, the lead-in and the free-decay time; the samples from the
record length, the sampling rate and the channels; the bytes from the samples
and the file format; the time from a cost model of the integrator.  The
sizes are close (a crossing CSV's digits vary with its values); the time is
rough, as it depends on the machine and its load.

A sweep over any of :data:`MAX_CROSSINGS`, :data:`MAX_BYTES` or
:data:`MAX_SECONDS` is refused by :meth:`SweepEstimate.check_limits` (the
``ishm simulate`` command runs it only with ``--yes``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ishm.errors import ParameterError
from ishm.io.native import csv_header, npz_metadata
from sim.bridge import Bridge
from sim.execute import worker_count
from sim.outputs import simulated_crossing
from sim.planning import batch_count, speed_batches, sweep_geometry
from sim.settings import SimulationSettings, check_output_options, check_speeds
from sim.train import Train

__all__ = ["SweepEstimate", "estimate_sweep", "MAX_CROSSINGS", "MAX_BYTES", "MAX_SECONDS"]

#: Most crossings a sweep may have without being confirmed (a folder of more is hard to handle).
MAX_CROSSINGS = 20_000
#: Most bytes a sweep may write without being confirmed (5 GB).
MAX_BYTES = 5.0e9
#: Longest estimated run time, s, a sweep may take without being confirmed (2 hours).
MAX_SECONDS = 2 * 3600.0

# The costs are CPU time on one core of the development machine (a 2-core x86-64), so the time
# estimated is for a machine not busy with other work, and rough.

#: Cost of one lock-step of a batch, s (whatever the number of runs in it).
STEP_COST_S = 80e-6
#: Cost of one step of one run per vehicle degree of freedom (body DOFs + wheelsets), s.
RUN_STEP_COST_PER_DOF_S = 0.2e-6
#: Cost of writing one value to a crossing CSV (formatting included), s.
CSV_VALUE_COST_S = 0.4e-6
#: Cost of writing one value to a crossing .npz, s.
NPZ_VALUE_COST_S = 0.02e-6
#: Mean characters of a sample in a crossing CSV beyond its significant digits: the sign (half of
#: them), "0." and leading zeros or an exponent, and the comma (measured on simulated crossings
#: with sensor noise: 2.2-2.5 besides the comma).
CSV_EXTRA_CHARS = 3.4
#: Bytes of a crossing .npz beyond its float64 samples and its metadata (zip and .npy headers).
NPZ_OVERHEAD_BYTES = 600


@dataclass(frozen=True)
class SweepEstimate:
    """The size and duration of a sweep, estimated before it runs.

    Attributes
    ----------
    n_crossings : int
        One per speed.
    n_samples : int
        Samples over all crossings (per channel).
    n_channels : int
    bytes : float
        Disk space of the crossing files, bytes.
    seconds : float or None
        Rough wall-clock time, s, on ``workers`` local processes; ``None`` on a
        Dask cluster, whose size is not known here.
    file_format : str
        ``csv`` or ``npz``.
    workers : int
        Local processes the time is for.
    """

    n_crossings: int
    n_samples: int
    n_channels: int
    bytes: float
    seconds: float | None
    file_format: str
    workers: int

    def describe(self) -> str:
        """One line, e.g. ``361 crossings, about 2.1 GB of CSV, roughly 40 min on 2 workers``."""
        when = ("time not estimated on a Dask cluster" if self.seconds is None
                else f"roughly {duration_text(self.seconds)} on {self.workers} worker{'s' * (self.workers != 1)}")
        return (f"{self.n_crossings} crossing{'s' * (self.n_crossings != 1)}, about {size_text(self.bytes)} of "
                f"{self.file_format.upper()}, {when}")

    def over_limits(self) -> list:
        """The limits this sweep exceeds, as phrases (empty if none)."""
        over = []
        if self.n_crossings > MAX_CROSSINGS:
            over.append(f"more than {MAX_CROSSINGS} crossings")
        if self.bytes > MAX_BYTES:
            over.append(f"more than {size_text(MAX_BYTES)}")
        if self.seconds is not None and self.seconds > MAX_SECONDS:
            over.append(f"longer than {duration_text(MAX_SECONDS)}")
        return over

    def check_limits(self) -> None:
        """Raise ParameterError, with the estimate in the message, if the sweep exceeds a limit."""
        over = self.over_limits()
        if over:
            raise ParameterError(
                f"this sweep is too big to start unconfirmed ({' and '.join(over)}): {self.describe()}; "
                "narrow --speeds, lower --fs, choose fewer --channels or --format npz, or pass --yes to run it"
            )


def estimate_sweep(bridge: Bridge, train: Train, speeds_kmh, settings: SimulationSettings | None = None, *,
                   file_format: str = "csv", precision: int | None = 10, workers: int | None = None,
                   scheduler: str | None = None, n_batches: int | None = None) -> SweepEstimate:
    """Estimate what :func:`sim.simulate.simulate_to_folder` with these arguments will write and take.

    Parameters are those of :func:`~sim.simulate.simulate_to_folder`; ``workers``
    ``None`` means one process per core.

    Returns
    -------
    SweepEstimate
    """
    settings = settings or SimulationSettings()
    given = check_speeds(speeds_kmh)
    speeds = np.sort(given)
    check_output_options(file_format, precision)
    running, lead_in, outputs, duration = sweep_geometry(bridge, train, settings, given)
    n_out = np.floor(duration(speeds) * settings.fs_hz + 1e-9).astype(np.int64) + 1
    n_ch = outputs.n_channels
    k = settings.oversampling(bridge, running)
    sample = simulated_crossing(bridge, running, settings, outputs.channels, 1.0 / (settings.fs_hz * k), lead_in,
                                float(np.median(speeds)), np.zeros((2, n_ch)))
    n_total = int(n_out.sum())
    if file_format == "csv":
        digits = 17 if precision is None else int(precision)
        per_row = _time_chars(int(n_out.max()), settings.fs_hz) + 1 + n_ch * (digits + CSV_EXTRA_CHARS)
        size = speeds.size * len(csv_header(sample).encode()) + n_total * per_row
        write_cost = CSV_VALUE_COST_S * (n_ch + 1)
    else:
        size = speeds.size * (len(npz_metadata(sample).encode()) + NPZ_OVERHEAD_BYTES) + n_total * n_ch * 8.0
        write_cost = NPZ_VALUE_COST_S * n_ch
    n_workers = worker_count(workers)
    seconds = None
    if scheduler is None:
        matrices = running.matrices()
        run_step = RUN_STEP_COST_PER_DOF_S * (matrices.n_body_dofs + matrices.n_wheelsets)
        one_by_one = settings.runs_one_by_one
        groups = speed_batches(speeds, batch_count(n_batches, workers, scheduler), duration,
                               lock_step=not one_by_one)
        n_workers = min(n_workers, len(groups))          # as execute: one batch runs in this process
        costs = []
        for g in groups:
            steps = (np.floor(duration(g) * settings.fs_hz + 1e-9) + 1) * k
            # a batch's lock-step costs its longest run; runs integrated one by one each pay their own
            stepping = STEP_COST_S * (steps.sum() if one_by_one else steps.max())
            costs.append(stepping + run_step * steps.sum() + write_cost * steps.sum() / k)
        seconds = _schedule(costs, n_workers)
    return SweepEstimate(int(speeds.size), n_total, n_ch, float(size), seconds, file_format,
                         n_workers if scheduler is None else 0)


def _time_chars(n_max: int, fs_hz: float) -> float:
    """Mean characters of the time column (``%.17g`` of i/fs_hz), from up to 2000 samples of it."""
    i = np.unique(np.linspace(0, n_max - 1, min(n_max, 2000)).astype(np.int64))
    return float(np.mean([len("%.17g" % t) for t in i / fs_hz]))


def _schedule(costs, n_workers: int) -> float:
    """Wall time of jobs of these costs, s, handed in order to the first free of ``n_workers``."""
    free = [0.0] * min(n_workers, max(1, len(costs)))
    for c in costs:
        i = free.index(min(free))
        free[i] += c
    return max(free)


def size_text(n_bytes: float) -> str:
    """A size in bytes as a reader says it (kB, MB, GB, TB, 3 digits)."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes:.0f} bytes"


def duration_text(seconds: float) -> str:
    """A time in s as a reader says it (s, min or h)."""
    if seconds < 90:
        return f"{max(1, math.ceil(seconds))} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.3g} h"
