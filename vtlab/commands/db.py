"""``vtlab db upgrade [--database URL]``: apply the Alembic migrations."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("db", help="database maintenance")
    dbsub = p.add_subparsers(dest="db_command", metavar="ACTION")
    dbsub.required = True
    up = dbsub.add_parser("upgrade", help="apply all migrations (creates the database tables)")
    up.add_argument("--database", help="database URL (default: $VTLAB_DATABASE_URL or sqlite:///var/vtlab.db)")
    up.set_defaults(func=run_upgrade)


def run_upgrade(args: argparse.Namespace) -> int:
    from vtlab.commands.serve import migrate, settings_from

    settings = settings_from(args)
    migrate(settings.database_url)
    print(f"vtlab: {settings.database_url} is at the latest schema")
    return 0
