"""A placement: limit and check, simulate (in the worker pool, outside any transaction), commit, answer.

The two transactions are deliberate: the simulation takes tens of milliseconds and must not hold SQLite's
write lock (or a PostgreSQL row lock) meanwhile. The first takes the rate limits (in the database, shared by
every server process; a replay and a refused placement cost a token too, so nothing sidesteps them) and checks
the session, trial and deadline, judged at the moment the request arrived; the attempt number is assigned in
the second transaction under the session's row lock, and the (session, attempt_id) unique constraint makes a
retried request a replay instead of a second row. A replay is answered from the stored row, never simulated
again. A new placement is simulated with the experiment's engine.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from game.settings import WorldSettings
from server import limits
from server.context import AppContext
from server.db import transaction
from server.errors import ApiError
from server.models import AttemptRow, SessionRow, TrialRow
from server.schemas import PlacementIn, PlacementOut
from server.services.sessions import get_session, log_event, participant_session
from server.services.views import attempt_out, trial_out
from server.simulator import SimulationUnavailable


@dataclass(frozen=True)
class _Checked:
    session_id: int
    trial_id: int
    level_hash: str
    started_at: datetime
    deadline_at: datetime


def _find_attempt(db: Session, session_id: int, attempt_id: str) -> AttemptRow | None:
    return db.scalar(
        select(AttemptRow).where(AttemptRow.session_id == session_id, AttemptRow.client_attempt_id == attempt_id)
    )


def recorded_settings(attempt: AttemptRow) -> WorldSettings:
    """The engine settings this attempt was simulated with, from its row (to re-simulate it as it was run)."""
    try:
        return WorldSettings.from_dict(attempt.settings)
    except (TypeError, ValueError) as exc:
        raise ApiError(409, "settings_unknown",
                       f"attempt {attempt.attempt_num} was recorded with engine settings this version cannot run "
                       f"({exc}); re-simulate it offline with engine {attempt.engine_version!r}",
                       {"engine_version": attempt.engine_version}) from None


def _same(a: AttemptRow, body: PlacementIn) -> bool:
    return a.tool == body.tool and a.x == body.x and a.y == body.y


def _current(db: Session, session: SessionRow) -> TrialRow:
    trial = db.scalar(select(TrialRow).where(TrialRow.session_id == session.id,
                                             TrialRow.index == session.current_index))
    assert trial is not None
    return trial


def _check(db: Session, session: SessionRow, body: PlacementIn, received: datetime) -> TrialRow:
    if session.phase not in ("practice", "trials"):
        raise ApiError(409, "wrong_phase", f"placements are only accepted during the levels (phase is {session.phase!r})",
                       {"phase": session.phase})
    trial = _current(db, session)
    assert trial.deadline_at is not None
    if body.trial_index != trial.index or body.level_id != trial.level_id:
        raise ApiError(409, "wrong_trial",
                       f"trial {body.trial_index} ({body.level_id}) is not the current trial "
                       f"({trial.index}, {trial.level_id})",
                       {"current_index": trial.index, "current_level": trial.level_id})
    if trial.solved_at is not None:
        raise ApiError(409, "already_solved", "this level is already solved: move on to the next one")
    if received >= trial.deadline_at:
        raise ApiError(409, "time_up", "the time for this level is up: move on to the next one", {"remaining_ms": 0})
    return trial


def _admit(ctx: AppContext, db: Session, session: SessionRow, body: PlacementIn,
           received: datetime) -> PlacementOut | _Checked:
    """A replay's answer, or what the simulation needs; ApiError when the placement is refused."""
    prior = _find_attempt(db, session.id, body.attempt_id)
    if prior is not None:
        return _replay(ctx, db, session, prior, body)
    trial = _check(db, session, body, received)
    if not ctx.simulator.knows(trial.level_hash):
        # the level file was edited after this session started: its attempts would not be comparable
        raise ApiError(409, "level_changed", f"level {trial.level_id!r} has changed since this session started; "
                       "the researchers must restore it (its content hash is in the trials table)",
                       {"level_hash": trial.level_hash})
    assert trial.started_at is not None and trial.deadline_at is not None
    return _Checked(session.id, trial.id, trial.level_hash, trial.started_at, trial.deadline_at)


def place(ctx: AppContext, token: str, body: PlacementIn, address: str = "unknown") -> PlacementOut:
    """Handle one placement request end to end (runs in a worker thread)."""
    received = ctx.clock.now()
    refused: ApiError | None = None
    with transaction(ctx.write) as db:
        ctx.limiter.enforce(db, received.timestamp(), limits.placement_by_address(address))
        try:
            session = participant_session(db, token, experiment_id=ctx.experiment.id, now=received,
                                          idle=ctx.idle_limit, eager=False, touch=True)
            ctx.limiter.enforce(db, received.timestamp(), limits.placement_by_session(session.id))
            admitted = _admit(ctx, db, session, body, received)
        except ApiError as exc:
            refused = exc  # raised after the commit: a refused placement still spends what it took
    if refused is not None:
        raise refused
    if isinstance(admitted, PlacementOut):
        return admitted
    checked = admitted
    settings = ctx.experiment.settings
    try:
        sim = ctx.simulator.run(checked.level_hash, body.tool, body.x, body.y, settings=settings)
    except SimulationUnavailable as exc:
        raise ApiError(503, "simulation_unavailable", str(exc)) from None
    now = ctx.clock.now()
    if not sim.legal:
        with transaction(ctx.write) as db:
            session = get_session(db, token, experiment_id=ctx.experiment.id, eager=False)
            log_event(db, session, "illegal_placement", now,
                      {"tool": body.tool, "x": body.x, "y": body.y, "reason": sim.reason, "attempt_id": body.attempt_id,
                       "trial_index": body.trial_index, "level_id": body.level_id},
                      level_time_ms=body.client_time_ms)
        raise ApiError(422, "illegal_placement", f"illegal placement: {sim.reason}", {"reason": sim.reason})
    try:
        with transaction(ctx.write) as db:
            session = get_session(db, token, experiment_id=ctx.experiment.id, lock=True, eager=False)
            prior = _find_attempt(db, session.id, body.attempt_id)
            if prior is not None:  # the same request, retried while we simulated, won the race
                return _replay(ctx, db, session, prior, body, result=sim.result_json)
            trial = db.get_one(TrialRow, checked.trial_id)
            attempt = AttemptRow(
                session_id=session.id,
                trial_id=trial.id,
                attempt_num=trial.n_attempts,
                client_attempt_id=body.attempt_id,
                tool=body.tool,
                x=body.x,
                y=body.y,
                client_time_ms=body.client_time_ms,
                server_time=received,
                elapsed_ms=int((received - checked.started_at).total_seconds() * 1000),
                remaining_ms=max(0, int((checked.deadline_at - received).total_seconds() * 1000)),
                outcome=sim.outcome,
                success_time=sim.success_time,
                reward=sim.reward,
                level_hash=checked.level_hash,
                engine_version=ctx.simulator.engine_version,
                settings=settings.as_dict(),
            )
            trial.n_attempts += 1
            if sim.outcome == "solved" and trial.solved_at is None:
                trial.solved_at = now
            trial.attempts.append(attempt)
            db.flush()
            out = PlacementOut(
                attempt=attempt_out(attempt),
                result=sim.result_json,
                trial=trial_out(trial, session, ctx.experiment, now, with_level=False),
                replayed=False,
            )
    except IntegrityError:
        # a concurrent duplicate committed first (possible on SQLite without row locks): answer as a replay
        with transaction(ctx.read) as db:
            session = get_session(db, token, experiment_id=ctx.experiment.id, eager=False)
            prior = _find_attempt(db, session.id, body.attempt_id)
            if prior is None:
                raise
            return _replay(ctx, db, session, prior, body, result=sim.result_json)
    return out


def stored_result(attempt: AttemptRow) -> dict[str, object]:
    """What the row of an attempt records of its result (its trajectory is not stored; the experimenter's
    replay endpoint re-simulates it)."""
    return {"outcome": attempt.outcome, "reason": None, "success_time": attempt.success_time,
            "reward": attempt.reward, "trajectory": None}


def _replay(ctx: AppContext, db: Session, session: SessionRow, prior: AttemptRow, body: PlacementIn,
            result: dict[str, object] | None = None) -> PlacementOut:
    """The first answer to an attempt id again, from its row (``result``: the simulation just run, if any).

    An attempt id belongs to one placement on one trial: the same id sent for another trial or another
    placement is refused."""
    trial = db.get_one(TrialRow, prior.trial_id)
    if not _same(prior, body) or trial.index != body.trial_index or trial.level_id != body.level_id:
        raise ApiError(409, "attempt_id_reused", "this attempt_id was already used for a different placement; "
                       "generate a new id for every placement",
                       {"attempt_num": prior.attempt_num, "trial_index": trial.index})
    return PlacementOut(attempt=attempt_out(prior), result=result if result is not None else stored_result(prior),
                        trial=trial_out(trial, session, ctx.experiment, ctx.clock.now(), with_level=False),
                        replayed=True)
