"""Participant sessions: creation with balanced assignment, lookup by token, and the phase transitions
consent -> instructions -> practice -> trials -> done."""

from __future__ import annotations

import hashlib
import secrets
from datetime import datetime, timedelta
from typing import Any

import numpy as np
from sqlalchemy import func, select, text
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, selectinload

from server.assignment import choose_members, plan_trials
from server.db import lock_key
from server.errors import ApiError
from server.experiment import Experiment
from server.models import EventRow, SessionRow, TrialRow
from server.services.views import current_trial, remaining_ms

MTURK_PREVIEW = "ASSIGNMENT_ID_NOT_AVAILABLE"
COUNTED_STATUSES = ("active", "completed")  # balancing counts started and completed sessions


def hash_token(token: str) -> str:
    # only the hash is stored: a leaked database does not hand out live sessions
    return hashlib.sha256(token.encode("utf-8", "replace")).hexdigest()


def recruiter_of(params: dict[str, str]) -> tuple[str | None, str | None]:
    """Which recruiter sent the participant, and their id there (verbatim)."""
    if params.get("PROLIFIC_PID"):
        return "prolific", params["PROLIFIC_PID"]
    if params.get("workerId"):
        return "mturk", params["workerId"]
    return None, None


def member_counts(db: Session, experiment: Experiment) -> dict[str, int]:
    """How many live, started-or-completed sessions use each level that belongs to a pair."""
    rows = db.execute(
        select(TrialRow.level_id, func.count())
        .join(SessionRow, TrialRow.session_id == SessionRow.id)
        .where(
            SessionRow.experiment_id == experiment.id,
            SessionRow.kind == "live",
            SessionRow.status.in_(COUNTED_STATUSES),
            TrialRow.pair.is_not(None),
        )
        .group_by(TrialRow.level_id)
    ).all()
    return {lid: int(n) for lid, n in rows}


def _already_participated(recruiter: str, recruiter_id: str) -> ApiError:
    return ApiError(
        409,
        "already_participated",
        f"the {recruiter} id {recruiter_id!r} has already taken part in this study; "
        "each person may take part once. If you think this is a mistake, contact the researchers.",
        {"recruiter": recruiter, "recruiter_id": recruiter_id},
    )


def create_session(
    db: Session, *, experiment: Experiment, params: dict[str, str], client: dict[str, Any], kind: str, now: datetime
) -> tuple[str, SessionRow]:
    """Start a session; return (token, row). Refuses MTurk previews and a second run per recruiter id.

    The pair members are chosen from the counts of the sessions committed so far, so the choice and the commit
    of this session's trials are serialised across every server process (PostgreSQL: an advisory lock per
    experiment, taken only after the session row is written; SQLite: ``BEGIN IMMEDIATE``).
    """
    if params.get("assignmentId") == MTURK_PREVIEW:
        raise ApiError(409, "mturk_preview", "this is an MTurk preview: accept the HIT to start the task")
    recruiter, recruiter_id = recruiter_of(params)
    if recruiter is not None and recruiter_id is not None:
        existing = db.scalar(
            select(SessionRow.id).where(
                SessionRow.experiment_id == experiment.id,
                SessionRow.recruiter == recruiter,
                SessionRow.recruiter_id == recruiter_id,
            )
        )
        if existing is not None:
            raise _already_participated(recruiter, recruiter_id)
    seed = secrets.randbits(63)
    token = secrets.token_urlsafe(32)  # 256 bits
    row = SessionRow(
        public_id=secrets.token_hex(8),
        token_hash=hash_token(token),
        experiment_id=experiment.id,
        experiment_version=experiment.definition.version,
        experiment_hash=experiment.content_hash,
        kind=kind,
        status="active",
        phase="consent",
        recruiter=recruiter,
        recruiter_id=recruiter_id,
        params=dict(params),
        client=client,
        seed=seed,
        current_index=0,
        n_trials=experiment.definition.n_trials,
        created_at=now,
    )
    db.add(row)
    try:
        db.flush()
    except IntegrityError:
        # the same recruiter id started a session at the same moment (through another request or process)
        if recruiter is None or recruiter_id is None:
            raise
        raise _already_participated(recruiter, recruiter_id) from None
    if client:
        db.add(EventRow(session_id=row.id, type="paradata", server_time=now, data=client))
    if db.get_bind().dialect.name == "postgresql":
        db.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": lock_key(f"vtlab.balance:{experiment.id}")})
    rng = np.random.default_rng(seed)
    members = choose_members(experiment.definition, member_counts(db, experiment), rng)
    limit_ms = int(round(experiment.definition.time_limit_s * 1000))
    row.trials = [
        TrialRow(
            index=p.index,
            level_id=p.level_id,
            level_hash=experiment.levels[p.level_id].content_hash,
            practice=p.practice,
            trial_order=p.trial_order,
            pair=p.pair,
            time_limit_ms=limit_ms,
            n_attempts=0,
        )
        for p in plan_trials(experiment.definition, members, rng)
    ]
    db.flush()
    return token, row


def get_session(db: Session, token: str, *, lock: bool = False, eager: bool = True,
                experiment_id: str | None = None) -> SessionRow:
    """The session of this token (``eager``: with its trials and their attempts); 404 when there is none.

    ``lock`` takes the session's row lock on PostgreSQL, serialising concurrent requests of one participant.
    It is ``FOR NO KEY UPDATE``, which lets a placement insert its attempt (whose foreign key takes a key-share
    lock on the session) meanwhile: the two meet on the trial row instead, always in the same order.
    """
    q = select(SessionRow).where(SessionRow.token_hash == hash_token(token))
    if lock:
        q = q.with_for_update(key_share=True)
    if eager:
        q = q.options(selectinload(SessionRow.trials).selectinload(TrialRow.attempts))
    row = db.scalar(q)
    if row is None:
        raise ApiError(404, "unknown_session", "no session with this token: start again from the study link")
    if experiment_id is not None and row.experiment_id != experiment_id:
        raise ApiError(409, "other_experiment", f"this session belongs to experiment {row.experiment_id!r}, "
                       "which this server is not running", {"experiment_id": row.experiment_id})
    return row


def log_event(db: Session, session: SessionRow, type_: str, now: datetime, data: dict[str, Any],
              client_time_ms: float | None = None, level_time_ms: float | None = None) -> None:
    trial = current_trial(session)
    db.add(EventRow(session_id=session.id, trial_index=None if trial is None else trial.index, type=type_,
                    client_time_ms=client_time_ms, level_time_ms=level_time_ms, server_time=now, data=data))


def resume(db: Session, session: SessionRow, client: dict[str, Any] | None, now: datetime) -> None:
    """A page load with a stored token (reload, new tab): log it; the state itself is all on the server."""
    trial = current_trial(session)
    data: dict[str, Any] = {"phase": session.phase}
    if trial is not None:
        data.update(trial_index=trial.index, level_id=trial.level_id, remaining_ms=remaining_ms(trial, now))
    log_event(db, session, "reload", now, data)
    if client:
        log_event(db, session, "paradata", now, client)


def _require_phase(session: SessionRow, *phases: str) -> None:
    if session.phase not in phases:
        raise ApiError(409, "wrong_phase", f"the session is in phase {session.phase!r}; this needs {' or '.join(phases)}",
                       {"phase": session.phase})


def _start(trial: TrialRow, now: datetime) -> None:
    trial.started_at = now
    trial.deadline_at = now + timedelta(milliseconds=trial.time_limit_ms)


def consent(db: Session, session: SessionRow, agree: bool, experiment: Experiment, now: datetime) -> None:
    _require_phase(session, "consent")
    session.consent_at = now
    if agree:
        session.phase = "instructions"
        return
    session.phase = "declined"
    session.status = "declined"
    session.completed_at = now
    session.completion_code = experiment.definition.completion_codes.declined


def instructions_done(db: Session, session: SessionRow, now: datetime) -> None:
    _require_phase(session, "instructions")
    first = session.trials[0]
    session.current_index = first.index
    session.phase = "practice" if first.practice else "trials"
    _start(first, now)


def advance(db: Session, session: SessionRow, trial_index: int, experiment: Experiment, now: datetime) -> None:
    """Leave the current level for the next (or finish). Refused while unsolved with time left."""
    if session.phase == "done" or (session.phase in ("practice", "trials") and trial_index < session.current_index):
        return  # a repeated click for a level already left: harmless
    _require_phase(session, "practice", "trials")
    trial = current_trial(session)
    assert trial is not None
    if trial_index != trial.index:
        raise ApiError(409, "wrong_trial", f"trial {trial_index} is not the current trial ({trial.index}, {trial.level_id})",
                       {"current_index": trial.index, "current_level": trial.level_id})
    left = remaining_ms(trial, now)
    if trial.solved_at is None and left > 0:
        raise ApiError(409, "too_early", f"the level is not solved and {left / 1000:.1f} s of its time are left",
                       {"remaining_ms": left})
    trial.left_at = now
    following = [t for t in session.trials if t.index == trial.index + 1]
    if not following:
        session.phase = "done"
        session.status = "completed"
        session.completed_at = now
        session.completion_code = experiment.definition.completion_codes.completed
        return
    nxt = following[0]
    session.current_index = nxt.index
    session.phase = "practice" if nxt.practice else "trials"
    _start(nxt, now)
