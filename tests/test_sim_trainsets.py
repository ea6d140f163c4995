"""A trainset of its own in every run: scattered masses and suspension, and its own wheels."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sim
from ishm.errors import ParameterError
from sim.settings import WheelOutOfRound
from sim.simulate import Irregularity, SimulationSettings, simulate
from sim.train import GRAVITY_M_S2

STEEL = sim.bridge_preset("steel-33")
D_M = 0.92


def _factors(nominal, runs):
    """Each run's body masses and spring stiffnesses over the nominal ones, all runs together."""
    out = []
    for run in runs:
        out += [b.mass_kg / a.mass_kg for a, b in zip(nominal.bodies, run.bodies)]
        out += [b.stiffness_n_m / a.stiffness_n_m for a, b in zip(nominal.springs, run.springs)]
    return np.array(out)


def test_each_run_draws_its_own_trainset_with_the_stated_spread():
    # factors 1 + rel·N(0, 1): over N draws the mean is 1 within 4 standard
    # errors (4·rel/√N) and the sample std is rel within 4·rel/√(2N)
    train = sim.train_preset("articulated-004")
    rel = 0.05
    st = SimulationSettings(trainset_scatter_per_run=rel, seed=7)
    speeds = 80.0 + 0.25 * np.arange(200)
    f = _factors(train, [st.run_train(train, s) for s in speeds])
    n = f.size
    assert abs(f.mean() - 1.0) < 4 * rel / math.sqrt(n)
    assert abs(f.std(ddof=1) - rel) < 4 * rel / math.sqrt(2 * n)
    a, b, again = (st.run_train(train, s) for s in (120.0, 150.0, 120.0))
    assert a.mass_kg != b.mass_kg and a.mass_kg == again.mass_kg
    assert a.spec == train.spec and a.name == train.name
    assert SimulationSettings().run_train(train, 120.0) is train


def test_a_runs_contact_force_on_the_approach_is_its_own_trainsets_weight():
    # one sprung mass on a massless wheelset: on the flat approach the contact
    # force is m_run·g (to rounding, 1e-9) with m_run that run's scattered
    # mass, different in every run (by far more than the tolerance)
    train = sim.quarter_car(1.0e4, 1.6e6, 6.3e3)
    st = SimulationSettings(fs_hz=200.0, channels=("forces",), lead_in_m=30.0, lead_out_s=0.0,
                            trainset_scatter_per_run=0.05, seed=3)
    speeds = [100.0, 140.0, 180.0]
    masses = [st.run_train(train, s).mass_kg for s in speeds]
    assert min(abs(m / train.mass_kg - 1) for m in masses) > 1e-4
    assert len(set(masses)) == len(speeds)
    for c, m in zip(simulate(STEEL, train, speeds, st), masses):
        pre = np.flatnonzero(c.times_s < c.entry_time_s - 0.1)[1:]
        np.testing.assert_allclose(c.samples("w1_force")[pre], m * GRAVITY_M_S2, rtol=1e-9)
        assert c.extra["train"]["mass_kg"] == pytest.approx(m, rel=1e-12)
        assert any("own trainset" in h for h in c.history)
        assert c.train.model == train.spec


def test_each_run_carries_its_own_trainset_whatever_the_batching():
    # a real train: the axles' forces on the approach sum to the run's own
    # trainset (and payload) weight, to rounding (1e-9), up to 0.5 s before
    # entry (the anti-alias filter spreads the entry's jolt back a few
    # samples); the records are the same however the speeds are batched
    train = sim.train_preset("articulated-004")
    st = SimulationSettings(fs_hz=200.0, channels=("forces",), lead_in_m=60.0, lead_out_s=0.0,
                            trainset_scatter_per_run=0.04, payload_kg=(0.0, 5000.0), seed=1)
    speeds = [150.0, 250.0]
    one = simulate(STEEL, train, speeds, st, n_batches=1)
    two = simulate(STEEL, train, speeds, st, n_batches=2)
    for s_kmh, a, b in zip(speeds, one, two):
        assert np.array_equal(a.data, b.data)
        pre = np.flatnonzero(a.times_s < a.entry_time_s - 0.5)[1:]
        force = sum(a.samples(n)[pre] for n in a.channel_names if a.channel(n).quantity == "force")
        run = st.run_train(train, s_kmh)
        assert abs(run.mass_kg - train.mass_kg - st.run_payload_kg(train, s_kmh).sum()) > 1.0   # scattered
        np.testing.assert_allclose(force, run.mass_kg * GRAVITY_M_S2, rtol=1e-9)
    assert one[0].extra["train"]["mass_kg"] != one[1].extra["train"]["mass_kg"]


def _order_fit(x_m, r_m, orders):
    """Amplitude and phase of each order's cos(n·2x/D + phi) in r_m, by least squares."""
    cols = []
    for n in orders:
        cols += [np.cos(n * 2 * x_m / D_M), np.sin(n * 2 * x_m / D_M)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), r_m, rcond=None)
    c, s = coef[0::2], coef[1::2]
    return np.hypot(c, s), np.arctan2(-s, c)


def _wheel_shapes(rel, n_runs=200, n_wheels=2):
    """Fitted amplitudes [m] and the angle-free phase psi_2 - 2·psi_1 [rad] of every run's wheels."""
    amp = (5.0e-5, 2.0e-5, 1.0e-5)
    irr = Irregularity(scale=0.0, seed=5, out_of_round=WheelOutOfRound(amplitudes_m=amp, diameter_m=D_M))
    speeds = 80.0 + 0.5 * np.arange(n_runs)
    x, rows = irr.run_profiles(-10.0, 20.0, n_wheels, speeds, trainset_scatter=rel)
    fits = [_order_fit(x, r, (1, 2, 3)) for r in rows.reshape(-1, x.size)]
    a = np.array([f[0] for f in fits]) / np.array(amp)
    shape = np.array([f[1][1] - 2 * f[1][0] for f in fits])
    return a, shape


def test_without_a_trainset_per_run_every_run_has_the_same_wheels():
    # the shape (amplitudes, and the phase of order 2 against twice order 1's,
    # which the run's angle does not move) is the same in every run, to rounding
    a, shape = _wheel_shapes(0.0, n_runs=20)
    np.testing.assert_allclose(a, 1.0, rtol=1e-9)
    per_wheel = shape.reshape(20, 2)
    assert np.allclose(np.exp(1j * per_wheel), np.exp(1j * per_wheel[0]), atol=1e-9)


def test_a_trainset_per_run_brings_its_own_wheel_shapes():
    # amplitudes |1 + rel·N(0, 1)| times the nominal ones: over N = 400 wheels
    # per order, mean 1 within 4·rel/√N and std rel within 4·rel/√(2N); the
    # angle-free phase is uniform, so its mean resultant length is about
    # 1/√N = 0.05 (under 0.25 with a wide margin), against 1 with the same wheels
    rel = 0.1
    a, shape = _wheel_shapes(rel)
    n = a.shape[0]
    assert np.all(np.abs(a.mean(axis=0) - 1.0) < 4 * rel / math.sqrt(n))
    assert np.all(np.abs(a.std(axis=0, ddof=1) - rel) < 4 * rel / math.sqrt(2 * n))
    assert abs(np.mean(np.exp(1j * shape))) < 0.25


@pytest.mark.parametrize("value", [-0.01, 0.25, float("nan"), True])
def test_trainset_scatter_is_checked(value):
    with pytest.raises(ParameterError, match="trainset_scatter_per_run"):
        SimulationSettings(trainset_scatter_per_run=value)


def test_the_record_names_a_trainset_per_run_only_when_used():
    assert "trainset_scatter_per_run" not in SimulationSettings().to_dict()
    assert SimulationSettings(trainset_scatter_per_run=0.03).to_dict()["trainset_scatter_per_run"] == 0.03


def _cli(capsys, *argv):
    from ishm.cli import main

    code = main(list(argv))
    return code, capsys.readouterr().err


def test_simulate_command_gives_every_run_its_own_trainset(capsys, tmp_path):
    from ishm.io import read_any

    code, err = _cli(capsys, "simulate", "--train", "quarter-car", "--speeds", "120,140", "--fs", "200",
                     "--channels", "masses", "--format", "npz", "--workers", "1", "--out", str(tmp_path),
                     "--trainset-scatter-per-run", "0.05", "--seed", "4", "-q")
    assert code == 0, err
    runs = sorted((read_any(p) for p in tmp_path.glob("*.npz")), key=lambda c: c.speed_kmh)
    st = SimulationSettings(trainset_scatter_per_run=0.05, seed=4)
    train = sim.train_preset("quarter-car")
    for c in runs:
        assert c.extra["settings"]["trainset_scatter_per_run"] == 0.05
        assert c.extra["train"]["mass_kg"] == pytest.approx(st.run_train(train, c.speed_kmh).mass_kg, rel=1e-12)
    assert runs[0].extra["train"]["mass_kg"] != runs[1].extra["train"]["mass_kg"]


def test_simulate_command_refuses_a_bad_trainset_scatter(capsys, tmp_path):
    out = tmp_path / "out"
    code, err = _cli(capsys, "simulate", "--speeds", "120", "--fs", "200", "--out", str(out),
                     "--trainset-scatter-per-run", "0.5")
    assert code == 2 and err.count("\n") == 1 and "must be" in err
    assert not out.exists()


def test_runs_integrated_one_by_one_are_batched_by_their_steps_alone():
    # four runs of equal length in two batches: integrated alone, each run pays
    # the lock-step cost itself, so the batches split 2 + 2; in lock-step the
    # first batch's fixed cost (8 per step against 1 per run and step) fills
    # its share (6 of 12) with one run
    from sim.planning import speed_batches

    speeds = np.array([100.0, 120.0, 140.0, 160.0])
    same_length = lambda s: np.ones_like(np.asarray(s, dtype=float))   # noqa: E731
    alone = speed_batches(speeds, 2, same_length, lock_step=False)
    together = speed_batches(speeds, 2, same_length)
    assert [g.size for g in alone] == [2, 2] and [g.size for g in together] == [1, 3]
