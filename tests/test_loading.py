"""The unloaded estimate: the wheelsets' added modal mass against closed forms."""

import numpy as np
import pytest

from ishm.errors import ParameterError
from ishm.loading import added_mass_ratio, unloaded_frequency


def test_evenly_spaced_axles_add_their_mass_per_length():
    # A long train of axles every a metres: on average L/a axles on the span, ⟨Σ sin²⟩ = L/(2a), so the
    # added modal mass over μL/2 is m/(μ·a) (a tenth of a per cent from the ends of the averaging window)
    a, L, m, mu = 1.0, 20.0, 1500.0, 9000.0
    d = np.arange(0.0, 4000.0, a)
    r = added_mass_ratio(d, [0.0, d[-1]], L, m, mu, n_positions=20000)
    assert r == pytest.approx(m / (mu * a), rel=0.01)
    assert unloaded_frequency(4.0, r) == pytest.approx(4.0 * np.sqrt(1.0 + m / (mu * a)), rel=0.001)


def test_one_axle_adds_half_its_mass_on_average():
    # a single axle crossing the span: the mean of sin²(πx/L) over the crossing is 1/2
    L, m, mu = 10.0, 2000.0, 8000.0
    r = added_mass_ratio([0.0], [0.0], L, m, mu, n_positions=100001)
    assert r == pytest.approx(0.5 * m / (mu * L / 2.0), rel=1e-3)


@pytest.mark.parametrize("kw", [{"span_m": -1.0}, {"unsprung_mass_kg": 0.0}, {"bridge_mass_kg_m": float("nan")}])
def test_bad_masses_are_refused(kw):
    args = {"span_m": 10.0, "unsprung_mass_kg": 1500.0, "bridge_mass_kg_m": 8000.0, **kw}
    with pytest.raises(ParameterError, match="must be positive"):
        added_mass_ratio([0.0, 2.5], [0.0], args["span_m"], args["unsprung_mass_kg"], args["bridge_mass_kg_m"])


def test_identify_wants_both_masses_or_neither():
    from ishm.identify import identify

    with pytest.raises(ParameterError, match="give both or neither"):
        identify([], unsprung_mass_kg=1500.0)
    with pytest.raises(ParameterError, match="must be a positive mass"):
        identify([], unsprung_mass_kg=-1.0, bridge_mass_kg_m=8000.0)
