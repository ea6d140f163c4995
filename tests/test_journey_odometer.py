"""ishm cut with a travelled-distance (odometer) stream: anchored by a start chainage, or tied to the GPS fixes.

Every recording here follows one analytic motion of the leading axle along a straight line (chainage x, m):
25 m/s from x = 200 m at t = 0 up to x = 1400 m, a constant deceleration to 20 m/s at x = 2100 m, then 20 m/s to
x = 3000 m.  Bridge A (33.3 m) starts at x = 1000 m, bridge B (11 m) at x = 2500 m, each passed at constant speed
over its whole record, so the truth is the time the motion reaches each first support.
"""

from __future__ import annotations

import datetime as dt
import json
import math

import numpy as np
import pytest

from ishm.cli import main
from ishm.crossing import Channel, Crossing
from ishm.io import read_crossing, write_crossing
from ishm.journey.cut import cut_journey
from ishm.journey.formats import read_recording, write_recording
from ishm.journey.gps import from_local_m
from ishm.journey.odometer import OdometerError, StartChainage, distance_stream
from ishm.journey.recording import Recording, RecordedChannel
from ishm.journey.register import read_register

START = dt.datetime(2024, 5, 3, 8, 15, 0, tzinfo=dt.timezone.utc)
TRAIN_4 = {"name": "t", "axle_distances_m": [0.0, 2.5, 17.5, 20.0], "axle_bogies": [1, 1, 2, 2]}
BRIDGES = {"A": (1000.0, 33.3), "B": (2500.0, 11.0)}
X0_M, X_END_M = 200.0, 3000.0
ORIGIN, BEARING = (47.0, 8.0), math.radians(60.0)
CHAINAGE_REGISTER = "id,support1_km,support2_km,span_m\nA,1.000,1.0333,33.3\nB,2.500,2.511,11.0\n"
# chainage counted the other way (down the line): x -> 3200 - x
DOWN_REGISTER = "id,support1_km,support2_km,span_m\nA,2.200,2.1667,33.3\nB,0.700,0.689,11.0\n"


def _motion():
    """Leading-axle chainage over time and its inverse (m, s since the start)."""
    x = np.arange(X0_M, X_END_M + 1.0, 0.01)
    v = np.where(x < 1400.0, 25.0, np.where(x >= 2100.0, 20.0, np.sqrt(np.maximum(
        625.0 + 2 * (400.0 - 625.0) / (2 * 700.0) * (x - 1400.0), 0.0))))
    t = np.concatenate([[0.0], np.cumsum(0.5 * (1 / v[1:] + 1 / v[:-1]) * np.diff(x))])
    return (lambda times: np.interp(times, t, x)), (lambda pos: np.interp(pos, x, t))


X_OF_T, T_OF_X = _motion()
DURATION_S = float(T_OF_X(X_END_M - 1.0))
TRUTH_S = {b: float(T_OF_X(x)) for b, (x, _) in BRIDGES.items()}
SPEED_MS = {"A": 25.0, "B": 20.0}


def _recording(position: str, *, scale=1.002, origin_m=5000.0, noise_m=0.02, rate_hz=10.0, gps_sigma_m=3.0,
               gps_gap_s=None, gps_only_s=None, distance_name="distance_m", backwards_at_s=None,
               seed=11) -> Recording:
    """One bogie channel (noise, 50 Hz) and the position streams ``position`` names, '+'-joined:
    ``chainage`` (exact, 10 Hz), ``distance`` (odometer reading ``scale`` times the truth from ``origin_m``,
    with ``noise_m`` rms, at ``rate_hz``) and ``gps`` (2 Hz, ``gps_sigma_m`` in east and north)."""
    rng = np.random.default_rng(seed)
    n = int(DURATION_S * 50.0) + 1
    chans = [RecordedChannel("b1_front", rng.standard_normal(n), fs_hz=50.0,
                             meta={"body": "bogie", "index": 1, "position": "front"})]
    kinds = position.split("+")
    if "chainage" in kinds:
        t = np.arange(0.0, DURATION_S, 0.1)
        chans.append(RecordedChannel("chainage_m", X_OF_T(t), "chainage", "m", times_s=t))
    if "distance" in kinds:
        t = np.arange(0.0, DURATION_S, 1.0 / rate_hz)
        d = origin_m + scale * (X_OF_T(t) - X0_M) + noise_m * rng.standard_normal(t.size)
        if backwards_at_s is not None:
            d[t >= backwards_at_s] -= 12.0          # 9.5 m back from the sample before (2.5 m on in 0.1 s)
        chans.append(RecordedChannel(distance_name, d, "distance", "m", times_s=t))
    if "gps" in kinds:
        t = np.arange(0.25, DURATION_S, 0.5)
        if gps_gap_s is not None:
            t = t[(t < gps_gap_s[0]) | (t > gps_gap_s[1])]
        if gps_only_s is not None:
            t = t[(t >= gps_only_s[0]) & (t <= gps_only_s[1])]
        s = X_OF_T(t)
        east = s * math.sin(BEARING) + gps_sigma_m * rng.standard_normal(t.size)
        north = s * math.cos(BEARING) + gps_sigma_m * rng.standard_normal(t.size)
        lat, lon = from_local_m(east, north, ORIGIN)
        chans += [RecordedChannel("lat", lat, "latitude", "deg", times_s=t),
                  RecordedChannel("lon", lon, "longitude", "deg", times_s=t)]
    return Recording(START, chans, train=TRAIN_4, source=position)


def _coordinate_register(path):
    rows = ["id,support1_lat,support1_lon,support2_lat,support2_lon,span_m"]
    for b, (x, span) in BRIDGES.items():
        pts = np.array([x, x + span])
        lat, lon = from_local_m(pts * math.sin(BEARING), pts * math.cos(BEARING), ORIGIN)
        rows.append(f"{b},{lat[0]:.9f},{lon[0]:.9f},{lat[1]:.9f},{lon[1]:.9f},{span}")
    path.write_text("\n".join(rows) + "\n")
    return path


def _entry_error(passage) -> tuple:
    """(entry time minus the truth, s; its stated uncertainty, s) of a cut passage."""
    c = passage.crossing if hasattr(passage, "crossing") else passage
    start = dt.datetime.fromisoformat(c.extra["start_time"].replace("Z", "+00:00"))
    entry = (start - START).total_seconds() + c.entry_time_s
    return entry - TRUTH_S[c.extra["bridge_id"]], c.extra["entry_time_uncertainty_s"]


def _write(rec: Recording, path):
    """The recording as ``path``'s format; a CSV holds the distance at the accelerometers' rate."""
    if path.suffix != ".csv":
        return write_recording(rec, path)
    acc = rec.channel("b1_front")
    d = rec.channel("distance_m")
    data = np.column_stack([acc.values, np.interp(acc.times(), d.times(), d.values)])
    crossing = Crossing(data, acc.fs_hz, [Channel("b1_front", "bogie", 1, "front"),
                                          Channel("distance_m", quantity="displacement", units="m")],
                        speed_kmh=90.0, entry_time_s=0.0, train=None, extra={"start_time": START.isoformat()})
    return write_crossing(crossing, path)


@pytest.mark.parametrize("suffix", ["mf4", "tdms", "h5", "csv"])
def test_start_chainage_cuts_the_passages_of_the_chainage_stream(tmp_path, capsys, suffix):
    """An odometer reading 0.2 % long from an origin of 5000 m, started at chainage 202 m (2 m off the truth):
    the position is off by 2 m + 0.2 % of the distance travelled, under the stated
    sqrt(5² + (0.3 % of it)²) m of the defaults; the same passages as from the chainage stream itself."""
    (tmp_path / "r.csv").write_text(CHAINAGE_REGISTER)
    odo = _write(_recording("distance"), tmp_path / f"odo.{suffix}")
    ref = write_recording(_recording("chainage"), tmp_path / "chainage.h5")
    train = [] if suffix != "csv" else ["--train", "articulated-004"]      # a CSV export names no train
    assert main(["cut", str(odo), "--register", str(tmp_path / "r.csv"), "--start-chainage", "0.202",
                 "--chainage-direction", "up", *train, "--out", str(tmp_path / "odo")]) == 0
    assert main(["cut", str(ref), "--register", str(tmp_path / "r.csv"), "--out", str(tmp_path / "ref")]) == 0
    capsys.readouterr()
    got = json.loads((tmp_path / "odo" / "cut.json").read_text())["passages"]
    ref_passages = json.loads((tmp_path / "ref" / "cut.json").read_text())["passages"]
    assert [(p["bridge_id"], p["passage"], p["status"]) for p in got] == [("A", 1, "cut"), ("B", 1, "cut")]
    assert [(p["bridge_id"], p["passage"], p["status"]) for p in ref_passages] == [("A", 1, "cut"), ("B", 1, "cut")]
    for p, r in zip(got, ref_passages):
        c = read_crossing(tmp_path / "odo" / p["file"])
        error_s, sigma_s = _entry_error(c)
        travelled = (BRIDGES[p["bridge_id"]][0] - X0_M) * 1.002            # what the odometer counts, m
        expected_error_m = -(2.0 + 0.002 / 1.002 * travelled)           # the odometer puts the train further on
        assert error_s * SPEED_MS[p["bridge_id"]] == pytest.approx(expected_error_m, abs=0.1)
        assert abs(error_s) < sigma_s
        assert c.extra["position_uncertainty_m"] == pytest.approx(math.hypot(5.0, 0.003 * travelled), rel=5e-3)
        anchor = c.extra["position_fit"]["anchor"]
        assert anchor["kind"] == "start_chainage" and anchor["sample_noise_m"] < 0.05
        assert "(--odometer-sigma)" in c.extra["cut_notes"][0]
        c_ref = read_crossing(tmp_path / "ref" / r["file"])
        assert abs(_entry_error(c_ref)[0]) < 0.01                        # the exact chainage stream
        assert c.speed_kmh / c_ref.speed_kmh == pytest.approx(1.002, abs=2e-4)  # the odometer's scale error


def test_start_chainage_down_the_line_and_a_stated_error(tmp_path):
    """Chainage counted against the travel (x -> 3200 - x), an exact odometer and a start chainage known to
    0.5 m: the entry times to 0.5 m / v, and the uncertainty is the stated 0.5 m (no scale error)."""
    (tmp_path / "r.csv").write_text(DOWN_REGISTER)
    rec = _recording("distance", scale=1.0, noise_m=0.0)
    anchor = StartChainage((3200.0 - X0_M) / 1000.0, "down", sigma_m=0.5, scale_sigma_pct=0.0)
    result = cut_journey(rec, read_register(tmp_path / "r.csv"), start_chainage=anchor)
    assert [(p.bridge_id, p.reason) for p in result.passages] == [("A", None), ("B", None)]
    for p in result.passages:
        error_s, sigma_s = _entry_error(p)
        assert abs(error_s) < 0.01 and sigma_s == pytest.approx(0.5 / SPEED_MS[p.bridge_id], rel=1e-3)


def test_gps_tie_places_the_passages_within_the_stated_uncertainty(tmp_path):
    """An odometer 0.3 % long from an origin of 12345.6 m, tied to 2 Hz GPS fixes of 3 m error: the tie finds the
    scale 1/1.003 within 3 sigma, the entries fall within their stated uncertainty, which is well under what the
    GPS fixes alone give."""
    reg = read_register(_coordinate_register(tmp_path / "r.csv"))
    tied = cut_journey(_recording("distance+gps", scale=1.003, origin_m=12345.6), reg)
    alone = cut_journey(_recording("gps"), reg)
    assert [(p.bridge_id, p.reason) for p in tied.passages] == [("A", None), ("B", None)]
    assert [(p.bridge_id, p.reason) for p in alone.passages] == [("A", None), ("B", None)]
    for p, q in zip(tied.passages, alone.passages):
        anchor = p.crossing.extra["position_fit"]["anchor"]
        assert anchor["kind"] == "gps_tie" and abs(anchor["scale"] - 1 / 1.003) < 3 * anchor["scale_sigma"]
        assert 2.0 < anchor["residual_rms_m"] < 4.0                        # the fixes' 3 m scatter
        assert p.notes[0].startswith(f"placed by the travelled distance tied to {anchor['n_fixes']} GPS fixes")
        error_s, sigma_s = _entry_error(p)
        assert abs(error_s) < 2 * sigma_s, (error_s, sigma_s)
        assert p.crossing.extra["position_uncertainty_m"] < 0.6 * q.crossing.extra["position_uncertainty_m"]
        assert abs(error_s - _entry_error(q)[0]) < 2 * _entry_error(q)[1]    # the same passage as from GPS


def test_gps_tie_bridges_a_gps_dropout(tmp_path, capsys):
    """GPS lost for 10 s while the train passes bridge A: GPS alone does not cut A; the tied odometer does,
    and says so."""
    reg_path = _coordinate_register(tmp_path / "r.csv")
    gap = (TRUTH_S["A"] - 4.0, TRUTH_S["A"] + 6.0)
    path = write_recording(_recording("distance+gps", gps_gap_s=gap), tmp_path / "odo.mf4")
    alone = cut_journey(_recording("gps", gps_gap_s=gap), read_register(reg_path))
    assert alone.passages[0].reason.startswith("GPS dropout of 10.")
    assert main(["cut", str(path), "--register", str(reg_path), "--out", str(tmp_path / "out")]) == 0
    capsys.readouterr()
    listing = json.loads((tmp_path / "out" / "cut.json").read_text())
    a = listing["passages"][0]
    assert a["bridge_id"] == "A" and a["status"] == "cut"
    assert any("near the bridge: bridged by the travelled distance" in n for n in a["notes"])
    assert any("bridged by the travelled distance" in n for n in listing["position_notes"])
    c = read_crossing(tmp_path / "out" / a["file"])
    error_s, sigma_s = _entry_error(c)
    assert abs(error_s) < 2 * sigma_s


def test_an_odometer_channel_is_chainage_unless_named_the_distance(tmp_path, capsys):
    """A channel named odometer stays chainage (as before); --distance-channel odometer makes it a travelled
    distance, which then needs its anchor."""
    (tmp_path / "r.csv").write_text(CHAINAGE_REGISTER)
    rec = _recording("distance", scale=1.0, origin_m=X0_M, noise_m=0.0, distance_name="odometer")
    rec = Recording(rec.start_time, (rec.channels[0], RecordedChannel("odometer", rec.channels[1].values, "chainage",
                                                                      "m", times_s=rec.channels[1].times_s)),
                    train=TRAIN_4)
    path = write_recording(rec, tmp_path / "odo.h5")
    assert read_recording(path).channel("odometer").quantity == "chainage"
    assert main(["cut", str(path), "--register", str(tmp_path / "r.csv"), "--out", str(tmp_path / "a")]) == 0
    assert main(["cut", str(path), "--register", str(tmp_path / "r.csv"), "--distance-channel", "odometer",
                 "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a travelled distance (channel 'odometer') with no anchor" in err[0]
    assert main(["cut", str(path), "--register", str(tmp_path / "r.csv"), "--distance-channel", "odometer",
                 "--start-chainage", "0.2", "--chainage-direction", "up", "--out", str(tmp_path / "c")]) == 0
    for folder in ("a", "c"):
        passages = json.loads((tmp_path / folder / "cut.json").read_text())["passages"]
        assert [(p["bridge_id"], p["status"]) for p in passages] == [("A", "cut"), ("B", "cut")]
        for p in passages:
            assert abs(_entry_error(read_crossing(tmp_path / folder / p["file"]))[0]) < 0.01


def test_the_stream_noise_is_estimated():
    stream = distance_stream(_recording("distance", noise_m=0.05))
    assert stream.noise_m == pytest.approx(0.05, rel=0.1) and stream.dropouts == []


@pytest.mark.parametrize("case, message", [
    ("no anchor", "is a travelled distance (channel 'distance_m') with no anchor on the line: give --start-chainage"),
    ("backwards", "runs backwards by 9.5 m between 39.9 s and 40.0 s"),
    ("coordinate register", "but r.csv gives the supports by coordinates; give a register by chainage"),
    ("no distance", "a start chainage (--start-chainage) is given but the recording has no travelled-distance stream"),
    ("no direction", "--chainage-direction is given 0 time(s) for 1 recording(s)"),
    ("two starts", "--start-chainage is given 2 time(s) for 1 recording(s)"),
    ("sigma alone", "--odometer-sigma applies to --start-chainage, which is not given"),
    ("with gps sigma", "--gps and --gps-sigma do not apply to it"),
    ("negative scale sigma", "argument --odometer-scale-sigma: -1 must be a finite number >= 0 %"),
    ("zero sigma", "argument --odometer-sigma: 0 must be a finite number > 0 m"),
    ("start nan", "argument --start-chainage: nan must be a finite number (km)"),
    ("unknown channel", "no channel named 'pulses'"),
])
def test_bad_odometer_inputs_exit_2_and_write_nothing(tmp_path, capsys, monkeypatch, case, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "r.csv").write_text(CHAINAGE_REGISTER)
    anchor = ["--start-chainage", "0.2", "--chainage-direction", "up"]
    position, extra = {
        "no anchor": ("distance", []),
        "backwards": ("distance", anchor),
        "coordinate register": ("distance+gps", anchor),
        "no distance": ("chainage", anchor),
        "no direction": ("distance", ["--start-chainage", "0.2"]),
        "two starts": ("distance", anchor + ["--start-chainage", "0.3", "--chainage-direction", "up"]),
        "sigma alone": ("distance", ["--odometer-sigma", "2"]),
        "with gps sigma": ("distance", anchor + ["--gps-sigma", "3"]),
        "negative scale sigma": ("distance", anchor + ["--odometer-scale-sigma", "-1"]),
        "zero sigma": ("distance", anchor + ["--odometer-sigma", "0"]),
        "start nan": ("distance", ["--start-chainage", "nan", "--chainage-direction", "up"]),
        "unknown channel": ("distance", anchor + ["--distance-channel", "pulses"]),
    }[case]
    if case == "coordinate register":
        _coordinate_register(tmp_path / "r.csv")
    rec = _recording(position, backwards_at_s=40.0 if case == "backwards" else None)
    path = write_recording(rec, tmp_path / "rec.h5")
    out = tmp_path / "out"
    assert main(["cut", str(path), "--register", "r.csv", *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "Traceback" not in err[0], err
    assert not out.exists()


def test_the_library_raises_odometer_errors(tmp_path):
    (tmp_path / "r.csv").write_text(CHAINAGE_REGISTER)
    reg = read_register(tmp_path / "r.csv")
    coordinates = read_register(_coordinate_register(tmp_path / "c.csv"))
    anchor = StartChainage(0.2, "up")
    with pytest.raises(OdometerError, match="with no anchor on the line"):
        cut_journey(_recording("distance"), reg)
    with pytest.raises(OdometerError, match=r"runs backwards by 9.5 m between 39.9 s and 40.0 s after the start, more than the 0.5 m"):
        cut_journey(_recording("distance", backwards_at_s=40.0), reg, start_chainage=anchor)
    with pytest.raises(OdometerError, match="gives the supports by coordinates"):
        cut_journey(_recording("distance+gps"), coordinates, start_chainage=anchor)
    with pytest.raises(OdometerError, match="with no anchor on the line"):     # GPS, but a register by chainage
        cut_journey(_recording("distance+gps"), reg)
    with pytest.raises(OdometerError, match=r"jumps 303 m between 29.9 s and 30.0 s after the start \(faster than 400 km/h\)"):
        rec = _recording("distance")
        d = rec.channel("distance_m")
        v = d.values.copy()
        v[d.times_s >= 30.0] += 300.0
        cut_journey(Recording(START, (rec.channels[0], RecordedChannel("distance_m", v, "distance", "m",
                                                                       times_s=d.times_s)), train=TRAIN_4),
                    reg, start_chainage=anchor)


def test_several_recordings_each_with_its_start_chainage(tmp_path, capsys):
    """Two days, each recording with its own --start-chainage and direction: the passages are numbered per bridge
    across them, and the placement is said in the notes, not on stderr."""
    (tmp_path / "r.csv").write_text(CHAINAGE_REGISTER)
    up = write_recording(_recording("distance", scale=1.0, seed=1), tmp_path / "day1.mf4")
    again = write_recording(_recording("distance", scale=1.0, seed=2), tmp_path / "day2.tdms")
    out = tmp_path / "out"
    assert main(["cut", str(up), str(again), "--register", str(tmp_path / "r.csv"), "--start-chainage", "0.2",
                 "--chainage-direction", "up", "--start-chainage", "0.2", "--chainage-direction", "up",
                 "--odometer-sigma", "1", "--odometer-scale-sigma", "0", "--out", str(out)]) == 0
    assert capsys.readouterr().err == ""
    passages = json.loads((out / "cut.json").read_text())["passages"]
    assert sorted((p["bridge_id"], p["passage"]) for p in passages) == [("A", 1), ("A", 2), ("B", 1), ("B", 2)]
    for p in passages:
        assert p["status"] == "cut" and p["position_uncertainty_m"] == pytest.approx(1.0, abs=0.01)
        assert p["notes"][0].startswith("placed by the travelled distance from --start-chainage 0.2 km (up)")


def test_a_tie_without_enough_fixes_or_with_a_wrong_scale_lists_the_passage(tmp_path):
    """GPS fixes only for 3 s around bridge A (6 fixes): too few to tie the distance to, so A is listed with that
    reason.  A distance in km labelled m (scale 0.001) is refused at every bridge."""
    reg = read_register(_coordinate_register(tmp_path / "r.csv"))
    result = cut_journey(_recording("distance+gps", gps_only_s=(TRUTH_S["A"] - 2.0, TRUTH_S["A"] + 1.0)), reg)
    (a,) = result.passages
    assert a.bridge_id == "A" and a.reason == ("only 6 GPS fix(es) within 1000 m of the bridge to tie the travelled "
                                               "distance to; at least 8 are needed")
    rec = _recording("distance+gps", scale=0.001)
    result = cut_journey(rec, reg)
    assert all("m along the GPS path per metre" in p.reason and "check the distance channel's unit" in p.reason
               for p in result.passages)


@pytest.mark.slow
def test_a_simulated_journey_cut_from_its_odometer(tmp_path, capsys):
    """A simulated journey (sim.journey) with exact GPS gives the true path; an odometer 0.25 % long from an origin
    of 777 m follows it at 10 Hz, and the GPS gets 3 m of error.  Anchored by the true start chainage (given to
    1 m) or tied to the GPS, every bridge is cut with its entry within the stated uncertainty of the truth."""
    import csv

    import sim
    from ishm.journey.gps import to_local_m
    from sim.journey import JourneySettings, LineBridge, register_rows, simulate_journey

    train = sim.train_from("articulated-004")
    bridges = [LineBridge("B1", sim.Bridge.from_frequency(15.0, 8.0, 8000, 0.02, 3), 300.0, 100.0),
               LineBridge("B2", sim.Bridge.from_frequency(20.0, 6.5, 9000, 0.02, 3), 1050.0, 80.0),
               LineBridge("B3", sim.Bridge.from_frequency(11.0, 11.5, 7253, 0.0163, 3), 1750.0, 110.0)]
    settings = JourneySettings(gps_rate_hz=2.0, gps_sigma_m=0.0, irregularity=None, fs_hz=200.0)
    journey = simulate_journey(bridges, train, settings)
    rec = journey.recording
    lat, lon = rec.channel("lat"), rec.channel("lon")
    east, north = to_local_m(lat.values, lon.values, settings.origin)
    b = math.radians(settings.bearing_deg)
    x_gps = east * math.sin(b) + north * math.cos(b)                   # the true chainage at the fixes
    t_odo = np.arange(lat.times_s[0], lat.times_s[-1], 0.1)
    x_odo = np.interp(t_odo, lat.times_s, x_gps)
    rng = np.random.default_rng(5)
    noisy = from_local_m(east + 3.0 * rng.standard_normal(east.size), north + 3.0 * rng.standard_normal(east.size),
                         settings.origin)
    accel = [c for c in rec.channels if c.quantity == "acceleration"]
    chans = accel + [RecordedChannel("lat", noisy[0], "latitude", "deg", times_s=lat.times_s),
                     RecordedChannel("lon", noisy[1], "longitude", "deg", times_s=lat.times_s),
                     RecordedChannel("distance_m", 777.0 + 1.0025 * (x_odo - x_odo[0]), "distance", "m",
                                     times_s=t_odo)]
    path = write_recording(Recording(rec.start_time, chans, train=rec.train, source="sim"), tmp_path / "j.mf4")
    rows = register_rows(journey, settings)
    with open(tmp_path / "coordinates.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (tmp_path / "chainage.csv").write_text("id,support1_km,support2_km,span_m\n" + "".join(
        f"{lb.id},{lb.chainage_m / 1000:.6f},{(lb.chainage_m + lb.bridge.span_m) / 1000:.6f},{lb.bridge.span_m}\n"
        for lb in bridges))
    runs = {"start": ["--register", str(tmp_path / "chainage.csv"), "--start-chainage",
                      f"{(x_odo[0] + 1.0) / 1000:.6f}", "--chainage-direction", "up", "--odometer-sigma", "1.5"],
            "tie": ["--register", str(tmp_path / "coordinates.csv")]}
    for name, options in runs.items():
        out = tmp_path / name
        assert main(["cut", str(path), *options, "--out", str(out)]) == 0
        capsys.readouterr()
        listing = json.loads((out / "cut.json").read_text())["passages"]
        assert [(p["bridge_id"], p["status"]) for p in listing] == [("B1", "cut"), ("B2", "cut"), ("B3", "cut")]
        for p in listing:
            c = read_crossing(out / p["file"])
            start = dt.datetime.fromisoformat(c.extra["start_time"].replace("Z", "+00:00"))
            error_s = (start - settings.start_time).total_seconds() + c.entry_time_s \
                - journey.entry_times_s[p["bridge_id"]]
            assert abs(error_s) < 2 * c.extra["entry_time_uncertainty_s"], (name, p["bridge_id"], error_s)
            assert c.extra["position_fit"]["anchor"]["kind"] == {"start": "start_chainage", "tie": "gps_tie"}[name]
