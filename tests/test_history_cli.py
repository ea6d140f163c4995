"""``ishm history`` (ishm.cli): add from JSON, list, export, compensate, detect, plot; bad inputs exit 2."""

import csv
import datetime as dt
import json
import re

import numpy as np
import pytest

from ishm.cli import main
from ishm.history import HistoryRecord, open_store
from ishm.refers_to import UNLOADED

T0 = dt.datetime(2024, 1, 1, 8, 0, tzinfo=dt.timezone.utc)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def ident(f_hz=5.0, u_hz=0.02):
    return {"format": "ishm-identification", "version": 2, "frequency_hz": f_hz, "uncertainty_hz": u_hz,
            "reason": None, "refers_to": UNLOADED, "method": "cross-run-model", "search_band_hz": [3.0, 9.0],
            "evidence": {"independent": 5, "consistent": 5}, "candidate": None, "loaded": {}, "unloaded": {},
            "runs": [{"file": f"run{i}.npz", "speed_kmh": 100.0 + 10 * i} for i in range(5)]}


@pytest.fixture
def store(tmp_path):
    """A store of one bridge: 200 daily answers following a temperature law, a 2 % drop from day 150."""
    rng = np.random.default_rng(3)
    path = tmp_path / "h.sqlite"
    records = []
    for day in range(200):
        t_c = float(8 - 12 * np.cos(2 * np.pi * day / 365) + rng.normal(0, 3))
        f = 5.0 * (1 - 0.003 * (t_c - 10) - 0.012 * min(t_c, 0.0)) * (0.98 if day >= 150 else 1.0)
        records.append(HistoryRecord("B1", T0 + dt.timedelta(days=day), T0 + dt.timedelta(days=day, hours=1),
                                     f + rng.normal(0, 0.01), 0.01, None, UNLOADED, "cross-run-model", "test", 5, 5, 5,
                                     temperature_c=t_c, temperature_from="test"))
    with open_store(path) as s:
        s.add(records)
    return path


def test_add_a_json_file_then_list_it_and_refuse_a_second_add(capsys, tmp_path):
    js = tmp_path / "answer.json"
    js.write_text(json.dumps(ident()))
    db = str(tmp_path / "h.sqlite")
    code, out, err = run(capsys, "history", "add", str(js), "--bridge", "B7", "--start", "2024-05-03T10:00:00Z",
                         "--end", "2024-05-03T11:00:00Z", "--db", db)
    assert code == 0, err
    assert "added 1 identification(s), 0 already stored" in out
    code, out, _ = run(capsys, "history", "add", str(js), "--bridge", "B7", "--start", "2024-05-03T10:00:00Z",
                       "--end", "2024-05-03T11:00:00Z", "--db", db)
    assert code == 0 and "added 0 identification(s), 1 already stored" in out
    code, out, _ = run(capsys, "history", "list", "--db", db)
    assert code == 0 and "B7 2024-05-03 10:00" in out and "5.0000 ± 0.0200 Hz (unloaded)" in out


def test_the_default_store_is_named(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    js = tmp_path / "answer.json"
    js.write_text(json.dumps(ident()))
    code, _, err = run(capsys, "history", "add", str(js), "--bridge", "B7", "--start", "2024-05-03T10:00:00Z")
    assert code == 0 and "SQLite file ishm-history.sqlite (the default" in err
    assert (tmp_path / "ishm-history.sqlite").exists()


def test_export_csv_round_trips_the_frequencies(capsys, tmp_path, store):
    out = tmp_path / "h.csv"
    code, _, err = run(capsys, "history", "export", "--out", str(out), "--db", str(store))
    assert code == 0, err
    rows = list(csv.DictReader(out.open()))
    with open_store(store) as s:
        assert [float(r["frequency_hz"]) for r in rows] == [r.frequency_hz for r in s.records()]


def test_export_parquet_round_trips_the_frequencies(capsys, tmp_path, store):
    pq = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "h.parquet"
    code, _, err = run(capsys, "history", "export", "--out", str(out), "--db", str(store))
    assert code == 0, err
    table = pq.read_table(out).to_pylist()
    with open_store(store) as s:
        records = s.records()
        assert [r["frequency_hz"] for r in table] == [r.frequency_hz for r in records]
        assert [r["bridge_id"] for r in table] == [r.bridge_id for r in records]


def test_detect_flags_the_drop_and_exits_1(capsys, store):
    code, out, err = run(capsys, "history", "detect", "--db", str(store), "--reference", "2024-01-01,2024-04-30")
    assert code == 1, err
    assert "ALERT bridge B1: frequency drop" in out and "one false alarm per 3652 campaigns" in out
    code, out, _ = run(capsys, "history", "detect", "--db", str(store), "--reference", "2024-01-01,2024-04-30",
                       "--json")
    (alert,) = json.loads(out)[0]["alerts"]
    assert abs(alert["size_rel"] + 0.02) < 3 * alert["size_rel_uncertainty"] + 0.002


def test_compensate_reports_the_coefficients(capsys, store):
    code, out, err = run(capsys, "history", "compensate", "--db", str(store), "--reference", "2024-01-01,2024-05-20")
    assert code == 0, err
    assert "alpha = " in out and "beta = " in out and "extra scatter tau" in out


def test_plot_writes_a_figure(capsys, tmp_path, store):
    fig = tmp_path / "b1.png"
    code, out, err = run(capsys, "history", "plot", "--bridge", "B1", "--out", str(fig), "--db", str(store))
    assert code == 0, err
    assert fig.stat().st_size > 1000


@pytest.mark.parametrize("argv, message", [
    (("history", "list", "--db", "{tmp}/missing.sqlite"), "no history store at"),
    (("history", "add", "{tmp}/answer.json", "--db", "{tmp}/h.sqlite"), "need --bridge ID and --start"),
    (("history", "add", "{tmp}/answer.json", "--bridge", "B", "--start", "yesterday", "--db", "{tmp}/h.sqlite"),
     "not an ISO 8601 time"),
    (("history", "add", "{tmp}/bad.json", "--bridge", "B", "--start", "2024-01-01", "--db", "{tmp}/h.sqlite"),
     "not JSON"),
    (("history", "add", "--db", "{tmp}/h.sqlite"), "give identification JSON files"),
    (("history", "export", "--out", "{tmp}/h.xlsx", "--db", "{tmp}/h.sqlite"), "must end in .csv or .parquet"),
    (("history", "detect", "--reference", "2024-01-01", "--db", "{tmp}/h.sqlite"), "must be START,END"),
    (("history", "detect", "--bridge", "nope", "--db", "{tmp}/h.sqlite"), "has no campaigns"),
    (("history", "compensate", "--temperature", "{tmp}/bad.json", "--db", "{tmp}/h.sqlite"), "needs a header"),
    (("history", "list", "--db", "postgresql://nobody@127.0.0.1:1/none"), "cannot connect"),
    (("history", "detect", "--arl0", "1e7", "--shift", "0.01", "--db", "{tmp}/h.sqlite"), "ARL0 1e+07 must be"),
    (("history", "detect", "--arl0", "1e300", "--db", "{tmp}/h.sqlite"), "ARL0 1e+300 must be"),
    (("history", "detect", "--shift", "10", "--db", "{tmp}/h.sqlite"), "the shift to detect 10 must be"),
    (("history", "detect", "--arl0", "10", "--shift", "6", "--db", "{tmp}/h.sqlite"), "no CUSUM threshold reaches"),
    (("history", "compensate", "--t0", "nan", "--db", "{tmp}/h.sqlite"), "T0 nan must be a finite temperature"),
    (("history", "detect", "--knee", "inf", "--db", "{tmp}/h.sqlite"), "the knee inf must be a finite temperature"),
    (("history", "add", "{tmp}/abc.json", "--bridge", "B", "--start", "2024-01-01", "--db", "{tmp}/new.sqlite"),
     "frequency_hz 'abc' must be a finite number"),
    (("history", "add", "{tmp}/nan.json", "--bridge", "B", "--start", "2024-01-01", "--db", "{tmp}/new.sqlite"),
     "must be a finite number"),
    (("history", "add", "{tmp}/nounc.json", "--bridge", "B", "--start", "2024-01-01", "--db", "{tmp}/new.sqlite"),
     "uncertainty_hz None must be a finite number"),
    (("history", "add", "{tmp}/neg.json", "--bridge", "B", "--start", "2024-01-01", "--db", "{tmp}/new.sqlite"),
     "frequency_hz -5.0 must be positive"),
    (("history", "add", "--identify", "{tmp}", "--start", "2024-01-01", "--db", "{tmp}/new.sqlite"),
     "--start cannot go with --identify"),
    (("history", "add", "--identify", "{tmp}", "--temperature-c", "4", "--end", "2024-01-01", "--db",
      "{tmp}/new.sqlite"), "--end, --temperature-c cannot go with --identify"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(capsys, tmp_path, argv, message):
    (tmp_path / "answer.json").write_text(json.dumps(ident()))
    (tmp_path / "bad.json").write_text("{not json")
    for name, f_hz, u_hz in (("abc", "abc", 0.02), ("nan", float("nan"), 0.02), ("nounc", 5.0, None),
                             ("neg", -5.0, 0.02)):
        (tmp_path / f"{name}.json").write_text(json.dumps(ident(f_hz, u_hz)))
    with open_store(tmp_path / "h.sqlite") as s:
        s.add([HistoryRecord("B", T0, T0, 5.0, 0.01, None, UNLOADED, "m", "t", 1, 1, 1)])
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = run(capsys, *(a.replace("{tmp}", str(tmp_path)) for a in argv))
    assert code == 2
    assert message in err and len(err.strip().splitlines()) <= 2      # the default-store line may precede it
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    with open_store(tmp_path / "h.sqlite") as s:
        assert len(s.records()) == 1


def old_store(tmp_path):
    path = tmp_path / "old.sqlite"
    with open_store(path, schema_version=1):
        pass
    return path


@pytest.mark.parametrize("command", [("list",), ("export", "--out", "{tmp}/h.csv"), ("detect",),
                                     ("plot", "--bridge", "B1", "--out", "{tmp}/b.png")])
def test_reading_commands_do_not_migrate_an_older_store(capsys, tmp_path, command):
    path = old_store(tmp_path)
    before = path.read_bytes()
    code, _, err = run(capsys, "history", *(a.replace("{tmp}", str(tmp_path)) for a in command), "--db", str(path))
    assert code == 2 and "is at schema version 1; `ishm history add` migrates it" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["old.sqlite"]


@pytest.mark.parametrize("command", ["detect", "compensate"])
def test_an_empty_store_has_no_campaigns_exit_2(capsys, tmp_path, command):
    open_store(tmp_path / "e.sqlite").close()
    code, out, err = run(capsys, "history", command, "--db", str(tmp_path / "e.sqlite"))
    assert code == 2 and out == ""
    assert "has no campaigns" in err and len(err.strip().splitlines()) == 1


def few(bridge, n=2):
    return [HistoryRecord(bridge, T0 + dt.timedelta(days=d), T0 + dt.timedelta(days=d), 5.0, 0.01, None, UNLOADED,
                          "m", "t", 5, 5, 5, temperature_c=5.0, temperature_from="test") for d in range(n)]


def test_a_bridge_that_cannot_be_fitted_does_not_stop_the_others(capsys, store):
    with open_store(store) as s:
        s.add(few("A0"))                                   # sorts before B1: analysed first, and fails
    code, out, err = run(capsys, "history", "detect", "--db", str(store), "--reference", "2024-01-01,2024-04-30")
    assert code == 1                                       # B1's alert
    assert "ALERT bridge B1: frequency drop" in out and "A0" not in out
    assert "ishm: bridge A0 not analysed: bridge A0: 2 usable reference answer(s)" in err
    code, out, err = run(capsys, "history", "compensate", "--db", str(store), "--json",
                         "--reference", "2024-01-01,2024-04-30")
    assert code == 0 and [m["bridge_id"] for m in json.loads(out)] == ["B1"] and "bridge A0 not analysed" in err


def test_no_bridge_analysed_is_exit_2_with_each_reason_on_one_line(capsys, tmp_path):
    with open_store(tmp_path / "h.sqlite") as s:
        s.add(few("A0") + few("A1", 3))
    code, out, err = run(capsys, "history", "detect", "--db", str(tmp_path / "h.sqlite"))
    assert code == 2 and out == ""
    (line,) = err.strip().splitlines()
    assert line.startswith("ishm: error: no bridge could be analysed: A0: bridge A0: 2 usable") and "A1: bridge A1: 3" in line


def test_the_help_states_the_exit_statuses_of_detect(capsys):
    code, out, _ = run(capsys, "history", "detect", "--help")
    assert code == 0
    assert "1    detect: an alert was raised on a bridge" in out and "no bridge could be analysed" in out


def test_a_date_only_reference_end_includes_that_day(capsys, store):
    # daily campaigns at 08:00 from 2024-01-01: 1 January to 30 April is 121 campaigns, both days included
    code, out, err = run(capsys, "history", "compensate", "--db", str(store), "--reference", "2024-01-01,2024-04-30")
    assert code == 0, err
    assert "on 121 reference answers" in out


def test_a_fitted_knee_prints_with_one_decimal(capsys, store):
    code, out, err = run(capsys, "history", "compensate", "--db", str(store), "--knee", "fit",
                         "--reference", "2024-01-01,2024-05-20")
    assert code == 0, err
    assert re.search(r"knee at -?\d+\.\d °C \(fitted, ± \d+\.\d °C\)", out) and "e-1" not in out


def test_identify_stores_a_rejected_campaign_as_a_refusal_and_goes_on(capsys, tmp_path):
    from ishm.crossing import Channel, Crossing
    from ishm.io.native import write_crossing_npz

    folder = tmp_path / "crossings"
    folder.mkdir()
    for i in range(2):                               # no train geometry: identify() refuses each campaign
        write_crossing_npz(Crossing(np.zeros((500, 1)), 500.0, [Channel("a")], speed_kmh=100.0, entry_time_s=0.1,
                                    span_m=20.0, extra={"bridge_id": f"B{i}", "start_time": f"2024-01-0{i + 1}T08:00Z"}),
                           folder / f"c{i}.npz")
    db = str(tmp_path / "h.sqlite")
    code, out, err = run(capsys, "history", "add", "--identify", str(folder), "--workers", "1", "-q", "--db", db)
    assert code == 0, err
    assert "added 2 identification(s)" in out and "2 campaign(s) not identified, stored as refusals" in err
    with open_store(db, create=False) as s:
        got = s.records()
    assert [r.bridge_id for r in got] == ["B0", "B1"]
    assert all(r.reason.startswith("not identified: c") and "missing train" in r.reason for r in got)
