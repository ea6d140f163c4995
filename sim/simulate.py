"""Simulate train crossings over a sweep of speeds.

:func:`simulate` runs the coupled model of :mod:`sim.solver` for every speed
and returns one :class:`ishm.Crossing` per speed, with the same channels and
metadata as a recorded crossing; :func:`simulate_to_folder` writes them as
crossing CSVs (one per speed) plus a manifest, running batches of speeds on
all cores or on a Dask cluster (:mod:`sim.execute`).  An interrupted run stops
all its workers and leaves only complete crossing files, without a manifest;
:mod:`sim.estimate` tells the size and time of a sweep before it starts.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from scipy import signal
from threadpoolctl import threadpool_limits

from ishm.crossing import Channel, Crossing
from ishm.errors import ParameterError
from ishm.interrupt import Interrupted, signal_of, signals_deferred
from ishm.io.atomic import atomic_write, remove_temporaries
from sim.bridge import Bridge
from sim.execute import execute, stop_requested
from sim.irregularity import generate_profile, psd_function
from sim.solver import CoupledModel, TrackInput, integrate_batch, stable_step
from sim.train import Train

__all__ = ["Irregularity", "SimulationSettings", "OutputMap", "simulate", "simulate_to_folder",
           "parse_speeds", "check_speeds", "check_output_options", "crossing_filename", "CHANNEL_GROUPS"]

log = logging.getLogger(__name__)


def _show(value) -> str:
    """``repr`` of a parameter for a message, with numpy scalars shown as plain numbers."""
    return repr(value.item() if isinstance(value, np.generic) else value)


CHANNEL_GROUPS = ("bogies", "carbodies", "masses", "wheelsets", "bridge", "forces", "default", "all")


@dataclass(frozen=True)
class Irregularity:
    """Vertical track irregularity for a simulation.

    Parameters
    ----------
    psd : str
        PSD name (:func:`sim.irregularity.psd_function`): ``german-low``,
        ``german-high``, ``fra-1`` … ``fra-6``.
    wavelength_band_m : (float, float)
        Shortest and longest wavelength, m.
    scale : float
        Amplitude factor on the profile (PSD × scale²).
    wheel_roughness : float
        Amplitude of an independent profile (same PSD) added under each wheel,
        relative to the shared one (0.1 → 1 % of its PSD); 0 for none.
    seed : int or None
        Seed of the profiles (the same track under every speed).
    dx_m : float
        Profile grid spacing, m.
    fade_m : float
        Distance run by the train over which the irregularity grows in from
        zero (a C²-smooth ramp), so the run starts in static equilibrium on a
        flat rail without a jolt; lead-in distances should be longer.
    """

    psd: str = "german-low"
    wavelength_band_m: tuple = (1.0, 80.0)
    scale: float = 1.0
    wheel_roughness: float = 0.0
    seed: int | None = 0
    dx_m: float = 0.05
    fade_m: float = 20.0

    def __post_init__(self):
        psd_function(self.psd)
        object.__setattr__(self, "wavelength_band_m", tuple(float(x) for x in self.wavelength_band_m))
        if not self.scale >= 0:
            raise ParameterError(f"irregularity scale={_show(self.scale)} must be >= 0")
        if not self.wheel_roughness >= 0:
            raise ParameterError(f"wheel_roughness={_show(self.wheel_roughness)} must be >= 0")
        if not self.fade_m > 0:
            raise ParameterError(f"fade_m={_show(self.fade_m)} must be > 0 m")

    def track_input(self, x_start_m: float, x_end_m: float, n_wheels: int) -> TrackInput:
        """Profiles covering [x_start_m, x_end_m] (one per wheel if wheel_roughness)."""
        length = x_end_m - x_start_m + 2 * self.dx_m
        seeds = np.random.SeedSequence(self.seed).spawn(1 + (n_wheels if self.wheel_roughness else 0))
        shared = generate_profile(self.psd, length, self.dx_m, self.wavelength_band_m,
                                  np.random.default_rng(seeds[0]), scale=self.scale, x_start_m=x_start_m)
        x = shared.x_m
        rows = [shared.r_m]
        for s in seeds[1:]:
            extra = generate_profile(self.psd, length, self.dx_m, self.wavelength_band_m,
                                     np.random.default_rng(s), scale=self.scale * self.wheel_roughness,
                                     x_start_m=x_start_m)
            rows.append(shared.r_m + extra.r_m)
        r = np.array(rows)
        if self.wheel_roughness:
            return TrackInput.from_samples(x, r[1:], np.arange(n_wheels), self.fade_m)
        return TrackInput.from_samples(x, r, np.zeros(n_wheels, dtype=int), self.fade_m)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["wavelength_band_m"] = list(self.wavelength_band_m)
        return d


@dataclass(frozen=True)
class SimulationSettings:
    """Everything about a simulation except the bridge, the train and the speeds.

    Parameters
    ----------
    fs_hz : float
        Output sampling rate, Hz.
    max_step_s : float
        Largest integration step, s.  The step is the output interval divided
        by the smallest integer that brings it below both this and the
        stability limit of the integrator for the bridge and train
        (:func:`sim.solver.stable_step`); the step used is recorded in each
        crossing's history and ``extra["dt_s"]``.
    irregularity : Irregularity or None
        ``None`` for perfectly smooth rails.
    channels : sequence of str
        Channel names and/or groups (:data:`CHANNEL_GROUPS`).
    bridge_points : sequence of float
        Bridge sensor positions as fractions of the span (0.5 = midspan).
    noise_rms_m_s2 : float
        White sensor noise added to acceleration channels, m/s² rms
        (0.0005 g ≈ 0.0049 m/s² for the reference study's accelerometers).
    quantisation_m_s2 : float or None
        Resolution (LSB) of the acceleration channels, m/s²; ``None`` for none.
    anti_alias : bool
        Low-pass (zero-phase Butterworth, 0.4·fs_hz) before decimating from the
        integration rate to fs_hz.
    lead_in_m : float or None
        Distance from the leading axle to the bridge at t = 0, m;
        ``None`` → span + 60 m (room for approach windows and the fade-in).
    lead_out_s : float
        Time recorded after the last axle leaves the bridge, s.
    direction : str
        ``forward`` (the train's first end leads) or ``reverse``.
    seed : int
        Seed of the sensor noise (each speed draws its own stream from it).
    """

    fs_hz: float = 1000.0
    max_step_s: float = 1.0e-3
    irregularity: Irregularity | None = None
    channels: tuple = ("default",)
    bridge_points: tuple = (0.25, 0.5, 0.75)
    noise_rms_m_s2: float = 0.0
    quantisation_m_s2: float | None = None
    anti_alias: bool = True
    lead_in_m: float | None = None
    lead_out_s: float = 2.0
    direction: str = "forward"
    seed: int = 0

    def __post_init__(self):
        if not (np.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise ParameterError(f"fs_hz={_show(self.fs_hz)} must be a positive sampling rate in Hz")
        if not (self.max_step_s > 0):
            raise ParameterError(f"max_step_s={_show(self.max_step_s)} must be > 0 s")
        if self.noise_rms_m_s2 < 0:
            raise ParameterError(f"noise_rms_m_s2={_show(self.noise_rms_m_s2)} must be >= 0 m/s²")
        if self.quantisation_m_s2 is not None and not self.quantisation_m_s2 > 0:
            raise ParameterError(f"quantisation_m_s2={_show(self.quantisation_m_s2)} must be > 0 m/s² or None")
        if self.lead_in_m is not None and not self.lead_in_m >= 0:
            raise ParameterError(f"lead_in_m={_show(self.lead_in_m)} must be >= 0 m")
        if not self.lead_out_s >= 0:
            raise ParameterError(f"lead_out_s={_show(self.lead_out_s)} must be >= 0 s")
        if self.direction not in ("forward", "reverse"):
            raise ParameterError(f"direction={self.direction!r} must be 'forward' or 'reverse'")
        for p in self.bridge_points:
            if not 0 < p < 1:
                raise ParameterError(f"bridge point {_show(p)} must be a fraction of the span in (0, 1)")
        object.__setattr__(self, "channels", tuple(self.channels))
        object.__setattr__(self, "bridge_points", tuple(float(p) for p in self.bridge_points))

    def oversampling(self, bridge: Bridge, train: Train) -> int:
        """Integration steps per output sample."""
        limit = min(self.max_step_s, stable_step(bridge, train))
        return max(1, math.ceil((1.0 / self.fs_hz) / limit - 1e-9))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["irregularity"] = None if self.irregularity is None else self.irregularity.to_dict()
        d["channels"] = list(self.channels)
        d["bridge_points"] = list(self.bridge_points)
        return d


# =========================================================================== outputs
def _point_name(frac: float) -> str:
    named = {0.5: "mid", 0.25: "q1", 0.75: "q3"}
    return named.get(round(frac, 6), f"x{frac:g}")


class OutputMap:
    """Linear maps from the integrator's state to the recorded channels."""

    def __init__(self, bridge: Bridge, train: Train, settings: SimulationSettings):
        vm = train.matrices()
        N, m = vm.n_body_dofs, vm.n_wheelsets
        wanted = list(settings.channels)
        unknown_groups = [c for c in wanted if c not in CHANNEL_GROUPS]
        groups = set(c for c in wanted if c in CHANNEL_GROUPS)
        if "default" in groups:
            groups |= {"bogies", "carbodies", "masses", "bridge"}
        if "all" in groups:
            groups |= {"bogies", "carbodies", "masses", "wheelsets", "bridge", "forces"}
        cand = []   # (channel, kind, row-or-index)
        for b in train.bodies:
            group = {"bogie": "bogies", "carbody": "carbodies", "mass": "masses"}[b.kind]
            for label, off in b.sensors:
                ch = Channel(f"{b.name}_{label}", {"mass": "other"}.get(b.kind, b.kind), b.index, label,
                             -float(off), "acceleration", "m/s2")
                cand.append((group, ch, "u", vm.point_row(b, off)))
        for j, w in enumerate(train.wheelsets):
            cand.append(("wheelsets", Channel(w.name, "wheelset", w.index, None, None, "acceleration", "m/s2"),
                         "w", j))
        for j, w in enumerate(train.wheelsets):
            cand.append(("forces", Channel(f"{w.name}_force", "wheelset", w.index, "contact", None, "force", "N"),
                         "P", j))
        L = bridge.span_m
        for frac in settings.bridge_points:
            name = _point_name(frac)
            phi = bridge.mode_shapes(frac * L)
            cand.append(("bridge", Channel(f"bridge_{name}", "bridge", None, name, frac * L,
                                           "acceleration", "m/s2"), "qa", phi))
            cand.append(("bridge", Channel(f"bridge_{name}_disp", "bridge", None, name, frac * L,
                                           "displacement", "m"), "qd", phi))
        by_name = {c.name: (g, c, k, r) for g, c, k, r in cand}
        bad = [c for c in unknown_groups if c not in by_name]
        if bad:
            raise ParameterError(
                f"unknown channel(s) {', '.join(bad)}; give channel names such as "
                f"{', '.join(list(by_name)[:4])}, … or groups {', '.join(CHANNEL_GROUPS)}"
            )
        chosen = [e for e in cand if e[0] in groups or e[1].name in unknown_groups]
        if not chosen:
            raise ParameterError(f"no channel selected by {wanted}; this train offers groups {', '.join(CHANNEL_GROUPS)}")
        self.channels = tuple(e[1] for e in chosen)
        self.n_channels = len(chosen)
        n = bridge.n_modes
        # one matrix from the state [q̈ (n), ü (N), q (n), ẅ (m), P (m)] to the channels
        self.n_state = n + N + n + 2 * m
        O = np.zeros((self.n_state, self.n_channels))
        for c, (_, _, kind, row) in enumerate(chosen):
            if kind == "qa":
                O[:n, c] = row
            elif kind == "u":
                O[n:n + N, c] = row
            elif kind == "qd":
                O[n + N:2 * n + N, c] = row
            elif kind == "w":
                O[2 * n + N + row, c] = 1.0
            elif kind == "P":
                O[2 * n + N + m + row, c] = 1.0
        self.needs_wheels = any(e[2] in ("w", "P") for e in chosen)
        if not self.needs_wheels:
            O = O[:2 * n + N]
            self.n_state = 2 * n + N
        self.matrix = O

    def evaluate(self, state: np.ndarray) -> np.ndarray:
        """Channels from states (..., n_state): [q̈, ü, q] and, if needed, [ẅ, P]."""
        return state @ self.matrix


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


def check_speeds(speeds_kmh) -> np.ndarray:
    """``speeds_kmh`` as a float array, km/h; ParameterError unless all are finite, > 0 and distinct."""
    s = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
    if s.size == 0:
        raise ParameterError("no speed given; give at least one speed in km/h")
    bad = s[~(np.isfinite(s) & (s > 0))]
    if bad.size:
        raise ParameterError(f"speed {float(bad[0]):g} km/h is not valid: speeds must be > 0 km/h")
    if s.size != np.unique(s).size:
        raise ParameterError("speeds must not repeat (one crossing per speed)")
    return s


@dataclass
class _Job:
    bridge: Bridge
    train: Train
    settings: SimulationSettings
    speeds_kmh: np.ndarray
    track: TrackInput
    lead_in_m: float
    folder: str | None = None
    precision: int | None = 10
    file_format: str = "csv"


def _geometry(bridge: Bridge, train: Train, settings: SimulationSettings):
    """The running train, its lead-in, m, its output map and a function of speed (km/h) giving the record length, s."""
    running = train.reverse() if settings.direction == "reverse" else train
    outputs = OutputMap(bridge, running, settings)     # unknown channels fail here, before any work
    lead_in = bridge.span_m + 60.0 if settings.lead_in_m is None else settings.lead_in_m
    ax = running.axle_x_m
    axle_len = float(ax[-1] - ax[0])

    def duration(speeds):
        """Record length, s: until the last axle has left the bridge, plus lead_out_s."""
        return (lead_in + axle_len + bridge.span_m) / (np.asarray(speeds) / 3.6) + settings.lead_out_s

    return running, lead_in, outputs, duration


def _plan(bridge: Bridge, train: Train, settings: SimulationSettings, speeds_kmh):
    running, lead_in, _, duration = _geometry(bridge, train, settings)
    ax = running.axle_x_m
    axle_len = float(ax[-1] - ax[0])
    v = speeds_kmh / 3.6
    x_end = float(np.max(v * duration(speeds_kmh) - lead_in)) + 1.0      # furthest the leading axle gets
    x_start = -(lead_in + axle_len) - 1.0                                  # where the last axle starts
    if settings.irregularity is None:
        track = TrackInput.flat(len(ax))
    else:
        track = settings.irregularity.track_input(x_start, x_end, len(ax))
    return running, lead_in, track, duration


def _run_job(job: _Job, stop_event: str | None = None):
    """Simulate one batch of speeds; return crossings, or write them and return summaries.

    ``stop_event`` names the Dask event of the run (:func:`sim.execute.stop_requested`):
    once it is set, no further file is written.
    """
    st = job.settings
    speeds = np.sort(job.speeds_kmh)
    v = speeds / 3.6
    train = job.train
    ax = train.axle_x_m
    lead = job.lead_in_m + (ax - ax[0])
    k = st.oversampling(job.bridge, train)
    dt = 1.0 / (st.fs_hz * k)
    model = CoupledModel(job.bridge, train, dt)
    outputs = OutputMap(job.bridge, train, st)
    t_end = (lead[-1] + job.bridge.span_m) / v + st.lead_out_s
    n_out = np.floor(t_end * st.fs_hz + 1e-9).astype(int) + 1
    n_steps = (n_out - 1) * k
    store = 1 if (k > 1 and st.anti_alias) else k
    # one BLAS thread: the step's matrix products are too small to gain from
    # threads, which cost 2-4x in synchronisation (and oversubscribe the cores
    # when several workers run)
    with threadpool_limits(limits=1, user_api="blas"):
        records = integrate_batch(model, v, lead, n_steps, job.track, outputs, store_every=store)
    results = []
    for i, (s_kmh, rec) in enumerate(zip(speeds, records)):
        data = rec
        if store == 1 and k > 1:
            sos = signal.butter(8, 0.4 * st.fs_hz, fs=st.fs_hz * k, output="sos")
            data = signal.sosfiltfilt(sos, rec, axis=0)[::k]
        data = _add_sensor_effects(data, outputs.channels, st, s_kmh)
        crossing = _crossing(job.bridge, train, st, outputs.channels, dt, job.lead_in_m, float(s_kmh),
                             data[: n_out[i]])
        if job.folder is None:
            results.append(crossing)
        elif stop_requested(stop_event):
            break
        else:
            results.append(_summary(crossing, _write(crossing, job).name))
    return results


def _crossing(bridge: Bridge, train: Train, settings: SimulationSettings, channels, dt_s: float,
              lead_in_m: float, speed_kmh: float, data: np.ndarray) -> Crossing:
    """The simulated crossing at ``speed_kmh`` with its metadata."""
    return Crossing(
        data=data,
        fs_hz=settings.fs_hz,
        channels=channels,
        t0_s=0.0,
        speed_kmh=speed_kmh,
        entry_time_s=lead_in_m / (speed_kmh / 3.6),
        span_m=bridge.span_m,
        direction=settings.direction,
        train=train.geometry(),
        history=(f"simulated by sim (ishm {_version()}): Newmark beta=1/12 (Fox-Goodwin), dt = {dt_s:.6g} s",),
        extra={
            "source": "sim",
            "bridge": bridge.to_dict(),
            "bridge_frequencies_hz": [float(f) for f in bridge.frequencies_hz],
            "train": train.to_dict(),
            "settings": settings.to_dict(),
            "dt_s": dt_s,
        },
    )


def _write(crossing: Crossing, job: _Job) -> Path:
    from ishm.io import write_crossing, write_crossing_npz

    path = Path(job.folder) / crossing_filename(crossing.speed_kmh, job.file_format)
    if job.file_format == "npz":
        return write_crossing_npz(crossing, path)
    return write_crossing(crossing, path, precision=job.precision)


def _version() -> str:
    from ishm import __version__

    return __version__


def crossing_filename(speed_kmh: float, file_format: str = "csv") -> str:
    """File name of the crossing at ``speed_kmh``: ``crossing_0135p00kmh.csv`` (or ``.npz``)."""
    return f"crossing_{speed_kmh:07.2f}".replace(".", "p") + f"kmh.{file_format}"


def _summary(crossing: Crossing, filename: str) -> dict:
    peaks = {c.name: float(np.max(np.abs(crossing.data[:, i]))) for i, c in enumerate(crossing.channels)}
    return {"file": filename, "speed_kmh": crossing.speed_kmh, "entry_time_s": crossing.entry_time_s,
            "n_samples": crossing.n_samples, "peak_abs": peaks}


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


def _batches(speeds_kmh: np.ndarray, n_groups: int, duration_s: Callable) -> list:
    """Split speeds into ``n_groups`` contiguous groups of about equal work.

    A batch costs about (steps of its slowest run) × c0 + (sum of its runs'
    steps) × c1: a fixed cost per lock-step and a cost per run and step,
    weighted c0 = 8, c1 = 1.  Each group ends at the
    first speed that takes its cost past an equal share of what remains.
    """
    s = np.sort(speeds_kmh)
    n_groups = max(1, min(int(n_groups), s.size))
    steps = duration_s(s)
    c0, c1 = 8.0, 1.0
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


def _n_groups(n_batches, workers, scheduler) -> int:
    if n_batches is not None:
        if int(n_batches) < 1:
            raise ParameterError(f"n_batches={_show(n_batches)} must be >= 1")
        return int(n_batches)
    if scheduler is not None:
        return 16
    w = (os.cpu_count() or 1) if workers is None else int(workers)
    return 1 if w <= 1 else 2 * w


def simulate(bridge: Bridge, train: Train, speeds_kmh, settings: SimulationSettings | None = None, *,
             workers: int | None = 1, scheduler: str | None = None, n_batches: int | None = None,
             progress: Callable | None = None) -> list:
    """Simulate one crossing per speed.

    Parameters
    ----------
    bridge : Bridge
    train : Train
    speeds_kmh : float or sequence of float
        Train speeds, km/h.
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
        In the order of ``speeds_kmh``.
    """
    settings = settings or SimulationSettings()
    speeds = check_speeds(speeds_kmh)
    running, lead_in, track, duration = _plan(bridge, train, settings, speeds)
    groups = _batches(speeds, _n_groups(n_batches, workers, scheduler), duration)
    jobs = [_Job(bridge, running, settings, b, track, lead_in) for b in groups]
    batches = execute(_run_job, jobs, workers=workers, scheduler=scheduler, progress=progress,
                      weights=[g.size for g in groups])
    results = [c for batch in batches for c in batch]
    by_speed = {c.speed_kmh: c for c in results}
    return [by_speed[float(s)] for s in speeds]


def check_output_options(file_format: str, precision: int | None) -> None:
    """Raise ParameterError unless ``file_format`` is csv or npz and ``precision`` 1-17 digits or None."""
    if file_format not in ("csv", "npz"):
        raise ParameterError(f"file_format={file_format!r} must be 'csv' or 'npz'")
    if precision is not None and not (isinstance(precision, (int, np.integer)) and 1 <= precision <= 17):
        raise ParameterError(f"precision={_show(precision)} must be between 1 and 17 significant digits, or None")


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
    running, lead_in, track, duration = _plan(bridge, train, settings, speeds)   # validates before any write
    folder = Path(folder)
    _check_folder(folder)
    if before_start is not None:
        from sim.estimate import estimate_sweep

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
    groups = _batches(speeds, _n_groups(n_batches, workers, scheduler), duration)
    jobs = [_Job(bridge, running, settings, b, track, lead_in, str(folder), precision, file_format) for b in groups]
    started_s = time.time()
    try:
        batches = execute(_run_job, jobs, workers=workers, scheduler=scheduler, progress=progress,
                          weights=[g.size for g in groups])
        summaries = sorted((s for batch in batches for s in batch), key=lambda s: s["speed_kmh"])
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
