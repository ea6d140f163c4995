"""Data-logger exports read as crossings: example exports, detection, units, time axes, clean errors."""

from __future__ import annotations

import importlib.util
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ishm import Crossing, CrossingFormatError, TrainGeometry, write_crossing
from ishm.errors import IshmError
from ishm.io import ChannelSpec, ColumnMap, find_sidecar, load_column_map, read_any, read_export, read_many
from ishm.io.exports import STANDARD_GRAVITY_M_S2, split_header, unit_factor

EXPORTS = Path(__file__).resolve().parents[1] / "examples" / "exports"
G = STANDARD_GRAVITY_M_S2

# Written precision of the example exports, as absolute bounds on |read - source| in m/s²:
#   dewesoft.csv  6 decimals in m/s²              -> half a last digit: 0.5e-6 m/s²
#   catman.txt    7 decimals in g                 -> 0.5e-7 g = 4.9e-7 m/s²
#   phyphox.csv   10 significant digits           -> 0.5e-9 relative, < 1e-9 m/s² for |a| < 2 m/s²
# plus float rounding (1e-12).
TOLERANCE_M_S2 = {"dewesoft.csv": 0.5e-6 + 1e-12, "catman.txt": 0.5e-7 * G + 1e-12, "phyphox.csv": 1e-9}
EXPORT_CHANNELS = {"dewesoft.csv": ("b2_front", "b2_rear"), "catman.txt": ("b2_front", "b2_rear"),
                   "phyphox.csv": ("b2_front",)}


def _load_make_exports():
    spec = importlib.util.spec_from_file_location("make_exports", EXPORTS / "make_exports.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def make_exports():
    return _load_make_exports()


@pytest.fixture(scope="module")
def source(make_exports):
    """The simulated crossing the shipped exports were cut from, and its crop."""
    crossing = make_exports.simulate_source()
    k0, k1, entry = make_exports.crop_b2(crossing)
    return crossing, k0, k1, entry


# =============================================================================== example exports
@pytest.mark.parametrize("name", sorted(TOLERANCE_M_S2))
def test_example_export_equals_simulated_source(name, source):
    crossing, k0, k1, entry = source
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # the sidecars leave nothing to assume
        read = read_any(EXPORTS / name)
    assert read.channel_names == EXPORT_CHANNELS[name]
    assert read.n_samples == k1 - k0
    assert read.fs_hz == crossing.fs_hz == 400.0
    assert read.t0_s == 0.0
    assert read.entry_time_s == pytest.approx(entry, abs=1e-12)
    # the same axle passages as in the simulation, on the export's clock
    assert np.allclose(read.axle_entry_times_s() + k0 / crossing.fs_hz, crossing.axle_entry_times_s(), atol=1e-9)
    assert read.speed_kmh == 135.0 and read.span_m == 33.3 and read.direction == "forward"
    assert read.train.to_dict() == crossing.train.to_dict()
    for ch in read.channels:
        assert ch == crossing.channel(ch.name)                 # body, index, position, offset, SI units
        err = np.max(np.abs(read.samples(ch.name) - crossing.samples(ch.name)[k0:k1]))
        assert err <= TOLERANCE_M_S2[name], (name, ch.name, err)
    assert read.extra["source_file"] == name and read.extra["resampled"] is False


def test_the_three_logger_styles_give_the_same_crossing():
    reads = {name: read_any(EXPORTS / name) for name in TOLERANCE_M_S2}
    ref = reads["phyphox.csv"]                                  # the finest written precision
    for name, c in reads.items():
        assert (c.n_samples, c.fs_hz, c.t0_s, c.entry_time_s, c.speed_kmh) == \
               (ref.n_samples, ref.fs_hz, ref.t0_s, ref.entry_time_s, ref.speed_kmh)
        assert c.channel("b2_front") == ref.channel("b2_front")
        tol = TOLERANCE_M_S2[name] + TOLERANCE_M_S2["phyphox.csv"]
        assert np.max(np.abs(c.samples("b2_front") - ref.samples("b2_front"))) <= tol
    d, k = reads["dewesoft.csv"], reads["catman.txt"]
    tol = TOLERANCE_M_S2["dewesoft.csv"] + TOLERANCE_M_S2["catman.txt"]
    assert np.max(np.abs(d.data - k.data)) <= tol


def test_example_exports_are_small_and_reproducible(source, make_exports, tmp_path):
    crossing = source[0]
    written = make_exports.write_exports(tmp_path, crossing=crossing)
    for name, path in written.items():
        shipped = EXPORTS / name
        assert shipped.stat().st_size < 50_000
        if name.endswith(".toml"):
            assert load_column_map(path) == load_column_map(shipped)
    for name, tol in TOLERANCE_M_S2.items():
        # regenerated and shipped files agree to one unit of the last written digit
        a, b = read_any(tmp_path / name), read_any(EXPORTS / name)
        assert a.channel_names == b.channel_names and a.n_samples == b.n_samples
        assert np.max(np.abs(a.data - b.data)) <= 2 * tol + 1e-9


def test_catman_export_details():
    c = read_any(EXPORTS / "catman.txt")
    fmt = c.extra["export_format"]
    assert fmt["delimiter"] == "tab" and fmt["decimal"] == "," and fmt["units_row"] is True
    assert fmt["header_line"] == 15 and fmt["preamble_lines"] == 13
    assert any("from g to m/s2" in h for h in c.history)


# =============================================================================== synthetic exports
N, FS = 60, 100.0
T = np.arange(N) / FS
A = 0.3 * np.sin(2 * np.pi * 5 * T) + 0.01          # m/s²
B = 0.2 * np.cos(2 * np.pi * 7 * T) - 0.02          # m/s²
GEOMETRY = TrainGeometry([0.0, 2.5, 17.5, 20.0], (1, 1, 2, 2), 17.5, "two-bogies")


def _map(**changes) -> ColumnMap:
    base = dict(time_column="Time", speed_kmh=100.0, entry_time_s=0.1, span_m=10.0, train=GEOMETRY,
                direction="forward",
                channels=(ChannelSpec("A", "bogie", 2, "front", 1.25), ChannelSpec("B", "bogie", 2, "rear", -1.25)))
    base.update(changes)
    return ColumnMap(**base)


def _table(header, columns, *, delimiter=",", decimal=".", fmt="%.10g", preamble=(), quote=False) -> str:
    def cell(v):
        text = v if isinstance(v, str) else fmt % v
        return text.replace(".", ",") if decimal == "," and not isinstance(v, str) else text

    head = [f'"{h}"' if quote else h for h in header]
    rows = [delimiter.join(head)] + [delimiter.join(cell(v) for v in row) for row in zip(*columns)]
    return "\n".join(list(preamble) + rows) + "\n"


def _write(tmp_path, name, text, encoding="utf-8") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode(encoding) if isinstance(text, str) else text)
    return path


def _basic(tmp_path, name="log.csv", **kw) -> Path:
    return _write(tmp_path, name, _table(["Time (s)", "A (m/s2)", "B (m/s2)"], [T, A, B], **kw))


def test_basic_export_reads_exactly(tmp_path):
    c = read_export(_basic(tmp_path, fmt="%.17g"), _map())
    assert c.fs_hz == FS and c.n_samples == N and c.t0_s == 0.0
    assert np.array_equal(c.samples("b2_front"), A) and np.array_equal(c.samples("b2_rear"), B)
    assert c.channel("b2_front").offset_m == 1.25 and c.train is GEOMETRY


def test_read_many_keeps_order_and_raises_the_first_bad_file(tmp_path):
    good = [_basic(tmp_path, name=f"run{k}.csv", fmt="%.17g") for k in range(3)]
    many = read_many(good, _map())
    assert [c.equals(read_export(p, _map())) for c, p in zip(many, good)] == [True] * 3
    bad1, bad2 = tmp_path / "bad1.csv", tmp_path / "bad2.csv"
    bad1.write_text("")
    bad2.write_bytes(b"\x00\x01")
    with pytest.raises(CrossingFormatError, match="bad1.csv is empty"):
        read_many([good[0], bad1, bad2], _map())


@pytest.mark.parametrize("delimiter, decimal", [(",", "."), (";", "."), (";", ","), ("\t", "."), ("\t", ",")])
@pytest.mark.parametrize("quote", [False, True])
def test_delimiter_and_decimal_detection(tmp_path, delimiter, decimal, quote):
    path = _basic(tmp_path, delimiter=delimiter, decimal=decimal, quote=quote)
    c = read_export(path, _map())
    fmt = c.extra["export_format"]
    assert fmt["delimiter"] == {"\t": "tab"}.get(delimiter, delimiter) and fmt["decimal"] == decimal
    assert np.allclose(c.samples("b2_front"), A, rtol=1e-9, atol=0) and c.fs_hz == FS


def test_preamble_lines_are_skipped(tmp_path):
    preamble = ["Logger XY-9 export", "Serial;12345", "Sample rate;100;Hz", "Channels;2", "", "Start;2024-05-03",
                "Note;1,5 m from centre"]
    path = _basic(tmp_path, delimiter=";", decimal=",", preamble=preamble)
    c = read_export(path, _map())
    assert c.extra["export_format"]["header_line"] == len(preamble) + 1
    assert np.allclose(c.samples("b2_rear"), B, rtol=1e-9)


def test_separate_unit_row_is_merged(tmp_path):
    text = "Info\tlong header\nTime\tA\tB\ns\tg\tmm/s2\n" + "\n".join(
        f"{t:.4f}\t{a / G:.12f}\t{b * 1e3:.9f}" for t, a, b in zip(T, A, B)) + "\n"
    c = read_export(_write(tmp_path, "u.txt", text), _map())
    assert c.extra["export_format"]["units_row"] is True
    assert np.allclose(c.samples("b2_front"), A, atol=1e-11) and np.allclose(c.samples("b2_rear"), B, atol=1e-11)


@pytest.mark.parametrize("unit, factor", [("m/s2", 1.0), ("m/s^2", 1.0), ("m/s²", 1.0), ("m s-2", 1.0),
                                          ("g", G), ("mg", G / 1000), ("mm/s2", 1e-3), ("mm/s²", 1e-3),
                                          ("cm/s2", 1e-2)])
@pytest.mark.parametrize("brackets", ["({})", "[{}]"])
def test_acceleration_units_convert_to_si(tmp_path, unit, factor, brackets):
    header = ["Time (s)", "A " + brackets.format(unit), "B " + brackets.format(unit)]
    path = _write(tmp_path, "u.csv", _table(header, [T, A / factor, B / factor], fmt="%.17g"))
    c = read_export(path, _map())
    assert np.allclose(c.samples("b2_front"), A, rtol=1e-12, atol=1e-15)
    assert c.channel("b2_front").units == "m/s2"
    assert (factor == 1.0) != any("converted" in h for h in c.history)


def test_unit_helpers():
    assert unit_factor("g", "acceleration") == G
    assert unit_factor("m/s^2", "acceleration") == 1.0
    assert unit_factor("ms", "time") == 1e-3 and unit_factor("km/h", "speed") == 1.0
    assert unit_factor("m/s", "speed") == 3.6
    assert split_header("AI 1/AI 1 (m/s2)") == ("AI 1/AI 1", "m/s2")
    assert split_header('Acceleration z (m/s^2)') == ("Acceleration z", "m/s^2")
    assert split_header("AI 1 [g]") == ("AI 1", "g")
    assert split_header("Speed") == ("Speed", None)
    with pytest.raises(KeyError):
        unit_factor("furlong", "acceleration")


def test_time_in_milliseconds(tmp_path):
    path = _write(tmp_path, "ms.csv", _table(["Time [ms]", "A [m/s2]", "B [m/s2]"], [T * 1000, A, B]))
    c = read_export(path, _map(time_column="Time"))
    assert c.fs_hz == FS and c.t0_s == 0.0


def test_time_offset_kept_as_t0(tmp_path):
    path = _write(tmp_path, "t.csv", _table(["Time (s)", "A (m/s2)", "B (m/s2)"], [T + 12.0, A, B]))
    c = read_export(path, _map(entry_time_s=12.4))
    assert c.t0_s == 12.0 and c.entry_time_s == 12.4


def test_map_units_override_the_header(tmp_path):
    path = _write(tmp_path, "o.csv", _table(["Time (s)", "A (V)", "B"], [T, A / G, B * 1e3], fmt="%.17g"))
    cm = _map(channels=(ChannelSpec("A (V)", "bogie", 2, "front", units="g"),
                        ChannelSpec("B", "bogie", 2, "rear", units="mm/s2")))
    c = read_export(path, cm)
    assert np.allclose(c.samples("b2_front"), A, rtol=1e-12) and np.allclose(c.samples("b2_rear"), B, rtol=1e-12)


def test_iso_timestamps(tmp_path):
    import pandas as pd

    stamps = pd.Timestamp("2024-05-03 10:15:02.125") + pd.to_timedelta(T, unit="s")
    cells = [s.strftime("%Y-%m-%d %H:%M:%S.%f")[:-3] for s in stamps]
    path = _write(tmp_path, "ts.csv", _table(["Timestamp", "A (m/s2)", "B (m/s2)"], [cells, A, B]))
    c = read_export(path, _map(time_column="Timestamp", entry_time_s="2024-05-03 10:15:02.325"))
    assert c.t0_s == 0.0 and c.fs_hz == FS
    assert c.entry_time_s == pytest.approx(0.2, abs=1e-9)
    assert c.extra["time_origin"] == "2024-05-03 10:15:02.125"
    # times of day with a decimal comma
    cells = [s.strftime("%H:%M:%S,%f")[:-3] for s in stamps]
    path = _write(tmp_path, "tod.csv", _table(["Time", "A (m/s2)", "B (m/s2)"], [cells, A, B], delimiter=";",
                                               decimal=","))
    c = read_export(path, _map(entry_time_s=0.2))
    assert c.fs_hz == FS and c.entry_time_s == 0.2


def test_sample_index_and_rate(tmp_path):
    idx = np.arange(N) + 100
    path = _write(tmp_path, "i.csv", _table(["Sample", "A (m/s2)", "B (m/s2)"], [idx, A, B]))
    c = read_export(path, _map(time_column=None, time_index="Sample", fs_hz=FS))
    assert c.fs_hz == FS and c.t0_s == pytest.approx(1.0)
    with pytest.raises(CrossingFormatError, match="fs_hz"):
        _map(time_column=None, time_index="Sample")


def test_small_jitter_is_accepted_and_recorded(tmp_path):
    rng = np.random.default_rng(1)
    t = T + rng.uniform(-0.003, 0.003, N) / FS                     # ±0.3 % of the interval
    path = _write(tmp_path, "j.csv", _table(["Time (s)", "A (m/s2)", "B (m/s2)"], [t, A, B], fmt="%.12g"))
    c = read_export(path, _map())
    assert c.fs_hz == pytest.approx(1 / np.median(np.diff(t)), rel=1e-9)
    assert c.fs_hz == pytest.approx(FS, rel=0.01) and not c.extra["resampled"]
    assert any("taken as uniform" in h for h in c.history)


def test_irregular_sampling_needs_opt_in_then_resamples(tmp_path):
    rng = np.random.default_rng(2)
    t = T + rng.uniform(-0.2, 0.2, N) / FS                         # phone-like: ±20 % of the interval
    path = _write(tmp_path, "phone.csv", _table(["Time (s)", "A (m/s2)", "B (m/s2)"], [t, A, B], fmt="%.12g"))
    with pytest.raises(CrossingFormatError, match="resample = true") as err:
        read_export(path, _map())
    assert "phone.csv" in str(err.value) and "\n" not in str(err.value)
    with pytest.warns(UserWarning, match="resampled linearly"):
        c = read_export(path, _map(resample=True))
    med = np.median(np.diff(t))
    assert c.extra["resampled"] is True and any("resampled linearly" in h for h in c.history)
    assert c.fs_hz == pytest.approx(1 / med, rel=1e-9)
    grid = t[0] + med * np.arange(c.n_samples)
    assert np.allclose(c.samples("b2_front"), np.interp(grid, t, A))


def test_rounded_times_use_the_mean_interval(tmp_path):
    n, fs = 3000, 2400.0
    t = np.arange(n) / fs
    a = np.sin(t)
    path = _write(tmp_path, "r.csv", _table(["Time (s)", "A (m/s2)", "B (m/s2)"], [t, a, a], fmt="%.6f"))
    c = read_export(path, _map())              # 0.000416/0.000417 s intervals: the median is 0.24 % off
    assert c.fs_hz == pytest.approx(fs, rel=1e-7)
    assert any("written times are rounded" in h for h in c.history)


def test_time_without_unit_is_assumed_seconds_and_warned(tmp_path):
    path = _write(tmp_path, "nu.csv", _table(["t", "A (m/s2)", "B (m/s2)"], [T, A, B]))
    with pytest.warns(UserWarning, match="assumed seconds"):
        c = read_export(path, _map(time_column="t"))
    assert c.fs_hz == FS and any("assumed seconds" in h for h in c.history)
    c = read_export(path, _map(time_column="t", time_units="ms"))
    assert c.fs_hz == pytest.approx(1000 * FS)


def test_speed_column_mean_and_spread(tmp_path):
    speed = 100.0 + 1.0 * np.sin(T)                                  # ±1 % at most (0.56 % over the record)
    path = _write(tmp_path, "s.csv", _table(["Time (s)", "A (m/s2)", "B (m/s2)", "GPS speed (km/h)"],
                                             [T, A, B, speed]))
    c = read_export(path, _map(speed_kmh=None, speed_column="GPS speed"))
    assert c.speed_kmh == pytest.approx(np.mean(speed)) and c.speed_profile is None
    assert any("mean of column 'GPS speed (km/h)'" in h for h in c.history)
    assert not any("speed profile" in h for h in c.history)
    assert c.extra["speed_kmh_min"] == pytest.approx(speed.min()) and "speed_kmh_std" in c.extra
    fast = np.linspace(90.0, 110.0, N)                               # 20 %
    path = _write(tmp_path, "s2.csv", _table(["Time (s)", "A (m/s2)", "B (m/s2)", "v (m/s)"],
                                              [T, A, B, fast / 3.6]))
    with pytest.raises(CrossingFormatError, match="reads a changing speed up to 10 % of the mean") as err:
        read_export(path, _map(speed_kmh=None, speed_column="v"))
    assert "s2.csv" in str(err.value) and "cut the file to the bridge passage" in str(err.value)
    assert "\n" not in str(err.value)


def test_the_speed_limit_of_a_map_is_identifys():
    from ishm.identification.validate import MAX_SPEED_VARIATION

    assert ColumnMap().max_speed_variation == MAX_SPEED_VARIATION
    assert "max_speed_variation" not in _map().to_dict()
    assert _map(max_speed_variation=0.05).to_dict()["max_speed_variation"] == 0.05


# a longer record for speeds that change: 4 s at FS
T4 = np.arange(400) / FS
SPEED_HEADER = ["Time (s)", "A (m/s2)", "B (m/s2)", "GPS speed (km/h)"]


def _speed_export(tmp_path, name, speeds_kmh, times_s=T4) -> Path:
    """An export of two bogie channels and a speed column (km/h), every value written to the last digit."""
    a, b = 0.3 * np.sin(2 * np.pi * 5 * times_s), 0.2 * np.cos(2 * np.pi * 7 * times_s)
    return _write(tmp_path, name, _table(SPEED_HEADER, [times_s, a, b, speeds_kmh], fmt="%.17g"))


def _speed_map(**changes) -> ColumnMap:
    return _map(**{"speed_kmh": None, "speed_column": "GPS speed", **changes})


@pytest.mark.parametrize("t0", [0.0, 12.0])
def test_a_braking_speed_column_gives_a_speed_profile(tmp_path, t0):
    # braking linearly from 100 to 94 km/h over 4 s, the leading axle on the bridge 0.55 s into the record
    t, te = T4 + t0, t0 + 0.55
    v0, a = 100.0 / 3.6, -6.0 / 3.6 / (T4[-1] - T4[0])               # m/s at t0, m/s²

    def exact_m(x):                                                  # the integral of v0 + a (τ - t0) from te to x
        return v0 * (x - te) + 0.5 * a * ((x - t0) ** 2 - (te - t0) ** 2)

    c = read_export(_speed_export(tmp_path, "brake.csv", 3.6 * (v0 + a * (t - t0)), t), _speed_map(entry_time_s=te))
    p = c.speed_profile
    assert p is not None and p.position_sigma_m is None and c.entry_time_s == te and c.t0_s == t0
    assert p.times_s[0] == t[0] and p.times_s[-1] == t[-1] and np.max(np.diff(p.times_s)) <= 0.1 + 1e-9
    # the trapezoid rule integrates a linear speed exactly, and second-order slopes differentiate it exactly:
    # positions and speeds to rounding
    assert np.max(np.abs(p.position_m - exact_m(p.times_s))) <= 1e-6
    assert np.allclose(p.speed_m_s, v0 + a * (p.times_s - t0), rtol=1e-9, atol=0)
    assert np.max(np.abs(c.positions_m() - exact_m(c.times_s))) <= 1e-6
    x = np.array([0.0, 10.0, 20.0, 30.0])
    w = v0 + a * (te - t0)                                           # speed at the entry, m/s
    t_at = te + (np.sqrt(w**2 + 2 * a * x) - w) / a                  # exact_m(t_at) = x
    assert np.max(np.abs(c.time_at_position_s(x) - t_at)) <= 1e-6
    assert np.allclose(c.axle_entry_times_s(), te + (np.sqrt(w**2 + 2 * a * GEOMETRY.axle_distances_m) - w) / a,
                       rtol=0, atol=1e-6)
    # the representative speed: span + train (10 + 20 m) over the time from entry to the last axle's exit
    assert c.speed_kmh == pytest.approx(3.6 * 30.0 / (t_at[-1] - te), rel=1e-9)
    assert c.extra["speed_kmh_min"] == pytest.approx(94.0) and c.extra["speed_kmh_max"] == pytest.approx(100.0)
    note = next(h for h in c.history if "speed profile" in h)
    assert "speed varies 6.19 %" in note and "the mean while the train is on the bridge" in note


def test_a_gps_like_staircase_speed_gives_the_ramps_positions(tmp_path):
    # a speed logged as GPS does: a ramp (braking at 0.4 m/s²) held over 0.2 s steps, each step holding the
    # ramp's mean over it; the trapezoid rule over the rows blurs each jump over one row interval (0.4 mm)
    te, v0, a = 1.0, 100.0 / 3.6, -0.4
    held_s = np.floor(T4 / 0.2 + 1e-9) * 0.2 + 0.1
    c = read_export(_speed_export(tmp_path, "gps.csv", 3.6 * (v0 + a * held_s)), _speed_map(entry_time_s=te))
    exact_m = v0 * (c.times_s - te) + 0.5 * a * (c.times_s**2 - te**2)
    assert c.speed_profile is not None
    assert np.max(np.abs(c.positions_m() - exact_m)) <= 0.05


def test_a_profile_covers_the_uniform_samples_of_rounded_times(tmp_path):
    # 2400 Hz times written to 1 µs: the uniform sampling's last sample falls a fraction of a µs after the
    # last written time, and the profile runs on to it at the last row's speed (said in the history)
    n, fs, te = 4800, 2400.0, 0.5
    t = np.arange(n) / fs
    v0, a = 100.0 / 3.6, -0.5
    text = _table(SPEED_HEADER, [t, np.sin(t), np.cos(t), 3.6 * (v0 + a * t)], fmt="%.6f")
    c = read_export(_write(tmp_path, "r.csv", text), _speed_map(entry_time_s=te))
    assert c.speed_profile.times_s[-1] >= c.times_s[-1] > float("%.6f" % t[-1])
    assert any("the speed profile reaches it at the last row's speed" in h for h in c.history)
    # the written times and speeds are rounded to 0.5 µs and 0.5e-6 km/h: positions to 0.1 mm
    exact_m = v0 * (c.times_s - te) + 0.5 * a * (c.times_s**2 - te**2)
    assert np.max(np.abs(c.positions_m() - exact_m)) <= 1e-4


def test_a_braking_run_of_7_percent_is_read_under_the_default_limit(tmp_path):
    speeds = np.linspace(100.0, 93.0, T4.size)                       # 7.25 % of the mean
    c = read_export(_speed_export(tmp_path, "b7.csv", speeds), _speed_map(entry_time_s=0.5))
    assert c.speed_profile is not None
    assert c.speed_variation() == pytest.approx(7.0 / 96.5, rel=1e-6)


def test_a_varying_speed_needs_the_entry_in_the_record_and_no_negative_value(tmp_path):
    braking = np.linspace(100.0, 94.0, T4.size)
    path = _speed_export(tmp_path, "brake.csv", braking)
    with pytest.raises(CrossingFormatError, match="outside the record") as err:
        read_export(path, _speed_map(entry_time_s=5.0))
    msg = str(err.value)
    assert "brake.csv" in msg and "'GPS speed (km/h)'" in msg and "\n" not in msg
    assert "cut the export to include the entry" in msg and "constant speed_kmh" in msg
    # a speed read as constant needs no anchor in the record, as before
    flat = read_export(_speed_export(tmp_path, "flat.csv", np.full(T4.size, 100.0)), _speed_map(entry_time_s=5.0))
    assert flat.speed_profile is None and flat.speed_kmh == 100.0
    backwards = braking.copy()
    backwards[10] = -1.0
    with pytest.raises(CrossingFormatError, match="negative") as err:
        read_export(_speed_export(tmp_path, "neg.csv", backwards), _speed_map(entry_time_s=0.5))
    assert "neg.csv, line 12" in str(err.value) and "\n" not in str(err.value)


def test_a_profiles_speed_without_the_time_on_the_bridge_is_said(tmp_path):
    te, v0, a = 0.55, 100.0 / 3.6, -6.0 / 3.6 / T4[-1]
    path = _speed_export(tmp_path, "brake.csv", 3.6 * (v0 + a * T4))
    with pytest.warns(UserWarning, match="the map gives no span_m"):
        c = read_export(path, _speed_map(entry_time_s=te, span_m=None))
    assert c.speed_profile is not None and c.speed_kmh == pytest.approx(np.mean(3.6 * (v0 + a * T4)))
    # entering 3.5 s into a 4 s record: the last axle is 30 m on, not reached; the mean from the entry to the end
    te = 3.5
    with pytest.warns(UserWarning, match="the record ends before the last axle leaves the bridge"):
        c = read_export(path, _speed_map(entry_time_s=te))
    t1 = T4[-1]
    assert c.speed_kmh == pytest.approx(3.6 * (v0 + a * 0.5 * (te + t1)), rel=1e-9)


@pytest.mark.parametrize("npz", [False, True])
def test_a_speed_profile_read_from_an_export_survives_the_native_format(tmp_path, npz):
    from ishm.io.native import read_crossing, write_crossing_npz

    c = read_export(_speed_export(tmp_path, "brake.csv", np.linspace(100.0, 94.0, T4.size)),
                    _speed_map(entry_time_s=0.55))
    path = write_crossing_npz(c, tmp_path / "c.npz") if npz else write_crossing(c, tmp_path / "c.csv", precision=None)
    back = read_crossing(path)
    assert back.speed_profile is not None and back.equals(c)
    assert np.array_equal(back.speed_profile.position_m, c.speed_profile.position_m)
    assert np.array_equal(back.positions_m(), c.positions_m())


def _export_of(crossing: Crossing, tmp_path, name: str, speed_cells=None) -> tuple:
    """(path, column map) of ``crossing`` written as a logger export: time, its channels, a speed column in km/h.

    The speed column holds ``speed_cells`` (text, one per row), by default the crossing's own profile speed at
    each row; the map gives the entry time, span, train and direction.  Every number is written to the last
    digit.
    """
    header = ["Time (s)"] + [f"{ch.name} (m/s2)" for ch in crossing.channels] + ["Speed (km/h)"]
    speeds = 3.6 * crossing.speeds_m_s() if speed_cells is None else speed_cells
    columns = [crossing.times_s, *crossing.data.T, speeds]
    path = _write(tmp_path, name, _table(header, columns, fmt="%.17g"))
    cm = ColumnMap(time_column="Time", speed_column="Speed", entry_time_s=crossing.entry_time_s,
                   span_m=crossing.span_m, train=crossing.train, direction=crossing.direction,
                   channels=tuple(ChannelSpec(ch.name, ch.body, ch.index, ch.position, ch.offset_m)
                                  for ch in crossing.channels))
    return path, cm


@pytest.mark.slow
def test_a_braking_campaign_read_from_exports_identifies_as_the_simulated_one(tmp_path):
    import sim
    from ishm.identification import UNLOADED, identify
    from sim.simulate import SimulationSettings, simulate

    # six runs braking or accelerating by 5-7 % of their speed over their records
    bridge = sim.bridge_preset("fictitious-11")
    settings = SimulationSettings(fs_hz=400.0, channels=("bogies",), noise_rms_m_s2=0.0049, seed=3,
                                  acceleration_m_s2=(-0.15, 0.2, -0.3, 0.3, -0.35, 0.4))
    train = sim.train_preset("articulated-004").with_scatter(0.03, seed=4)
    native = simulate(bridge, train, [100.0, 120.0, 140.0, 160.0, 180.0, 200.0], settings, workers=2)
    exports = [read_export(*_export_of(c, tmp_path, f"run{k}.csv")) for k, c in enumerate(native)]
    for c, e in zip(native, exports):
        assert e.speed_profile is not None and np.array_equal(e.data, c.data)
        # a constant acceleration is a linear speed: the trapezoid rule gives the simulated positions and
        # speed on the bridge to rounding
        assert np.max(np.abs(e.positions_m() - c.positions_m())) <= 1e-6
        assert e.speed_kmh == pytest.approx(c.speed_kmh, rel=1e-9)
    # the same speeds as a GPS logs them: 5 Hz, held between fixes (each the speed mid-interval), 0.1 km/h
    gps = []
    for k, c in enumerate(native):
        held_s = np.minimum(np.floor(c.times_s / 0.2) * 0.2 + 0.1, c.times_s[-1])
        cells = ["%.1f" % v for v in 3.6 * c.speeds_m_s(held_s)]
        gps.append(read_export(*_export_of(c, tmp_path, f"gps{k}.csv", cells)))
        assert np.max(np.abs(gps[-1].positions_m() - c.positions_m())) <= 0.05
    a, b, g = identify(native), identify(exports), identify(gps)
    assert a.refers_to == b.refers_to == g.refers_to == UNLOADED, (a.reason, b.reason, g.reason)
    assert abs(a.frequency_hz - bridge.frequency_hz) <= 2 * a.uncertainty_hz
    # measured: the exact speeds give the same answer to 1e-12 Hz, the GPS-like ones to 0.3 % of the
    # stated uncertainty (0.16 Hz)
    assert abs(b.frequency_hz - a.frequency_hz) <= 0.01 * a.uncertainty_hz
    assert abs(g.frequency_hz - a.frequency_hz) <= 0.1 * a.uncertainty_hz
    assert g.uncertainty_hz == pytest.approx(a.uncertainty_hz, rel=0.05)


def test_position_column_gives_entry_time(tmp_path):
    pos = 1500.0 + 25.0 * T                                          # 90 km/h odometer, m
    path = _write(tmp_path, "p.csv", _table(["Time (s)", "A (m/s2)", "B (m/s2)", "Odometer (km)"],
                                             [T, A, B, pos / 1000], fmt="%.12g"))
    c = read_export(path, _map(entry_time_s=None, position_column="Odometer", bridge_start_m=1510.0))
    assert c.entry_time_s == pytest.approx(0.4, abs=1e-9)
    with pytest.raises(CrossingFormatError, match="never reaches") as err:
        read_export(path, _map(entry_time_s=None, position_column="Odometer", bridge_start_m=1520.0))
    assert "p.csv" in str(err.value)


def test_unmapped_columns_are_ignored_and_listed(tmp_path):
    path = _write(tmp_path, "x.csv", _table(["Time (s)", "A (m/s2)", "Temp (°C)", "B (m/s2)", "Event"],
                                             [T, A, T * 0 + 21, B, ["x"] * N]))
    c = read_export(path, _map())
    assert c.extra["ignored_columns"] == ["Temp (°C)", "Event"] and c.channel_names == ("b2_front", "b2_rear")


def test_full_header_and_default_names(tmp_path):
    path = _basic(tmp_path)
    cm = _map(channels=(ChannelSpec("A (m/s2)", "bridge", None, "mid", 5.0), ChannelSpec("B", "other")))
    c = read_export(path, cm)
    assert c.channel_names == ("bridge_mid", "B")


def test_reverse_direction_uses_the_reversed_train(tmp_path):
    import sim

    path = _basic(tmp_path)
    c = read_export(path, _map(train="articulated-004", direction="reverse"))
    assert c.train.to_dict() == sim.train_preset("articulated-004").reverse().geometry().to_dict()
    assert c.train.axle_bogies[0] == 12 and c.direction == "reverse"
    with pytest.warns(UserWarning, match="direction"):
        c = read_export(path, _map(train="articulated-004", direction=None))
    assert c.direction == "forward" and any("assumed 'forward'" in h for h in c.history)


def test_read_any_dispatches_native_and_sidecars(tmp_path):
    native = write_crossing(read_export(_basic(tmp_path), _map()), tmp_path / "native.csv", precision=None)
    back = read_any(native)
    assert isinstance(back, Crossing) and back.channel_names == ("b2_front", "b2_rear")
    path = _basic(tmp_path, name="run.csv")
    with pytest.raises(CrossingFormatError) as err:
        read_any(path)
    msg = str(err.value)
    assert "run.csv" in msg and "not an ishm crossing CSV" in msg and "\n" not in msg
    for option in ("--time-column", "--channel", "--speed", "--entry-time", "--units", "--map"):
        assert option in msg
    sidecar = tmp_path / "run.ishm.toml"
    sidecar.write_text('time_column = "Time (s)"\nspeed_kmh = 100.0\nentry_time_s = 0.1\n'
                       '[channels.A]\nbody = "bogie"\nindex = 2\nposition = "front"\n', encoding="utf-8")
    assert find_sidecar(path) == sidecar
    c = read_any(path)
    assert c.channel_names == ("b2_front",) and c.extra["ignored_columns"] == ["B (m/s2)"]
    (tmp_path / "run.csv.toml").write_text(sidecar.read_text())
    with pytest.raises(CrossingFormatError, match="several column-map sidecars"):
        read_any(path)
    assert read_any(path, _map()).channel_names == ("b2_front", "b2_rear")   # an explicit map wins


def test_column_map_from_options_matches_the_sidecar():
    cm = ColumnMap.from_options(time_column="Time (s)", speed="135", entry_time="0.055833333333333346",
                                span_m=33.3, train="articulated-004", direction="forward",
                                channel=["AI 1/AI 1=bogie:2:front:1.05", "AI 2/AI 2=bogie:2:rear:-1.05"])
    a = read_export(EXPORTS / "dewesoft.csv", cm)
    b = read_any(EXPORTS / "dewesoft.csv")
    assert np.array_equal(a.data, b.data) and a.metadata()["extra"]["column_map"] == b.extra["column_map"]
    # --map plus overriding options; --units for every channel
    cm = ColumnMap.from_options(map_file=EXPORTS / "catman.toml", speed=140.0, units=["g"])
    assert cm.speed_kmh == 140.0 and all(ch.units == "g" for ch in cm.channels)
    cm = ColumnMap.from_options(map_file=EXPORTS / "catman.toml", speed="GPS (km/h)", units=["AI 1=mg"])
    assert cm.speed_column == "GPS (km/h)" and cm.speed_kmh is None
    assert [ch.units for ch in cm.channels] == ["mg", None]
    with pytest.raises(CrossingFormatError, match="COLUMN=BODY"):
        ColumnMap.from_options(channel=["AI 1"])


def test_column_map_toml_errors(tmp_path):
    bad = _write(tmp_path, "bad.toml", 'time_column = "t"\nspeed = 3\n')
    with pytest.raises(CrossingFormatError, match="unknown key") as err:
        load_column_map(bad)
    assert "bad.toml" in str(err.value)
    broken = _write(tmp_path, "broken.toml", "time_column = \n")
    with pytest.raises(CrossingFormatError, match="not valid TOML"):
        load_column_map(broken)
    wrong = _write(tmp_path, "w.toml", '[channels.A]\nbody = "bogey"\n')
    with pytest.raises(CrossingFormatError, match="bogey"):
        load_column_map(wrong)
    with pytest.raises(CrossingFormatError, match="no such file"):
        load_column_map(tmp_path / "none.toml")
    with pytest.raises(CrossingFormatError, match="not both"):
        _map(speed_column="v")


# =============================================================================== bad files
HEADER = ["Time (s)", "A (m/s2)", "B (m/s2)"]


def _bad_cases():
    good = _table(HEADER, [T, A, B])
    lines = good.splitlines()
    t_dup = T.copy()
    t_dup[7] = t_dup[6]
    t_back = T.copy()
    t_back[[7, 8]] = t_back[[8, 7]]
    return {
        "empty": ("", {}, "empty"),
        "blank lines only": ("\n \n\t\n", {}, "empty"),
        "binary": (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)), {}, "binary"),
        "nan cell": (_table(HEADER, [T, np.where(T == T[5], np.nan, A), B]), {}, "NaN"),
        "inf cell": (_table(HEADER, [T, A, np.where(T == T[9], np.inf, B)]), {}, "inf"),
        "empty cell": ("\n".join(lines[:4] + [lines[4].rsplit(",", 1)[0] + ","] + lines[5:]) + "\n", {}, "empty"),
        "text cell": ("\n".join(lines[:4] + [lines[4].replace(lines[4].split(",")[1], "abc")] + lines[5:]), {},
                      "not a number"),
        "non-monotonic times": (_table(HEADER, [t_back, A, B]), {}, "earlier"),
        "duplicate times": (_table(HEADER, [t_dup, A, B]), {}, "repeats"),
        "ragged row": ("\n".join(lines[:6] + [lines[6] + ",1.0"] + lines[7:]), {}, "field"),
        "truncated row": ("\n".join(lines[:-1] + [lines[-1].split(",")[0]]), {}, "field"),
        "one row": ("\n".join(lines[:2]) + "\n", {}, "only 1 data row"),
        "header only": (lines[0] + "\n", {}, "no data rows"),
        "no header": ("\n".join(lines[1:]), {}, "no header"),
        "no channel in map": (good, {"channels": ()}, "names no channel"),
        "only a time column": ("Time (s)\n" + "\n".join(f"{t}" for t in T), {}, "no delimiter"),
        "missing channel": (_table(["Time (s)", "A (m/s2)", "C (m/s2)"], [T, A, B]), {}, "not a column"),
        "missing speed": (good, {"speed_kmh": None}, "no train speed"),
        "missing entry time": (good, {"entry_time_s": None}, "no entry time"),
        "missing time column": (good, {"time_column": None}, "no time column"),
        "unknown unit": (_table(["Time (s)", "A (furlong/fortnight2)", "B (m/s2)"], [T, A, B]), {},
                         "unknown acceleration unit"),
        "no unit": (_table(["Time (s)", "A", "B (m/s2)"], [T, A, B]), {}, "gives no unit"),
        "unknown time unit": (_table(["Time (d)", "A (m/s2)", "B (m/s2)"], [T, A, B]), {}, "unknown time unit"),
        "mixed decimals": (_table(HEADER, [T, A, B], delimiter=";", decimal=",").replace("0,0", "0.0", 1), {},
                           "mixes decimal"),
        "wrong delimiter": (good.replace(",", "|"), {}, "no delimiter"),
        "bogie not in train": (good, {"channels": (ChannelSpec("A", "bogie", 7, "front"),)}, "names no bogie"),
        "fs_hz disagrees": (good, {"fs_hz": 200.0}, "fs_hz"),
        "native crossing as export": ("# ishm-crossing 1\n" + good, {}, "crossing CSV"),
    }


BAD = _bad_cases()


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_file_gives_one_line_error_naming_the_file(tmp_path, case):
    content, changes, fragment = BAD[case]
    path = _write(tmp_path, "bad-export.csv", content)
    with pytest.raises(CrossingFormatError) as err:
        read_export(path, _map(**changes))
    msg = str(err.value)
    assert "\n" not in msg and "bad-export.csv" in msg, msg
    assert fragment.lower() in msg.lower(), msg


@pytest.mark.parametrize("reader", [read_any, lambda p: read_export(p, _map())])
def test_directory_and_missing_file(tmp_path, reader):
    for path, fragment in ((tmp_path, "directory"), (tmp_path / "nope.csv", "no such file")):
        with pytest.raises(CrossingFormatError, match=fragment) as err:
            reader(path)
        assert "\n" not in str(err.value) and path.name in str(err.value)


def test_latin1_and_utf16_exports(tmp_path):
    text = _table(["Time (s)", "A (m/s²)", "B (m/s²)"], [T, A, B], delimiter="\t", decimal=",",
                  preamble=["Kommentar\t21 °C"])
    for encoding in ("latin-1", "utf-16", "utf-8-sig"):
        c = read_export(_write(tmp_path, f"enc-{encoding}.txt", text, encoding), _map())
        assert np.allclose(c.samples("b2_front"), A, rtol=1e-9)


# =============================================================================== fuzzing
FUZZ_MAP = _map()
GOOD_TEXT = _table(HEADER, [T[:12], A[:12], B[:12]])


@st.composite
def broken_exports(draw):
    """Bytes of a broken (or occasionally still valid) export."""
    kind = draw(st.sampled_from(["bytes", "truncate", "ragged", "nan", "shuffle", "duplicate", "delimiter",
                                 "empty", "header", "garbage", "decimal", "splice"]))
    lines = GOOD_TEXT.splitlines()
    if kind == "bytes":
        return draw(st.binary(max_size=400))
    if kind == "truncate":
        return GOOD_TEXT.encode()[: draw(st.integers(0, len(GOOD_TEXT)))]
    if kind == "empty":
        return draw(st.sampled_from([b"", b"\n", b"   \r\n", b"\xef\xbb\xbf"]))
    if kind == "header":
        return (lines[0] + draw(st.sampled_from(["", "\n", "\n\n", "\n,,\n"]))).encode()
    body = [ln.split(",") for ln in lines[1:]]
    if kind == "ragged":
        k = draw(st.integers(0, len(body) - 1))
        body[k] = body[k][: draw(st.integers(0, 2))] if draw(st.booleans()) else body[k] + ["1.0"]
    elif kind == "nan":
        k, j = draw(st.integers(0, len(body) - 1)), draw(st.integers(0, 2))
        body[k][j] = draw(st.sampled_from(["nan", "NaN", "inf", "-inf", "", "NA", " ", "1e999"]))
    elif kind == "shuffle":
        body = draw(st.permutations(body))
    elif kind == "duplicate":
        k = draw(st.integers(0, len(body) - 1))
        body.insert(k, list(body[k]))
    elif kind == "garbage":
        k, j = draw(st.integers(0, len(body) - 1)), draw(st.integers(0, 2))
        body[k][j] = draw(st.text(max_size=8))
    elif kind == "decimal":
        body = [[c.replace(".", ",") for c in r] for r in body]
    elif kind == "splice":
        k = draw(st.integers(0, len(body)))
        body.insert(k, [draw(st.text(max_size=20))])
    delimiter = draw(st.sampled_from([",", ";", "\t", " ", "|"])) if kind == "delimiter" else ","
    text = delimiter.join(lines[0].split(",")) + "\n" + "\n".join(delimiter.join(r) for r in body)
    return text.encode("utf-8", "surrogatepass") if kind in ("garbage", "splice") else text.encode()


@pytest.fixture(scope="module")
def fuzz_dir():
    with tempfile.TemporaryDirectory() as d:
        yield Path(d)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(content=broken_exports(), resample=st.booleans())
def test_broken_exports_raise_only_clean_errors(fuzz_dir, content, resample):
    path = fuzz_dir / "fuzz-export.csv"
    path.write_bytes(content)
    cm = FUZZ_MAP if not resample else _map(resample=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            c = read_any(path, cm)
        except IshmError as exc:
            msg = str(exc)
            assert "\n" not in msg and "fuzz-export.csv" in msg, msg
        else:
            assert isinstance(c, Crossing) and np.all(np.isfinite(c.data))


def test_column_map_messages_show_numpy_numbers_as_numbers():
    with pytest.raises(CrossingFormatError) as err:
        ColumnMap(fs_hz=np.float64(-5.0))
    assert str(err.value) == "column map: fs_hz = -5.0 must be a positive number"
    with pytest.raises(CrossingFormatError) as err:
        ChannelSpec("A", "bogie", 2, offset_m=np.float64(np.nan))
    assert "np." not in str(err.value) and "offset_m = nan" in str(err.value)
    assert ColumnMap(speed_kmh=np.float32(90.0)).speed_kmh == 90.0          # a numpy number is a number
