"""A placement: limit and check, simulate (in the worker pool, outside any transaction), commit, answer.

The two transactions are deliberate: the simulation takes tens of milliseconds and must not hold SQLite's
write lock (or a PostgreSQL row lock) meanwhile. The first takes the rate limits (in the database, shared by
every server process; a replay and a refused placement cost a token too, so nothing sidesteps them) and checks
the session, trial and deadline (read by one statement), judged at the moment the request arrived; the attempt
number is assigned in the second transaction by one UPDATE under the trial's row lock, and the
(session, attempt_id) unique constraint makes a retried request a replay instead of a second row (also when
the retry went to another server process). A replay is answered from the stored row, never simulated again.
A new placement is simulated with the experiment's engine.

A new placement's statements are built once and select only the columns the request needs (SQLAlchemy Core, not
the ORM): each statement built anew, and each row turned into objects, cost far more of the server's CPU than
the database took to run it. The rarer paths (a replay, a refusal, an illegal placement) use the ORM.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from functools import cache
from typing import Any, cast

import orjson
from sqlalchemy import Connection, Table, bindparam, func, insert, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from game.settings import WorldSettings
from server import limits
from server.context import AppContext
from server.db import core_transaction, transaction, unflushed_transaction
from server.errors import ApiError
from server.models import AttemptRow, EventRow, SessionRow, TrialRow
from server.schemas import AttemptOut, PlacementIn, TrialOut, placement_json
from server.services.sessions import (
    due_for_touch,
    get_session,
    hash_token,
    is_abandoned,
    refuse_abandoned,
    refuse_session,
)
from server.services.views import attempt_out, trial_out, trial_view
from server.simulator import SimulationUnavailable

_S = cast(Table, SessionRow.__table__)
_T = cast(Table, TrialRow.__table__)
_A = cast(Table, AttemptRow.__table__)

# the session, its current trial and an attempt already recorded with this id (see _arrival)
_ARRIVAL = (
    select(_S.c.id, _S.c.experiment_id, _S.c.status, _S.c.phase, _S.c.n_trials, _S.c.created_at, _S.c.last_seen_at,
           _T.c.id, _T.c.index, _T.c.level_id, _T.c.level_hash, _T.c.started_at, _T.c.deadline_at, _T.c.solved_at,
           _A.c.id)
    .select_from(
        _S.join(_T, (_T.c.session_id == _S.c.id) & (_T.c.index == _S.c.current_index))
        .outerjoin(_A, (_A.c.session_id == _S.c.id) & (_A.c.client_attempt_id == bindparam("attempt_id")))
    )
    .where(_S.c.token_hash == bindparam("token_hash"))
)
_EXPERIMENT_OF = select(_S.c.experiment_id).where(_S.c.token_hash == bindparam("token_hash"))
_TOUCH = update(_S).where(_S.c.id == bindparam("session")).values(last_seen_at=bindparam("now"))
# number the attempt: its row lock on the trial orders the level's attempts across every server process
_NUMBER = (
    update(_T).where(_T.c.id == bindparam("trial")).values(n_attempts=_T.c.n_attempts + 1)
    .returning(_T.c.n_attempts, _T.c.index, _T.c.practice, _T.c.trial_order, _T.c.level_id, _T.c.time_limit_ms,
               _T.c.started_at, _T.c.deadline_at, _T.c.solved_at)
)
_NUMBER_SOLVED = _NUMBER.values(solved_at=func.coalesce(_T.c.solved_at, bindparam("solved_at_now")))
_INSERT = insert(_A)
_ILLEGAL = insert(cast(Table, EventRow.__table__))
_ATTEMPTS = (
    select(_A.c.attempt_num, _A.c.tool, _A.c.x, _A.c.y, _A.c.client_time_ms, _A.c.outcome, _A.c.success_time,
           _A.c.server_time, _A.c.remaining_ms)
    .where(_A.c.trial_id == bindparam("trial")).order_by(_A.c.attempt_num)
)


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
class _Arrival:
    """What the admission reads (``_ARRIVAL``'s columns, in order)."""

    session_id: int
    experiment_id: str
    status: str
    phase: str
    n_trials: int
    created_at: datetime
    last_seen_at: datetime | None
    trial_id: int
    trial_index: int
    level_id: str
    level_hash: str
    started_at: datetime | None
    deadline_at: datetime | None
    solved_at: datetime | None
    prior_id: int | None  # an attempt already recorded with this attempt id

    @property
    def last_seen(self) -> datetime:
        return self.last_seen_at or self.created_at


@dataclass(frozen=True)
class _Numbered:
    """The trial as the numbering left it (``_NUMBER``'s columns, in order); a ``TrialFields``."""

    n_attempts: int
    index: int
    practice: bool
    trial_order: int | None
    level_id: str
    time_limit_ms: int
    started_at: datetime | None
    deadline_at: datetime | None
    solved_at: datetime | None


@dataclass(frozen=True)
class _Replay:
    """An attempt with this id is recorded: the answer is a replay of it."""

    session_id: int
    attempt_id: int


@dataclass(frozen=True)
class _Checked:
    session_id: int
    n_trials: int
    trial_id: int
    trial_index: int
    level_hash: str
    started_at: datetime
    deadline_at: datetime


@cache
def _settings_json(settings: WorldSettings) -> dict[str, Any]:
    """What an attempt row records of its engine settings, made once per engine (``as_dict`` walks every field,
    which each placement paid for); the row's JSON column only encodes it, never changes it."""
    return settings.as_dict()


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


def _arrival(db: Connection, token: str, attempt_id: str, experiment_id: str) -> _Arrival:
    """The session, its current trial and an attempt already recorded with this id, read by one statement.

    One statement reads one snapshot (also under PostgreSQL's READ COMMITTED), so a retry that races its
    original, which commits the attempt and perhaps the level's solution, sees both or neither: never the solved
    level without the attempt that solved it (which would refuse the retry as "already solved").
    """
    row = db.execute(_ARRIVAL, {"token_hash": hash_token(token), "attempt_id": attempt_id}).first()
    if row is None:
        # a session always has its current trial, so there is no session of this token (the 404), or it is
        # another experiment's (the 409)
        found = db.execute(_EXPERIMENT_OF, {"token_hash": hash_token(token)}).scalar()
        if found != experiment_id:
            refuse_session(found, experiment_id)
        raise AssertionError("a session without its current trial")
    arrival = _Arrival(*tuple(row))
    if arrival.experiment_id != experiment_id:
        refuse_session(arrival.experiment_id, experiment_id)  # the 409 other_experiment
    return arrival


def _check(a: _Arrival, body: PlacementIn, received: datetime) -> None:
    if a.phase not in ("practice", "trials"):
        raise ApiError(409, "wrong_phase", f"placements are only accepted during the levels (phase is {a.phase!r})",
                       {"phase": a.phase})
    assert a.deadline_at is not None
    if body.trial_index != a.trial_index or body.level_id != a.level_id:
        raise ApiError(409, "wrong_trial",
                       f"trial {body.trial_index} ({body.level_id}) is not the current trial "
                       f"({a.trial_index}, {a.level_id})",
                       {"current_index": a.trial_index, "current_level": a.level_id})
    if a.solved_at is not None:
        raise ApiError(409, "already_solved", "this level is already solved: move on to the next one")
    if received >= a.deadline_at:
        raise ApiError(409, "time_up", "the time for this level is up: move on to the next one", {"remaining_ms": 0})


def _admit(ctx: AppContext, a: _Arrival, body: PlacementIn, received: datetime) -> _Replay | _Checked:
    """A replay to answer, or what the simulation needs; ApiError when the placement is refused."""
    if a.prior_id is not None:
        return _Replay(a.session_id, a.prior_id)
    _check(a, body, received)
    if not ctx.simulator.knows(a.level_hash):
        # the level file was edited after this session started: its attempts would not be comparable
        raise ApiError(409, "level_changed", f"level {a.level_id!r} has changed since this session started; "
                       "the researchers must restore it (its content hash is in the trials table)",
                       {"level_hash": a.level_hash})
    assert a.started_at is not None and a.deadline_at is not None
    return _Checked(a.session_id, a.n_trials, a.trial_id, a.trial_index, a.level_hash, a.started_at, a.deadline_at)


def place(ctx: AppContext, token: str, body: PlacementIn, address: str = "unknown") -> Placed:
    """Handle one placement request end to end (runs in a worker thread).

    Each database round trip counts: on PostgreSQL every one needs the database's own process scheduled on a
    CPU, which on a busy machine costs milliseconds, not the 0.4 ms of an idle one. So the admission is three
    statements (the address's bucket, one statement for the session, its trial and a prior attempt, and the
    session's bucket; plus the session's last activity, at most once a minute) in a transaction whose commit does
    not wait for the disk (what it writes may be lost in a database crash at no harm: tokens come back). The write
    is one transaction of three statements (number the attempt, insert it, read the level's attempts for the
    answer), committed, and flushed to disk, before the answer is sent.
    """
    received = ctx.clock.now()
    refused: ApiError | None = None
    with unflushed_transaction(ctx.write) as db:
        # one lock order for every request of a participant: the address's buckets, the session, its buckets
        ctx.limiter.enforce(db, received.timestamp(), limits.placement_by_address(address))
        try:
            arrival = _arrival(db, token, body.attempt_id, ctx.experiment.id)
            if is_abandoned(arrival.status, arrival.last_seen, received, ctx.idle_limit):
                refuse_abandoned(ctx.idle_limit)
            if due_for_touch(arrival.last_seen, received):
                db.execute(_TOUCH, {"session": arrival.session_id, "now": received})
            ctx.limiter.enforce(db, received.timestamp(), limits.placement_by_session(arrival.session_id))
            admitted = _admit(ctx, arrival, body, received)
        except ApiError as exc:
            refused = exc  # raised after the commit: a refused placement still spends what it took
    if refused is not None:
        raise refused
    if isinstance(admitted, _Replay):
        with transaction(ctx.read) as orm:
            return _replay(ctx, orm, orm.get_one(SessionRow, admitted.session_id),
                           orm.get_one(AttemptRow, admitted.attempt_id), body)
    checked = admitted
    settings = ctx.experiment.settings
    try:
        sim = ctx.simulator.run(checked.level_hash, body.tool, body.x, body.y, settings=settings)
    except SimulationUnavailable as exc:
        raise ApiError(503, "simulation_unavailable", str(exc)) from None
    now = ctx.clock.now()
    if not sim.legal:
        with core_transaction(ctx.write) as db:
            db.execute(_ILLEGAL, {
                "session_id": checked.session_id, "trial_index": checked.trial_index, "type": "illegal_placement",
                "level_time_ms": body.client_time_ms, "server_time": now,
                "data": {"tool": body.tool, "x": body.x, "y": body.y, "reason": sim.reason,
                         "attempt_id": body.attempt_id, "trial_index": body.trial_index, "level_id": body.level_id}})
        raise ApiError(422, "illegal_placement", f"illegal placement: {sim.reason}", {"reason": sim.reason})
    remaining = max(0, int((checked.deadline_at - received).total_seconds() * 1000))
    try:
        with core_transaction(ctx.write) as db:
            # number the attempt (and mark the level solved) in one statement; "next" (which updates the trial)
            # waits for its row lock
            if sim.outcome == "solved":
                numbering = db.execute(_NUMBER_SOLVED, {"trial": checked.trial_id, "solved_at_now": now})
            else:
                numbering = db.execute(_NUMBER, {"trial": checked.trial_id})
            numbered = _Numbered(*numbering.one())
            attempt = AttemptOut(attempt_num=numbered.n_attempts - 1, tool=body.tool, x=body.x, y=body.y,
                                 client_time_ms=body.client_time_ms, outcome=sim.outcome,
                                 success_time=sim.success_time, server_time=received.isoformat(),
                                 remaining_ms=remaining)
            # a retry of this attempt_id that committed first makes the insert an IntegrityError
            db.execute(_INSERT, {
                "session_id": checked.session_id, "trial_id": checked.trial_id, "attempt_num": attempt.attempt_num,
                "client_attempt_id": body.attempt_id, "tool": body.tool, "x": body.x, "y": body.y,
                "client_time_ms": body.client_time_ms, "server_time": received,
                "elapsed_ms": int((received - checked.started_at).total_seconds() * 1000),
                "remaining_ms": remaining, "outcome": sim.outcome, "success_time": sim.success_time,
                "reward": sim.reward, "level_hash": checked.level_hash,
                "engine_version": ctx.simulator.engine_version, "settings": _settings_json(settings),
            })
            attempts = [AttemptOut(attempt_num=r.attempt_num, tool=r.tool, x=r.x, y=r.y,
                                   client_time_ms=r.client_time_ms, outcome=r.outcome, success_time=r.success_time,
                                   server_time=r.server_time.isoformat(), remaining_ms=r.remaining_ms)
                        for r in db.execute(_ATTEMPTS, {"trial": checked.trial_id})]
            out = Placed(attempt=attempt, result=sim.result,
                         trial=trial_view(numbered, checked.n_trials, attempts, ctx.experiment, now, with_level=False),
                         replayed=False)
    except IntegrityError:
        # the same attempt, retried while this one simulated, committed first: answer as a replay (the rollback
        # undid this request's numbering)
        with transaction(ctx.read) as orm:
            session = get_session(orm, token, experiment_id=ctx.experiment.id, eager=False)
            prior = _find_attempt(orm, session.id, body.attempt_id)
            if prior is None:
                raise
            return _replay(ctx, orm, session, prior, body, result=sim.result)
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
