"""The history store: every identification of every bridge, in SQLite (a file) or PostgreSQL (a URL).

:func:`open_store` opens (and, where allowed, creates) a store and brings its schema up to
:data:`~ishm.history.schema.SCHEMA_VERSION` by the ordered migrations of
:mod:`ishm.history.schema`.  :meth:`HistoryStore.add` stores records in one transaction and skips
those already stored (same bridge, same time span of crossings), saying which.

Examples
--------
>>> from ishm.history import open_store
>>> with open_store("history.sqlite") as store:            # doctest: +SKIP
...     outcome = store.add(records)
...     print(outcome.summary())
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
import sqlite3
from dataclasses import dataclass
from pathlib import Path

from ishm.errors import IshmError, ParameterError
from ishm.history.record import HistoryRecord, format_utc, parse_utc
from ishm.history.schema import SCHEMA_VERSION, TABLE, VERSION_TABLE, migration_statements

__all__ = ["HistoryStore", "AddOutcome", "open_store", "DEFAULT_DB", "describe_db"]

log = logging.getLogger(__name__)

#: The store used when no ``--db`` is given: a SQLite file in the working folder.
DEFAULT_DB = "ishm-history.sqlite"

_COLUMNS = ("bridge_id", "start_utc", "end_utc", "frequency_hz", "uncertainty_hz", "reason", "refers_to", "method",
            "ishm_version", "n_evidence", "n_consistent", "n_runs", "trains", "speeds_kmh", "identification",
            "added_utc", "temperature_c", "temperature_from")


def _is_url(db: str) -> bool:
    return str(db).startswith(("postgresql://", "postgres://"))


def describe_db(db) -> str:
    """How a store is named in messages: the SQLite file, or the PostgreSQL URL without its password."""
    if not _is_url(db):
        return f"SQLite file {db}"
    head, sep, tail = str(db).partition("@")
    if sep and ":" in head.split("//", 1)[1]:
        scheme, user = head.split("//", 1)
        head = f"{scheme}//{user.split(':', 1)[0]}:***"
    return f"PostgreSQL {head}{sep}{tail}"


@dataclass(frozen=True)
class AddOutcome:
    """What :meth:`HistoryStore.add` did: the records stored and those skipped as already stored."""

    added: tuple
    duplicates: tuple

    def summary(self) -> str:
        lines = [f"added {len(self.added)} identification(s), {len(self.duplicates)} already stored (not added again)"]
        lines += [f"  already stored: {r.bridge_id} {format_utc(r.start_utc)} – {format_utc(r.end_utc)}"
                  for r in self.duplicates]
        return "\n".join(lines)


class HistoryStore:
    """An open history store (use :func:`open_store`); a context manager that closes it."""

    def __init__(self, connection, dialect: str, name: str):
        self._conn = connection
        self.dialect = dialect
        self.name = name

    # -------------------------------------------------------------- lifecycle
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        self._conn.close()

    def _sql(self, text: str) -> str:
        return text if self.dialect == "sqlite" else text.replace("?", "%s")

    def _execute(self, cursor, text: str, params=()):
        cursor.execute(self._sql(text), params)
        return cursor

    # -------------------------------------------------------------- schema
    def schema_version(self) -> int:
        """The schema version of the database (0: empty)."""
        cur = self._conn.cursor()
        if not self._has_table(cur, VERSION_TABLE):
            return 0
        row = self._execute(cur, f"SELECT MAX(version) FROM {VERSION_TABLE}").fetchone()
        return int(row[0] or 0)

    def _has_table(self, cur, table: str) -> bool:
        if self.dialect == "sqlite":
            q = "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = ?"
        else:
            q = "SELECT COUNT(*) FROM information_schema.tables WHERE table_schema = current_schema() AND table_name = ?"
        return bool(self._execute(cur, q, (table,)).fetchone()[0])

    def migrate(self, target: int = SCHEMA_VERSION) -> list:
        """Apply the migrations up to ``target`` in one transaction; returns the versions applied."""
        current = self.schema_version()
        if current > SCHEMA_VERSION:
            raise IshmError(f"the history store {self.name} has schema version {current}, newer than this ishm "
                            f"knows ({SCHEMA_VERSION}): upgrade ishm to use it")
        if not 1 <= target <= SCHEMA_VERSION:
            raise ParameterError(f"schema version {target} must be in 1..{SCHEMA_VERSION}")
        applied = []
        cur = self._conn.cursor()
        try:
            if current == 0:
                self._execute(cur, f"CREATE TABLE {VERSION_TABLE} (version INTEGER PRIMARY KEY, applied_utc TEXT NOT NULL)")
            for version in range(current + 1, target + 1):
                for statement in migration_statements(version, self.dialect):
                    self._execute(cur, statement)
                self._execute(cur, f"INSERT INTO {VERSION_TABLE} (version, applied_utc) VALUES (?, ?)",
                              (version, format_utc(_dt.datetime.now(_dt.timezone.utc))))
                applied.append(version)
            self._conn.commit()
        except BaseException:
            self._conn.rollback()
            raise
        if applied:
            log.info("history store %s: schema migrated from version %d to %d", self.name, current, target)
        return applied

    # -------------------------------------------------------------- records
    def add(self, records) -> AddOutcome:
        """Store ``records`` in one transaction (all or none); those already stored are skipped and listed.

        A record is already stored when the store holds one of the same bridge and the same time span
        of crossings (start and end, UTC).
        """
        added, duplicates = [], []
        now = format_utc(_dt.datetime.now(_dt.timezone.utc))
        placeholders = ", ".join("?" for _ in _COLUMNS)
        insert = (f"INSERT INTO {TABLE} ({', '.join(_COLUMNS)}) VALUES ({placeholders}) "
                  "ON CONFLICT (bridge_id, start_utc, end_utc) DO NOTHING")
        cur = self._conn.cursor()
        try:
            for record in records:
                self._execute(cur, insert, _row_of(record, now))
                (added if cur.rowcount == 1 else duplicates).append(record)
            self._conn.commit()
        except BaseException:
            self._conn.rollback()
            raise
        log.info("history store %s: %d added, %d already stored", self.name, len(added), len(duplicates))
        return AddOutcome(tuple(added), tuple(duplicates))

    def records(self, bridge_id: str | None = None, *, start_utc=None, end_utc=None) -> list:
        """The stored records in time order (of one bridge, and of campaigns starting in [start, end] UTC)."""
        where, params = [], []
        if bridge_id is not None:
            where.append("bridge_id = ?")
            params.append(str(bridge_id))
        if start_utc is not None:
            where.append("start_utc >= ?")
            params.append(format_utc(parse_utc(start_utc, what="start")))
        if end_utc is not None:
            where.append("start_utc <= ?")
            params.append(format_utc(parse_utc(end_utc, what="end")))
        clause = f" WHERE {' AND '.join(where)}" if where else ""
        cur = self._execute(self._conn.cursor(), f"SELECT id, {', '.join(_COLUMNS)} FROM {TABLE}{clause} "
                                                 "ORDER BY bridge_id, start_utc, end_utc", params)
        return [_record_of(row) for row in cur.fetchall()]

    def bridges(self) -> list:
        """The bridge ids in the store, sorted."""
        cur = self._execute(self._conn.cursor(), f"SELECT DISTINCT bridge_id FROM {TABLE} ORDER BY bridge_id")
        return [row[0] for row in cur.fetchall()]


def _row_of(r: HistoryRecord, added_utc: str) -> tuple:
    return (r.bridge_id, format_utc(r.start_utc), format_utc(r.end_utc), r.frequency_hz, r.uncertainty_hz, r.reason,
            r.refers_to, r.method, r.ishm_version, r.n_evidence, r.n_consistent, r.n_runs, json.dumps(list(r.trains)),
            json.dumps(list(r.speeds_kmh)), json.dumps(r.identification, allow_nan=False), added_utc,
            r.temperature_c, r.temperature_from)


def _record_of(row) -> HistoryRecord:
    values = dict(zip(("id", *_COLUMNS), row))
    return HistoryRecord(
        bridge_id=values["bridge_id"], start_utc=values["start_utc"], end_utc=values["end_utc"],
        frequency_hz=values["frequency_hz"], uncertainty_hz=values["uncertainty_hz"], reason=values["reason"],
        refers_to=values["refers_to"], method=values["method"], ishm_version=values["ishm_version"],
        n_evidence=values["n_evidence"], n_consistent=values["n_consistent"], n_runs=values["n_runs"],
        trains=tuple(json.loads(values["trains"])), speeds_kmh=tuple(json.loads(values["speeds_kmh"])),
        temperature_c=values["temperature_c"], temperature_from=values["temperature_from"],
        identification=json.loads(values["identification"]), record_id=int(values["id"]))


def open_store(db=DEFAULT_DB, *, create: bool = True, schema_version: int = SCHEMA_VERSION) -> HistoryStore:
    """Open the history store ``db``: a SQLite file path, or a ``postgresql://`` URL.

    Parameters
    ----------
    db : str or Path
        A SQLite file (created when missing and ``create``) or ``postgresql://user@host:port/dbname``
        (needs ``pip install 'ishm[postgres]'``).
    create : bool
        False: refuse a SQLite file that does not exist (for commands that only read).
    schema_version : int
        Migrate up to this version (default: the latest); an older store is migrated on opening.

    Raises
    ------
    IshmError
        When the store cannot be opened, does not exist (``create=False``), or is newer than this ishm.
    """
    if _is_url(db):
        store = HistoryStore(_connect_postgres(str(db)), "postgresql", describe_db(db))
    else:
        path = Path(db)
        if path.is_dir():
            raise IshmError(f"--db {path} is a folder; give a SQLite file name (e.g. {DEFAULT_DB}) or a postgresql:// URL")
        if not path.exists() and not create:
            raise IshmError(f"no history store at {path}: add identifications first (ishm history add ... --db {path})")
        if not path.parent.exists():
            raise IshmError(f"--db {path}: its folder {path.parent} does not exist")
        try:
            conn = sqlite3.connect(str(path))
            conn.execute("PRAGMA foreign_keys = ON")
        except sqlite3.Error as exc:
            raise IshmError(f"cannot open the SQLite history store {path}: {exc}") from None
        store = HistoryStore(conn, "sqlite", describe_db(path))
    try:
        if store.schema_version() < schema_version:
            store.migrate(schema_version)
        elif store.schema_version() > SCHEMA_VERSION:
            store.migrate(SCHEMA_VERSION)          # refuses, naming the versions
    except sqlite3.DatabaseError as exc:
        store.close()
        raise IshmError(f"{db} is not a history store (SQLite says: {exc})") from None
    except BaseException:
        store.close()
        raise
    return store


def _connect_postgres(url: str):
    try:
        import psycopg
    except ImportError:
        raise IshmError("a postgresql:// store needs psycopg: pip install 'ishm[postgres]'") from None
    try:
        return psycopg.connect(url, connect_timeout=10)
    except psycopg.Error as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise IshmError(f"cannot connect to {describe_db(url)}: {first}") from None
