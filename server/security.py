"""Security headers on every response (pages, static files, API answers and errors alike).

The pages load only what the app itself serves: scripts, styles, images and requests from the same origin,
no inline script or style attribute, nothing from another host. The one exception is where a form may be
sent: the MTurk "Submit the HIT" form posts to MTurk's own origins (``server.services.views.MTURK_HOSTS``).
No page may be framed (clickjacking), no response sniffed as another type, no participant's URL (it carries
their recruiter id) sent on as a referrer; API answers, which carry session state and experimenter data,
are never stored by a browser or proxy cache.
"""

from __future__ import annotations

from starlette.datastructures import MutableHeaders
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


class SecurityHeaders:
    """ASGI middleware adding the headers above; the outermost layer, so errors get them too."""

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path: str = scope.get("path", "")

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                for name, value in headers_for(path).items():
                    headers[name] = value
            await send(message)

        await self.app(scope, receive, with_headers)
