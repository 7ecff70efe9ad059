"""Model predictions, cached in the database by (level content hash, variant, n, model parameters).

A request finds the cache row or creates it ``pending`` and starts the computation in the prediction
worker; it never waits for the computation. The worker's answer is written by a callback. A ``failed`` row is
answered once with the error and retried by the request after.

Several server processes may share the database, so a pending row is computed by the one process that holds
its lease (``runner``, ``lease_until``); the others answer "pending" and find the result in the database when it
is there. The runner extends the lease while it is polled and gives it up when it stops, so the next request
(to any process) restarts an unfinished row at once; a row of a process that died is taken over when its lease
has run out (``LEASE``).
"""

from __future__ import annotations

import logging
import secrets
from concurrent.futures import CancelledError, Future
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy import or_, select, update
from sqlalchemy.exc import IntegrityError

from server.context import AppContext
from server.db import transaction
from server.errors import ApiError
from server.models import PredictionRow
from server.predictions import prediction_seed

log = logging.getLogger("vtlab.server")
STARTING = "starting"  # the job id reported while the prediction worker starts
LEASE = timedelta(minutes=10)  # longer than the largest prediction (n=200) takes on a busy core


@dataclass(frozen=True)
class PredictionState:
    """What a request learns about one cached prediction."""

    job_id: str
    status: str  # pending | done | failed
    level_id: str
    level_hash: str
    variant: str
    n: int
    params_hash: str
    placements: list[dict[str, Any]] | None
    seconds: float | None
    error: str | None


def _state(row: PredictionRow) -> PredictionState:
    return PredictionState(
        row.job_id,
        row.status,
        row.level_id,
        row.level_hash,
        row.variant,
        row.n,
        row.params_hash,
        row.placements,
        row.seconds,
        row.error,
    )


def _find(ctx: AppContext, level_hash: str, variant: str, n: int, params_hash: str) -> PredictionRow | None:
    with transaction(ctx.read) as db:
        return db.scalar(
            select(PredictionRow).where(
                PredictionRow.level_hash == level_hash,
                PredictionRow.variant == variant,
                PredictionRow.n == n,
                PredictionRow.params_hash == params_hash,
            )
        )


def _claim(ctx: AppContext, level_id: str, level_hash: str, variant: str, n: int, params_hash: str) -> PredictionRow:
    """The cache row of this key, created pending if there is none (a failed one is reset to pending)."""
    try:
        with transaction(ctx.write) as db:
            row = db.scalar(
                select(PredictionRow)
                .where(
                    PredictionRow.level_hash == level_hash,
                    PredictionRow.variant == variant,
                    PredictionRow.n == n,
                    PredictionRow.params_hash == params_hash,
                )
                .with_for_update()
            )
            if row is None:
                row = PredictionRow(
                    job_id=secrets.token_hex(8),
                    level_id=level_id,
                    level_hash=level_hash,
                    variant=variant,
                    n=n,
                    params_hash=params_hash,
                    seed=prediction_seed(level_hash, variant, n, params_hash),
                    status="pending",
                    created_at=ctx.clock.now(),
                )
                db.add(row)
            elif row.status == "failed":
                row.status, row.error, row.lease_until = "pending", None, None
            db.flush()
            return row
    except IntegrityError:  # a concurrent first request inserted the same key
        again = _find(ctx, level_hash, variant, n, params_hash)
        if again is None:
            raise
        return again


def _record(ctx: AppContext, job_id: str, fut: Future[dict[str, Any]]) -> None:
    """(callback) Store a finished job's placements or error; a job cancelled by shutdown stays pending."""
    try:
        out = fut.result()
        values: dict[str, Any] = {
            "status": "done",
            "placements": out["placements"],
            "seconds": out["seconds"],
            "error": None,
        }
    except CancelledError:
        return
    except Exception as exc:  # noqa: BLE001 - any failure of the model is reported to the next request
        log.exception("prediction %s failed", job_id)
        values = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"[:1000]}
    try:
        with transaction(ctx.write) as db:
            row = db.scalar(select(PredictionRow).where(PredictionRow.job_id == job_id))
            if row is not None:
                for k, v in values.items():
                    setattr(row, k, v)
                row.finished_at = datetime.now(UTC)
                row.lease_until = None
    except Exception:  # noqa: BLE001 - e.g. the database went away at shutdown; the row stays pending
        log.exception("could not store prediction %s", job_id)


def get_prediction(ctx: AppContext, level_id: str, variant: str, n: int) -> PredictionState:
    """The cached prediction, or a pending one whose computation is now running (never waits for it)."""
    level = ctx.experiment.levels.get(level_id)
    if level is None:
        raise ApiError(
            404,
            "unknown_level",
            f"no level {level_id!r} in experiment {ctx.experiment.id!r}; "
            f"known: {', '.join(sorted(ctx.experiment.levels))}",
            {"level_id": level_id},
        )
    try:
        params_hash = ctx.predictor.params_hash()
    except Exception as exc:  # noqa: BLE001 - the worker could not start or import the model
        raise ApiError(503, "prediction_unavailable", f"the prediction worker is not available: {exc}") from None
    if params_hash is None:  # the worker is starting: no cache key yet, so no job either
        return PredictionState(STARTING, "pending", level_id, level.content_hash, variant, n, "", None, None, None)
    row = _find(ctx, level.content_hash, variant, n, params_hash)
    if row is not None and row.status == "done":
        return _state(row)
    if row is not None and row.status == "failed":
        state = _state(row)
        _claim(ctx, level_id, level.content_hash, variant, n, params_hash)  # the next request retries
        return state
    row = row or _claim(ctx, level_id, level.content_hash, variant, n, params_hash)
    job_id = row.job_id
    if ctx.predictor.running(job_id):
        _take_lease(ctx, job_id)  # extend it: this process is still computing
    elif _take_lease(ctx, job_id):
        ctx.predictor.submit(
            job_id, level.canonical_json(), variant, n, row.seed, lambda fut: _record(ctx, job_id, fut)
        )
    return _state(row)


def _take_lease(ctx: AppContext, job_id: str) -> bool:
    """Make this process the runner of a pending row unless another process holds a live lease on it."""
    now = ctx.clock.now()
    me = ctx.predictor.runner_id
    with transaction(ctx.write) as db:
        taken = db.execute(
            update(PredictionRow)
            .where(
                PredictionRow.job_id == job_id,
                PredictionRow.status == "pending",
                or_(PredictionRow.runner.is_(None), PredictionRow.runner == me, PredictionRow.lease_until.is_(None),
                    PredictionRow.lease_until < now),
            )
            .values(runner=me, lease_until=now + LEASE)
        )
        return bool(taken.rowcount)  # type: ignore[attr-defined]


def release_leases(ctx: AppContext) -> None:
    """(at shutdown) Give up the leases of this process's unfinished jobs, so any process restarts them."""
    jobs = ctx.predictor.running_jobs()
    if not jobs:
        return
    try:
        with transaction(ctx.write) as db:
            db.execute(
                update(PredictionRow)
                .where(PredictionRow.job_id.in_(jobs), PredictionRow.runner == ctx.predictor.runner_id,
                       PredictionRow.status == "pending")
                .values(lease_until=None)
            )
    except Exception:  # noqa: BLE001 - the database may be gone at shutdown; the leases then run out
        log.exception("could not release the prediction leases")
