"""The one JSON error shape, the exception that carries it, and the handlers that produce it everywhere.

    {"error": {"code": "too_early", "message": "...", "detail": {...}}}

``ApiError`` is raised by services and routes; Starlette's HTTP errors, request validation errors, oversized
bodies, a simulation that failed inside the engine (``game.errors.SimulationError``: logged, nothing recorded) and
any unexpected exception are all turned into the same shape (tests check every one).
"""

from __future__ import annotations

import codecs
import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from sqlalchemy.exc import DBAPIError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from game.errors import SimulationError

log = logging.getLogger("vtlab.server")

_HTTP_CODES = {400: "bad_request", 401: "unauthorized", 404: "not_found", 405: "method_not_allowed", 413: "body_too_large"}


class ApiError(Exception):
    """An error answered to the client: HTTP status, stable code, human message, machine detail."""

    def __init__(self, status: int, code: str, message: str, detail: dict[str, Any] | None = None):
        super().__init__(message)
        self.status = status
        self.code = code
        self.message = message
        self.detail = detail or {}


class ErrorBody(BaseModel):
    code: str
    message: str
    detail: dict[str, Any] = {}


class ErrorOut(BaseModel):
    """The body of every error response."""

    error: ErrorBody


def error_response(status: int, code: str, message: str, detail: dict[str, Any] | None = None,
                   headers: dict[str, str] | None = None) -> JSONResponse:
    body = {"error": {"code": code, "message": message, "detail": detail or {}}}
    return JSONResponse(body, status_code=status, headers=headers)


def _field(loc: tuple[Any, ...] | list[Any]) -> str:
    return ".".join(str(p) for p in loc)


def _validation_message(errors: list[dict[str, Any]]) -> tuple[str, list[dict[str, str]]]:
    items = [{"field": _field(e.get("loc", ())), "problem": str(e.get("msg", "invalid")).removeprefix("Value error, ")}
             for e in errors]
    first = items[0] if items else {"field": "body", "problem": "invalid"}
    more = f" (and {len(items) - 1} more)" if len(items) > 1 else ""
    return f"{first['field']}: {first['problem']}{more}", items


def install_error_handlers(app: FastAPI) -> None:
    """Make every error of ``app`` use the one shape."""

    @app.exception_handler(ApiError)
    async def _api(request: Request, exc: ApiError) -> JSONResponse:
        headers = None
        if exc.status == 401:
            headers = {"WWW-Authenticate": "Bearer"}
        if exc.status == 429 and "retry_after_ms" in exc.detail:
            headers = {"Retry-After": str(max(1, round(exc.detail["retry_after_ms"] / 1000)))}
        return error_response(exc.status, exc.code, exc.message, exc.detail, headers)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        if isinstance(exc.__cause__, _TooLarge):  # FastAPI wraps errors while reading the body in a 400
            return error_response(413, "body_too_large", str(exc.__cause__), {"limit": exc.__cause__.limit})
        if exc.status_code == 400 and isinstance(exc.__cause__, ValueError):
            # what json.loads raises besides JSONDecodeError: invalid UTF-8, a number too long to convert
            return error_response(400, "invalid_json", f"the request body is not valid UTF-8 JSON: {exc.__cause__}", {})
        code = _HTTP_CODES.get(exc.status_code, "http_error")
        message = str(exc.detail) if exc.detail else code.replace("_", " ")
        if exc.status_code == 404:
            message = f"no such endpoint: {request.method} {request.url.path}"
        elif exc.status_code == 405:
            message = f"{request.method} is not allowed on {request.url.path}"
        return error_response(exc.status_code, code, message, {}, getattr(exc, "headers", None))

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = list(exc.errors())
        if any(e.get("type") == "json_invalid" for e in errors):
            return error_response(400, "invalid_json", "the request body is not valid JSON", {})
        message, items = _validation_message(errors)
        return error_response(422, "validation_error", message, {"errors": items})

    @app.exception_handler(PoolTimeout)
    async def _pool(request: Request, exc: PoolTimeout) -> JSONResponse:
        log.warning("no free database connection for %s %s: %s", request.method, request.url.path, exc)
        return error_response(503, "database_busy", "the server is busy (no free database connection); retry in a "
                              "moment", {"retry_after_ms": 1000}, {"Retry-After": "1"})

    @app.exception_handler(DBAPIError)
    async def _database(request: Request, exc: DBAPIError) -> JSONResponse:
        if exc.connection_invalidated:  # the connection broke (a database restart): the pool has been renewed
            log.warning("database connection lost on %s %s: %s", request.method, request.url.path, exc.orig)
            return error_response(503, "database_unavailable", "the database connection was lost; retry in a moment",
                                  {"retry_after_ms": 1000}, {"Retry-After": "1"})
        return await _unexpected(request, exc)

    @app.exception_handler(SimulationError)
    async def _simulation(request: Request, exc: SimulationError) -> JSONResponse:
        log.error("simulation failed on %s %s: %s", request.method, request.url.path, exc)
        return error_response(500, "simulation_failed",
                              "the simulation failed inside the physics engine; nothing was recorded", {})

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        from server.security import headers_for  # this handler runs outside every middleware

        log.exception("unexpected error on %s %s", request.method, request.url.path)
        return error_response(500, "internal_error", "an unexpected server error; nothing was recorded twice", {},
                              headers_for(request.url.path))


class BodyLimit:
    """ASGI middleware refusing request bodies over ``limit`` bytes with 413 (declared or streamed), and bodies
    that are not UTF-8 with 400 ``invalid_json`` (every body of the API is JSON, which is UTF-8; Python's JSON
    parser would otherwise let UTF-8-encoded surrogates through)."""

    def __init__(self, app: ASGIApp, limit: int):
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope.get("headers") or []).get(b"content-length")
        if declared is not None and (not declared.isdigit() or int(declared) > self.limit):
            await self._refuse(scope, receive, send)
            return
        seen = 0
        utf8 = codecs.getincrementaldecoder("utf-8")("strict")

        async def limited() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                chunk = message.get("body", b"")
                seen += len(chunk)
                if seen > self.limit:
                    raise _TooLarge(self.limit)
                utf8.decode(chunk, final=not message.get("more_body", False))  # UnicodeDecodeError if not UTF-8
            return message

        try:
            await self.app(scope, limited, send)
        except _TooLarge:
            await self._refuse(scope, receive, send)
        except UnicodeDecodeError as exc:
            await error_response(400, "invalid_json", f"the request body is not valid UTF-8 JSON: {exc}",
                                 {})(scope, receive, send)

    async def _refuse(self, scope: Scope, receive: Receive, send: Send) -> None:
        response = error_response(413, "body_too_large", f"the request body is over the limit of {self.limit} bytes",
                                  {"limit": self.limit})
        await response(scope, receive, send)


class _TooLarge(Exception):
    def __init__(self, limit: int):
        super().__init__(f"the request body is over the limit of {limit} bytes")
        self.limit = limit
