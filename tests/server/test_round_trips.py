"""What a new placement sends to the database: on PostgreSQL every round trip needs the database's process
scheduled on a CPU, so their number is part of what a placement costs (docs/server.md, "How an attempt is made
durable"). A guard against a change that quietly adds statements or transactions to the frequent path."""

from __future__ import annotations

from typing import Any

from sqlalchemy import event

from server.samples import MISSING
from tests.server.conftest import Participant, TestClient


def test_a_new_placement_is_six_statements_in_two_transactions(client: TestClient,
                                                             db_url: str) -> None:
    p = Participant.start(client)
    trial = p.begin()["trial"]
    engine = client.app.state.ctx.engine  # type: ignore[attr-defined]
    sent: list[str] = []

    def statement(conn: Any, cursor: Any, sql: str, *args: Any) -> None:
        if not sql.startswith("BEGIN"):  # SQLite's BEGIN IMMEDIATE, sent by the "begin" listener (server.db)
            sent.append(sql.split(None, 1)[0].upper())

    def autocommit(conn: Any) -> bool:  # psycopg's flag (no query); SQLite's connections never are
        return bool(getattr(conn.connection.dbapi_connection, "autocommit", False) is True)

    def begin(conn: Any) -> None:
        if not autocommit(conn):  # in autocommit, SQLAlchemy's "begin" sends nothing to the database
            sent.append("BEGIN")

    def commit(conn: Any) -> None:
        if not autocommit(conn):
            sent.append("COMMIT")

    listeners = {"before_cursor_execute": statement, "begin": begin, "commit": commit}
    for name, fn in listeners.items():
        event.listen(engine, name, fn)
    try:
        r = p.post("/placements", {"trial_index": trial["index"], "level_id": trial["level_id"], "tool": "obj1",
                                   "x": MISSING[0], "y": MISSING[1], "client_time_ms": 1.0,
                                   "attempt_id": "round-trips-0001"})
    finally:
        for name, fn in listeners.items():
            event.remove(engine, name, fn)
    assert r.status_code == 200, r.text
    # the address's bucket, the session with its trial and a prior attempt, the session's bucket; then the
    # numbering, the insert and the level's attempts in the one transaction that is committed before the answer
    admission = ["INSERT", "SELECT", "INSERT"]
    write = ["UPDATE", "INSERT", "SELECT"]
    if db_url.startswith("postgresql"):  # the admission's commit does not wait for the disk
        admission = ["SET", *admission]
    assert sent == ["BEGIN", *admission, "COMMIT", "BEGIN", *write, "COMMIT"]


def test_only_the_admission_commits_without_waiting_for_the_disk(client: TestClient, db_url: str) -> None:
    """``SET LOCAL``: the attempt's own transaction, and every later one on the connection, waits for its flush."""
    if not db_url.startswith("postgresql"):
        return  # SQLite: every commit is synchronous=FULL
    from sqlalchemy import text

    p = Participant.start(client)
    trial = p.begin()["trial"]
    engine = client.app.state.ctx.engine  # type: ignore[attr-defined]
    during: list[str] = []

    def statement(conn: Any, cursor: Any, sql: str, *args: Any) -> None:
        if sql.startswith("INSERT INTO attempts"):  # in the attempt's transaction, on its connection
            during.append(conn.exec_driver_sql("SHOW synchronous_commit").scalar())

    event.listen(engine, "before_cursor_execute", statement)
    try:
        r = p.post("/placements", {"trial_index": trial["index"], "level_id": trial["level_id"], "tool": "obj1",
                                   "x": MISSING[0], "y": MISSING[1], "client_time_ms": 1.0,
                                   "attempt_id": "round-trips-0002"})
    finally:
        event.remove(engine, "before_cursor_execute", statement)
    assert r.status_code == 200, r.text
    assert during == ["on"]
    with engine.connect() as conn:
        assert conn.execute(text("SHOW synchronous_commit")).scalar() == "on"
