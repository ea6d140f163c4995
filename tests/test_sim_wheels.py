"""Wheel inputs that real trains have: out-of-roundness, per-run roughness, band-limited levels."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sim
from ishm.errors import ParameterError
from sim.irregularity import generate_profile
from sim.wheels import band_rms, band_rms_ratio
from sim.settings import WheelOutOfRound
from sim.train import GRAVITY_M_S2
from sim.simulate import Irregularity, SimulationSettings, simulate

STEEL = sim.bridge_preset("steel-33")
D_M = 0.92


def _steady_amplitude(y, t, omega):
    """Least-squares amplitude of y at angular frequency omega, and the rms of what the sinusoid leaves."""
    basis = np.column_stack([np.cos(omega * t), np.sin(omega * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    residual = y - basis @ coef
    return float(np.hypot(coef[0], coef[1])), float(np.std(residual))


@pytest.mark.parametrize("order", [1, 2, 3])
def test_quarter_car_on_out_of_round_wheel_follows_base_transmissibility(order):
    # A sprung mass on a massless wheelset, on rigid approach track with no
    # track irregularity, rolled at 10 m/s over a pure out-of-roundness of
    # order n: the base input is A cos(n·2π x/(πD) + φ), frequency
    # f = n·v/(πD), and in steady state the mass's acceleration has the
    # amplitude ω²·A·T(ω), T = sqrt((k² + (cω)²)/((k − mω²)² + (cω)²)).
    # ζ = 0.3 so the transient (τ = 0.26 s) is gone 3 s after the 10 m
    # fade-in; the window ends 0.5 s before the bridge.  Tolerance 1e-3 on the
    # amplitude (Newmark period error at dt = 1 ms and the spline of the
    # profile, ≥ 19 samples per wavelength; measured ≤ 1.1e-5), and the
    # sinusoid at f must explain the response to 1e-3 of its amplitude
    # (measured ≤ 8e-5), so the response is at f and nowhere else.
    m, k = 10000.0, 1.6e6
    c = 2 * 0.3 * math.sqrt(k * m)
    a_m = 1.0e-4
    v = 10.0
    lead_in = 150.0
    oor = WheelOutOfRound(amplitudes_m=(a_m,), orders=(order,), diameter_m=D_M)
    irr = Irregularity(scale=0.0, fade_m=10.0, seed=4, out_of_round=oor)
    st = SimulationSettings(fs_hz=500.0, channels=("masses",), irregularity=irr, lead_in_m=lead_in, lead_out_s=0.0)
    cr = simulate(STEEL, sim.quarter_car(m, k, c, 0.0), [v * 3.6], st)[0]
    t = cr.times_s
    sel = (t > 4.0) & (t < lead_in / v - 0.5)
    omega = 2 * math.pi * order * v / (math.pi * D_M)
    amp, resid = _steady_amplitude(cr.samples("m1_centre")[sel], t[sel], omega)
    transmissibility = math.sqrt((k**2 + (c * omega) ** 2) / ((k - m * omega**2) ** 2 + (c * omega) ** 2))
    expected = omega**2 * a_m * transmissibility
    assert amp == pytest.approx(expected, rel=1e-3)
    assert resid < 1e-3 * amp


def test_band_rms_ratio_of_a_scaled_profile_is_the_scale():
    p = generate_profile("german-low", 800.0, 0.05, (1.0, 80.0), seed=2)
    for a in (0.05, 0.4, 3.0):
        assert band_rms_ratio(a * p.r_m, p.r_m, 0.05, (1.0, 10.0)) == pytest.approx(a, rel=1e-12)


def test_band_rms_of_sinusoids_keeps_the_band_only():
    # 200 m at 0.05 m: wavelengths 4 m and 50 m fall on FFT bins; only the 4 m
    # one is in the 1-10 m band; its rms is A/√2 (Parseval, to rounding).
    x = np.arange(4000) * 0.05
    r = 2e-3 * np.cos(2 * np.pi * x / 4.0 + 0.3) + 5e-3 * np.cos(2 * np.pi * x / 50.0) + 1e-3
    assert band_rms(r, 0.05, (1.0, 10.0)) == pytest.approx(2e-3 / math.sqrt(2), rel=1e-10)


def _wheel_parts(irr, speeds, n_wheels=4):
    """Each run's and wheel's input less the shared track, and the shared track (m), over 400 m."""
    _, rows = irr.run_profiles(-100.0, 300.0, n_wheels, speeds)
    _, shared = Irregularity(seed=irr.seed).run_profiles(-100.0, 300.0, 1, speeds[:1])
    return None, rows - shared[0, 0], shared[0, 0]


def test_wheel_roughness_is_the_same_in_every_run_unless_asked_per_run():
    speeds = np.array([100.0, 140.0, 180.0])
    fixed = Irregularity(seed=5, wheel_roughness=0.2)
    _, parts, shared = _wheel_parts(fixed, speeds)
    assert np.array_equal(parts[0], parts[1]) and np.array_equal(parts[0], parts[2])
    assert np.std(parts[0, 0]) > 0 and not np.array_equal(parts[0, 0], parts[0, 1])
    per_run = Irregularity(seed=5, wheel_roughness=0.2, wheel_roughness_per_run=True)
    _, parts_run, shared_run = _wheel_parts(per_run, speeds)
    assert np.array_equal(shared, shared_run)              # the track is the same either way
    for i in range(3):
        for j in range(i + 1, 3):
            # independent draws: their correlation is near 0 (|ρ| < 0.3 over 400 m of 1-80 m content)
            assert abs(np.corrcoef(parts_run[i, 0], parts_run[j, 0])[0, 1]) < 0.3
    # a run's draw depends on its speed only, not on the other runs
    _, alone, _ = _wheel_parts(per_run, speeds[1:2])
    assert np.array_equal(alone[0], parts_run[1])
    # the level in the 1-10 m band is about wheel_roughness (same PSD), within 25 % over 400 m
    ratios = [band_rms_ratio(parts_run[i, j], shared, 0.05) for i in range(3) for j in range(4)]
    assert np.mean(ratios) == pytest.approx(0.2, rel=0.25)


def test_out_of_round_wheel_keeps_its_shape_and_turns_per_run():
    # the same wheel in every run: each order's amplitude is the same, its phase differs
    amp = (6e-5, 3e-5, 1e-5)
    oor = WheelOutOfRound(amplitudes_m=amp, orders=(1, 2, 3), diameter_m=D_M)
    irr = Irregularity(scale=0.0, seed=8, out_of_round=oor)
    x, rows = irr.run_profiles(0.0, 100 * math.pi * D_M, 2, [90.0, 130.0])
    x = x - x[0]
    for order, a in zip((1, 2, 3), amp):
        basis = np.exp(-1j * order * 2 * x / D_M)
        coef = 2 * (rows @ basis) / x.size          # (runs, wheels) complex amplitude of this order
        # the grid holds 100 periods and a fraction: leakage from the other orders is
        # ~ 6e-5 / (2π·100) ≈ 1e-7 m, 1 % of the smallest amplitude (measured ≤ 0.4 %)
        assert np.allclose(np.abs(coef), a, rtol=1e-2)
        assert not np.allclose(coef[0], coef[1], rtol=1e-2)


def test_per_run_input_does_not_depend_on_batching():
    irr = Irregularity(seed=3, wheel_roughness=0.3, wheel_roughness_per_run=True,
                       out_of_round=WheelOutOfRound())
    st = SimulationSettings(fs_hz=200.0, channels=("masses",), irregularity=irr, lead_in_m=30.0, lead_out_s=0.0)
    train = sim.quarter_car(10000.0, 1.6e6, 6.3e3, 1500.0)
    one = simulate(STEEL, train, [80.0, 120.0], st, n_batches=1)
    two = simulate(STEEL, train, [80.0, 120.0], st, n_batches=2)
    # the same inputs: the crossings agree to rounding (batched products round differently, ~1e-14)
    for a, b in zip(one, two):
        assert np.abs(a.data - b.data).max() <= 1e-10 * np.abs(a.data).max()
    assert np.std(one[0].data) > 0


def test_out_of_round_options_are_checked():
    with pytest.raises(ParameterError, match="orders"):
        WheelOutOfRound(orders=(0,), amplitudes_m=(1e-5,))
    with pytest.raises(ParameterError, match="one per order"):
        WheelOutOfRound(orders=(1, 2), amplitudes_m=(1e-5,))
    with pytest.raises(ParameterError, match="dx_m"):
        Irregularity(out_of_round=WheelOutOfRound(orders=(20,), amplitudes_m=(1e-5,)))
    with pytest.raises(ParameterError, match="rows"):
        WheelOutOfRound(amplitudes_m=[[1e-5], [2e-5]], orders=(1,)).amplitudes_per_wheelset(3)


def _sprung_car_body(mass_kg, stiffness_n_m, damping_ns_m):
    """One car body (bounce only) on a massless wheelset: a quarter car whose body can carry a payload."""
    from sim.train import Body, Spring, Train, Wheelset

    body = Body("c1", "carbody", 1, 0.0, mass_kg, None, (("centre", 0.0),))
    ws = Wheelset("w1", 1, 0.0, 0.0, None, 0.0)
    spring = Spring("c1", 0.0, "w1", 0.0, stiffness_n_m, damping_ns_m, "secondary")
    return Train("sprung-car-body", (body,), (ws,), (spring,), length_m=0.0, description="one car body")


def _zero_crossing_frequency(y, fs_hz):
    """Mean frequency from upward zero crossings (linear interpolation), Hz."""
    s = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    tz = (s + y[s] / (y[s] - y[s + 1])) / fs_hz
    return (tz.size - 1) / (tz[-1] - tz[0])


def test_payload_loads_the_car_body_and_lowers_its_frequency():
    # A fixed payload Δm (equal bounds) on a sprung car body: on the approach the
    # contact force is (m + Δm)·g to rounding (1e-9), and after the bridge the
    # body rings at the loaded damped frequency sqrt(k/(m+Δm))·sqrt(1-ζ²)/2π
    # (tolerance 1e-4 as for the unloaded quarter car: Newmark period error
    # < 2e-5 at ω·dt = 0.011).
    m, k, c, dm = 10000.0, 1.6e6, 6.3e3, 2500.0
    train = _sprung_car_body(m, k, c)
    assert train.with_payload([dm]).rigid_track_frequencies_hz()[0] == pytest.approx(
        math.sqrt(k / (m + dm)) / (2 * math.pi), rel=1e-12)
    st = SimulationSettings(fs_hz=1000.0, channels=("carbodies", "forces"), lead_in_m=10.0, lead_out_s=6.0,
                            payload_kg=(dm, dm))
    cr = simulate(STEEL, train, [200.0], st)[0]
    pre = np.flatnonzero(cr.times_s < cr.entry_time_s)[1:]
    np.testing.assert_allclose(cr.samples("w1_force")[pre], (m + dm) * GRAVITY_M_S2, rtol=1e-9)
    body = [n for n in cr.channel_names if n.startswith("c1")][0]
    y = cr.samples(body)[cr.times_s > cr.axle_exit_times_s()[-1] + 0.02]
    zeta = c / (2 * math.sqrt(k * (m + dm)))
    fd = math.sqrt(k / (m + dm)) * math.sqrt(1 - zeta**2) / (2 * math.pi)
    assert _zero_crossing_frequency(y, cr.fs_hz) == pytest.approx(fd, rel=1e-4)


def test_payload_is_drawn_per_run_within_its_bounds():
    train = sim.train_preset("articulated-004")
    st = SimulationSettings(payload_kg=(0.0, 8000.0), seed=2)
    n_cars = sum(b.kind == "carbody" for b in train.bodies)
    loads = [st.run_payload_kg(train, s) for s in (100.0, 140.0, 100.0)]
    assert all(x.size == n_cars and np.all((x >= 0) & (x <= 8000.0)) for x in loads)
    assert np.array_equal(loads[0], loads[2]) and not np.allclose(loads[0], loads[1])
    loaded = train.with_payload(loads[1])
    assert loaded.mass_kg == pytest.approx(train.mass_kg + loads[1].sum(), rel=1e-12)


def test_payload_options_are_checked():
    with pytest.raises(ParameterError, match="MIN <= MAX"):
        SimulationSettings(payload_kg=(5000.0, 1000.0))
    with pytest.raises(ParameterError, match="no car body"):
        simulate(STEEL, sim.quarter_car(1e4, 1.6e6), [100.0], SimulationSettings(payload_kg=(0.0, 1.0)))
    with pytest.raises(ParameterError, match="one per car body"):
        _sprung_car_body(1e4, 1.6e6, 0.0).with_payload([1.0, 2.0])


def test_each_run_carries_its_own_payload_whatever_the_batching():
    # a real train with a payload per run and car body: on the approach the
    # contact forces carry (train + that run's payload)·g to rounding (1e-9), up
    # to 0.5 s before entry (the zero-phase anti-alias filter spreads the
    # entry's jolt backwards by a few samples)
    train = sim.train_preset("articulated-004")
    st = SimulationSettings(fs_hz=200.0, channels=("forces",), lead_in_m=60.0, lead_out_s=0.0,
                            payload_kg=(0.0, 8000.0), seed=1)
    speeds = [150.0, 250.0]
    one = simulate(STEEL, train, speeds, st, n_batches=1)
    two = simulate(STEEL, train, speeds, st, n_batches=2)
    for s_kmh, a, b in zip(speeds, one, two):
        assert np.array_equal(a.data, b.data)
        pre = np.flatnonzero(a.times_s < a.entry_time_s - 0.5)[1:]
        force = sum(a.samples(n)[pre] for n in a.channel_names if a.channel(n).quantity == "force")
        weight = (train.mass_kg + st.run_payload_kg(train, s_kmh).sum()) * GRAVITY_M_S2
        np.testing.assert_allclose(force, weight, rtol=1e-9)


def _cli(capsys, *argv):
    from ishm.cli import main

    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.err


def test_simulate_command_passes_wheel_options_to_the_record(capsys, tmp_path):
    from ishm.io import read_any

    code, err = _cli(capsys, "simulate", "--train", "quarter-car", "--speeds", "120", "--fs", "200",
                     "--channels", "masses", "--format", "npz", "--workers", "1", "--out", str(tmp_path),
                     "--wheel-out-of-round", "0.05", "--wheel-roughness", "0.1", "--wheel-roughness-per-run", "-q")
    assert code == 0, err
    c = read_any(next(tmp_path.glob("*.npz")))
    irr = c.extra["settings"]["irregularity"]
    assert irr["wheel_roughness_per_run"] is True
    assert np.allclose(irr["out_of_round"]["amplitudes_m"], [5e-5, 5e-5, 5e-5], rtol=1e-12)


@pytest.mark.parametrize("argv", [["--wheel-out-of-round", "0.05,-1"], ["--wheel-out-of-round", "a"],
                                  ["--payload", "5,1"]])
def test_simulate_command_refuses_bad_wheel_options(capsys, tmp_path, argv):
    out = tmp_path / "out"
    code, err = _cli(capsys, "simulate", "--speeds", "120", "--fs", "200", "--out", str(out), *argv)
    assert code == 2 and err.count("\n") == 1 and "must be" in err
    assert not out.exists()


@pytest.mark.parametrize("per_run", [False, True])
def test_wheel_roughness_level_can_be_set_as_a_band_rms_ratio(per_run):
    # with a level band, each wheel's roughness is scaled so that its 1-10 m
    # rms over the shared profile's is exactly wheel_roughness (to rounding),
    # here with a spectrum of its own
    irr = Irregularity(seed=6, wheel_roughness=0.07, wheel_roughness_per_run=per_run, wheel_roughness_psd="fra-6",
                       wheel_roughness_level_band_m=(1.0, 10.0))
    _, parts, shared = _wheel_parts(irr, np.array([100.0, 150.0]), n_wheels=3)
    for row in parts.reshape(-1, shared.size):
        assert band_rms_ratio(row, shared, 0.05, (1.0, 10.0)) == pytest.approx(0.07, rel=1e-9)
    with pytest.raises(ParameterError, match="no content"):
        Irregularity(scale=0.0, wheel_roughness=0.1, wheel_roughness_level_band_m=(1.0, 10.0),
                     out_of_round=WheelOutOfRound()).run_profiles(0.0, 50.0, 1, [100.0])
