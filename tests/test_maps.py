"""Tests of ishm.maps: speed-frequency maps, their overlays and the excitation families of a train.

Analytic truths: synthetic crossings carry a sine whose frequency moves with
the speed, f = v / s, plus a fixed line at 4.5 Hz; the map must show both.
A small simulated sweep (the session's ``sweep``) checks the windows, the
metadata and the overlays.  The excitation families are checked against train
geometries worked out by hand.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from ishm import Channel, Crossing, ParameterError, TrainGeometry
from ishm.maps import FORMAT_VERSION, SpeedFrequencyMap, excitation_families, map_overlays, speed_frequency_map
from ishm.speeds import cancellation_speeds, resonance_speeds

from _trains import ARTICULATED, CONVENTIONAL, train_crossings

SPACING_M = 17.5
FIXED_HZ = 4.5
FS_HZ = 100.0
SPEEDS_KMH = (100.0, 130.0, 160.0, 190.0, 220.0, 250.0)   # v/s = 1.59 … 3.97 Hz, clear of 4.5 Hz


def _geometry() -> TrainGeometry:
    # two 2-axle bogies 17.5 m apart (wheelbase 2.5 m): b1 leads, b2 follows
    return TrainGeometry(axle_distances_m=[0.0, 2.5, 17.5, 20.0], axle_bogies=(1, 1, 2, 2),
                         bogie_spacing_m=SPACING_M, name="two-bogie test train")


def _synthetic(speed_kmh: float, *, duration_s: float = 20.0, moving_amp: float = 1.0,
               fixed_amp: float = 0.4, seed: int = 0, fs_hz: float = FS_HZ, name: str = "b2_front") -> Crossing:
    """A crossing whose bogie channel holds sin(2π v/s t) + a 4.5 Hz line + a little noise."""
    rng = np.random.default_rng([seed, int(speed_kmh * 100)])
    t = np.arange(int(duration_s * fs_hz)) / fs_hz
    f_move = speed_kmh / 3.6 / SPACING_M
    x = (moving_amp * np.sin(2 * np.pi * f_move * t + rng.uniform(0, 2 * np.pi))
         + fixed_amp * np.sin(2 * np.pi * FIXED_HZ * t + rng.uniform(0, 2 * np.pi))
         + 0.01 * rng.standard_normal(t.size))
    return Crossing(
        data=x[:, None], fs_hz=fs_hz,
        channels=(Channel(name, "bogie", 2, "front", 1.0, "acceleration", "m/s2"),),
        speed_kmh=speed_kmh, entry_time_s=2.0, span_m=30.0, train=_geometry(),
        extra={"source_file": f"synthetic_{speed_kmh:g}.csv"},
    )


@pytest.fixture(scope="module")
def synthetic_crossings():
    # given out of order: the map sorts by speed
    return [_synthetic(v) for v in SPEEDS_KMH[::-1]]


# ---------------------------------------------------------------------------
# analytic truths
# ---------------------------------------------------------------------------
def test_peak_follows_v_over_s_and_fixed_line_stays(synthetic_crossings):
    fmap = speed_frequency_map(synthetic_crossings, "b2_front", window="whole", fmax_hz=10.0,
                               normalisation="none")
    assert np.array_equal(fmap.speeds_kmh, np.array(SPEEDS_KMH))
    assert fmap.window == "whole record" and fmap.grid == "zero-padded"
    df = fmap.frequency_step_hz
    assert df <= 0.05
    np.testing.assert_allclose(np.diff(fmap.frequencies_hz), df)
    f = fmap.frequencies_hz
    for v, row in zip(fmap.speeds_kmh, fmap.amplitude):
        truth = v / 3.6 / SPACING_M
        assert abs(f[np.argmax(row)] - truth) <= df          # global peak: the moving line
        band = (f > 4.25) & (f < 4.75)
        assert abs(f[band][np.argmax(row[band])] - FIXED_HZ) <= df   # fixed line stays put
        # coherent-gain corrected amplitudes: ~1 and ~0.4 (hann scalloping < 15 %)
        assert 0.85 <= row.max() <= 1.01
        assert 0.34 <= row[band].max() <= 0.41
    # the excitation helper gives the same truth
    lines = fmap.excitation_lines(2)
    np.testing.assert_allclose(lines[1], fmap.speeds_kmh / 3.6 / SPACING_M, rtol=1e-12)
    np.testing.assert_allclose(lines[2], 2 * fmap.speeds_kmh / 3.6 / SPACING_M, rtol=1e-12)


def test_on_bridge_window_defaults_to_the_channels_bogie(synthetic_crossings):
    fmap = speed_frequency_map(synthetic_crossings, "b2_front", fmax_hz=10.0)
    assert fmap.window == "on-bridge b2" and fmap.bogie == 2
    # same DFT length for every speed (the longest window decides), so one grid
    assert fmap.nfft >= int(np.ceil(FS_HZ / 0.05))
    np.testing.assert_allclose(fmap.frequencies_hz, np.arange(fmap.frequencies_hz.size) * FS_HZ / fmap.nfft)
    assert speed_frequency_map(synthetic_crossings, "b2_front", window="approach").window == "approach b2"
    assert speed_frequency_map(synthetic_crossings, "b2_front", bogie=1).window == "on-bridge b1"


def test_normalisations(synthetic_crossings):
    raw = speed_frequency_map(synthetic_crossings, "b2_front", window="whole", normalisation="none")
    per = speed_frequency_map(synthetic_crossings, "b2_front", window="whole", normalisation="per-speed")
    glo = speed_frequency_map(synthetic_crossings, "b2_front", window="whole", normalisation="global")
    np.testing.assert_allclose(per.amplitude.max(axis=1), 1.0, rtol=0, atol=1e-15)
    assert glo.amplitude.max() == pytest.approx(1.0, abs=1e-15)
    assert glo.amplitude.max(axis=1).min() < 1.0
    np.testing.assert_allclose(raw.scale, 1.0)
    # normalised() works from the un-normalised values whatever the starting point
    for m in (raw, per, glo):
        np.testing.assert_allclose(m.normalised("per-speed").amplitude, per.amplitude, rtol=1e-12)
        np.testing.assert_allclose(m.normalised("global").amplitude, glo.amplitude, rtol=1e-12)
        np.testing.assert_allclose(m.normalised("none").amplitude, raw.amplitude, rtol=1e-12)
    assert per.normalised("global").normalisation == "global"
    assert "map maximum" in glo.value_label and "m/s2" in glo.value_label
    assert raw.value_label == "amplitude [m/s2]"


def test_repeated_speeds_are_averaged():
    a = _synthetic(160.0, moving_amp=1.0, seed=1)
    b = _synthetic(160.0, moving_amp=3.0, seed=1)      # same phases, three times the moving line
    c = _synthetic(200.0)
    fmap = speed_frequency_map([a, c, b], "b2_front", window="whole", normalisation="none")
    assert list(fmap.speeds_kmh) == [160.0, 200.0]
    assert list(fmap.n_averaged) == [2, 1]
    single = speed_frequency_map([a], "b2_front", window="whole", normalisation="none")
    triple = speed_frequency_map([b], "b2_front", window="whole", normalisation="none")
    np.testing.assert_allclose(fmap.amplitude[0], 0.5 * (single.amplitude[0] + triple.amplitude[0]), rtol=1e-12)
    assert "mean" in fmap.averaging


def test_different_sampling_rates_are_interpolated():
    cs = [_synthetic(160.0, fs_hz=100.0), _synthetic(200.0, fs_hz=128.0)]
    fmap = speed_frequency_map(cs, "b2_front", window="whole", fmax_hz=10.0, resolution_hz=0.02)
    assert fmap.grid == "interpolated" and fmap.nfft is None
    assert fmap.frequency_step_hz == pytest.approx(0.02)
    f = fmap.frequencies_hz
    for v, row in zip(fmap.speeds_kmh, fmap.amplitude):
        assert abs(f[np.argmax(row)] - v / 3.6 / SPACING_M) <= 0.02


def test_psd_spectrum(synthetic_crossings):
    fmap = speed_frequency_map(synthetic_crossings, "b2_front", window="whole", spectrum="psd",
                               fmax_hz=10.0, normalisation="per-speed")
    assert fmap.units == "(m/s2)^2/Hz"
    f = fmap.frequencies_hz
    for v, row in zip(fmap.speeds_kmh, fmap.amplitude):
        assert abs(f[np.argmax(row)] - v / 3.6 / SPACING_M) <= fmap.frequency_step_hz


# ---------------------------------------------------------------------------
# storage
# ---------------------------------------------------------------------------
def test_npz_round_trip_is_exact(tmp_path, synthetic_crossings):
    fmap = speed_frequency_map(synthetic_crossings, "b2_front", window_function=("tukey", 0.25),
                               normalisation="per-speed", bridge_frequency_hz=4.52,
                               bogie_frequency_range_hz=(4.7, 5.4), carbody_frequency_range_hz=(0.76, 1.0))
    path = fmap.to_npz(tmp_path / "map")
    assert path.name == "map.npz"
    assert [p.name for p in tmp_path.iterdir()] == ["map.npz"]          # written under a temporary name, renamed
    back = SpeedFrequencyMap.from_npz(path)
    for name in ("speeds_kmh", "frequencies_hz", "amplitude", "scale", "n_averaged"):
        assert np.array_equal(getattr(back, name), getattr(fmap, name)), name
    assert back.parameters() == fmap.parameters()
    assert back.window_function == ("tukey", 0.25)
    assert back.bogie_frequency_range_hz == (4.7, 5.4)
    d = fmap.to_dict()
    json.dumps(d)
    assert d["format_version"] == FORMAT_VERSION and "amplitude" not in d
    assert d["shape"] == list(fmap.shape) and d["window"] == "on-bridge b2"


def test_npz_bad_files(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ParameterError, match="not a speed-frequency map"):
        SpeedFrequencyMap.from_npz(tmp_path / "other.npz")
    with pytest.raises(ParameterError, match="cannot read"):
        SpeedFrequencyMap.from_npz(tmp_path / "missing.npz")


# ---------------------------------------------------------------------------
# simulated sweep (slow: the session's campaign)
# ---------------------------------------------------------------------------
@pytest.mark.slow
def test_simulated_sweep_of_bogie_b2(sweep):
    fmap = speed_frequency_map(sweep, "b2_front", fmax_hz=25.0)
    assert fmap.window == "on-bridge b2"
    assert list(fmap.speeds_kmh) == [140.0, 180.0, 220.0, 260.0]
    assert fmap.spacing_m == 17.5 and fmap.span_m == pytest.approx(33.3)
    assert fmap.bridge_frequency_hz == pytest.approx(4.52, abs=0.01)   # from the simulator's metadata
    assert fmap.amplitude.max() == pytest.approx(1.0)
    assert fmap.frequencies_hz[-1] <= 25.0
    v_m_s = np.array([140.0, 180.0, 220.0, 260.0]) / 3.6
    lines = fmap.excitation_lines(3)
    assert sorted(lines) == [1, 2, 3]
    for i in (1, 2, 3):
        np.testing.assert_allclose(lines[i], i * v_m_s / 17.5, rtol=1e-12)
    # a bridge channel: free decay after the train has left
    decay = speed_frequency_map(sweep, "bridge_mid", window="free-decay", fmax_hz=10.0)
    f = decay.frequencies_hz
    for row in decay.amplitude:
        assert abs(f[np.argmax(row)] - fmap.bridge_frequency_hz) < 0.6   # ~2 s record: resolution ~0.5 Hz


@pytest.mark.slow
def test_overlays(sweep):
    fmap = speed_frequency_map(sweep, "b2_front", fmax_hz=25.0,
                               bogie_frequency_range_hz=(4.7, 5.4), carbody_frequency_range_hz=(0.76, 1.0))
    ov = map_overlays(fmap, orders=2, speed_orders=6)
    assert [e["order"] for e in ov["excitation"]] == [1, 2]
    np.testing.assert_allclose(ov["excitation"][1]["frequencies_hz"], fmap.excitation_lines([2])[2])
    assert ov["bridge_frequency"][0]["frequency_hz"] == fmap.bridge_frequency_hz
    assert ov["bogie_band"][0]["low_hz"] == 4.7 and ov["carbody_band"][0]["high_hz"] == 1.0
    n1 = fmap.bridge_frequency_hz
    res = [c.speed_kmh for c in resonance_speeds(n1, 17.5, orders=6) if 140 <= c.speed_kmh <= 260]
    canc = [c.speed_kmh for c in cancellation_speeds(n1, 33.3, orders=6) if 140 <= c.speed_kmh <= 260]
    assert [s["speed_kmh"] for s in ov["resonance_speeds"]] == pytest.approx(res)
    assert [s["speed_kmh"] for s in ov["cancellation_speeds"]] == pytest.approx(canc)
    # v_crit,2 = 3.6 * 17.5 * n1 / 2 ~ 142 km/h and v_canc,3 ~ 155 km/h lie in 140-260 km/h
    assert [s["order"] for s in ov["resonance_speeds"]] == [2]
    assert 3 in [s["order"] for s in ov["cancellation_speeds"]]


def test_overlays_without_metadata(synthetic_crossings):
    cs = [c.replace(train=None, span_m=None, entry_time_s=None) for c in synthetic_crossings]
    fmap = speed_frequency_map(cs, "b2_front", window="whole")
    ov = map_overlays(fmap)
    assert all(v == [] for v in ov.values())
    with pytest.raises(ParameterError, match="bogie spacing"):
        fmap.excitation_lines(2)


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------
def _one_line(exc_info) -> str:
    msg = str(exc_info.value)
    assert "\n" not in msg and msg
    return msg


def test_bad_inputs(synthetic_crossings):
    cs = list(synthetic_crossings)
    with pytest.raises(ParameterError) as e:
        speed_frequency_map([], "b2_front")
    assert "empty" in _one_line(e)
    with pytest.raises(ParameterError) as e:
        speed_frequency_map(cs, "b9_rear")
    msg = _one_line(e)
    assert "b9_rear" in msg and "250 km/h" in msg and "synthetic_250.csv" in msg
    other = _synthetic(175.0, name="b2_rear")
    with pytest.raises(ParameterError) as e:
        speed_frequency_map(cs + [other], "b2_front", window="whole")
    assert "175 km/h" in _one_line(e) and "synthetic_175.csv" in str(e.value)
    with pytest.raises(ParameterError) as e:
        speed_frequency_map(cs, "b2_front", normalisation="max")
    assert "normalisation='max'" in _one_line(e)
    with pytest.raises(ParameterError) as e:
        speed_frequency_map(cs, "b2_front", window="bridge")
    _one_line(e)
    with pytest.raises(ParameterError) as e:
        speed_frequency_map(cs, "b2_front", spectrum="cwt")
    _one_line(e)
    with pytest.raises(ParameterError) as e:
        speed_frequency_map(cs, "b2_front", resolution_hz=0)
    _one_line(e)
    with pytest.raises(ParameterError) as e:
        speed_frequency_map(cs, "b2_front", window_function="nonsense")
    assert "window_function='nonsense'" in _one_line(e)
    with pytest.raises(ParameterError) as e:
        speed_frequency_map([cs[0].replace(speed_kmh=None)], "b2_front", window="whole")
    assert "speed_kmh" in _one_line(e)
    with pytest.raises(ParameterError) as e:        # on-bridge window without train geometry
        speed_frequency_map([cs[0].replace(train=None)], "b2_front")
    assert "crossing 0" in _one_line(e)
    with pytest.raises(ParameterError) as e:        # train channel in the bridge's free decay
        speed_frequency_map(cs, "b2_front", window="free-decay")
    _one_line(e)
    with pytest.raises(ParameterError) as e:        # bogie= with a window that has no bogie
        speed_frequency_map(cs, "b2_front", window="whole", bogie=2)
    _one_line(e)
    with pytest.raises(ParameterError) as e:
        speed_frequency_map(cs, "b2_front", fmax_hz=0.01)
    _one_line(e)
    fmap = speed_frequency_map(cs, "b2_front", window="whole")
    with pytest.raises(ParameterError) as e:
        fmap.normalised("max")
    _one_line(e)
    with pytest.raises(ParameterError) as e:
        fmap.excitation_lines(0)
    _one_line(e)


@pytest.mark.slow
def test_bridge_channel_needs_a_bogie_for_on_bridge(sweep):
    with pytest.raises(ParameterError, match="needs bogie="):
        speed_frequency_map(sweep, "bridge_mid")
    fmap = speed_frequency_map(sweep, "bridge_mid", bogie=5, fmax_hz=10)
    assert fmap.window == "on-bridge b5"


# ---------------------------------------------------------------------------
# excitation families
# ---------------------------------------------------------------------------


def test_conventional_train_families_by_hand():
    fams = [(f.key, f.distance_m, f.count) for f in excitation_families(CONVENTIONAL)]
    # centre gaps 17.5, 7.5, 17.5, 7.5, 17.5; axle gaps 15, 5, 15, 5, 15; bogie centres 25 m apart: 4 pairs
    assert fams == [("spacing", 25.0, 4), ("centres", 17.5, 3), ("centres", 7.5, 2), ("wheelbase", 2.5, 6),
                    ("gap", 15.0, 3), ("gap", 5.0, 2)]


def test_articulated_train_families_by_hand():
    # centre gaps 16.7, 17.5 x4: 16.7 m is 1 of 5 (< 25 %) and forms no family; axle gaps 14.0, 14.8 x4
    fams = [(f.key, f.distance_m, f.count) for f in excitation_families(ARTICULATED)]
    assert fams == [("spacing", 17.5, 4), ("wheelbase", 2.7, 6), ("gap", 14.8, 4)]
    single = TrainGeometry([0.0, 10.0], axle_bogies=(None, None))
    assert excitation_families(single) == ()


def test_map_lines_are_i_v_over_d_for_every_family():
    fmap = speed_frequency_map(train_crossings(CONVENTIONAL, [100.0, 150.0, 200.0]), "b2_front", window="whole")
    ov = map_overlays(fmap, orders=3)
    assert [f["distance_m"] for f in ov["families"]] == [25.0, 17.5, 7.5, 2.5, 15.0, 5.0]
    for fam in ov["families"]:
        for line in fam["lines"]:
            np.testing.assert_allclose(line["frequencies_hz"], line["order"] * fmap.speeds_kmh / 3.6 / fam["distance_m"],
                                       rtol=1e-12)
    assert ov["families"][0]["lines"][1]["label"] == "2·v/s" and ov["families"][4]["lines"][2]["label"] == "3·v/15 m"


def test_map_npz_round_trip_keeps_families(tmp_path):
    fmap = speed_frequency_map(train_crossings(ARTICULATED, [100.0, 150.0]), "b2_front", window="whole")
    back = type(fmap).from_npz(fmap.to_npz(tmp_path / "m.npz"))
    assert back.excitation_families == fmap.excitation_families and len(back.excitation_families) == 3
