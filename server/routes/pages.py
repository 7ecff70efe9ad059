"""The browser pages: ``/`` (participant), ``/admin`` (dashboard); ``static/`` is mounted at ``/static``."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import FileResponse, HTMLResponse, Response

from server.deps import CtxDep

router = APIRouter(include_in_schema=False)

_MISSING = """<!doctype html><meta charset="utf-8"><title>vtlab</title>
<p>The vtlab server is running, but <code>{file}</code> does not exist yet. The API is described in
docs/api.md and, machine-readably, at <a href="/openapi.json">/openapi.json</a>.</p>"""


def _page(ctx: CtxDep, name: str) -> Response:
    path = ctx.settings.static_dir / name
    if path.is_file():
        return FileResponse(path, media_type="text/html", headers={"Cache-Control": "no-cache"})
    return HTMLResponse(_MISSING.format(file=f"static/{name}"))


@router.get("/")
def participant_page(ctx: CtxDep) -> Response:
    return _page(ctx, "index.html")


@router.get("/admin")
def admin_page(ctx: CtxDep) -> Response:
    return _page(ctx, "admin.html")
