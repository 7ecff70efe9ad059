"""Migrations are code: an empty database upgraded to head matches the models exactly."""

from __future__ import annotations

from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import inspect

from server.db import alembic_config, make_engine, upgrade
from server.models import Base


def test_upgrade_empty_database_to_head_has_no_drift(db_url: str) -> None:
    upgrade(db_url)
    engine = make_engine(db_url)
    try:
        with engine.connect() as conn:
            ctx = MigrationContext.configure(conn, opts={"compare_type": True, "compare_server_default": True})
            assert compare_metadata(ctx, Base.metadata) == []
            head = ScriptDirectory.from_config(alembic_config(db_url)).get_current_head()
            assert ctx.get_current_revision() == head
        assert set(inspect(engine).get_table_names()) >= {"sessions", "trials", "attempts", "events"}
    finally:
        engine.dispose()
    upgrade(db_url)  # idempotent


def test_sqlite_runs_in_wal_mode(tmp_path) -> None:
    url = f"sqlite:///{tmp_path / 'sub' / 'x.db'}"
    upgrade(url)
    engine = make_engine(url)
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA synchronous").scalar() == 2  # FULL
    engine.dispose()


def test_vtlab_db_upgrade(db_url: str, capsys) -> None:
    from vtlab.cli import main as vtlab

    assert vtlab(["db", "upgrade", "--database", db_url]) == 0
    assert "latest schema" in capsys.readouterr().out
    engine = make_engine(db_url)
    assert inspect(engine).has_table("attempts")
    engine.dispose()
    assert vtlab(["db", "upgrade", "--database", "postgresql+psycopg://nobody@127.0.0.1:1/none"]) == 2
    assert "cannot migrate" in capsys.readouterr().err


def test_sessions_recorded_before_last_seen_at_get_their_last_known_activity(db_url: str) -> None:
    from sqlalchemy import text

    upgrade(db_url, "0002")
    engine = make_engine(db_url)
    columns = ("public_id, token_hash, experiment_id, experiment_version, experiment_hash, kind, status, phase, "
               "params, client, seed, current_index, n_trials, created_at")
    try:
        with engine.begin() as conn:
            for i, created in enumerate(("2026-01-01 10:00:00", "2026-01-01 11:00:00")):
                conn.execute(text(f"INSERT INTO sessions ({columns}) VALUES (:p, :t, 'e', '1', 'h', 'live', "
                                  f"'active', 'trials', '{{}}', '{{}}', 1, 0, 1, '{created}+00:00')"),
                             {"p": f"s{i}", "t": f"t{i}"})
            conn.execute(text("INSERT INTO events (session_id, type, server_time, data) "
                              "SELECT id, 'blur', '2026-01-01 10:20:00+00:00', '{}' FROM sessions WHERE public_id = 's0'"))
        upgrade(db_url)
        with engine.connect() as conn:
            seen = dict(conn.execute(text("SELECT public_id, last_seen_at FROM sessions")).all())
    finally:
        engine.dispose()
    as_text = {k: str(v) for k, v in seen.items()}
    assert as_text["s0"].startswith("2026-01-01 10:20:00") and as_text["s1"].startswith("2026-01-01 11:00:00")
