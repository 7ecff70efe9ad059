"""Security headers on every response, no-store on API answers, and no page loading anything from another host."""

from __future__ import annotations

import re

from server.main import create_app
from tests.server.conftest import TestClient, make_settings

MTURK = {"https://www.mturk.com", "https://workersandbox.mturk.com"}


def _directives(csp: str) -> dict[str, list[str]]:
    return {d.split()[0]: d.split()[1:] for d in (p.strip() for p in csp.split(";")) if d}


def assert_secure(r) -> None:
    h = r.headers
    assert h["X-Content-Type-Options"] == "nosniff" and h["X-Frame-Options"] == "DENY"
    assert h["Referrer-Policy"] == "no-referrer"
    csp = _directives(h["Content-Security-Policy"])
    assert csp["frame-ancestors"] == ["'none'"] and csp["object-src"] == ["'none'"]
    for name in ("default-src", "script-src", "style-src", "connect-src"):
        assert csp[name] == ["'self'"], name  # no inline code, no other host
    assert csp["img-src"] == ["'self'", "data:"]
    assert set(csp["form-action"]) == {"'self'"} | MTURK  # the HIT's submit form, nothing else
    assert not re.search(r"https?://", " ".join(v for k, vs in csp.items() if k != "form-action" for v in vs))


def test_every_kind_of_response_carries_the_headers(client) -> None:
    p = client.post("/api/sessions", json={})
    token = p.json()["token"]
    responses = {
        "page": client.get("/"),
        "dashboard": client.get("/admin"),
        "api": client.get("/api/experiment"),
        "state": client.get(f"/api/sessions/{token}"),
        "not found": client.get("/api/nothing"),
        "static missing": client.get("/static/nothing.js"),
        "validation": client.post("/api/sessions", json={"kind": 1}),
        "invalid json": client.post("/api/sessions", content=b"{", headers={"Content-Type": "application/json"}),
        "too large": client.post("/api/sessions", content=b"x" * 70_000, headers={"Content-Type": "application/json"}),
        "unauthorized": client.get("/api/admin/sessions"),
        "openapi": client.get("/openapi.json"),
    }
    for what, r in responses.items():
        assert r.status_code < 500, what
        assert_secure(r)
        if r.request.url.path.startswith("/api/"):
            assert r.headers["Cache-Control"] == "no-store", what


def test_experimenter_data_is_never_cached(client) -> None:
    from tests.server.conftest import auth

    for path in ("/api/admin/sessions", "/api/admin/stats", "/api/admin/export/attempts.csv",
                 "/api/admin/export/data.json", "/api/admin/export/dictionary.csv"):
        r = client.get(path, headers=auth())
        assert r.status_code == 200 and r.headers["Cache-Control"] == "no-store", path


def test_api_docs_are_off_by_default_and_say_where_they_load_from(db_url, sample_dir, experiment, simulator) -> None:
    from server.db import upgrade

    upgrade(db_url)
    with TestClient(create_app(make_settings(db_url, sample_dir), experiment=experiment, simulator=simulator)) as c:
        assert c.get("/docs").status_code == 404 and c.get("/redoc").status_code == 404
        assert c.get("/openapi.json").status_code == 200
    settings = make_settings(db_url, sample_dir, api_docs=True)
    with TestClient(create_app(settings, experiment=experiment, simulator=simulator)) as c:
        r = c.get("/docs")
        assert r.status_code == 200
        loaded = set(re.findall(r'(?:src|href)="(https?://[^/"]+)', r.text))
        csp = r.headers["Content-Security-Policy"]
        assert loaded and all(host in csp for host in loaded)  # only what the docs page itself declares


def test_the_headers_replace_the_apps_own_and_are_sent_once(db_url, sample_dir, experiment, simulator,
                                                            tmp_path) -> None:
    """A page keeps its own Cache-Control (no-cache); an API answer's is no-store; no header twice."""
    static = tmp_path / "static"
    static.mkdir()
    (static / "index.html").write_text("<!doctype html><title>t</title>", encoding="utf-8")
    settings = make_settings(db_url, sample_dir, static_dir=static)
    with TestClient(create_app(settings, experiment=experiment, simulator=simulator)) as client:
        for path, cache in (("/", "no-cache"), ("/api/experiment", "no-store")):
            r = client.get(path)
            assert r.status_code == 200, path
            assert r.headers.get_list("Cache-Control") == [cache], path
            names = [name.lower() for name, _ in r.headers.multi_items()]
            assert len(names) == len(set(names)), path
            assert_secure(r)
