"""ishm.trains: a train file's axle geometry, read without the simulator, equals the simulator's."""

import numpy as np
import pytest

import sim
from ishm.trains import train_geometry


@pytest.mark.parametrize("name", sim.TRAIN_PRESETS)
@pytest.mark.parametrize("direction", ["forward", "reverse"])
def test_analysis_geometry_equals_simulator_geometry(name, direction):
    # ishm reads a train file's axle geometry without the simulator; both must agree exactly
    t = sim.train_preset(name)
    t = t.reverse() if direction == "reverse" else t
    a, b = train_geometry(name, direction=direction), t.geometry()
    assert np.allclose(a.axle_distances_m, b.axle_distances_m, atol=1e-12)
    assert a.axle_bogies == b.axle_bogies and a.bogie_spacing_m == b.bogie_spacing_m
