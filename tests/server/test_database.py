"""The connection pool on PostgreSQL: a connection broken under the server (a database restart) costs one
request a 503 that clients retry, and the next request works on a fresh connection."""

from __future__ import annotations

import pytest
from sqlalchemy import create_engine, text

from tests.server.conftest import PG_URL, Participant, TestClient


def test_a_broken_connection_is_a_503_and_then_replaced(client: TestClient, db_url: str) -> None:
    if not db_url.startswith("postgresql"):
        pytest.skip("SQLite has no connection to lose")
    p = Participant.start(client)
    assert client.get(p.url()).status_code == 200
    engine = client.app.state.ctx.engine  # type: ignore[attr-defined]
    with engine.connect() as conn:  # the pool's one connection, which the requests above used
        pid = conn.execute(text("SELECT pg_backend_pid()")).scalar_one()
    admin = create_engine(PG_URL, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        assert conn.execute(text("SELECT pg_terminate_backend(:pid)"), {"pid": pid}).scalar_one()
    admin.dispose()
    r = client.get(p.url())
    assert r.status_code == 503 and r.json()["error"]["code"] == "database_unavailable", r.text
    assert r.headers["Retry-After"] == "1"
    assert client.get(p.url()).status_code == 200
