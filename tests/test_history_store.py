"""The history store (ishm.history.store): round trips on SQLite and PostgreSQL, migrations, duplicates.

The PostgreSQL tests need a server: ``.ci/with-postgres`` starts one and exports
ISHM_TEST_POSTGRES_URL.  Without it they skip locally and fail in CI (CI=true).
"""

import datetime as dt
import json
import os
import re
import sqlite3

import numpy as np
import pytest

from ishm.errors import IshmError, ParameterError
from ishm.history import SCHEMA_VERSION, HistoryRecord, open_store, record_from_identification
from ishm.history import schema
from ishm.history.schema import TABLE, VERSION_TABLE, migration_statements
from ishm.refers_to import LOADED, UNLOADED

T0 = dt.datetime(2024, 1, 1, 8, 0, tzinfo=dt.timezone.utc)


def identification_json(f_hz, u_hz, reason=None):
    return {"format": "ishm-identification", "version": 2, "frequency_hz": f_hz, "uncertainty_hz": u_hz,
            "reason": reason, "refers_to": UNLOADED, "method": "cross-run-model", "search_band_hz": [3.0, 9.0],
            "evidence": {"independent": 5, "consistent": 5}, "candidate": None, "loaded": {}, "unloaded": {},
            "runs": [{"file": f"run{i}.npz", "speed_kmh": 100.0 + 10 * i} for i in range(5)]}


def records():
    out = []
    for day in range(4):
        refused = day == 2
        out.append(record_from_identification(
            identification_json(None if refused else 5.0 + 0.01 * day, None if refused else 0.02,
                                "too few crossings" if refused else None),
            bridge_id="B1" if day < 3 else "B2", start_utc=T0 + dt.timedelta(days=day),
            end_utc=T0 + dt.timedelta(days=day, hours=1), trains=("articulated-004",) * 5,
            temperature_c=None if day == 1 else -3.5 + day, temperature_from=None if day == 1 else "test"))
    return out


@pytest.fixture
def postgres_url():
    url = os.environ.get("ISHM_TEST_POSTGRES_URL")
    if not url:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("CI=true but ISHM_TEST_POSTGRES_URL is unset: .ci/run starts a PostgreSQL server for these tests")
        pytest.skip("ISHM_TEST_POSTGRES_URL is unset (run under .ci/with-postgres for the PostgreSQL tests)")
    import psycopg

    with psycopg.connect(url) as conn:                # a clean database for each test
        conn.execute(f"DROP TABLE IF EXISTS {TABLE}, {VERSION_TABLE}")
    return url


def fields(r: HistoryRecord) -> tuple:
    return (r.bridge_id, r.start_utc, r.end_utc, r.frequency_hz, r.uncertainty_hz, r.reason, r.refers_to, r.method,
            r.ishm_version, r.n_evidence, r.n_consistent, r.n_runs, r.trains, r.speeds_kmh, r.temperature_c,
            r.temperature_from, json.dumps(r.identification, sort_keys=True))


def round_trip(db):
    given = records()
    with open_store(db) as store:
        outcome = store.add(given)
        assert len(outcome.added) == 4 and not outcome.duplicates
        again = store.add(given[:2])
        assert not again.added and len(again.duplicates) == 2
        assert "2 already stored" in again.summary()
        back = store.records()
        assert store.bridges() == ["B1", "B2"]
        assert [fields(r) for r in store.records("B1")] == [fields(r) for r in given[:3]]
    assert [fields(r) for r in back] == [fields(r) for r in given]
    assert all(r.record_id is not None for r in back)
    return back


def test_sqlite_round_trip_gives_the_same_records_back_and_skips_duplicates(tmp_path):
    round_trip(tmp_path / "h.sqlite")


def test_postgresql_round_trip_gives_the_same_records_back_and_skips_duplicates(postgres_url):
    round_trip(postgres_url)


def test_sqlite_and_postgresql_hold_the_same_rows(tmp_path, postgres_url):
    assert [fields(r) for r in round_trip(tmp_path / "h.sqlite")] == [fields(r) for r in round_trip(postgres_url)]


def test_an_empty_database_is_migrated_to_the_latest_schema(tmp_path):
    with open_store(tmp_path / "h.sqlite") as store:
        assert store.schema_version() == SCHEMA_VERSION
    with sqlite3.connect(tmp_path / "h.sqlite") as conn:
        versions = [v for (v,) in conn.execute(f"SELECT version FROM {VERSION_TABLE} ORDER BY version")]
    assert versions == list(range(1, SCHEMA_VERSION + 1))


def migrate_from_version_1(db, connect):
    with open_store(db, schema_version=1) as store:
        assert store.schema_version() == 1
    conn = connect()
    r = records()[0]
    mark = "?" if isinstance(conn, sqlite3.Connection) else "%s"
    conn.execute(f"INSERT INTO {TABLE} (bridge_id, start_utc, end_utc, frequency_hz, uncertainty_hz, reason, refers_to, "
                 "method, ishm_version, n_evidence, n_consistent, n_runs, trains, speeds_kmh, identification, added_utc) "
                 f"VALUES ({', '.join([mark] * 16)})",
                 ("B1", r.start_utc.isoformat(timespec="microseconds"), r.end_utc.isoformat(timespec="microseconds"),
                  5.0, 0.02, None, LOADED, "cross-run-model", "0.1.0", 5, 5, 5, "[]", "[100.0]", "{}",
                  "2024-01-01T00:00:00+00:00"))
    conn.commit()
    conn.close()
    with open_store(db) as store:              # migrated on opening
        assert store.schema_version() == SCHEMA_VERSION
        (back,) = store.records()
        assert (back.bridge_id, back.start_utc, back.frequency_hz, back.temperature_c) == ("B1", r.start_utc, 5.0, None)
        store.add([records()[1]])
        assert len(store.records()) == 2


def test_a_version_1_sqlite_store_is_migrated_keeping_its_rows(tmp_path):
    path = tmp_path / "h.sqlite"
    migrate_from_version_1(path, lambda: sqlite3.connect(path))


def test_a_version_1_postgresql_store_is_migrated_keeping_its_rows(postgres_url):
    import psycopg

    migrate_from_version_1(postgres_url, lambda: psycopg.connect(postgres_url))


def test_the_migrations_are_the_same_statements_on_both_back_ends_but_the_id_column():
    for v in range(1, SCHEMA_VERSION + 1):
        a, b = migration_statements(v, "sqlite"), migration_statements(v, "postgresql")
        assert len(a) == len(b)
        assert [s.split("id ", 1)[-1].split(",", 1)[-1] for s in a] == [s.split("id ", 1)[-1].split(",", 1)[-1] for s in b]


def test_a_store_newer_than_this_ishm_is_refused(tmp_path):
    path = tmp_path / "h.sqlite"
    open_store(path).close()
    with sqlite3.connect(path) as conn:
        conn.execute(f"INSERT INTO {VERSION_TABLE} VALUES (?, ?)", (SCHEMA_VERSION + 1, "2030-01-01T00:00:00+00:00"))
    with pytest.raises(IshmError, match="newer than this ishm knows"):
        open_store(path)


def test_a_failed_add_stores_nothing(tmp_path):
    bad = records()[0]
    object.__setattr__(bad, "identification", {"x": float("nan")})      # not JSON: the add fails midway
    with open_store(tmp_path / "h.sqlite") as store:
        with pytest.raises(ValueError):
            store.add([records()[1], bad])
        assert store.records() == []


def test_a_missing_store_is_not_created_for_reading(tmp_path):
    with pytest.raises(IshmError, match="no history store at"):
        open_store(tmp_path / "none.sqlite", create=False)
    assert not (tmp_path / "none.sqlite").exists()


def test_a_file_that_is_not_a_database_is_refused(tmp_path):
    path = tmp_path / "h.sqlite"
    path.write_text("not a database " * 100)
    with pytest.raises(IshmError, match="not a history store"):
        open_store(path)


def answer(**changes):
    fields_ = dict(bridge_id="B1", start_utc=T0, end_utc=T0, frequency_hz=5.0, uncertainty_hz=0.02, reason=None,
                   refers_to=UNLOADED, method="m", ishm_version="t", n_evidence=5, n_consistent=5, n_runs=1,
                   speeds_kmh=(100.0,))
    return HistoryRecord(**{**fields_, **changes})


@pytest.mark.parametrize("changes, message", [
    (dict(frequency_hz="abc"), "frequency_hz 'abc' must be a finite number, Hz"),
    (dict(frequency_hz=float("nan")), "frequency_hz nan must be a finite number"),
    (dict(frequency_hz=float("inf")), "must be a finite number"),
    (dict(frequency_hz=True), "must be a finite number"),
    (dict(frequency_hz=-5.0), "frequency_hz -5.0 must be positive, Hz"),
    (dict(uncertainty_hz=None), "uncertainty_hz None must be a finite number"),
    (dict(uncertainty_hz=0.0), "uncertainty_hz 0.0 must be positive"),
    (dict(uncertainty_hz=-0.01), "must be positive"),
    (dict(frequency_hz=None, reason="refused", uncertainty_hz=0.02), "a refusal has no uncertainty"),
    (dict(speeds_kmh=("fast",)), "speeds_kmh 'fast' must be a finite number, km/h"),
    (dict(speeds_kmh=(float("nan"),)), "speeds_kmh nan must be a finite number"),
    (dict(speeds_kmh=(-100.0,)), "speeds_kmh -100.0 must be positive"),
    (dict(temperature_c="warm"), "temperature_c 'warm' must be a finite number, °C"),
    (dict(identification={"loaded": {"frequency_hz": float("nan")}}), "holds NaN or infinity"),
])
def test_a_record_with_a_bad_number_is_refused(changes, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        answer(**changes)


def test_a_record_accepts_numpy_numbers_and_stores_plain_floats(tmp_path):
    r = answer(frequency_hz=np.float64(5.0), uncertainty_hz=np.float32(0.25), speeds_kmh=(np.int64(90),))
    assert type(r.frequency_hz) is float and r.uncertainty_hz == 0.25 and r.speeds_kmh == (90.0,)
    with open_store(tmp_path / "h.sqlite") as store:
        store.add([r])
        assert [fields(x) for x in store.records()] == [fields(r)]


def test_an_identification_json_with_text_for_a_frequency_is_refused():
    with pytest.raises(ParameterError, match="frequency_hz 'abc'"):
        record_from_identification(identification_json("abc", 0.02), bridge_id="B1", start_utc=T0, end_utc=T0)


def _columns(db, connect):
    conn = connect()
    mark = "?" if isinstance(conn, sqlite3.Connection) else "%s"
    try:
        version = conn.execute(f"SELECT MAX(version) FROM {VERSION_TABLE}").fetchone()[0]
        if isinstance(conn, sqlite3.Connection):
            names = [row[1] for row in conn.execute(f"PRAGMA table_info({TABLE})")]
        else:
            names = [row[0] for row in conn.execute(
                f"SELECT column_name FROM information_schema.columns WHERE table_name = {mark}", (TABLE,))]
    finally:
        conn.close()
    return version, set(names)


def a_failed_migration_leaves_the_old_version(db, connect, monkeypatch):
    open_store(db, schema_version=1).close()
    good = schema.MIGRATIONS
    half_bad = (good[0], (good[1][0], "ALTER TABLE no_such_table ADD COLUMN x TEXT"))   # fails after one ALTER
    monkeypatch.setattr(schema, "MIGRATIONS", half_bad)
    with pytest.raises(IshmError, match="migration 2 failed: .*stays at schema version 1"):
        open_store(db)
    version, names = _columns(db, connect)
    assert version == 1 and "temperature_c" not in names          # the first ALTER TABLE was rolled back
    monkeypatch.setattr(schema, "MIGRATIONS", good)
    with open_store(db) as store:                                  # and the store still opens and migrates
        assert store.schema_version() == SCHEMA_VERSION
        store.add([answer()])
        assert len(store.records()) == 1


def test_a_failed_sqlite_migration_is_rolled_back_ddl_included(tmp_path, monkeypatch):
    path = tmp_path / "h.sqlite"
    a_failed_migration_leaves_the_old_version(path, lambda: sqlite3.connect(path), monkeypatch)


def test_a_failed_postgresql_migration_is_rolled_back(postgres_url, monkeypatch):
    import psycopg

    a_failed_migration_leaves_the_old_version(postgres_url, lambda: psycopg.connect(postgres_url), monkeypatch)


def test_opening_an_older_sqlite_store_for_reading_writes_nothing(tmp_path):
    path = tmp_path / "h.sqlite"
    open_store(path, schema_version=1).close()
    before = path.read_bytes()
    with pytest.raises(IshmError, match=re.escape("is at schema version 1; `ishm history add` migrates it")):
        open_store(path, create=False)
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["h.sqlite"]


def test_an_empty_sqlite_file_is_not_a_store_for_reading(tmp_path):
    path = tmp_path / "h.sqlite"
    path.write_bytes(b"")
    with pytest.raises(IshmError, match="is empty: add identifications first"):
        open_store(path, create=False)
    assert path.read_bytes() == b""


def read_only_refuses_writing(db):
    open_store(db).close()
    with open_store(db, create=False) as store:
        with pytest.raises(IshmError, match=r"^adding to the history store .* failed: ") as info:
            store.add([answer()])
        assert "\n" not in str(info.value)
        assert store.records() == []


def test_a_sqlite_store_opened_for_reading_cannot_be_written(tmp_path):
    read_only_refuses_writing(tmp_path / "h.sqlite")


def test_a_postgresql_store_opened_for_reading_cannot_be_written_and_says_why_in_one_line(postgres_url):
    read_only_refuses_writing(postgres_url)


def test_an_older_postgresql_store_is_not_migrated_for_reading(postgres_url):
    open_store(postgres_url, schema_version=1).close()
    with pytest.raises(IshmError, match="is at schema version 1"):
        open_store(postgres_url, create=False)
    with open_store(postgres_url, schema_version=1) as store:
        assert store.schema_version() == 1


def ids_in_order(db):
    ids = ["b2", "B10", "B2", "a1", "B1"]
    with open_store(db) as store:
        store.add([answer(bridge_id=b, start_utc=T0 + dt.timedelta(days=i), end_utc=T0 + dt.timedelta(days=i))
                   for i, b in enumerate(ids)])
        return store.bridges(), [r.bridge_id for r in store.records()]


def test_sqlite_lists_bridges_in_code_point_order(tmp_path):
    assert ids_in_order(tmp_path / "h.sqlite") == (["B1", "B10", "B2", "a1", "b2"],) * 2


def test_sqlite_and_postgresql_list_bridges_in_the_same_order(tmp_path, postgres_url):
    assert ids_in_order(postgres_url) == ids_in_order(tmp_path / "h.sqlite")
