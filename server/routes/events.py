"""``POST /api/sessions/{token}/events``: paradata (focus, blur, visibility, resize, reset, reload…)."""

from __future__ import annotations

import json

from fastapi import APIRouter, Path, Request

from server import limits
from server.db import transaction
from server.deps import CtxDep, client_address
from server.errors import ApiError, ErrorOut
from server.schemas import EventsIn, RecordedOut
from server.services.sessions import log_event, participant_session

router = APIRouter(prefix="/api/sessions", tags=["participant"])


@router.post("/{token}/events", response_model=RecordedOut, responses={
    404: {"model": ErrorOut}, 409: {"model": ErrorOut}, 422: {"model": ErrorOut}, 429: {"model": ErrorOut}})
def post_events(body: EventsIn, ctx: CtxDep, request: Request, token: str = Path(max_length=200)) -> RecordedOut:
    now = ctx.clock.now()
    # the limits count what is stored: the events and the bytes of their JSON
    size = sum(len(json.dumps(e.model_dump(), ensure_ascii=False).encode("utf-8")) for e in body.events)
    n, t = len(body.events), now.timestamp()
    refused: ApiError | None = None
    with transaction(ctx.write) as db:
        ctx.limiter.enforce(db, t, limits.events_by_address(client_address(request), n, size))
        try:
            s = participant_session(db, token, experiment_id=ctx.experiment.id, now=now, idle=ctx.idle_limit,
                                    touch=True)
            ctx.limiter.enforce(db, t, limits.events_by_session(s.id, n, size))
            for e in body.events:
                log_event(db, s, e.type, now, e.data, client_time_ms=e.client_time_ms, level_time_ms=e.level_time_ms)
        except ApiError as exc:
            refused = exc  # raised after the commit: a refused request still spends its address's tokens
    if refused is not None:
        raise refused
    return RecordedOut(recorded=n)
