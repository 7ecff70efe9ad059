"""``GET /api/levels/{level_id}/predictions``: model-predicted placements, computed in the background.

200 with the placements once computed; until then 202 with ``Location`` (this same URL) and a job id to
poll. Behind the experimenter token unless ``VTLAB_PREDICTIONS_PUBLIC`` is set.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Path, Query, Request
from fastapi.responses import JSONResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from pydantic import BaseModel

from server.deps import CtxDep, require_admin
from server.errors import ApiError, ErrorOut
from server.predictions import VariantName
from server.services.predictions import get_prediction

router = APIRouter(prefix="/api/levels", tags=["predictions"])

MAX_N = 200  # each placement costs ~25 imagined and 10 scoring rollouts
DEFAULT_N = 20
_bearer = HTTPBearer(auto_error=False, description="the experimenter token (VTLAB_ADMIN_TOKEN)")


def predictions_access(ctx: CtxDep, creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> None:
    """The experimenter token, unless the server was configured to make predictions public."""
    if not ctx.settings.predictions_public:
        require_admin(ctx, creds)


class PredictedPlacement(BaseModel):
    tool: str
    x: float
    y: float
    p_success: float  # share of noisy rollouts that solve the level
    reward: float  # mean reward of those rollouts (1 = solved)


class PredictionsOut(BaseModel):
    status: Literal["done"]
    job_id: str
    level_id: str
    level_hash: str
    variant: str
    n: int
    params_hash: str
    seconds: float | None
    placements: list[PredictedPlacement]


class PendingOut(BaseModel):
    status: Literal["pending"]
    job_id: str
    poll: str


@router.get(
    "/{level_id}/predictions",
    response_model=PredictionsOut,
    dependencies=[Depends(predictions_access)],
    responses={
        202: {"model": PendingOut, "description": "computing: poll the Location URL"},
        401: {"model": ErrorOut},
        404: {"model": ErrorOut},
        422: {"model": ErrorOut},
        500: {"model": ErrorOut},
        503: {"model": ErrorOut},
    },
)
def predictions(
    request: Request,
    ctx: CtxDep,
    level_id: Annotated[str, Path(max_length=64)],
    variant: VariantName = "full",
    n: Annotated[int, Query(ge=1, le=MAX_N, description="placements to predict")] = DEFAULT_N,
) -> Any:
    # a plain def: runs in a worker thread; the computation itself runs in the prediction process
    state = get_prediction(ctx, level_id, variant, n)
    if state.status == "failed":
        raise ApiError(
            500,
            "prediction_failed",
            f"the model failed on this level: {state.error}; request again to retry",
            {"job_id": state.job_id},
        )
    if state.status == "pending":
        poll = str(request.url.path) + (f"?{request.url.query}" if request.url.query else "")
        body = PendingOut(status="pending", job_id=state.job_id, poll=poll)
        return JSONResponse(body.model_dump(), status_code=202, headers={"Location": poll, "Retry-After": "1"})
    return PredictionsOut(
        status="done",
        job_id=state.job_id,
        level_id=state.level_id,
        level_hash=state.level_hash,
        variant=state.variant,
        n=state.n,
        params_hash=state.params_hash,
        seconds=state.seconds,
        placements=[PredictedPlacement(**p) for p in state.placements or []],
    )
