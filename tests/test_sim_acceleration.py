"""Runs whose speed changes on the bridge: the simulator at a constant acceleration, against independent truths.

A run is keyed by its speed when the leading axle reaches the bridge's first
support and runs at a constant acceleration a (m/s², negative when braking):
s(t) = v0·t + a·t²/2, v(t) = v0 + a·t (``sim.motion``).  The truths here do
not use the coupled solver: finite differences of the mode shapes and of the
rail input along the path, an independent solution of the modal equations
under a braking force (``scipy.integrate.solve_ivp``), the wheel's rigid-track
kinematics v²r'' + a·r', the constant-speed records written before runs could
accelerate (``data/sim_constant_speed.npz``), closed-form kinematics of the
crossing's metadata, file round trips, and the stiff reference integration
(``sim.reference``).  Each tolerance is stated next to its assertion with the
error measured when it was written.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import sim
from ishm import read_crossing
from ishm.errors import ParameterError
from sim.outputs import OutputMap
from sim.simulate import Irregularity, SimulationSettings, simulate, simulate_to_folder
from sim.solver import CoupledModel, TrackInput, integrate_batch
from sim.train import train_from_dict

DATA = Path(__file__).with_name("data")
STEEL = sim.bridge_preset("steel-33")
SHORT = sim.bridge_preset("fictitious-11")


def _fixture_module():
    spec = importlib.util.spec_from_file_location("make_sim_constant_speed", DATA / "make_sim_constant_speed.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


FIXTURE = _fixture_module()
THREE_BOGIES = train_from_dict(FIXTURE.SHORT_TRAIN)


def rel(a, b):
    return abs(a / b - 1.0)


def quadratic_time(v0, a, d):
    """First t >= 0 with v0·t + a·t²/2 = d, from numpy's polynomial roots (independent of sim.motion)."""
    roots = np.roots([0.5 * a, v0, -d]) if a else np.array([d / v0])
    real = roots[np.isreal(roots)].real
    return float(np.min(real[real >= 0]))


# ===========================================================================
# 1. Kinematics of the wheels: the a·∂/∂x terms
# ===========================================================================
@pytest.mark.parametrize("accel", [-3.0, 2.5])
def test_mode_shape_derivatives_follow_the_path(accel):
    # Ė and Ë of sim.solver.CoupledModel.modes_at are d/dt and d²/dt² of φ_i(x(t)) along
    # x(t) = x0 + v0·t + a·t²/2: compared with central differences (h = 2e-5 s; truncation
    # error (v k)² h²/6 ≈ 2e-8 relative for mode 5 at 40 m/s, rounding ε/((v k) h)² ≈ 3e-7 of
    # mode 1's Ë).  Tolerance 1e-5 of each mode's largest term (measured ≤ 2.6e-8 for Ė,
    # ≤ 2.6e-7 for Ë); without the a·∂E/∂x term mode 1's Ë is off by 1.6e-2 to 2.1e-2.
    model = CoupledModel(STEEL, sim.moving_forces([0.0], [1.0]), 1e-3)
    v0, x0, h = 40.0, 1.0, 2e-5
    t = np.linspace(0.0, 0.7, 57)

    def path(tt):
        return (x0 + v0 * tt + 0.5 * accel * tt * tt)[:, None]

    v = v0 + accel * t
    E, Ed, Edd = model.modes_at(path(t), v, np.full(t.shape, accel))
    Ep, Em = model.modes_at(path(t + h), v)[0], model.modes_at(path(t - h), v)[0]
    fd1 = (Ep - Em) / (2 * h)
    fd2 = (Ep - 2 * E + Em) / (h * h)
    for i in range(STEEL.n_modes):
        assert np.abs(Ed[:, i] - fd1[:, i]).max() < 1e-5 * np.abs(fd1[:, i]).max(), i
        assert np.abs(Edd[:, i] - fd2[:, i]).max() < 1e-5 * np.abs(fd2[:, i]).max(), i
    no_a = model.modes_at(path(t), v)[2]
    assert np.abs(no_a[:, 0] - fd2[:, 0]).max() > 1e-3 * np.abs(fd2[:, 0]).max()


@pytest.mark.parametrize("accel", [-2.0, 1.5])
def test_rail_input_is_the_time_derivative_of_the_faded_profile(accel):
    # ṙ and r̈ of TrackInput.wheel_input are d/dt and d²/dt² of g(s(t))·r(x(t)), the faded
    # profile along the braking or accelerating path, through the fade ramp and beyond it:
    # central differences with h = 1e-5 s.  The ramp and the spline are C² only (their third
    # derivatives jump at the ramp's ends and the spline's knots), where the second difference
    # is off by O(h): tolerance 5e-5 of the peak (measured ≤ 8.2e-6 for r̈, 2.2e-8 for ṙ).
    # Without the a·R' term r̈ would be off by 1.2e-2 and 2.8e-3 of the peak.
    x = np.arange(-40.0, 60.0, 0.05)
    r = 1e-3 * np.sin(2 * np.pi * x / 7.0) + 4e-4 * np.cos(2 * np.pi * x / 2.3 + 0.4)
    track = TrackInput.from_samples(x, r[None, :], [0, 0], fade_m=15.0)
    lead = np.array([0.0, 2.5])
    v0, x0, h = 12.0, -30.0, 1e-5
    t = np.linspace(0.0, 3.0, 301)

    def at(tt):
        run = v0 * tt + 0.5 * accel * tt * tt
        return x0 + run[:, None] - lead, run, v0 + accel * tt

    xs, run, v = at(t)
    R, Rd, Rdd = track.wheel_input(xs, run, v, np.full(t.shape, accel))
    Rp = track.wheel_input(*at(t + h))[0]
    Rm = track.wheel_input(*at(t - h))[0]
    fd1, fd2 = (Rp - Rm) / (2 * h), (Rp - 2 * R + Rm) / (h * h)
    assert np.abs(Rd - fd1).max() < 5e-5 * np.abs(fd1).max()
    assert np.abs(Rdd - fd2).max() < 5e-5 * np.abs(fd2).max()
    no_a = track.wheel_input(xs, run, v)[2]
    assert np.abs(no_a - fd2).max() > 1e-3 * np.abs(fd2).max()
    assert run[0] == 0.0 and run[-1] > 15.0 + 2.5          # the fade (15 m) is crossed by both wheels


@pytest.mark.parametrize("entry_speed, accel, lead_in", [(8.0, -1.0, 60.0), (8.0, 1.0, 25.0)])
def test_wheelset_on_rigid_track_feels_v2_r2_plus_a_r1(entry_speed, accel, lead_in):
    # A wheelset in rigid contact on the approach track over a sinusoidal rail (1 mm, 8 m
    # wavelength): its acceleration is r̈ = v(t)²·r''(x) + a·r'(x), times the fade ramp g
    # of the distance run (r̈ = v²(g r'' + 2g' r' + g'' r) + a(g r' + g' r), analytic).
    # Tolerance 5e-5 of the peak: the rail is a cubic spline on a 1 cm grid, whose
    # curvature is off by (k·dx)²/12 = 5e-6 (measured 4.9e-6 and 4.7e-6).  Leaving out the
    # a·r' terms would be off by 8e-3 and 2e-2 of the peak.
    train = sim.quarter_car(10000.0, 1.6e6, 6.3e3, 1500.0)
    A, k, fade, dt = 1e-3, 2 * np.pi / 8.0, 10.0, 1e-3
    v0 = np.sqrt(entry_speed**2 - 2 * accel * lead_in)
    x = np.arange(-lead_in - 5.0, 50.0, 0.01)
    track = TrackInput.from_samples(x, A * np.sin(k * x), [0], fade_m=fade)
    model = CoupledModel(STEEL, train, dt)
    outputs = OutputMap(STEEL, train, SimulationSettings(fs_hz=1000.0, channels=("wheelsets",)))
    n = int(2 * lead_in / (v0 + entry_speed) / dt) - 1            # until just before the bridge
    rec = integrate_batch(model, [v0], np.array([lead_in]), np.array([n]), track, outputs,
                          accelerations_m_s2=[accel])[0][:, 0]
    t = np.arange(n + 1) * dt
    s, v = v0 * t + 0.5 * accel * t * t, v0 + accel * t
    xw = s - lead_in
    assert xw[-1] < 0.0
    r, r1, r2 = A * np.sin(k * xw), A * k * np.cos(k * xw), -A * k * k * np.sin(k * xw)
    u = np.clip(s / fade, 0.0, 1.0)
    g, g1, g2 = u**3 * (10 - 15 * u + 6 * u**2), 30 * u**2 * (1 - u) ** 2 / fade, 60 * u * (1 - u) * (1 - 2 * u) / fade**2
    truth = v * v * (g * r2 + 2 * g1 * r1 + g2 * r) + accel * (g * r1 + g1 * r)
    peak = np.abs(truth).max()
    assert np.abs(rec - truth).max() < 5e-5 * peak
    assert np.abs(rec - v * v * (g * r2 + 2 * g1 * r1 + g2 * r)).max() > 4e-3 * peak


# ===========================================================================
# 2. A moving force braking across the bridge vs the modal equations
# ===========================================================================
def modal_braking_force(bridge, load_n, entry_speed, accel, t, t_entry, rtol=1e-11):
    """Modal q, q̈ (n_modes, len(t)) of a constant force entering the span at t_entry at entry_speed, accelerating.

    Mode i:  q̈ + 2ζω_i q̇ + ω_i² q = (2P/(μL)) sin(iπ x(τ)/L),  x(τ) = v_e τ + a τ²/2,
    for 0 ≤ x ≤ L, from rest; free damped vibration afterwards.  Integrated by
    scipy's DOP853 (rtol 1e-11) in two pieces split where the force leaves, so the
    solver never steps across the jump of the forcing's slope; q̈ follows from the ODE.
    """
    L, mu, zeta = bridge.span_m, bridge.mass_per_length_kg_m, bridge.damping_ratio
    om = 2 * np.pi * bridge.frequencies_hz
    i = bridge.mode_numbers
    F = 2 * load_n / (mu * L)
    tau_exit = quadratic_time(entry_speed, accel, L)
    n = bridge.n_modes

    def forcing(tau):
        x = entry_speed * tau + 0.5 * accel * tau * tau
        return F * np.sin(np.multiply.outer(i, np.pi * x / L))

    def forced(tau, y):
        return np.concatenate([y[n:], forcing(tau) - 2 * zeta * om * y[n:] - om**2 * y[:n]])

    def free(tau, y):
        return np.concatenate([y[n:], -2 * zeta * om * y[n:] - om**2 * y[:n]])

    tau = np.asarray(t, dtype=float) - t_entry
    q, qdd = np.zeros((n, tau.size)), np.zeros((n, tau.size))
    on, off = (tau >= 0) & (tau <= tau_exit), tau > tau_exit
    kw = dict(method="DOP853", rtol=rtol, atol=1e-16, dense_output=True)
    first = solve_ivp(forced, (0.0, tau_exit), np.zeros(2 * n), **kw)
    y = first.sol(tau[on])
    q[:, on] = y[:n]
    qdd[:, on] = forcing(tau[on]) - 2 * zeta * om[:, None] * y[n:] - om[:, None] ** 2 * y[:n]
    second = solve_ivp(free, (tau_exit, max(tau[-1], tau_exit)), first.y[:, -1], **kw)
    y = second.sol(tau[off])
    q[:, off] = y[:n]
    qdd[:, off] = -2 * zeta * om[:, None] * y[n:] - om[:, None] ** 2 * y[:n]
    return q, qdd


@pytest.mark.parametrize("speed_kmh, accel", [(100.0, -4.0), (100.0, 3.0), (250.0, -6.0)])
def test_braking_moving_force_matches_modal_equations(speed_kmh, accel):
    # A 100 kN force on the 33 m bridge, reaching it at speed_kmh and braking (or
    # accelerating) on it, fs = 2000 Hz with one step per sample (no filter).  Tolerances,
    # in the moving-force test's style (test_sim_solver.py): peak |disp| within 1e-4 and
    # rms(disp error) ≤ 1e-4 of its peak (measured ≤ 3.5e-6 and 2.3e-6); peak |acc| within
    # 1 % and rms(acc error) ≤ 0.5 % of its peak (measured ≤ 2.8e-4 and 2.5e-4).  The
    # same force at the constant entry speed differs by 3-9 % (disp) and 10-44 % (acc) rms.
    st = SimulationSettings(fs_hz=2000.0, max_step_s=5e-4, channels=("bridge",), lead_in_m=0.0,
                            lead_out_s=1.0, acceleration_m_s2=accel)
    c = simulate(STEEL, sim.moving_forces([0.0], [1e5]), [speed_kmh], st)[0]
    ve = speed_kmh / 3.6
    assert c.entry_time_s == 0.0 and c.extra["entry_speed_kmh"] == speed_kmh
    # the force leaves when x = L, as the quadratic says (1e-9 s)
    assert c.axle_exit_times_s()[0] == pytest.approx(quadratic_time(ve, accel, STEEL.span_m), abs=1e-9)
    q, qdd = modal_braking_force(STEEL, 1e5, ve, accel, c.times_s, c.entry_time_s)
    phi = STEEL.mode_shapes(STEEL.span_m / 2)
    d_ref, a_ref = phi @ q, phi @ qdd
    d_sim, a_sim = c.samples("bridge_mid_disp"), c.samples("bridge_mid")
    pd, pa = np.abs(d_ref).max(), np.abs(a_ref).max()
    assert rel(np.abs(d_sim).max(), pd) < 1e-4
    assert np.sqrt(np.mean((d_sim - d_ref) ** 2)) < 1e-4 * pd
    assert rel(np.abs(a_sim).max(), pa) < 1e-2
    assert np.sqrt(np.mean((a_sim - a_ref) ** 2)) < 5e-3 * pa
    # the test tells braking from a constant speed: that would be > 2 % off in displacement
    q0, _ = modal_braking_force(STEEL, 1e5, ve, 0.0, c.times_s, c.entry_time_s, rtol=1e-9)
    assert np.sqrt(np.mean((phi @ q0 - d_ref) ** 2)) > 2e-2 * pd


# ===========================================================================
# 3. Zero acceleration: today's records, bit for bit
# ===========================================================================
def test_zero_acceleration_gives_the_constant_speed_records_bit_for_bit():
    # data/sim_constant_speed.npz was written by the simulator before runs could accelerate
    # (data/README.md).  Zero acceleration, as the default, one value or one per speed, gives
    # the default's records bit for bit (same process), and those agree with the file to
    # 1e-12 of each record's peak: another numpy or BLAS build reorders the floating-point
    # sums (measured 1e-14 between two builds), while an acceleration term left in would be
    # far larger.  No speed profile, and settings whose dict has no acceleration key (the
    # crossing header as before).  The last wheelset's channel (w6) is left out of the
    # comparison with the file: the fixture holds its output from before the fix of the
    # last wheelset's record (test_sim_solver.py::test_last_wheelset_output_agrees_with_radau).
    ref = np.load(DATA / "sim_constant_speed.npz")
    base = FIXTURE.settings()
    default = simulate(SHORT, THREE_BOGIES, list(FIXTURE.SPEEDS_KMH), base)
    kept = [k for k, name in enumerate(ref["channels"]) if name != "w6"]
    for c in default:
        expected = ref[f"v{c.speed_kmh:g}"][:, kept]
        assert [ch.name for ch in c.channels] == list(ref["channels"])
        np.testing.assert_allclose(c.data[:, kept], expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    for st in (base, dataclasses.replace(base, acceleration_m_s2=0.0),
               dataclasses.replace(base, acceleration_m_s2=(0.0, 0.0))):
        crossings = simulate(SHORT, THREE_BOGIES, list(FIXTURE.SPEEDS_KMH), st)
        for c, d in zip(crossings, default):
            np.testing.assert_array_equal(c.data, d.data)
            assert c.speed_profile is None and "entry_speed_kmh" not in c.extra
            assert "acceleration_m_s2" not in c.extra["settings"]
            assert c.entry_time_s == st.lead_in_m / (c.speed_kmh / 3.6)


# ===========================================================================
# 4. The crossing an accelerating run writes
# ===========================================================================
ACC_SPEEDS = (150.0, 110.0)
ACC_VALUES = (-1.5, 0.8)


def accelerating_settings(**kw):
    return dataclasses.replace(FIXTURE.settings(), acceleration_m_s2=ACC_VALUES, **kw)


def test_accelerating_crossing_carries_its_profile():
    # Closed-form kinematics (roots of v0·t + a·t²/2 = d, numpy) against the crossing's
    # metadata: the profile's position at entry_time_s is 0 (1e-9 m), its speed there the
    # given speed (1e-12 relative), its knots ≤ 0.5 s apart over the whole record, every
    # axle's entry and exit time the quadratic's (1e-9 s), and speed_kmh the mean speed on
    # the bridge, (span + train length) / (time from the leading axle on the first support to
    # the last over the second), which for a constant acceleration is also the time average
    # of the profile's speed (trapezoid on 20001 points: 1e-9 relative).
    st = accelerating_settings()
    crossings = simulate(SHORT, THREE_BOGIES, list(ACC_SPEEDS), st)
    lead_in, span = st.lead_in_m, SHORT.span_m
    ax = THREE_BOGIES.axle_x_m - THREE_BOGIES.axle_x_m[0]
    for c, ve_kmh, a in zip(crossings, ACC_SPEEDS, ACC_VALUES):
        ve = ve_kmh / 3.6
        v0 = np.sqrt(ve**2 - 2 * a * lead_in)
        p = c.speed_profile
        assert p is not None
        assert c.extra["entry_speed_kmh"] == ve_kmh and c.extra["acceleration_m_s2"] == a
        t_in = quadratic_time(v0, a, lead_in)
        assert c.entry_time_s == pytest.approx(t_in, abs=1e-9)
        assert abs(float(p.position_at_m(c.entry_time_s))) < 1e-9
        assert float(p.speed_at_m_s(c.entry_time_s)) == pytest.approx(ve, rel=1e-12)
        assert p.times_s[0] == 0.0 and p.times_s[-1] == c.times_s[-1]
        assert np.diff(p.times_s).max() <= 0.5 + 1e-12
        np.testing.assert_allclose(p.position_m, v0 * p.times_s + 0.5 * a * p.times_s**2 - lead_in, atol=1e-9)
        np.testing.assert_allclose(p.speed_m_s, v0 + a * p.times_s, rtol=1e-12)
        entries = [quadratic_time(v0, a, lead_in + d) for d in ax]
        exits = [quadratic_time(v0, a, lead_in + d + span) for d in ax]
        np.testing.assert_allclose(c.axle_entry_times_s(), entries, atol=1e-9)
        np.testing.assert_allclose(c.axle_exit_times_s(), exits, atol=1e-9)
        mean = (span + ax[-1]) / (exits[-1] - entries[0])
        assert c.speed_kmh == pytest.approx(3.6 * mean, rel=1e-12)
        tt = np.linspace(entries[0], exits[-1], 20001)
        assert c.speed_kmh == pytest.approx(3.6 * np.trapezoid(p.speed_at_m_s(tt), tt) / (tt[-1] - tt[0]), rel=1e-9)
        # the record ends lead_out_s after the last axle has left (to a sample)
        assert exits[-1] + st.lead_out_s - 1 / st.fs_hz < c.times_s[-1] <= exits[-1] + st.lead_out_s + 1e-9
        assert any("constant acceleration" in h for h in c.history)
        assert c.extra["settings"]["acceleration_m_s2"] == list(ACC_VALUES)


def test_crossing_files_round_trip_the_profile(tmp_path):
    # simulate_to_folder names each file by the given speed (the run's key) and lists it in
    # the manifest with its mean speed, entry speed and acceleration; the speed profile,
    # entry time and speed_kmh come back from CSV and npz exactly (JSON metadata), the
    # samples exactly from npz and to the 10 digits written from CSV (rel 1e-9 of the peak).
    st = accelerating_settings()
    mem = {c.extra["entry_speed_kmh"]: c for c in simulate(SHORT, THREE_BOGIES, list(ACC_SPEEDS), st)}
    for fmt in ("csv", "npz"):
        folder = tmp_path / fmt
        manifest = json.loads(simulate_to_folder(SHORT, THREE_BOGIES, list(ACC_SPEEDS), folder, st, workers=1,
                                                 file_format=fmt).read_text())
        entries = manifest["crossings"]
        assert [e["entry_speed_kmh"] for e in entries] == sorted(ACC_SPEEDS)
        assert [e["file"] for e in entries] == [f"crossing_0110p00kmh.{fmt}", f"crossing_0150p00kmh.{fmt}"]
        for e in entries:
            c = mem[e["entry_speed_kmh"]]
            assert e["speed_kmh"] == c.speed_kmh and e["acceleration_m_s2"] == c.extra["acceleration_m_s2"]
            back = read_crossing(folder / e["file"])
            assert back.speed_profile is not None
            for name in ("times_s", "position_m", "speed_m_s"):
                np.testing.assert_array_equal(getattr(back.speed_profile, name), getattr(c.speed_profile, name))
            assert back.entry_time_s == c.entry_time_s and back.speed_kmh == c.speed_kmh
            assert back.extra["entry_speed_kmh"] == e["entry_speed_kmh"]
            if fmt == "npz":
                np.testing.assert_array_equal(back.data, c.data)
            else:
                assert np.abs(back.data - c.data).max() <= 1e-9 * np.abs(c.data).max()


def test_lock_step_batch_in_record_length_order():
    # Per-speed accelerations that make the record lengths out of speed order (the
    # accelerating 110 km/h run is shorter than the braking 120 km/h one): one lock-step
    # batch must integrate them longest first and give each run what it gives alone
    # (1e-12 of each channel's peak: the batch's matrix products round differently from a
    # single run's; measured ≤ 1.1e-13).
    st = dataclasses.replace(FIXTURE.settings(), irregularity=None, acceleration_m_s2=(4.0, -4.0, 0.0))
    speeds = [110.0, 120.0, 130.0]
    together = simulate(SHORT, THREE_BOGIES, speeds, st, n_batches=1)
    lengths = [c.duration_s for c in together]
    assert lengths[0] < lengths[1]                       # the order is not the speeds'
    for s, a, c in zip(speeds, st.acceleration_m_s2, together):
        alone = simulate(SHORT, THREE_BOGIES, [s], dataclasses.replace(st, acceleration_m_s2=a))[0]
        assert c.n_samples == alone.n_samples
        peak = np.abs(alone.data).max(axis=0)
        assert np.all(np.abs(c.data - alone.data).max(axis=0) <= 1e-12 * peak), s
    assert together[2].speed_profile is None             # the 0 m/s² run stays a constant-speed crossing


# ===========================================================================
# 5. Refusals
# ===========================================================================
@pytest.mark.parametrize("speeds, accel, words", [
    ([30.0], -1.0, "would stop before its last axle leaves the bridge"),
    ([50.3], -2.0, "within the lead_out_s"),
    ([10.0], 1.0, "would have been at rest"),
    ([100.0, 120.0], (1.0, 2.0, 3.0), "3 values but 2 speed(s)"),
])
def test_a_run_that_would_stop_is_refused(speeds, accel, words):
    st = dataclasses.replace(FIXTURE.settings(), acceleration_m_s2=accel)
    with pytest.raises(ParameterError) as info:
        simulate(SHORT, THREE_BOGIES, speeds, st)
    message = str(info.value)
    assert words in message and "\n" not in message


@pytest.mark.parametrize("value", [float("nan"), float("inf"), True, "fast", [1.0, float("nan")], [], [[1.0]]])
def test_acceleration_must_be_finite(value):
    with pytest.raises(ParameterError, match="acceleration_m_s2="):
        SimulationSettings(acceleration_m_s2=value)


def test_integrator_refuses_a_run_that_stops_within_its_steps():
    train = sim.moving_forces([0.0], [1e5])
    model = CoupledModel(STEEL, train, 1e-3)
    outputs = OutputMap(STEEL, train, SimulationSettings(channels=("bridge",)))
    with pytest.raises(ValueError, match="would stop before its last step"):
        integrate_batch(model, [10.0], np.array([5.0]), np.array([6000]), TrackInput.flat(1), outputs,
                        accelerations_m_s2=[-2.0])        # at rest after 5 s = 5000 steps


# ===========================================================================
# 6. The command line
# ===========================================================================
def test_cli_simulates_braking_runs(tmp_path, capsys):
    from ishm.cli import main

    out = tmp_path / "runs"
    code = main(["simulate", "--bridge", "fictitious-11", "--train", "quarter-car", "--speeds", "80,100",
                 "--acceleration=-1.0,0.5", "--fs", "200", "--channels", "masses", "--irregularity", "none",
                 "--noise", "0", "--format", "npz", "--workers", "1", "--out", str(out), "-q"])
    assert code == 0
    for name, a in (("crossing_0080p00kmh.npz", -1.0), ("crossing_0100p00kmh.npz", 0.5)):
        c = read_crossing(out / name)
        assert c.extra["acceleration_m_s2"] == a and c.speed_profile is not None
        assert float(c.speed_profile.speed_at_m_s(c.entry_time_s)) * 3.6 == pytest.approx(
            c.extra["entry_speed_kmh"], rel=1e-12)
    capsys.readouterr()
    code = main(["simulate", "--speeds", "80,100,120", "--acceleration=-1,0.5", "--out", str(tmp_path / "x"), "-q"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--acceleration has 2 values" in err
    assert not (tmp_path / "x").exists()


# ===========================================================================
# 7. The coupled train against the stiff reference integration
# ===========================================================================
REF_TRAIN_CHANNELS = ("b1_front", "b2_rear", "c1_front", "bridge_mid", "bridge_q1", "w1")


@pytest.mark.slow
@pytest.mark.parametrize("bridge_name, speed, accel, irregular", [
    ("steel-33", 140.0, -3.0, False),
    ("fictitious-11", 120.0, 2.0, True),
])
def test_accelerating_train_agrees_with_radau(bridge_name, speed, accel, irregular):
    # The three-bogie train of test_sim_reference.py braking or accelerating, the fast
    # Newmark solver against sim.reference's full-matrix integration by Radau (rtol 1e-7),
    # which assembles the same equations independently, with the speed and acceleration in
    # every term.  The bar of test_sim_reference.py: peaks within 1 % and rms differences
    # below 1 % of each channel's peak (measured ≤ 1.7e-3 and ≤ 9e-4).  The last wheelset is
    # left out: its recorded acceleration is wrong at constant speed too (see the BUG test in
    # test_sim_solver.py).  Braking vs constant speed differs by 6-43 % rms here.
    from sim.reference import reference_crossing
    from sim.simulate import _plan

    bridge = sim.bridge_preset(bridge_name)
    irr = Irregularity("german-low", (1.0, 80.0), seed=5) if irregular else None
    st = SimulationSettings(fs_hz=1000.0, channels=REF_TRAIN_CHANNELS, lead_in_m=15.0, lead_out_s=0.5,
                            irregularity=irr, anti_alias=False, acceleration_m_s2=accel)
    fast = simulate(bridge, THREE_BOGIES, [speed], st)[0]
    _, _, track, _ = _plan(bridge, THREE_BOGIES, st, np.array([speed]))
    _, ref, names = reference_crossing(bridge, THREE_BOGIES, speed, st, track=track, lead_in_m=15.0, rtol=1e-7,
                                       acceleration_m_s2=accel)
    assert list(names) == list(fast.channel_names) and ref.shape == fast.data.shape
    peak_ref = np.abs(ref).max(axis=0)
    assert np.all(np.abs(np.abs(fast.data).max(axis=0) / peak_ref - 1) < 0.01)
    rms = np.sqrt(np.mean((fast.data - ref) ** 2, axis=0))
    assert np.all(rms < 0.01 * peak_ref), dict(zip(names, rms / peak_ref))
