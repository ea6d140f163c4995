"""The unloaded estimate: the wheelsets' added modal mass against closed forms."""

import numpy as np
import pytest

from ishm.errors import ParameterError
from ishm.loading import added_mass_ratio, loaded_frequency_spread, unloaded_frequency


def test_evenly_spaced_axles_add_their_mass_per_length():
    # A long train of axles every a metres: on average L/a axles on the span, ⟨Σ sin²⟩ = L/(2a), so the
    # added modal mass over μL/2 is m/(μ·a) (the ends of the averaging window,
    # where the train enters and leaves, take half a per cent off)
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


def test_one_axle_spreads_the_loaded_frequency_by_the_closed_form():
    # one axle of added-mass ratio a·sin²(πs/L) as it crosses: sqrt(1 + a·sin²) ≈ 1 + a/2·sin², and
    # sin² = (1 − cos 2θ)/2 has standard deviation 1/(2√2) over the span: spread ≈ a/(4√2)
    L, m, mu = 20.0, 1000.0, 10000.0
    a = m / (mu * L / 2.0)
    spread = loaded_frequency_spread([0.0], [0.0], L, m, mu, n_positions=20001)
    assert spread == pytest.approx(a / (4.0 * np.sqrt(2.0)), rel=0.01)
    # evenly spaced axles, one per metre: the added mass hardly changes, nor the frequency
    axles = np.arange(0.0, 400.0, 1.0)
    assert loaded_frequency_spread(axles, [100.0], L, m, mu) < 0.05 * a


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


def test_each_crossing_adds_its_own_trains_mass():
    # runs of two different trains: the ratio is each run's own, averaged (not the first run's for all)
    import sim
    from ishm.identify import Identification, _with_unloaded
    from sim.simulate import SimulationSettings, simulate

    bridge = sim.bridge_preset("fictitious-11")
    st = SimulationSettings(fs_hz=100.0, channels=("bogies",), lead_out_s=0.2)
    runs = [simulate(bridge, sim.train_preset(t), [150.0], st)[0] for t in ("articulated-004", "shinkansen-8")]
    answer = Identification(10.0, 0.1, None, "cross-run-model", (5.0, 20.0), (), 2, 2)
    one = [_with_unloaded(answer, [c], 1800.0, 9000.0, 0.025).added_mass_ratio for c in runs]
    both = _with_unloaded(answer, runs, 1800.0, 9000.0, 0.025)
    assert one[0] != pytest.approx(one[1], rel=0.05)                  # the trains differ
    assert both.added_mass_ratio == pytest.approx(np.mean(one), rel=1e-12)
    assert both.unloaded_hz == pytest.approx(10.0 * np.sqrt(1.0 + np.mean(one)), rel=1e-12)
    refused = _with_unloaded(Identification(None, None, "no", "cross-run-model", (5.0, 20.0), (), 0, 0), runs,
                             1800.0, 9000.0, 0.025)
    assert refused.unloaded_hz is None and refused.unloaded_reason


def test_moving_mass_answer_carries_both_models_and_the_spread():
    # the unloaded answer of the moving-mass fit: its uncertainty joins half the difference from the
    # loaded answer corrected by the mean added mass (when the loaded fit answered) and the loaded
    # frequency's spread; when that exceeds the limit the unloaded estimate is refused with the numbers
    import dataclasses

    import sim
    from ishm.identify import MOVING_MASS, Identification, _with_unloaded
    from sim.simulate import SimulationSettings, simulate

    bridge = sim.bridge_preset("fictitious-11")
    st = SimulationSettings(fs_hz=100.0, channels=("bogies",), lead_out_s=0.2)
    runs = simulate(bridge, sim.train_preset("articulated-004"), [150.0], st)
    loaded = Identification(10.0, 0.05, None, "cross-run-model", (5.0, 20.0), (), 1, 1, candidate_hz=10.0)
    plain = _with_unloaded(loaded, runs, 1800.0, 9000.0, 0.025)              # the correction alone
    r, spread = plain.added_mass_ratio, plain.loaded_frequency_spread
    fit = dataclasses.replace(loaded, unloaded_method=MOVING_MASS, unloaded_hz=10.2, unloaded_uncertainty_hz=0.03,
                              unloaded_reason=None)
    out = _with_unloaded(fit, runs, 1800.0, 9000.0, 0.025)
    expected = np.sqrt(0.03 ** 2 + ((10.2 - 10.0 * np.sqrt(1.0 + r)) / 2.0) ** 2 + (spread * 10.2) ** 2)
    assert out.unloaded_hz == 10.2 and out.unloaded_method == MOVING_MASS
    assert out.unloaded_uncertainty_hz == pytest.approx(expected, rel=1e-12)
    far = _with_unloaded(dataclasses.replace(fit, unloaded_hz=11.5), runs, 1800.0, 9000.0, 0.025)
    assert far.unloaded_hz is None and "11.50" in far.unloaded_reason and "corrected" in far.unloaded_reason
    refused = _with_unloaded(dataclasses.replace(fit, unloaded_hz=None, unloaded_reason="no distinct bridge"),
                             runs, 1800.0, 9000.0, 0.025)
    assert refused.unloaded_hz is None and refused.unloaded_reason.startswith("the moving-mass fit:")
    # a refused loaded fit is no second model: its candidate (here far off, as from another valley)
    # does not enter, the fit's own uncertainty and the spread do
    alone = _with_unloaded(dataclasses.replace(fit, frequency_hz=None, uncertainty_hz=None, reason="no distinct",
                                               candidate_hz=8.0), runs, 1800.0, 9000.0, 0.025)
    assert alone.unloaded_hz == 10.2
    assert alone.unloaded_uncertainty_hz == pytest.approx(np.hypot(0.03, spread * 10.2), rel=1e-12)
    vague = _with_unloaded(dataclasses.replace(fit, frequency_hz=None, uncertainty_hz=None, reason="no distinct",
                                               candidate_hz=8.0, unloaded_uncertainty_hz=0.3), runs, 1800.0, 9000.0,
                           0.025)
    assert vague.unloaded_hz is None and "the loaded fit refused, so no second model" in vague.unloaded_reason
