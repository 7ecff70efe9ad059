"""Experimenter endpoints (bearer token): sessions, one session's history, marking, live statistics."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path

from server.db import transaction
from server.deps import AdminDep, CtxDep
from server.errors import ApiError, ErrorOut
from server.schemas import KindIn, LevelStats, ReplayOut, SessionDetail, SessionSummary
from server.services import admin as svc
from server.services.placements import recorded_settings
from server.services.sessions import sweep
from server.services.views import attempt_out

router = APIRouter(prefix="/api/admin", tags=["experimenter"], dependencies=[AdminDep],
                   responses={401: {"model": ErrorOut}, 404: {"model": ErrorOut}})

SessionId = Path(max_length=64, description="a session's public id")


@router.get("/sessions", response_model=list[SessionSummary])
def sessions(ctx: CtxDep) -> list[SessionSummary]:
    sweep(ctx)
    with transaction(ctx.read) as db:
        return svc.list_sessions(db, ctx.experiment.id)


@router.get("/sessions/{session_id}", response_model=SessionDetail)
def session(ctx: CtxDep, session_id: str = SessionId) -> SessionDetail:
    with transaction(ctx.read) as db:
        return svc.session_detail(db, session_id)


@router.post("/sessions/{session_id}/kind", response_model=SessionSummary)
def mark(body: KindIn, ctx: CtxDep, session_id: str = SessionId) -> SessionSummary:
    with transaction(ctx.write) as db:
        return svc.set_kind(db, session_id, body.kind)


@router.get("/sessions/{session_id}/trials/{trial_index}/attempts/{attempt_num}/replay", response_model=ReplayOut,
            responses={409: {"model": ErrorOut}})
def replay(ctx: CtxDep, trial_index: Annotated[int, Path(ge=0, le=10_000)],
           attempt_num: Annotated[int, Path(ge=0, le=1_000_000)], session_id: str = SessionId) -> ReplayOut:
    """A logged attempt re-simulated (the engine is deterministic) with the level version and the engine settings
    it was made with (its row's, whatever the experiment's engine is now)."""
    with transaction(ctx.read) as db:
        level_id, level_hash, attempt = svc.replay_attempt(db, session_id, trial_index, attempt_num)
        out = attempt_out(attempt)
        settings = recorded_settings(attempt)
    level = ctx.experiment.levels.get(level_id)
    if level is None or level.content_hash != level_hash or not ctx.simulator.knows(level_hash):
        raise ApiError(409, "level_changed", f"level {level_id!r} has changed since this attempt was recorded; "
                       "re-simulate it offline from the level version with this hash", {"level_hash": level_hash})
    result = ctx.simulator.run(level_hash, out.tool, out.x, out.y, settings=settings).result_json
    return ReplayOut(level=level.public_dict(), attempt=out, settings=settings.as_dict(), result=result)


@router.get("/stats", response_model=list[LevelStats])
def stats(ctx: CtxDep, include_test: bool = False) -> list[LevelStats]:
    sweep(ctx)
    with transaction(ctx.read) as db:
        return svc.level_stats(db, ctx.experiment.id, include_test)
