"""The history store: every identification of every bridge, in SQLite (a file) or PostgreSQL (a URL).

:func:`open_store` opens (and, where allowed, creates) a store and brings its schema up to
:data:`~ishm.history.schema.SCHEMA_VERSION` by the ordered migrations of
:mod:`ishm.history.schema`, all in one transaction; opened for reading only, it writes nothing and
refuses an older store.  :meth:`HistoryStore.add` stores records in one transaction and skips
those already stored (same bridge, same time span of crossings), saying which.

Examples
--------
>>> from ishm.history import open_store
>>> with open_store("history.sqlite") as store:            # doctest: +SKIP
...     outcome = store.add(records)
...     print(outcome.summary())
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import logging
import sqlite3
from dataclasses import dataclass
from pathlib import Path

from ishm.errors import IshmError, ParameterError
from ishm.history.record import HistoryRecord, format_utc, parse_utc
from ishm.history.schema import SCHEMA_VERSION, TABLE, VERSION_TABLE, migration_statements

__all__ = ["HistoryStore", "AddOutcome", "open_store", "DEFAULT_DB", "describe_db", "database_errors", "first_line"]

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
    """An open history store (use :func:`open_store`); a context manager that closes it.

    Every database error is raised as :class:`~ishm.errors.IshmError` naming the store and the
    database's first line of complaint.
    """

    def __init__(self, connection, dialect: str, name: str, *, read_only: bool = False):
        self._conn = connection
        self.dialect = dialect
        self.name = name
        self.read_only = read_only
        self._errors = database_errors(dialect)

    # -------------------------------------------------------------- lifecycle
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        with contextlib.suppress(*self._errors):
            self._conn.close()

    def _sql(self, text: str) -> str:
        return text if self.dialect == "sqlite" else text.replace("?", "%s")

    def _execute(self, cursor, text: str, params=()):
        cursor.execute(self._sql(text), params)
        return cursor

    @contextlib.contextmanager
    def _transaction(self):
        """One explicit transaction: committed when the block ends, rolled back (DDL included) when it raises.

        The SQLite connection is in autocommit mode (``isolation_level=None``), so ``BEGIN`` here makes
        the ALTER TABLEs of a migration part of the transaction; PostgreSQL's DDL is transactional.
        """
        if self.dialect == "sqlite":
            self._conn.execute("BEGIN")
        try:
            yield
        except BaseException:
            with contextlib.suppress(*self._errors):
                self._conn.rollback()
            raise
        self._conn.commit()

    @contextlib.contextmanager
    def _reporting(self, doing: str):
        """Database errors inside the block as one IshmError: what was being done, where, and why."""
        try:
            yield
        except self._errors as exc:
            raise IshmError(f"{doing} the history store {self.name} failed: {first_line(exc)}") from None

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
        """Apply the migrations up to ``target`` in one transaction (all or none); returns the versions applied.

        Raises
        ------
        IshmError
            ``"migration N failed: ..."`` (the store stays at its old version), a store newer than this
            ishm, or a store opened read-only.
        """
        current = self.schema_version()
        if current > SCHEMA_VERSION:
            raise IshmError(f"the history store {self.name} has schema version {current}, newer than this ishm "
                            f"knows ({SCHEMA_VERSION}): upgrade ishm to use it")
        if not 1 <= target <= SCHEMA_VERSION:
            raise ParameterError(f"schema version {target} must be in 1..{SCHEMA_VERSION}")
        if current >= target:
            return []
        if self.read_only:
            raise IshmError(f"the history store {self.name} is at schema version {current}; `ishm history add` "
                            "migrates it")
        applied = []
        with self._transaction():
            cur = self._conn.cursor()
            for version in range(current + 1, target + 1):
                try:
                    if version == 1:
                        self._execute(cur, f"CREATE TABLE {VERSION_TABLE} (version INTEGER PRIMARY KEY, "
                                           "applied_utc TEXT NOT NULL)")
                    for statement in migration_statements(version, self.dialect):
                        self._execute(cur, statement)
                    self._execute(cur, f"INSERT INTO {VERSION_TABLE} (version, applied_utc) VALUES (?, ?)",
                                  (version, format_utc(_dt.datetime.now(_dt.timezone.utc))))
                except self._errors as exc:
                    raise IshmError(f"the history store {self.name}: migration {version} failed: {first_line(exc)} "
                                    f"(the store stays at schema version {current})") from None
                applied.append(version)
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
        with self._reporting("adding to"), self._transaction():
            cur = self._conn.cursor()
            for record in records:
                self._execute(cur, insert, _row_of(record, now))
                (added if cur.rowcount == 1 else duplicates).append(record)
        log.info("history store %s: %d added, %d already stored", self.name, len(added), len(duplicates))
        return AddOutcome(tuple(added), tuple(duplicates))

    def records(self, bridge_id: str | None = None, *, start_utc=None, end_utc=None) -> list:
        """The stored records, by bridge id (code-point order, as :meth:`bridges`) and then time.

        Of one bridge, and of campaigns starting in [start, end] UTC (a date-only end: the end of that day).
        """
        where, params = [], []
        if bridge_id is not None:
            where.append("bridge_id = ?")
            params.append(str(bridge_id))
        if start_utc is not None:
            where.append("start_utc >= ?")
            params.append(format_utc(parse_utc(start_utc, what="start")))
        if end_utc is not None:
            where.append("start_utc <= ?")
            params.append(format_utc(parse_utc(end_utc, what="end", end_of_day=True)))
        clause = f" WHERE {' AND '.join(where)}" if where else ""
        with self._reporting("reading"):
            rows = self._execute(self._conn.cursor(), f"SELECT id, {', '.join(_COLUMNS)} FROM {TABLE}{clause}",
                                 params).fetchall()
            self._end_read()
        # sorted here, not by ORDER BY: SQLite compares text by bytes, PostgreSQL by its locale's collation
        return sorted((_record_of(row) for row in rows), key=lambda r: (r.bridge_id, r.start_utc, r.end_utc))

    def bridges(self) -> list:
        """The bridge ids in the store, in code-point order (``"B10" < "B2" < "b2"``) on both back ends."""
        with self._reporting("reading"):
            rows = self._execute(self._conn.cursor(), f"SELECT DISTINCT bridge_id FROM {TABLE}").fetchall()
            self._end_read()
        return sorted(row[0] for row in rows)

    def _end_read(self) -> None:
        if self.dialect == "postgresql":          # psycopg opened a transaction for the SELECT
            self._conn.commit()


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
        True: create a missing SQLite file and migrate an older schema (for commands that add).
        False: open read-only (for commands that only read): refuse a missing file, and a store whose
        schema is older than this ishm's, which ``ishm history add`` migrates; nothing is written.
    schema_version : int
        Migrate up to this version (default: the latest); with ``create`` only.

    Raises
    ------
    IshmError
        When the store cannot be opened or read, does not exist or is older (``create=False``), a
        migration fails, or the store is newer than this ishm.
    """
    store = _connect(db, create=create)
    try:
        current = store.schema_version()
        if create:
            store.migrate(schema_version)
        elif current == 0:
            raise IshmError(f"the history store {store.name} is empty: add identifications first "
                            f"(ishm history add ... --db {db})")
        elif current != SCHEMA_VERSION:
            store.migrate(SCHEMA_VERSION)          # refuses: newer than this ishm, or read-only
        store._end_read()
    except store._errors as exc:
        store.close()
        if store.dialect == "sqlite":
            raise IshmError(f"{db} is not a history store (SQLite says: {first_line(exc)})") from None
        raise IshmError(f"opening the history store {store.name} failed: {first_line(exc)}") from None
    except BaseException:
        store.close()
        raise
    return store


def _connect(db, *, create: bool) -> HistoryStore:
    """A :class:`HistoryStore` on ``db``, read-only unless ``create``; nothing read yet."""
    if _is_url(db):
        conn = _connect_postgres(str(db))
        conn.read_only = not create
        return HistoryStore(conn, "postgresql", describe_db(db), read_only=not create)
    path = Path(db)
    if path.is_dir():
        raise IshmError(f"--db {path} is a folder; give a SQLite file name (e.g. {DEFAULT_DB}) or a postgresql:// URL")
    if not path.exists() and not create:
        raise IshmError(f"no history store at {path}: add identifications first (ishm history add ... --db {path})")
    if not path.parent.exists():
        raise IshmError(f"--db {path}: its folder {path.parent} does not exist")
    try:
        if create:
            conn = sqlite3.connect(str(path), isolation_level=None)
        else:
            conn = sqlite3.connect(path.resolve().as_uri() + "?mode=ro", uri=True, isolation_level=None)
        conn.execute("PRAGMA foreign_keys = ON")
    except sqlite3.Error as exc:
        raise IshmError(f"cannot open the SQLite history store {path}: {exc}") from None
    return HistoryStore(conn, "sqlite", describe_db(path), read_only=not create)


def database_errors(dialect: str) -> tuple:
    """The exception classes of ``dialect``'s driver (psycopg imported only for PostgreSQL)."""
    if dialect == "sqlite":
        return (sqlite3.Error,)
    import psycopg

    return (psycopg.Error,)


def first_line(exc: BaseException) -> str:
    """The first line of a database error's message (its class name when it has none)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _connect_postgres(url: str):
    try:
        import psycopg
    except ImportError:
        raise IshmError("a postgresql:// store needs psycopg: pip install 'ishm[postgres]'") from None
    try:
        return psycopg.connect(url, connect_timeout=10)
    except psycopg.Error as exc:
        raise IshmError(f"cannot connect to {describe_db(url)}: {first_line(exc)}") from None
