"""FastAPI dependencies: the app context and the experimenter's bearer token."""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.context import AppContext
from server.errors import ApiError

_bearer = HTTPBearer(auto_error=False, description="the experimenter token (VTLAB_ADMIN_TOKEN)")


async def get_ctx(request: Request) -> AppContext:
    # async so FastAPI calls it on the event loop: a sync dependency costs every request an extra trip
    # through the thread pool (a wait for a free thread and for the GIL), for one attribute lookup
    ctx: AppContext = request.app.state.ctx
    return ctx


CtxDep = Annotated[AppContext, Depends(get_ctx)]


def require_admin(ctx: CtxDep, creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> None:
    """Refuse unless the request carries ``Authorization: Bearer <admin token>`` (compared in constant time)."""
    given = creds.credentials.encode("utf-8", "replace") if creds is not None else b""
    if not hmac.compare_digest(given, ctx.admin_token.encode("utf-8")):
        raise ApiError(401, "unauthorized", "experimenter endpoints need 'Authorization: Bearer <VTLAB_ADMIN_TOKEN>'")


AdminDep = Depends(require_admin)


def client_address(request: Request) -> str:
    """The client's address, for the per-address limits (behind a proxy, the address the server was told:
    ``vtlab serve`` trusts ``X-Forwarded-For`` from 127.0.0.1 only)."""
    return request.client.host if request.client is not None else "unknown"
