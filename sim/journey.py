"""Simulated journeys: a train running along a line past several bridges, as its logger would record it.

A line starts at chainage 0 and runs straight at a bearing from an origin
(WGS84); bridges sit on it at given chainages, plain track between them, and
one continuous irregularity profile covers the whole line.  The train runs at
a speed of its own through each bridge's stretch (its approach, the bridge,
its exit) and brakes or accelerates, at constant acceleration, on the plain
track between stretches.

How it is built, honestly: the coupled solver (:mod:`sim.solver`) runs at one
constant speed per run.  So each bridge's stretch is simulated on its own at
that stretch's speed, over the same continuous profile (taken at the
stretch's chainages); the journey's channels are these records placed on the
journey's clock — sample for sample where the speed is constant (each stretch
is started so that its samples fall on the journey's), time-warped by the
position (the record at the time the stretch's train was where the journey's
train is) where the speed changes, and cross-faded between neighbouring
stretches in the middle of the plain track between them.  Where the speed
changes, the channels are therefore the constant-speed response replayed at
another pace, not a solution at the changing speed.  The bridge passages
themselves are exact constant-speed solutions, and :attr:`Journey.crossings`
holds them as crossings simulated one by one, for comparison.

The GPS stream follows the leading axle at ``gps_rate_hz`` with independent
normal errors of ``gps_sigma_m`` in east and north, and leaves out the fixes
inside the given dropouts.
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import signal
from threadpoolctl import threadpool_limits

from ishm.crossing import Crossing
from ishm.errors import ParameterError
from ishm.journey.gps import from_local_m
from ishm.journey.recording import Recording, RecordedChannel
from sim.bridge import Bridge
from sim.irregularity import generate_profile
from sim.outputs import OutputMap, simulated_crossing
from sim.settings import Irregularity, SimulationSettings
from sim.solver import CoupledModel, TrackInput, integrate_batch
from sim.train import Train

__all__ = ["LineBridge", "JourneySettings", "Journey", "JourneyPlan", "plan_journey", "simulate_journey",
           "register_rows"]

_PREROLL_M = 60.0          # run before a stretch starts: the fade-in of the rail and the start-up settle
_CROSSFADE_M = 20.0        # half length of the cross-fade between neighbouring stretches


@dataclass(frozen=True)
class LineBridge:
    """A bridge on the line: its model, where its first support is (chainage, m) and the speed over it (km/h)."""

    id: str
    bridge: Bridge
    chainage_m: float
    speed_kmh: float
    track: str | None = "1"


@dataclass(frozen=True)
class JourneySettings:
    """The journey's recording and its GPS (times in s, lengths in m).

    fs_hz, channels, noise_rms_m_s2
        The accelerometers, as in :class:`sim.settings.SimulationSettings`.
    irregularity
        The line's profile (one realisation over the whole line); None for smooth rails.
    approach_m, exit_m
        Constant-speed track before each bridge (leading axle) and after it (last axle).
    line_end_m
        Chainage where the journey ends (default: the last stretch's end).
    gps_rate_hz, gps_sigma_m, gps_dropouts_s
        Fixes per second, their 1-sigma error in east and north, and (start, length) of dropouts.
    origin, bearing_deg
        WGS84 (lat, lon) of chainage 0, degrees, and the line's bearing (0 = north, 90 = east).
    start_time
        Absolute time of the journey's t = 0.
    seed
        Seed of the sensor noise and of the GPS errors.
    """

    fs_hz: float = 500.0
    channels: tuple = ("bogies",)
    noise_rms_m_s2: float = 0.0049
    irregularity: Irregularity | None = field(default_factory=Irregularity)
    approach_m: float = 150.0
    exit_m: float = 80.0
    line_end_m: float | None = None
    gps_rate_hz: float = 2.0
    gps_sigma_m: float = 3.0
    gps_dropouts_s: tuple = ()
    origin: tuple = (47.0, 8.0)
    bearing_deg: float = 60.0
    start_time: _dt.datetime = _dt.datetime(2024, 5, 3, 8, 0, tzinfo=_dt.timezone.utc)
    seed: int = 0

    def __post_init__(self):
        for name, unit in (("fs_hz", "Hz"), ("gps_rate_hz", "Hz")):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ParameterError(f"{name}={float(getattr(self, name)):g} must be a finite number > 0 {unit}")
        if not (math.isfinite(self.gps_sigma_m) and self.gps_sigma_m >= 0):
            raise ParameterError(f"gps_sigma_m={float(self.gps_sigma_m):g} must be a finite number >= 0 m "
                                 "(0 for exact fixes)")


@dataclass(frozen=True, eq=False)
class Journey:
    """A simulated journey: its recording, its bridges, the truth and the crossings simulated one by one."""

    recording: Recording
    bridges: tuple
    entry_times_s: dict          # bridge id -> time the leading axle reaches its first support, s since start
    speeds_kmh: dict             # bridge id -> speed over it
    crossings: dict              # bridge id -> the stretch's constant-speed crossing (noise-free)


@dataclass(frozen=True)
class JourneyPlan:
    """What :func:`simulate_journey` will make, known before it runs.

    duration_s : the recording's length, s
    n_samples : samples per acceleration channel
    n_channels : acceleration channels
    integration_steps : time steps of the coupled solver over all stretches
    vehicle_dofs : the train's body degrees of freedom plus its wheelsets (the cost of a step)
    """

    duration_s: float
    n_samples: int
    n_channels: int
    integration_steps: int
    vehicle_dofs: int


def plan_journey(bridges, train: Train, settings: JourneySettings | None = None) -> JourneyPlan:
    """Check a journey and say how long its recording is and how much solving it takes (no simulation).

    Raises
    ------
    ParameterError
        Bridges too close for their stretches, a first bridge too near the
        line's start (the same checks as :func:`simulate_journey`).
    """
    st = settings or JourneySettings()
    bridges = tuple(sorted(bridges, key=lambda b: b.chainage_m))
    stretches = _stretches(bridges, float(np.ptp(train.axle_x_m)), st)
    line_end = st.line_end_m or stretches[-1][1] + 50.0
    _, t_of_x = _motion(bridges, stretches, line_end)
    n = int(math.floor(t_of_x(line_end - 1.0) * st.fs_hz))
    sim_settings = SimulationSettings(fs_hz=st.fs_hz, channels=tuple(st.channels), noise_rms_m_s2=0.0,
                                      irregularity=st.irregularity)
    steps = 0
    for lb, (s0, s1) in zip(bridges, stretches):
        run_m = (s1 + _CROSSFADE_M + 10.0) - (s0 - _CROSSFADE_M - 10.0 - _PREROLL_M)
        steps += int(run_m / (lb.speed_kmh / 3.6) * st.fs_hz) * sim_settings.oversampling(lb.bridge, train)
    outputs = OutputMap(bridges[0].bridge, train, sim_settings)
    matrices = train.matrices()
    return JourneyPlan(n / st.fs_hz, n, outputs.n_channels, steps, matrices.n_body_dofs + matrices.n_wheelsets)


def simulate_journey(bridges, train: Train, settings: JourneySettings | None = None) -> Journey:
    """Simulate a journey past ``bridges`` (a sequence of :class:`LineBridge`) with ``train``."""
    st = settings or JourneySettings()
    bridges = tuple(sorted(bridges, key=lambda b: b.chainage_m))
    length = float(np.ptp(train.axle_x_m))
    stretches = _stretches(bridges, length, st)
    line_end = st.line_end_m or stretches[-1][1] + 50.0
    profile = _line_profile(st, line_end)
    x_of_t, t_of_x = _motion(bridges, stretches, line_end)
    n = int(math.floor(t_of_x(line_end - 1.0) * st.fs_hz))
    t_j = np.arange(n) / st.fs_hz
    x_j = x_of_t(t_j)
    data, channels, singles = None, None, {}
    weights = _stretch_weights(x_j, stretches)
    for k, lb in enumerate(bridges):
        rec, crossing, channels, t_shift = _simulate_stretch(lb, train, st, profile, stretches[k], t_of_x)
        singles[lb.id] = crossing
        tau = (x_j - (lb.chainage_m - (crossing.entry_time_s * lb.speed_kmh / 3.6))) / (lb.speed_kmh / 3.6)
        part = _sample_at(rec, tau * st.fs_hz)
        data = part * weights[k][:, None] if data is None else data + part * weights[k][:, None]
    if st.noise_rms_m_s2 > 0:
        data = data + st.noise_rms_m_s2 * np.random.default_rng([st.seed, 0x6E01]).standard_normal(data.shape)
    recording = _recording(st, train, bridges, data, channels, x_of_t, t_j[-1], t_of_x)
    return Journey(recording, bridges, {b.id: float(t_of_x(b.chainage_m)) for b in bridges},
                   {b.id: b.speed_kmh for b in bridges}, singles)


def _stretches(bridges, train_length_m: float, st: JourneySettings) -> list:
    """(start, end) chainage of the leading axle over each bridge's constant-speed stretch, m."""
    out = []
    for b in bridges:
        start = b.chainage_m - st.approach_m
        end = b.chainage_m + b.bridge.span_m + train_length_m + st.exit_m
        if out and start < out[-1][1] + 2 * _CROSSFADE_M + 10.0:
            raise ParameterError(f"bridge {b.id} at {b.chainage_m:g} m is too close to the one before: its stretch "
                                 f"starts at {start:.0f} m, the previous one ends at {out[-1][1]:.0f} m; leave at "
                                 f"least {2 * _CROSSFADE_M + 10:.0f} m of plain track between them")
        if start - _PREROLL_M < 0 and not out:
            raise ParameterError(f"the first bridge must start at least {st.approach_m + _PREROLL_M:.0f} m down the "
                                 "line (its approach and the run-in)")
        out.append((start, end))
    return out


def _line_profile(st: JourneySettings, line_end_m: float):
    """The line's one irregularity profile (a TrackProfile) from chainage -train to the end, or None."""
    irr = st.irregularity
    if irr is None:
        return None
    return generate_profile(irr.psd, line_end_m + 600.0, irr.dx_m, irr.wavelength_band_m,
                            np.random.default_rng(irr.seed), scale=irr.scale, x_start_m=-500.0)


def _motion(bridges, stretches, line_end_m: float):
    """Leading-axle position over time (constant speed in stretches, constant acceleration between) and its inverse."""
    x = np.arange(0.0, line_end_m + 1.0, 0.05)
    v = np.full(x.size, bridges[0].speed_kmh / 3.6)
    for k, (b, (s0, s1)) in enumerate(zip(bridges, stretches)):
        v[x >= s0] = b.speed_kmh / 3.6
        if k + 1 < len(bridges):
            va, vb = b.speed_kmh / 3.6, bridges[k + 1].speed_kmh / 3.6
            lo, hi = s1, stretches[k + 1][0]
            inside = (x >= lo) & (x < hi)
            accel = (vb**2 - va**2) / (2 * (hi - lo))
            v[inside] = np.sqrt(va**2 + 2 * accel * (x[inside] - lo))
    t = np.concatenate([[0.0], np.cumsum(0.5 * (1 / v[1:] + 1 / v[:-1]) * np.diff(x))])

    def x_of_t(times):
        return np.interp(times, t, x)

    def t_of_x(pos):
        return np.interp(pos, x, t)

    return x_of_t, t_of_x


def _stretch_weights(x_j: np.ndarray, stretches) -> list:
    """Each stretch's weight along the journey: 1 inside, raised-cosine cross-fades midway between stretches."""
    bounds = [-np.inf] + [0.5 * (stretches[k][1] + stretches[k + 1][0]) for k in range(len(stretches) - 1)] + [np.inf]
    out = []
    for k in range(len(stretches)):
        w = np.ones_like(x_j)
        for edge, rising in ((bounds[k], True), (bounds[k + 1], False)):
            if np.isfinite(edge):
                u = np.clip((x_j - (edge - _CROSSFADE_M)) / (2 * _CROSSFADE_M), 0.0, 1.0)
                ramp = 0.5 - 0.5 * np.cos(np.pi * u)
                w = w * (ramp if rising else 1.0 - ramp)
        out.append(w)
    return out


def _simulate_stretch(lb: LineBridge, train: Train, st: JourneySettings, profile, stretch, t_of_x):
    """One bridge's stretch at its constant speed over the line's profile -> (record, crossing, channels, shift)."""
    v = lb.speed_kmh / 3.6
    sim_settings = SimulationSettings(fs_hz=st.fs_hz, channels=tuple(st.channels), noise_rms_m_s2=0.0,
                                      irregularity=st.irregularity)
    ax = train.axle_x_m
    lead = ax - ax[0]
    start_x = stretch[0] - _CROSSFADE_M - 10.0 - _PREROLL_M
    lead_in = lb.chainage_m - start_x
    # start so that the stretch's samples fall on the journey's where the speed is constant
    t_journey = float(t_of_x(lb.chainage_m))
    frac = (t_journey - lead_in / v) * st.fs_hz
    lead_in += (frac - math.floor(frac)) / st.fs_hz * v
    span = lb.bridge.span_m
    x_end_local = stretch[1] + _CROSSFADE_M + 10.0 - lb.chainage_m
    track = _track_input(profile, lb.chainage_m, -(lead_in + lead[-1]) - 1.0, x_end_local + 1.0, lead.size,
                         st.irregularity)
    k = sim_settings.oversampling(lb.bridge, train)
    dt = 1.0 / (st.fs_hz * k)
    model = CoupledModel(lb.bridge, train, dt)
    outputs = OutputMap(lb.bridge, train, sim_settings)
    n_out = int(math.floor((lead_in + x_end_local) / v * st.fs_hz)) + 1
    with threadpool_limits(limits=1, user_api="blas"):
        rec = integrate_batch(model, np.array([v]), lead_in + lead, np.array([(n_out - 1) * k]), track, outputs,
                              store_every=1 if k > 1 else k)[0]
    if k > 1:
        sos = signal.butter(8, 0.4 * st.fs_hz, fs=st.fs_hz * k, output="sos")
        rec = signal.sosfiltfilt(sos, rec, axis=0)[::k]
    rec = rec[:n_out]
    crossing = simulated_crossing(lb.bridge, train, sim_settings, outputs.channels, dt, lead_in, lb.speed_kmh, rec)
    crossing = crossing.replace(extra={**crossing.extra, "bridge_id": lb.id}, note=f"stretch of bridge {lb.id} "
                                "of a simulated journey")
    del span
    return rec, crossing, outputs.channels, 0.0


def _track_input(profile, chainage_m: float, x0_local: float, x1_local: float, n_wheels: int,
                 irr: Irregularity | None) -> TrackInput:
    """The line's profile in a stretch's frame (x = chainage - the bridge's first support), faded in."""
    if profile is None:
        return TrackInput.flat(n_wheels)
    dx = irr.dx_m
    x_local = np.arange(x0_local, x1_local + dx, dx)
    r = profile(x_local + chainage_m)
    return TrackInput.from_samples(x_local, r[None, :], np.zeros(n_wheels, dtype=int), irr.fade_m)


def _sample_at(rec: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``rec`` at fractional sample indices (linear between samples; exact at whole ones; 0 outside)."""
    inside = (index >= 0) & (index <= rec.shape[0] - 1)
    i0 = np.clip(np.floor(index + 1e-9).astype(int), 0, rec.shape[0] - 2)
    w = np.clip(index - i0, 0.0, 1.0)
    w = np.where(np.abs(w) < 1e-6, 0.0, w)
    out = rec[i0] * (1 - w)[:, None] + rec[i0 + 1] * w[:, None]
    out[~inside] = 0.0
    return out


def _recording(st: JourneySettings, train: Train, bridges, data, channels, x_of_t, t_last: float, t_of_x) -> Recording:
    """The journey's Recording: the accelerometer channels and a noisy GPS stream with its dropouts."""
    chans = [RecordedChannel(c.name, data[:, i].copy(), "acceleration", "m/s2", fs_hz=st.fs_hz,
                             meta={"body": c.body, "index": c.index, "position": c.position, "offset_m": c.offset_m})
             for i, c in enumerate(channels)]
    t_gps = np.arange(0.25, t_last, 1.0 / st.gps_rate_hz)
    for start, length in st.gps_dropouts_s:
        t_gps = t_gps[(t_gps < start) | (t_gps > start + length)]
    rng = np.random.default_rng([st.seed, 0x6B5])
    s = x_of_t(t_gps)
    b = math.radians(st.bearing_deg)
    east = s * math.sin(b) + st.gps_sigma_m * rng.standard_normal(s.size)
    north = s * math.cos(b) + st.gps_sigma_m * rng.standard_normal(s.size)
    lat, lon = from_local_m(east, north, st.origin)
    chans += [RecordedChannel("lat", lat, "latitude", "deg", times_s=t_gps),
              RecordedChannel("lon", lon, "longitude", "deg", times_s=t_gps)]
    truth = {"bridges": [{"id": lb.id, "chainage_m": lb.chainage_m, "speed_kmh": lb.speed_kmh,
                          "entry_time_s": float(t_of_x(lb.chainage_m))} for lb in bridges],
             "gps_sigma_m": st.gps_sigma_m, "source": "sim.journey"}
    return Recording(st.start_time, chans, train=train.geometry().to_dict(), extra={"simulation": truth},
                     source="simulated journey")


def register_rows(journey, settings: JourneySettings) -> list:
    """The bridge register of a :class:`Journey` (or of a sequence of :class:`LineBridge`) as rows.

    Each row is a dict of the register's fields: the supports' WGS84
    coordinates (on the line of ``settings``), span, design frequency, mass
    and track.
    """
    rows = []
    b = math.radians(settings.bearing_deg)
    for lb in (journey.bridges if isinstance(journey, Journey) else journey):
        pts = np.array([lb.chainage_m, lb.chainage_m + lb.bridge.span_m])
        lat, lon = from_local_m(pts * math.sin(b), pts * math.cos(b), settings.origin)
        rows.append({"id": lb.id, "support1_lat": float(lat[0]), "support1_lon": float(lon[0]),
                     "support2_lat": float(lat[1]), "support2_lon": float(lon[1]), "span_m": lb.bridge.span_m,
                     "frequency_hz": round(float(lb.bridge.frequencies_hz[0]), 6), "mass_kg_m": lb.bridge.mass_per_length_kg_m, "track": lb.track})
    return rows
