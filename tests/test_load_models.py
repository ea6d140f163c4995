"""Identification: the two models of the axles' loads (their weight alone, and with the dynamic loads
the bogies measure), how much an answer depends on them and where only the dynamic loads explain it."""

import dataclasses
import logging
from unittest import mock

import numpy as np
import pytest

from ishm.bridgefit import BridgeFitOptions, fit_bridge
from ishm.identification import identify

from _benchmarks import benchmark_module


def _without_dynamic_loads(cancelled, crossings, span_m, band_hz, options=BridgeFitOptions()):
    """fit_bridge with the axles' weight alone (the dynamic loads left out), whatever else is asked."""
    return fit_bridge(cancelled, crossings, span_m, band_hz, dataclasses.replace(options, dynamic_loads=False))


@pytest.mark.slow
@pytest.mark.parametrize("key", [0, 5])
def test_on_rough_track_the_axles_dynamic_loads_keep_the_answer_honest(key):
    # the benchmark's campaign machinery on FRA class 4 track (12 mm rms over 1-80 m, six times the
    # benchmark's german-low; bogie accelerations 3-6 m/s2 rms): 17 m, n1 7.32 Hz, the articulated train.
    # The bridge's response to the axles' dynamic loads then carries nearly as much power in the bogie
    # window as its response to their weight (simulated apart: 20-95 %).  With static loads alone, one campaign was
    # answered 8.52 Hz (+16 %) with a stated 0.6 %, another refused with its candidate 15 % off; with the
    # dynamic loads (the bogies' acceleration the other runs predict, where each axle is) the first is
    # refused (no distinct frequency, or a place that trades off with it), the second answered within 1 % of n1, inside its 2-sigma interval
    bench = benchmark_module()
    spec = {"kind": "bridge", "key": [9, key], "span_m": 17.0, "level": "mid",
            "n1_hz": bench.level_frequency(17.0, "mid"), "mu_kg_m": bench.mass_per_length(17.0),
            "damping_ratio": 0.015, "n_modes": 5, "train": "articulated-004"}
    with mock.patch.object(bench, "IRREGULARITY_PSD", "fra-4"):
        crossings, _ = bench.simulate_campaign(spec, 1, 500.0, 2)
    n1 = spec["n1_hz"]
    # the loaded fit's own answers (train_model=None: the crossings' train model not used)
    with mock.patch("ishm.bridgefit.fit_bridge", _without_dynamic_loads):
        static = identify(crossings, train_model=None)
    assert static.candidate_hz / n1 - 1 > 0.10
    r = identify(crossings, train_model=None)
    if key == 0:
        assert static.frequency_hz is not None
        # refused: no distinct frequency, or one that trades off with the bridge's place
        assert r.frequency_hz is None, r.reason
        assert r.reason.startswith(("no distinct bridge frequency", "the bridge's place is uncertain")), r.reason
    else:
        assert static.frequency_hz is None
        assert r.frequency_hz is not None, r.reason
        assert abs(r.frequency_hz / n1 - 1) < 0.01 and abs(r.frequency_hz - n1) <= 2 * r.uncertainty_hz


@pytest.mark.slow
def test_with_one_bogie_instrumented_the_two_models_of_the_axles_loads_agree():
    # the 17 m, 7.32 Hz campaign of the rough-track test on the benchmark's german-low track, with one
    # bogie instrumented (b2): with the axles' dynamic loads (that bogie's predicted acceleration standing
    # for all, read where its first axle was) the fit answered 7.69 Hz (+5.1 %) with a stated 0.2 %, with
    # their weight alone 7.27 Hz (-0.6 %), and was refused for the difference.  Read where the bogie's
    # sensors were over each axle, with the bogie's geometric filter divided out, the two agree: the
    # answer stands within 1 % of n1 (measured -0.7 % ± 1.1 %; the loaded frequency is -0.9 %)
    bench = benchmark_module()
    spec = {"kind": "bridge", "key": [9, 0], "span_m": 17.0, "level": "mid",
            "n1_hz": bench.level_frequency(17.0, "mid"), "mu_kg_m": bench.mass_per_length(17.0),
            "damping_ratio": 0.015, "n_modes": 5, "train": "articulated-004"}
    crossings, _ = bench.simulate_campaign(spec, 1, 500.0, 2)
    crossings = [c.select(["b2_front", "b2_rear"]) for c in crossings]
    r = identify(crossings, train_model=None)
    assert r.frequency_hz is not None, r.reason
    assert abs(r.frequency_hz / spec["n1_hz"] - 1) < 0.01 and abs(r.frequency_hz - spec["n1_hz"]) < 2 * r.uncertainty_hz


def _fits(f_hz: float, f_weight_only_hz: float | None, at_weight_only: float = 0.30):
    # a fit with the dynamic loads leaving 28.8 % of the residual (14 parameters, 286 samples) and its weight-only
    # fit; a bridge at the weight-only fit's frequency leaves ``at_weight_only`` in the first's model (its profile
    # flat at that value, the weight-only fit's own bridge not computed)
    from types import SimpleNamespace

    weight_only = None if f_weight_only_hz is None else SimpleNamespace(frequency_hz=f_weight_only_hz)
    return SimpleNamespace(frequency_hz=f_hz, weight_only=weight_only, unexplained=0.288, n_parameters=14, dof=286.0,
                           frequencies_hz=np.array([1.0, 100.0]), profile=np.full(2, at_weight_only),
                           unexplained_at_weight_only=float("nan"))


def test_half_the_load_models_difference_joins_the_uncertainty(monkeypatch):
    # the weight-only fit and the fit with the dynamic loads fit the same residuals: their difference,
    # however small against their own uncertainties, is the models' and half of it joins the answer's
    # uncertainty (every pair here lies within the rivals' 10 %, where no test of the weight-only fit's frequency
    # is made); a refused weight-only fit changes nothing
    import ishm.identification.judge as ident

    bf = _fits(7.00, 7.02)
    monkeypatch.setattr(ident, "fit_verdict", lambda b, band, limit: (0.05, None))
    unc, reason = ident.model_dependence(bf, 0.03, (3.0, 15.0), 0.025)
    assert reason is None and unc == pytest.approx(np.hypot(0.03, 0.01), rel=1e-12)
    monkeypatch.setattr(ident, "fit_verdict", lambda b, band, limit: (0.05, "no distinct bridge frequency"))
    assert ident.model_dependence(bf, 0.03, (3.0, 15.0), 0.025) == (0.03, None)
    # a difference that makes the answer too uncertain refuses it, saying why
    bf = _fits(7.00, 7.50)
    monkeypatch.setattr(ident, "fit_verdict", lambda b, band, limit: (0.05, None))
    unc, reason = ident.model_dependence(bf, 0.03, (3.0, 15.0), 0.025)
    assert unc == pytest.approx(np.hypot(0.03, 0.25), rel=1e-12) and "depends on the model of the axles' loads" in reason
    # no second model fitted: nothing to add
    assert ident.model_dependence(_fits(7.0, None), 0.03, (3.0, 15.0), 0.025) == (0.03, None)
    # a fit without a weight-only fit of its own (the moving-mass fit given the loaded fit's response) carries
    # the loaded fit's relative difference: 7.00 against 7.14 Hz is 2 %, half of it 1 % of the 7.20 Hz answer
    loaded = _fits(7.00, 7.14)
    unloaded = _fits(7.20, None)
    unc, reason = ident.model_dependence(unloaded, 0.03, (3.0, 15.0), 0.025, loaded=loaded)
    assert reason is None and unc == pytest.approx(np.hypot(0.03, 0.072), rel=1e-12)
    # its own weight-only fit, where it made one, comes first
    unloaded = _fits(7.20, 7.20)
    assert ident.model_dependence(unloaded, 0.03, (3.0, 15.0), 0.025, loaded=loaded) == (0.03, None)
    # a loaded fit without a weight-only fit, or with it refused, adds nothing
    bare = _fits(7.20, None)
    assert ident.model_dependence(bare, 0.03, (3.0, 15.0), 0.025,
                                   loaded=_fits(7.0, None)) == (0.03, None)
    monkeypatch.setattr(ident, "fit_verdict", lambda b, band, limit: (0.05, "no distinct bridge frequency"))
    assert ident.model_dependence(bare, 0.03, (3.0, 15.0), 0.025, loaded=loaded) == (0.03, None)
    monkeypatch.setattr(ident, "fit_verdict", lambda b, band, limit: (0.05, None))
    # a loaded answer that stands with the term (7.00 ± 0.03 against 7.28 Hz: 0.143 Hz, within 2.5 %) can still
    # leave the moving-mass estimate too uncertain (7.20 ± 0.12 Hz: 0.187 Hz > 0.18 Hz), and the reason says so
    loaded = _fits(7.00, 7.28)
    assert ident.model_dependence(loaded, 0.03, (3.0, 15.0), 0.025)[1] is None
    unc, reason = ident.model_dependence(bare, 0.12, (3.0, 15.0), 0.025, loaded=loaded)
    assert unc == pytest.approx(np.hypot(0.12, 0.144), rel=1e-12)
    assert reason.startswith("the estimate 7.20 ± 0.12 Hz carries the loaded fit's dependence on the model of the "
                             "axles' loads (7.00 Hz with their dynamic loads, 7.28 ± 0.05 Hz"), reason


def test_a_weight_only_fit_the_dynamic_loads_reject_is_no_second_reading(monkeypatch, caplog):
    # off-grid field tier, 12.4 m (n1 13.30 Hz), 4 runs on FRA class 6 track: with the dynamic loads the bridge is
    # at 13.32 Hz leaving 28.8 % of the residual, with the weight alone at 11.45 Hz.  In the dynamic loads' model
    # a bridge at 11.45 Hz leaves 32.8 % with the weight-only fit's damping and place (59.9 % with the estimate's):
    # with 16 parameters and 286 samples F = (0.040/16)/(0.288/270) = 2.34, p = 0.003.  That frequency, 14 % away,
    # is a rival the data reject, and half the difference (7.1 %) does not join the uncertainty
    import ishm.identification.judge as ident

    monkeypatch.setattr(ident, "fit_verdict", lambda b, band, limit: (0.05, None))
    bf = _fits(13.32, 11.45, at_weight_only=0.599)
    bf.unexplained_at_weight_only = 0.328
    assert ident.rival_p_value(bf, bf.weight_only) == pytest.approx(0.00288, rel=1e-2)
    assert ident.weight_only_rejected(bf, bf.weight_only)
    with caplog.at_level(logging.INFO, logger="ishm.identification.judge"):
        assert ident.model_dependence(bf, 0.075, (5.0, 25.0), 0.025) == (0.075, None)
    assert ("the weight-only fit's 11.45 Hz is no second reading of the estimate's 13.32 Hz: with the dynamic loads "
            "a bridge there explains the residual significantly less (p = 0.0029)") in caplog.text
    # above the estimate as below it
    bf = _fits(11.45, 13.32, at_weight_only=0.599)
    assert ident.weight_only_rejected(bf, bf.weight_only)
    # the better of the two bridges counts: the estimate's damping and place leaving 30.0 % (p = 0.79), half the
    # difference joins and the answer is refused
    bf.profile = np.full(2, 0.300)
    assert not ident.weight_only_rejected(bf, bf.weight_only)
    unc, reason = ident.model_dependence(bf, 0.075, (5.0, 25.0), 0.025)
    assert unc == pytest.approx(np.hypot(0.075, 0.935), rel=1e-12) and "depends on the model" in reason
    # without the weight-only fit's own bridge computed, the profile alone decides
    bf = _fits(13.32, 11.45, at_weight_only=0.599)
    assert ident.weight_only_rejected(bf, bf.weight_only)
    # within 10 % of the estimate (where the distinctness test looks for no rival) the difference is the models'
    # doubt however clearly the dynamic loads' model tells the two apart: 12.20 Hz (8.4 % away) joins
    bf = _fits(13.32, 12.20, at_weight_only=0.599)
    assert not ident.weight_only_rejected(bf, bf.weight_only)
    unc, reason = ident.model_dependence(bf, 0.075, (5.0, 25.0), 0.025)
    assert unc == pytest.approx(np.hypot(0.075, 0.56), rel=1e-12) and "depends on the model" in reason
    # a moving-mass fit carrying the loaded fit's difference carries nothing when the loaded fit rejects it
    loaded = _fits(13.32, 11.45, at_weight_only=0.599)
    assert ident.model_dependence(_fits(13.50, None), 0.10, (5.0, 25.0), 0.025, loaded=loaded) == (0.10, None)


@pytest.mark.slow
def test_a_field_campaign_the_weight_alone_put_14_percent_low_is_answered():
    # the field tier's campaign #4 of benchmarks/identify_offgrid.py --n 12 --tier field: 12.4 m, n1 13.30 Hz, the
    # Shinkansen on FRA class 6 track, 4 runs at 250 Hz with out-of-round wheels, payload, per-run trainsets and a
    # wheel roughness new in every run.  The weight alone puts the bridge at 11.45 Hz (-14 %), which the dynamic
    # loads' model rejects (p = 0.003): the default answers +1.1 % +- 1.2 % of n1 (measured), within 2 % and
    # inside its 2-sigma interval; refused before, for the load models' difference
    offgrid = benchmark_module("identify_offgrid")
    spec = offgrid.draw(1, 4)
    assert abs(spec["span_m"] - 12.41) < 0.01 and spec["train"] == "shinkansen-8"
    r = identify(offgrid.crossings_of(spec, offgrid.FIELD), train_model=offgrid.train_source(spec["train"]))
    assert r.frequency_hz is not None, r.reason
    n1 = spec["n1_hz"]
    assert abs(r.frequency_hz / n1 - 1) < 0.02 and abs(r.frequency_hz - n1) <= 2 * r.uncertainty_hz


def test_an_estimate_the_axles_weight_does_not_explain_is_refused():
    # a campaign of the history benchmark (4 runs, three at 94-96 km/h): the dynamic loads' fit put the bridge at
    # 4.48 Hz for 6.07 Hz, where the same bridge driven by the weight alone explained 7 % of the residual: with 14
    # parameters and 216 samples F = (0.07/14)/(0.93/202) = 1.09, p = 0.37 against no bridge at all: refused
    from types import SimpleNamespace

    from scipy.special import fdtrc

    from ishm.identification import refusals

    weight_only = SimpleNamespace(n_parameters=12, dof=216.0, frequency_hz=5.92, frequencies_hz=np.array([4.48, 6.0]),
                                  profile=np.array([0.93, 0.87]))
    reason = refusals.weight_explains_nothing(SimpleNamespace(frequency_hz=4.48, weight_only=weight_only,
                                                              weight_unexplained=0.93))
    expected = fdtrc(14, 202, (0.07 / 14) / (0.93 / 202))
    assert expected > refusals.DISTINCT_LEVEL
    assert reason.startswith("the axles' weight does not explain the estimate: a bridge at 4.48 Hz explains")
    assert f"explains 7 % of it (p = {expected:.2f} against no bridge)" in reason and "best at 5.92 Hz" in reason
    # the better of the two bridges counts: the weight-only fit's own at 4.48 Hz leaves 0.93 on its profile too
    reason = refusals.weight_explains_nothing(SimpleNamespace(frequency_hz=4.48, weight_only=weight_only,
                                                              weight_unexplained=0.97))
    assert f"explains 7 % of it (p = {expected:.2f} against no bridge)" in reason
    # where the weight explains a quarter of the residual (F = 4.8, p ~ 1e-7), or all of it, the estimate stands
    for unexplained in (0.75, 0.0):
        assert refusals.weight_explains_nothing(SimpleNamespace(frequency_hz=4.48, weight_only=weight_only,
                                                                weight_unexplained=unexplained)) is None
    # without a weight-only fit there is nothing to test
    assert refusals.weight_explains_nothing(SimpleNamespace(frequency_hz=4.48, weight_only=None,
                                                            weight_unexplained=float("nan"))) is None


@pytest.mark.slow
@pytest.mark.parametrize("day, f_true_hz", [(111, 6.067), (204, 5.790)])
def test_history_campaigns_the_dynamic_loads_alone_explain_are_refused(tmp_path, day, f_true_hz):
    # two campaigns of benchmarks/history_year.py (B2-20m, 4 runs, three of them at one speed, the bridge
    # near the bogies' own mode): with the noise weighing the dynamic loads' fit put the bridge 26 % low
    # (4.48 and 4.28 Hz) with a stated 2 %, where the axles' weight alone explains 7 % and 1 % of the
    # residual.  They are refused, for that; the weight-only fit is near the truth (5.92 and 5.94 Hz)
    import argparse
    from pathlib import Path

    from ishm.io import read_crossing

    bench = benchmark_module("history_year")
    args = argparse.Namespace(days=365, every=3, runs=(4, 8), damage_day=240, seed=1, data=tmp_path)
    times, temps = bench.temperature_series(args.days, args.seed)
    spec = next(s for s in bench.campaign_specs(args, times, temps) if s["bridge"] == "B2-20m" and s["day"] == day)
    assert spec["f_hz"] == pytest.approx(f_true_hz, abs=5e-4)
    bench.simulate_campaign(spec)
    r = identify([read_crossing(p) for p in sorted(Path(spec["folder"]).glob("*.npz"))])
    assert r.frequency_hz is None, (r.frequency_hz, r.uncertainty_hz)
    assert r.reason.startswith("the axles' weight does not explain the estimate"), r.reason


@pytest.mark.slow
def test_the_moving_mass_fit_is_not_confidently_wrong_where_the_load_models_disagreed():
    # a campaign of benchmarks/identify_offgrid.py --seed 2 (#25): 26.8 m, n1 4.53 Hz, 9.3 t/m, the regional
    # EMU, 6 runs.  The loaded fit refused: 3.91 Hz with the axles' dynamic loads, 4.49 Hz with their weight
    # alone (the loaded reference is 4.46 Hz).  Given the deck's mass the moving-mass fit answered 3.98 Hz,
    # -12.2 % of n1, stated +-0.7 %, before it checked its own weight-only fit; then it was refused too.
    # With the bogies' geometric filter out of the dynamic loads' stand-in the loaded fit answers 4.36 Hz
    # (-3.7 %, stated 1.7 %) and, given the deck's mass, the unloaded answer is -4.1 %, stated 2.1 %: off,
    # but inside its 2-sigma interval
    offgrid = benchmark_module("identify_offgrid")
    spec = offgrid.draw(2, 25)
    assert abs(spec["span_m"] - 26.82) < 0.01 and spec["train"] == "regional-4"
    crossings = offgrid.crossings_of(spec)
    r = identify(crossings, bridge_mass_kg_m=spec["mu_kg_m"])
    n1 = spec["n1_hz"]
    assert r.frequency_hz is None or abs(r.frequency_hz - n1) <= 2 * r.uncertainty_hz, (r.frequency_hz, r.uncertainty_hz)


@pytest.mark.slow
def test_the_weighed_moving_mass_fit_carries_the_loaded_fits_load_model_term(monkeypatch):
    # the benchmark's seed-1 campaign on 8 m (mid level, the articulated train, german-low track): the loaded
    # frequency swings by more than 1 % over the passage, so the default's unloaded n1 (the bridge weighed) is
    # the moving-mass fit's, given the loaded fit's bridge response: it has no weight-only fit of its own and
    # takes the loaded fit's load-model difference.  Measured: +0.5 % of n1, stated 1.2 %
    import ishm.identification.judge as ident

    bench = benchmark_module()
    spec = next(c for c in bench.campaign_grid("default") if c["kind"] == "bridge" and c["span_m"] == 8.0
                and c["level"] == "mid" and c["train"] == "articulated-004")
    crossings, _ = bench.simulate_campaign(spec, 1, 500.0, 2)
    calls, checked = [], ident.model_dependence
    monkeypatch.setattr(ident, "model_dependence", lambda bf, *a, **k: calls.append((bf, k)) or checked(bf, *a, **k))
    r = identify(crossings)
    assert r.unloaded_method == "moving-mass fit" and r.frequency_hz == r.unloaded_hz, r.unloaded_reason
    (loaded_fit, first), (moving, second) = calls
    assert first.get("loaded") is None and loaded_fit.weight_only is not None
    assert moving.weight_only is None and second["loaded"] is loaded_fit
    n1 = spec["n1_hz"]
    assert abs(r.frequency_hz / n1 - 1) < 0.02 and abs(r.frequency_hz - n1) <= 2 * r.uncertainty_hz
