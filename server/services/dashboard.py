"""The dashboard's data: live sessions (filtered, paged) and, per level, every placement and the people's
solution curve, solve times, attempts per participant; the balance of pair members.

The browser draws the pictures; this module only selects and counts. Statistics count live sessions unless
test and pilot sessions are asked for; the session list shows every kind (it can be filtered by kind).
"""

from __future__ import annotations

import statistics
from collections import defaultdict
from dataclasses import dataclass
from datetime import datetime
from typing import Any, TypeVar

from sqlalchemy import Select, func, or_, select
from sqlalchemy.orm import Session, selectinload

from server.dashboard_schemas import (
    CurvePoint,
    LevelPicture,
    LevelSummary,
    LiveSession,
    LiveSessionsPage,
    PairBalance,
    PairMember,
    ParticipantOnLevel,
    PlacementPoint,
    StudySummary,
)
from server.errors import ApiError
from server.experiment import Experiment
from server.models import AttemptRow, EventRow, SessionRow, TrialRow
from server.services.sessions import COUNTED_STATUSES
from server.services.views import current_trial, iso, remaining_ms


def _filtered(experiment_id: str, status: str | None, kind: str | None, phase: str | None,
              q: str | None) -> Select[SessionRow]:
    query = select(SessionRow).where(SessionRow.experiment_id == experiment_id)
    if status:
        query = query.where(SessionRow.status == status)
    if kind:
        query = query.where(SessionRow.kind == kind)
    if phase:
        query = query.where(SessionRow.phase == phase)
    if q:
        # a literal substring of the session id or the recruiter's id (LIKE wildcards in q match themselves)
        pattern = "%" + q.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_") + "%"
        query = query.where(or_(SessionRow.public_id.like(pattern, escape="\\"),
                                SessionRow.recruiter_id.like(pattern, escape="\\")))
    return query


def live_sessions(db: Session, experiment: Experiment, now: datetime, *, status: str | None = None,
                  kind: str | None = None, phase: str | None = None, q: str | None = None, limit: int = 25,
                  offset: int = 0) -> LiveSessionsPage:
    """One page of sessions, newest first, each with its current level, time left and last activity."""
    base = _filtered(experiment.id, status, kind, phase, q)
    total = db.scalar(select(func.count()).select_from(base.subquery())) or 0
    rows = list(db.scalars(base.order_by(SessionRow.id.desc()).limit(limit).offset(offset)
                           .options(selectinload(SessionRow.trials).selectinload(TrialRow.attempts))))
    ids = [s.id for s in rows]
    last_event = dict(db.execute(select(EventRow.session_id, func.max(EventRow.server_time))
                                 .where(EventRow.session_id.in_(ids)).group_by(EventRow.session_id)).all())
    out = []
    for s in rows:
        trial = current_trial(s)
        times = [s.created_at, s.consent_at, s.completed_at, last_event.get(s.id)]
        for t in s.trials:
            times += [t.started_at, t.solved_at, t.left_at] + [a.server_time for a in t.attempts]
        last = max(t for t in times if t is not None)
        level = experiment.levels.get(trial.level_id) if trial is not None else None
        out.append(LiveSession(
            session_id=s.public_id, kind=s.kind, status=s.status, phase=s.phase,  # type: ignore[arg-type]
            recruiter=s.recruiter, recruiter_id=s.recruiter_id, created_at=s.created_at.isoformat(),
            completed_at=iso(s.completed_at), current_index=s.current_index, n_trials=s.n_trials,
            attempts=sum(len(t.attempts) for t in s.trials),
            solved=sum(1 for t in s.trials if t.solved_at is not None),
            current_level_id=None if trial is None else trial.level_id,
            current_level_title=None if level is None else (level.instruction or level.id),
            current_trial_order=None if trial is None else trial.trial_order,
            practice=None if trial is None else trial.practice,
            current_attempts=None if trial is None else len(trial.attempts),
            remaining_ms=None if trial is None or trial.deadline_at is None else remaining_ms(trial, now),
            last_activity_at=last.isoformat(),
            idle_ms=max(0, int((now - last).total_seconds() * 1000)),
        ))
    return LiveSessionsPage(total=total, offset=offset, limit=limit, sessions=out)


@dataclass(frozen=True)
class _Trial:
    """What the statistics need of one started trial (read as columns: a study has many thousand attempts)."""

    session_id: int
    public_id: str
    level_id: str
    practice: bool
    trial_order: int | None
    attempts: int
    attempts_to_solve: int | None  # the solving attempt's number + 1; None when not solved
    solve_time_ms: float | None


Q = TypeVar("Q", bound=Select[*tuple[Any, ...]])


def _counted(query: Q, experiment_id: str, include_test: bool, level_id: str | None) -> Q:
    """Only started trials of the experiment's counted sessions (live ones unless tests are included)."""
    query = query.where(SessionRow.experiment_id == experiment_id, TrialRow.started_at.is_not(None))
    if level_id is not None:
        query = query.where(TrialRow.level_id == level_id)
    return query if include_test else query.where(SessionRow.kind == "live")


def _trials(db: Session, experiment_id: str, include_test: bool, level_id: str | None = None) -> list[_Trial]:
    """The started trials of the experiment's counted sessions (live ones unless tests are included)."""
    first_solve: dict[int, int] = dict(db.execute(_counted(
        select(AttemptRow.trial_id, func.min(AttemptRow.attempt_num))
        .join(TrialRow, AttemptRow.trial_id == TrialRow.id).join(SessionRow, TrialRow.session_id == SessionRow.id)
        .where(AttemptRow.outcome == "solved").group_by(AttemptRow.trial_id),
        experiment_id, include_test, level_id)).all())
    rows = db.execute(_counted(
        select(TrialRow.id, TrialRow.session_id, SessionRow.public_id, TrialRow.level_id, TrialRow.practice,
               TrialRow.trial_order, TrialRow.n_attempts, TrialRow.started_at, TrialRow.solved_at)
        .join(SessionRow, TrialRow.session_id == SessionRow.id).order_by(TrialRow.id),
        experiment_id, include_test, level_id)).all()
    out = []
    for tid, sid, public_id, lid, practice, order, n, started, solved in rows:
        solve_ms = (solved - started).total_seconds() * 1000 if solved is not None and started is not None else None
        first = first_solve.get(tid)
        out.append(_Trial(sid, public_id, lid, practice, order, n, None if first is None else first + 1, solve_ms))
    return out


def solution_curve(needed: list[int | None], max_k: int | None = None) -> list[CurvePoint]:
    """People's cumulative solution curve from each trial's attempts to solve (None: not solved): the share
    solved within k attempts, k = 1..max_k (default: the most attempts anyone needed, at least 1)."""
    solved = [n for n in needed if n is not None]
    top = max_k if max_k is not None else max(solved, default=1)
    within = [sum(1 for s in solved if s <= k) for k in range(1, top + 1)]
    n = len(needed)
    return [CurvePoint(k=k, solved=m, share=m / n if n else 0.0) for k, m in enumerate(within, start=1)]


def _participant(t: _Trial) -> ParticipantOnLevel:
    return ParticipantOnLevel(session_id=t.public_id, trial_order=t.trial_order, attempts=t.attempts,
                              solved=t.attempts_to_solve is not None, attempts_to_solve=t.attempts_to_solve,
                              solve_time_ms=t.solve_time_ms)


def level_picture(db: Session, experiment: Experiment, level_id: str, include_test: bool) -> LevelPicture:
    """Every placement on one level, with its outcome; each participant's attempts and solve time."""
    level = experiment.levels.get(level_id)
    if level is None:
        raise ApiError(404, "unknown_level", f"no level {level_id!r} in experiment {experiment.id!r}; known: "
                       f"{', '.join(sorted(experiment.levels))}", {"level_id": level_id})
    trials = _trials(db, experiment.id, include_test, level_id)
    rows = db.execute(_counted(
        select(SessionRow.public_id, AttemptRow.attempt_num, AttemptRow.tool, AttemptRow.x, AttemptRow.y,
               AttemptRow.outcome)
        .join(TrialRow, AttemptRow.trial_id == TrialRow.id).join(SessionRow, TrialRow.session_id == SessionRow.id)
        .order_by(AttemptRow.id),
        experiment.id, include_test, level_id)).all()
    placements = [PlacementPoint(session_id=sid, attempt_num=num, tool=tool, x=x, y=y, solved=outcome == "solved",
                                 first=num == 0) for sid, num, tool, x, y, outcome in rows]
    return LevelPicture(level_id=level_id, level=level.public_dict(), tools=sorted(level.tools),
                        placements=placements, participants=[_participant(t) for t in trials],
                        curve=solution_curve([t.attempts_to_solve for t in trials]))


def _pairs(db: Session, experiment: Experiment) -> list[PairBalance]:
    """Per pair: how many live started-or-completed sessions play each member (what assignment balances)."""
    rows = db.execute(
        select(TrialRow.pair, TrialRow.level_id, SessionRow.status, func.count())
        .join(SessionRow, TrialRow.session_id == SessionRow.id)
        .where(SessionRow.experiment_id == experiment.id, SessionRow.kind == "live", TrialRow.pair.is_not(None))
        .group_by(TrialRow.pair, TrialRow.level_id, SessionRow.status)
    ).all()
    counts: dict[tuple[str, str], dict[str, int]] = defaultdict(lambda: defaultdict(int))
    for pair, level_id, status, n in rows:
        counts[(str(pair), level_id)][status] += int(n)
    out = []
    for name, members in experiment.definition.pairs.items():
        out.append(PairBalance(pair=name, members=[
            PairMember(level_id=m, sessions=sum(counts[(name, m)][s] for s in COUNTED_STATUSES),
                       completed=counts[(name, m)]["completed"])
            for m in members
        ]))
    return out


def study_summary(db: Session, experiment: Experiment, include_test: bool) -> StudySummary:
    """The study at a glance: per level and overall solution curves, solve times, attempts; pair balance."""
    by_level: dict[str, list[_Trial]] = defaultdict(list)
    for t in _trials(db, experiment.id, include_test):
        by_level[t.level_id].append(t)
    counted = [t for trials in by_level.values() for t in trials if not t.practice]
    top = max((t.attempts_to_solve for t in counted if t.attempts_to_solve is not None), default=1)
    levels = []
    for level_id in experiment.definition.level_ids():
        trials = by_level.get(level_id, [])
        times = [t.solve_time_ms for t in trials if t.solve_time_ms is not None]
        levels.append(LevelSummary(
            level_id=level_id, practice=level_id == experiment.definition.practice, participants=len(trials),
            solved=sum(1 for t in trials if t.attempts_to_solve is not None), attempts=sum(t.attempts for t in trials),
            median_solve_time_ms=statistics.median(times) if times else None,
            curve=solution_curve([t.attempts_to_solve for t in trials], top),
        ))
    per_session: dict[int, int] = defaultdict(int)
    for t in counted:
        per_session[t.session_id] += t.attempts
    return StudySummary(
        levels=levels,
        curve=solution_curve([t.attempts_to_solve for t in counted], top),
        solve_times_ms=[t.solve_time_ms for t in counted if t.solve_time_ms is not None],
        attempts_per_participant=[per_session[k] for k in sorted(per_session)],
        pairs=_pairs(db, experiment),
    )
