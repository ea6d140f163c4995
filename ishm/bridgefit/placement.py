"""Where the axles are: each run's modal loads and contact sampler for the bridge at one place.

The model (:class:`ishm.bridgefit.model.BridgeModel`) drives the first mode on a time grid of
step dx/v per run (an axle advances one position step dx a time step; where a run's speed
changes, the steps follow its speed profile) and reads the mode shape
under each instrumented bogie's axles on the modelled stretch.  What does not depend on the
bridge's place is computed once (:func:`axle_timing`, :func:`added_mass_nodes`); what does, for
each place (:func:`placement`).  Lengths in m, times in s, frequencies in Hz; masses as a share
of the modal mass.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ishm.crossrun import run_times_s
from ishm.errors import ParameterError

__all__ = ["AxleTiming", "AddedMassNodes", "ContactSampler", "Placement", "axle_timing", "added_mass_nodes", "placement"]


@dataclass(frozen=True, eq=False)
class AxleTiming:
    """Each run's axles on the model's time grid, independent of the bridge's place.

    Attributes
    ----------
    x_first : ndarray
        Each axle's position at the first time step (run, axle), m; padded axles at −1e9 m.
    steps_s : ndarray
        Each run's time step dx/v, s; with a run whose speed changes, each step of each run
        (run, t): the time its axles took to advance the last dx.
    n_steps : ndarray
        Each run's number of time steps.
    nt : int
        Time steps of the common (padded) grid.
    frac : ndarray
        (run, bogie): fractional part of the time index where each bogie's first axle is at the
        stretch's first position (the sampler interpolates between two steps).
    xb : ndarray
        (run, bogie, axle of the bogie, x): each axle's position when its bogie's first axle is at x
        of the stretch, m (padded axles at −1e9 m).
    bogie_weight : ndarray
        (run, bogie): each bogie's share of the train mean over its number of axles.
    sampler_steps : ndarray
        (run, bogie, 2): the two time steps each bogie's first axle is between when it is at the
        stretch's first position (the contact at the stretch's x-th position reads x steps later).
    """

    x_first: np.ndarray
    steps_s: np.ndarray
    n_steps: np.ndarray
    nt: int
    frac: np.ndarray
    xb: np.ndarray
    bogie_weight: np.ndarray
    sampler_steps: np.ndarray
    _phases: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def xb_phases(self, span_m: float) -> tuple:
        """sin and cos of π·xb/span (xb's shape; ``span_m`` in m), kept for the next place."""
        phases = self._phases.get(span_m)
        if phases is None:
            angle = np.pi / span_m * self.xb
            phases = (np.sin(angle), np.cos(angle))
            self._phases.clear()
            self._phases[span_m] = phases
        return phases


def _run_axles(c, v: float, entry: float, xs: np.ndarray, dx: float, span_m: float) -> tuple:
    """One run's axles: their positions at its first step (m), its step count and step (s), and its
    bogies' (first time index, its fraction, axle positions over xs, axle counts, channel shares)."""
    d = c.train.axle_distances_m
    bogies = [int(ch.index) for ch in c.channels
              if ch.body == "bogie" and ch.quantity == "acceleration" and ch.index is not None]
    bogies = [b for b in bogies if c.train.axles_of_bogie(b).size]
    # several channels on one bogie ride on the same contact: one term, weighted by their share
    ids, counts = np.unique(bogies, return_counts=True)
    bogie_axles = [c.train.axles_of_bogie(int(b)) for b in ids]
    dt = dx / v
    t0 = entry + (xs[0] - 5.0) / v
    nt = int(np.ceil((d[-1] + span_m + xs[-1] - xs[0] + 10.0) / dx)) + 2
    m = max(a.size for a in bogie_axles)
    # axle offsets in each bogie; a bogie with fewer axles is padded with an offset that
    # puts the axle far off the bridge (weight 0 in the mode shape)
    rel = np.full((len(bogie_axles), m), -1e9)
    first = np.zeros(len(bogie_axles))
    for b, axles in enumerate(bogie_axles):
        rel[b, :axles.size] = d[axles] - d[axles[0]]
        first[b] = d[axles[0]]
    pos = (entry + (first + xs[0]) / v - t0) / dt                     # fractional time index
    j0 = np.floor(pos).astype(int)
    xb = xs[None, None, :] - rel[:, :, None]                            # (n_bogie, m, n_x)
    n_axles = np.array([a.size for a in bogie_axles], dtype=float)
    return v * (t0 - entry) - d, nt, dt, (j0, pos - j0, xb, n_axles, counts / counts.sum())


def _varying_steps(c, v: float, entry: float, x0_m: float, dx: float, nt: int) -> np.ndarray:
    """The time steps of a run whose leading axle advances ``dx`` (m) a step from ``x0_m`` (m, the
    run's frame at speed ``v`` m/s and entry ``entry`` s), from the crossing's speed profile: step j
    is the time from position j − 1 to position j, s (``nt`` steps; beyond the record at the speed of
    its nearest end)."""
    t = run_times_s(c, v, entry, x0_m + dx * np.arange(-1, nt))
    step = np.diff(t)
    known = np.flatnonzero(np.isfinite(step))
    if known.size == 0:
        raise ParameterError("the record does not reach the modelled stretch of the bridge fit")
    step[:known[0]] = step[known[0]]
    step[known[-1] + 1:] = step[known[-1]]
    return step


def axle_timing(cancelled, crossings, runs: np.ndarray, xs: np.ndarray, dx: float, span_m: float) -> AxleTiming:
    """The axles of the runs ``runs`` of ``cancelled`` on the model's time grids (:class:`AxleTiming`).

    ``xs`` is the modelled stretch of the campaign's position grid (step ``dx``, m).  The modal load
    of all runs lies on one padded time grid (zeros after a run's end change nothing before it: the
    response is causal); runs with fewer axles or bogies are padded with axles far off the bridge
    and bogies of zero weight.
    """
    first_positions, n_steps, steps, gathers = [], [], [], []
    for k in runs:
        v = float(cancelled.speed_m_s[k])
        entry = crossings[k].entry_time_s + float(cancelled.offset_m[k]) / v
        p, nt, dt, gather = _run_axles(crossings[k], v, entry, xs, dx, span_m)
        first_positions.append(p)
        n_steps.append(nt)
        steps.append(dt)
        gathers.append(gather)
    nt = max(n_steps)
    if any(crossings[k].speed_profile is not None for k in runs):
        steps = [_varying_steps(crossings[k], float(cancelled.speed_m_s[k]),
                                crossings[k].entry_time_s + float(cancelled.offset_m[k]) / float(cancelled.speed_m_s[k]),
                                xs[0] - 5.0, dx, nt) for k in runs]
    n, n_x = runs.size, xs.size
    n_b = max(g[0].size for g in gathers)
    n_m = max(g[2].shape[1] for g in gathers)
    n_a = max(p.size for p in first_positions)
    x_first = np.full((n, n_a), -1e9)                  # each axle's position at the first step, m
    j0 = np.zeros((n, n_b), dtype=int)
    frac = np.zeros((n, n_b))
    xb_all = np.full((n, n_b, n_m, n_x), -1e9)
    bogie_weight = np.zeros((n, n_b))
    for i, (p, (j, f, xb, n_axles, share)) in enumerate(zip(first_positions, gathers)):
        x_first[i, :p.size] = p
        j0[i, :j.size], frac[i, :j.size] = j, f
        xb_all[i, :j.size, :xb.shape[1]] = xb
        bogie_weight[i, :j.size] = share / n_axles
    # the sampler's pattern: at the stretch's x-th position each bogie reads q at two neighbouring steps
    return AxleTiming(x_first=x_first, steps_s=np.array(steps), n_steps=np.array(n_steps), nt=nt, frac=frac,
                      xb=xb_all, bogie_weight=bogie_weight, sampler_steps=np.stack([j0, j0 + 1], axis=-1))


@dataclass(frozen=True, eq=False)
class AddedMassNodes:
    """The axles' added modal mass a(t) = φ(t)ᵀ·A(f)·φ(t) with the bridge at place 0.

    Attributes
    ----------
    nodes_hz : ndarray
        The frequency nodes, Hz (a(t) is linear in log f between them).
    pad : int
        Time steps of padding either side of the time grid (for places up to the place search's reach).
    at_place0 : ndarray
        a(t) at each node (node, run, pad + t + pad), as a share of the modal mass.
    """

    nodes_hz: np.ndarray
    pad: int
    at_place0: np.ndarray


def _check_matrices(matrices, n_axles, runs, lo: float, hi: float) -> None:
    """Refuse mass matrices that are not real and finite (n_axles, n_axles) at the band's centre."""
    for i, k in enumerate(runs):
        A = np.asarray(matrices[k](float(np.sqrt(lo * hi))))
        if A.shape != (n_axles[i], n_axles[i]) or np.iscomplexobj(A) or not np.all(np.isfinite(A)):
            raise ParameterError(f"axle_mass_matrices[{k}] gives a {A.shape} {A.dtype} matrix for a train of "
                                 f"{n_axles[i]} axles: give a real, finite matrix over its axles")


def _frequency_nodes(used: list, lo: float, hi: float) -> tuple:
    """Nodes from ``lo`` to ``hi`` (Hz) 5 % apart, halved (at most five times) until linear
    interpolation misses every matrix of ``used`` by at most 1 % of its largest entry: the nodes and
    each matrix function's values there (by id)."""
    step = np.log(1.05)
    for _ in range(5):
        n = max(2, int(np.ceil(np.log(hi / lo) / step)) + 1)
        nodes_hz = np.exp(np.linspace(np.log(lo), np.log(hi), n))
        mids = np.sqrt(nodes_hz[:-1] * nodes_hz[1:])
        worst, at_nodes = 0.0, {}
        for fun in used:
            at = at_nodes[id(fun)] = np.array([fun(f) for f in nodes_hz])
            mid = np.array([fun(f) for f in mids])
            if np.iscomplexobj(at) or not (np.all(np.isfinite(at)) and np.all(np.isfinite(mid))):
                raise ParameterError("the axles' mass matrices are not real and finite at every frequency "
                                     f"of {lo:.2f}-{hi:.2f} Hz: give real, finite matrices")
            scale = max(float(np.max(np.abs(at))), 1e-300)
            worst = max(worst, float(np.max(np.abs(mid - 0.5 * (at[:-1] + at[1:])))) / scale)
        if worst <= 0.01:
            return nodes_hz, at_nodes
        step /= 2.0
    raise ParameterError(f"the axles' mass matrices change too fast with frequency for nodes "
                         f"{100 * (np.exp(2 * step) - 1):.1f} % apart (interpolation misses them by "
                         f"{100 * worst:.0f} %): an undamped or very lightly damped suspension resonance "
                         "in the band; give the suspension's damping")


def added_mass_nodes(matrices, timing: AxleTiming, n_axles, runs, band_hz, max_shift_m: float, span_m: float,
                     dx: float) -> AddedMassNodes:
    """The added modal mass a(t) = φ(t)ᵀ·A(f)·φ(t) at the bridge's place 0 (:class:`AddedMassNodes`).

    A is each run's axle mass matrix over the modal mass (``matrices[k]``, a function of frequency
    in Hz), on frequency nodes and on a time grid wide enough for every place within
    ``max_shift_m`` (m; a bridge k grid steps further on meets every axle k steps later).  The
    nodes reach from the band to where a loaded bridge vibrates (f/sqrt(1 + a) for −0.5 < a < 0.9),
    5 % apart, and closer where linear interpolation between them would miss A by more than 1 % of
    its largest entry (a lightly damped suspension).  Raises :class:`ParameterError` for a matrix
    that changes faster than nodes 0.3 % apart resolve, that is not real and finite at every node,
    or an added mass outside (−0.5, 0.9) of the modal mass.
    """
    L, nt = span_m, timing.nt
    lo, hi = band_hz[0] / 1.4, band_hz[1] * 1.5
    used = list({id(matrices[k]): matrices[k] for k in runs}.values())
    _check_matrices(matrices, n_axles, runs, lo, hi)
    nodes_hz, at_nodes = _frequency_nodes(used, lo, hi)
    pad = int(np.ceil((max_shift_m + 6.0) / dx)) + 3
    j = np.arange(-pad, nt + pad)
    nodes = np.zeros((nodes_hz.size, runs.size, j.size))
    for i, k in enumerate(runs):
        x = timing.x_first[i, :n_axles[i]][None, :] + j[:, None] * dx                 # (t, axle)
        phi = np.where((x >= 0) & (x <= L), np.sin(np.pi / L * np.clip(x, 0.0, L)), 0.0)
        rows = np.flatnonzero(phi.any(axis=1))
        on = phi[rows]
        for n, A in enumerate(at_nodes[id(matrices[k])]):
            nodes[n, i, rows] = np.sum((on @ A) * on, axis=1)                          # φᵀ·A·φ per step
    if nodes.min() <= -0.5 or nodes.max() >= 0.9:
        n, i, _ = np.unravel_index(int(np.argmax(np.abs(nodes - 0.2))), nodes.shape)
        raise ParameterError(f"the axles' mass matrices add {100 * nodes[n, i].max():.0f} % and take "
                             f"{100 * max(-nodes[n, i].min(), 0.0):.0f} % of the bridge's modal mass at "
                             f"{nodes_hz[n]:.2f} Hz (run {runs[i] + 1}): outside the -50 % to 90 % the "
                             "moving-mass model carries (a suspension resonance, or masses of another bridge)")
    return AddedMassNodes(nodes_hz=nodes_hz, pad=pad, at_place0=nodes)


@dataclass(frozen=True, eq=False)
class ContactSampler:
    """The train mean of every run's contact displacement from the modal coordinate q on the time grid.

    At the stretch's x-th position, bogie b of run k reads q at the steps ``steps[k, 2b + s] + x``
    (s = 0, 1: the two steps its first axle is between) with the weight ``weights[k, 2b + s, x]``
    (its axles' mode shape there, its share of the train mean and the linear interpolation).
    """

    steps: np.ndarray            # (run, 2·bogie), int
    weights: np.ndarray          # (run, 2·bogie, x)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """The contact displacement (…, run, x) from q (…, run, t) (the units of q)."""
        n_run, _, n_x = self.weights.shape
        windows = sliding_window_view(q, n_x, axis=-1)                  # (…, run, t − n_x + 1, x), a view
        out = np.empty(q.shape[:-1] + (n_x,))
        for k in range(n_run):                    # run by run: what is read at once stays small
            out[..., k, :] = np.einsum("...cx,cx->...x", windows[..., k, self.steps[k], :], self.weights[k])
        return out


@dataclass(frozen=True, eq=False)
class Placement:
    """The model's loads and contact sampler with the bridge at [shift_m, shift_m + span] (m).

    Attributes
    ----------
    shift_m : float
        Place of the bridge's first support in the campaign frame, m.
    loads : ndarray
        Modal load of unit forces (run, t) on the common time grid.
    dynamic_at : tuple or None
        For the dynamic loads: the flat time index and mode shape of each axle's load at each step,
        where its bogie's sensors are then (fractional index into the campaign grid) and its run;
        None without the dynamic loads' term.
    added : ndarray or None
        The axles' added modal mass Σ m·φ² (run, t) for a mass per axle, or None.
    added_nodes : ndarray or None
        With mass matrices: a(t) at each frequency node (node, run, t), or None.
    sampler : ContactSampler
        The train mean of every run's contact displacement from the modal coordinate.
    """

    shift_m: float
    loads: np.ndarray
    dynamic_at: tuple | None
    added: np.ndarray | None
    added_nodes: np.ndarray | None
    sampler: ContactSampler


def placement(timing: AxleTiming, shift_m: float, *, span_m: float, dx: float, n_x: int, axle_mass_ratio: float,
              nodes: AddedMassNodes | None, sensor_lead: np.ndarray | None, x0_m: float) -> Placement:
    """The bridge at [shift_m, shift_m + span_m] in the campaign frame (m): its :class:`Placement`.

    The frame's origin is the mean of the runs' reported bridge positions; its error, common to all
    runs, is not seen by the cross-run alignment and is fitted by the place search instead.
    ``sensor_lead`` (per run, m: the sensors behind a bogie's first axle) is given with the dynamic
    loads' term, None without; ``x0_m`` is the campaign grid's first position, m.
    """
    s = float(shift_m)
    L, n_run, nt = span_m, timing.steps_s.shape[0], timing.nt
    # the mode shape sin(π·x/L) comes from sines and cosines of small sets of angles (their sums and
    # differences), not a sine per element: the arrays are large and a search makes many places.
    # Modal load of unit forces: each axle is on the bridge for about L/dx steps (it advances dx a step)
    first = np.ceil((s - timing.x_first) / dx)                                                # (run, axle)
    k = np.arange(int(L / dx) + 2)
    step = first[..., None] + k                                                              # (run, axle, k)
    on = (step >= 0) & (step < timing.n_steps[:, None, None])
    where = (step + (np.arange(n_run) * nt)[:, None, None])[on].astype(int)
    x = timing.x_first[..., None] + step * dx - s
    at_first, per_step = np.pi / L * (timing.x_first + first * dx - s), np.pi / L * dx * k     # π·x/L = their sum
    sine = np.sin(at_first)[..., None] * np.cos(per_step) + np.cos(at_first)[..., None] * np.sin(per_step)
    value = np.where((x >= 0) & (x <= L), sine, 0.0)[on]
    loads = np.bincount(where, value, minlength=n_run * nt).reshape(n_run, nt)
    # for the dynamic loads: where a bogie's first axle is when its sensors are over the axle at those
    # steps (fractional index into the campaign grid)
    dynamic_at = None
    if sensor_lead is not None:
        ahead = (timing.x_first + sensor_lead[:, None])[..., None] + step * dx
        dynamic_at = (where, value, ((ahead - x0_m) / dx)[on], np.broadcast_to(
            np.arange(n_run)[:, None, None], step.shape)[on])
    # the axles' added modal mass, Σ m·φ², when they move with the deck; with mass matrices, at each
    # frequency node, the precomputed a(t) of place 0 read k steps later (k the place in whole steps)
    added = (axle_mass_ratio * np.bincount(where, value * value, minlength=n_run * nt).reshape(n_run, nt)
             if axle_mass_ratio > 0 else None)
    added_nodes = None
    if nodes is not None:
        # a(t; s) = a(t − s/dx; 0), linear between the whole steps either side
        k = int(np.floor(s / dx))
        w = s / dx - k
        pad, at0 = nodes.pad, nodes.at_place0
        first = at0[:, :, pad - k:pad - k + nt]
        added_nodes = (1.0 - w) * first + w * at0[:, :, pad - k - 1:pad - k - 1 + nt]
    # the mode shape under each bogie's axles, averaged over its axles and weighted by its channels
    xb_sin, xb_cos = timing.xb_phases(L)
    sine = xb_sin * np.cos(np.pi / L * s) - xb_cos * np.sin(np.pi / L * s)                  # sin(π·(xb − s)/L)
    x = timing.xb - s
    phi = np.where((x >= 0) & (x <= L), sine, 0.0).sum(axis=2) * timing.bogie_weight[..., None]   # (run, bogie, x)
    w1 = timing.frac[..., None] * phi                 # linear interpolation between the two steps
    weights = np.stack([phi - w1, w1], axis=2).reshape(n_run, -1, n_x)                  # (run, 2·bogie, x)
    sampler = ContactSampler(steps=timing.sampler_steps.reshape(n_run, -1), weights=weights)
    return Placement(shift_m=s, loads=loads, dynamic_at=dynamic_at, added=added, added_nodes=added_nodes,
                     sampler=sampler)
