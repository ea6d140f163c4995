"""ishm.messages: numbers in messages are shown plainly, never as numpy reprs."""

import numpy as np
import pytest

import sim
from ishm.errors import IshmError
from ishm.messages import plain
from ishm.spectral import amplitude_spectrum
from ishm.speeds import resonance_speeds


def test_plain_shows_numpy_values_as_numbers():
    assert plain(np.float64(-100.0)) == "-100.0" == plain(-100.0)
    assert plain(np.int64(3)) == "3" and plain(np.bool_(True)) == "True" and plain(np.str_("b2")) == "'b2'"
    assert plain((np.float64(1.0), 80.0)) == "(1.0, 80.0)" and plain((np.int64(2),)) == "(2,)"
    assert plain(np.array([0.5, 2.0])) == "[0.5, 2.0]" and plain(np.array(7.5)) == "7.5"
    assert plain(np.arange(100.0)) == "[0.0, 1.0, …, 99.0] (100 values)"


@pytest.mark.parametrize("call, says", [
    (lambda: sim.Bridge(np.float64(-3.0), 1e9, 7000.0, 0.02, 3), "span_m=-3.0 must be > 0"),
    (lambda: sim.Bridge(30.0, 1e9, 7000.0, np.float64(1.5), 3), "damping_ratio=1.5 must be in [0, 1)"),
    (lambda: resonance_speeds(np.float64(-4.5), 17.5), "=-4.5 must be"),
    (lambda: amplitude_spectrum(np.ones(8), np.float64(-1.0)), "fs_hz=-1.0 must be"),
])
def test_messages_show_numpy_numbers_plainly(call, says):
    with pytest.raises(IshmError) as caught:
        call()
    assert says in str(caught.value) and "np." not in str(caught.value)
