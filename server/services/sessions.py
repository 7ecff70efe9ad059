"""Participant sessions: creation with balanced assignment (or resumption by recruiter id), lookup by token,
abandonment of idle sessions, and the phase transitions consent -> instructions -> practice -> trials -> done."""

from __future__ import annotations

import hashlib
import secrets
from datetime import datetime, timedelta
from typing import Any, NoReturn

import numpy as np
from sqlalchemy import func, select, text, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, selectinload

from server.assignment import choose_members, plan_trials
from server.context import AppContext
from server.db import lock_key, transaction
from server.errors import ApiError
from server.experiment import Experiment
from server.models import EventRow, SessionRow, TrialRow
from server.services.views import current_trial, remaining_ms

MTURK_PREVIEW = "ASSIGNMENT_ID_NOT_AVAILABLE"
COUNTED_STATUSES = ("active", "completed")  # balancing counts started and completed sessions, not abandoned ones
# the recruiter's id of one submission: a participant resumes only the submission they started
SUBMISSION_PARAM = {"prolific": "SESSION_ID", "mturk": "assignmentId"}
# last_seen_at is written at most this often (abandonment is a matter of minutes; most requests write nothing)
TOUCH_EVERY = timedelta(seconds=60)


def hash_token(token: str) -> str:
    # only the hash is stored: a leaked database does not hand out live sessions
    return hashlib.sha256(token.encode("utf-8", "replace")).hexdigest()


def normalise_recruiter_id(recruiter: str, raw: str) -> str:
    """The recruiter's id as the recruiter compares it: trimmed; Prolific ids (hexadecimal) in lower case,
    MTurk worker ids (upper-case letters and digits) in upper case."""
    trimmed = raw.strip()
    return trimmed.upper() if recruiter == "mturk" else trimmed.casefold()


def recruiter_of(params: dict[str, str]) -> tuple[str | None, str | None]:
    """Which recruiter sent the participant, and their id there (normalised; ``params`` keeps it verbatim)."""
    for recruiter, name in (("prolific", "PROLIFIC_PID"), ("mturk", "workerId")):
        rid = normalise_recruiter_id(recruiter, params.get(name, ""))
        if rid:
            return recruiter, rid
    return None, None


def lock_balancing(db: Session, experiment_id: str) -> None:
    """Take the experiment's balancing lock until the transaction ends (PostgreSQL; SQLite's ``BEGIN IMMEDIATE``
    already serialises every write). Session starts and the marking of abandoned sessions of one experiment
    take it, so the member counts a start balances on are never changed under it; other experiments' starts
    do not wait."""
    if db.get_bind().dialect.name == "postgresql":
        db.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": lock_key(f"vtlab.balance:{experiment_id}")})


def mark_abandoned(db: Session, experiment_id: str, now: datetime, idle: timedelta) -> int:
    """Mark the experiment's active sessions idle for ``idle`` or longer as abandoned; returns how many.

    Run before balancing, before the experimenter's lists and exports; idempotent, so any number of server
    processes may run it."""
    result = db.execute(
        update(SessionRow)
        .where(SessionRow.experiment_id == experiment_id, SessionRow.status == "active",
               SessionRow.last_seen_at <= now - idle)
        .values(status="abandoned")
        .execution_options(synchronize_session=False)
    )
    return int(getattr(result, "rowcount", 0) or 0)


def _abandoned(session: SessionRow, now: datetime, idle: timedelta) -> bool:
    return is_abandoned(session.status, session.last_seen, now, idle)


def is_abandoned(status: str, last_seen: datetime, now: datetime, idle: timedelta) -> bool:
    """Whether a session of this status and last activity is abandoned at ``now`` (marked so or not yet)."""
    return status == "abandoned" or (status == "active" and last_seen <= now - idle)


def refuse_abandoned(idle: timedelta) -> NoReturn:
    minutes = idle.total_seconds() / 60
    raise ApiError(409, "session_abandoned",
                   f"this session was closed after {minutes:g} minutes without activity, so it cannot continue; "
                   "contact the researchers", {"status": "abandoned"})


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
    db: Session, *, experiment: Experiment, params: dict[str, str], client: dict[str, Any], kind: str, now: datetime,
    idle: timedelta,
) -> tuple[str, SessionRow, bool]:
    """Start a session, or resume this recruiter id's unfinished one; return (token, row, resumed).

    Refuses MTurk previews and a second run per recruiter id. The same recruiter id (trimmed, case-folded) with
    the same submission (Prolific SESSION_ID, MTurk assignmentId) resumes an active session from any device:
    it gets a new token, and the old one stops working.

    The pair members are chosen from the counts of the sessions committed so far, so marking idle sessions
    abandoned, the choice and the commit of this session's trials are serialised across every server process
    (PostgreSQL: the experiment's balancing lock, taken only after the session row is written; SQLite:
    ``BEGIN IMMEDIATE``).
    """
    if params.get("assignmentId") == MTURK_PREVIEW:
        raise ApiError(409, "mturk_preview", "this is an MTurk preview: accept the HIT to start the task")
    recruiter, recruiter_id = recruiter_of(params)
    if recruiter is not None and recruiter_id is not None:
        existing = db.scalar(
            select(SessionRow).where(
                SessionRow.experiment_id == experiment.id,
                SessionRow.recruiter == recruiter,
                SessionRow.recruiter_id == recruiter_id,
            )
        )
        if existing is not None:
            return _resume_by_recruiter_id(db, existing, recruiter, params, client, now, idle)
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
        last_seen_at=now,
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
    lock_balancing(db, experiment.id)
    mark_abandoned(db, experiment.id, now, idle)  # under the lock: the counts below see the current statuses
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
    return token, row, False


def _resume_by_recruiter_id(db: Session, existing: SessionRow, recruiter: str, params: dict[str, str],
                            client: dict[str, Any], now: datetime, idle: timedelta) -> tuple[str, SessionRow, bool]:
    submission = SUBMISSION_PARAM[recruiter]
    same_submission = (existing.params or {}).get(submission, "").strip() == params.get(submission, "").strip()
    if _abandoned(existing, now, idle):  # idle sessions are marked abandoned only under the balancing lock
        refuse_abandoned(idle)
    if existing.status != "active" or not same_submission:
        raise _already_participated(recruiter, existing.recruiter_id or "")
    token = secrets.token_urlsafe(32)
    existing.token_hash = hash_token(token)  # the old device's token stops working
    existing.last_seen_at = now
    resume(db, existing, client or None, now, via="recruiter_id")
    return token, existing, True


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
    if row is None or (experiment_id is not None and row.experiment_id != experiment_id):
        refuse_session(None if row is None else row.experiment_id, experiment_id)
    return row


def refuse_session(found: str | None, experiment_id: str | None) -> NoReturn:
    """The refusal of a token whose session is not there (``found`` None: 404) or belongs to another experiment
    than this server's (``found``: that experiment's id, 409)."""
    if found is None:
        raise ApiError(404, "unknown_session", "no session with this token: start again from the study link")
    raise ApiError(409, "other_experiment", f"this session belongs to experiment {found!r}, "
                   "which this server is not running", {"experiment_id": found})


def log_event(db: Session, session: SessionRow, type_: str, now: datetime, data: dict[str, Any],
              client_time_ms: float | None = None, level_time_ms: float | None = None) -> None:
    trial = current_trial(session)
    db.add(EventRow(session_id=session.id, trial_index=None if trial is None else trial.index, type=type_,
                    client_time_ms=client_time_ms, level_time_ms=level_time_ms, server_time=now, data=data))


def participant_session(db: Session, token: str, *, experiment_id: str, now: datetime, idle: timedelta,
                        lock: bool = False, eager: bool = False, touch: bool = False) -> SessionRow:
    """The session of this token for a participant's request: 409 ``session_abandoned`` once it has been idle
    too long; ``touch`` (a request that records something) makes ``now`` its last activity (to the minute).

    Not ``eager`` by default: a participant's request needs the session's trials (loaded when first used) and
    the attempts of its current trial only, not every attempt of every level so far, which made each request of a
    participant late in the session load hundreds of rows."""
    s = get_session(db, token, lock=lock, eager=eager, experiment_id=experiment_id)
    return still_active(s, now=now, idle=idle, touch=touch)


def still_active(s: SessionRow, *, now: datetime, idle: timedelta, touch: bool = False) -> SessionRow:
    """``s`` (already read, in the caller's transaction) if it may go on; what ``participant_session`` checks."""
    if _abandoned(s, now, idle):  # marked so by the next sweep (mark_abandoned) if not yet
        refuse_abandoned(idle)
    if touch and due_for_touch(s.last_seen, now):
        s.last_seen_at = now
    return s


def due_for_touch(last_seen: datetime, now: datetime) -> bool:
    """Whether a request that records something at ``now`` must write the session's last activity."""
    return now - last_seen >= TOUCH_EVERY


def resume(db: Session, session: SessionRow, client: dict[str, Any] | None, now: datetime,
           via: str = "token") -> None:
    """A page load with a stored token (reload, new tab), or a return by recruiter id (``via``): log it; the
    state itself is all on the server."""
    trial = current_trial(session)
    data: dict[str, Any] = {"phase": session.phase}
    if via != "token":
        data["via"] = via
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


def sweep(ctx: AppContext) -> None:
    """Mark idle sessions abandoned and drop stale rate-limit rows (before the experimenter's lists, statistics
    and exports, which then read the current statuses). A read finds whether there is anything to mark, so the
    dashboard's polling does not take the write lock for nothing."""
    now = ctx.clock.now()
    idle_since = now - ctx.idle_limit
    with transaction(ctx.read) as db:
        idle = db.scalar(select(SessionRow.id).where(
            SessionRow.experiment_id == ctx.experiment.id, SessionRow.status == "active",
            SessionRow.last_seen_at <= idle_since).limit(1))
    if idle is None:
        return
    with transaction(ctx.write) as db:
        lock_balancing(db, ctx.experiment.id)  # one marker at a time, and never under a session start's counts
        mark_abandoned(db, ctx.experiment.id, now, ctx.idle_limit)
        ctx.limiter.purge(db, now.timestamp())
