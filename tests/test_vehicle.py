"""The train's multibody model (ishm.vehicle) against closed forms, and the simulator built on it."""

import numpy as np
import pytest
from scipy.linalg import eigh

from ishm.errors import ParameterError
from ishm.trains import TRAIN_PRESETS
from ishm.vehicle import GRAVITY_M_S2, TrainModel


def _body_frequencies_hz(model):
    """Undamped natural frequencies of the bodies with every wheelset held still, Hz."""
    m = model.matrices()
    n = m.n_body_dofs
    return np.sqrt(eigh(m.stiffness[:n, :n], m.mass[:n, :n], eigvals_only=True)) / (2 * np.pi)


def test_a_quarter_car_bounces_at_the_root_of_its_stiffness_over_its_mass():
    # one sprung mass m = 10 t on k = 1.6 MN/m above a 1.5 t wheelset: with the wheelset held it is a
    # single degree of freedom, f = √(k/m)/2π = 2.013 Hz, and the static load is the whole weight
    m, k, c, mw = 10000.0, 1.6e6, 6.3e3, 1500.0
    model = TrainModel.from_description({"name": "quarter", "sprung_masses": [
        {"index": 1, "x_m": 0.0, "mass_kg": m, "stiffness_n_m": k, "damping_ns_m": c, "wheelset_mass_kg": mw}]})
    fn = np.sqrt(k / m) / (2 * np.pi)
    assert _body_frequencies_hz(model) == pytest.approx([fn], rel=1e-12)
    assert model.nominal_frequencies_hz() == pytest.approx({"m1": fn}, rel=1e-12)
    mats = model.matrices()
    # the spring joins body and wheelset: K = k·[[1, -1], [-1, 1]], C likewise with c
    assert np.allclose(mats.stiffness, k * np.array([[1.0, -1.0], [-1.0, 1.0]]), rtol=1e-15, atol=0)
    assert np.allclose(mats.damping, c * np.array([[1.0, -1.0], [-1.0, 1.0]]), rtol=1e-15, atol=0)
    assert mats.load_n.sum() == pytest.approx((m + mw) * GRAVITY_M_S2, rel=1e-15)


def test_a_bogie_frame_alone_bounces_and_pitches_on_its_primary_springs_decoupled():
    # a symmetric bogie frame (m_b = 3 t, J = 2.5 t·m², wheelbase 2a = 2.5 m) on two primary springs
    # k_p = 2 MN/m, no car body: with the wheelsets held, bounce and pitch decouple,
    # n_b = √(2k_p/m_b)/2π = 5.81 Hz (Reiterer et al. 2023, Eq. 9) and pitch √(2k_p·a²/J)/2π = 7.95 Hz
    mb, inertia, kp, a = 3000.0, 2500.0, 2.0e6, 1.25
    model = TrainModel.from_description({"name": "one-bogie", "bogies": [
        {"index": 1, "x_m": 2.0, "wheelbase_m": 2 * a, "mass_kg": mb, "pitch_inertia_kg_m2": inertia,
         "wheelset_mass_kg": 1500.0, "primary_stiffness_n_m": kp, "primary_damping_ns_m": 4.0e4}]})
    bounce = np.sqrt(2 * kp / mb) / (2 * np.pi)
    pitch = np.sqrt(2 * kp * a * a / inertia) / (2 * np.pi)
    assert np.sort(_body_frequencies_hz(model)) == pytest.approx(sorted([bounce, pitch]), rel=1e-12)
    assert model.nominal_frequencies_hz() == pytest.approx({"b1": bounce}, rel=1e-12)
    # the axles sit half a wheelbase either side of the frame's centre
    assert model.axle_x_m == pytest.approx([2.0 - a, 2.0 + a], abs=1e-15)
    assert model.geometry().axle_distances_m == pytest.approx([0.0, 2 * a], abs=1e-15)


@pytest.mark.parametrize("name", TRAIN_PRESETS)
def test_the_simulator_integrates_the_model_the_analysis_reads(name):
    # sim.Train is the analysis' model with the simulator's parts added: the same description gives the
    # same matrices, bit for bit, whichever way it is built
    import sim

    model = TrainModel.preset(name)
    for other in (sim.train_preset(name), TrainModel.of(model.spec), sim.train_from(model)):
        a, b = model.matrices(), other.matrices()
        for what in ("mass", "damping", "stiffness", "load_n"):
            assert np.array_equal(getattr(a, what), getattr(b, what)), what
    assert isinstance(sim.train_from(model), sim.Train)
    assert TrainModel.of(model) is model
    # the total weight of the static load is the train's mass (the presets apply no extra axle loads)
    assert model.matrices().load_n.sum() == pytest.approx(model.mass_kg * GRAVITY_M_S2, rel=1e-12)


def test_an_unknown_train_says_which_presets_there_are():
    with pytest.raises(ParameterError, match="unknown train preset 'no-such-train'; choose one of"):
        TrainModel.of("no-such-train")
    with pytest.raises(ParameterError, match="unknown key"):
        TrainModel.of({"name": "bad", "bogeys": []})
