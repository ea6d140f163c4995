"""The cross-run cancellation puts every sample where the speed profile says the train was.

Synthetic crossings whose bogie channels are a known function of position (a "track" f(x)
under each bogie's first axle): read back on the position grid, each train mean must be f,
whether the train ran at constant speed or braked, and a profile whose positions are all
stretched by a scale error (an odometer 1 % long) is undone by the refined speed.
"""

import numpy as np
import pytest

from ishm.crossing import Channel, Crossing, SpeedProfile, TrainGeometry
from ishm.crossrun import refine_speed, run_times_s, sample_index, train_mean

FS_HZ = 500.0
AXLES_M = [0.0, 2.5, 17.5, 20.0, 35.0, 37.5]
GEOMETRY = TrainGeometry(AXLES_M, (1, 1, 2, 2, 3, 3), bogie_spacing_m=17.5, name="three bogies")
FIRST_AXLE_M = {1: 0.0, 2: 17.5, 3: 35.0}


def track(x_m):
    """A smooth 'track response' of position, m/s² (wavelengths 3-40 m)."""
    x = np.asarray(x_m, dtype=float)
    return np.sin(2 * np.pi * x / 40.0) + 0.5 * np.sin(2 * np.pi * x / 7.3 + 1.0) + 0.2 * np.cos(2 * np.pi * x / 3.1)


def _crossing(times_s, leading_m, speed_kmh, profile=None, entry_time_s=None):
    channels = [Channel(f"b{b}", "bogie", b) for b in (1, 2, 3)]
    data = np.stack([track(leading_m - FIRST_AXLE_M[b]) for b in (1, 2, 3)], axis=1)
    return Crossing(data, FS_HZ, channels, t0_s=float(times_s[0]), speed_kmh=speed_kmh, entry_time_s=entry_time_s,
                    span_m=15.0, train=GEOMETRY, speed_profile=profile)


def braking_crossing(scale=1.0):
    """From 30 m/s at -1.5 m/s² (reaching the bridge at 4 s); the profile's positions times ``scale``."""
    t = np.arange(0.0, 12.0, 1.0 / FS_HZ)
    v0, a, t_entry = 30.0, -1.5, 4.0
    lead = v0 * (t - t_entry) + 0.5 * a * ((t - 0.0) ** 2 - t_entry ** 2)
    knots = np.arange(0.0, 12.0 + 1e-9, 0.5)
    x_knots = v0 * (knots - t_entry) + 0.5 * a * (knots ** 2 - t_entry ** 2)
    profile = SpeedProfile(knots, scale * x_knots, scale * (v0 + a * knots))
    mean_kmh = 3.6 * float(np.mean(v0 + a * t[(lead >= 0) & (lead <= 15.0 + 37.5)]))
    return _crossing(t, lead, mean_kmh * scale, profile)


def test_a_braking_run_is_read_at_its_positions():
    c = braking_crossing()
    x = np.arange(-40.0, 120.0, 0.1)
    mean = train_mean(c, c.speed_m_s, c.entry_time_s, x)
    ok = np.isfinite(mean)
    assert ok.sum() > 0.9 * x.size
    # linear interpolation between samples 2-6 cm apart: the smallest wavelength 3.1 m is read to 0.1 %
    np.testing.assert_allclose(mean[ok], track(x[ok]), atol=2e-3)
    # the same function at constant speed, as before
    t = np.arange(0.0, 8.0, 1.0 / FS_HZ)
    const = _crossing(t, 25.0 * (t - 3.0), 90.0, entry_time_s=3.0)
    m2 = train_mean(const, const.speed_m_s, const.entry_time_s, x)
    ok2 = np.isfinite(m2)
    np.testing.assert_allclose(m2[ok2], track(x[ok2]), atol=2e-3)


def test_times_of_positions_follow_the_profile():
    c = braking_crossing()
    x = np.array([0.0, 10.0, 40.0])
    # x = 30(t - 4) - 0.75(t² - 16) solved for t
    expected = 20.0 - np.sqrt(400.0 - (x + 120.0 - 12.0) / 0.75)
    np.testing.assert_allclose(run_times_s(c, c.speed_m_s, c.entry_time_s, x), expected, atol=1e-6)
    # an entry shifted by 0.1 s at the frame's speed puts every position 0.1·v further on
    shifted = sample_index(c, c.speed_m_s, c.entry_time_s + 0.1, x)
    np.testing.assert_allclose(shifted, sample_index(c, c.speed_m_s, c.entry_time_s, x + 0.1 * c.speed_m_s))
    assert np.isnan(sample_index(c, c.speed_m_s, c.entry_time_s, np.array([1e4])))[0]


@pytest.mark.parametrize("scale", [1.01, 0.99])
def test_a_scale_error_of_the_profile_is_undone_by_the_refined_speed(scale):
    c = braking_crossing(scale)
    x = np.arange(-50.0, -5.0, 0.05)
    v, share = refine_speed(c, x)
    # the refined speed scales the reported positions by v / v_reported = 1 / scale
    assert abs(v / c.speed_m_s * scale - 1.0) < 5e-4
    assert share > 0.99


def test_the_modal_response_on_steps_that_change_is_the_sum_of_impulse_responses():
    from ishm.bridgefit.response import modal_response

    rng = np.random.default_rng(3)
    steps = 0.004 * (1.0 + 0.3 * np.sin(np.linspace(0.0, 3.0, 300)))[None, :].repeat(2, axis=0)
    loads = rng.standard_normal((2, 300))
    f_hz, zeta = np.array([4.0, 7.5]), 0.02
    q = modal_response(loads, steps, f_hz, zeta)
    t = np.cumsum(steps, axis=1)                    # sample n at the sum of the steps up to it
    for i, f in enumerate(f_hz):
        w = 2 * np.pi * f
        wd = w * np.sqrt(1 - zeta ** 2)
        lag = t[:, :, None] - t[:, None, :]                       # (run, n, m)
        h = np.where(lag >= 0, np.exp(-zeta * w * lag) * np.sin(wd * np.maximum(lag, 0)) / wd, 0.0)
        expected = np.einsum("knm,km->kn", h, steps * loads)
        np.testing.assert_allclose(q[i], expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    # steps that do not change give the constant-step response
    same = modal_response(loads, np.full((2, 300), 0.004), f_hz, zeta)
    np.testing.assert_allclose(same, modal_response(loads, np.array([0.004, 0.004]), f_hz, zeta),
                               rtol=1e-9, atol=1e-12 * np.abs(same).max())


def _run(v0_m_s, a_m_s2, entry_error_m, scale, fs_hz=200.0):
    """A run over 150 m of approach, a 15 m bridge and 80 m of exit; its bogies read ``track`` at their
    first axle's position.  The profile is reported ``entry_error_m`` late and its positions times ``scale``."""
    t_entry = (np.sqrt(v0_m_s ** 2 + 2 * a_m_s2 * 150.0) - v0_m_s) / a_m_s2 if a_m_s2 else 150.0 / v0_m_s
    v_entry = v0_m_s + a_m_s2 * t_entry
    t_end = t_entry + (np.sqrt(v_entry ** 2 + 2 * a_m_s2 * 135.0) - v_entry) / a_m_s2 if a_m_s2 else \
        t_entry + 135.0 / v_entry
    t = np.arange(0.0, t_end, 1.0 / fs_hz)
    lead = v0_m_s * t + 0.5 * a_m_s2 * t ** 2 - 150.0            # true leading-axle position, m
    knots = np.linspace(0.0, t[-1], 40)
    x_k = v0_m_s * knots + 0.5 * a_m_s2 * knots ** 2 - 150.0 - entry_error_m
    profile = SpeedProfile(knots, scale * x_k, scale * (v0_m_s + a_m_s2 * knots))
    channels = [Channel(f"b{b}", "bogie", b) for b in (1, 2, 3)]
    data = np.stack([track(lead - FIRST_AXLE_M[b]) for b in (1, 2, 3)], axis=1)
    on = (lead >= 0) & (lead <= 15.0 + 37.5)
    return Crossing(data, fs_hz, channels, speed_kmh=3.6 * scale * float(np.mean((v0_m_s + a_m_s2 * t)[on])),
                    span_m=15.0, train=GEOMETRY, speed_profile=profile)


def test_runs_that_brake_differently_cancel_like_runs_at_constant_speed():
    from ishm.crossrun import cancel_track

    runs = [_run(25.0, 0.0, 0.0, 1.0), _run(35.0, -1.2, 3.0, 1.004), _run(30.0, 0.6, -2.0, 0.997),
            _run(40.0, -2.0, 1.0, 1.0)]
    cc = cancel_track(runs)
    # the reported frames are put right: the scale errors by the refined speeds, the entry errors
    # (less their mean, which no cross-run alignment can see) by the offsets
    np.testing.assert_allclose(cc.speed_correction, [0.0, 1 / 1.004 - 1, 1 / 0.997 - 1, 0.0], atol=3e-4)
    errors = np.array([0.0, 3.0, -2.0, 1.0])
    np.testing.assert_allclose(cc.offset_m, -(errors - errors.mean()), atol=0.05)     # the sign as in test_crossrun
    # every run reads the same function of position: nothing is left on the bridge
    x = cc.x_m
    on = (x >= cc.bridge_m[0]) & (x <= cc.bridge_m[1])
    assert np.nanmax(np.abs(cc.residual[:, on])) < 0.02 * np.nanstd(cc.mean[:, on])
