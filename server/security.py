"""Security headers on every response (pages, static files, API answers and errors alike).

The pages load only what the app itself serves: scripts, styles, images and requests from the same origin,
no inline script or style attribute, nothing from another host. The one exception is where a form may be
sent: the MTurk "Submit the HIT" form posts to MTurk's own origins (``server.services.views.MTURK_HOSTS``).
No page may be framed (clickjacking), no response sniffed as another type, no participant's URL (it carries
their recruiter id) sent on as a referrer; API answers, which carry session state and experimenter data,
are never stored by a browser or proxy cache.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.services.views import MTURK_HOSTS

CSP = "; ".join([
    "default-src 'self'",
    "script-src 'self'",
    "style-src 'self'",
    "img-src 'self' data:",  # data: only for the empty favicon the pages declare
    "connect-src 'self'",
    "font-src 'self'",
    "object-src 'none'",
    "base-uri 'none'",
    "frame-ancestors 'none'",
    "form-action 'self' " + " ".join(f"https://{host}" for host in MTURK_HOSTS),
])
# the interactive API docs (VTLAB_API_DOCS, off by default) are FastAPI's Swagger UI, which loads from jsDelivr
# and starts with an inline script: their page alone gets this policy
DOCS_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; "
            "style-src 'self' https://cdn.jsdelivr.net; img-src 'self' data: https://fastapi.tiangolo.com; "
            "connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'")
DOCS_PATHS = ("/docs", "/docs/oauth2-redirect")

HEADERS = {
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Cross-Origin-Opener-Policy": "same-origin",
    "Cross-Origin-Resource-Policy": "same-origin",
    "Permissions-Policy": "camera=(), microphone=(), geolocation=(), payment=(), usb=()",
}


def headers_for(path: str) -> dict[str, str]:
    """The security headers of a response to ``path``."""
    out = {"Content-Security-Policy": DOCS_CSP if path in DOCS_PATHS else CSP, **HEADERS}
    if path.startswith("/api/"):
        out["Cache-Control"] = "no-store"
    return out


def _raw(headers: dict[str, str]) -> list[tuple[bytes, bytes]]:
    return [(name.lower().encode("latin-1"), value.encode("latin-1")) for name, value in headers.items()]


# encoded once: every response of every request carries them (MutableHeaders set them one by one, each a scan of
# the response's headers, a measurable part of a small answer's CPU)
_RAW_API, _RAW_PAGE, _RAW_DOCS = (_raw(headers_for(p)) for p in ("/api/", "/", DOCS_PATHS[0]))
_NAMES = {id(raw): frozenset(name for name, _ in raw) for raw in (_RAW_API, _RAW_PAGE, _RAW_DOCS)}


def raw_headers_for(path: str) -> list[tuple[bytes, bytes]]:
    """``headers_for(path)``, encoded as ASGI headers."""
    if path.startswith("/api/"):
        return _RAW_API
    return _RAW_DOCS if path in DOCS_PATHS else _RAW_PAGE


class SecurityHeaders:
    """ASGI middleware adding the headers above; the outermost layer, so errors get them too."""

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        ours = raw_headers_for(scope.get("path", ""))
        names = _NAMES[id(ours)]

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                # ours replace any of the same name the app set (ASGI header names are lower case)
                message["headers"] = [h for h in message.get("headers", ()) if h[0].lower() not in names] + ours
            await send(message)

        await self.app(scope, receive, with_headers)
