"""``vtlab export attempts|sessions|events|json|dictionary --database URL --out FILE``: offline export."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vtlab.cli import CommandError

TABLES = ("attempts", "sessions", "events", "json", "dictionary")


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("export", help="export the data of a database as CSV or JSON")
    p.add_argument("table", choices=TABLES)
    p.add_argument("--database", help="database URL (default: $VTLAB_DATABASE_URL or sqlite:///var/vtlab.db)")
    p.add_argument("--out", required=True, help="output file ('-' for standard output)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from sqlalchemy import inspect
    from sqlalchemy.exc import OperationalError

    from server import export
    from server.config import get_settings
    from server.db import make_engine, read_sessionmaker

    url = args.database or get_settings().database_url
    engine = make_engine(url)
    try:
        try:
            if not inspect(engine).has_table("attempts"):
                raise CommandError(f"{url} has no vtlab tables; run 'vtlab db upgrade --database {url}' first")
        except OperationalError as exc:
            raise CommandError(f"cannot open {url}: {str(exc.orig).strip()}") from None
        factory = read_sessionmaker(engine)
        if args.table == "json":
            chunks = export.stream_json(factory)
        elif args.table == "dictionary":
            chunks = export.dictionary_csv()
        else:
            chunks = export.stream_csv(factory, args.table)
        if args.out == "-":
            for c in chunks:
                sys.stdout.write(c)
        else:
            out = Path(args.out)
            out.parent.mkdir(parents=True, exist_ok=True)
            with out.open("w", encoding="utf-8", newline="") as f:
                for c in chunks:
                    f.write(c)
            print(f"vtlab: wrote {out}", file=sys.stderr)
    finally:
        engine.dispose()
    return 0
