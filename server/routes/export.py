"""Experimenter exports (bearer token), streamed: attempts, sessions, events CSV; JSON; data dictionary."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Literal

from fastapi import APIRouter
from fastapi.responses import StreamingResponse

from server import export
from server.deps import AdminDep, CtxDep
from server.errors import ErrorOut
from server.services.sessions import sweep

router = APIRouter(prefix="/api/admin/export", tags=["experimenter"], dependencies=[AdminDep],
                   responses={401: {"model": ErrorOut}})

CSV = "text/csv; charset=utf-8"


def _download(chunks: Iterator[str], media: str, filename: str) -> StreamingResponse:
    return StreamingResponse(chunks, media_type=media,
                             headers={"Content-Disposition": f'attachment; filename="{filename}"'})


@router.get("/{table}.csv", response_class=StreamingResponse,
            responses={200: {"content": {"text/csv": {}}, "description": "the table as CSV"}})
def table_csv(table: Literal["attempts", "sessions", "events", "dictionary"], ctx: CtxDep) -> StreamingResponse:
    name = f"{ctx.experiment.id}-{table}.csv"
    if table == "dictionary":
        return _download(export.dictionary_csv(), CSV, name)
    sweep(ctx)  # idle sessions are exported as abandoned
    return _download(export.stream_csv(ctx.read, table), CSV, name)


@router.get("/data.json", response_class=StreamingResponse,
            responses={200: {"content": {"application/json": {}}, "description": "everything as JSON"}})
def data_json(ctx: CtxDep) -> StreamingResponse:
    sweep(ctx)
    return _download(export.stream_json(ctx.read), "application/json", f"{ctx.experiment.id}-data.json")
