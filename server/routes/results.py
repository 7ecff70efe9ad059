"""``GET /api/sessions/{token}/trials/{index}/attempts/{n}``: a participant's own attempt with its run."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path

from server.deps import CtxDep
from server.errors import ErrorOut
from server.schemas import AttemptResultOut
from server.services.results import attempt_result

router = APIRouter(prefix="/api/sessions", tags=["participant"], responses={
    404: {"model": ErrorOut}, 409: {"model": ErrorOut}, 422: {"model": ErrorOut}, 429: {"model": ErrorOut}})


@router.get("/{token}/trials/{trial_index}/attempts/{attempt_num}", response_model=AttemptResultOut)
def attempt(ctx: CtxDep, token: Annotated[str, Path(max_length=200)],
            trial_index: Annotated[int, Path(ge=0, le=10_000)],
            attempt_num: Annotated[int, Path(ge=0, le=1_000_000)]) -> AttemptResultOut:
    """The attempt and its run (re-simulated as it was recorded): the page shows a run's end state again
    after a reload."""
    return attempt_result(ctx, token, trial_index, attempt_num)
