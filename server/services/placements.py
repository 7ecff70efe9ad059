"""A placement: limit and check, simulate (in the worker pool, outside any transaction), commit, answer.

The two transactions are deliberate: the simulation takes tens of milliseconds and must not hold SQLite's
write lock (or a PostgreSQL row lock) meanwhile. The first takes the rate limits (in the database, shared by
every server process; a replay and a refused placement cost a token too, so nothing sidesteps them) and checks
the session, trial and deadline (read by one statement), judged at the moment the request arrived; the attempt
number is assigned in the second transaction by one UPDATE under the trial's row lock, and the
(session, attempt_id) unique constraint makes a retried request a replay instead of a second row (also when
the retry went to another server process). A replay is answered from the stored row, never simulated again.
A new placement is simulated with the experiment's engine.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any

import orjson
from sqlalchemy import func, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from game.settings import WorldSettings
from server import limits
from server.context import AppContext
from server.db import transaction
from server.errors import ApiError
from server.models import AttemptRow, EventRow, SessionRow, TrialRow
from server.schemas import AttemptOut, PlacementIn, TrialOut, placement_json
from server.services.sessions import get_session, hash_token, still_active
from server.services.views import attempt_out, trial_out
from server.simulator import SimulationUnavailable


@dataclass(frozen=True)
class Placed:
    """The answer to a placement, its run still encoded (``json()`` writes ``PlacementOut``'s JSON)."""

    attempt: AttemptOut
    result: bytes  # the run's JSON, as the simulation worker encoded it
    trial: TrialOut
    replayed: bool

    def json(self) -> bytes:
        return placement_json(self.attempt, self.result, self.trial, self.replayed)


@dataclass(frozen=True)
class _Checked:
    session_id: int
    trial_id: int
    trial_index: int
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


def _arrival(db: Session, token: str, attempt_id: str, experiment_id: str) -> tuple[SessionRow, TrialRow, AttemptRow | None]:
    """The session, its current trial and an attempt already recorded with this id, read by one statement.

    One statement reads one snapshot (also under PostgreSQL's READ COMMITTED), so a retry that races its
    original, which commits the attempt and perhaps the level's solution, sees both or neither: never the solved
    level without the attempt that solved it (which would refuse the retry as "already solved").
    """
    row = db.execute(
        select(SessionRow, TrialRow, AttemptRow)
        .join(TrialRow, (TrialRow.session_id == SessionRow.id) & (TrialRow.index == SessionRow.current_index))
        .outerjoin(AttemptRow, (AttemptRow.session_id == SessionRow.id) & (AttemptRow.client_attempt_id == attempt_id))
        .where(SessionRow.token_hash == hash_token(token))
    ).first()
    if row is None:
        get_session(db, token, experiment_id=experiment_id, eager=False)  # raises the 404 (a session has trials)
        raise AssertionError("a session without its current trial")
    session, trial, prior = row
    if session.experiment_id != experiment_id:
        get_session(db, token, experiment_id=experiment_id, eager=False)  # raises the 409 other_experiment
    return session, trial, prior


def _check(session: SessionRow, trial: TrialRow, body: PlacementIn, received: datetime) -> TrialRow:
    if session.phase not in ("practice", "trials"):
        raise ApiError(409, "wrong_phase", f"placements are only accepted during the levels (phase is {session.phase!r})",
                       {"phase": session.phase})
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


def _admit(ctx: AppContext, db: Session, session: SessionRow, trial: TrialRow, prior: AttemptRow | None,
           body: PlacementIn, received: datetime) -> Placed | _Checked:
    """A replay's answer, or what the simulation needs; ApiError when the placement is refused."""
    if prior is not None:
        return _replay(ctx, db, session, prior, body)
    trial = _check(session, trial, body, received)
    if not ctx.simulator.knows(trial.level_hash):
        # the level file was edited after this session started: its attempts would not be comparable
        raise ApiError(409, "level_changed", f"level {trial.level_id!r} has changed since this session started; "
                       "the researchers must restore it (its content hash is in the trials table)",
                       {"level_hash": trial.level_hash})
    assert trial.started_at is not None and trial.deadline_at is not None
    return _Checked(session.id, trial.id, trial.index, trial.level_hash, trial.started_at, trial.deadline_at)


def place(ctx: AppContext, token: str, body: PlacementIn, address: str = "unknown") -> Placed:
    """Handle one placement request end to end (runs in a worker thread).

    Each database round trip counts: on PostgreSQL every one needs the database's own process scheduled on a
    CPU, which on a busy machine costs milliseconds, not the 0.4 ms of an idle one. So the admission is the
    address's bucket, one statement for the session, its trial and a prior attempt, and the session's bucket
    (plus the session's last activity, at most once a minute); the write is three (number the attempt, insert
    it, commit).
    """
    received = ctx.clock.now()
    refused: ApiError | None = None
    with transaction(ctx.write) as db:
        # one lock order for every request of a participant: the address's buckets, the session, its buckets
        ctx.limiter.enforce(db, received.timestamp(), limits.placement_by_address(address))
        try:
            session, trial, prior = _arrival(db, token, body.attempt_id, ctx.experiment.id)
            still_active(session, now=received, idle=ctx.idle_limit, touch=True)
            ctx.limiter.enforce(db, received.timestamp(), limits.placement_by_session(session.id))
            admitted = _admit(ctx, db, session, trial, prior, body, received)
        except ApiError as exc:
            refused = exc  # raised after the commit: a refused placement still spends what it took
    if refused is not None:
        raise refused
    if isinstance(admitted, Placed):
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
            db.add(EventRow(session_id=checked.session_id, trial_index=checked.trial_index, type="illegal_placement",
                            level_time_ms=body.client_time_ms, server_time=now,
                            data={"tool": body.tool, "x": body.x, "y": body.y, "reason": sim.reason,
                                  "attempt_id": body.attempt_id, "trial_index": body.trial_index,
                                  "level_id": body.level_id}))
        raise ApiError(422, "illegal_placement", f"illegal placement: {sim.reason}", {"reason": sim.reason})
    try:
        with transaction(ctx.write) as db:
            # number the attempt (and mark the level solved) in one statement; its row lock on the trial orders
            # this level's attempts across every server process, and "next" (which updates the trial) waits for it
            values: dict[str, Any] = {"n_attempts": TrialRow.n_attempts + 1}
            if sim.outcome == "solved":
                values["solved_at"] = func.coalesce(TrialRow.solved_at, now)
            numbered = db.execute(update(TrialRow).where(TrialRow.id == checked.trial_id).values(**values)
                                  .returning(TrialRow)).scalar_one()
            attempt = AttemptRow(
                session_id=checked.session_id,
                trial_id=checked.trial_id,
                attempt_num=numbered.n_attempts - 1,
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
            db.add(attempt)
            # the insert (a retry of this attempt_id that committed first makes it an IntegrityError), then the
            # level's attempts for the answer
            db.flush()
            out = Placed(
                attempt=attempt_out(attempt),
                result=sim.result,
                trial=trial_out(numbered, session, ctx.experiment, now, with_level=False),
                replayed=False,
            )
    except IntegrityError:
        # the same attempt, retried while this one simulated, committed first: answer as a replay (the rollback
        # undid this request's numbering)
        with transaction(ctx.read) as db:
            session = get_session(db, token, experiment_id=ctx.experiment.id, eager=False)
            prior = _find_attempt(db, session.id, body.attempt_id)
            if prior is None:
                raise
            return _replay(ctx, db, session, prior, body, result=sim.result)
    return out


def stored_result(attempt: AttemptRow) -> dict[str, object]:
    """What the row of an attempt records of its result (its trajectory is not stored; the experimenter's
    replay endpoint re-simulates it)."""
    return {"outcome": attempt.outcome, "reason": None, "success_time": attempt.success_time,
            "reward": attempt.reward, "trajectory": None}


def _replay(ctx: AppContext, db: Session, session: SessionRow, prior: AttemptRow, body: PlacementIn,
            result: bytes | None = None) -> Placed:
    """The first answer to an attempt id again, from its row (``result``: the simulation just run, encoded).

    An attempt id belongs to one placement on one trial: the same id sent for another trial or another
    placement is refused."""
    trial = db.get_one(TrialRow, prior.trial_id)
    if not _same(prior, body) or trial.index != body.trial_index or trial.level_id != body.level_id:
        raise ApiError(409, "attempt_id_reused", "this attempt_id was already used for a different placement; "
                       "generate a new id for every placement",
                       {"attempt_num": prior.attempt_num, "trial_index": trial.index})
    return Placed(attempt=attempt_out(prior),
                  result=result if result is not None else orjson.dumps(stored_result(prior)),
                  trial=trial_out(trial, session, ctx.experiment, ctx.clock.now(), with_level=False), replayed=True)
