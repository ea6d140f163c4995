"""Simulated journeys as files: the line description, the speeds of journeys, GPS logs, ``ishm simulate-journey``."""

from __future__ import annotations

import datetime as dt
import json
import math

import numpy as np
import pytest

from ishm.cli import main
from ishm.errors import ParameterError
from ishm.interrupt import Interrupted
from ishm.journey.gps import Fixes, from_local_m, read_gpx, read_nmea, write_gpx, write_nmea
from sim.line import journey_speeds, line_preset, read_line

START = dt.datetime(2024, 5, 3, 23, 59, 50, tzinfo=dt.timezone.utc)      # the log runs past midnight

LINE_CSV = """id,chainage_m,span_m,frequency_hz,mass_kg_m,damping,speed_kmh
B1,400,15,8.0,8000,0.02,100
B2,900,11,11.5,7253,0.0163,90
"""

LINE_TOML = """[line]
origin_lat = 46.5
origin_lon = 7.4
bearing_deg = 20.0
end_m = 1400.0

[[bridge]]
id = "B1"
chainage_m = 400.0
span_m = 15.0
frequency_hz = 8.0

[[bridge]]
id = "B2"
chainage_m = 900.0
span_m = 11.0
frequency_hz = 11.5
mass_kg_m = 7253.0
"""


def test_line_description_csv_toml_and_checks(tmp_path):
    (tmp_path / "l.csv").write_text(LINE_CSV)
    line = read_line(tmp_path / "l.csv")
    assert [b.id for b in line.bridges] == ["B1", "B2"] and [b.speed_kmh for b in line.bridges] == [100.0, 90.0]
    assert line.bridges[1].bridge.frequencies_hz[0] == pytest.approx(11.5, rel=1e-12)
    (tmp_path / "l.toml").write_text(LINE_TOML)
    t = read_line(tmp_path / "l.toml")
    assert (t.origin, t.bearing_deg, t.end_m) == ((46.5, 7.4), 20.0, 1400.0)
    assert t.bridges[0].bridge.mass_per_length_kg_m == 8000.0 and math.isnan(t.bridges[0].speed_kmh)
    cases = {"overlap": LINE_CSV + "B3,905,20,6.0,8000,0.02,100\n",
             "more than once": LINE_CSV + "B1,2000,20,6.0,8000,0.02,100\n",
             "frequency_hz is missing": LINE_CSV.replace("11,11.5,", "11,,"),
             r"unknown column\(s\) \['colour'\]": LINE_CSV.replace("speed_kmh", "colour"),
             "damping=1.5 must be a ratio": LINE_CSV.replace("0.0163", "1.5")}
    for message, text in cases.items():
        (tmp_path / "bad.csv").write_text(text)
        with pytest.raises(ParameterError, match=message):
            read_line(tmp_path / "bad.csv")
    with pytest.raises(ParameterError, match="unknown line preset 'nowhere'"):
        line_preset("nowhere")


def test_journey_speeds_pass_every_bridge_at_every_speed():
    line = line_preset("demo-line")
    speeds = journey_speeds(line, "80:130", 5)
    grid = [80.0, 92.5, 105.0, 117.5, 130.0]
    for i in range(len(line.bridges)):                      # each bridge: every speed of the range, once
        assert sorted(v[i] for v in speeds) == pytest.approx(grid, abs=1e-12)
    assert all(len(set(v)) == len(line.bridges) for v in speeds)        # the train changes speed between bridges
    assert journey_speeds(line, "80:130", 1) == [(105.0,) * 3]
    assert journey_speeds(line, None, 2) == journey_speeds(line, "80:130", 2)     # the line states no speeds
    assert journey_speeds(line, "90,110,100", 2) == [(90.0, 110.0, 100.0)] * 2
    for spec, message in (("130:80", "0 < START < STOP"), ("90,110", "2 speeds for 3 bridges"),
                          ("fast", "must be km/h"), ("-5", "positive")):
        with pytest.raises(ParameterError, match=message):
            journey_speeds(line, spec, 3)


def _fixes():
    t = np.arange(0.0, 30.0, 0.5)                           # 23:59:50 to 00:00:19.5
    lat, lon = from_local_m(25.0 * t * math.sin(1.0), 25.0 * t * math.cos(1.0), (-33.9, -70.6))     # S and W
    return Fixes(t, lat, lon, None, np.linspace(1.5, 6.0, t.size), "test")


@pytest.mark.parametrize("kind", ["nmea", "gpx"])
def test_gps_log_round_trip(tmp_path, kind):
    fixes = _fixes()
    writer, reader = (write_nmea, read_nmea) if kind == "nmea" else (write_gpx, read_gpx)
    back = reader(writer(fixes, START, tmp_path / f"log.{kind}"), START)
    assert np.allclose(back.times_s, fixes.times_s, rtol=0, atol=1e-6)
    assert np.allclose(back.lat_deg, fixes.lat_deg, rtol=0, atol=2e-8)      # 1e-6 minute: 2 mm
    assert np.allclose(back.lon_deg, fixes.lon_deg, rtol=0, atol=2e-8)
    assert np.allclose(back.sigma_m, fixes.sigma_m, rtol=0, atol=2e-3)      # HDOP to 3 decimals x 3 m
    assert [p.name for p in tmp_path.iterdir()] == [f"log.{kind}"]


def _run(argv, capsys):
    status = main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err.strip().splitlines()


@pytest.mark.parametrize("extra, message", [
    (["--speed", "130:80"], "0 < START < STOP"),
    (["--dropout", "40"], "is not a dropout START:LENGTH"),
    (["--bridges", "nowhere.csv"], "no such line description"),
    (["--gps-rate", "0"], "argument --gps-rate: 0 must be a finite number > 0 Hz"),
    (["--fs", "-1"], "argument --fs: -1 must be a finite number > 0 Hz"),
    (["--gps-sigma", "-3"], "argument --gps-sigma: -3 must be a finite number >= 0 m"),
    (["--fs", "nan"], "argument --fs: nan must be a finite number > 0 Hz"),
    (["--start", "2024-05-01T08:00"], "with its time zone"),
])
def test_simulate_journey_bad_input_exit_2_nothing_written(tmp_path, capsys, extra, message):
    out = tmp_path / "out"
    status, _, err = _run(["simulate-journey", "--out", str(out), *extra], capsys)
    assert status == 2 and len(err) == 1 and message in err[0] and not out.exists()


def test_simulate_journey_bridges_too_close_refused_before_work(tmp_path, capsys):
    (tmp_path / "l.csv").write_text(LINE_CSV.replace("B2,900", "B2,450"))
    status, _, err = _run(["simulate-journey", "--bridges", str(tmp_path / "l.csv"), "--out", str(tmp_path / "o")],
                          capsys)
    assert status == 2 and len(err) == 1 and "too close to the one before" in err[0]
    assert not (tmp_path / "o").exists()


def test_simulate_journey_interrupt_stops_and_says_what_is_left(tmp_path, capsys, monkeypatch):
    import sim.journey_folder as jf
    from ishm.journey.recording import Recording, RecordedChannel
    from sim.journey import Journey

    calls = []

    def fake_simulate(bridges, train, settings):
        calls.append(settings.start_time)
        if len(calls) > 1:
            raise KeyboardInterrupt                       # Ctrl-C during the second journey
        t = np.arange(0.0, 10.0, 1.0)
        lat, lon = from_local_m(20 * t, 0 * t, settings.origin)
        rec = Recording(settings.start_time, [RecordedChannel("b1_front", np.zeros(100), fs_hz=10.0,
                                                              meta={"body": "bogie", "index": 1}),
                                              RecordedChannel("lat", lat, "latitude", "deg", times_s=t),
                                              RecordedChannel("lon", lon, "longitude", "deg", times_s=t)])
        return Journey(rec, tuple(bridges), {b.id: 1.0 for b in bridges}, {b.id: b.speed_kmh for b in bridges}, {})

    monkeypatch.setattr(jf, "simulate_journey", fake_simulate)
    out = tmp_path / "out"
    status, _, err = _run(["simulate-journey", "--journeys", "3", "--fs", "500", "-q", "--format", "h5",
                           "--out", str(out)], capsys)
    assert status == 130 and len(calls) == 2
    assert err == [f"ishm: interrupted (SIGINT): 1 of 3 journeys written to {out}, no journeys.json"]
    assert sorted(p.name for p in out.iterdir()) == ["journey_01.h5", "register.csv"]     # no temporaries
    with pytest.raises(Interrupted):
        jf.simulate_journeys_to_folder(line_preset("demo-line"), __import__("sim").train_from("articulated-004"),
                                       [(100.0,) * 3] * 2, tmp_path / "again")


def test_cut_needs_one_gps_log_per_recording(tmp_path, capsys):
    (tmp_path / "r.csv").write_text("id,support1_km,support2_km,span_m\nA,1.0,1.02,20\n")
    status, _, err = _run(["cut", "a.mf4", "b.mf4", "--gps", "a.nmea", "--register", str(tmp_path / "r.csv"),
                           "--out", str(tmp_path / "cut")], capsys)
    assert status == 2 and len(err) == 1 and "--gps is given 1 time(s) for 2 recording(s)" in err[0]
    assert not (tmp_path / "cut").exists()


@pytest.mark.slow
def test_simulated_journeys_round_trip_and_cut_finds_every_bridge(tmp_path, capsys):
    from ishm.io import read_crossing
    from ishm.journey.formats import read_recording
    from ishm.journey.register import read_register

    (tmp_path / "line.toml").write_text(LINE_TOML)
    out = tmp_path / "j"
    status, printed, _ = _run(["simulate-journey", "--bridges", str(tmp_path / "line.toml"), "--journeys", "2",
                               "--speed", "85:115", "--fs", "500", "--channels", "b1_front,b1_rear,b2_front",
                               "--gps-log", "nmea", "--dropout", "1:4", "--format", "tdms", "--seed", "3",
                               "--start", "2024-06-01T22:00:00+02:00", "--out", str(out)], capsys)
    assert status == 0
    assert sorted(p.name for p in out.iterdir()) == ["journey_01.nmea", "journey_01.tdms", "journey_02.nmea",
                                                     "journey_02.tdms", "journeys.json", "register.csv"]
    assert len([ln for ln in printed.splitlines() if ln.startswith("wrote ")]) == 6    # a line per file
    truth = json.loads((out / "journeys.json").read_text())["journeys"]
    register = read_register(out / "register.csv")
    assert [b.id for b in register.bridges] == ["B1", "B2"] and [b.span_m for b in register.bridges] == [15.0, 11.0]
    assert [b.frequency_hz for b in register.bridges] == pytest.approx([8.0, 11.5], rel=1e-6)
    for k, j in enumerate(truth):
        rec = read_recording(out / j["recording"])
        assert rec.start_time == dt.datetime(2024, 6, 1 + k, 20, 0, tzinfo=dt.timezone.utc)
        assert [c.name for c in rec.acceleration_channels()] == ["b1_front", "b1_rear", "b2_front"]
        assert not rec.position_channels()                            # the GPS went into the log
        assert rec.duration_s == pytest.approx(j["duration_s"], abs=1e-3)
        fixes = read_nmea(out / j["gps_log"], rec.start_time)
        assert np.all((fixes.times_s < 1.0) | (fixes.times_s > 5.0)) and np.allclose(fixes.sigma_m, 3.0, atol=2e-3)
        assert fixes.times_s.size == pytest.approx(2.0 * rec.duration_s - 8, abs=2)   # 2 Hz, 4 s out
    assert [b["speed_kmh"] for b in truth[0]["bridges"]] == [85.0, 115.0]
    assert [b["speed_kmh"] for b in truth[1]["bridges"]] == [115.0, 85.0]
    cut = tmp_path / "cut"
    status, printed, _ = _run(["cut", str(out / "journey_01.tdms"), str(out / "journey_02.tdms"), "--gps",
                               str(out / "journey_01.nmea"), "--gps", str(out / "journey_02.nmea"),
                               "--register", str(out / "register.csv"), "--out", str(cut)], capsys)
    assert status == 0
    listing = json.loads((cut / "cut.json").read_text())
    assert len(listing["recordings"]) == 2
    passages = {(p["bridge_id"], p["passage"]): p for p in listing["passages"]}
    assert sorted(passages) == [("B1", 1), ("B1", 2), ("B2", 1), ("B2", 2)]
    for (bid, number), p in passages.items():
        assert p["status"] == "cut"
        j = truth[number - 1]
        b = next(b for b in j["bridges"] if b["id"] == bid)
        c = read_crossing(cut / p["file"])
        start = dt.datetime.fromisoformat(c.extra["start_time"].replace("Z", "+00:00"))
        journey_start = dt.datetime.fromisoformat(j["start_time"].replace("Z", "+00:00"))
        error_m = ((start - journey_start).total_seconds() + c.entry_time_s - b["entry_time_s"]) * b["speed_kmh"] / 3.6
        assert abs(error_m) < 3.0                                    # within the GPS error (3 m, 1 sigma)
        assert c.speed_kmh == pytest.approx(b["speed_kmh"], abs=2.0)
    assert json.loads((cut / "B1" / "manifest.json").read_text())["crossings"][1]["passage"] == 2


@pytest.mark.parametrize("field, value, message", [
    ("fs_hz", -1.0, "fs_hz=-1 must be a finite number > 0 Hz"),
    ("gps_rate_hz", 0.0, "gps_rate_hz=0 must be a finite number > 0 Hz"),
    ("gps_sigma_m", -3.0, "gps_sigma_m=-3 must be a finite number >= 0 m"),
])
def test_journey_settings_check_each_value_on_its_own(field, value, message):
    from sim.journey import JourneySettings

    with pytest.raises(ParameterError, match=f"^{message}"):
        JourneySettings(**{field: value})
