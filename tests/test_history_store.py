"""The history store (ishm.history.store): round trips on SQLite and PostgreSQL, migrations, duplicates.

The PostgreSQL tests need a server: ``.ci/with-postgres`` starts one and exports
ISHM_TEST_POSTGRES_URL.  Without it they skip locally and fail in CI (CI=true).
"""

import datetime as dt
import json
import os
import sqlite3

import pytest

from ishm.errors import IshmError
from ishm.history import SCHEMA_VERSION, HistoryRecord, open_store, record_from_identification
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
