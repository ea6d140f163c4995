"""The plan of a sweep of simulated crossings, before any integration.

:func:`sweep_geometry` gives the running train, its lead-in (m), its output
channels and the record length (s) at each speed (km/h), as a
:class:`RecordLengths` that also knows each run's acceleration and motion
(:mod:`sim.motion`); :func:`plan_sweep` adds the track under it;
:func:`speed_batches` splits the speeds into batches integrated in lock-step,
:func:`batch_count` says how many, and a :class:`SweepJob` is one batch
handed to a worker.  Both the simulation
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
from sim.motion import check_moving, distance_m, start_speed_m_s
from sim.outputs import OutputMap
from sim.settings import SimulationSettings
from sim.solver import TrackInput
from sim.train import Train

log = logging.getLogger(__name__)

__all__ = ["SweepJob", "RecordLengths", "sweep_geometry", "plan_sweep", "batch_tracks", "speed_batches",
           "integration_order", "batch_count"]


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
        The batch's speeds, km/h, in the order they are integrated
        (:func:`speed_batches`).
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
    accelerations_m_s2 : numpy.ndarray or None
        Each run's acceleration, m/s², in the order of ``speeds_kmh``; None for constant speeds.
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
    accelerations_m_s2: np.ndarray | None = None


class RecordLengths:
    """The record length of each run of a sweep, s, as a function of its speed (km/h); and its motion.

    Calling it with speeds (km/h, any of the sweep's) gives their record
    lengths: until the last axle has left the bridge, plus ``lead_out_s``.
    At constant speed that is (lead-in + train + span) / v + lead_out_s; a
    run at a constant acceleration (:mod:`sim.motion`) starts at the speed
    that brings it to the bridge at its own speed.  Built for the sweep's
    speeds as given, it refuses (ParameterError) a run that would stop
    before its record ends.

    Parameters
    ----------
    lead_in_m, axle_length_m, span_m : float
        Distance from the leading axle to the bridge at t = 0, from the
        leading to the last axle, and the bridge's span, m.
    lead_out_s : float
        Time recorded after the last axle leaves the bridge, s.
    speeds_kmh : sequence of float or None
        The sweep's speeds, km/h, in the order given.
    accelerations_m_s2 : sequence of float or None
        Their accelerations, m/s² (None: constant speeds, and any speed may be asked for).
    """

    def __init__(self, lead_in_m: float, axle_length_m: float, span_m: float, lead_out_s: float,
                 speeds_kmh=None, accelerations_m_s2=None):
        self.lead_in_m, self.axle_length_m, self.span_m = float(lead_in_m), float(axle_length_m), float(span_m)
        self.lead_out_s = float(lead_out_s)
        self._by_speed = None
        if accelerations_m_s2 is not None and np.any(np.asarray(accelerations_m_s2) != 0.0):
            speeds = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
            acc = np.broadcast_to(np.asarray(accelerations_m_s2, dtype=float), speeds.shape)
            self._by_speed = {float(v): float(a) for v, a in zip(speeds, acc)}
            self(speeds)                              # refuses a run that would stop, before any work

    @property
    def accelerates(self) -> bool:
        """True if some run's acceleration is not 0."""
        return self._by_speed is not None

    def accelerations_m_s2(self, speeds_kmh) -> np.ndarray:
        """The runs' accelerations, m/s² (0 for every run at constant speed)."""
        speeds = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
        if self._by_speed is None:
            return np.zeros(speeds.shape)
        try:
            return np.array([self._by_speed[float(v)] for v in speeds])
        except KeyError as exc:
            raise ParameterError(f"speed {exc.args[0]:g} km/h is not one of this sweep's speeds") from None

    def start_speeds_m_s(self, speeds_kmh) -> np.ndarray:
        """The runs' speeds at t = 0, m/s (their own speeds at a constant speed)."""
        v = np.atleast_1d(np.asarray(speeds_kmh, dtype=float)) / 3.6
        if self._by_speed is None:
            return v
        return start_speed_m_s(v, self.accelerations_m_s2(speeds_kmh), self.lead_in_m)

    def __call__(self, speeds_kmh) -> np.ndarray:
        """Record length, s: until the last axle has left the bridge, plus lead_out_s."""
        if self._by_speed is None:
            return (self.lead_in_m + self.axle_length_m + self.span_m) / (np.asarray(speeds_kmh) / 3.6) \
                + self.lead_out_s
        speeds = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
        return check_moving(speeds / 3.6, self.accelerations_m_s2(speeds), self.start_speeds_m_s(speeds),
                            self.lead_in_m + self.axle_length_m + self.span_m, self.lead_out_s)

    def distance_run_m(self, speeds_kmh) -> np.ndarray:
        """Distance run by the leading axle from t = 0 to the end of each run's record, m."""
        speeds = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
        if self._by_speed is None:
            return speeds / 3.6 * self(speeds)
        return distance_m(self.start_speeds_m_s(speeds), self.accelerations_m_s2(speeds), self(speeds))


def sweep_geometry(bridge: Bridge, train: Train, settings: SimulationSettings, speeds_kmh=None) -> tuple:
    """The running train, its lead-in, its output channels and its record length at each speed.

    Parameters
    ----------
    bridge : Bridge
    train : Train
    settings : SimulationSettings
    speeds_kmh : numpy.ndarray or None
        The sweep's speeds, km/h, in the order given: needed when the runs
        accelerate (:attr:`SimulationSettings.acceleration_m_s2`), which
        are checked here (none may stop within its record).

    Returns
    -------
    running : Train
        ``train`` as it runs (reversed for ``direction="reverse"``).
    lead_in_m : float
        Distance from the leading axle to the bridge at t = 0, m.
    outputs : OutputMap
        The channels recorded (unknown channels raise ParameterError here, before any work).
    duration_s : RecordLengths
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
    accelerations = None
    if settings.accelerates:
        if speeds_kmh is None:
            raise ParameterError("accelerating runs need their speeds_kmh to plan their records")
        accelerations = settings.run_accelerations_m_s2(speeds_kmh)
    duration = RecordLengths(lead_in, axle_len, bridge.span_m, settings.lead_out_s, speeds_kmh, accelerations)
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
    duration_s : RecordLengths
        Record length, s, as a function of speeds in km/h (:func:`sweep_geometry`).
    """
    running, lead_in, _, duration = sweep_geometry(bridge, train, settings, speeds_kmh)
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


def _track_extent(running: Train, lead_in_m: float, duration_s: RecordLengths, speeds_kmh: np.ndarray) -> tuple:
    """From where the last axle starts to the furthest the leading axle gets at any of the speeds, m."""
    ax = running.axle_x_m
    axle_len = float(ax[-1] - ax[0])
    x_end = float(np.max(duration_s.distance_run_m(speeds_kmh) - lead_in_m)) + 1.0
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
        The batches' speeds, km/h, in the order they are integrated (:func:`speed_batches`).
    track : TrackInput
        The sweep's track (:func:`plan_sweep`).

    Returns
    -------
    list of TrackInput
        One per batch; when the irregularity varies per run
        (:attr:`sim.settings.Irregularity.varies_per_run`), one profile per run
        of the batch and wheel, its runs in the group's order, as the solver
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
    running, lead_in, _, duration = sweep_geometry(bridge, train, settings, speeds_kmh)
    x_start, x_end = _track_extent(running, lead_in, duration, speeds_kmh)
    n_wheels = len(running.axle_x_m)
    return [irregularity.track_input(x_start, x_end, n_wheels, g,
                                     trainset_scatter=settings.trainset_scatter_per_run) for g in groups]


def integration_order(speeds_kmh, duration_s: Callable) -> np.ndarray:
    """``speeds_kmh`` (km/h) in the order a batch integrates them: longest record first, ties by ascending speed.

    The solver needs the number of steps not to increase along a batch; at
    constant speed this order is ascending speed.
    """
    s = np.sort(np.atleast_1d(np.asarray(speeds_kmh, dtype=float)))
    return s[np.lexsort((s, -np.asarray(duration_s(s), dtype=float)))]


def speed_batches(speeds_kmh: np.ndarray, n_groups: int, duration_s: Callable, lock_step: bool = True) -> list:
    """Split speeds into ``n_groups`` contiguous groups of about equal work, in the order they are integrated.

    The speeds are ordered by record length, longest first (ties by
    ascending speed; at constant speed simply ascending speed), so that
    the number of steps does not increase along a batch, as the solver
    integrates it.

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
        The groups' speeds, km/h, none empty: longest record first (ascending
        speed at constant speed).
    """
    s = integration_order(speeds_kmh, duration_s)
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
