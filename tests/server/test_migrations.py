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
