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
    from ishm.identification import identify

    with pytest.raises(ParameterError, match="needs the bridge's mass per length"):
        identify([], unsprung_mass_kg=1500.0)
    with pytest.raises(ParameterError, match="must be a positive mass"):
        identify([], unsprung_mass_kg=-1.0, bridge_mass_kg_m=8000.0)


def _added_mass(loaded, crossings, unsprung_kg, bridge_kg_m, max_rel_uncertainty, fitted=None,
                mass_uncertainty=0.0):
    """The unloaded estimate of the wheelsets' added mass after ``loaded`` (and a moving-mass fit ``fitted``)."""
    from ishm.identification.result import UnloadedEvidence
    from ishm.identification.unloaded import MovingMassFit, added_mass_estimate

    fitted = fitted or MovingMassFit()
    evidence = UnloadedEvidence(method=fitted.method, mass_model="wheelsets", mass_uncertainty=mass_uncertainty,
                                bridge_mass_kg_m=bridge_kg_m, bridge_mass_from="given")
    return added_mass_estimate(loaded, fitted, crossings, unsprung_kg, evidence, max_rel_uncertainty)


def _loaded(f_hz, unc_hz, reason=None, candidate_hz=None):
    """A loaded estimate of cross-run-model (Hz)."""
    from ishm.identification.result import Candidate, LoadedEvidence, loaded_estimate

    return loaded_estimate(LoadedEvidence("cross-run-model", (5.0, 20.0)), frequency_hz=f_hz, uncertainty_hz=unc_hz,
                           reason=reason, candidate=None if candidate_hz is None else Candidate(candidate_hz, None))


@pytest.mark.slow
def test_each_crossing_adds_its_own_trains_mass():
    # runs of two different trains: the ratio is each run's own, averaged (not the first run's for all)
    import sim
    from sim.simulate import SimulationSettings, simulate

    bridge = sim.bridge_preset("fictitious-11")
    st = SimulationSettings(fs_hz=100.0, channels=("bogies",), lead_out_s=0.2)
    runs = [simulate(bridge, sim.train_preset(t), [150.0], st)[0] for t in ("articulated-004", "shinkansen-8")]
    answer = _loaded(10.0, 0.1)
    one = [_added_mass(answer, [c], 1800.0, 9000.0, 0.025).evidence.added_mass_ratio for c in runs]
    both = _added_mass(answer, runs, 1800.0, 9000.0, 0.025)
    assert one[0] != pytest.approx(one[1], rel=0.05)                  # the trains differ
    assert both.evidence.added_mass_ratio == pytest.approx(np.mean(one), rel=1e-12)
    assert both.frequency_hz == pytest.approx(10.0 * np.sqrt(1.0 + np.mean(one)), rel=1e-12)
    refused = _added_mass(_loaded(None, None, "no"), runs, 1800.0, 9000.0, 0.025)
    assert refused.frequency_hz is None and refused.reason


@pytest.mark.slow
def test_moving_mass_answer_carries_both_models_and_the_spread():
    # the unloaded answer of the moving-mass fit: its uncertainty joins half the difference from the
    # loaded answer corrected by the mean added mass (when the loaded fit answered) and the loaded
    # frequency's spread; when the evidence (the fit's own and half that difference) exceeds the limit
    # the unloaded estimate is refused with the numbers
    import dataclasses

    import sim
    from ishm.identification import MOVING_MASS
    from ishm.identification.unloaded import MovingMassFit
    from sim.simulate import SimulationSettings, simulate

    bridge = sim.bridge_preset("fictitious-11")
    st = SimulationSettings(fs_hz=100.0, channels=("bogies",), lead_out_s=0.2)
    runs = simulate(bridge, sim.train_preset("articulated-004"), [150.0], st)
    loaded = _loaded(10.0, 0.05, candidate_hz=10.0)
    plain = _added_mass(loaded, runs, 1800.0, 9000.0, 0.025)                 # the correction alone
    r, spread = plain.evidence.added_mass_ratio, plain.evidence.loaded_frequency_spread
    fit = MovingMassFit(MOVING_MASS, 10.2, 0.03, None)
    out = _added_mass(loaded, runs, 1800.0, 9000.0, 0.025, fit)
    expected = np.sqrt(0.03 ** 2 + ((10.2 - 10.0 * np.sqrt(1.0 + r)) / 2.0) ** 2 + (spread * 10.2) ** 2)
    assert out.frequency_hz == 10.2 and out.evidence.method == MOVING_MASS
    assert out.uncertainty_hz == pytest.approx(expected, rel=1e-12)
    far = _added_mass(loaded, runs, 1800.0, 9000.0, 0.025, dataclasses.replace(fit, frequency_hz=11.5))
    assert far.frequency_hz is None and "11.50" in far.reason and "corrected" in far.reason
    refused = _added_mass(loaded, runs, 1800.0, 9000.0, 0.025,
                          dataclasses.replace(fit, frequency_hz=None, reason="no distinct bridge"))
    assert refused.frequency_hz is None and refused.reason.startswith("the moving-mass fit:")
    # a refused loaded fit is no second model: its candidate (here far off, as from another valley)
    # does not enter, the fit's own uncertainty and the spread do
    refused_loaded = _loaded(None, None, "no distinct", candidate_hz=8.0)
    alone = _added_mass(refused_loaded, runs, 1800.0, 9000.0, 0.025, fit)
    assert alone.frequency_hz == 10.2
    assert alone.uncertainty_hz == pytest.approx(np.hypot(0.03, spread * 10.2), rel=1e-12)
    vague = _added_mass(refused_loaded, runs, 1800.0, 9000.0, 0.025, dataclasses.replace(fit, uncertainty_hz=0.3))
    assert vague.frequency_hz is None and "the loaded fit refused, so there is no second model" in vague.reason
    # the correction's own doubts (here the masses', stated large) widen the answer past the threshold
    # without refusing it: only the evidence is held against it
    doubtful = _added_mass(loaded, runs, 1800.0, 9000.0, 0.025, fit, mass_uncertainty=3.0)
    masses_rel = 0.5 * r / (1.0 + r) * 3.0
    assert doubtful.frequency_hz == 10.2 and doubtful.uncertainty_hz > 0.025 * 10.2
    assert doubtful.uncertainty_hz == pytest.approx(np.hypot(expected, masses_rel * 10.2), rel=1e-12)


def test_where_the_loaded_fit_refused_the_masses_must_explain_more_than_the_fit_without_them(monkeypatch):
    # the F test of the moving-mass fit against the same fit without the masses (place searched over the
    # whole grid, its own weight-only first stage), all the fit's parameters in the numerator (n + 2:
    # T's knots, the loads' gain, f and zeta), at DISTINCT_LEVEL; p here from scipy's F distribution
    import types

    from scipy.stats import f as f_distribution

    import ishm.bridgefit as bridgefit
    from ishm.bridgefit import BridgeFitOptions
    from ishm.identification import DISTINCT_LEVEL
    from ishm.identification.unloaded import masses_decide as _masses_decide

    bf_u = types.SimpleNamespace(frequency_hz=3.40, unexplained=0.50, n_parameters=6, dof=330.0)
    calls = []
    for without, decides in ((0.51, False), (0.70, True)):
        def fit(*args, without=without, **kw):
            calls.append((args, kw))
            return types.SimpleNamespace(unexplained=without, frequency_hz=5.0)
        monkeypatch.setattr(bridgefit, "fit_bridge", fit)
        p = float(f_distribution.sf(((without - 0.50) / 8) / (0.50 / (330.0 - 8)), 8, 330.0 - 8))
        assert (p <= DISTINCT_LEVEL) == decides
        reason = _masses_decide(bf_u, "cc", "crossings", 30.0, (2.0, 8.0))
        if decides:
            assert reason is None
        else:
            assert "3.40 Hz" in reason and "50.0 %" in reason and "51.0 %" in reason and f"p = {p:.2f}" in reason
    # the fit without the masses: same residuals, span and band, the whole place grid, searched as the
    # moving-mass fit was (with the place's scan, which also restarts the search), nothing else
    assert all(args == ("cc", "crossings", 30.0, (2.0, 8.0), BridgeFitOptions(scan_all_shifts=True)) and kw == {}
               for args, kw in calls)

    def fails(*a, **k):
        raise ParameterError("no track")
    monkeypatch.setattr(bridgefit, "fit_bridge", fails)
    assert "without the masses" in _masses_decide(bf_u, None, None, 30.0, (2.0, 8.0))


# ------------------------------------------------------------------ the train's apparent mass
def _undamped(train):
    import dataclasses

    return dataclasses.replace(train, springs=tuple(dataclasses.replace(s, damping_ns_m=0.0) for s in train.springs),
                               _cache={})


def test_a_sprung_mass_adds_the_closed_form_apparent_mass():
    # a body m on a spring k and damper c over a wheelset m_w: A = m_w + m·(k + iωc)/(k − ω²m + iωc)
    import sim
    from ishm.loading import apparent_mass

    m, k, c, m_w = 1000.0, 4.0e5, 2.0e3, 300.0
    train = sim.quarter_car(m, k, c, wheelset_mass_kg=m_w)
    for f in (0.5, 3.0, np.sqrt(k / m) / (2 * np.pi), 10.0):
        w = 2 * np.pi * f
        expected = m_w + m * (k + 1j * w * c) / (k - w * w * m + 1j * w * c)
        assert apparent_mass(train, f)[0, 0] == pytest.approx(expected, rel=1e-10)


def test_the_apparent_mass_tends_to_the_trains_mass_and_to_the_wheelsets():
    # far below every suspension frequency the whole train moves with its wheelsets; far above, only the
    # wheelsets do (the bodies' share falls as 1/ω²)
    import sim
    from ishm.loading import apparent_mass

    train = sim.train_preset("shinkansen-8")
    low = apparent_mass(train, 0.005)
    assert low.sum().real == pytest.approx(train.mass_kg, rel=1e-3)
    high = apparent_mass(train, 2000.0).real
    assert np.allclose(high, np.diag([w.mass_kg for w in train.wheelsets]), rtol=0, atol=5.0)


def _parked(train, bridge_hz, damping_ratio=0.0, span_m=25.0, mu_kg_m=12000.0, lead_m=30.0):
    """A train parked with its leading axle ``lead_m`` past the start of one bridge mode (the wheelsets
    riding the deck): the mode shape at the axles, the bridge's modal mass and the coupled system's
    M, C, K over [q; body DOFs] (an assembly independent of the condensation in ishm.loading)."""
    L = span_m
    M_B = mu_kg_m * L / 2.0
    w_B = 2 * np.pi * bridge_hz
    x = lead_m - (train.axle_x_m - train.axle_x_m[0])                 # axle positions on the bridge, m
    phi = np.where((x >= 0) & (x <= L), np.sin(np.pi * x / L), 0.0)
    v = train.matrices()
    N, n = v.n_body_dofs, 1 + v.n_body_dofs
    T = np.zeros((v.mass.shape[0], n))                                 # [u; w] from [q; u]
    T[:N, 1:] = np.eye(N)
    T[N:, 0] = phi
    M, C, K = (T.T @ a @ T for a in (v.mass, v.damping, v.stiffness))
    M[0, 0] += M_B
    C[0, 0] += 2 * damping_ratio * M_B * w_B
    K[0, 0] += M_B * w_B ** 2
    return phi, M_B, M, C, K


def _roots(train, bridge_hz, phi, M_B):
    """The bridge's loaded frequency by the fixed point f = f_B/sqrt(1 + φᵀ·Re A(f)·φ/M_B), and by the
    wheelsets' mass alone."""
    from ishm.loading import apparent_mass

    f = bridge_hz
    for _ in range(60):
        f = bridge_hz / np.sqrt(1.0 + np.real(phi @ apparent_mass(train, f) @ phi) / M_B)
    wheelsets = bridge_hz / np.sqrt(1.0 + sum(w.mass_kg * p * p for w, p in zip(train.wheelsets, phi)) / M_B)
    return f, wheelsets


@pytest.mark.parametrize("bridge_hz", [3.0, 5.5, 12.0])
def test_a_parked_trains_bridge_frequency_is_the_apparent_mass_root(bridge_hz):
    # an undamped Shinkansen parked on one mode of a 25 m bridge: every eigenfrequency of the coupled
    # system (a full eigen-analysis of bridge mode and bodies) is a root of K_B − ω²·(M_B + φᵀ·A(ω)·φ),
    # and the fixed point from the bridge's own frequency reaches the bridge-dominated one
    from scipy.linalg import eigh

    import sim
    from ishm.loading import apparent_mass

    train = _undamped(sim.train_preset("shinkansen-8"))
    phi, M_B, M, _, K = _parked(train, bridge_hz)
    w2, modes = eigh(K, M)
    # the bridge-dominated mode: the largest share of its kinetic energy in the bridge's own mass
    share = M_B * modes[0] ** 2 / np.einsum("ij,ik,kj->j", modes, M, modes)
    f_coupled = np.sqrt(w2[np.argmax(share)]) / (2 * np.pi)
    added = np.real(phi @ apparent_mass(train, f_coupled) @ phi)
    K_B = M_B * (2 * np.pi * bridge_hz) ** 2
    assert K_B - (2 * np.pi * f_coupled) ** 2 * (M_B + added) == pytest.approx(0.0, abs=1e-8 * K_B)
    f, wheelsets = _roots(train, bridge_hz, phi, M_B)
    assert f == pytest.approx(f_coupled, rel=1e-6)
    assert abs(wheelsets / f_coupled - 1.0) > 1e-3          # the wheelsets alone do not give it


@pytest.mark.parametrize("train_name", ["shinkansen-8", "articulated-004"])
@pytest.mark.parametrize("bridge_hz", [3.0, 6.3, 12.0])
def test_with_damping_the_real_apparent_mass_gives_the_coupled_frequency(train_name, bridge_hz):
    # the trains as they are (damped suspensions) parked on a 25 m bridge mode with 1.5 % damping: the
    # coupled system's bridge-dominated eigenvalue λ (state space, independent of the condensation) has
    # |λ|/2π within 0.05 % of the root with Re A(ω), while the wheelsets alone are 0.1-0.6 % off (the
    # Shinkansen's frames add mass, the articulated train's bodies take some away)
    import sim

    train = sim.train_preset(train_name)
    phi, M_B, M, C, K = _parked(train, bridge_hz, damping_ratio=0.015)
    n = M.shape[0]
    state = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam, vec = np.linalg.eig(state)
    up = lam.imag > 0
    bridge_share = np.abs(vec[0, up]) / np.linalg.norm(vec[:n, up], axis=0)
    f_coupled = abs(lam[up][np.argmax(bridge_share)]) / (2 * np.pi)
    f, wheelsets = _roots(train, bridge_hz, phi, M_B)
    assert f == pytest.approx(f_coupled, rel=5e-4)
    assert abs(wheelsets / f_coupled - 1.0) > 1e-3


def test_the_train_model_must_have_the_crossings_axles():
    import sim
    from ishm.loading import axle_apparent_mass

    train = sim.train_preset("shinkansen-8")
    geometry = train.geometry()
    fun = axle_apparent_mass("shinkansen-8", geometry)
    assert np.allclose(fun(4.0), apparent_mass_real(train, 4.0))
    backwards = axle_apparent_mass("shinkansen-8", train.reverse().geometry())
    assert np.allclose(backwards(4.0), apparent_mass_real(train.reverse(), 4.0))
    with pytest.raises(ParameterError, match="does not have the axle layout"):
        axle_apparent_mass("articulated-004", geometry)
    with pytest.raises(ParameterError, match="unknown train preset"):
        axle_apparent_mass("no-such-train", geometry)


def test_a_layout_the_same_both_ways_round_needs_its_bogie_labels():
    # a Shinkansen whose first car body is heavier: its axle distances read the same both ways round,
    # the masses do not; the bogie labels of the crossing's geometry tell the direction, and without
    # them the train model is refused rather than taken the wrong way round
    import dataclasses

    import sim
    from ishm.crossing import TrainGeometry
    from ishm.loading import axle_apparent_mass

    base = sim.train_preset("shinkansen-8")
    heavy = dataclasses.replace(base, bodies=tuple(dataclasses.replace(b, mass_kg=1.5 * b.mass_kg)
                                                   if b.kind == "carbody" and b.index == 1 else b
                                                   for b in base.bodies), _cache={})
    for way in (heavy, heavy.reverse()):
        fun = axle_apparent_mass(heavy, way.geometry())
        np.testing.assert_allclose(fun(3.0), apparent_mass_real(way, 3.0), rtol=1e-12)
    assert not np.allclose(apparent_mass_real(heavy, 3.0), apparent_mass_real(heavy.reverse(), 3.0))
    bare = TrainGeometry(axle_distances_m=heavy.geometry().axle_distances_m)
    with pytest.raises(ParameterError, match="either way round, but its masses are not"):
        axle_apparent_mass(heavy, bare)
    axle_apparent_mass(base, bare)                       # symmetric in layout and masses: either way is the same


def apparent_mass_real(train, f_hz):
    from ishm.loading import apparent_mass

    return np.real(apparent_mass(train, f_hz))


def test_identify_takes_the_train_model_or_the_unsprung_mass():
    from ishm.identification import identify

    with pytest.raises(ParameterError, match="not both"):
        identify([], unsprung_mass_kg=1500.0, train_model="shinkansen-8", bridge_mass_kg_m=9000.0)
    with pytest.raises(ParameterError, match="is for the unloaded estimate"):
        identify([], bridge_mass_kg_m=9000.0)
    with pytest.raises(ParameterError, match="the bridge is then weighed"):
        identify([], unsprung_mass_kg=1500.0)
    with pytest.raises(ParameterError, match="must be a positive mass"):
        identify([], train_model="shinkansen-8", bridge_mass_kg_m=-5.0)


@pytest.mark.slow
@pytest.mark.parametrize("n1_hz", [3.5, 7.0])
def test_the_train_models_moving_mass_fit_finds_the_unloaded_frequency(n1_hz):
    # A Shinkansen on smooth rails over a 25 m bridge, below (3.5 Hz) and above (7.0 Hz) its bogies'
    # 6.3 Hz bounce.  The moving-mass fit with the wheelsets alone misses the frames' share and comes
    # out low (measured -0.49 % and -0.36 %); with the train's apparent mass it is within 0.06 %.
    import sim
    from ishm.identification import WEIGHED, identify
    from ishm.loading import WEIGHING_MODEL_STD
    from sim.simulate import SimulationSettings, simulate

    mu = 12000.0
    bridge = sim.Bridge.from_frequency(25.0, n1_hz, mu, 0.015, n_modes=3)
    runs = simulate(bridge, sim.train_preset("shinkansen-8"), [95.0, 120.0, 135.0, 160.0, 180.0, 200.0],
                    SimulationSettings(fs_hz=250.0, channels=("bogies",)), workers=2)
    wheelsets = identify(runs, unsprung_mass_kg=2000.0, bridge_mass_kg_m=mu)
    model = identify(runs, train_model="shinkansen-8", bridge_mass_kg_m=mu)
    err_w, err_m = (r.unloaded_hz / n1_hz - 1.0 for r in (wheelsets, model))
    assert err_w < -0.003
    assert abs(err_m) < 0.0015
    assert model.unloaded_mass_model == "train model shinkansen-8" and wheelsets.unloaded_mass_model == "wheelsets"
    assert abs(model.unloaded_hz - n1_hz) <= 2 * model.unloaded_uncertainty_hz
    d = model.to_dict()["unloaded"]
    assert d["mass_model"] == "train model shinkansen-8" and "apparent mass" in d["assumes"]
    assert d["bridge_mass_kg_m"] == mu and d["bridge_mass_from"] == "given"
    # without the bridge's mass the level of its fitted response to the train's weight weighs it (measured
    # +6 % and +4 % here), and the unloaded estimate follows within 0.3 % (measured −0.14 %, +0.00 %),
    # its uncertainty counting the weighing's 25 %
    weighed = identify(runs, train_model="shinkansen-8")
    assert abs(weighed.bridge_mass_kg_m / mu - 1.0) < 0.15
    assert weighed.bridge_mass_from == WEIGHED and weighed.bridge_mass_rel_uncertainty >= WEIGHING_MODEL_STD
    assert abs(weighed.unloaded_hz / n1_hz - 1.0) < 0.003
    assert weighed.unloaded_uncertainty_hz > model.unloaded_uncertainty_hz
    assert abs(weighed.unloaded_hz - n1_hz) <= 2 * weighed.unloaded_uncertainty_hz
    assert weighed.mass_uncertainty == pytest.approx(weighed.bridge_mass_rel_uncertainty)
    assert "weighed from its response" in weighed.summary()


@pytest.mark.slow
def test_the_masses_uncertainty_joins_the_unloaded_uncertainty():
    # f_u ∝ sqrt(1 + r), r ∝ the masses' ratio: a relative uncertainty ε of it adds (f_u/2)·r/(1 + r)·ε
    import dataclasses

    import sim
    from ishm.identification import MOVING_MASS, identify
    from ishm.identification.answer import answer
    from ishm.identification.unloaded import MovingMassFit
    from sim.simulate import SimulationSettings, simulate

    bridge = sim.bridge_preset("fictitious-11")
    runs = simulate(bridge, sim.train_preset("articulated-004"), [150.0],
                    SimulationSettings(fs_hz=100.0, channels=("bogies",), lead_out_s=0.2))
    loaded = _loaded(10.0, 0.05, candidate_hz=10.0)
    exact = _added_mass(loaded, runs, 1800.0, 9000.0, 0.025)
    r, spread = exact.evidence.added_mass_ratio, exact.evidence.loaded_frequency_spread
    vague = _added_mass(loaded, runs, 1800.0, 9000.0, 0.025, mass_uncertainty=0.2)
    f = exact.frequency_hz
    assert vague.frequency_hz == f
    assert vague.uncertainty_hz == pytest.approx(
        np.sqrt(exact.uncertainty_hz ** 2 + (0.5 * f * r / (1 + r) * 0.2) ** 2), rel=1e-12)
    fit = MovingMassFit(MOVING_MASS, 10.2, 0.03, None)
    out = _added_mass(loaded, runs, 1800.0, 9000.0, 0.025, fit, mass_uncertainty=0.2)
    expected = np.sqrt(0.03 ** 2 + ((10.2 - 10.0 * np.sqrt(1.0 + r)) / 2.0) ** 2 + (spread * 10.2) ** 2
                       + (0.5 * 10.2 * r / (1 + r) * 0.2) ** 2)
    assert out.uncertainty_hz == pytest.approx(expected, rel=1e-12)
    assert "known to ±20 %" in answer(loaded, out).summary()
    for bad in (-0.1, 1.0, float("nan"), True):
        with pytest.raises(ParameterError, match="mass_uncertainty"):
            identify(runs, mass_uncertainty=bad, unsprung_mass_kg=1800.0, bridge_mass_kg_m=9000.0)
    with pytest.raises(ParameterError, match="give the masses too"):
        identify(runs, mass_uncertainty=0.1, train_model=None)


def test_a_bogie_frame_on_its_primary_springs_follows_the_rail_as_one_mass_on_a_spring():
    # One bogie frame (m = 3 t) on two wheelsets, each with k = 2 MN/m and c = 40 kN.s/m, no car body:
    # with both axles moved together the frame bounces without pitching, so every sensor, centred or
    # not, moves as (2k + 2iωc)/(2k − ω²m + 2iωc) of the rail
    from sim.train import train_from_dict

    from ishm.crossing import Channel
    from ishm.loading import bogie_transmissibility

    m, k, c = 3000.0, 2.0e6, 4.0e4
    train = train_from_dict({"name": "one-bogie", "bogies": [
        {"index": 1, "x_m": 2.0, "wheelbase_m": 2.5, "mass_kg": m, "pitch_inertia_kg_m2": 2500.0,
         "wheelset_mass_kg": 1500.0, "primary_stiffness_n_m": k, "primary_damping_ns_m": c,
         "sensor_offset_m": 1.0}]})
    front = Channel("b1_front", "bogie", 1, "front", 1.0, "acceleration", "m/s2")
    rear = Channel("b1_rear", "bogie", 1, "rear", -1.0, "acceleration", "m/s2")
    for f in (1.0, 4.11, 9.0, 20.0):                    # below, at and above its 4.11 Hz bounce
        w = 2 * np.pi * f
        expected = (2 * k + 2j * w * c) / (2 * k - w * w * m + 2j * w * c)
        for channels in ([front, rear], [front], [rear]):
            assert abs(bogie_transmissibility(train, channels, f) - expected) <= 1e-12 * abs(expected)
    with pytest.raises(ParameterError, match="does not have"):
        bogie_transmissibility(train, [Channel("b2", "bogie", 2, "front", 1.0, "acceleration", "m/s2")], 4.0)


@pytest.mark.slow
def test_the_modal_mass_comes_back_from_a_response_level_of_load_over_mass():
    # the fit's transmissibility at the estimate is the vehicle's own times P/(M + m_a) (unit forces on a
    # unit modal mass, fitted at the loaded frequency): a level made from a known M and the train's added
    # modal mass m_a gives M back, and equal leave-one-out levels no spread; a level for M + m_a 10 % more
    # with one run left out moves the jackknife accordingly
    import sim
    from sim.simulate import SimulationSettings, simulate
    from sim.train import GRAVITY_M_S2

    from ishm.loading import bogie_transmissibility, modal_mass_from_response, running_model

    train = sim.train_preset("shinkansen-8")
    runs = simulate(sim.bridge_preset("fictitious-11"), train, [150.0],
                    SimulationSettings(fs_hz=100.0, channels=("bogies",), lead_out_s=0.2))
    c = runs[0]
    chans = [ch for ch in c.channels if ch.body == "bogie"]
    f = 10.0
    running = running_model(train, c.train)
    own = bogie_transmissibility(running, chans, f)
    load = train.mass_kg * GRAVITY_M_S2 / len(train.wheelsets)        # no applied axle loads in the preset
    firsts = [float(c.train.axle_distances_m[c.train.axles_of_bogie(b)[0]]) for b in {ch.index for ch in chans}]
    modal = 60_000.0
    added = modal * added_mass_ratio(c.train.axle_distances_m, firsts, c.span_m, apparent_mass_real(running, f),
                                     2.0 * modal / c.span_m)
    assert 0.01 < added / modal < 0.2
    level = own * load / (modal + added) * np.exp(0.7j)             # the phase is not used
    m, jack = modal_mass_from_response(np.full(5, level), runs, train, f)
    assert abs(m / modal - 1.0) < 1e-12 and jack < 1e-12
    levels = np.full(5, level)
    levels[2] /= 1.1                                                   # M + m_a 10 % more with run 2 left out
    _, jack = modal_mass_from_response(levels, runs, train, f)
    left = np.log(np.where(np.arange(4) == 1, (1.1 * (modal + added) - added) / modal, 1.0))
    assert abs(jack - np.sqrt(3 / 4 * np.sum((left - left.mean()) ** 2))) < 1e-12
    with pytest.raises(ParameterError, match="cannot be weighed"):
        modal_mass_from_response(np.full(5, level * 1e6), runs, train, f)        # M + m_a below m_a
    # a moving-mass fit's level is of the unloaded mode, P/M: nothing to take off
    m, jack = modal_mass_from_response(np.full(5, own * load / modal), runs, train, f, loaded=False)
    assert abs(m / modal - 1.0) < 1e-12 and jack < 1e-12


@pytest.mark.slow
def test_nothing_is_weighed_with_another_method():
    # only cross-run-model weighs the bridge (from its fitted response); the other methods say so
    import sim
    from sim.simulate import SimulationSettings, simulate

    from ishm.identification import identify

    runs = simulate(sim.bridge_preset("fictitious-11"), sim.train_preset("articulated-004"), [120.0, 150.0],
                    SimulationSettings(fs_hz=100.0, channels=("bogies",), lead_out_s=0.2))
    r = identify(runs, method="cross-run-spectrum", train_model="articulated-004", mass_uncertainty=0.1)
    assert r.unloaded_hz is None and r.bridge_mass_kg_m is None and "does not weigh" in r.unloaded_reason
    assert r.mass_uncertainty == 0.1 and r.unloaded_mass_model == "train model articulated-004"
    d = r.to_dict()["unloaded"]
    assert d["bridge_mass_from"] is None and d["frequency_hz"] is None
