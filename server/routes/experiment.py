"""``GET /api/experiment`` (public description) and ``GET /api/health``."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import text

from server.db import transaction
from server.deps import CtxDep
from server.schemas import ExperimentOut, HealthOut

router = APIRouter(tags=["experiment"])


@router.get("/api/experiment", response_model=ExperimentOut)
def get_experiment(ctx: CtxDep) -> ExperimentOut:
    d = ctx.experiment.definition
    return ExperimentOut(id=d.id, title=d.title, consent=d.consent, instructions=d.instructions,
                         time_limit_s=d.time_limit_s, n_trials=d.n_trials, has_practice=d.practice is not None)


@router.get("/api/health", response_model=HealthOut)
def health(ctx: CtxDep) -> HealthOut:
    with transaction(ctx.read) as db:
        db.execute(text("SELECT 1"))
    return HealthOut(status="ok", experiment=ctx.experiment.id, database=ctx.engine.dialect.name)
