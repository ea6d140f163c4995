"""An independent integration of the coupled equations with scipy's stiff solvers.

The same physics as :mod:`sim.solver` — modal bridge, multibody train, rigid
wheel–rail contact — but assembled as full time-varying matrices

    M(t) ÿ + C(t) ẏ + K(t) y = F(t),   y = [q; u],

and integrated as a first-order system by :func:`scipy.integrate.solve_ivp`
(BDF or Radau, tight tolerances).  It is slow and exists to check the fast
solver (tests and ``benchmarks/sweep.py``), as MATLAB's ode15s served the
reference study.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from sim.bridge import Bridge
from sim.outputs import OutputMap
from sim.settings import SimulationSettings
from sim.solver import TrackInput
from sim.train import Train

__all__ = ["reference_crossing"]


def _modes(bridge: Bridge, x: np.ndarray, v: float, accel: float = 0.0):
    """φ_i(x_j) and its time derivatives for wheels at x (m) moving at v (m/s) with acceleration accel (m/s²)."""
    L = bridge.span_m
    i = bridge.mode_numbers[:, None]
    on = ((x >= 0) & (x <= L))[None, :]
    k = i * np.pi / L
    E = np.sin(k * x[None, :]) * on
    Ed = v * k * np.cos(k * x[None, :]) * on
    Edd = -(v * k) ** 2 * np.sin(k * x[None, :]) * on
    if accel:
        Edd = Edd + accel * k * np.cos(k * x[None, :]) * on
    return E, Ed, Edd


def reference_crossing(bridge: Bridge, train: Train, speed_kmh: float, settings: SimulationSettings,
                       *, track: TrackInput | None = None, lead_in_m: float | None = None,
                       method: str = "Radau", rtol: float = 1e-8, atol_scale: float = 1e-10,
                       max_step_s: float | None = None, acceleration_m_s2: float = 0.0):
    """Integrate one crossing with ``solve_ivp`` and return (times_s, channels, channel names).

    Parameters
    ----------
    bridge, train : Bridge, Train
        ``train`` in its running orientation.
    speed_kmh : float
        Speed, km/h (when the leading axle reaches the bridge, if the train accelerates).
    settings : SimulationSettings
        Output rate, channels and lead-in/out as for :func:`sim.simulate.simulate`.
    track : TrackInput or None
        Irregularity under the wheels (None: smooth).
    method : {"Radau", "BDF", "LSODA"}
        Radau by default: scipy's BDF collapses its step size on this system
        at the very start (static equilibrium), which Radau and LSODA do not.
    rtol, atol_scale : float
        Relative tolerance, and absolute tolerance as a fraction of the static
        bridge deflection scale (1 m × atol_scale for displacements).
    max_step_s : float or None
        Largest solver step, s (default: the output interval), so
        that wheels entering and leaving the span are not stepped over.
    acceleration_m_s2 : float
        Constant acceleration of the train, m/s² (negative when braking):
        it runs s(t) = v0·t + a·t²/2 from v0 = √(v² − 2·a·lead_in).
    """
    vm = train.matrices()
    N, m, n = vm.n_body_dofs, vm.n_wheelsets, bridge.n_modes
    u, w = slice(0, N), slice(N, N + m)
    Muu = vm.mass[u, u]
    Mw = np.diag(vm.mass[w, w])
    Cuu, Cuw, Cwu, Cww = (vm.damping[a, b] for a, b in ((u, u), (u, w), (w, u), (w, w)))
    Kuu, Kuw, Kwu, Kww = (vm.stiffness[a, b] for a, b in ((u, u), (u, w), (w, u), (w, w)))
    Fu, Fw = vm.load_n[u], vm.load_n[w]
    om = 2 * np.pi * bridge.frequencies_hz
    mb = bridge.modal_mass_kg
    MB = np.full(n, mb)
    CB = 2 * bridge.damping_ratio * om * mb
    KB = om**2 * mb
    track = track or TrackInput.flat(m)
    lead_in = bridge.span_m + 60.0 if lead_in_m is None else lead_in_m
    acc = float(acceleration_m_s2)
    v = np.sqrt((speed_kmh / 3.6) ** 2 - 2 * acc * lead_in)      # speed at t = 0, m/s
    ax = train.axle_x_m
    a = lead_in + (ax - ax[0])

    def time_at(dist):
        """Time, s, at which the train has run ``dist`` (m)."""
        return 2 * dist / (v + np.sqrt(v * v + 2 * acc * dist))

    t_end = float(time_at(a[-1] + bridge.span_m)) + settings.lead_out_s

    def system(t):
        run = v * t + 0.5 * acc * t * t
        vt = v + acc * t
        x = run - a
        E, Ed, Edd = _modes(bridge, x, vt, acc)
        r, rd, rdd = (z[0] for z in track.wheel_input(x[None, :], np.array([run]), np.array([vt]),
                                                        np.array([acc]) if acc else None))
        M = np.zeros((n + N, n + N))
        C = np.zeros_like(M)
        K = np.zeros_like(M)
        M[:n, :n] = np.diag(MB) + (E * Mw) @ E.T
        M[n:, n:] = Muu
        C[:n, :n] = np.diag(CB) + 2 * (E * Mw) @ Ed.T + E @ Cww @ E.T
        C[:n, n:] = E @ Cwu
        C[n:, :n] = Cuw @ E.T
        C[n:, n:] = Cuu
        K[:n, :n] = np.diag(KB) + (E * Mw) @ Edd.T + E @ Cww @ Ed.T + E @ Kww @ E.T
        K[:n, n:] = E @ Kwu
        K[n:, :n] = Cuw @ Ed.T + Kuw @ E.T
        K[n:, n:] = Kuu
        F = np.concatenate([E @ (Fw - Mw * rdd - Cww @ rd - Kww @ r), Fu - Cuw @ rd - Kuw @ r])
        return M, C, K, F, (E, Ed, Edd, r, rd, rdd)

    def rhs(t, y):
        M, C, K, F, _ = system(t)
        z, zd = y[: n + N], y[n + N:]
        return np.concatenate([zd, np.linalg.solve(M, F - C @ zd - K @ z)])

    def jac(t, y):
        M, C, K, _, _ = system(t)
        Minv = np.linalg.inv(M)
        top = np.hstack([np.zeros_like(M), np.eye(n + N)])
        return np.vstack([top, np.hstack([-Minv @ K, -Minv @ C])])

    y0 = np.zeros(2 * (n + N))
    r0 = track.wheel_input(-a[None, :], np.zeros(1), np.array([v]))[0][0]
    if N:
        y0[n:n + N] = np.linalg.solve(Kuu, Fu - Kuw @ r0)
    fs = settings.fs_hz
    t_out = np.arange(int(np.floor(t_end * fs + 1e-9)) + 1) / fs
    atol = np.full(y0.size, atol_scale)
    atol[n + N:] = atol_scale * 100
    # The right-hand side jumps whenever an axle enters or leaves the span
    # (the slope of the mode shapes under it appears or vanishes): integrate
    # piecewise between those instants so the stiff solver never steps across one.
    events = np.concatenate([time_at(a), time_at(a + bridge.span_m)])
    edges = np.unique(np.concatenate([[0.0], events[(events > 0) & (events < t_out[-1])], [t_out[-1]]]))
    Y = np.empty((y0.size, t_out.size))
    y = y0
    for t_a, t_b in zip(edges[:-1], edges[1:]):
        sel = np.flatnonzero((t_out >= t_a) & (t_out <= t_b))
        sol = solve_ivp(rhs, (t_a, t_b), y, method=method, t_eval=t_out[sel], rtol=rtol, atol=atol,
                        first_step=min(1e-4, 0.5 * (t_b - t_a)),
                        jac=jac if method in ("BDF", "Radau") else None,
                        max_step=max_step_s or 1.0 / fs, dense_output=True)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed between {t_a:.6g} s and {t_b:.6g} s: {sol.message}")
        Y[:, sel] = sol.y
        y = sol.sol(t_b)
    outputs = OutputMap(bridge, train, settings)
    rec = np.empty((t_out.size, outputs.n_channels))
    for k, t in enumerate(t_out):
        y = Y[:, k]
        M, C, K, F, (E, Ed, Edd, r, rd, rdd) = system(t)
        z, zd = y[: n + N], y[n + N:]
        zdd = np.linalg.solve(M, F - C @ zd - K @ z)
        q, qd, qdd = z[:n], zd[:n], zdd[:n]
        uu, ud, udd = z[n:], zd[n:], zdd[n:]
        ww = E.T @ q + r
        wd = E.T @ qd + Ed.T @ q + rd
        wdd = E.T @ qdd + 2 * Ed.T @ qd + Edd.T @ q + rdd
        P = Fw - Mw * wdd - Cwu @ ud - Cww @ wd - Kwu @ uu - Kww @ ww
        rec[k] = outputs.evaluate(np.concatenate([qdd, udd, q, wdd, P])[:outputs.n_state])
    return t_out, rec, [c.name for c in outputs.channels]
