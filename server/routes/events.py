"""``POST /api/sessions/{token}/events``: paradata (focus, blur, visibility, resize, reset, reload…)."""

from __future__ import annotations

from fastapi import APIRouter, Path

from server.db import transaction
from server.deps import CtxDep
from server.errors import ErrorOut
from server.schemas import EventsIn, RecordedOut
from server.services.sessions import get_session, log_event

router = APIRouter(prefix="/api/sessions", tags=["participant"])


@router.post("/{token}/events", response_model=RecordedOut, responses={404: {"model": ErrorOut},
                                                                        422: {"model": ErrorOut}})
def post_events(body: EventsIn, ctx: CtxDep, token: str = Path(max_length=200)) -> RecordedOut:
    now = ctx.clock.now()
    with transaction(ctx.write) as db:
        s = get_session(db, token, experiment_id=ctx.experiment.id)
        for e in body.events:
            log_event(db, s, e.type, now, e.data, client_time_ms=e.client_time_ms, level_time_ms=e.level_time_ms)
    return RecordedOut(recorded=len(body.events))
