"""Participant session endpoints: create, read, resume, consent, instructions, next.

Each answers the session's state, written by ``state_answer`` (its level encoded once per experiment, not dumped
and validated again for every answer); ``StateOut`` and ``CreatedOut`` document it (a test compares them)."""

from __future__ import annotations

from fastapi import APIRouter, Path, Request, Response

from server import limits
from server.db import transaction
from server.deps import CtxDep, client_address
from server.errors import ErrorOut
from server.schemas import ConsentIn, CreatedOut, CreateSessionIn, EmptyIn, NextIn, ResumeIn, StateOut
from server.services import sessions as svc
from server.services.views import state_answer

router = APIRouter(prefix="/api/sessions", tags=["participant"], responses={
    404: {"model": ErrorOut}, 409: {"model": ErrorOut}, 422: {"model": ErrorOut}})

Token = Path(max_length=200, description="the session token returned by POST /api/sessions")


def _json(body: bytes, status: int = 200) -> Response:
    return Response(body, status_code=status, media_type="application/json")


@router.post("", response_model=CreatedOut, status_code=201, responses={
    200: {"model": CreatedOut, "description": "an unfinished session of this recruiter id, resumed"},
    429: {"model": ErrorOut}})
def create(body: CreateSessionIn, ctx: CtxDep, request: Request) -> Response:
    now = ctx.clock.now()
    with transaction(ctx.write) as db:
        ctx.limiter.enforce(db, now.timestamp(), limits.session_start(client_address(request)))
        client = body.client.model_dump(exclude_none=True) if body.client else {}
        token, row, resumed = svc.create_session(db, experiment=ctx.experiment, params=body.params, client=client,
                                                 kind=body.kind, now=now, idle=ctx.idle_limit)
        ctx.limiter.purge(db, now.timestamp())  # under create_session's lock: one purger at a time
        db.flush()
        answer = state_answer(row, ctx.experiment, now, token=token, resumed=resumed)
    return _json(answer, 200 if resumed else 201)  # answered only after the commit


@router.get("/{token}", response_model=StateOut)
def get_state(ctx: CtxDep, token: str = Token) -> Response:
    now = ctx.clock.now()
    with transaction(ctx.read) as db:
        s = svc.participant_session(db, token, experiment_id=ctx.experiment.id, now=now, idle=ctx.idle_limit)
        return _json(state_answer(s, ctx.experiment, now))


@router.post("/{token}/resume", response_model=StateOut)
def resume(ctx: CtxDep, body: ResumeIn | None = None, token: str = Token) -> Response:
    now = ctx.clock.now()
    with transaction(ctx.write) as db:
        s = svc.participant_session(db, token, experiment_id=ctx.experiment.id, now=now, idle=ctx.idle_limit,
                                    touch=True)
        client = body.client.model_dump(exclude_none=True) if (body and body.client) else None
        svc.resume(db, s, client, now)
        db.flush()
        answer = state_answer(s, ctx.experiment, now)
    return _json(answer)


@router.post("/{token}/consent", response_model=StateOut)
def consent(body: ConsentIn, ctx: CtxDep, token: str = Token) -> Response:
    now = ctx.clock.now()
    with transaction(ctx.write) as db:
        s = svc.participant_session(db, token, experiment_id=ctx.experiment.id, now=now, idle=ctx.idle_limit,
                                    lock=True, touch=True)
        svc.consent(db, s, body.agree, ctx.experiment, now)
        db.flush()
        answer = state_answer(s, ctx.experiment, now)
    return _json(answer)  # answered only after the commit


@router.post("/{token}/instructions", response_model=StateOut)
def instructions(body: EmptyIn, ctx: CtxDep, token: str = Token) -> Response:
    now = ctx.clock.now()
    with transaction(ctx.write) as db:
        s = svc.participant_session(db, token, experiment_id=ctx.experiment.id, now=now, idle=ctx.idle_limit,
                                    lock=True, touch=True)
        svc.instructions_done(db, s, now)
        db.flush()
        answer = state_answer(s, ctx.experiment, now)
    return _json(answer)


@router.post("/{token}/next", response_model=StateOut)
def next_level(body: NextIn, ctx: CtxDep, token: str = Token) -> Response:
    now = ctx.clock.now()
    with transaction(ctx.write) as db:
        s = svc.participant_session(db, token, experiment_id=ctx.experiment.id, now=now, idle=ctx.idle_limit,
                                    lock=True, touch=True)
        svc.advance(db, s, body.trial_index, ctx.experiment, now)
        db.flush()
        answer = state_answer(s, ctx.experiment, now)
    return _json(answer)  # the completion code leaves the server only after this commit
