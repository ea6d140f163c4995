"""The fast Newmark solver against an independent stiff integration (solve_ivp, Radau)."""

import numpy as np
import pytest

import sim
from sim.reference import reference_crossing
from sim.simulate import Irregularity, SimulationSettings, _plan, simulate
from sim.train import train_from_dict

# Two car bodies on three Jacobs bogies: the articulated preset's first cars, short enough
# for a stiff solver in a test.
SHORT_TRAIN = train_from_dict({
    "name": "three-bogies", "bogie_spacing_m": 17.5, "length_m": 46.0,
    "defaults": {
        "bogie": {"wheelbase_m": 2.7, "mass_kg": 2600.0, "pitch_inertia_kg_m2": 2000.0,
                  "wheelset_mass_kg": 1800.0, "primary_stiffness_n_m": 1.15e6,
                  "primary_damping_ns_m": 1.5e4, "sensor_offset_m": 1.05},
        "carbody": {"mass_kg": 24000.0, "pitch_inertia_kg_m2": 6.0e5, "secondary_stiffness_n_m": 3.3e5,
                    "secondary_damping_ns_m": 3.0e4, "sensor_inset_m": 1.04},
    },
    "bogies": [{"index": 1, "x_m": 5.55}, {"index": 2, "x_m": 23.05}, {"index": 3, "x_m": 40.55}],
    "carbodies": [{"index": 1, "bogies": [1, 2]}, {"index": 2, "bogies": [2, 3]}],
})
CHANNELS = ("b1_front", "b2_rear", "c1_front", "bridge_mid", "bridge_q1")


@pytest.mark.slow
@pytest.mark.parametrize("bridge_name, speed, irregular", [
    ("steel-33", 140.0, False),
    ("fictitious-11", 200.0, True),
])
def test_newmark_agrees_with_radau(bridge_name, speed, irregular):
    bridge = sim.bridge_preset(bridge_name)
    irr = Irregularity("german-low", (1.0, 80.0), seed=5) if irregular else None
    st = SimulationSettings(fs_hz=1000.0, channels=CHANNELS, lead_in_m=15.0, lead_out_s=0.5,
                            irregularity=irr, anti_alias=False)
    fast = simulate(bridge, SHORT_TRAIN, [speed], st)[0]
    # the reference must run on the very rails the sweep ran on; only sim.simulate's private _plan says which
    # track realisation (its extent) a sweep draws, and no public function returns it
    _, _, track, _ = _plan(bridge, SHORT_TRAIN, st, np.array([speed]))
    _, ref, names = reference_crossing(bridge, SHORT_TRAIN, speed, st, track=track, lead_in_m=15.0,
                                       rtol=1e-7)
    assert list(names) == list(fast.channel_names)
    peak_fast = np.abs(fast.data).max(axis=0)
    peak_ref = np.abs(ref).max(axis=0)
    # the bar: peak bridge and bogie accelerations within 1 %
    assert np.all(np.abs(peak_fast / peak_ref - 1) < 0.01), dict(zip(names, peak_fast / peak_ref - 1))
    # and the whole histories: rms difference below 1 % of each channel's peak
    rms = np.sqrt(np.mean((fast.data - ref) ** 2, axis=0))
    assert np.all(rms < 0.01 * peak_ref), dict(zip(names, rms / peak_ref))
