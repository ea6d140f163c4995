"""Temperature compensation and change detection (ishm.history.compensate, ishm.history.detect).

Synthetic histories with a known temperature law, scatter and step: the fit must recover the
law within its stated uncertainty, and the CUSUM must keep its stated false-alarm rate and flag
a step of known size.
"""

import datetime as dt

import numpy as np
import pytest

from ishm.errors import ParameterError
from ishm.history import (HistoryRecord, arl_markov, arl_siegmund, design_cusum, detect_change, fit_compensation)
from ishm.history.detect import cusum, log_arl_siegmund
from ishm.history.monitor import reference_period
from ishm.refers_to import UNLOADED

T0 = dt.datetime(2024, 1, 1, 8, 0, tzinfo=dt.timezone.utc)
F0, ALPHA, BETA, TAU = 5.0, -0.003, -0.02, 0.006      # Hz, 1/°C, 1/°C, Hz


def law(t_c):
    return F0 * (1 + ALPHA * (t_c - 10.0) + (BETA - ALPHA) * np.minimum(t_c, 0.0))


def history(n, seed, *, step_at=None, step_rel=0.0, tau=TAU):
    rng = np.random.default_rng(seed)
    t = rng.uniform(-10.0, 25.0, n)
    u = rng.uniform(0.005, 0.015, n)
    f = law(t) + rng.normal(0.0, np.hypot(u, tau))
    if step_at is not None:
        f[step_at:] *= 1 + step_rel
    return [HistoryRecord("B", T0 + dt.timedelta(days=i), T0 + dt.timedelta(days=i, hours=1), float(f[i]), float(u[i]),
                          None, UNLOADED, "cross-run-model", "test", 5, 5, 5, temperature_c=float(t[i]),
                          temperature_from="test") for i in range(n)]


REFERENCE = (T0, T0 + dt.timedelta(days=399))


def test_the_fit_recovers_alpha_beta_and_f0_within_their_stated_uncertainty():
    comp = fit_compensation(history(400, 1), "B", REFERENCE)
    co = comp.coefficients
    for name, truth in (("f0_hz", F0), ("alpha_per_c", ALPHA), ("beta_per_c", BETA)):
        value, u = co[name]
        assert abs(value - truth) < 3 * u, (name, value, u, truth)
    assert co["alpha_per_c"][1] < 0.1 * abs(ALPHA)           # and the uncertainty is informative
    assert abs(comp.tau_hz - TAU) < 0.3 * TAU                  # the extra scatter is found


def test_without_extra_scatter_tau_is_near_zero_and_residuals_are_standard_normal():
    records = history(400, 2, tau=0.0)
    comp = fit_compensation(records, "B", REFERENCE)
    assert comp.tau_hz < 0.003
    z = comp.residuals(records).z
    assert abs(np.mean(z)) < 0.15 and abs(np.std(z) - 1.0) < 0.1


def test_a_fitted_knee_is_found_near_zero():
    comp = fit_compensation(history(600, 3), "B", (T0, T0 + dt.timedelta(days=599)), knee_c="fit")
    assert abs(comp.knee_c) <= max(3 * comp.knee_uncertainty_c, 0.5)


def test_no_reference_answers_below_the_knee_means_no_freezing_branch_and_says_so():
    records = [r for r in history(200, 4) if r.temperature_c > 1.0]
    comp = fit_compensation(records, "B", REFERENCE)
    assert comp.coefficients["beta_per_c"] == (None, None)
    assert any("no freezing branch" in n for n in comp.notes)


def test_a_reference_period_all_below_the_knee_is_refused():
    records = [r for r in history(200, 8) if r.temperature_c < -0.5]
    with pytest.raises(ParameterError, match="at or above the knee"):
        fit_compensation(records, "B", REFERENCE)


def test_too_few_reference_answers_are_refused():
    with pytest.raises(ParameterError, match="at least 6"):
        fit_compensation(history(5, 5), "B", REFERENCE)


@pytest.mark.parametrize("arl0, k", [(100.0, 0.5), (500.0, 0.5), (200.0, 0.25)])
def test_siegmund_and_markov_chain_arls_agree(arl0, k):
    d = design_cusum(arl0, shift_sigma=2 * k)
    assert abs(arl_markov(d.h, d.k) / arl0 - 1.0) < 0.03
    assert arl_siegmund(d.h, d.k) == pytest.approx(arl0, rel=1e-6)


@pytest.mark.parametrize("side", ["down", "both"])
def test_the_false_alarm_rate_on_in_control_residuals_matches_the_stated_arl(side):
    design = design_cusum(100.0, side=side)
    z = np.random.default_rng(11).standard_normal(200_000)
    runs, start, s_lo, s_up = [], 0, 0.0, 0.0
    for i, v in enumerate(z):                    # restarted after each alarm: run lengths
        s_lo, s_up = max(0.0, s_lo - v - design.k), max(0.0, s_up + v - design.k)
        if s_lo > design.h or (side == "both" and s_up > design.h):
            runs.append(i - start + 1)
            start, s_lo, s_up = i + 1, 0.0, 0.0
    # about 2000 run lengths: the mean's standard error is about 2.2 %
    assert abs(np.mean(runs) / 100.0 - 1.0) < 0.08, np.mean(runs)


def test_a_step_of_known_size_is_detected_soon_with_its_size_within_tolerance():
    step_at, step = 250, -0.02
    records = history(400, 6, step_at=step_at, step_rel=step)
    comp = fit_compensation(records, "B", (T0, T0 + dt.timedelta(days=120)))
    res = comp.residuals(records)
    design = design_cusum(3650.0)
    det = detect_change(res, design, f0_hz=comp.coefficients["f0_hz"][0])
    (alert,) = det.alerts
    assert alert.direction == "drop"
    assert 0 <= alert.alarm_index - step_at <= 5                # within five campaigns of the change
    assert abs(alert.start_index - step_at) <= 3
    assert abs(alert.size_rel - step) < max(3 * alert.size_rel_uncertainty, 0.002), alert.describe()
    assert alert.n_after == 400 - alert.start_index


def test_no_alert_on_an_unchanged_bridge():
    records = history(400, 7)
    comp = fit_compensation(records, "B", (T0, T0 + dt.timedelta(days=120)))
    det = detect_change(comp.residuals(records), design_cusum(3650.0, side="both"), f0_hz=F0)
    assert det.alerts == ()


def test_cusum_follows_its_recursion():
    lo, up = cusum([1.0, -2.0, -1.0, 3.0], 0.5)
    assert list(lo) == [0.0, 1.5, 2.0, 0.0] and list(up) == [0.5, 0.0, 0.0, 2.5]


def test_bad_designs_are_refused():
    with pytest.raises(ParameterError, match="ARL0"):
        design_cusum(2.0)
    with pytest.raises(ParameterError, match="side"):
        design_cusum(100.0, side="sideways")


@pytest.mark.parametrize("arl0, shift", [(1e7, 0.01), (1e300, 1.0), (float("nan"), 1.0), (float("inf"), 1.0),
                                         (100.0, 10.0), (100.0, 0.0), (100.0, -1.0), (100.0, float("nan")),
                                         (100.0, float("inf"))])
def test_an_arl0_or_shift_out_of_range_is_refused(arl0, shift):
    with pytest.raises(ParameterError, match="ARL0|shift"):
        design_cusum(arl0, shift_sigma=shift)


def test_an_arl0_no_threshold_reaches_is_refused():
    # k = 3: at h = 0 Siegmund's ARL is already (e^7 - 8)/18 ≈ 60 campaigns, above the 10 asked for
    with pytest.raises(ParameterError, match="no CUSUM threshold reaches an ARL0 of 10"):
        design_cusum(10.0, shift_sigma=6.0)


def test_siegmunds_arl_is_overflow_safe_and_exact_at_the_extremes():
    k, h = 5.0, 1000.0
    b = h + 1.166
    assert arl_siegmund(h, k) == np.inf                                 # beyond the float range, said so
    assert log_arl_siegmund(h, k) == pytest.approx(2 * k * b - np.log(2 * k * k), rel=1e-12)
    assert arl_siegmund(3.0, 1e-7) == pytest.approx((3.0 + 1.166) ** 2, rel=1e-6)   # Δ → 0: b²
    x = 2 * 0.5 * (4.0 + 1.166)
    assert arl_siegmund(4.0, 0.5) == pytest.approx((np.exp(x) - x - 1) / 0.5, rel=1e-12)


@pytest.mark.parametrize("arl0, shift", [(1e6, 0.01), (1e6, 1.0), (10.0, 0.1), (3652.5, 6.0)])
def test_designs_at_the_edges_of_the_ranges_reach_their_arl0(arl0, shift):
    d = design_cusum(arl0, shift_sigma=shift)
    assert arl_siegmund(d.h, d.k) == pytest.approx(arl0, rel=1e-9)
    assert d.h >= 0 and np.isfinite(d.arl0_markov) and np.isfinite(d.arl_at_shift)


@pytest.mark.parametrize("t0, knee", [(float("nan"), 0.0), (float("inf"), 0.0), (10.0, float("nan")),
                                      (10.0, float("-inf")), ("ten", 0.0)])
def test_t0_and_knee_must_be_finite(t0, knee):
    with pytest.raises(ParameterError, match="must be a finite temperature"):
        fit_compensation(history(50, 9), "B", REFERENCE, t0_c=t0, knee_c=knee)


def test_a_fitted_knee_lies_on_the_tenth_of_a_degree_grid_and_prints_with_one_decimal():
    comp = fit_compensation(history(600, 3), "B", (T0, T0 + dt.timedelta(days=599)), knee_c="fit")
    assert comp.knee_c == round(comp.knee_c, 1)                          # exactly a tenth, no -1.8e-14
    text = comp.summary()
    assert f"knee at {comp.knee_c:.1f} °C (fitted" in text and "e-" not in text


def test_a_date_only_reference_end_includes_that_days_campaigns():
    records = history(40, 10)                          # one campaign a day at 08:00 from 2024-01-01
    comp = fit_compensation(records, "B", ("2024-01-01", "2024-01-20"))
    assert comp.n_reference == 20                      # 1 to 20 January, both included
    (start, end), how = reference_period(records, "B", ("2024-01-01", "2024-01-20"))
    assert end == dt.datetime(2024, 1, 20, 23, 59, 59, 999999, tzinfo=dt.timezone.utc) and how == "given"
    comp = fit_compensation(records, "B", ("2024-01-01", "2024-01-20T08:00:00Z"))
    assert comp.n_reference == 20                      # a time is taken as given, ends included


def _cold_then_warm(seed, n_before=100, n_after=60, step_rel=-0.02):
    """A reference period in the cold (−8 to 12 °C), then a step and campaigns in the warm (12-25 °C)."""
    rng = np.random.default_rng([seed, 11])
    t = np.concatenate([rng.uniform(-8.0, 12.0, n_before), rng.uniform(12.0, 25.0, n_after)])
    u = rng.uniform(0.005, 0.015, t.size)
    truth = law(t) * np.where(np.arange(t.size) >= n_before, 1.0 + step_rel, 1.0)
    f = truth + rng.normal(0.0, np.hypot(u, TAU))
    records = [HistoryRecord("B", T0 + dt.timedelta(days=i), T0 + dt.timedelta(days=i, hours=1), float(f[i]),
                             float(u[i]), None, UNLOADED, "cross-run-model", "test", 5, 5, 5,
                             temperature_c=float(t[i]), temperature_from="test") for i in range(t.size)]
    return records, law(t[n_before:]) * step_rel


def test_a_change_sizes_uncertainty_carries_the_temperature_models_shared_error():
    # fitted in the cold and applied in the warm, the model's error (its α) is the same in every
    # residual after the step: the stated uncertainty of the size must cover the truth as often as
    # it says (300 histories: the standardised error's std within 0.85-1.2, 2σ coverage >= 90 %);
    # averaged as if independent, the model's part would shrink with the campaigns and the error's
    # std be 2.6 (measured: 1.04 and 95 % with the shared part, 2.6 and 58 % without)
    from ishm.history.detect import change_size

    z, z_independent = [], []
    for seed in range(300):
        records, step_hz = _cold_then_warm(seed)
        comp = fit_compensation(records, "B", (T0, T0 + dt.timedelta(days=99, hours=12)))
        res = comp.residuals(records)
        size, u = change_size(res, 100)
        w = 1.0 / res.u_hz[100:] ** 2
        truth = float(np.sum(w * step_hz) / np.sum(w))
        z.append((size - truth) / u)
        before, after = res.u_hz[:100], res.u_hz[100:]
        z_independent.append((size - truth) / np.hypot(1 / np.sqrt(np.sum(after**-2)), 1 / np.sqrt(np.sum(before**-2))))
    z, z_independent = np.array(z), np.array(z_independent)
    assert 0.85 < np.std(z) < 1.2 and np.mean(np.abs(z) <= 2.0) >= 0.9, (np.std(z), np.mean(np.abs(z) <= 2))
    assert np.std(z_independent) > 2.0


def test_a_change_size_needs_its_start_among_the_campaigns():
    from ishm.history.detect import change_size

    records, _ = _cold_then_warm(0, n_before=20, n_after=10)
    res = fit_compensation(records, "B", (T0, T0 + dt.timedelta(days=19, hours=12))).residuals(records)
    for start in (-1, 30):
        with pytest.raises(ParameterError, match="a change's start must be one of the 30 campaigns"):
            change_size(res, start)
