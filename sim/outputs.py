"""What a simulation records: the channels chosen from the integrator's state, and the crossing they make.

:class:`OutputMap` maps the coupled model's state to the recorded channels
(accelerations in m/s², displacements in m, contact forces in N);
:func:`simulated_crossing` wraps one speed's record in an
:class:`ishm.Crossing` with the metadata of a recorded crossing.
"""

from __future__ import annotations

import numpy as np

from ishm.crossing import Channel, Crossing
from ishm.errors import ParameterError
from sim.bridge import Bridge
from sim.settings import CHANNEL_GROUPS, SimulationSettings
from sim.train import Train

__all__ = ["OutputMap", "simulated_crossing"]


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
                       lead_in_m: float, speed_kmh: float, data: np.ndarray) -> Crossing:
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
        Train speed, km/h.
    data : numpy.ndarray
        Samples (n_samples, n_channels) at ``settings.fs_hz``, in the channels' units.

    Returns
    -------
    Crossing
        Its ``train`` geometry carries the nominal design (``train.spec``);
        ``extra["train"]`` describes ``train`` as it ran, and with a trainset
        per run (``settings.trainset_scatter_per_run``) the history says so.
    """
    history = (f"simulated by sim (ishm {_version()}): Newmark beta=1/12 (Fox-Goodwin), dt = {dt_s:.6g} s",)
    if settings.trainset_scatter_per_run > 0:
        history += (f"this run's own trainset: body masses, inertias and suspension of {train.name} scattered "
                    f"about the nominal design (relative std {settings.trainset_scatter_per_run:g}); "
                    f"its mass as it ran {train.mass_kg:.0f} kg",)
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
        history=history,
        extra={
            "source": "sim",
            "bridge": bridge.to_dict(),
            "bridge_frequencies_hz": [float(f) for f in bridge.frequencies_hz],
            "train": train.to_dict(),
            "settings": settings.to_dict(),
            "dt_s": dt_s,
        },
    )


def _version() -> str:
    from ishm import __version__

    return __version__
