"""Physics checks of the simulator's coupled solver (sim.solver, run through sim.simulate) against closed forms.

Every test compares the fast coupled solver with an independent result that
does not use it: the closed-form modal solution of a damped SDOF under a
switched-on sine (moving constant force), the static Euler–Bernoulli influence
line, the analytic bridge and quarter-car frequencies and damping, and the
solver's own step-size convergence.  (The presets' frequencies are checked in
test_sim_train.py, the solver against an independent stiff integration in
test_sim_reference.py.)  Each tolerance
is stated and justified next to its assertion.

Tests marked ``xfail(strict=True)`` with a reason starting ``BUG`` or
``INACCURACY`` document a defect found in ``sim/``; when it is fixed the test
XPASSes, which strict mode reports as a failure: then remove the marker.

Conventions of the simulator used here: displacements and forces positive
downwards; at t = 0 the leading axle is ``lead_in_m`` before the bridge.
"""

from __future__ import annotations

import numpy as np
import pytest

import sim
from sim.simulate import Irregularity, SimulationSettings, simulate

GRAVITY = 9.81


# ===========================================================================
# Closed-form references (no ODE solver)
# ===========================================================================
def sdof_sine_from_rest(omega, zeta, force, Omega, t):
    """q, q̇ of  q̈ + 2ζω q̇ + ω² q = F sin(Ω t),  q(0) = q̇(0) = 0,  0 < ζ < 1.

    Particular part  q_p = A sin Ωt + B cos Ωt  with
        A = F (ω² − Ω²)/D,  B = −F·2ζωΩ/D,  D = (ω² − Ω²)² + (2ζωΩ)²;
    homogeneous part  e^{−ζωt}(C1 cos ω_d t + C2 sin ω_d t),  ω_d = ω√(1−ζ²),
    from the initial conditions  C1 = −B,  C2 = (ζω C1 − AΩ)/ω_d.
    """
    t = np.asarray(t, dtype=float)
    D = (omega**2 - Omega**2) ** 2 + (2 * zeta * omega * Omega) ** 2
    A = force * (omega**2 - Omega**2) / D
    B = -force * 2 * zeta * omega * Omega / D
    wd = omega * np.sqrt(1 - zeta**2)
    C1 = -B
    C2 = (zeta * omega * C1 - A * Omega) / wd
    e = np.exp(-zeta * omega * t)
    c, s = np.cos(wd * t), np.sin(wd * t)
    q = A * np.sin(Omega * t) + B * np.cos(Omega * t) + e * (C1 * c + C2 * s)
    qd = (A * Omega * np.cos(Omega * t) - B * Omega * np.sin(Omega * t)
          + e * ((-zeta * omega * C1 + wd * C2) * c + (-zeta * omega * C2 - wd * C1) * s))
    return q, qd


def sdof_free(omega, zeta, q0, v0, tau):
    """q, q̇ of the free damped SDOF from q(0) = q0, q̇(0) = v0."""
    tau = np.asarray(tau, dtype=float)
    wd = omega * np.sqrt(1 - zeta**2)
    b = (v0 + zeta * omega * q0) / wd
    e = np.exp(-zeta * omega * tau)
    c, s = np.cos(wd * tau), np.sin(wd * tau)
    q = e * (q0 * c + b * s)
    qd = e * ((-zeta * omega * q0 + wd * b) * c + (-zeta * omega * b - wd * q0) * s)
    return q, qd


def moving_force_modal(bridge, load_n, v, t, t_enter=0.0):
    """Modal q, q̈ (n_modes, len(t)) of a constant force entering the span at t_enter.

    Mode i:  q̈ + 2ζω_i q̇ + ω_i² q = (2P/(μL)) sin(iπ v τ/L)  for 0 ≤ τ = t − t_enter ≤ L/v,
    from rest; free damped vibration afterwards (the force term is 0 at τ = L/v, so
    q̈ is continuous).  q̈ follows from the ODE itself.
    """
    L, mu, zeta = bridge.span_m, bridge.mass_per_length_kg_m, bridge.damping_ratio
    om = 2 * np.pi * bridge.frequencies_hz
    T = L / v
    tau = np.asarray(t, dtype=float) - t_enter
    on, off = (tau >= 0) & (tau <= T), tau > T
    F = 2 * load_n / (mu * L)
    q = np.zeros((bridge.n_modes, tau.size))
    qdd = np.zeros_like(q)
    for k, i in enumerate(bridge.mode_numbers):
        Om = i * np.pi * v / L
        qa, qda = sdof_sine_from_rest(om[k], zeta, F, Om, tau[on])
        q[k, on] = qa
        qdd[k, on] = F * np.sin(Om * tau[on]) - 2 * zeta * om[k] * qda - om[k] ** 2 * qa
        qT, qdT = sdof_sine_from_rest(om[k], zeta, F, Om, T)
        qb, qdb = sdof_free(om[k], zeta, qT, qdT, tau[off] - T)
        q[k, off] = qb
        qdd[k, off] = -2 * zeta * om[k] * qdb - om[k] ** 2 * qb
    return q, qdd


def modal_static_deflection(bridge, load_x_m, x_m, n_modes=None):
    """n-mode static deflection at x_m per unit load at load_x_m (0 off the span)."""
    L = bridge.span_m
    n = bridge.n_modes if n_modes is None else n_modes
    i = np.arange(1, n + 1)
    a = np.asarray(load_x_m, dtype=float)[..., None]
    on = (a >= 0) & (a <= L)
    k_i = (i * np.pi / L) ** 4 * bridge.bending_stiffness_nm2 * (L / 2)   # ω_i² μL/2
    return np.sum(np.sin(i * np.pi * a / L) * np.sin(i * np.pi * x_m / L) / k_i * on, axis=-1)


def eb_static_deflection(bridge, load_x_m, x_m):
    """Exact Euler–Bernoulli deflection of a simply supported beam, per unit load.

    Load at a (b = L − a): δ(x) = b x (L² − b² − x²)/(6 L EI) for x ≤ a, and the
    mirror image for x > a.
    """
    L, EI = bridge.span_m, bridge.bending_stiffness_nm2
    a = np.asarray(load_x_m, dtype=float)
    b = L - a
    left = b * x_m * (L**2 - b**2 - x_m**2) / (6 * L * EI)
    right = a * (L - x_m) * (L**2 - a**2 - (L - x_m) ** 2) / (6 * L * EI)
    return np.where(x_m <= a, left, right) * ((a >= 0) & (a <= L))


def zero_crossing_frequency(y, fs_hz):
    """Mean frequency from upward zero crossings (linear interpolation)."""
    s = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    tz = (s + y[s] / (y[s] - y[s + 1])) / fs_hz
    return (tz.size - 1) / (tz[-1] - tz[0])


def positive_peaks(y, fs_hz):
    """Times and values of the positive local maxima (parabolic interpolation)."""
    i = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:]) & (y[1:-1] > 0)) + 1
    a, b, c = y[i - 1], y[i], y[i + 1]
    p = 0.5 * (a - c) / (a - 2 * b + c)
    return (i + p) / fs_hz, b - 0.25 * (a - c) * p


def rel(a, b):
    return abs(a / b - 1.0)


# ===========================================================================
# Shared simulations (module scope: each is run once)
# ===========================================================================
STEEL = sim.bridge_preset("steel-33")
ARTIC = sim.train_preset("articulated-004")
ARTIC_SPEEDS = (135.0, 277.0)
IRR = Irregularity(psd="german-low", wavelength_band_m=(1.0, 80.0), seed=3)

_cache: dict = {}


def artic_run(max_step_s, irregularity=None, channels=("bogies", "bridge"), speeds=ARTIC_SPEEDS,
              fresh=False):
    key = (max_step_s, irregularity, channels, speeds)
    if fresh or key not in _cache:
        st = SimulationSettings(fs_hz=1000.0, max_step_s=max_step_s, channels=channels,
                                irregularity=irregularity)
        _cache[key] = simulate(STEEL, ARTIC, list(speeds), st, workers=1)
    return _cache[key]


def artic_all_channels():
    # fs = 1000 Hz, max step 1 ms: one integration step per sample (k = 1), so no
    # anti-alias filter touches the record.
    return artic_run(1e-3, None, ("all",))


# ===========================================================================
# 0. The closed form itself
# ===========================================================================
def test_closed_form_sdof_satisfies_its_ode():
    # Check the formula without an ODE solver: zero initial state, q̇ equal to the
    # centred finite difference of q, and q̈ (FD of q̇) satisfying the ODE.
    # FD error ~ h² q'''/6 with h = 1e-6 s: relative ~1e-10; tolerance 1e-6 of the scale.
    om, zeta, F, Om = 2 * np.pi * 4.52, 0.0188, 0.8, 5.3
    t = np.linspace(0.0, 3.0, 301)
    h = 1e-6
    q, qd = sdof_sine_from_rest(om, zeta, F, Om, t)
    qp, qdp = sdof_sine_from_rest(om, zeta, F, Om, t + h)
    qm, qdm = sdof_sine_from_rest(om, zeta, F, Om, np.abs(t - h))
    assert abs(q[0]) < 1e-18 and abs(qd[0]) < 1e-16
    sl = slice(1, None)
    scale_q = np.abs(qd).max()
    np.testing.assert_allclose(((qp - qm) / (2 * h))[sl], qd[sl], atol=1e-6 * scale_q)
    qdd = (qdp - qdm) / (2 * h)
    resid = qdd + 2 * zeta * om * qd + om**2 * q - F * np.sin(Om * t)
    assert np.abs(resid[sl]).max() < 1e-6 * F
    # and the free decay continues it: starting the free solution from the forced
    # state at t1 reproduces the unforced ODE (FD check as above)
    q1, v1 = sdof_sine_from_rest(om, zeta, F, Om, 1.0)
    tau = np.linspace(h, 2.0, 201)
    qf, vf = sdof_free(om, zeta, q1, v1, tau)
    qfp, vfp = sdof_free(om, zeta, q1, v1, tau + h)
    qfm, vfm = sdof_free(om, zeta, q1, v1, tau - h)
    assert sdof_free(om, zeta, q1, v1, 0.0)[0] == pytest.approx(q1, rel=1e-14)
    resid = (vfp - vfm) / (2 * h) + 2 * zeta * om * vf + om**2 * qf
    assert np.abs(resid).max() < 1e-6 * F


# ===========================================================================
# 1. Moving constant force vs the closed-form modal solution
# ===========================================================================
MF_SPEEDS = (100.0, 200.0, 300.0)
MF_LOAD = 1.0e5


def _moving_force_errors(fs_hz):
    """Peak and rms errors of midspan displacement/acceleration vs the closed form, per speed."""
    # max_step = 1/fs: one integration step per output sample (no anti-alias filter).
    st = SimulationSettings(fs_hz=fs_hz, max_step_s=1.0 / fs_hz, channels=("bridge",),
                            lead_in_m=0.0, lead_out_s=2.0)
    crossings = simulate(STEEL, sim.moving_forces([0.0], [MF_LOAD]), list(MF_SPEEDS), st)
    phi = STEEL.mode_shapes(STEEL.span_m / 2)
    out = []
    for c in crossings:
        assert c.entry_time_s == 0.0
        q, qdd = moving_force_modal(STEEL, MF_LOAD, c.speed_m_s, c.times_s, c.entry_time_s)
        d_ref, a_ref = phi @ q, phi @ qdd
        d_sim, a_sim = c.samples("bridge_mid_disp"), c.samples("bridge_mid")
        pd, pa = np.abs(d_ref).max(), np.abs(a_ref).max()
        out.append(dict(
            speed=c.speed_kmh,
            peak_disp=rel(np.abs(d_sim).max(), pd),
            peak_acc=rel(np.abs(a_sim).max(), pa),
            rms_disp=np.sqrt(np.mean((d_sim - d_ref) ** 2)) / pd,
            rms_acc=np.sqrt(np.mean((a_sim - a_ref) ** 2)) / pa,
            t_end=c.times_s[-1], t_exit=c.axle_exit_times_s()[-1],
        ))
    return out


@pytest.mark.slow
def test_moving_force_matches_closed_form_modal_solution():
    # Step 0.25 ms (fs 4000 Hz, one step per sample).  Tolerances:
    # * peak |acc| within 1 % (brief).  The integrator's relative period error for
    #   the 5th mode (113 Hz, ω·dt = 0.18) is ≤ (ω dt)²/12 = 0.26 % (average
    #   acceleration; smaller for Fox–Goodwin), which shifts the phase of the
    #   high-mode part of the acceleration; measured ≤ 0.04 % with β = 1/12 and
    #   ≤ 0.4 % with β = 1/4.
    # * peak |disp| within 1e-4 and rms(disp error) ≤ 1e-4·peak: the displacement
    #   is 99 % mode 1 (ω·dt = 0.007, period error ~4e-6); measured ≤ 1e-5.
    # * rms(acc error) ≤ 0.5 % of the peak acceleration; measured ≤ 6e-5
    #   (β = 1/12) and ≤ 0.2 % (β = 1/4).
    for e in _moving_force_errors(4000.0):
        assert e["t_end"] > e["t_exit"] + 1.9          # forced phase + ~2 s of free vibration
        assert e["peak_acc"] < 1e-2, e
        assert e["peak_disp"] < 1e-4, e
        assert e["rms_disp"] < 1e-4, e
        assert e["rms_acc"] < 5e-3, e


@pytest.mark.slow
def test_moving_force_error_converges_at_second_order():
    # Halving the step (fs 2000 → 4000 Hz, one step per sample) must divide the
    # rms acceleration error vs the closed form by about 4 (a second-order method:
    # Newmark with γ = 1/2).  Tolerance: ratio in [3, 5.5] (measured 3.86–4.28); an
    # inconsistent solver (first order, or a constant error such as a wrong load
    # or mode shape) would give ~2 or ~1.
    coarse, fine = _moving_force_errors(2000.0), _moving_force_errors(4000.0)
    for c, f in zip(coarse, fine):
        ratio = c["rms_acc"] / f["rms_acc"]
        assert 3.0 < ratio < 5.5, (c["speed"], ratio, c["rms_acc"], f["rms_acc"])


# ===========================================================================
# 2. Static deflection under a slowly moving train
# ===========================================================================
@pytest.mark.slow
def test_slow_train_gives_static_influence_line():
    axles = np.array([0.0, 2.5, 12.5, 15.0])
    loads = np.array([1.5e5, 1.5e5, 1.2e5, 1.2e5])
    # 5 km/h; fs 800 Hz with max step 1.25 ms (k = 1: ω5·dt = 0.89, stable for
    # every Newmark variant in use, and no anti-alias filter).
    st = SimulationSettings(fs_hz=800.0, max_step_s=1.25e-3, channels=("bridge",),
                            lead_in_m=0.0, lead_out_s=0.0)
    c = simulate(STEEL, sim.moving_forces(axles, loads), [5.0], st)[0]
    v, t, L = c.speed_m_s, c.times_s, STEEL.span_m
    x = v * t[:, None] - axles                                # axle positions, m
    modal = (loads * modal_static_deflection(STEEL, x, L / 2)).sum(axis=1)
    exact = (loads * eb_static_deflection(STEEL, x, L / 2)).sum(axis=1)
    d_sim = c.samples("bridge_mid_disp")
    peak = np.abs(modal).max()

    # (a) The dynamic part at 5 km/h: Ω1/ω1 = (πv/L)/ω1 = 0.46 %, so each axle
    # entering/leaving starts a free vibration of ~0.46 % of its own static
    # deflection.  The closed-form dynamic solution (superposed single forces)
    # deviates from the modal static line by 0.21 % of the peak; allow 0.4 %.
    dyn = sum(STEEL.mode_shapes(L / 2) @ moving_force_modal(STEEL, p, v, t, a / v)[0]
              for a, p in zip(axles, loads))
    dyn_vs_static = np.abs(dyn - modal).max() / peak
    assert dyn_vs_static < 4e-3
    assert np.abs(d_sim - modal).max() / peak < 4e-3
    # (b) Sharper: the simulator equals the superposed closed form to 1e-4 of the
    # peak over the whole history (mode-1 step error ~1e-5; measured 3e-7).
    assert np.abs(d_sim - dyn).max() / peak < 1e-4
    # (c) Peak deflection = 5-mode static peak within 5e-4 (dynamic amplification
    # 1/(1 − (Ω/ω)²) − 1 = 2e-5 plus the residual free vibration; measured 8e-5).
    assert rel(np.abs(d_sim).max(), peak) < 5e-4
    # (d) Against the exact Euler–Bernoulli line: the 5-mode truncation error is
    # computed (not assumed) and must be small (Σ_{odd i ≥ 7} 1/i⁴ relative to
    # π⁴/96 ≈ 7e-4 for a midspan load; 1.3e-4 at this train's peak); the
    # simulator's peak lies within that truncation error plus the 5e-4 dynamic
    # allowance of (c) (measured 2.1e-4).
    trunc = rel(np.abs(modal).max(), np.abs(exact).max())
    assert trunc < 1e-3
    assert rel(np.abs(d_sim).max(), np.abs(exact).max()) < trunc + 5e-4
    # 5-mode static vs exact static at every instant: within 0.1 % of the peak.
    assert np.abs(modal - exact).max() / peak < 1e-3


def test_modal_static_converges_to_euler_bernoulli():
    # Sanity check of the two static references: with many modes the modal sum
    # equals the exact formula (series error ~ Σ_{i>n} 1/i⁴ ~ 1/(3n³): 4e-11 for
    # n = 2000; tolerance 1e-8 relative).
    a = np.linspace(0.0, STEEL.span_m, 41)
    for x in (STEEL.span_m / 2, STEEL.span_m / 4):
        many = modal_static_deflection(STEEL, a, x, n_modes=2000)
        exact = eb_static_deflection(STEEL, a, x)
        np.testing.assert_allclose(many, exact, rtol=0, atol=1e-8 * exact.max())
    # midspan load, midspan deflection: P L³/(48 EI)
    assert eb_static_deflection(STEEL, STEEL.span_m / 2, STEEL.span_m / 2) == pytest.approx(
        STEEL.span_m**3 / (48 * STEEL.bending_stiffness_nm2), rel=1e-12)


# ===========================================================================
# 3. Free vibration of the unloaded bridge at n1 with damping ζ
# ===========================================================================
def test_free_vibration_frequency_and_damping():
    st = SimulationSettings(fs_hz=1000.0, max_step_s=1e-3, channels=("bridge",),
                            lead_in_m=0.0, lead_out_s=5.0)
    c = simulate(STEEL, sim.moving_forces([0.0], [1e5]), [200.0], st)[0]
    n1, zeta = STEEL.frequency_hz, STEEL.damping_ratio
    fd = n1 * np.sqrt(1 - zeta**2)            # damped frequency (1.8e-4 below n1)
    # Skip 1 s after the force leaves: modes 3 and 5 decay 9× and 25× faster than
    # mode 1, so the midspan signal is then mode 1 (plus < 1e-3 of higher modes).
    sel = c.times_s > c.axle_exit_times_s()[-1] + 1.0
    for name, tol_f, tol_z in (("bridge_mid_disp", 1e-4, 5e-3), ("bridge_mid", 1e-4, 1e-2)):
        y = c.samples(name)[sel]
        f = zero_crossing_frequency(y, c.fs_hz)
        # Tolerance on frequency 1e-4: the integrator's period error for mode 1
        # (ω·dt = 0.028) is < 7e-5, zero-crossing interpolation error ~1e-6
        # (measured 3e-7 on displacement, 4e-6 on acceleration).
        assert rel(f, fd) < tol_f, (name, f, fd)
        # log decrement over all ~17 cycles: δ = ln(y0/yN)/N, ζ = δ/√(4π² + δ²);
        # also the slope of ln(peak) vs time = −ζ ω_n.  Tolerance 0.5 % (disp) and
        # 1 % (acc, where mode-3 leftovers bias the first peaks); measured ≤ 1e-4
        # and ≤ 1e-3.
        tp, yp = positive_peaks(y, c.fs_hz)
        assert yp.size >= 15
        delta = np.log(yp[0] / yp[-1]) / (yp.size - 1)
        assert rel(delta / np.sqrt(4 * np.pi**2 + delta**2), zeta) < tol_z
        slope = np.polyfit(tp, np.log(yp), 1)[0]
        assert rel(-slope / (2 * np.pi * n1), zeta) < tol_z


# ===========================================================================
# 4. Quarter car: sprung mass free decay on rigid track
# ===========================================================================
@pytest.mark.parametrize("wheelset_mass_kg", [0.0, 1500.0])
def test_quarter_car_free_decay_on_rigid_track(wheelset_mass_kg):
    m, k, c_d = 10000.0, 1.6e6, 6.3e3
    train = sim.quarter_car(m, k, c_d, wheelset_mass_kg)
    fn = np.sqrt(k / m) / (2 * np.pi)                # 2.0132 Hz
    zeta = c_d / (2 * np.sqrt(k * m))                # 2.49 %
    fd = fn * np.sqrt(1 - zeta**2)
    assert train.rigid_track_frequencies_hz() == pytest.approx([fn], rel=1e-12)
    # The bridge crossing excites the mass; after the wheel leaves the bridge it
    # runs on rigid, smooth track: a base-fixed damped SDOF.
    st = SimulationSettings(fs_hz=1000.0, max_step_s=1e-3, channels=("masses",),
                            lead_in_m=10.0, lead_out_s=6.0)
    cr = simulate(STEEL, train, [200.0], st)[0]
    sel = cr.times_s > cr.axle_exit_times_s()[-1] + 0.02
    y = cr.samples("m1_centre")[sel]
    assert np.abs(y).max() > 1e-2                    # it was excited (0.2 m/s²)
    # Tolerances: frequency 1e-4 (ω·dt = 0.013, period error < 2e-5; measured
    # 3e-8), damping ratio 1e-3 relative (measured 1.3e-5).
    assert rel(zero_crossing_frequency(y, cr.fs_hz), fd) < 1e-4
    tp, yp = positive_peaks(y, cr.fs_hz)
    slope = np.polyfit(tp, np.log(yp), 1)[0]
    assert rel(-slope / (2 * np.pi * fn), zeta) < 1e-3


@pytest.mark.slow
def test_quarter_car_loads_bridge_with_its_weight():
    # Coupled load path: a sprung mass crossing at 5 km/h deflects the bridge like
    # a constant force m·g.  Compare with the simulator's own moving-force run of
    # the same weight (both share the bridge model; this checks the suspension
    # and contact-force coupling): max difference ≤ 0.5 % of the peak (the sprung
    # mass bounces at 2 Hz when it enters, a dynamic difference ~Ω1/ω1 of the
    # peak = 0.46 % at most; measured 1.5e-4).  And the peak ≤ 0.4 % from the
    # 5-mode static value m·g·δ(L/2, L/2) (measured 3e-5).
    m = 20000.0
    train = sim.quarter_car(m, 4.0e6, 2.0e4, 0.0)
    st = SimulationSettings(fs_hz=800.0, max_step_s=1.25e-3, channels=("bridge",),
                            lead_in_m=0.0, lead_out_s=0.0)
    qc = simulate(STEEL, train, [5.0], st)[0].samples("bridge_mid_disp")
    mf = simulate(STEEL, sim.moving_forces([0.0], [m * GRAVITY]), [5.0], st)[0].samples("bridge_mid_disp")
    static = m * GRAVITY * modal_static_deflection(STEEL, STEEL.span_m / 2, STEEL.span_m / 2)
    assert np.abs(qc - mf).max() / static < 5e-3
    assert rel(np.abs(qc).max(), static) < 4e-3


# ===========================================================================
# 5. Time-step convergence of the articulated train
# ===========================================================================
def _peaks(crossings):
    return {c.speed_kmh: (np.abs(c.samples("bridge_mid")).max(), np.abs(c.samples("b2_front")).max())
            for c in crossings}


@pytest.mark.slow
def test_time_step_convergence_smooth_track():
    # fs 1000 Hz; max step 1 ms (k = 1) vs 0.5 ms (k = 2, anti-alias filter at
    # 400 Hz, far above the 113 Hz top bridge mode and the 7.3 Hz bogie pitch).
    # Brief: peaks change by < 0.5 % (measured ≤ 0.16 % with β = 1/12; the
    # average-acceleration rule β = 1/4 moves bridge_mid by 3.1 % at 135 km/h).
    coarse, fine = _peaks(artic_run(1e-3)), _peaks(artic_run(5e-4))
    for s in ARTIC_SPEEDS:
        for a, b in zip(coarse[s], fine[s]):
            assert rel(a, b) < 5e-3, (s, a, b)


@pytest.mark.slow
def test_time_step_convergence_with_irregularity():
    # Same with the German low-disturbance irregularity (1–80 m, seed 3): the
    # input reaches v/λ_min = 77 Hz at 277 km/h, still resolved at 1 ms.  The
    # same 0.5 % tolerance holds (measured ≤ 0.21 %).
    coarse, fine = _peaks(artic_run(1e-3, IRR)), _peaks(artic_run(5e-4, IRR))
    for s in ARTIC_SPEEDS:
        for a, b in zip(coarse[s], fine[s]):
            assert rel(a, b) < 5e-3, (s, a, b)


# ===========================================================================
# 6. Static equilibrium start
# ===========================================================================
def _acc_channels(c):
    return [n for n in c.channel_names if c.channel(n).quantity == "acceleration"]


@pytest.mark.slow
def test_static_start_no_transient_before_entry():
    # k = 1 (no anti-alias filter): every acceleration channel (bogies, car bodies,
    # wheelsets, bridge) is ~0 until the leading axle reaches the bridge.
    # Tolerance 1e-9 m/s² (brief); rounding of the static solve gives ~1e-14.
    for c in artic_all_channels():
        pre = c.times_s < c.entry_time_s
        assert pre.sum() > 100
        worst = max(np.abs(c.samples(n)[pre]).max() for n in _acc_channels(c))
        assert worst < 1e-9, (c.speed_kmh, worst)


@pytest.mark.slow
def test_static_start_with_oversampling_quiet_until_filter_support():
    # With k = 2 the zero-phase anti-alias filter (8th-order Butterworth at
    # 0.4·fs, run forwards and backwards) spreads the entry backwards in time by
    # its impulse-response length (~tens of ms at fs = 1000 Hz); up to 50 ms
    # before entry the record must still be quiet (< 1e-9 m/s²).
    for c in artic_run(5e-4):
        pre = c.times_s < c.entry_time_s - 0.05
        worst = max(np.abs(c.samples(n)[pre]).max() for n in _acc_channels(c))
        assert worst < 1e-9, (c.speed_kmh, worst)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "INACCURACY sim/simulate.py _run_job: with oversampling (k > 1) the zero-phase "
    "sosfiltfilt anti-alias filter makes the accelerations non-zero before the first "
    "axle reaches the bridge: bridge_mid 4e-4-8e-4 m/s² at the last sample before entry, "
    "1e-5 at 10 ms, 2e-7 at 20 ms; bogies ~2e-7 m/s² (articulated-004, 135/277 km/h, "
    "fs 1000 Hz, step 0.5 ms)"))
def test_static_start_with_oversampling_no_precursor():
    for c in artic_run(5e-4):
        pre = c.times_s < c.entry_time_s
        worst = max(np.abs(c.samples(n)[pre]).max() for n in _acc_channels(c))
        assert worst < 1e-9, (c.speed_kmh, worst)


# ===========================================================================
# 7. Axle entry and exit times
# ===========================================================================
def test_single_force_entry_and_exit_times():
    lead_in = 12.0
    st = SimulationSettings(fs_hz=1000.0, max_step_s=1e-3, channels=("bridge", "wheelsets"),
                            lead_in_m=lead_in, lead_out_s=1.0)
    c = simulate(STEEL, sim.moving_forces([0.0], [1e5]), [150.0], st)[0]
    v, t = c.speed_m_s, c.times_s
    assert c.entry_time_s == pytest.approx(lead_in / v, rel=1e-14)
    t_in, t_out = c.axle_entry_times_s()[0], c.axle_exit_times_s()[0]
    assert t_in == c.entry_time_s and t_out == pytest.approx(t_in + STEEL.span_m / v, rel=1e-14)
    d = c.samples("bridge_mid_disp")
    eps = 1e-9
    # exactly zero before entry, non-zero from the first sample after it (positive,
    # downwards, at first; a few ms later midspan briefly lifts, by the 3rd and 5th
    # modes excited by a force near the support — the closed form does the same)
    assert np.all(d[t < t_in - eps] == 0.0)
    first = np.flatnonzero(t > t_in + eps)[0]
    assert d[first] > 0 and np.all(d[first:] != 0.0)
    # and equal to the closed form shifted by entry_time_s (1e-4 of peak, as in test 1
    # at this coarser 1 ms step: mode-1 period error 7e-5).
    q, _ = moving_force_modal(STEEL, 1e5, v, t, t_in)
    ref = STEEL.mode_shapes(STEEL.span_m / 2) @ q
    assert np.abs(d - ref).max() < 1e-3 * np.abs(ref).max()
    # the axle's wheel acceleration is non-zero exactly while it is on the span
    w = c.samples("w1")
    assert np.all(w[(t < t_in - eps) | (t > t_out + eps)] == 0.0)
    on = (t > t_in + eps) & (t < t_out - eps)
    assert np.count_nonzero(w[on]) >= on.sum() - 2


@pytest.mark.slow
def test_articulated_axle_entry_and_exit_times():
    for c in artic_all_channels():
        v, t = c.speed_m_s, c.times_s
        dist = c.train.axle_distances_m
        assert dist[0] == 0.0
        np.testing.assert_allclose(dist, ARTIC.axle_x_m - ARTIC.axle_x_m[0], rtol=0, atol=1e-12)
        lead_in = STEEL.span_m + 60.0                          # default lead-in
        assert c.entry_time_s == pytest.approx(lead_in / v, rel=1e-14)
        t_in, t_out = c.axle_entry_times_s(), c.axle_exit_times_s()
        np.testing.assert_allclose(t_in, c.entry_time_s + dist / v, rtol=1e-14)
        np.testing.assert_allclose(t_out, t_in + STEEL.span_m / v, rtol=1e-14)
        # Each wheelset's acceleration (rigid contact, smooth rails) is exactly 0 on
        # the approach tracks and non-zero while it rolls over the moving bridge.
        eps = 1e-9
        for j, w in enumerate(ARTIC.wheelsets):
            a = c.samples(w.name)
            assert np.all(a[(t < t_in[j] - eps) | (t > t_out[j] + eps)] == 0.0), w.name
            on = np.flatnonzero((t > t_in[j] + eps) & (t < t_out[j] - eps))
            assert a[on[0]] != 0.0 and a[on[-1]] != 0.0, w.name
            assert np.count_nonzero(a[on]) >= on.size - 2, w.name


# ===========================================================================
# 8. Irregularity: determinism and seeds
# ===========================================================================
@pytest.mark.slow
def test_irregularity_is_deterministic_and_seeded():
    base = artic_run(1e-3, IRR)
    # a second, independent run with an equal (not the same) settings object
    again = artic_run(1e-3, Irregularity(psd="german-low", wavelength_band_m=(1.0, 80.0), seed=3),
                      fresh=True)
    other = artic_run(1e-3, Irregularity(psd="german-low", wavelength_band_m=(1.0, 80.0), seed=4))
    for b, a, o in zip(base, again, other):
        for name in b.channel_names:
            np.testing.assert_array_equal(b.samples(name), a.samples(name))
        # a different track gives a clearly different bogie response (> 10 % rms)
        x, y = b.samples("b2_front"), o.samples("b2_front")
        assert np.sqrt(np.mean((x - y) ** 2)) > 0.1 * np.sqrt(np.mean(x**2))
    # irregularity on vs off differs too
    flat = artic_run(1e-3)
    assert not np.array_equal(flat[0].samples("b2_front"), base[0].samples("b2_front"))


# ===========================================================================
# 9. Contact forces: static weight
# ===========================================================================
def _force_sum(c):
    return np.sum([c.samples(n) for n in c.channel_names if c.channel(n).quantity == "force"], axis=0)


@pytest.mark.slow
def test_contact_forces_carry_train_weight_on_approach():
    # On the rigid approach, at constant speed and without irregularity, the
    # contact forces are the static axle loads: their sum is the train weight
    # (Σ masses · 9.81) to 1e-9 relative (rounding only), at every sample after
    # the first (see the xfail test below for t = 0) and before entry; and the
    # per-axle loads stay constant.
    weight = ARTIC.mass_kg * GRAVITY
    assert weight == pytest.approx(3449196.0, rel=1e-12)       # 351.6 t
    for c in artic_all_channels():
        pre = np.flatnonzero(c.times_s < c.entry_time_s)
        F = _force_sum(c)
        np.testing.assert_allclose(F[pre[1:]], weight, rtol=1e-9)
        for n in c.channel_names:
            if c.channel(n).quantity == "force":
                p = c.samples(n)[pre[1:]]
                assert np.ptp(p) < 1e-9 * weight, n


@pytest.mark.slow
def test_contact_forces_at_t0_equal_train_weight():
    weight = ARTIC.mass_kg * GRAVITY
    for c in artic_all_channels():
        assert _force_sum(c)[0] == pytest.approx(weight, rel=1e-9)


def test_quarter_car_contact_force_at_t0():
    st = SimulationSettings(fs_hz=1000.0, max_step_s=1e-3, channels=("forces",), lead_in_m=5.0,
                            lead_out_s=0.0)
    c = simulate(STEEL, sim.train_preset("quarter-car"), [200.0], st)[0]
    f = c.samples("w1_force")
    assert f[1] == pytest.approx(10000.0 * GRAVITY, rel=1e-9)     # passes: step 1 is right
    assert f[0] == pytest.approx(10000.0 * GRAVITY, rel=1e-9)     # fails: 0 N




# ===========================================================================
# 10. Wheelset outputs: the last wheelset on the span
# ===========================================================================
def _one_bogie():
    from sim.train import train_from_dict

    return train_from_dict({
        "name": "one-bogie", "bogie_spacing_m": 17.5, "length_m": 6.0,
        "defaults": {"bogie": {"wheelbase_m": 2.7, "mass_kg": 2600.0, "pitch_inertia_kg_m2": 2000.0,
                               "wheelset_mass_kg": 1800.0, "primary_stiffness_n_m": 1.15e6,
                               "primary_damping_ns_m": 1.5e4, "sensor_offset_m": 1.05}},
        "bogies": [{"index": 1, "x_m": 3.0}], "carbodies": []})


@pytest.mark.slow
def test_last_wheelset_output_agrees_with_radau():
    # A single bogie (two wheelsets) on smooth rails: the recorded wheelset accelerations and
    # the last one's contact force against the stiff reference integration (sim.reference,
    # Radau rtol 1e-7).  Tolerance: largest difference 2 % of each channel's peak (w1, and w2
    # while both axles are on the span: measured 0.9 %, the impulses as an axle enters or
    # leaves sampled differently; w2 while alone on the span was 28 % off before its record
    # took the bridge's acceleration through the padded slot index).
    from sim.reference import reference_crossing

    train = _one_bogie()
    st = SimulationSettings(fs_hz=1000.0, channels=("w1", "w2", "w2_force"), lead_in_m=5.0, lead_out_s=0.0,
                            anti_alias=False)
    fast = simulate(STEEL, train, [140.0], st)[0]
    t, ref, names = reference_crossing(STEEL, train, 140.0, st, lead_in_m=5.0, rtol=1e-7)
    assert list(names) == list(fast.channel_names)
    peak = np.abs(ref).max(axis=0)
    worst = np.abs(fast.data - ref).max(axis=0) / peak
    assert np.all(worst < 0.02), dict(zip(names, worst))
