"""The masses of the unloaded estimate for campaigns of one train and of several (mixed fleets)."""

from __future__ import annotations

import numpy as np
import pytest

from ishm import Channel, Crossing
from ishm.errors import ParameterError
from ishm.identification.masses import (FROM_CROSSINGS, TRAIN_MODEL, UNSPRUNG, WEIGH, passage, resolve_masses,
                                        train_name)
from ishm.loading import (added_mass_ratio, apparent_mass, bogie_transmissibility, modal_mass_from_response,
                          running_model, vehicle_model)

SPAN_M = 11.0


def _crossing(preset: str, speed_kmh: float, bogies=(1, 2), reverse: bool = False) -> Crossing:
    """A crossing of ``preset``'s own geometry and description, with front and rear sensors on ``bogies``."""
    model = vehicle_model(preset)
    geometry = (model.reverse() if reverse else model).geometry()
    channels = tuple(Channel(f"b{b}_{side}", "bogie", b, side, offset, "acceleration", "m/s2")
                     for b in bogies for side, offset in (("front", 1.0), ("rear", -1.0)))
    data = np.zeros((200, len(channels)))
    return Crossing(data=data, fs_hz=100.0, channels=channels, speed_kmh=speed_kmh, entry_time_s=0.5,
                    span_m=SPAN_M, train=geometry)


def _mixed():
    return ([_crossing("articulated-004", v) for v in (100.0, 130.0)]
            + [_crossing("shinkansen-8", v, bogies=(1, 3)) for v in (115.0, 145.0, 175.0)])


def _masses(crossings, **kw):
    args = dict(unsprung_mass_kg=None, bridge_mass_kg_m=None, train_model=FROM_CROSSINGS, mass_uncertainty=0.0)
    args.update(kw)
    return resolve_masses(crossings, None, **args)


def test_a_mixed_campaign_carries_each_runs_own_train_and_says_which():
    crossings = _mixed()
    m = _masses(crossings)
    assert m.kind == WEIGH
    assert [t.name for t in m.train] == ["articulated-004"] * 2 + ["shinkansen-8"] * 3
    assert m.mass_model == "train models articulated-004 (2 runs), shinkansen-8 (3 runs) from the crossings"
    # one train: one model, reported as before
    one = _masses(crossings[2:])
    assert one.train.name == "shinkansen-8" and one.mass_model == "train model shinkansen-8 from the crossings"
    assert [train_name(c) for c in (_crossing("articulated-004", 100.0, reverse=True),)] == ["articulated-004"]


def test_the_mixed_mean_added_mass_ratio_is_the_mean_of_each_runs_own():
    # each run's ratio from its own train's apparent mass (analytic: loading.added_mass_ratio with the run's
    # own model, the way round it ran, over its own instrumented bogies); the campaign's is their mean
    crossings = _mixed() + [_crossing("articulated-004", 160.0, reverse=True)]
    mu, f = 7253.0, 11.3
    m = _masses(crossings, bridge_mass_kg_m=mu)
    assert m.kind == TRAIN_MODEL
    ratios, spreads = passage(crossings, m.axle_mass, mu, f)
    expected = []
    for c in crossings:
        running = running_model(vehicle_model(c.train.model), c.train)
        firsts = [float(c.train.axle_distances_m[c.train.axles_of_bogie(b)[0]])
                  for b in sorted({ch.index for ch in c.channels})]
        expected.append(added_mass_ratio(c.train.axle_distances_m, firsts, SPAN_M,
                                         np.real(apparent_mass(running, f)), mu))
    assert np.allclose(ratios, expected, rtol=1e-12, atol=0)
    assert abs(np.mean(ratios) / np.mean(expected) - 1) < 1e-12
    # the two trains differ: the mean is neither train's own
    arts, shins = np.mean(expected[:2]), np.mean(expected[2:5])
    assert abs(arts / shins - 1) > 0.1 and len(spreads) == len(crossings)


def test_one_train_model_given_for_crossings_of_different_trains_is_an_error_unless_given_per_name():
    crossings = _mixed()
    with pytest.raises(ParameterError, match=r"describe different trains \(articulated-004, shinkansen-8\)"):
        _masses(crossings, train_model="shinkansen-8")
    per_name = _masses(crossings, train_model={"articulated-004": "articulated-004", "shinkansen-8": "shinkansen-8"})
    assert [t.name for t in per_name.train] == ["articulated-004"] * 2 + ["shinkansen-8"] * 3
    assert per_name.mass_model == "train models articulated-004 (2 runs), shinkansen-8 (3 runs)"
    with pytest.raises(ParameterError, match="have none for its train"):
        _masses(crossings, train_model={"articulated-004": "articulated-004"})
    # the same mass for every axle stays valid for a mixed campaign
    wheelsets = _masses(crossings, unsprung_mass_kg=1800.0, bridge_mass_kg_m=7253.0)
    assert wheelsets.kind == UNSPRUNG and wheelsets.axle_mass == 1800.0 and wheelsets.mass_model == "wheelsets"


def test_the_bridge_weighed_with_each_runs_own_train_comes_back():
    # a level made from a known modal mass M with the runs' mean of P·|T_train| and of the added modal mass
    # m_a, each from the run's own train, gives M back (P the mean axle load, T the frames' transmissibility)
    crossings = _mixed()
    trains = [vehicle_model(c.train.model) for c in crossings]
    f, modal = 11.3, 40_000.0
    own, added = [], []
    for c, t in zip(crossings, trains):
        running = running_model(t, c.train)
        mat = t.matrices()
        own.append(float(mat.load_n.sum()) / mat.n_wheelsets * abs(bogie_transmissibility(running, c.channels, f)))
        firsts = [float(c.train.axle_distances_m[c.train.axles_of_bogie(b)[0]])
                  for b in {ch.index for ch in c.channels}]
        added.append(modal * added_mass_ratio(c.train.axle_distances_m, firsts, SPAN_M,
                                              np.real(apparent_mass(running, f)), 2.0 * modal / SPAN_M))
    level = np.mean(own) / (modal + np.mean(added))
    m, jack = modal_mass_from_response(np.full(1 + len(crossings), level), crossings, trains, f)
    assert abs(m / modal - 1) < 1e-12 and jack < 1e-12
    # the Shinkansen's alone would weigh another bridge
    m_one, _ = modal_mass_from_response(np.full(4, level), crossings[2:], trains[2], f)
    assert abs(m_one / modal - 1) > 0.2
    with pytest.raises(ParameterError, match="one per crossing"):
        modal_mass_from_response(np.full(3, level), crossings, trains[:2], f)


@pytest.mark.slow
def test_a_mixed_campaign_answers_the_unloaded_n1(tmp_path):
    # three runs of the articulated train and three of the Shinkansen on the same 11 m bridge and track:
    # each run's own train weighs the bridge and carries its moving masses; the unloaded n1 comes back
    # within twice its stated uncertainty (under 2.5 % of n1) of the simulated bridge's (measured: +2.1 %
    # at 1.7 % uncertainty)
    import sim
    from sim.simulate import SimulationSettings, simulate

    from ishm.identification import identify

    bridge = sim.bridge_preset("fictitious-11")
    true_n1 = bridge.frequency_hz
    settings = SimulationSettings(fs_hz=500.0, channels=("bogies",), seed=7)
    runs = (simulate(bridge, sim.train_preset("articulated-004"), [100.0, 130.0, 160.0], settings)
            + simulate(bridge, sim.train_preset("shinkansen-8"), [115.0, 145.0, 175.0], settings))
    r = identify(runs)
    assert r.refers_to == "unloaded" or r.unloaded_hz is not None
    assert r.unloaded_estimate.uncertainty_hz < 0.025 * true_n1
    assert abs(r.unloaded_hz - true_n1) < 2 * r.unloaded_estimate.uncertainty_hz
    assert "articulated-004 (3 runs)" in r.unloaded_mass_model and "shinkansen-8 (3 runs)" in r.unloaded_mass_model


@pytest.mark.slow
def test_the_loaded_fit_gives_each_train_its_own_transmissibility():
    # the same six runs as above: with one T for both trains the loaded fit answered 10.03 ± 0.08 Hz on
    # another seed (each train alone near 11.3 Hz); with one T per train the loaded answer lies within
    # twice its uncertainty plus the spread of the loaded frequency over the trains' added masses
    # (3 % mass ratio: about 1.5 % below n1) of n1/sqrt(1 + r), and its fit counts both trains' parameters
    import sim
    from sim.simulate import Irregularity, SimulationSettings, simulate

    from ishm.identification import identify

    bridge = sim.bridge_preset("fictitious-11")
    settings = SimulationSettings(fs_hz=500.0, channels=("bogies",), noise_rms_m_s2=0.0049, seed=11,
                                  irregularity=Irregularity("german-low", (1.0, 80.0), wheel_roughness=0.1, seed=11))
    runs = (simulate(bridge, sim.train_preset("articulated-004").with_scatter(0.03, seed=11), [110.0, 140.0, 170.0],
                     settings)
            + simulate(bridge, sim.train_preset("shinkansen-8").with_scatter(0.03, seed=11), [125.0, 155.0, 185.0],
                       settings))
    r = identify(runs)
    loaded = r.loaded
    assert loaded["frequency_hz"] is not None
    reference = bridge.frequency_hz / np.sqrt(1.03)
    assert abs(loaded["frequency_hz"] - reference) < 2 * loaded["uncertainty_hz"] + 0.015 * reference
