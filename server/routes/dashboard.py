"""The dashboard's experimenter endpoints (bearer token): live sessions, per-level pictures' data, the
study summary. The browser draws everything from these answers (static/js/admin-*.js)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Path, Query

from server.dashboard_schemas import LevelPicture, LiveSessionsPage, StudySummary
from server.db import transaction
from server.deps import AdminDep, CtxDep
from server.errors import ErrorOut
from server.schemas import Kind, Phase
from server.services import dashboard as svc
from server.services.sessions import sweep

router = APIRouter(prefix="/api/admin/dashboard", tags=["experimenter"], dependencies=[AdminDep],
                   responses={401: {"model": ErrorOut}, 422: {"model": ErrorOut}})

Status = Literal["active", "completed", "declined", "abandoned"]


@router.get("/sessions", response_model=LiveSessionsPage)
def sessions(
    ctx: CtxDep,
    status: Status | None = None,
    kind: Kind | None = None,
    phase: Phase | None = None,
    q: Annotated[str | None, Query(max_length=200, pattern=r"^[^\x00-\x1f\x7f]*$",
                                   description="part of a session id or recruiter id (no control characters)")] = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 25,
    offset: Annotated[int, Query(ge=0, le=10_000_000)] = 0,
) -> LiveSessionsPage:
    """Sessions, newest first, filtered and paged, each with its current level, time left and last activity."""
    sweep(ctx)  # idle sessions show as abandoned, as in the other experimenter lists
    with transaction(ctx.read) as db:
        return svc.live_sessions(db, ctx.experiment, ctx.clock.now(), status=status, kind=kind, phase=phase,
                                 q=q or None, limit=limit, offset=offset)


@router.get("/levels/{level_id}", response_model=LevelPicture, responses={404: {"model": ErrorOut}})
def level(ctx: CtxDep, level_id: Annotated[str, Path(max_length=64)], include_test: bool = False) -> LevelPicture:
    """Every placement on the level (tool, position, outcome, first or not) and each participant's attempts and
    solve time; people's cumulative solution curve."""
    sweep(ctx)
    with transaction(ctx.read) as db:
        return svc.level_picture(db, ctx.experiment, level_id, include_test)


@router.get("/summary", response_model=StudySummary)
def summary(ctx: CtxDep, include_test: bool = False) -> StudySummary:
    """Per level and overall: solution curves, solve times, attempts per participant; the pair members' balance."""
    sweep(ctx)
    with transaction(ctx.read) as db:
        return svc.study_summary(db, ctx.experiment, include_test)
