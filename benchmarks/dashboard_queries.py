"""How long the dashboard's answers take on a large study (the dashboard asks every 3 s while it is open).

    python benchmarks/dashboard_queries.py                          # SQLite, 300 sessions
    python benchmarks/dashboard_queries.py --sessions 1000 --database postgresql+psycopg://postgres@127.0.0.1:5432/test

Fills a fresh database directly (no simulation) with sessions of the sample experiment: every session has
started all its levels with `--attempts` attempts each (the last one solving for two sessions in three), and
one event per attempt. Then times the three dashboard services (live sessions page, one level's picture, the
study summary), median of five calls each. PostgreSQL runs in a schema of its own, dropped afterwards.
"""

from __future__ import annotations

import argparse
import secrets
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from server.db import upgrade  # noqa: E402
from server.experiment import Experiment, load_experiment  # noqa: E402
from server.models import AttemptRow, EventRow, SessionRow, TrialRow  # noqa: E402
from server.samples import write_sample_experiment  # noqa: E402
from server.services import dashboard  # noqa: E402


def fill(db: Session, exp: Experiment, n_sessions: int, attempts: int) -> int:
    t0 = datetime(2026, 1, 1, tzinfo=UTC)
    level_ids = exp.definition.level_ids()
    n_rows = 0
    for i in range(n_sessions):
        start = t0 + timedelta(minutes=i)
        s = SessionRow(public_id=secrets.token_hex(8), token_hash=secrets.token_hex(32), experiment_id=exp.id,
                       experiment_version="1", experiment_hash="h", kind="live", status="active", phase="trials",
                       recruiter="prolific", recruiter_id=f"bench-{i}", params={}, client={}, seed=i,
                       current_index=len(level_ids) - 1, n_trials=len(level_ids) - 1, created_at=start)
        db.add(s)
        db.flush()
        for index, level_id in enumerate(level_ids):
            begun = start + timedelta(minutes=2 * index)
            solves = i % 3 != 0
            trial = TrialRow(session_id=s.id, index=index, level_id=level_id, level_hash="h", practice=index == 0,
                             trial_order=None if index == 0 else index, pair=None, time_limit_ms=120_000,
                             started_at=begun, deadline_at=begun + timedelta(minutes=2), n_attempts=attempts,
                             solved_at=begun + timedelta(seconds=10 * attempts) if solves else None)
            db.add(trial)
            db.flush()
            for k in range(attempts):
                at = begun + timedelta(seconds=10 * (k + 1))
                db.add(AttemptRow(session_id=s.id, trial_id=trial.id, attempt_num=k, client_attempt_id=f"{i}-{index}-{k}",
                                  tool="obj1", x=100.0 + k, y=300.0, client_time_ms=1000.0 * k, server_time=at,
                                  elapsed_ms=10_000 * (k + 1), remaining_ms=0,
                                  outcome="solved" if solves and k == attempts - 1 else "not_solved",
                                  success_time=None, reward=None, level_hash="h", engine_version="e", settings={}))
                db.add(EventRow(session_id=s.id, trial_index=index, type="tool_select", server_time=at, data={}))
                n_rows += 1
    return n_rows


def timed(fn: Callable[[], Any]) -> float:
    times = []
    for _ in range(5):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1000 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, default=300)
    ap.add_argument("--attempts", type=int, default=4, help="attempts per session and level")
    ap.add_argument("--database", default="sqlite", help="'sqlite' (a temporary file) or a PostgreSQL URL")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        exp = load_experiment(write_sample_experiment(folder), folder)
        schema = None
        if args.database == "sqlite":
            url = f"sqlite:///{folder / 'bench.db'}"
        else:
            schema = f"bench_{secrets.token_hex(4)}"
            admin = create_engine(args.database, isolation_level="AUTOCOMMIT")
            with admin.connect() as conn:
                conn.execute(text(f'CREATE SCHEMA "{schema}"'))
            url = make_url(args.database).update_query_dict({"options": f"-csearch_path={schema}"}).render_as_string(
                hide_password=False)
        try:
            upgrade(url)
            engine = create_engine(url)
            with Session(engine) as db:
                n = fill(db, exp, args.sessions, args.attempts)
                db.commit()
            now = datetime(2026, 3, 1, tzinfo=UTC)
            with Session(engine) as db:
                rows = {
                    "live sessions, a page of 25": timed(lambda: dashboard.live_sessions(db, exp, now)),
                    "one level's picture": timed(lambda: dashboard.level_picture(db, exp, "U1", False)),
                    "study summary": timed(lambda: dashboard.study_summary(db, exp, False)),
                }
            engine.dispose()
        finally:
            if schema is not None:
                with admin.connect() as conn:
                    conn.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
                admin.dispose()
    print(f"{args.database.split(':')[0]}: {args.sessions} sessions, {n} attempts")
    for name, ms in rows.items():
        print(f"  {name:30s} {ms:8.1f} ms")


if __name__ == "__main__":
    main()
