"""``ishm history`` (ishm.cli): add from JSON, list, export, compensate, detect, plot; bad inputs exit 2."""

import csv
import datetime as dt
import json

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
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(capsys, tmp_path, argv, message):
    (tmp_path / "answer.json").write_text(json.dumps(ident()))
    (tmp_path / "bad.json").write_text("{not json")
    with open_store(tmp_path / "h.sqlite") as s:
        s.add([HistoryRecord("B", T0, T0, 5.0, 0.01, None, UNLOADED, "m", "t", 1, 1, 1)])
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = run(capsys, *(a.replace("{tmp}", str(tmp_path)) for a in argv))
    assert code == 2
    assert message in err and len(err.strip().splitlines()) <= 2      # the default-store line may precede it
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    with open_store(tmp_path / "h.sqlite") as s:
        assert len(s.records()) == 1
