"""The crossing data type (ishm.crossing): derived fields, and clean errors for bad data and metadata."""

import numpy as np
import pytest

from ishm import Channel, Crossing, CrossingFormatError, TrainGeometry
from ishm.errors import ParameterError


def test_derived_fields():
    c = Crossing(np.zeros((11, 1)), 10.0, [Channel("a")], t0_s=1.0, speed_kmh=36.0, entry_time_s=2.0,
                 span_m=5.0, train=TrainGeometry([0.0, 2.0], (1, 1)))
    assert c.delta_s == 0.1 and c.speed_m_s == 10.0 and c.duration_s == pytest.approx(1.0)
    assert np.allclose(c.times_s, 1.0 + 0.1 * np.arange(11))
    assert np.allclose(c.axle_entry_times_s(), [2.0, 2.2])      # entry + distance / speed
    assert np.allclose(c.axle_exit_times_s(), [2.5, 2.7])       # + span / speed


@pytest.mark.parametrize("data, message", [
    (np.array([[0.0], [np.nan]]), "non-finite"),
    (np.zeros((1, 1)), "at least 2"),
])
def test_bad_crossing_data(data, message):
    with pytest.raises(CrossingFormatError, match=message):
        Crossing(data, 10.0, [Channel("a")])


def test_bad_metadata():
    with pytest.raises(ParameterError, match="speed_kmh"):
        Crossing(np.zeros((3, 1)), 10.0, [Channel("a")], speed_kmh=-5)
    with pytest.raises(ParameterError, match="span_m"):
        Crossing(np.zeros((3, 1)), 10.0, [Channel("a")], span_m=-1)
    with pytest.raises(ParameterError, match="body"):
        Channel("a", body="roof")
    # a sensor's place on its body must be a distance: the bridge fit reads the bogies' geometry from it
    for bad in (float("nan"), float("inf"), "1.0", True):
        with pytest.raises(ParameterError, match="offset_m"):
            Channel("a", body="bogie", index=1, offset_m=bad)
    assert Channel("a", body="bogie", index=1, offset_m=np.float64(0.95)).offset_m == 0.95
