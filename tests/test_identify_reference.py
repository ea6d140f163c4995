"""End to end on the three reference bridges with smooth rails: identify n1 within 2 %.

Eight crossings (80-200 km/h) of the articulated train, bogie channels with
sensor noise, no track irregularity.  The default method must answer, within
2 % of the unloaded n1 and not above it by more than 0.2 %: the train's mass
on the span lowers the frequency the bogies see.
"""

import pytest

import sim
from ishm.identify import identify
from sim.simulate import SimulationSettings, simulate

SPEEDS_KMH = [80.0, 100.0, 115.0, 130.0, 145.0, 160.0, 180.0, 200.0]


@pytest.mark.parametrize("bridge", ["steel-33", "fictitious-11", "fictitious-5"])
def test_reference_bridge_smooth_rails(bridge):
    b = sim.bridge_preset(bridge)
    st = SimulationSettings(fs_hz=400.0, channels=("bogies",), noise_rms_m_s2=0.0049, seed=3)
    runs = simulate(b, sim.train_preset("articulated-004"), SPEEDS_KMH, st, workers=2)
    r = identify(runs)
    assert r.frequency_hz is not None, r.reason
    n1 = b.frequency_hz
    assert abs(r.frequency_hz - n1) / n1 < 0.02
    assert r.frequency_hz < 1.002 * n1                      # loaded: not above the unloaded frequency
    assert 0 < r.uncertainty_hz < 0.02 * n1
    assert r.method == "cross-run-model" and r.n_evidence == len(SPEEDS_KMH)
