"""Tests of ishm.coherence against analytic truths: one run, and averaged across the runs of a campaign.

Every numerical assertion states its tolerance and why it is expected to
hold.  All randomness is seeded.  Campaign coherence: for ``b = a + n`` with
independent white ``a`` and ``n`` of equal variance the coherence is 1/2 at
every frequency; for independent signals about a fraction alpha of the bins
exceed the chance level.  A small simulated campaign (the session's
``demo_like``) checks that a bogie is coherent with the axle load on the
bridge at n1 and not on the approach.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import scipy.signal

import sim
from ishm.coherence import (
    DEFAULT_SEGMENTS,
    SEGMENTS_IN_SHORTEST,
    CoherenceResult,
    axle_excitation,
    campaign_coherence,
    channel_coherence,
    coherence_evidence,
    coherence_significance,
    default_nperseg,
    effective_segments,
    excitation_coherence,
    excitation_frequencies,
)
from ishm.crossing import Channel, Crossing, TrainGeometry
from ishm.errors import ParameterError
from ishm.spectral import amplitude_spectrum
from ishm.speeds import resonance_speeds
from ishm.windows import Window, bogie_window
from sim.simulate import SimulationSettings, simulate

FS_HZ = 1000.0


def noise_crossing(n: int, n_channels: int = 2, seed: int = 0, **meta) -> Crossing:
    data = np.random.default_rng(seed).standard_normal((n, n_channels))
    chans = tuple(Channel(f"c{i}") for i in range(n_channels))
    return Crossing(data, FS_HZ, chans, **meta)


def geometry_crossing(distances_m, *, fs_hz=200.0, speed_kmh=100.0, span_m=33.3, entry_time_s=1.0,
                      tail_s=2.0, bogies=()) -> Crossing:
    """A crossing with a zero channel and run metadata, long enough for every axle to cross."""
    geo = TrainGeometry(np.asarray(distances_m, float), axle_bogies=bogies)
    v = speed_kmh / 3.6
    n = int((entry_time_s + (geo.length_m + span_m) / v + tail_s) * fs_hz) + 1
    return Crossing(np.zeros((n, 1)), fs_hz, (Channel("z"),), speed_kmh=speed_kmh,
                    entry_time_s=entry_time_s, span_m=span_m, train=geo)


# ---------------------------------------------------------------------------
# significance and defaults
# ---------------------------------------------------------------------------
def test_significance_formula_and_effective_segments():
    # C_alpha = 1 - alpha^(1/(n-1)), exact.
    assert coherence_significance(11, 0.05) == pytest.approx(1 - 0.05 ** 0.1, rel=1e-15)
    assert coherence_significance(1.0) == 1.0
    # No overlap: segments independent, n_eff == K exactly.
    assert effective_segments(9, 256, 0) == 9.0
    # Hann, 50 % overlap: rho(1) = 1/6 (analytic for the periodic Hann window), rho(m>=2) = 0,
    # so n_eff = K / (1 + 2 (1 - 1/K) / 36).
    K = 7
    assert effective_segments(K, 256) == pytest.approx(K / (1 + 2 * (1 - 1 / K) / 36), rel=1e-12)
    with pytest.raises(ParameterError):
        coherence_significance(5, alpha=1.5)


def test_default_nperseg_short_window_gives_seven_segments():
    # A 1.3 s bogie window at 1 kHz (1301 samples): nperseg = 2 (1301 // 8) = 324, 7 Hann segments.
    geo_c = noise_crossing(4000, speed_kmh=100.0, entry_time_s=0.5, span_m=33.3,
                           train=TrainGeometry([0.0, 2.7], axle_bogies=(1, 1)))
    w = Window("on-bridge", 1.0, 2.3, 1)
    r = channel_coherence(geo_c, "c0", "c1", window=w)
    assert r.n_samples == 1301
    assert r.nperseg == default_nperseg(1301) == 324
    assert r.noverlap == 162
    for n in (64, 65, 1000, 1301, 12345, 99999):
        p = default_nperseg(n)
        assert (n - p) // (p - p // 2) + 1 == DEFAULT_SEGMENTS
    assert r.n_segments == DEFAULT_SEGMENTS
    assert r.start_s == pytest.approx(1.0) and r.end_s == pytest.approx(2.3)
    assert r.nfft == 324 and r.f_hz[1] == pytest.approx(FS_HZ / 324)
    # zero padding: finer grid, same segmentation and threshold
    rp = channel_coherence(geo_c, "c0", "c1", window=w, nfft=2048)
    assert rp.nfft == 2048 and rp.f_hz.size == 1025 and rp.n_segments == r.n_segments
    assert rp.significance == r.significance
    # a window from ishm.windows works directly
    bw = bogie_window(geo_c, 1)
    rb = channel_coherence(geo_c, "c0", "c1", window=bw)
    assert rb.window == bw and rb.n_segments == DEFAULT_SEGMENTS


# ---------------------------------------------------------------------------
# analytic truths
# ---------------------------------------------------------------------------
def test_self_coherence_is_one():
    c = noise_crossing(5000, 1, seed=3)
    r = channel_coherence(c, "c0", "c0")
    # |Pxx|^2 / (Pxx Pxx) = 1 up to rounding.
    np.testing.assert_allclose(r.coherence, 1.0, atol=1e-12)
    assert isinstance(r, CoherenceResult)
    assert np.all(r.significant)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_independent_noise_below_significance(seed):
    # Two independent white-noise channels.  Under zero true coherence, each bin
    # exceeds C_0.05 with probability 5 %; over 40 seeds we measured 4.8 %
    # (default 7 segments), 5.1 % (nperseg=256, 50 % overlap), 4.9 % (no overlap),
    # 5.0 % (75 % overlap).  Bins are correlated by the Hann window, so per record
    # the fraction scatters: assert <= 10 % of the bins (>= 90 % below the level).
    c = noise_crossing(20000, seed=seed)
    r = channel_coherence(c, "c0", "c1")
    assert r.n_segments == 7 and r.n_effective == pytest.approx(6.682, abs=1e-3)
    inner = r.significant[1:-1]
    assert inner.mean() <= 0.10
    # calibration: the threshold is not grossly conservative either (>= 1 % above)
    assert inner.mean() >= 0.01
    r256 = channel_coherence(c, "c0", "c1", nperseg=256)
    assert r256.significant[1:-1].mean() <= 0.12  # 129 bins only: larger scatter


def test_filtered_input_plus_noise_gives_snr_over_one_plus_snr():
    # y = h * x + n: C(f) = SNR/(1+SNR), SNR = |H(f)|^2 Sxx / Snn = |H|^2 / 0.3^2.
    # h is a centred (zero-delay) 21-tap FIR low-pass, 21 << nperseg = 256, so the
    # segment-misalignment bias is negligible.  K = 1561 segments (n_eff ~ 1479):
    # random error std ~ sqrt(2/n_eff) C (1-C) <= 0.01.  Tolerances: every bin of
    # the band 0.1 < C < 0.95 within 0.05 (measured max 0.030), mean error
    # within 0.005 (measured 0.001).
    rng = np.random.default_rng(7)
    n = 200_000
    x = rng.standard_normal(n)
    h = scipy.signal.firwin(21, 0.3)
    y = np.convolve(x, h, mode="same") + 0.3 * rng.standard_normal(n)
    c = Crossing(np.c_[x, y], FS_HZ, (Channel("x"), Channel("y")))
    r = channel_coherence(c, "x", "y", nperseg=256)
    _, H = scipy.signal.freqz(h, worN=r.f_hz, fs=FS_HZ)
    snr = np.abs(H) ** 2 / 0.3**2
    expected = snr / (1 + snr)
    band = (expected > 0.1) & (expected < 0.95)
    assert band.sum() > 40
    err = r.coherence[band] - expected[band]
    assert np.max(np.abs(err)) < 0.05
    assert abs(np.mean(err)) < 0.005


# ---------------------------------------------------------------------------
# axle excitation
# ---------------------------------------------------------------------------
def test_modal_load_single_axle_is_half_sine():
    c = geometry_crossing([0.0], fs_hz=500.0, speed_kmh=90.0, span_m=33.3, entry_time_s=0.7)
    t = c.times_s
    v, L, t_in = c.speed_m_s, c.span_m, 0.7
    e = axle_excitation(c)
    on = (t >= t_in) & (t <= t_in + L / v)
    np.testing.assert_allclose(e[on], np.sin(np.pi * v * (t[on] - t_in) / L), rtol=0, atol=1e-12)
    np.testing.assert_allclose(e[~on], 0.0, rtol=0, atol=1e-12)
    # mode 2: sin(2 pi x / L)
    e2 = axle_excitation(c, mode=2)
    np.testing.assert_allclose(e2[on], np.sin(2 * np.pi * v * (t[on] - t_in) / L), rtol=0, atol=1e-12)


def test_modal_load_several_axles_is_the_sum():
    d = [0.0, 2.7, 16.7, 19.4, 40.0]
    c = geometry_crossing(d, fs_hz=500.0)
    t, v, L = c.times_s, c.speed_m_s, c.span_m
    expected = np.zeros_like(t)
    for dj in d:
        tj = c.entry_time_s + dj / v
        x = v * (t - tj)
        expected += np.where((x >= 0) & (x <= L), np.sin(np.pi * x / L), 0.0)
    np.testing.assert_allclose(axle_excitation(c), expected, rtol=0, atol=1e-12)


def test_impulses_at_entry_and_midspan():
    d = [0.0, 2.7, 16.7, 19.4]
    c = geometry_crossing(d, fs_hz=500.0)
    t_in = c.axle_entry_times_s()
    e = axle_excitation(c, kind="impulses")
    assert e.sum() == len(d)
    np.testing.assert_array_equal(np.flatnonzero(e), np.rint((t_in - c.t0_s) * c.fs_hz).astype(int))
    em = axle_excitation(c, kind="impulses", at="midspan")
    t_mid = t_in + 0.5 * c.span_m / c.speed_m_s
    np.testing.assert_array_equal(np.flatnonzero(em), np.rint(t_mid * c.fs_hz).astype(int))
    np.testing.assert_array_equal(axle_excitation(c, kind="impulses", at=c.span_m / 2), em)


@pytest.mark.parametrize("kind", ["modal-load", "impulses"])
def test_excitation_spectrum_has_lines_at_multiples_of_v_over_s(kind):
    # 20 axles at s = 17.5 m, 100 km/h: lines at k v/s = 1.587 k Hz.  The half-sine
    # pulse of one axle (L/v = 1.2 s) has zeros at f L/v = 1.5, 2.5, ... which no
    # line k = 1..4 hits (f L/v = 1.90 k).  The strongest bin within +-0.3 v/s of
    # each line lies within one bin (fs/n = 0.056 Hz) of k v/s (measured <= 0.49 bin).
    s = 17.5
    c = geometry_crossing(np.arange(20) * s, fs_hz=200.0, speed_kmh=100.0)
    e = axle_excitation(c, kind=kind)
    f, A = amplitude_spectrum(e, c.fs_hz, window="boxcar", detrend=None)
    df = f[1] - f[0]
    lines = excitation_frequencies(100.0, s, 4)
    np.testing.assert_allclose(lines, np.arange(1, 5) * (100 / 3.6) / s, rtol=1e-15)
    f0 = lines[0]
    for fk in lines:
        band = np.flatnonzero((f > fk - 0.3 * f0) & (f < fk + 0.3 * f0))
        k = band[np.argmax(A[band])]
        assert abs(f[k] - fk) <= df


def test_excitation_frequencies_inverts_resonance_speeds():
    n1, s = 4.52, 17.5
    for crit in resonance_speeds(n1, s, orders=3):
        assert excitation_frequencies(crit.speed_kmh, s, [crit.order])[0] == pytest.approx(n1, rel=1e-12)
    assert excitation_frequencies(100.0, s, max_frequency_hz=4.52).size == 2
    with pytest.raises(ParameterError):
        excitation_frequencies(-5.0, s)


# ---------------------------------------------------------------------------
# simulated moving-force crossing
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def moving_force_crossing():
    # The articulated-004 axle pattern as constant moving forces (100 kN each) on
    # steel-33, smooth rails, no noise: the bridge is exactly linear in the modal load.
    geo = sim.train_preset("articulated-004").geometry()
    train = sim.moving_forces(geo.axle_distances_m, 1.0e5, bogie_spacing_m=17.5)
    st = SimulationSettings(fs_hz=200.0, channels=("bridge_mid",))
    return simulate(sim.bridge_preset("steel-33"), train, [100.0], st, workers=1)[0]


def test_bridge_response_coherent_with_modal_load_below_n1(moving_force_crossing):
    # Band: the excitation lines i v/s below n1 = 4.52 Hz, i.e. 1.587 and 3.175 Hz
    # at 100 km/h (s = 17.5 m).  Window: first axle entry to last axle exit
    # (8.17 s); default nperseg = 408 samples (2.04 s, 0.49 Hz), 7 segments,
    # C_0.05 = 0.41.  Measured C = 0.970 and 0.984 (impulses at the entry: 0.987
    # and 0.978).  Between the lines and near n1 the coherence drops (0.45 at
    # 4.41 Hz): there the response is the free vibration of the mode, not
    # explained by in-segment excitation.
    c = moving_force_crossing
    t_in, t_out = c.axle_entry_times_s(), c.axle_exit_times_s()
    w = Window("on-bridge", float(t_in[0]), float(t_out[-1]))
    n1 = c.extra["bridge_frequencies_hz"][0]
    lines = excitation_frequencies(c.speed_kmh, c.train.bogie_spacing_m, max_frequency_hz=n1)
    np.testing.assert_allclose(lines, [1.5873, 3.1746], atol=1e-4)
    r = excitation_coherence(c, "bridge_mid", window=w)
    assert r.n_segments == 7 and r.nperseg == 408
    assert r.excitation == {"kind": "modal-load", "mode": 1, "at": None}
    for f in lines:
        assert r.at(f) > 0.9
        assert r.at(f) > r.significance
    ri = excitation_coherence(c, "bridge_mid", kind="impulses", window=w)
    assert all(ri.at(f) > 0.9 for f in lines)
    # whole record (lead-in, crossing, 2 s free decay): measured 0.993, 0.995
    rf = excitation_coherence(c, "bridge_mid")
    assert all(rf.at(f) > 0.9 for f in lines)


def test_result_to_dict_is_json_and_frozen(moving_force_crossing):
    r = excitation_coherence(moving_force_crossing, "bridge_mid", nperseg=256)
    d = json.loads(json.dumps(r.to_dict()))
    assert d["channel_a"] == "bridge_mid" and d["channel_b"] == "excitation:modal-load:mode=1"
    assert d["nperseg"] == 256 and len(d["f_hz"]) == len(d["coherence"]) == 129
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.alpha = 0.1
    with pytest.raises(ValueError):
        r.coherence[0] = 0.0


# ---------------------------------------------------------------------------
# bad inputs
# ---------------------------------------------------------------------------
def _one_line(excinfo):
    msg = str(excinfo.value)
    assert msg and "\n" not in msg
    return msg


def test_bad_inputs_raise_parameter_error():
    c = noise_crossing(3000, speed_kmh=100.0, entry_time_s=0.5, span_m=33.3,
                       train=TrainGeometry([0.0, 2.7]))
    with pytest.raises(ParameterError) as e:
        channel_coherence(c, "c0", "nope")
    assert "nope" in _one_line(e)
    with pytest.raises(ParameterError) as e:
        channel_coherence(c, "c0", "c1", window=Window("on-bridge", 2.0, 5.0))
    assert "not inside the record" in _one_line(e)
    with pytest.raises(ParameterError) as e:
        channel_coherence(c, "c0", "c1", window=Window("on-bridge", 1.0, 1.5), nperseg=1000)
    assert "larger than" in _one_line(e)
    with pytest.raises(ParameterError) as e:
        channel_coherence(c, "c0", "c1", nperseg=3000)
    _one_line(e)
    with pytest.raises(ParameterError) as e:
        channel_coherence(c, "c0", "c1", nfft=100)
    _one_line(e)
    with pytest.raises(ParameterError) as e:
        channel_coherence(c, "c0", "c1", window=(1.0, 2.0))
    _one_line(e)
    for missing in ("speed_kmh", "entry_time_s", "train", "span_m"):
        bare = c.replace(**{missing: None})
        with pytest.raises(ParameterError) as e:
            excitation_coherence(bare, "c0")
        assert missing in _one_line(e)
    with pytest.raises(ParameterError) as e:
        axle_excitation(c, kind="hammer")
    _one_line(e)
    with pytest.raises(ParameterError) as e:
        axle_excitation(c, mode=0)
    _one_line(e)
    with pytest.raises(ParameterError) as e:
        axle_excitation(c, kind="impulses", at=50.0)
    _one_line(e)
    with pytest.raises(ParameterError) as e:
        excitation_coherence(c, "c0", window=Window("approach", 0.0, 0.4))
    assert "zero" in _one_line(e)


# ---------------------------------------------------------------------------
# campaign coherence: averaged across runs
# ---------------------------------------------------------------------------
CAMPAIGN_FS_HZ = 200.0


def _noise_runs(lengths, *, coupled: bool, seed: int = 0, fs_hz: float = CAMPAIGN_FS_HZ, entry_time_s: float = 1.0):
    """Runs with channels a (white) and b (a + independent white noise of equal variance, or independent)."""
    geo = TrainGeometry([0.0, 2.5, 17.5, 20.0], axle_bogies=(1, 1, 2, 2), bogie_spacing_m=17.5)
    runs = []
    for k, n in enumerate(lengths):
        rng = np.random.default_rng([seed, k])
        a = rng.standard_normal(n)
        b = (a if coupled else 0.0) + rng.standard_normal(n)
        runs.append(Crossing(np.column_stack([a, b]), fs_hz, (Channel("a", "bogie", 2), Channel("b", "bogie", 2)),
                             speed_kmh=100.0, entry_time_s=entry_time_s, span_m=20.0, train=geo))
    return runs


def test_equal_power_coupling_gives_one_half_everywhere():
    # C = SNR / (1 + SNR) = 1/2; the estimate's bias and spread are ~1/K with K ~ 400 segments
    runs = _noise_runs([3000, 3600, 4200, 4800], coupled=True)
    c = campaign_coherence(runs, "a", "b", window="whole")
    inner = (c.f_hz > 2.0) & (c.f_hz < 98.0)
    assert np.mean(c.coherence[inner]) == pytest.approx(0.5, abs=0.02)
    assert np.all(c.coherence[inner] > c.significance)


def test_independent_noise_exceeds_the_chance_level_in_about_alpha_of_the_bins():
    runs = _noise_runs([3000, 3600, 4200, 4800], coupled=False, seed=3)
    c = campaign_coherence(runs, "a", "b", window="whole", alpha=0.05)
    # bins 4x oversampled by the padding: count only every 4th (independent) bin
    independent = c.coherence[4:-4:4]
    assert np.mean(independent > c.significance) < 0.10           # expected 0.05 (binomial sd 0.014)


def test_default_segments_counts_and_chance_level():
    lengths = [600, 900, 1500]
    c = campaign_coherence(_noise_runs(lengths, coupled=True), "a", "b", window="whole")
    nper = 2 * (min(lengths) // (SEGMENTS_IN_SHORTEST + 1))
    assert c.nperseg == nper == 200 and c.nfft == 4 * nper
    per_run = [(n - nper) // (nper // 2) + 1 for n in lengths]       # 5, 8, 14 half-overlapping segments
    assert per_run[0] == SEGMENTS_IN_SHORTEST and c.n_segments == sum(per_run)
    n_eff = sum(effective_segments(k, nper) for k in per_run)
    assert c.n_effective == pytest.approx(n_eff, rel=1e-12)
    assert c.significance == pytest.approx(1 - 0.05 ** (1 / (n_eff - 1)), rel=1e-12)
    assert c.significance == coherence_significance(n_eff)
    assert c.resolution_hz == pytest.approx(CAMPAIGN_FS_HZ / nper) and c.n_runs == 3
    json.dumps(c.to_dict(), allow_nan=False)


def test_bad_inputs_are_one_line_parameter_errors():
    runs = _noise_runs([600, 600], coupled=True)
    cases = [
        (dict(crossings=runs[:1], channel_a="a", channel_b="b", window="whole"), "at least 2 crossings"),
        (dict(crossings=runs, channel_a="a", channel_b="nope", window="whole"), "no channel 'nope'"),
        (dict(crossings=runs, channel_a="a", channel_b="b", excitation=True), "exactly one"),
        (dict(crossings=runs, channel_a="a", window="whole"), "exactly one"),
        (dict(crossings=runs, channel_a="a", channel_b="b", window="free"), "must be one of"),
        (dict(crossings=runs, channel_a="a", channel_b="b", window="whole", bogie=2), "applies only"),
        (dict(crossings=runs, channel_a="a", channel_b="b", window="whole", nperseg=4), "nperseg"),
    ]
    for kwargs, match in cases:
        with pytest.raises(ParameterError, match=match) as info:
            campaign_coherence(**kwargs)
        assert "\n" not in str(info.value) and "np." not in str(info.value)
    other_rate = _noise_runs([600], coupled=True, fs_hz=100.0)
    with pytest.raises(ParameterError, match="different rates"):
        campaign_coherence(runs + other_rate, "a", "b", window="whole")
    with pytest.raises(ParameterError, match="positive frequency"):
        coherence_evidence(runs, float("nan"))
    with pytest.raises(ParameterError, match=r"^frequency_hz=-1.0 must be a positive frequency in Hz$"):
        coherence_evidence(runs, np.float64(-1.0))          # the number, not its numpy repr


def test_leading_bogie_approach_has_no_load_on_the_span_and_is_skipped():
    # b1 leads: while it approaches, no axle is on the span, so the excitation is zero there
    runs = _noise_runs([1400, 1400, 1400], coupled=True, entry_time_s=2.0)
    with pytest.raises(ParameterError, match="no axle is on the span"):
        campaign_coherence(runs, "a", excitation=True, window="approach", bogie=1)


@pytest.mark.slow
def test_demo_like_campaign_is_coherent_with_the_axle_load_at_n1_on_the_bridge_only(demo_like):
    # a smaller version of the demo: steel-33 and the articulated train (reversed, 3 % scatter), track
    # irregularity, wheel roughness and noise, seven speeds at fs 500 Hz (the session's demo_like campaign)
    ev = coherence_evidence(demo_like, sim.bridge_preset("steel-33").frequency_hz)
    d = ev.to_dict()
    assert d["channel"] == "b2_front" and d["on_bridge"]["n_runs"] == 7 and d["approach"]["n_runs"] == 7
    assert d["on_bridge"]["significant"] and not d["approach"]["significant"]
    assert d["on_bridge"]["coherence"] > 1.3 * d["on_bridge"]["significance"]       # measured 0.106 vs 0.067
    assert d["approach"]["coherence"] < 0.5 * d["approach"]["significance"]          # measured 0.017
    assert d["supports_bridge"] is True
    text = json.dumps(d, allow_nan=False)

    def plain(v):
        return v is None or type(v) in (str, bool, int, float) or (
            type(v) is list and all(map(plain, v))) or (type(v) is dict and all(map(plain, v.values())))

    assert plain(json.loads(text)) and plain(d)
