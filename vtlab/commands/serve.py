"""``vtlab serve``: migrate the database, then run the experiment server.

    vtlab serve [--database URL] [--experiment FILE] [--levels DIR] [--host H] [--port P] [--workers N]
                [--processes N]

When ``VTLAB_ADMIN_TOKEN`` is unset a random experimenter token is generated and printed once.

Several ``vtlab serve`` processes may serve one experiment from one PostgreSQL database (every shared state is
in the database), on ports of their own behind a proxy or, with ``--processes N``, as N processes sharing one
port. SQLite is the embedded one-process database: ``--processes`` above 1, or a second ``vtlab serve`` on the
same SQLite file, is refused with a message saying so.
"""

from __future__ import annotations

import argparse
import os
import secrets
import sys
from pathlib import Path
from typing import IO, Any

from vtlab.cli import CommandError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("serve", help="run the experiment server (applies database migrations first)")
    p.add_argument("--database", help="database URL (default: $VTLAB_DATABASE_URL or sqlite:///var/vtlab.db)")
    p.add_argument("--experiment", type=Path, help="experiment file (default: levels/experiments/demo.yaml)")
    p.add_argument("--levels", type=Path, help="folder of level files (default: levels)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--workers", type=int, help="simulation processes (default: one per CPU; per server process)")
    p.add_argument("--processes", type=int, default=1,
                   help="server processes sharing this port (PostgreSQL only; each with its own --workers)")
    p.add_argument("--access-log", action="store_true", help="log every request")
    p.set_defaults(func=run)


def settings_from(args: argparse.Namespace) -> Any:
    """Settings from the environment, overridden by the command line."""
    from pydantic import ValidationError

    from server.config import Settings, settings_problems

    overrides: dict[str, Any] = {}
    for arg, field in (("database", "database_url"), ("experiment", "experiment"), ("levels", "levels_dir"),
                       ("workers", "workers")):
        value = getattr(args, arg, None)
        if value is not None:
            overrides[field] = value
    try:
        return Settings(**overrides)
    except ValidationError as exc:
        raise CommandError(settings_problems(exc)) from None


def migrate(url: str) -> None:
    from sqlalchemy.exc import OperationalError

    from server.db import upgrade

    try:
        upgrade(url)
    except OperationalError as exc:
        raise CommandError(f"cannot migrate {url}: {str(exc.orig).strip()}") from None


def hold_sqlite(url: str) -> IO[str] | None:
    """For a SQLite file, take the lock that makes this the only ``vtlab serve`` on it (held until exit)."""
    import fcntl

    from sqlalchemy.engine import make_url

    from server.db import is_sqlite

    if not is_sqlite(url):
        return None
    database = make_url(url).database
    if not database or database == ":memory:":
        return None
    path = Path(database).resolve().with_name(Path(database).name + ".serve-lock")
    lock = path.open("a+", encoding="utf-8")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.seek(0)
        other = lock.read().strip() or "unknown"
        lock.close()
        raise CommandError(
            f"another vtlab serve (pid {other}) is already serving the SQLite database {database}. SQLite is the "
            "embedded database of one server process; to run several processes, serve from PostgreSQL "
            "(--database postgresql+psycopg://USER@HOST/DB) and start each process with the same --database"
        ) from None
    lock.truncate(0)
    lock.write(f"{os.getpid()}\n")
    lock.flush()
    return lock


def run(args: argparse.Namespace) -> int:
    import uvicorn
    from pydantic import SecretStr

    from server.db import is_sqlite
    from server.experiment import ExperimentError, load_experiment
    from server.main import create_app

    settings = settings_from(args)
    try:
        experiment = load_experiment(settings.experiment, settings.levels_dir)
    except ExperimentError as exc:
        raise CommandError(str(exc)) from None
    if args.processes < 1:
        raise CommandError("--processes must be at least 1")
    if args.processes > 1 and is_sqlite(settings.database_url):
        raise CommandError(f"--processes {args.processes}: SQLite is the embedded database of one server process; "
                           "to run several processes, serve from PostgreSQL (--database postgresql+psycopg://USER@HOST/DB)")
    sqlite_lock = hold_sqlite(settings.database_url)  # noqa: F841 - held (open) while this process serves
    migrate(settings.database_url)
    if settings.admin_token is None:
        settings.admin_token = SecretStr(secrets.token_urlsafe(32))
        print(f"vtlab: experimenter token (shown once; set VTLAB_ADMIN_TOKEN to choose your own): "
              f"{settings.admin_token.get_secret_value()}", file=sys.stderr, flush=True)
    if args.processes > 1:
        return serve_processes(settings, args)
    app = create_app(settings, experiment=experiment)
    app.state.ctx.simulator.warm_up()
    print(f"vtlab: serving experiment {experiment.id!r} ({len(experiment.levels)} levels) on "
          f"http://{args.host}:{args.port} with {settings.workers} simulation workers", file=sys.stderr, flush=True)
    # keep idle connections longer than a participant's pause between requests: a client that reuses a
    # connection the server is closing at that instant sees a reset (uvicorn's default is 5 s)
    uvicorn.run(app, host=args.host, port=args.port, access_log=args.access_log, log_level="warning",
                timeout_keep_alive=int(settings.keep_alive_s))
    return 0


def serve_processes(settings: Any, args: argparse.Namespace) -> int:
    """Run ``args.processes`` uvicorn workers on one port; each builds the app from the environment set here."""
    import uvicorn

    os.environ.update({
        "VTLAB_DATABASE_URL": settings.database_url, "VTLAB_EXPERIMENT": str(settings.experiment),
        "VTLAB_LEVELS_DIR": str(settings.levels_dir), "VTLAB_WORKERS": str(settings.workers),
        "VTLAB_ADMIN_TOKEN": settings.admin_token.get_secret_value(),
    })
    print(f"vtlab: serving on http://{args.host}:{args.port} with {args.processes} server processes of "
          f"{settings.workers} simulation workers each", file=sys.stderr, flush=True)
    uvicorn.run("server.main:app_from_environment", factory=True, workers=args.processes, host=args.host,
                port=args.port, access_log=args.access_log, log_level="warning",
                timeout_keep_alive=int(settings.keep_alive_s))
    return 0
