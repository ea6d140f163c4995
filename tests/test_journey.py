"""Journeys: recordings in logger formats, GPS, the bridge register, speed profiles and the cut."""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import math

import numpy as np
import pytest

from ishm.cli import main
from ishm.crossing import Channel, Crossing, SpeedProfile, TrainGeometry
from ishm.errors import CrossingFormatError, IshmError, ParameterError
from ishm.io import read_crossing, write_crossing, write_crossing_npz
from ishm.journey.formats import read_recording, write_recording
from ishm.journey.gps import Fixes, fixes_from_recording, from_local_m, read_gpx, read_nmea, to_local_m
from ishm.journey.recording import Recording, RecordedChannel, described_channel
from ishm.journey.register import read_register
from ishm.journey.track import fit_motion, line_path
from ishm.windows import approach_window, bogie_window

START = dt.datetime(2024, 5, 3, 8, 15, 0, 250000, tzinfo=dt.timezone.utc)


def _recording():
    rng = np.random.default_rng(3)
    chans = [RecordedChannel("b1_front", rng.standard_normal(2000), fs_hz=1000.0, t0_s=0.125,
                             meta={"body": "bogie", "index": 1, "position": "front", "offset_m": 1.25}),
             RecordedChannel("c1_rear", rng.standard_normal(2000), fs_hz=1000.0, t0_s=0.125,
                             meta={"body": "carbody", "index": 1, "position": "rear"}),
             RecordedChannel("lat", 47 + 1e-4 * np.arange(15.0), "latitude", "deg", times_s=0.3 + 0.1 * np.arange(15)),
             RecordedChannel("lon", 8 + 1e-4 * np.arange(15.0), "longitude", "deg", times_s=0.3 + 0.1 * np.arange(15))]
    return Recording(START, chans, train={"name": "t", "axle_distances_m": [0.0, 2.5]}, extra={"k": 1})


@pytest.mark.parametrize("suffix", ["mf4", "tdms", "h5"])
def test_recording_round_trip_is_exact(tmp_path, suffix):
    rec = _recording()
    back = read_recording(write_recording(rec, tmp_path / f"journey.{suffix}"))
    assert back.start_time == rec.start_time and back.train == rec.train and back.extra == rec.extra
    for ch in rec.channels:
        got = back.channel(ch.name)
        assert np.array_equal(got.values, ch.values) and np.array_equal(got.times(), ch.times())
        assert (got.fs_hz, got.quantity, got.meta) == (ch.fs_hz, ch.quantity, ch.meta)
    assert [p.name for p in tmp_path.iterdir()] == [f"journey.{suffix}"]      # no temporary left


def test_foreign_hdf5_units_and_wrong_unit(tmp_path):
    h5py = pytest.importorskip("h5py")
    path = tmp_path / "logger.h5"
    with h5py.File(path, "w") as f:
        f.attrs["start_time"] = "2024-05-03T08:15:00Z"
        ds = f.create_dataset("acc/b2_front", data=np.array([0.0, 0.5, 1.0]))
        ds.attrs["unit"] = "g"
        ds.attrs["sampling_rate_hz"] = 2000.0
        t = f.create_dataset("gps/time", data=np.array([0.0, 1.0]))
        for name, v in (("lat", [47.0, 47.001]), ("lon", [8.0, 8.001])):
            d = f.create_dataset(f"gps/{name}", data=np.array(v))
            d.attrs["unit"] = "deg"
            d.attrs["time"] = t.name
    rec = read_recording(path)
    ch = rec.channel("b2_front")
    assert np.allclose(ch.values, [0.0, 0.5 * 9.80665, 9.80665], rtol=0, atol=1e-12)
    assert ch.meta == {"body": "bogie", "index": 2, "position": "front"}
    assert set(rec.position_channels()) == {"latitude", "longitude"}
    with h5py.File(path, "a") as f:
        f["acc/b2_front"].attrs["unit"] = "V"
    with pytest.raises(CrossingFormatError, match="'V', which is not an acceleration unit"):
        read_recording(path)


def test_missing_extra_message(monkeypatch, tmp_path):
    import sys

    monkeypatch.setitem(sys.modules, "asammdf", None)          # as if it were not installed
    (tmp_path / "x.mf4").write_bytes(b"MDF     ")
    with pytest.raises(IshmError, match=r"reading MDF4 needs asammdf: pip install 'ishm\[mdf\]'"):
        read_recording(tmp_path / "x.mf4")


def test_garbage_file_is_a_format_error(tmp_path):
    (tmp_path / "x.mf4").write_bytes(b"not an MDF file")
    with pytest.raises(CrossingFormatError, match="cannot read it as MDF"):
        read_recording(tmp_path / "x.mf4")


def test_projection_of_a_straight_line_at_known_bearing():
    origin, bearing = (46.5, 7.5), math.radians(35.0)
    s = np.linspace(0.0, 5000.0, 11)
    lat, lon = from_local_m(s * math.sin(bearing), s * math.cos(bearing), origin)
    e, n = to_local_m(lat, lon, origin)
    assert np.allclose(np.hypot(e, n), s, atol=1e-6)
    assert np.allclose(np.degrees(np.arctan2(e[1:], n[1:])), 35.0, atol=1e-9)
    # and along the path: equally spaced noiseless fixes give their distances back
    path = line_path(Fixes(20.0 * np.arange(11), lat, lon, None, np.full(11, 1.0)), max_gap_s=30.0)
    assert np.allclose(path.s_m - path.s_m[0], s, atol=1e-3)


def test_nmea_and_gpx(tmp_path):
    def sentence(body):
        c = 0
        for ch in body:
            c ^= ord(ch)
        return f"${body}*{c:02X}"

    lines = [sentence("GPRMC,081500.00,A,4700.000,N,00800.000,E,50.0,60.0,030524,,"),
             sentence("GPGGA,081500.00,4700.000,N,00800.000,E,1,08,1.5,400.0,M,,M,,"),
             sentence("GPGGA,081501.00,4700.010,N,00800.010,E,1,08,2.0,400.0,M,,M,,"),
             "$GPGGA,081502.00,4700.020,N,00800.020,E,1,08,2.0,400.0,M,,M,,*00"]      # bad checksum: no fix
    (tmp_path / "log.nmea").write_text("\n".join(lines) + "\n")
    fixes = read_nmea(tmp_path / "log.nmea", START)
    assert np.allclose(fixes.times_s, [-0.25, 0.75]) and np.allclose(fixes.sigma_m, [4.5, 6.0])
    assert np.allclose(fixes.lat_deg, [47.0, 47 + 0.01 / 60])
    gpx = ('<gpx xmlns="http://www.topografix.com/GPX/1/1"><trk><trkseg>'
           '<trkpt lat="47.0" lon="8.0"><time>2024-05-03T08:15:01Z</time><hdop>1.0</hdop></trkpt>'
           '<trkpt lat="47.001" lon="8.001"><time>2024-05-03T08:15:02Z</time></trkpt></trkseg></trk></gpx>')
    (tmp_path / "log.gpx").write_text(gpx)
    g = read_gpx(tmp_path / "log.gpx", START)
    assert np.allclose(g.times_s, [0.75, 1.75]) and np.allclose(g.sigma_m, [3.0, 5.0])


def test_gps_jumps(tmp_path):
    t = np.arange(20.0)
    lat = 47 + t * 20 / 111_000                     # 20 m/s north
    spike = lat.copy()
    spike[7] += 500 / 111_000
    path = line_path(Fixes(t, spike, np.full(20, 8.0), None, np.full(20, 3.0)))
    assert path.times_s.size == 19 and "rejected the fix at 7.0 s" in path.notes[0]
    step = lat.copy()
    step[7:] += 500 / 111_000
    with pytest.raises(ParameterError, match="jumps 5.. m between 6.0 s and 7.0 s .* and stays there"):
        line_path(Fixes(t, step, np.full(20, 8.0), None, np.full(20, 3.0)))


def test_motion_fit_keeps_constant_speed_and_sees_braking():
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 30.0, 0.5)
    steady = fit_motion(t, 25 * t + 3 * rng.standard_normal(t.size), np.full(t.size, 3.0))
    assert steady.degree == 1 and abs(float(steady.speed_m_s(10.0)) - 25) < 3 * float(steady.speed_sigma_m_s(10.0)[0])
    braking = fit_motion(t, 30 * t - 0.4 * t**2 + 3 * rng.standard_normal(t.size), np.full(t.size, 3.0))
    assert braking.degree >= 2
    assert abs(float(braking.speed_m_s(20.0)) - 14.0) < 4 * float(braking.speed_sigma_m_s(20.0)[0])


REGISTER = """id,support1_km,support2_km,span_m,type,track
A,1.000,1.0333,33.3,steel,1
B,2.500,2.511,11.0,,1
"""


def test_register_and_its_checks(tmp_path):
    (tmp_path / "r.csv").write_text(REGISTER)
    reg = read_register(tmp_path / "r.csv")
    assert [b.id for b in reg.bridges] == ["A", "B"] and reg.bridge("A").type == "steel"
    cases = {"overlap": REGISTER + "C,1.020,1.040,20.0,,1\n",
             "disagrees with the supports": REGISTER.replace("33.3,steel", "40.0,steel"),
             "span_m .m. is missing": REGISTER.replace("11.0,,1", ",,1"),
             "more than once": REGISTER + "A,5.0,5.01,10.0,,1\n"}
    for message, text in cases.items():
        (tmp_path / "bad.csv").write_text(text)
        with pytest.raises(ParameterError, match=message):
            read_register(tmp_path / "bad.csv")
    (tmp_path / "r.toml").write_text('[[bridge]]\nid = "T"\nsupport1_lat = 47.0\nsupport1_lon = 8.0\n'
                                     'support2_lat = 47.0002\nsupport2_lon = 8.0\nspan_m = 22.2\n')
    assert read_register(tmp_path / "r.toml").bridges[0].support2_latlon == (47.0002, 8.0)
    (tmp_path / "other.csv").write_text(REGISTER + "C,1.020,1.040,20.0,,2\n")     # another track may overlap
    assert len(read_register(tmp_path / "other.csv").bridges) == 3


def _profiled_crossing():
    fs, n = 200.0, 2001                                 # 10 s
    t = np.arange(n) / fs
    knots = np.linspace(0.0, 10.0, 41)
    x = 30 * (knots - 4) - 0.75 * (knots**2 - 16)       # braking at 1.5 m/s², at the bridge at t = 4 s
    profile = SpeedProfile(knots, x, 30 - 1.5 * knots)
    geo = TrainGeometry([0.0, 2.5, 17.5, 20.0], (1, 1, 2, 2))
    return Crossing(np.sin(t)[:, None], fs, [Channel("b1_front", "bogie", 1, "front")], speed_kmh=90.0,
                    span_m=20.0, train=geo, speed_profile=profile), geo


def test_speed_profile_drives_axle_times_and_windows():
    c, geo = _profiled_crossing()
    assert abs(c.entry_time_s - 4.0) < 1e-9
    # axle j reaches x = 0 when the leading axle is at a_j: solve 30 τ - 0.75 τ² = a_j (τ from 4 s... exactly)
    tau = np.array([(30 - 1.5 * 4 - math.sqrt((30 - 1.5 * 4) ** 2 - 4 * 0.75 * a)) / 1.5 for a in geo.axle_distances_m])
    assert np.allclose(c.axle_entry_times_s(), 4 + tau, atol=1e-6)
    w, a = bogie_window(c, 1), approach_window(c, 1)
    assert a.end_s == pytest.approx(w.start_s, abs=1e-9)
    # the approach covers the same track as the on-bridge window: the train is faster there, so it is shorter
    x = c.positions_m([a.start_s, a.end_s, w.start_s, w.end_s])
    assert (x[1] - x[0]) == pytest.approx(x[3] - x[2], abs=1e-6) and a.duration_s < w.duration_s
    assert c.speed_variation() == pytest.approx(15 / 22.5, rel=1e-3)


@pytest.mark.parametrize("writer", [write_crossing, write_crossing_npz])
def test_speed_profile_in_the_native_format(tmp_path, writer):
    c, _ = _profiled_crossing()
    back = read_crossing(writer(c, tmp_path / ("c.npz" if writer is write_crossing_npz else "c.csv")))
    assert back.speed_profile is not None and np.array_equal(back.speed_profile.position_m, c.speed_profile.position_m)
    assert back.entry_time_s == c.entry_time_s
    plain = Crossing(np.zeros((10, 1)), 100.0, [Channel("x")], speed_kmh=100.0, entry_time_s=0.01)
    text = (tmp_path / "p.csv")
    write_crossing(plain, text)
    assert "speed_profile" not in text.read_text() and read_crossing(text).speed_profile is None


def test_identify_refuses_a_crossing_whose_speed_varies():
    from ishm.identification import identify

    c, _ = _profiled_crossing()
    with pytest.raises(ParameterError, match="speed varies by 66.7 % across the record"):
        identify([c, c])


def test_cut_bad_inputs_exit_2(tmp_path, capsys):
    rec = _recording()
    rec = Recording(rec.start_time, rec.channels[:2], train=rec.train, source="r")
    path = write_recording(rec, tmp_path / "nogps.h5")
    (tmp_path / "r.csv").write_text(REGISTER)
    out = tmp_path / "out"
    assert main(["cut", str(path), "--register", str(tmp_path / "r.csv"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no position stream" in err[0] and not out.exists()
    (tmp_path / "bad.csv").write_text(REGISTER + "C,1.020,1.040,20.0,,1\n")
    assert main(["cut", str(path), "--register", str(tmp_path / "bad.csv"), "--out", str(out)]) == 2
    assert "overlap" in capsys.readouterr().err and not out.exists()


@pytest.mark.slow
def test_cut_finds_every_passage_of_a_small_journey(tmp_path, capsys):
    import csv

    import sim
    from sim.journey import JourneySettings, LineBridge, register_rows, simulate_journey

    train = sim.train_from("articulated-004")
    bridges = [LineBridge("B1", sim.Bridge.from_frequency(15.0, 8.0, 8000, 0.02, 3), 300.0, 100.0),
               LineBridge("B2", sim.Bridge.from_frequency(20.0, 6.5, 9000, 0.02, 3), 1050.0, 80.0),
               LineBridge("B3", sim.Bridge.from_frequency(11.0, 11.5, 7253, 0.0163, 3), 1750.0, 110.0)]
    settings = JourneySettings(gps_rate_hz=2.0, gps_sigma_m=3.0, gps_dropouts_s=((55.0, 5.0),))
    journey = simulate_journey(bridges, train, settings)
    rows = register_rows(journey, settings)
    with open(tmp_path / "register.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    # an air temperature channel at 1 Hz in K, falling 0.01 K a second: each crossing carries its mean in °C
    t_temp = np.arange(0.0, journey.recording.duration_s, 1.0)
    kelvin = 283.15 - 0.01 * t_temp
    recording = dataclasses.replace(journey.recording, channels=journey.recording.channels + (
        described_channel("air_temperature", kelvin, "K", fs_hz=1.0),))
    write_recording(recording, tmp_path / "journey.mf4")
    out = tmp_path / "cut"
    assert main(["cut", str(tmp_path / "journey.mf4"), "--register", str(tmp_path / "register.csv"),
                 "--gps-sigma", "3", "--out", str(out)]) == 0
    listing = json.loads((out / "cut.json").read_text())
    assert [p["bridge_id"] for p in listing["passages"]] == ["B1", "B2", "B3"]
    assert all(p["status"] == "cut" for p in listing["passages"])
    for p in listing["passages"]:
        c = read_crossing(out / p["file"])
        start = dt.datetime.fromisoformat(c.extra["start_time"].replace("Z", "+00:00"))
        entry = (start - settings.start_time).total_seconds() + c.entry_time_s
        error_m = (entry - journey.entry_times_s[p["bridge_id"]]) * journey.speeds_kmh[p["bridge_id"]] / 3.6
        assert abs(error_m) < settings.gps_sigma_m              # within the GPS error
        seconds = (start - settings.start_time).total_seconds() + np.arange(c.n_samples) / c.fs_hz
        inside = (t_temp >= seconds[0]) & (t_temp <= seconds[-1])
        assert abs(c.extra["temperature_c"] - np.mean(kelvin[inside] - 273.15)) < 1e-3
        assert abs(c.speed_kmh - journey.speeds_kmh[p["bridge_id"]]) < 2.0
        assert c.extra["bridge_id"] == p["bridge_id"] and c.speed_profile is None
    assert listing["dropouts_s"]                                # the dropout is reported


SHUTTLE_REGISTER = "id,support1_km,support2_km,span_m\nA,1.000,1.020,20.0\n"
TRAIN_4 = {"name": "t", "axle_distances_m": [0.0, 2.5, 17.5, 20.0], "axle_bogies": [1, 1, 2, 2]}


def _chainage_recording(chainage_of, duration_s, *, train=TRAIN_4, fs_hz=50.0, gps_hz=2.0, acc_from_s=0.0):
    """A recording with one bogie channel (noise, from ``acc_from_s`` on) and the chainage stream
    ``chainage_of(t)`` (m) at ``gps_hz``."""
    rng = np.random.default_rng(7)
    n = int((duration_s - acc_from_s) * fs_hz) + 1
    t_fix = np.arange(0.0, duration_s + 1e-9, 1.0 / gps_hz)
    chans = [RecordedChannel("b1_front", rng.standard_normal(n), fs_hz=fs_hz, t0_s=acc_from_s,
                             meta={"body": "bogie", "index": 1, "position": "front"}),
             RecordedChannel("km", chainage_of(t_fix), "chainage", "m", times_s=t_fix)]
    return Recording(START, chans, train=train, source="shuttle")


def test_cut_finds_both_passages_of_a_shuttle_run(tmp_path):
    """Out at 20 m/s to chainage 2000 m and back: entry at the first support (1000 m) at 50 s going out,
    at the second (1020 m) at 100 + 980 / 20 = 149 s coming back."""
    from ishm.journey.cut import cut_journey

    (tmp_path / "r.csv").write_text(SHUTTLE_REGISTER)
    rec = _chainage_recording(lambda t: np.where(t <= 100.0, 20.0 * t, 2000.0 - 20.0 * (t - 100.0)), 200.0)
    result = cut_journey(rec, read_register(tmp_path / "r.csv"))
    assert [p.reason for p in result.passages] == [None, None]
    for p, truth_s in zip(result.passages, (50.0, 149.0)):
        entry = dt.datetime.fromisoformat(p.entry_time.replace("Z", "+00:00"))
        assert abs((entry - START).total_seconds() - truth_s) < 1e-6          # when the stream passes the support
        c = p.crossing
        start = dt.datetime.fromisoformat(c.extra["start_time"].replace("Z", "+00:00"))
        assert abs((start - START).total_seconds() + c.entry_time_s - truth_s) < 0.01   # noise-free fixes
        assert abs(c.speed_kmh - 72.0) < 0.01
        x_first = -float(c.speed_kmh / 3.6 * c.entry_time_s)                # the record starts 120 m before
        assert abs(x_first + 120.0) < 0.5


def _nmea(body):
    c = 0
    for ch in body:
        c ^= ord(ch)
    return f"${body}*{c:02X}"


def test_nmea_fix_just_after_midnight_before_the_next_rmc_is_on_the_new_day(tmp_path):
    lines = [_nmea("GPRMC,235959.50,A,4700.000,N,00800.000,E,50.0,60.0,310524,,"),
             _nmea("GPGGA,235959.50,4700.000,N,00800.000,E,1,08,1.0,400.0,M,,M,,"),
             _nmea("GPGGA,000000.00,4700.001,N,00800.000,E,1,08,1.0,400.0,M,,M,,"),     # no RMC of 1 June yet
             _nmea("GPGGA,000000.25,4700.002,N,00800.000,E,1,08,1.0,400.0,M,,M,,"),
             _nmea("GPRMC,000000.50,A,4700.003,N,00800.000,E,50.0,60.0,010624,,"),
             _nmea("GPGGA,000000.50,4700.003,N,00800.000,E,1,08,1.0,400.0,M,,M,,")]
    (tmp_path / "log.nmea").write_text("\n".join(lines) + "\n")
    start = dt.datetime(2024, 5, 31, 23, 59, 0, tzinfo=dt.timezone.utc)
    fixes = read_nmea(tmp_path / "log.nmea", start)
    assert np.allclose(fixes.times_s, [59.5, 60.0, 60.25, 60.5], rtol=0, atol=1e-9)
    assert np.allclose(fixes.lat_deg, 47 + np.array([0.0, 0.001, 0.002, 0.003]) / 60, rtol=0, atol=1e-12)


@pytest.mark.parametrize("option, value, message", [
    ("--gps-sigma", "-3", "argument --gps-sigma: -3 must be a finite number > 0 m"),
    ("--gps-sigma", "0", "argument --gps-sigma: 0 must be a finite number > 0 m"),
    ("--min-speed", "-5", "argument --min-speed: -5 must be a finite number > 0 km/h"),
    ("--max-speed", "inf", "argument --max-speed: inf must be a finite number > 0 km/h"),
    ("--max-gap", "0", "argument --max-gap: 0 must be a finite number > 0 s"),
    ("--approach", "-1", "argument --approach: -1 must be a finite number > 0 m"),
    ("--exit", "x", "argument --exit: x must be a finite number > 0 m"),
    ("--antenna-offset", "nan", "argument --antenna-offset: nan must be a finite number (m)"),
    ("--min-speed", "400", "--min-speed 400 km/h must be below --max-speed 360 km/h"),
])
def test_cut_numeric_options_are_checked_and_named(tmp_path, capsys, option, value, message):
    (tmp_path / "r.csv").write_text(REGISTER)
    out = tmp_path / "out"
    status = main(["cut", "journey.mf4", "--register", str(tmp_path / "r.csv"), option, value, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and message in err[0] and not out.exists(), err


def test_a_stated_gps_error_must_be_positive(tmp_path):
    (tmp_path / "log.nmea").write_text(_nmea("GPGGA,081500.00,4700.000,N,00800.000,E,1,08,1.5,400.0,M,,M,,") + "\n"
                                       + _nmea("GPGGA,081501.00,4700.010,N,00800.010,E,1,08,1.5,400.0,M,,M,,") + "\n")
    with pytest.raises(ParameterError, match=r"^sigma_m=0 must be a finite number > 0 m"):
        read_nmea(tmp_path / "log.nmea", START, sigma_m=0.0)
    with pytest.raises(ParameterError, match=r"^sigma_m=-3 must be a finite number > 0 m"):
        fixes_from_recording(_recording(), sigma_m=-3.0)


def test_register_not_utf8_or_with_extra_cells_is_refused(tmp_path, capsys):
    (tmp_path / "latin1.csv").write_bytes("id,support1_km,support2_km,span_m,type\nA,1.0,1.02,20,Brücke\n"
                                          .encode("latin-1"))
    with pytest.raises(ParameterError, match=r"latin1.csv: not UTF-8 text \(a byte 0xfc .*save it as UTF-8"):
        read_register(tmp_path / "latin1.csv")
    (tmp_path / "extra.csv").write_text("id,support1_km,support2_km,span_m\nA,1.0,1.02,20\nB,2.0,2.02,20,steel\n")
    with pytest.raises(ParameterError, match=r"extra.csv, row 3: 5 cells but the header has 4 columns"):
        read_register(tmp_path / "extra.csv")
    for name in ("latin1.csv", "extra.csv"):
        out = tmp_path / "out"
        assert main(["cut", "journey.mf4", "--register", str(tmp_path / name), "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and name in err[0] and "Traceback" not in err[0] and not out.exists()


def _shuttle_files(tmp_path, register=SHUTTLE_REGISTER):
    (tmp_path / "r.csv").write_text(register)
    rec = _chainage_recording(lambda t: np.where(t <= 100.0, 20.0 * t, 2000.0 - 20.0 * (t - 100.0)), 200.0)
    return write_recording(rec, tmp_path / "shuttle.h5"), tmp_path / "r.csv"


def test_cut_refuses_bridge_ids_sharing_a_folder(tmp_path, capsys):
    from ishm.journey.cut import cut_journey, write_cut

    register = SHUTTLE_REGISTER.replace("A,", "A/1,") + "A_1,1.500,1.520,20.0\n"
    recording, reg = _shuttle_files(tmp_path, register)
    result = cut_journey(read_recording(recording), read_register(reg))
    message = "bridge ids 'A/1' and 'A_1' would share the folder 'A_1' of the cut"
    with pytest.raises(ParameterError, match=message):
        write_cut(result, tmp_path / "lib")
    assert not (tmp_path / "lib").exists()
    out = tmp_path / "out"
    assert main(["cut", str(recording), "--register", str(reg), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and not out.exists()


def test_cut_refuses_a_folder_that_holds_a_cut(tmp_path, capsys):
    recording, reg = _shuttle_files(tmp_path)
    out = tmp_path / "out"
    assert main(["cut", str(recording), "--register", str(reg), "--out", str(out)]) == 0
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    assert main(["cut", str(recording), "--register", str(reg), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"ishm: error: --out {out} already holds a cut; choose a new folder"]
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before          # nothing touched


def test_cut_lists_a_passage_whose_speed_varies_more_than_identify_takes(tmp_path):
    """Braking at 0.3 m/s² from 30 m/s at chainage 0: the record runs from 120 m before the bridge
    (880 m) to the last axle 60 m past it (1100 m), where v = sqrt(900 - 0.6 x)."""
    from ishm.identification.validate import MAX_SPEED_VARIATION
    from ishm.journey.cut import cut_journey, write_cut

    (tmp_path / "r.csv").write_text(SHUTTLE_REGISTER)
    rec = _chainage_recording(lambda t: 30.0 * t - 0.15 * t**2, 100.0)
    result = cut_journey(rec, read_register(tmp_path / "r.csv"), fixes=fixes_from_recording(rec, sigma_m=0.5))
    (p,) = result.passages
    v_in, v_out = math.sqrt(900 - 0.6 * 880), math.sqrt(900 - 0.6 * 1100)
    truth = 100 * (v_in - v_out) / (0.5 * (v_in + v_out))          # v is linear in t: its time mean is the midpoint
    assert truth > 100 * MAX_SPEED_VARIATION and p.crossing is None
    shown = float(p.reason.split("speed varies by ")[1].split(" %")[0])
    assert abs(shown - truth) < 0.2                                  # the record's ends to a sample or two
    assert p.reason.endswith(f"over the passage: ishm identify refuses crossings above {100 * MAX_SPEED_VARIATION:g} %")
    write_cut(result, tmp_path / "out")
    (entry,) = json.loads((tmp_path / "out" / "cut.json").read_text())["passages"]
    assert entry["status"] == "skipped" and entry["reason"] == p.reason and not (tmp_path / "out" / "A").exists()


def test_cut_reports_each_skip_and_note_once_and_lists_notes_in_cut_json(tmp_path, capsys):
    """At 20 m/s from chainage 0, the accelerometers from 48.5 s: bridge B (at 400 m, passed at 20 s) is not
    recorded; bridge A (at 1000 m, 50 s) gets 30 m of approach, under the 20 + 2.5 + 30 m the cancellation needs."""
    (tmp_path / "r.csv").write_text(SHUTTLE_REGISTER + "B,0.400,0.420,20.0\n")
    rec = _chainage_recording(lambda t: 20.0 * t, 100.0, acc_from_s=48.5)
    path = write_recording(rec, tmp_path / "late.h5")
    out = tmp_path / "out"
    assert main(["cut", str(path), "--register", str(tmp_path / "r.csv"), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    note = "approach track 30 m, under the 52 m the cross-run cancellation needs: the record starts too late"
    assert err.count(note) == 1 and err.count("the accelerometer channels do not record this passage") == 1
    assert len(err.strip().splitlines()) == 2
    by_id = {p["bridge_id"]: p for p in json.loads((out / "cut.json").read_text())["passages"]}
    assert by_id["A"]["status"] == "cut" and by_id["A"]["notes"] == [note]
    assert by_id["B"]["status"] == "skipped" and by_id["B"]["notes"] == []
