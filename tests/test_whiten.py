"""The residual's noise weighing of the bridge fit (ishm.bridgefit.whiten) against constructed floors."""

from types import SimpleNamespace

import numpy as np
import pytest

from ishm.bridgefit.whiten import MIN_CONTROL_SAMPLES, MODEL_ERROR_SHARE, floor_gains, noise_weights, passband

DX_M = 0.1
NFFT = 1024
REACH = 200          # samples either side: longer than any impulse response below needs


def _campaign(control_rows, n_bridge, speed_m_s=20.0, max_frequency_hz=None):
    """A stand-in for a CancelledCampaign: the control window first, then ``n_bridge`` samples of bridge."""
    n_run, n_control = control_rows.shape
    x = np.arange(n_control + n_bridge) * DX_M
    residual = np.concatenate([control_rows, np.zeros((n_run, n_bridge))], axis=1)
    return SimpleNamespace(x_m=x, residual=residual, control_m=(0.0, (n_control - 1) * DX_M),
                           speed_m_s=np.full(n_run, speed_m_s), max_frequency_hz=max_frequency_hz)


def _gains(control, bridge, reach=REACH, **campaign):
    return floor_gains(_campaign(control, bridge.shape[1], **campaign), np.arange(control.shape[0]), bridge,
                       NFFT, DX_M, reach)


def _band_noise(rng, n_run, n, band_cycles_per_m, level):
    """White noise of unit variance per sample, plus ``level``× more in a band of wavenumbers (cycles/m)."""
    white = rng.standard_normal((n_run, n))
    kappa = np.fft.rfftfreq(n, DX_M)
    spectrum = np.fft.rfft(rng.standard_normal((n_run, n)), axis=1)
    spectrum[:, (kappa < band_cycles_per_m[0]) | (kappa > band_cycles_per_m[1])] = 0.0
    band = np.fft.irfft(spectrum, n, axis=1)
    return white + np.sqrt(level) * band / band.std(axis=1, keepdims=True)


def test_a_white_floor_leaves_the_fit_as_it_is():
    rng = np.random.default_rng(1)
    gains, floor = _gains(rng.standard_normal((3, 400)), rng.standard_normal((3, 400)))
    assert gains.shape == (3, NFFT // 2 + 1)
    np.testing.assert_allclose(np.mean(gains ** 2, axis=1), 1.0, rtol=1e-12)     # normalised
    # a periodogram smoothed to ~4 degrees of freedom scatters by ~70 % rms, the gains by a quarter of it
    assert np.std(gains) < 0.25 and np.all((gains > 0.5) & (gains < 1.6))
    # unit variance per sample, weighed by gains drawn from the same periodogram (quieter bins weigh
    # more: a little below 1)
    assert np.all((floor > 0.6) & (floor < 1.05)), floor


def test_a_loud_band_of_the_floor_is_weighed_down_and_the_rest_kept():
    # white noise of unit power per bin plus 20x that variance in 1.5-2.5 cycles/m, a fifth of the
    # wavenumbers up to 5 cycles/m: 1 per bin outside the band, 101 in it, 21 on average.  The run shows
    # only its floor (mean 21 again), so the noise is F + 21 + 0.1·21 per bin and the gains² go as its
    # inverse: 1/124.1 in the band against 1/24.1 outside, 0.19 of it
    rng = np.random.default_rng(2)
    control = _band_noise(rng, 2, 600, (1.5, 2.5), 20.0)
    gains, _ = _gains(control, control.copy())
    kappa = np.fft.rfftfreq(NFFT, DX_M)
    loud = (kappa > 1.7) & (kappa < 2.3)
    quiet = (kappa > 3.0) & (kappa < 4.5)
    mean_floor = 0.8 * 1.0 + 0.2 * 101.0
    expected = (1.0 + (1.0 + MODEL_ERROR_SHARE) * mean_floor) / (101.0 + (1.0 + MODEL_ERROR_SHARE) * mean_floor)
    ratio = np.mean(gains[:, loud] ** 2) / np.mean(gains[:, quiet] ** 2)
    assert abs(ratio / expected - 1.0) < 0.3, (ratio, expected)


def test_a_floor_small_against_the_bridge_weighs_nothing():
    # smooth rails: the control window holds 1e-5 of what the run shows on the bridge, shaped however;
    # the model's error (a share of the bridge's power) is the noise, and it is flat
    rng = np.random.default_rng(3)
    control = 3e-3 * _band_noise(rng, 2, 600, (1.5, 2.5), 20.0)
    gains, floor = _gains(control, rng.standard_normal((2, 600)))
    assert np.max(np.abs(gains - 1.0)) < 0.02
    assert np.all(floor < 1e-3)


def test_the_weighing_reaches_no_farther_than_its_reach():
    # the gains' impulse response (a zero-phase filter) is zero beyond the reach, so a fitted sample is
    # weighed with samples of the modelled stretch only; the taper keeps the gains positive
    rng = np.random.default_rng(5)
    control = _band_noise(rng, 2, 600, (1.0, 1.2), 200.0)           # a narrow, loud band: a long response
    for reach in (10, 50):
        gains, _ = _gains(control, control.copy(), reach=reach)
        response = np.fft.irfft(gains, NFFT, axis=1)
        lag = np.minimum(np.arange(NFFT), NFFT - np.arange(NFFT))
        assert np.max(np.abs(response[:, lag > reach])) < 1e-12 * np.max(np.abs(response))
        assert np.all(gains > 0)
    # a shorter reach weighs the loud band down less sharply
    narrow = (np.fft.rfftfreq(NFFT, DX_M) > 1.05) & (np.fft.rfftfreq(NFFT, DX_M) < 1.15)
    short, _ = _gains(control, control.copy(), reach=10)
    long, _ = _gains(control, control.copy(), reach=REACH)
    assert np.mean(long[:, narrow]) < np.mean(short[:, narrow])


def test_the_floor_once_weighed_is_the_controls_power_through_the_gains():
    rng = np.random.default_rng(4)
    control = _band_noise(rng, 2, 500, (1.0, 2.0), 5.0)
    gains, floor = _gains(control, rng.standard_normal((2, 500)))
    weighed = np.fft.irfft(np.fft.rfft(control, NFFT, axis=1) * gains, NFFT, axis=1)[:, :500]
    # the weighed control's power per sample: the floor it reports, within the periodogram's scatter
    np.testing.assert_allclose(floor, np.mean(weighed[:, 50:-50] ** 2, axis=1), rtol=0.3)


def test_the_means_and_the_normalisation_are_over_the_passband():
    # low-passed at 40 Hz, a run at 20 m/s holds nothing above 2 cycles/m: those empty bins do not dilute
    # the floor's mean, and the gains have a mean square of 1 below it
    rng = np.random.default_rng(6)
    kappa = np.fft.rfftfreq(600, DX_M)
    spectrum = np.fft.rfft(rng.standard_normal((2, 600)), axis=1)
    spectrum[:, kappa > 2.0] = 0.0
    control = np.fft.irfft(spectrum, 600, axis=1)
    band = passband(_campaign(control, 600, max_frequency_hz=40.0), np.arange(2), NFFT, DX_M)
    assert np.array_equal(band[0], np.fft.rfftfreq(NFFT, DX_M) <= 2.0)
    gains, _ = _gains(control, control.copy(), max_frequency_hz=40.0)
    np.testing.assert_allclose(np.mean(gains[:, band[0]] ** 2, axis=1), 1.0, rtol=1e-12)
    inside = np.fft.rfftfreq(NFFT, DX_M) < 1.8
    assert np.std(gains[:, inside]) < 0.25                          # a white floor within it: nearly flat
    assert passband(_campaign(control, 600), np.arange(2), NFFT, DX_M).all()     # no low-pass: every bin


def test_missing_control_samples_are_left_out_and_too_few_weigh_nothing():
    rng = np.random.default_rng(7)
    control = rng.standard_normal((2, 400))
    full, full_floor = _gains(control, control.copy())
    gappy = control.copy()
    gappy[0, :40] = np.nan                                          # a tenth of the window missing
    gains, floor = _gains(gappy, control.copy())
    assert np.all(np.isfinite(gains)) and floor[0] == pytest.approx(full_floor[0], rel=0.3)
    sparse = np.full((2, 400), np.nan)
    sparse[:, :MIN_CONTROL_SAMPLES - 1] = 1.0
    assert _gains(sparse, control.copy()) == (None, None)


def test_without_a_control_window_nothing_is_weighed():
    c = SimpleNamespace(x_m=np.arange(100) * DX_M, residual=np.zeros((2, 100)), control_m=None)
    assert floor_gains(c, np.arange(2), np.zeros((2, 50)), NFFT, DX_M, REACH) == (None, None)


def test_runs_count_by_their_noise_and_equally_without_a_floor():
    power = np.array([4.0, 1.0, 0.0, 9.0])
    # no floor: the model's error alone, a share of each run's power: every run counts equally
    w = noise_weights(power, None)
    np.testing.assert_allclose(w[[0, 1, 3]] * power[[0, 1, 3]], 1.0 / MODEL_ERROR_SHARE)
    # a floor of 1 in every run: 1 + share·(power - 1); a run at its floor counts by the floor alone,
    # and a run without residual on the bridge not at all
    w = noise_weights(power, np.ones(4))
    np.testing.assert_allclose(w, [1 / (1 + 3 * MODEL_ERROR_SHARE), 1.0, 0.0, 1 / (1 + 8 * MODEL_ERROR_SHARE)])
    assert noise_weights(np.zeros(2), None).tolist() == [0.0, 0.0]
    # a run far above its floor counts by its share of the model's error, as without a floor
    assert noise_weights(np.array([1e6]), np.array([1.0]))[0] * 1e6 == pytest.approx(1 / MODEL_ERROR_SHARE, rel=1e-4)
