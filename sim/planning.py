"""The plan of a sweep of simulated crossings, before any integration.

:func:`sweep_geometry` gives the running train, its lead-in (m), its output
channels and the record length (s) at each speed (km/h); :func:`plan_sweep`
adds the track under it; :func:`speed_batches` splits the speeds into
batches integrated in lock-step, :func:`batch_count` says how many, and a
:class:`SweepJob` is one batch handed to a worker.  Both the simulation
(:mod:`sim.simulate`) and its a-priori estimate (:mod:`sim.estimate`) plan a
sweep through here, so they agree on what it will be.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ishm.errors import ParameterError
from ishm.messages import plain
from sim.bridge import Bridge
from sim.execute import worker_count
from sim.outputs import OutputMap
from sim.settings import SimulationSettings
from sim.solver import TrackInput
from sim.train import Train

log = logging.getLogger(__name__)

__all__ = ["SweepJob", "sweep_geometry", "plan_sweep", "batch_tracks", "speed_batches", "batch_count"]


@dataclass
class SweepJob:
    """One batch of speeds to simulate, as handed to a worker (picklable).

    Attributes
    ----------
    bridge : Bridge
    train : Train
        The train as it runs (reversed already for ``direction="reverse"``).
    settings : SimulationSettings
    speeds_kmh : numpy.ndarray
        The batch's speeds, km/h.
    track : TrackInput
        The rail profile under every wheel, shared by all speeds.
    lead_in_m : float
        Distance from the leading axle to the bridge at t = 0, m.
    folder : str or None
        Where the crossing files go; ``None`` to return the crossings instead.
    precision : int or None
        Significant digits of a crossing CSV (``None`` for exact).
    file_format : str
        ``csv`` or ``npz``.
    """

    bridge: Bridge
    train: Train
    settings: SimulationSettings
    speeds_kmh: np.ndarray
    track: TrackInput
    lead_in_m: float
    folder: str | None = None
    precision: int | None = 10
    file_format: str = "csv"


def sweep_geometry(bridge: Bridge, train: Train, settings: SimulationSettings) -> tuple:
    """The running train, its lead-in, its output channels and its record length at each speed.

    Parameters
    ----------
    bridge : Bridge
    train : Train
    settings : SimulationSettings

    Returns
    -------
    running : Train
        ``train`` as it runs (reversed for ``direction="reverse"``).
    lead_in_m : float
        Distance from the leading axle to the bridge at t = 0, m.
    outputs : OutputMap
        The channels recorded (unknown channels raise ParameterError here, before any work).
    duration_s : callable
        Record length, s, as a function of speeds in km/h: until the last
        axle has left the bridge, plus ``settings.lead_out_s``.
    """
    running = train.reverse() if settings.direction == "reverse" else train
    if settings.payload_kg is not None and not any(b.kind == "carbody" for b in running.bodies):
        raise ParameterError(f"payload_kg is set but train {running.name} has no car body to carry it; "
                             "leave payload_kg None")
    outputs = OutputMap(bridge, running, settings)     # unknown channels fail here, before any work
    lead_in = bridge.span_m + 60.0 if settings.lead_in_m is None else settings.lead_in_m
    ax = running.axle_x_m
    axle_len = float(ax[-1] - ax[0])

    def duration(speeds):
        """Record length, s: until the last axle has left the bridge, plus lead_out_s."""
        return (lead_in + axle_len + bridge.span_m) / (np.asarray(speeds) / 3.6) + settings.lead_out_s

    return running, lead_in, outputs, duration


def plan_sweep(bridge: Bridge, train: Train, settings: SimulationSettings, speeds_kmh: np.ndarray) -> tuple:
    """The running train, its lead-in, the track under it and its record length, for these speeds.

    Parameters
    ----------
    bridge : Bridge
    train : Train
    settings : SimulationSettings
    speeds_kmh : numpy.ndarray
        The sweep's speeds, km/h (checked, :func:`sim.settings.check_speeds`).

    Returns
    -------
    running : Train
        ``train`` as it runs (reversed for ``direction="reverse"``).
    lead_in_m : float
        Distance from the leading axle to the bridge at t = 0, m.
    track : TrackInput
        Flat rails, or the irregularity's profile from where the last axle
        starts to the furthest the leading axle gets at any of the speeds
        (its shared profile only, if it differs from run to run: see
        :func:`batch_tracks`).
    duration_s : callable
        Record length, s, as a function of speeds in km/h (:func:`sweep_geometry`).
    """
    running, lead_in, _, duration = sweep_geometry(bridge, train, settings)
    ax = running.axle_x_m
    x_start, x_end = _track_extent(running, lead_in, duration, speeds_kmh)
    if settings.irregularity is None:
        track = TrackInput.flat(len(ax))
    elif settings.irregularity.varies_per_run:      # the runs' own inputs are built per batch (batch_tracks)
        shared = dataclasses.replace(settings.irregularity, wheel_roughness=0.0, out_of_round=None)
        track = shared.track_input(x_start, x_end, len(ax))
    else:
        track = settings.irregularity.track_input(x_start, x_end, len(ax))
    return running, lead_in, track, duration


def _track_extent(running: Train, lead_in_m: float, duration_s: Callable, speeds_kmh: np.ndarray) -> tuple:
    """From where the last axle starts to the furthest the leading axle gets at any of the speeds, m."""
    ax = running.axle_x_m
    axle_len = float(ax[-1] - ax[0])
    v = speeds_kmh / 3.6
    x_end = float(np.max(v * duration_s(speeds_kmh) - lead_in_m)) + 1.0
    x_start = -(lead_in_m + axle_len) - 1.0
    return x_start, x_end


def batch_tracks(bridge: Bridge, train: Train, settings: SimulationSettings, speeds_kmh: np.ndarray,
                 groups: list, track: TrackInput) -> list:
    """The track under each batch of speeds: ``track`` for all, unless the input differs from run to run.

    Parameters
    ----------
    bridge, train, settings
        As for :func:`plan_sweep`.
    speeds_kmh : numpy.ndarray
        All the sweep's speeds, km/h (they fix the track's extent).
    groups : list of numpy.ndarray
        The batches' speeds, km/h (:func:`speed_batches`).
    track : TrackInput
        The sweep's track (:func:`plan_sweep`).

    Returns
    -------
    list of TrackInput
        One per batch; when the irregularity varies per run
        (:attr:`sim.settings.Irregularity.varies_per_run`), one profile per run
        of the batch and wheel, its runs in ascending speed, as the solver
        integrates them (with ``settings.trainset_scatter_per_run``, each
        run's wheels those of its own trainset).
    """
    irregularity = settings.irregularity
    if irregularity is None or not irregularity.varies_per_run:
        return [track] * len(groups)
    if irregularity.seed is None:      # one shared track for the whole sweep, however it is batched
        seed = int(np.random.SeedSequence().generate_state(1)[0])
        log.info("irregularity seed None: this sweep's profiles are drawn with seed %d", seed)
        irregularity = dataclasses.replace(irregularity, seed=seed)
    running, lead_in, _, duration = sweep_geometry(bridge, train, settings)
    x_start, x_end = _track_extent(running, lead_in, duration, speeds_kmh)
    n_wheels = len(running.axle_x_m)
    return [irregularity.track_input(x_start, x_end, n_wheels, np.sort(g),
                                     trainset_scatter=settings.trainset_scatter_per_run) for g in groups]


def speed_batches(speeds_kmh: np.ndarray, n_groups: int, duration_s: Callable, lock_step: bool = True) -> list:
    """Split speeds into ``n_groups`` contiguous groups of about equal work.

    A batch costs about (steps of its slowest run) × c0 + (sum of its runs'
    steps) × c1: a fixed cost per lock-step and a cost per run and step,
    weighted c0 = 8, c1 = 1; a run's steps are taken in proportion to its
    record length.  Runs integrated one by one (``lock_step`` False: each
    with a train of its own) pay the fixed cost each, so a batch's cost is
    its runs' steps alone.  Each group ends at the first speed that takes
    its cost past an equal share of what remains.

    Parameters
    ----------
    speeds_kmh : numpy.ndarray
        Speeds, km/h.
    n_groups : int
        Groups wanted (fewer if there are fewer speeds).
    duration_s : callable
        Record length, s, as a function of speeds in km/h.
    lock_step : bool
        True if a batch's runs are integrated together (one train for all).

    Returns
    -------
    list of numpy.ndarray
        The groups' speeds, km/h, ascending, none empty.
    """
    s = np.sort(speeds_kmh)
    n_groups = max(1, min(int(n_groups), s.size))
    steps = duration_s(s)
    c0, c1 = (8.0, 1.0) if lock_step else (0.0, 1.0)
    cum = np.concatenate([[0.0], np.cumsum(steps)])        # cum[j] = steps[:j].sum()
    groups, start = [], 0
    for g in range(n_groups, 0, -1):
        if g == 1 or start >= s.size:
            groups.append(s[start:])
            break
        target = (c0 * steps[start] + c1 * (cum[-1] - cum[start])) / g
        # first end with c0·steps[start] + c1·steps[start:end + 1].sum() > target
        first_over = int(np.searchsorted(cum, (target - c0 * steps[start]) / c1 + cum[start], side="right")) - 1
        end = max(start + 1, min(first_over, s.size - (g - 1)))
        groups.append(s[start:end])
        start = end
    return [g for g in groups if g.size]


def batch_count(n_batches: int | None, workers: int | None, scheduler: str | None) -> int:
    """How many batches a sweep is split into.

    ``n_batches`` if given (ParameterError unless >= 1); else 16 on a Dask
    scheduler, 1 for one local worker and 2 per worker otherwise
    (``workers`` ``None`` means one per core).
    """
    if n_batches is not None:
        if int(n_batches) < 1:
            raise ParameterError(f"n_batches={plain(n_batches)} must be >= 1")
        return int(n_batches)
    if scheduler is not None:
        return 16
    w = worker_count(workers)
    return 1 if w <= 1 else 2 * w
