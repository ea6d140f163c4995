"""What a simulation records: the channels chosen from the integrator's state, and the crossing they make.

:class:`OutputMap` maps the coupled model's state to the recorded channels
(accelerations in m/s², displacements in m, contact forces in N);
:func:`simulated_crossing` wraps one speed's record in an
:class:`ishm.Crossing` with the metadata of a recorded crossing.
"""

from __future__ import annotations

import numpy as np

from ishm.crossing import Channel, Crossing, SpeedProfile
from ishm.errors import ParameterError
from sim.bridge import Bridge
from sim.motion import distance_m, speed_m_s, start_speed_m_s, time_at_distance_s
from sim.settings import CHANNEL_GROUPS, SimulationSettings
from sim.train import Train

__all__ = ["OutputMap", "simulated_crossing", "PROFILE_KNOT_STEP_S"]

#: Time between the knots of an accelerating run's speed profile, s (two knots are exact for a constant
#: acceleration; more keep the profile easy to read and to cut).
PROFILE_KNOT_STEP_S = 0.5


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


def simulated_crossing(bridge: Bridge, train: Train, settings: SimulationSettings, channels, dt_s: float,
                       lead_in_m: float, speed_kmh: float, data: np.ndarray, *,
                       acceleration_m_s2: float = 0.0) -> Crossing:
    """The simulated crossing at ``speed_kmh`` with its metadata.

    Parameters
    ----------
    bridge : Bridge
    train : Train
        The train as it ran.
    settings : SimulationSettings
    channels : sequence of Channel
        The recorded channels (:attr:`OutputMap.channels`).
    dt_s : float
        Integration step, s (recorded in the history and ``extra["dt_s"]``).
    lead_in_m : float
        Distance from the leading axle to the bridge at t = 0, m.
    speed_kmh : float
        Train speed, km/h: the run's constant speed, or, with an
        acceleration, its speed when the leading axle reaches the bridge.
    data : numpy.ndarray
        Samples (n_samples, n_channels) at ``settings.fs_hz``, in the channels' units.
    acceleration_m_s2 : float
        The run's constant acceleration, m/s² (negative when braking).

    Returns
    -------
    Crossing
        Its ``train`` geometry carries the nominal design (``train.spec``);
        ``extra["train"]`` describes ``train`` as it ran, and with a trainset
        per run (``settings.trainset_scatter_per_run``) the history says so.
        A run at constant speed has ``speed_kmh`` and no speed profile; an
        accelerating one carries the leading axle's
        :class:`~ishm.crossing.SpeedProfile` (knots every
        :data:`PROFILE_KNOT_STEP_S` at most, exact for a constant
        acceleration), ``entry_time_s`` from it, ``speed_kmh`` the mean speed
        while the train is on the bridge (leading axle on the first support
        to last axle over the second), and ``extra["entry_speed_kmh"]`` (the
        given speed, the run's key) and ``extra["acceleration_m_s2"]``.
    """
    history = (f"simulated by sim (ishm {_version()}): Newmark beta=1/12 (Fox-Goodwin), dt = {dt_s:.6g} s",)
    if settings.trainset_scatter_per_run > 0:
        history += (f"this run's own trainset: body masses, inertias and suspension of {train.name} scattered "
                    f"about the nominal design (relative std {settings.trainset_scatter_per_run:g}); "
                    f"its mass as it ran {train.mass_kg:.0f} kg",)
    extra = {
        "source": "sim",
        "bridge": bridge.to_dict(),
        "bridge_frequencies_hz": [float(f) for f in bridge.frequencies_hz],
        "train": train.to_dict(),
        "settings": settings.to_dict(),
        "dt_s": dt_s,
    }
    entry_time_s, profile = lead_in_m / (speed_kmh / 3.6), None
    if acceleration_m_s2 != 0.0:
        n_samples = np.shape(data)[0]
        ax = train.axle_x_m
        mean_kmh, entry_time_s, profile, v0 = _accelerating_run(
            speed_kmh / 3.6, float(acceleration_m_s2), lead_in_m, float(ax[-1] - ax[0]), bridge.span_m,
            (n_samples - 1) / settings.fs_hz)
        history += (f"constant acceleration {acceleration_m_s2:g} m/s² from {3.6 * v0:.6g} km/h at t = 0: "
                    f"{speed_kmh:g} km/h when the leading axle reaches the bridge, {mean_kmh:.6g} km/h on average "
                    "while the train is on it",)
        extra.update({"entry_speed_kmh": float(speed_kmh), "acceleration_m_s2": float(acceleration_m_s2)})
        speed_kmh = mean_kmh
    return Crossing(
        data=data,
        fs_hz=settings.fs_hz,
        channels=channels,
        t0_s=0.0,
        speed_kmh=speed_kmh,
        entry_time_s=entry_time_s,
        span_m=bridge.span_m,
        direction=settings.direction,
        train=train.geometry(),
        history=history,
        extra=extra,
        speed_profile=profile,
    )


def _accelerating_run(entry_speed_m_s: float, acceleration_m_s2: float, lead_in_m: float, axle_length_m: float,
                      span_m: float, t_last_s: float) -> tuple:
    """``(mean speed on the bridge km/h, entry time s, SpeedProfile, speed at t = 0 m/s)`` of an accelerating run.

    The profile holds the leading axle's position from the bridge's first
    support and its speed at knots from 0 to ``t_last_s`` (the last sample's
    time), at most :data:`PROFILE_KNOT_STEP_S` apart.  The mean speed on the
    bridge is the distance from the leading axle on the first support to the
    last axle over the second (train + span) over the time it takes, which
    for a constant acceleration is also the time average of the speed.
    """
    v0 = float(start_speed_m_s(entry_speed_m_s, acceleration_m_s2, lead_in_m))
    t_on = float(time_at_distance_s(v0, acceleration_m_s2, lead_in_m))
    t_off = float(time_at_distance_s(v0, acceleration_m_s2, lead_in_m + axle_length_m + span_m))
    mean_kmh = 3.6 * (axle_length_m + span_m) / (t_off - t_on)
    n_knots = max(2, int(np.ceil(t_last_s / PROFILE_KNOT_STEP_S - 1e-9)) + 1)
    knots = np.linspace(0.0, t_last_s, n_knots)
    profile = SpeedProfile(knots, distance_m(v0, acceleration_m_s2, knots) - lead_in_m,
                           speed_m_s(v0, acceleration_m_s2, knots))
    return mean_kmh, t_on, profile, v0


def _version() -> str:
    from ishm import __version__

    return __version__
