"""Regenerate ``sim_constant_speed.npz``: records of the constant-speed simulator, kept to check it stays unchanged.

Run from the repository root with the code whose output is the reference::

    PYTHONPATH=. python tests/data/make_sim_constant_speed.py

The fixture was written by the simulator as it was before runs could accelerate
(commit 4343a6c); ``tests/test_sim_acceleration.py`` checks that today's
simulator, at zero acceleration, gives these records to 1e-12 of their peak
(all channels but the last wheelset's, whose record was fixed since).  Do not
regenerate it from a later commit to make that test pass: a difference means the
constant-speed records changed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import sim
from sim.simulate import Irregularity, SimulationSettings, simulate
from sim.train import train_from_dict

#: Two car bodies on three Jacobs bogies (as in test_sim_reference.py).
SHORT_TRAIN = {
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
}
BRIDGE = "fictitious-11"
SPEEDS_KMH = (150.0, 110.0)
CHANNELS = ("b1_front", "b3_rear", "c1_front", "w1", "w6", "w1_force", "bridge_mid", "bridge_mid_disp")


def settings() -> SimulationSettings:
    """fs 200 Hz at a step of at most 1 ms (5 steps per sample, anti-alias filter), rough track and wheels."""
    return SimulationSettings(fs_hz=200.0, max_step_s=1e-3, channels=CHANNELS, lead_in_m=25.0, lead_out_s=0.5,
                              irregularity=Irregularity("german-low", (1.0, 80.0), wheel_roughness=0.1, seed=7,
                                                        fade_m=10.0))


def records() -> dict:
    crossings = simulate(sim.bridge_preset(BRIDGE), train_from_dict(SHORT_TRAIN), list(SPEEDS_KMH), settings())
    out = {"channels": np.array([c.name for c in crossings[0].channels])}
    for c in crossings:
        out[f"v{c.speed_kmh:g}"] = c.data
    return out


if __name__ == "__main__":
    path = Path(__file__).with_name("sim_constant_speed.npz")
    np.savez_compressed(path, **records())
    print(f"wrote {path}")
