"""Identification of runs that brake or accelerate across the bridge, read with their speed profiles.

The simulator integrates a constant acceleration per run (``SimulationSettings.acceleration_m_s2``)
and writes the leading axle's speed profile into each crossing; ``identify`` reads every sample at
its own position.  The truth is the simulated bridge's n1.
"""

import numpy as np
import pytest

import sim
from ishm.crossing import SpeedProfile
from ishm.errors import ParameterError
from ishm.identification import UNLOADED, identify
from ishm.identification.validate import MAX_SPEED_VARIATION
from sim.simulate import SimulationSettings, simulate

SPEEDS_KMH = [90.0, 115.0, 135.0, 155.0, 175.0, 195.0]
#: braking and accelerating runs, m/s²: speed changes of 5-10 % over their records
ACCELERATIONS_M_S2 = (-0.15, 0.3, -0.35, 0.45, -0.5, 0.4)


def _campaign(accelerations_m_s2=0.0):
    bridge = sim.bridge_preset("fictitious-11")
    settings = SimulationSettings(fs_hz=400.0, channels=("bogies",), noise_rms_m_s2=0.0049, seed=3,
                                  acceleration_m_s2=accelerations_m_s2)
    train = sim.train_preset("articulated-004").with_scatter(0.03, seed=4)
    return bridge, simulate(bridge, train, SPEEDS_KMH, settings, workers=2)


@pytest.fixture(scope="module")
def braking():
    return _campaign(ACCELERATIONS_M_S2)


@pytest.mark.slow
def test_braking_and_accelerating_runs_give_the_unloaded_n1(braking):
    # measured: 11.54 ± 0.15 Hz against n1 11.51 Hz (+0.3 %); read at their mean speeds instead, a
    # campaign braking a little harder was refused (place and frequency traded off;
    # benchmarks/identify_braking.py measures both readings)
    bridge, runs = braking
    variation = [c.speed_variation() for c in runs]
    assert min(variation) > 0.05 and max(variation) <= MAX_SPEED_VARIATION, variation
    r = identify(runs)
    n1 = bridge.frequency_hz
    assert r.refers_to == UNLOADED, r.reason
    assert abs(r.frequency_hz / n1 - 1) < 0.015 and abs(r.frequency_hz - n1) <= 2 * r.uncertainty_hz


@pytest.mark.slow
def test_a_constant_speed_given_as_a_profile_gives_the_constant_speed_answer():
    # the profile path (each run's samples read at their positions, its mode driven on steps of
    # varying length) against the constant-speed path, on the same records: the same answer to
    # the rounding of the position grid's reads (1e-4 of n1)
    _, runs = _campaign()
    flat = []
    for c in runs:
        v = c.speed_kmh / 3.6
        t = np.linspace(c.times_s[0], c.times_s[-1], 40)
        flat.append(c.replace(speed_profile=SpeedProfile(t, v * (t - c.entry_time_s), np.full(t.size, v))))
    a, b = identify(runs), identify(flat)
    assert a.refers_to == b.refers_to == UNLOADED
    assert b.frequency_hz == pytest.approx(a.frequency_hz, rel=1e-4)
    assert b.uncertainty_hz == pytest.approx(a.uncertainty_hz, rel=2e-2)


@pytest.mark.slow
def test_a_run_whose_speed_changes_more_than_identify_takes_is_refused(braking):
    # one run given a profile that brakes by 1.5 times the limit over its record
    _, runs = braking
    c = runs[0]
    t = np.linspace(c.times_s[0], c.times_s[-1], 60)
    v0 = c.speed_kmh / 3.6
    a = -1.5 * MAX_SPEED_VARIATION * v0 / (t[-1] - t[0])
    entry = c.entry_time_s
    steep = SpeedProfile(t, v0 * (t - entry) + 0.5 * a * (t - entry) ** 2, v0 + a * (t - entry))
    wild = c.replace(speed_profile=steep, entry_time_s=None)
    assert wild.speed_variation() > MAX_SPEED_VARIATION
    with pytest.raises(ParameterError, match="the speed varies by"):
        identify([wild] + list(runs[1:]))
