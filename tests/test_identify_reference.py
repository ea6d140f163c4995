"""End to end on the three reference bridges with smooth rails: identify n1 within 2 %.

Eight crossings (80-200 km/h) of the articulated train, bogie channels with
sensor noise, no track irregularity.  The default method's loaded answer must be
within 2 % of the unloaded n1 and not above it by more than 0.2 %: the train's
mass on the span lowers the frequency the bogies see.  Given the wheelset mass
and the bridge's mass per length, the answer is the unloaded estimate, within 1 %.
"""

import numpy as np
import pytest

import sim
from ishm.identification import UNLOADED, identify
from sim.simulate import SimulationSettings, simulate

SPEEDS_KMH = [80.0, 100.0, 115.0, 130.0, 145.0, 160.0, 180.0, 200.0]


@pytest.mark.slow
@pytest.mark.parametrize("bridge", ["steel-33", "fictitious-11", "fictitious-5"])
def test_reference_bridge_smooth_rails(bridge):
    b = sim.bridge_preset(bridge)
    train = sim.train_preset("articulated-004")
    st = SimulationSettings(fs_hz=400.0, channels=("bogies",), noise_rms_m_s2=0.0049, seed=3)
    runs = simulate(b, train, SPEEDS_KMH, st, workers=2)
    wheelset_kg = float(np.mean([w.mass_kg for w in train.wheelsets]))
    r = identify(runs, unsprung_mass_kg=wheelset_kg, bridge_mass_kg_m=b.mass_per_length_kg_m)
    loaded = r.loaded
    assert loaded["frequency_hz"] is not None, loaded["reason"]
    n1 = b.frequency_hz
    assert abs(loaded["frequency_hz"] - n1) / n1 < 0.02
    assert loaded["frequency_hz"] < 1.002 * n1              # loaded: not above the unloaded frequency
    assert 0 < loaded["uncertainty_hz"] < 0.02 * n1
    assert r.method == "cross-run-model" and r.n_evidence == len(SPEEDS_KMH)
    # with the masses, the answer is the unloaded estimate of the moving-mass fit: within 1 % (measured
    # +0.05 %, +0.16 %, +0.20 %; loaded -1.3 %, -1.0 %, -0.6 %), its 2-sigma interval covering n1
    assert r.refers_to == UNLOADED and r.frequency_hz == r.unloaded_hz, r.reason
    assert r.unloaded_method == "moving-mass fit"
    assert abs(r.unloaded_hz - n1) / n1 < 0.01
    assert abs(r.unloaded_hz - n1) <= 2 * r.unloaded_uncertainty_hz
    assert abs(r.unloaded_hz - n1) < abs(loaded["frequency_hz"] - n1)


@pytest.mark.slow
def test_runs_near_a_resonance_speed_do_not_decide_alone():
    # The demo's campaign (steel-33, bogie scatter, irregularity, roughness, noise) cut to its 12 runs
    # at 100-155 km/h: they include the second resonance speed (~141 km/h), whose runs carry 10-40x the
    # residual power of the others.  Fitted by plain least squares those runs decided alone and the
    # answer was 5.00 ± 0.12 Hz, where the bogies bounce (5.1-5.4 Hz), instead of the loaded bridge
    # frequency (4.47 Hz with all 21 runs; 4.52 Hz unloaded).  Every run now counts equally, which
    # puts the estimate on the bridge.  The plain least squares, fitted alongside from its own start,
    # still finds 5.0 Hz; at the equal-weight fit's place and damping it explains the residuals
    # better at 4.46 Hz, so it is no evidence against it and the answer stands (before that check,
    # the 5.0 Hz entered the uncertainty and the campaign was refused).  Either way: no confident
    # answer off the bridge.
    from ishm.demo import DEMO_SPEEDS_KMH
    from sim.simulate import Irregularity

    b = sim.bridge_preset("steel-33")
    train = sim.train_preset("articulated-004").with_scatter(0.03, seed=1)
    st = SimulationSettings(fs_hz=500.0, channels=("bogies", "bridge"), noise_rms_m_s2=0.0049, direction="reverse",
                            seed=1, irregularity=Irregularity("german-low", (1.0, 80.0), wheel_roughness=0.1, seed=1))
    runs = simulate(b, train, DEMO_SPEEDS_KMH, st, workers=2)          # the demo's noise draws need all 21
    r = identify([c for c in runs if c.speed_kmh <= 155.0], train_model=None)     # the loaded fit's own answer
    n1 = b.frequency_hz
    assert abs(r.candidate_hz - n1) / n1 < 0.02                      # the equal-weight estimate: the bridge
    if r.frequency_hz is None:
        assert "weighted by residual power" in r.reason             # refused because the strong runs disagree
    else:
        assert abs(r.frequency_hz - n1) / n1 < 0.02 and r.uncertainty_hz < 0.025 * r.frequency_hz
