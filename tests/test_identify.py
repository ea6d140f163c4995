"""Identification: the JSON contract and refusing when the data cannot tell."""

import dataclasses
import functools
from types import SimpleNamespace
from unittest import mock

import numpy as np
import pytest

import sim
from ishm.bridgefit import fit_bridge
from ishm.errors import ParameterError
from ishm.identification import METHODS, en1991_frequency_band, identify
from sim.simulate import Irregularity, SimulationSettings, simulate

from _benchmarks import benchmark_module


def test_en1991_band():
    lo, hi = en1991_frequency_band(33.3)
    assert lo == pytest.approx(23.58 * 33.3**-0.592) and hi == pytest.approx(94.76 * 33.3**-0.748)
    assert en1991_frequency_band(10.0)[0] == pytest.approx(8.0)          # 80/L below 20 m
    lo, hi = en1991_frequency_band(33.3)
    assert lo < 4.52 < hi                                                 # the reference bridge is inside


@pytest.fixture(scope="module")
def plain_track():
    # "plain track": the approach and exit of a bridge so stiff that nothing of it reaches the
    # bogies in the search band (n1 = 60 Hz, far above 8.6 Hz); irregularity and noise on
    bridge = sim.Bridge.from_frequency(33.3, 60.0, 7188.0, 0.02)
    st = SimulationSettings(fs_hz=400.0, channels=("bogies",), irregularity=Irregularity(seed=4, wheel_roughness=0.1),
                            noise_rms_m_s2=0.0049, direction="reverse")
    return simulate(bridge, sim.train_preset("articulated-004").with_scatter(0.03, seed=2),
                    [100.0, 130.0, 160.0, 190.0], st, workers=2)


@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
def test_plain_track_gives_null_with_a_reason(plain_track, method):
    r = identify(plain_track, method=method, band_hz=(2.37, 8.6))
    assert r.frequency_hz is None and r.uncertainty_hz is None
    assert r.reason
    d = r.to_dict()
    assert d["frequency_hz"] is None and d["method"] == method and len(d["runs"]) == 4
    assert all(run["speed_flags"] == {} for run in d["runs"])            # no flags without a frequency


@pytest.mark.slow
def test_aligned_residual_needs_three_bogies(plain_track):
    c = plain_track[0].select(["b2_front", "b3_front"])
    r = identify([c], method="aligned-residual", band_hz=(2.37, 8.6))
    assert r.frequency_hz is None and "3 bogies" in (r.runs[0].note or "") + r.reason


@pytest.mark.slow
def test_bad_identify_inputs(plain_track):
    with pytest.raises(ParameterError, match="unknown method"):
        identify(plain_track, method="magic")
    with pytest.raises(ParameterError, match="no crossing"):
        identify([])
    with pytest.raises(ParameterError, match="no bogie"):
        identify([plain_track[0].select(["b2_front"]).replace(
            channels=(plain_track[0].channel("b2_front").__class__("x", "carbody", 1),))])
    with pytest.raises(ParameterError, match="Nyquist"):
        identify(plain_track, band_hz=(2.0, 300.0))


@pytest.mark.slow
def test_aligned_residual_one_run_is_one_piece_of_evidence(plain_track):
    # its bogies share the run's estimate: they must not count as independent agreeing evidence
    r = identify(plain_track[:1], method="aligned-residual", band_hz=(2.37, 8.6))
    assert r.frequency_hz is None and r.n_evidence <= 1


def test_moving_line_is_not_taken_for_the_bridge():
    from ishm.identification.refusals import line_moves_with_speed as _moving_line

    v = np.array([100.0, 120.0, 140.0, 160.0])
    track = v / 3.6 / 5.4                     # a 5.4 m track wavelength: f = v/λ
    assert "move with speed" in _moving_line(track, v, 0.5)
    assert "wavelength 5.4 m" in _moving_line(track, v, 0.5)
    assert _moving_line(np.array([4.40, 4.46, 4.38, 4.43]), v, 0.5) is None     # a fixed line
    assert "shift by only" in _moving_line(np.array([4.4, 4.45]), np.array([140.0, 145.0]), 0.75)
    assert "one speed" in _moving_line(np.array([4.4, 4.45]), np.array([140.0, 140.0]), 0.75)


def test_fit_verdict_weighs_the_plain_fit_only_on_evidence():
    # a stub bridge fit: the equal-weight estimate 5.00 Hz, the plain least squares 5.40 Hz
    import types

    from ishm.identification.judge import fit_verdict as _fit_verdict

    def fit(**kw):
        base = dict(frequency_hz=5.0, jackknife_hz=np.array([5.0, 5.01, 4.99, 5.0]),
                    power_weighted_jackknife_hz=np.array([5.4, 5.41, 5.39, 5.4]), power_weighted_hz=5.4, n_parameters=12,
                    power_weighted_unexplained=0.10, power_weighted_unexplained_at_estimate=0.10,
                    power_weighted_dof=100.0, curvature_rel_std=0.002, grid_step=0.015, dof=200.0, unexplained=0.2,
                    second_unexplained=0.6, second_frequency_hz=6.5, second_shift_m=0.0, shift_m=0.0, at_edge=False,
                    place_rel_std=0.0, place_range_hz=(5.0, 5.0), floor_weighed=False)
        return types.SimpleNamespace(**{**base, **kw})

    jack = np.sqrt(3 / 4 * 2 * 0.01 ** 2)                     # the equal-weight jackknife's standard error
    # the plain fit explains no more at its own 5.40 Hz than at 5.00 Hz: no evidence, the answer stands
    unc, reason = _fit_verdict(fit(), (3.0, 8.0), 0.025)
    assert reason is None and unc == pytest.approx(np.hypot(jack, 0.002 * 5.0), rel=1e-9)
    # the same from 3 runs: a jackknife of 2 degrees of freedom is not trusted, and the reason says so
    _, reason = _fit_verdict(fit(jackknife_hz=np.array([5.0, 5.01, 4.99]),
                                 power_weighted_jackknife_hz=np.array([5.4, 5.41, 5.39])), (3.0, 8.0), 0.025)
    assert reason.startswith("only 3 runs in the estimate") and "needs at least 4" in reason and "add crossings" in reason
    # it explains a third less at its own: half the difference joins, and that exceeds 2.5 %
    unc, reason = _fit_verdict(fit(power_weighted_unexplained_at_estimate=0.15), (3.0, 8.0), 0.025)
    assert unc == pytest.approx(np.hypot(np.hypot(jack, 0.2), 0.002 * 5.0), rel=1e-9)
    assert "weighted by residual power" in reason and "5.40" in reason
    # a bridge elsewhere fits as well down to 4.6 Hz: the place's 3 % joins, and as the largest part it is named
    unc, reason = _fit_verdict(fit(place_rel_std=0.03, place_range_hz=(4.6, 5.05)), (3.0, 8.0), 0.025)
    assert unc == pytest.approx(np.hypot(np.hypot(jack, 0.002 * 5.0), 0.15), rel=1e-9)
    assert reason.startswith("the bridge's place is uncertain") and "from 4.60 to 5.05 Hz" in reason
    # the place the smaller part of a refusal: the runs' disagreement is named, the place with it
    unc, reason = _fit_verdict(fit(place_rel_std=0.01, curvature_rel_std=0.03), (3.0, 8.0), 0.025)
    assert unc == pytest.approx(np.hypot(np.hypot(jack, 0.15), 0.05), rel=1e-9)
    assert reason.startswith("the runs disagree") and "and the bridge's place" in reason
    # a misfit not convex at the estimate: said so, with the jackknife's uncertainty alone
    unc, reason = _fit_verdict(fit(curvature_rel_std=float("inf")), (3.0, 8.0), 0.025)
    assert "not convex" in reason and unc == pytest.approx(jack, rel=1e-9)
    # a rival more than 10 % away with the bridge 2 m further on explains as much: refused, saying where
    unc, reason = _fit_verdict(fit(second_unexplained=0.19, second_frequency_hz=6.1, second_shift_m=2.0,
                                   shift_m=0.0), (3.0, 8.0), 0.025)
    assert "no distinct bridge frequency" in reason and "6.10 Hz with the bridge 2.0 m further on" in reason
    unc, reason = _fit_verdict(fit(second_unexplained=0.19, second_frequency_hz=6.1, second_shift_m=-0.3,
                                   shift_m=0.0), (3.0, 8.0), 0.025)
    assert "6.10 Hz with the bridge 0.3 m back" in reason
    # the same rival at the fitted place: refused, without a place
    unc, reason = _fit_verdict(fit(second_unexplained=0.19, second_frequency_hz=6.1, second_shift_m=0.0,
                                   shift_m=0.0), (3.0, 8.0), 0.025)
    assert "(6.10 Hz; p = " in reason
    # a fit made without its place scan has no uncertainty to judge: an error, not a NaN accepted
    with pytest.raises(ValueError, match="without its place scan"):
        _fit_verdict(fit(place_rel_std=float("nan"), place_range_hz=(float("nan"), float("nan"))), (3.0, 8.0), 0.025)


@pytest.mark.slow
def test_a_place_frequency_trade_off_is_refused_and_the_masses_do_not_settle_it():
    # a benchmark campaign the method was not developed on (seed 2: 8 m, n1 14.14 Hz, Shinkansen, GPS-level
    # errors): at the fitted place the best bridge is at 11.90 Hz (-15.8 %), but one 1.3 m further on explains
    # more at 13.91 Hz.  The loaded answer is refused and the rival named (within 3 % of n1).  Given the
    # wheelsets' and the deck's masses, the moving-mass fit (place searched jointly) once landed within 1 %
    # of n1 while its masses explained no more than the same fit without them (p = 0.11): the joint place
    # search had moved it, and that search put campaigns off the benchmark's grid 14 % off with a stated
    # 0.7 %.  With the fits' searches carried to the least misfit near where they stop, the moving-mass fit
    # itself finds no distinct frequency (a rival 1.5 m further on explains more).  Either way it is
    # refused, and says why; by default too (the train's model, the bridge weighed by the moving-mass fit:
    # the same fit without the masses leaves 4.7 % unexplained against the masses' 6.2 %)
    import re

    bench = benchmark_module()
    spec = next(c for c in bench.campaign_grid("default") if c["kind"] == "bridge" and c["span_m"] == 8.0
                and c["level"] == "mid" and c["train"] == "shinkansen-8")
    crossings, _ = bench.simulate_campaign(spec, 2, 500.0, 2)
    n1 = spec["n1_hz"]
    r = identify(crossings, train_model=None)
    assert r.frequency_hz is None and "place and frequency trade off" in r.reason, r.reason
    rival = float(re.search(r"\(([0-9.]+) Hz with the bridge", r.reason).group(1))
    assert abs(rival / n1 - 1) < 0.03
    given = identify(crossings, **bench.masses(spec))
    assert given.unloaded_hz is None and given.frequency_hz is None
    assert "no distinct bridge frequency" in given.unloaded_reason, given.unloaded_reason
    u = identify(crossings)
    assert u.unloaded_hz is None and u.frequency_hz is None
    assert "the masses do not decide what the loaded fit could not" in u.unloaded_reason, u.unloaded_reason
    assert float(re.search(r"without the masses \(p = ([0-9.]+)\)", u.unloaded_reason).group(1)) > 0.05


@pytest.mark.slow
def test_a_short_span_under_the_shinkansen_is_answered_at_its_loaded_frequency():
    # an off-grid benchmark campaign (seed 1, #26: 8.3 m, n1 18.23 Hz, 9.0 t/m, german-high track, 4 runs,
    # GPS-level errors).  There the wavelengths the bridge's frequency meets, 1.5-2.8 m, are about the
    # bogies' 2.5 m wheelbase, and the wheelsets' inertia loads the deck where the frames' sensors see the
    # rail through cos(πκ·wheelbase), of changing sign: with the bogies' acceleration where each axle's bogie
    # is standing for its dynamic load, the loaded answer was -4.6 % of n1 (stated 0.2 %) against the loaded
    # frequency's -1.9 %, and the default's -4.0 % (stated 0.6 %).  With the geometric filter divided out,
    # within 1 % of the loaded frequency, and the default's unloaded answer within 1 % of n1 (2σ covered)
    offgrid = benchmark_module("identify_offgrid")
    spec = offgrid.draw(1, 26)
    assert spec["train"] == "shinkansen-8" and abs(spec["span_m"] - 8.25) < 0.01
    crossings = offgrid.crossings_of(spec)
    n1 = spec["n1_hz"]
    given = identify(crossings, train_model=offgrid.train_source(spec["train"]), bridge_mass_kg_m=spec["mu_kg_m"])
    reference = n1 / np.sqrt(1.0 + given.added_mass_ratio)
    loaded = identify(crossings, train_model=None)
    assert loaded.frequency_hz is not None and abs(loaded.frequency_hz / reference - 1) < 0.01, loaded.reason
    d = identify(crossings)
    assert d.frequency_hz == d.unloaded_hz and abs(d.frequency_hz / n1 - 1) < 0.01, d.reason
    assert abs(d.frequency_hz - n1) < 2 * d.uncertainty_hz


@pytest.mark.slow
def test_off_the_grid_a_moving_mass_answer_the_masses_do_not_decide_is_refused():
    # a campaign of the off-grid development sweep: 30.4 m, n1 3.93 Hz, a light deck (8.5 t/m), the
    # regional EMU, german-high track, 5 runs (3 with bridge evidence), GPS errors.  The loaded fit
    # refuses (3.57 Hz against a rival at 3.97 Hz, 4.7 m back).  Given the train's model and the
    # deck's mass, the moving-mass fit answered 3.40 Hz (-13.6 % against n1) with a stated 0.7 %;
    # the masses leave 49.8 % unexplained against 51.1 % without them (p ~ 0.93), so it is refused
    import re

    offgrid = benchmark_module("identify_offgrid")
    spec = {"plain": False, "span_m": 30.39049058509044, "n1_hz": 3.9340983394134987,
            "mu_kg_m": 8471.599019251951, "damping_ratio": 0.018457089842954147, "train": "regional-4",
            "track": "german-high", "scatter": 0.03444109492254572, "wheel_roughness": 0.14583269731957652,
            "fs_hz": 1000.0, "direction": "reverse", "speeds_kmh": [81.9, 83.6, 84.0, 158.1, 179.6],
            "seeds": [263926706, 430529022, 353438062],
            "entry_position_error_m": [3.6483386830935167, 5.6448905669618155, -0.6903589275235211,
                                       2.3721280031514644, -1.2893494888522963],
            "speed_error_rel": [0.003783130843349611, 0.0010930032091005129, 0.003006487714219547,
                                6.535639608305065e-05, 0.0012955702440002486]}
    crossings = offgrid.crossings_of(spec)
    r = identify(crossings, train_model=offgrid.train_source("regional-4"), bridge_mass_kg_m=spec["mu_kg_m"])
    assert r.frequency_hz is None and "no distinct bridge frequency" in r.reason
    # (with the bogies' geometric filter out of the dynamic loads' stand-in the moving-mass fit finds no
    # distinct frequency itself: 3.38 Hz against 4.05 Hz, p = 0.96)
    assert r.unloaded_hz is None, r.unloaded_hz
    assert ("the masses do not decide what the loaded fit could not" in r.unloaded_reason
            or "no distinct bridge frequency" in r.unloaded_reason), r.unloaded_reason
    refused = float(re.search(r"(?:the moving-mass fit's|a bridge at) ([0-9.]+) Hz", r.unloaded_reason).group(1))
    assert refused / spec["n1_hz"] - 1 < -0.10                      # the answer it would have given, far off


@pytest.mark.slow
def test_on_a_short_span_the_loaded_fit_reaches_its_least_misfit():
    from ishm.identification import WEIGHED

    # the benchmark's seed-1 campaign on 5 m (n1 21.33 Hz, Shinkansen): the loaded frequency swings by
    # about 2 % (1 sigma) as axles come and go.  The fit's first round (the place tuned at the start's
    # frequency and damping, then those at that place) stopped short of the joint least misfit, and the
    # moving-force answer was refused (its runs disagreed); started again from the lower misfit the scans
    # after it find nearby, it stands within 1 % of the loaded frequency n1/sqrt(1 + r), r the train's mean
    # added-mass ratio from its model and the deck's mass, covered at 2σ (measured -2.7 % ± 0.4 % of n1
    # against -2.1 %).  By default (the train's model from the crossings, the bridge weighed by the loaded
    # fit) the unloaded answer is within 1 % of n1, inside its 2-sigma interval (measured -0.6 % ± 2.0 %)
    bench = benchmark_module()
    spec = bench.campaign_grid("default")[3]
    assert spec["span_m"] == 5.0 and spec["train"] == "shinkansen-8"
    crossings, _ = bench.simulate_campaign(spec, 1, 500.0, 2)
    n1 = spec["n1_hz"]
    given = identify(crossings, train_model=spec["train"], bridge_mass_kg_m=spec["mu_kg_m"])
    reference = n1 / np.sqrt(1.0 + given.added_mass_ratio)
    loaded = identify(crossings, train_model=None)
    assert loaded.frequency_hz is not None, loaded.reason
    assert abs(loaded.frequency_hz / reference - 1) < 0.01 and abs(loaded.frequency_hz - reference) <= 2 * loaded.uncertainty_hz
    u = identify(crossings)
    assert u.frequency_hz == u.unloaded_hz and u.reason is None              # the answer: the unloaded n1
    assert u.bridge_mass_from == WEIGHED
    assert abs(u.unloaded_hz / n1 - 1) < 0.01 and abs(u.unloaded_hz - n1) <= 2 * u.unloaded_uncertainty_hz


@functools.lru_cache(maxsize=1)
def _three_run_campaign():
    bench = benchmark_module()
    spec = {"kind": "bridge", "key": [9, 0], "span_m": 17.0, "level": "mid",
            "n1_hz": bench.level_frequency(17.0, "mid"), "mu_kg_m": bench.mass_per_length(17.0),
            "damping_ratio": 0.015, "n_modes": 5, "train": "articulated-004"}
    with mock.patch.object(bench, "N_RUNS", 3):
        crossings, _ = bench.simulate_campaign(spec, 1, 500.0, 2)
    return crossings, spec


@pytest.mark.slow
def test_three_runs_give_no_confident_answer_more_than_5_percent_off():
    # the generality stress test, outside the benchmark's 6 runs: a 17 m, 7.32 Hz campaign (key 0) of 3 runs.
    # Each run's dynamic-load stand-in comes from the 2 others, and its 3 runs meet the bridge's frequency
    # near twice the articulated bogie's wheelbase, where the bogies see 7-28 % of the rail: the loaded fit
    # answered 6.82 Hz (-6.8 % of n1) with a stated 1.1 %, and the default 6.2 % below n1 with a stated
    # 1.2 %.  A jackknife over 3 runs has 2 degrees of freedom; on campaigns made of the first 3 runs of the
    # benchmark's seeds 1 and 2, 3 of 44 loaded answers were off by > 5 % of the loaded frequency (of the
    # first 4 runs, 1 of 58).  So fewer than 4 runs are refused, saying so, with the candidate kept, and by
    # default the moving-mass fit, which has the same runs, is not made
    crossings, spec = _three_run_campaign()
    for r in (identify(crossings, train_model=None), identify(crossings)):
        assert r.frequency_hz is None and r.reason.startswith("only 3 runs in the estimate"), r.reason
        assert "add crossings" in r.reason and r.candidate_hz is not None
    assert r.unloaded_hz is None and r.unloaded_reason.endswith("not fitted: only 3 runs, as above"), r.unloaded_reason


@pytest.mark.slow
def test_a_run_far_off_by_gps_is_realigned_where_it_lies():
    # a benchmark campaign the method was not developed on (seed 3: 35 m, n1 6.30 Hz, Shinkansen): the
    # reference run's reported entry is 7.6 m off (2.5 sigma of the 3 m GPS error) and another run's 5.0 m
    # the other way, 12.6 m apart, beyond the 12 m the first alignment searches around the reference:
    # that run was put 2.2 m off on a side peak (match 0.46) and the answer was 5.61 Hz (-11 %).  Aligned
    # again around where the first pass put every run, the runs' relative places come out within 0.1 m
    # of the truth, with no note of the search limit, and the answer (-2.8 % of n1; -1.4 % without the
    # axles' dynamic loads in the bridge model) within 2 % of the loaded frequency n1/sqrt(1 + r), r the
    # wheelsets' mean added-mass ratio from the nominal masses.
    bench = benchmark_module()
    spec = next(c for c in bench.campaign_grid("default") if c["kind"] == "bridge" and c["span_m"] == 35.0
                and c["level"] == "high" and c["train"] == "shinkansen-8")
    crossings, record = bench.simulate_campaign(spec, 3, 500.0, 2)
    errors = np.array([run["entry_position_error_m"] for run in record["runs"]])
    assert abs(errors).max() > 7.0 and len({run["direction"] for run in record["runs"]}) == 2
    r = identify(crossings)
    offsets = np.array([run.details["position_offset_m"] for run in r.runs])
    np.testing.assert_allclose(offsets, -(errors - errors.mean()), atol=0.1)
    assert min(run.details["track_match"] for run in r.runs) > 0.9
    from ishm.crossrun import cancel_track

    assert not any("limit of the search" in note for note in cancel_track(crossings).notes)
    assert r.frequency_hz is not None, r.reason
    ratio = identify(crossings, **bench.masses(spec)).added_mass_ratio
    assert abs(r.frequency_hz / (spec["n1_hz"] / np.sqrt(1.0 + ratio)) - 1) < 0.02


@pytest.mark.slow
def test_the_bridges_place_is_in_the_uncertainty():
    # a benchmark campaign (seed 2: 35 m, n1 6.30 Hz, Shinkansen, ζ 1.5 %): the runs' reported entries are
    # 1.3 m off in their mean, the error all runs share, which no cross-run alignment can see.  Place and
    # frequency trade off: a bridge 1.5 m back fits about as well at frequencies 4 % lower.  When the fit's
    # search stopped where its first round of place, frequency and damping did, it answered +1.6 % of n1
    # with a stated 0.2 % from the reported entries, against -2.7 % with every entry corrected by that mean.
    # Started again from the lower misfit it finds nearby, it lands where the corrected entries do (within
    # 1 %; measured 0.1 %).  With the place free, the range of frequencies that fit not significantly worse
    # reaches the answer at the true place, and the uncertainty holds it: no confident answer excludes it
    from ishm.crossrun import cancel_track

    bench = benchmark_module()
    spec = next(c for c in bench.campaign_grid("default") if c["kind"] == "bridge" and c["span_m"] == 35.0
                and c["level"] == "high" and c["train"] == "shinkansen-8")
    crossings, record = bench.simulate_campaign(spec, 2, 500.0, 2)
    common = float(np.mean([run["entry_position_error_m"] for run in record["runs"]]))
    assert 1.0 < common < 1.5
    r = identify(crossings, train_model=None)                    # the loaded fit's own answer
    placed = identify([c.replace(entry_time_s=c.entry_time_s - common / (c.speed_kmh / 3.6)) for c in crossings],
                      train_model=None)
    assert placed.frequency_hz is not None, placed.reason
    assert abs(r.candidate_hz / placed.frequency_hz - 1) < 0.01
    lo, hi = en1991_frequency_band(35.0)
    band = (lo / 1.25, hi * 1.25)
    bf = fit_bridge(cancel_track(crossings, max_frequency_hz=3.0 * band[1]), crossings, 35.0, band)
    assert bf.frequency_hz == pytest.approx(r.candidate_hz, rel=1e-9)
    assert bf.place_range_hz[0] < placed.frequency_hz < bf.place_range_hz[1]
    if r.frequency_hz is None:
        assert r.reason.startswith("the bridge's place is uncertain"), r.reason
    else:
        assert abs(r.frequency_hz - placed.frequency_hz) <= 2 * r.uncertainty_hz


@pytest.mark.slow
def test_runs_far_apart_by_poor_gps_are_all_aligned():
    # GPS errors of 8 m (1 sigma) rather than the benchmark's 3 m, drawn (seed 5) on a benchmark campaign
    # (17 m, n1 7.32 Hz, articulated): runs up to 28.9 m apart.  Placed against the reference alone within
    # the 12 m each run may be off, three runs found no match (correlation 0.17-0.19) and were left out;
    # the first alignment searches twice that around the reference (two runs off in opposite
    # directions), and every run is placed within 0.1 m of its truth.
    from ishm.crossrun import cancel_track

    bench = benchmark_module()
    spec = next(c for c in bench.campaign_grid("default") if c["kind"] == "bridge" and c["span_m"] == 17.0
                and c["level"] == "mid" and c["train"] == "articulated-004")
    crossings, record = bench.simulate_campaign(spec, 1, 500.0, 2)
    errors = np.array([-0.5, 14.8, 17.3, -4.2, -7.4, 21.5])          # m, the reported entry's error
    crossings = [c.replace(entry_time_s=run["entry_time_s"] + e / (run["speed_kmh"] / 3.6), speed_kmh=run["speed_kmh"])
                 for c, run, e in zip(crossings, record["runs"], errors)]
    cc = cancel_track(crossings, max_frequency_hz=60.0)
    assert cc.used.all() and cc.match.min() > 0.9
    np.testing.assert_allclose(cc.offset_m, -(errors - errors.mean()), atol=0.1)
    assert not any("limit of the search" in note for note in cc.notes)


def test_the_moving_mass_fit_weighs_the_bridge_itself_until_the_mass_settles(monkeypatch):
    # where the loaded fit refused, its candidate's level only starts the weighing: the moving-mass fit is
    # made with that mass, its own level weighs the bridge again (the unloaded mode's, loaded=False), and
    # the fit is made again until the two agree within SELF_WEIGHING_TOL.  Stubs for the fit and the level:
    # a fit at modal mass M answers 10 Hz with a level weighing 70 000 + M/8 kg, which settles on 80 000 kg;
    # a level that swaps between two masses does not settle, and nothing is answered
    import ishm.bridgefit as bridgefit
    import ishm.identification.judge as judge
    import ishm.identification.unloaded as ident
    import ishm.loading as loading
    from ishm.identification import SELF_WEIGHING_FITS, SELF_WEIGHING_TOL, WEIGHED_BY_FIT
    from ishm.identification.masses import WEIGH, Masses

    span = 20.0
    weigh = Masses(WEIGH, axle_mass=[lambda f: np.full((2, 2), 1000.0)], train="articulated-004")
    cc = SimpleNamespace(used=np.array([True]))
    refused = SimpleNamespace(transmissibility="start", frequency_hz=9.0)
    fits = []

    def fit(cc_, crossings, span_m, band, options):
        assert options.scan_all_shifts
        modal = 1000.0 / options.axle_mass_matrices[0](10.0)[0, 0]      # the mass the fit was given
        fits.append(modal)
        return SimpleNamespace(transmissibility=modal, frequency_hz=10.0 + slope * modal)

    def level(transmissibility, crossings, train, f_hz, loaded=True):
        if transmissibility == "start":
            assert loaded
            return 20_000.0, 0.1                                          # the refused candidate's: 4× off
        assert not loaded
        return levels(transmissibility), 0.05

    monkeypatch.setattr(bridgefit, "fit_bridge", fit)
    monkeypatch.setattr(loading, "modal_mass_from_response", level)
    monkeypatch.setattr(judge, "judge_fit", lambda bf, band, m, loaded=None: (0.1, None))
    monkeypatch.setattr(ident, "masses_decide", lambda *a: None)

    slope = 1e-6                                                          # Hz per kg of modal mass
    levels = lambda m: 70_000.0 + m / 8                                  # noqa: E731
    out = ident.weighed_moving_mass(refused, None, cc, [None], span, (5.0, 20.0), 0.025, weigh)
    assert fits[0] == 20_000.0 and len(fits) < SELF_WEIGHING_FITS
    assert abs(fits[-1] / 80_000.0 - 1) < SELF_WEIGHING_TOL        # the mass the last fit used, reported
    assert out.bridge_mass_kg_m == 2.0 * fits[-1] / span and out.bridge_mass_from == WEIGHED_BY_FIT
    assert out.bridge_mass_rel_uncertainty == pytest.approx(np.hypot(0.05, loading.WEIGHING_MODEL_STD), rel=1e-12)
    assert out.frequency_hz == 10.0 + 1e-6 * fits[-1] and out.reason is None
    assert out.method == "moving-mass fit"

    fits.clear()
    levels = lambda m: 30_000.0 if m > 40_000.0 else 60_000.0            # noqa: E731
    out = ident.weighed_moving_mass(refused, None, cc, [None], span, (5.0, 20.0), 0.025, weigh)
    assert len(fits) == SELF_WEIGHING_FITS and out.frequency_hz is None and out.bridge_mass_kg_m is None
    assert "does not settle on a mass" in out.reason and "--bridge-mass" in out.reason
    assert "(2000 kg/m: 10.02 Hz, 6000 kg/m: 10.06 Hz, 3000 kg/m: 10.03 Hz" in out.reason, out.reason

    # a level that swings within the weighing's own model uncertainty (78 000 and 82 000 kg, 5 % in log) has
    # settled as far as it can tell: the last fit stands, half the swing joining the mass's uncertainty and
    # half its frequencies' swing (10.078 and 10.082 Hz) the answer's
    fits.clear()
    levels = lambda m: 78_000.0 if m > 80_000.0 else 82_000.0            # noqa: E731
    out = ident.weighed_moving_mass(refused, None, cc, [None], span, (5.0, 20.0), 0.025, weigh)
    assert len(fits) == SELF_WEIGHING_FITS and out.frequency_hz == 10.0 + 1e-6 * fits[-1], out.reason
    assert out.bridge_mass_kg_m == 2.0 * fits[-1] / span and out.bridge_mass_from == WEIGHED_BY_FIT
    half = np.log(82_000.0 / 78_000.0) / 2.0
    assert out.bridge_mass_rel_uncertainty == pytest.approx(np.hypot(np.hypot(0.05, loading.WEIGHING_MODEL_STD), half),
                                                            rel=1e-12)
    assert out.uncertainty_hz == pytest.approx(np.hypot(0.1, 0.002), rel=1e-9)
    # and where its frequencies swing too far for the answer's limit (17.8 and 18.2 Hz: ±0.2 Hz with 0.1 Hz
    # beside it, more than 1.1 %), it is refused, naming the swing
    fits.clear()
    slope = 1e-4
    out = ident.weighed_moving_mass(refused, None, cc, [None], span, (5.0, 20.0), 0.011, weigh)
    assert "weighing swung within 5.0 %" in out.reason and "(1.2 %, more than 1.1 %)" in out.reason


@pytest.mark.slow
def test_the_default_answers_where_the_loaded_fit_refused_with_the_bridge_weighed_by_the_moving_mass_fit():
    # benchmark seed 1, 5 m (n1 27.01 Hz), Shinkansen, ζ 2.5 %: the loaded fit's answer depends on the model of
    # the axles' loads (26.26 Hz with their dynamic loads, 24.68 Hz with their weight alone), so it is refused
    # and weighs nothing.  The moving-mass fit weighs the bridge itself (started from the refused candidate's
    # level) and answers within 1.5 % of n1, covered at 2σ (measured +0.02 % ± 2.5 %), the deck weighed within
    # two of its stated uncertainties (measured 7096 kg/m ± 25 % against the true 8000).  (Seed 2's 8 m span,
    # answered so before, is now refused: test_a_place_frequency_trade_off_is_refused_and_the_masses_do_not_
    # settle_it.)
    from ishm.identification import UNLOADED, WEIGHED_BY_FIT

    bench = benchmark_module()
    spec = next(c for c in bench.campaign_grid("default") if c["kind"] == "bridge" and c["span_m"] == 5.0
                and c["level"] == "high" and c["train"] == "shinkansen-8")
    crossings, _ = bench.simulate_campaign(spec, 1, 500.0, 2)
    r = identify(crossings)
    assert r.loaded["frequency_hz"] is None
    assert r.loaded["reason"].startswith("the answer depends on the model of the axles' loads"), r.loaded["reason"]
    assert r.refers_to == UNLOADED and r.bridge_mass_from == WEIGHED_BY_FIT, r.reason
    n1 = spec["n1_hz"]
    assert abs(r.frequency_hz / n1 - 1) < 0.015 and abs(r.frequency_hz - n1) <= 2 * r.uncertainty_hz
    assert abs(np.log(r.bridge_mass_kg_m / spec["mu_kg_m"])) < 2 * r.bridge_mass_rel_uncertainty
    assert "in the moving-mass fit (the loaded fit refused)" in r.summary()


@pytest.mark.slow
def test_the_default_answers_the_unloaded_n1_with_the_train_the_crossings_describe():
    # ishm simulate writes the train's nominal design into every crossing; by default identify weighs the
    # train with it, weighs the bridge from its response, and answers the unloaded n1 (smooth rails,
    # fictitious-11, 6 runs: measured +0.28 % of n1 ± 1.3 %, the loaded answer -1.0 %, the deck weighed
    # at 7152 kg/m against 7253).  Without a description, or
    # with a geometry-only description, the answer is the loaded frequency and the reason says why not more
    import dataclasses

    from ishm.identification import LOADED, UNLOADED

    b = sim.bridge_preset("fictitious-11")
    st = SimulationSettings(fs_hz=400.0, channels=("bogies",), noise_rms_m_s2=0.0049, seed=3)
    runs = simulate(b, sim.train_preset("articulated-004").with_scatter(0.03, seed=4),
                    [90.0, 115.0, 135.0, 155.0, 175.0, 195.0], st, workers=2)
    n1 = b.frequency_hz
    r = identify(runs)
    assert r.refers_to == UNLOADED and r.unloaded_mass_model == "train model articulated-004 from the crossings"
    assert r.bridge_mass_from.startswith("weighed") and r.frequency_hz == r.unloaded_hz, r.reason
    # the loaded frequency changes by 1.2 % (1σ) over the passage of an 11 m span: the moving-mass fit
    assert r.loaded_frequency_spread > 0.01 and r.unloaded_method == "moving-mass fit"
    assert abs(r.frequency_hz / n1 - 1) < 0.01 and abs(r.frequency_hz - n1) <= 2 * r.uncertainty_hz
    loaded = r.loaded["frequency_hz"]
    assert loaded < r.frequency_hz and abs(loaded / n1 - 1) < 0.02
    doc = r.to_dict()
    assert doc["loaded"]["frequency_hz"] == loaded and doc["loaded"]["refers_to"] == LOADED
    # the loaded answer alone: asked for, or when the crossings do not say which train ran
    plain = identify(runs, train_model=None)
    assert plain.refers_to == LOADED and plain.frequency_hz == loaded and plain.loaded["frequency_hz"] == loaded
    bare = [c.replace(train=dataclasses.replace(c.train, model=None)) for c in runs]
    r = identify(bare)
    assert r.refers_to == LOADED and r.frequency_hz == loaded
    assert r.unloaded_reason.startswith("the crossings do not describe their train"), r.unloaded_reason
    other = sim.train_preset("articulated-004").spec | {"name": "another"}
    mixed = runs[:3] + [c.replace(train=dataclasses.replace(c.train, model=other)) for c in runs[3:]]
    r = identify(mixed)                     # two trains: each run's own model carries its masses
    assert r.unloaded_mass_model == "train models articulated-004 (3 runs), another (3 runs) from the crossings"
    with pytest.raises(ParameterError, match="describe different trains"):
        identify(mixed, train_model="articulated-004")
    with pytest.raises(ParameterError, match="do not describe their train"):
        identify(bare, bridge_mass_kg_m=9000.0)
    # a description that gives the geometry alone (a column map's train file without masses): no model
    spec = sim.train_preset("articulated-004").spec
    geo = {"name": "geo", "length_m": spec["length_m"], "bogie_spacing_m": spec["bogie_spacing_m"],
           "bogies": [{"index": b["index"], "x_m": b["x_m"], "wheelbase_m": spec["defaults"]["bogie"]["wheelbase_m"]}
                      for b in spec["bogies"]]}
    r = identify([c.replace(train=dataclasses.replace(c.train, model=geo)) for c in runs])
    assert r.refers_to == LOADED and r.frequency_hz == loaded
    assert "no full model of the train" in r.unloaded_reason and "needs 'mass_kg'" in r.unloaded_reason


@pytest.mark.parametrize("keyword, value, needs", [
    ("resolution_hz", 0, "resolution_hz=0 must be a positive frequency step, Hz"),
    ("resolution_hz", -1.0, "resolution_hz=-1.0 must be a positive"),
    ("resolution_hz", float("nan"), "resolution_hz=nan must be a positive"),
    ("max_chance", 0.0, r"max_chance=0.0 must be a probability in \(0, 1\]"),
    ("max_chance", 1.5, r"max_chance=1.5 must be a probability in \(0, 1\]"),
    ("max_spread", -0.5, "max_spread=-0.5 must be a positive fraction of the window resolution"),
    ("max_spread", "wide", "max_spread='wide' must be a positive fraction"),
    ("max_rel_uncertainty", np.float64(-1.0), r"max_rel_uncertainty=-1.0 must be a positive fraction"),
])


def test_identifys_thresholds_out_of_range_are_refused_by_name(keyword, value, needs):
    # checked before the crossings: one line naming the argument, its value as typed, range and units
    with pytest.raises(ParameterError, match=needs) as caught:
        identify([], **{keyword: value})
    assert "\n" not in str(caught.value) and "np." not in str(caught.value)


def test_numpy_values_read_in_messages_as_the_numbers_they_hold():
    with pytest.raises(ParameterError, match=r"^span_m=-3.0 must be > 0 m$"):
        en1991_frequency_band(np.float64(-3.0))
    with pytest.raises(ParameterError, match=r"^mass_uncertainty=1.5 must be a fraction in \[0, 1\)"):
        identify([], mass_uncertainty=np.float64(1.5))


# ---------------------------------------------------------------- the campaign's combined evidence test


def test_combined_evidence_is_fishers_method():
    """Fisher's statistic −2·Σ ln p is χ² with 2n degrees of freedom under the null: n runs each at
    p = e^-1 give 2n, the χ² mean, so the campaign shows nothing; n runs at p = 1e-3 reach it."""
    from ishm.identification import refusals

    assert refusals.campaign_shows_no_bridge([np.exp(-1.0)] * 6, 6, "") is not None
    assert refusals.campaign_shows_no_bridge([1e-3] * 6, 6, "") is None


def test_combined_evidence_adds_up_runs_below_their_own_floor():
    """Six runs none significant alone (p = 0.02 each, > 1e-3) are significant together: −2·Σ ln p = 46.9
    against χ²(12), p ≈ 5e-6."""
    from scipy.stats import chi2

    from ishm.identification import refusals

    p = [0.02] * 6
    assert all(x > refusals.CROSS_RUN_LEVEL for x in p)
    assert chi2.sf(-2 * np.sum(np.log(p)), 12) < refusals.CROSS_RUN_LEVEL
    assert refusals.campaign_shows_no_bridge(p, 6, "") is None


def test_combined_evidence_says_how_many_runs_would_decide():
    """Four runs at p = 0.1 each: −2·Σ ln p = 18.4 against χ²(8), p = 0.018 — an excess, too weak; runs of
    the same strength reach 1e-3 at the first n with χ²_sf(2n, 4.605·n) <= 1e-3 (computed here)."""
    from scipy.stats import chi2

    from ishm.identification import refusals

    reason = refusals.campaign_shows_no_bridge([0.1] * 4, 4, "")
    n = next(n for n in range(4, 1000) if chi2.sf(-2 * n * np.log(0.1), 2 * n) <= refusals.CROSS_RUN_LEVEL)
    assert f"about {n} runs of the same strength would decide ({n - 4} more)" in reason
    no_sign = refusals.campaign_shows_no_bridge([0.5] * 4, 4, "")
    assert "no sign of a bridge response" in no_sign


def test_combined_evidence_needs_three_runs_with_a_floor():
    from ishm.identification import refusals

    assert "only 2 of 5 runs have a control window" in refusals.campaign_shows_no_bridge([1e-9, 1e-9], 5, "")


def test_not_distinct_says_how_many_runs_would_tell_the_two_apart():
    """With the misfits fixed, more runs grow the fitted track's degrees of freedom in proportion: the
    first run count whose F test ((m2 − m1)/p) / (m1/(dof·n/6 − p)) with p and dof·n/6 − p degrees of
    freedom reaches 5 % (scipy.stats.f) is the one named."""
    from types import SimpleNamespace

    from scipy.stats import f as f_dist

    from ishm.identification import refusals

    p, dof = 20, 400.0
    bf = SimpleNamespace(frequency_hz=8.42, unexplained=0.59, second_unexplained=0.63, second_frequency_hz=7.57,
                         second_shift_m=2.0, shift_m=0.0, dof=dof, jackknife_hz=np.full(6, 8.42))
    reason = refusals.not_distinct(bf, p)
    n = next(n for n in range(7, 201) if f_dist.sf(((0.63 - 0.59) / p) / (0.59 / (dof * n / 6 - p)), p,
                                                    dof * n / 6 - p) <= refusals.DISTINCT_LEVEL)
    assert f"about {n} runs like these would tell the two apart ({n - 6} more)" in reason
    rival_better = SimpleNamespace(**{**vars(bf), "second_unexplained": 0.55})
    assert "runs like these" not in refusals.not_distinct(rival_better, p)
