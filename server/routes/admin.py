"""Experimenter endpoints (bearer token): sessions, one session's history, marking, live statistics."""

from __future__ import annotations

from fastapi import APIRouter, Path

from server.db import transaction
from server.deps import AdminDep, CtxDep
from server.errors import ErrorOut
from server.schemas import KindIn, LevelStats, SessionDetail, SessionSummary
from server.services import admin as svc

router = APIRouter(prefix="/api/admin", tags=["experimenter"], dependencies=[AdminDep],
                   responses={401: {"model": ErrorOut}, 404: {"model": ErrorOut}})

SessionId = Path(max_length=64, description="a session's public id")


@router.get("/sessions", response_model=list[SessionSummary])
def sessions(ctx: CtxDep) -> list[SessionSummary]:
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


@router.get("/stats", response_model=list[LevelStats])
def stats(ctx: CtxDep, include_test: bool = False) -> list[LevelStats]:
    with transaction(ctx.read) as db:
        return svc.level_stats(db, ctx.experiment.id, include_test)
