"""Experimenter views: sessions with progress, one session's history, live per-level statistics."""

from __future__ import annotations

import re
import statistics
from collections import defaultdict

from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload

from server.errors import ApiError
from server.models import AttemptRow, SessionRow, TrialRow
from server.schemas import AdminTrial, LevelStats, SessionDetail, SessionSummary
from server.services.views import attempt_out, iso


def _summary_fields(s: SessionRow, attempts: int, solved: int) -> dict[str, object]:
    return dict(
        session_id=s.public_id, kind=s.kind, status=s.status, phase=s.phase, recruiter=s.recruiter,
        recruiter_id=s.recruiter_id, created_at=s.created_at.isoformat(), completed_at=iso(s.completed_at),
        current_index=s.current_index, n_trials=s.n_trials, attempts=attempts, solved=solved,
    )


def list_sessions(db: Session, experiment_id: str) -> list[SessionSummary]:
    attempts = dict(db.execute(select(AttemptRow.session_id, func.count()).group_by(AttemptRow.session_id)).all())
    solved = dict(db.execute(
        select(TrialRow.session_id, func.count()).where(TrialRow.solved_at.is_not(None)).group_by(TrialRow.session_id)
    ).all())
    rows = db.scalars(select(SessionRow).where(SessionRow.experiment_id == experiment_id).order_by(SessionRow.id))
    return [SessionSummary(**_summary_fields(s, attempts.get(s.id, 0), solved.get(s.id, 0))) for s in rows]  # type: ignore[arg-type]


PUBLIC_ID = re.compile(r"[0-9a-f]{16}")  # secrets.token_hex(8), as create_session makes them


def _by_public_id(db: Session, session_id: str) -> SessionRow:
    # anything else is no session's id; it never reaches the database (PostgreSQL refuses NUL in text)
    row = None if PUBLIC_ID.fullmatch(session_id) is None else db.scalar(
        select(SessionRow).where(SessionRow.public_id == session_id)
        .options(selectinload(SessionRow.trials).selectinload(TrialRow.attempts))
    )
    if row is None:
        raise ApiError(404, "unknown_session", f"no session with id {session_id!r}")
    return row


def session_detail(db: Session, session_id: str) -> SessionDetail:
    s = _by_public_id(db, session_id)
    trials = [
        AdminTrial(index=t.index, level_id=t.level_id, practice=t.practice, trial_order=t.trial_order, pair=t.pair,
                   started_at=iso(t.started_at), solved_at=iso(t.solved_at), left_at=iso(t.left_at),
                   attempts=[attempt_out(a) for a in t.attempts])
        for t in s.trials
    ]
    n_att = sum(len(t.attempts) for t in s.trials)
    n_solved = sum(1 for t in s.trials if t.solved_at is not None)
    return SessionDetail(**_summary_fields(s, n_att, n_solved), params=s.params, client=s.client,  # type: ignore[arg-type]
                         seed=s.seed, trials=trials)


def set_kind(db: Session, session_id: str, kind: str) -> SessionSummary:
    s = _by_public_id(db, session_id)
    s.kind = kind
    n_att = sum(len(t.attempts) for t in s.trials)
    return SessionSummary(**_summary_fields(s, n_att, sum(1 for t in s.trials if t.solved_at)))  # type: ignore[arg-type]


def level_stats(db: Session, experiment_id: str, include_test: bool = False) -> list[LevelStats]:
    """Per level: participants who started it, attempts, solves, solve rate, median solve time and attempts."""
    q = (
        select(TrialRow)
        .join(SessionRow, TrialRow.session_id == SessionRow.id)
        .where(SessionRow.experiment_id == experiment_id, TrialRow.started_at.is_not(None))
        .order_by(TrialRow.level_id)
    )
    if not include_test:
        q = q.where(SessionRow.kind == "live")
    by_level: dict[str, list[TrialRow]] = defaultdict(list)
    for t in db.scalars(q):
        by_level[t.level_id].append(t)
    out = []
    for level_id, trials in sorted(by_level.items()):
        solved = [t for t in trials if t.solved_at is not None and t.started_at is not None]
        times = [(t.solved_at - t.started_at).total_seconds() * 1000 for t in solved]  # type: ignore[operator]
        out.append(LevelStats(
            level_id=level_id,
            participants=len(trials),
            attempts=sum(t.n_attempts for t in trials),
            solved=len(solved),
            solve_rate=len(solved) / len(trials) if trials else None,
            median_solve_time_ms=statistics.median(times) if times else None,
            median_attempts_to_solve=statistics.median(t.n_attempts for t in solved) if solved else None,
        ))
    return out


def replay_attempt(db: Session, session_id: str, trial_index: int, attempt_num: int) -> tuple[str, str, AttemptRow]:
    """The level id, level hash and row of one logged attempt (for re-simulating it)."""
    s = _by_public_id(db, session_id)
    trial = next((t for t in s.trials if t.index == trial_index), None)
    if trial is None:
        raise ApiError(404, "unknown_trial", f"session {session_id!r} has no trial {trial_index}")
    attempt = next((a for a in trial.attempts if a.attempt_num == attempt_num), None)
    if attempt is None:
        raise ApiError(404, "unknown_attempt", f"trial {trial_index} of session {session_id!r} has no attempt {attempt_num}")
    return trial.level_id, attempt.level_hash, attempt
