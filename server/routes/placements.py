"""``POST /api/sessions/{token}/placements``: one authoritative attempt."""

from __future__ import annotations

from fastapi import APIRouter, Path, Request, Response

from server.deps import CtxDep, client_address
from server.errors import ErrorOut
from server.schemas import PlacementIn, PlacementOut
from server.services.placements import place

router = APIRouter(prefix="/api/sessions", tags=["participant"])


@router.post("/{token}/placements", response_model=PlacementOut, responses={
    404: {"model": ErrorOut}, 409: {"model": ErrorOut}, 422: {"model": ErrorOut}, 429: {"model": ErrorOut},
    503: {"model": ErrorOut}})
def create_placement(body: PlacementIn, ctx: CtxDep, request: Request,
                     token: str = Path(max_length=200)) -> Response:
    # a plain def: FastAPI runs it in a worker thread, which then waits on the process pool,
    # so neither the database nor the simulation ever blocks the event loop. The answer is written here, not by
    # FastAPI from PlacementOut (which documents it): validating and encoding the run's thousands of floats
    # again cost more of the server's CPU than the rest of the request
    return Response(place(ctx, token, body, client_address(request)).json(), media_type="application/json")
