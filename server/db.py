"""Database engine, sessions and migrations, for SQLite (embedded default) and PostgreSQL.

SQLite runs in WAL mode with ``synchronous=FULL`` so a committed attempt survives a crash, and every
transaction starts with ``BEGIN IMMEDIATE`` (write transactions then queue on the busy timeout instead of
failing with "database is locked" when two readers try to upgrade). Read-only work such as exports uses
:func:`read_sessionmaker`, which begins deferred so it never blocks writers.
"""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any

from sqlalchemy import Connection, Engine, create_engine, event, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

from server.config import REPO

MIGRATIONS = REPO / "migrations"


def is_sqlite(url: str) -> bool:
    return make_url(url).get_backend_name() == "sqlite"


def make_engine(url: str, **kwargs: Any) -> Engine:
    """An engine for ``url``; creates the folder of a SQLite file and sets its pragmas."""
    if is_sqlite(url):
        u = make_url(url)
        if u.database and u.database != ":memory:":
            Path(u.database).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30}, **kwargs)
        _sqlite_pragmas(engine)
        return engine
    kwargs.setdefault("pool_size", 10)
    kwargs.setdefault("max_overflow", 20)
    kwargs.setdefault("pool_timeout", 10)  # then 503 database_busy rather than a request hanging for 30 s
    # No pre-ping: it is one more round trip per transaction, paid by every request. A connection broken by a
    # database restart fails its request instead; SQLAlchemy then replaces every older connection of the pool,
    # and the error is a 503 that the participant's page retries (server.errors).
    kwargs.setdefault("pool_recycle", 3600)
    return create_engine(url, **kwargs)


def _sqlite_pragmas(engine: Engine) -> None:
    @event.listens_for(engine, "connect")
    def _connect(dbapi_conn: Any, record: Any) -> None:
        # take transaction control away from the sqlite3 module so BEGIN is ours (SQLAlchemy's recipe)
        dbapi_conn.isolation_level = None
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute("PRAGMA synchronous=FULL")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute("PRAGMA busy_timeout=30000")
        cur.close()

    @event.listens_for(engine, "begin")
    def _begin(conn: Any) -> None:
        mode = conn.get_execution_options().get("sqlite_begin", "IMMEDIATE")
        conn.exec_driver_sql(f"BEGIN {mode}")


def write_sessionmaker(engine: Engine) -> sessionmaker[Session]:
    """Sessions for request handling (SQLite: ``BEGIN IMMEDIATE``, one writer of this process at a time)."""
    info = {"write_lock": threading.RLock()} if engine.dialect.name == "sqlite" else {}
    return sessionmaker(engine, expire_on_commit=False, info=info)


def read_sessionmaker(engine: Engine) -> sessionmaker[Session]:
    """Sessions for long reads such as streamed exports (SQLite: deferred, never blocks writers)."""
    return sessionmaker(engine.execution_options(sqlite_begin="DEFERRED"), expire_on_commit=False)


@contextmanager
def transaction(factory: sessionmaker[Session]) -> Iterator[Session]:
    """A session whose transaction commits on success and rolls back on any exception.

    SQLite admits one writer; a thread that finds the database locked sleeps in SQLite's busy handler with
    a back-off of up to 100 ms. Queueing this process's writers on a lock instead wakes the next one the
    moment the previous commit is done (the busy timeout still covers other processes, e.g. an export).
    """
    lock = factory.kw.get("info", {}).get("write_lock")
    with lock if lock is not None else nullcontext(), factory() as session, session.begin():
        yield session


@contextmanager
def core_transaction(factory: sessionmaker[Session]) -> Iterator[Connection]:
    """What :func:`transaction` is, on a SQLAlchemy Core connection instead of an ORM session: for the prebuilt
    statements of the participant's frequent requests (an ORM session's set-up, flush and commit bookkeeping cost
    those requests more CPU than their statements)."""
    lock = factory.kw.get("info", {}).get("write_lock")
    engine: Engine = factory.kw["bind"]
    with lock if lock is not None else nullcontext(), engine.begin() as conn:
        yield conn


@contextmanager
def unflushed_transaction(factory: sessionmaker[Session]) -> Iterator[Connection]:
    """A Core transaction whose commit does not wait for the database to flush it to disk, for writes whose loss in
    a crash of the database is harmless (a rate-limit take: the tokens come back; a session's last activity: at
    most a minute of it) and never for a participant's attempt. PostgreSQL: ``synchronous_commit`` off for this
    transaction only (``SET LOCAL``; every other transaction keeps waiting for its WAL flush, which costs a
    placement milliseconds on a busy disk). SQLite: an ordinary transaction (``synchronous=FULL``)."""
    with core_transaction(factory) as conn:
        if conn.dialect.name == "postgresql":
            conn.execute(_NO_FLUSH_WAIT)
        yield conn


_NO_FLUSH_WAIT = text("SET LOCAL synchronous_commit TO OFF")


def alembic_config(url: str) -> Any:
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.set_main_option("path_separator", "os")
    cfg.attributes["url"] = url
    return cfg


def upgrade(url: str, revision: str = "head") -> None:
    """Apply the Alembic migrations to ``url`` (creating a SQLite file if needed).

    On PostgreSQL the migration runs under an advisory lock, so several server processes starting at once
    against one database migrate it once (the others wait, then find it at head).
    """
    from alembic import command

    if is_sqlite(url):
        make_engine(url).dispose()  # creates the folder
        command.upgrade(alembic_config(url), revision)
        return
    engine = make_engine(url, pool_size=1, max_overflow=0)
    try:
        with engine.connect() as conn:
            conn.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": lock_key("vtlab.migrations")})
            cfg = alembic_config(url)
            cfg.attributes["connection"] = conn
            command.upgrade(cfg, revision)
            conn.commit()
    finally:
        engine.dispose()


def lock_key(name: str) -> int:
    """A PostgreSQL advisory lock key (signed 64-bit) for a name."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "big", signed=True)
