"""Pages and static files: served when they exist, a helpful page when they do not."""

from __future__ import annotations

from server.main import create_app
from tests.server.conftest import TestClient, make_settings


def test_pages_and_static(db_url, sample_dir, experiment, simulator, tmp_path) -> None:
    from server.db import upgrade

    upgrade(db_url)
    static = tmp_path / "static"
    static.mkdir()
    settings = make_settings(db_url, sample_dir, static_dir=static)
    with TestClient(create_app(settings, experiment=experiment, simulator=simulator)) as c:
        r = c.get("/")
        assert r.status_code == 200 and "static/index.html" in r.text
    (static / "index.html").write_text("<!doctype html><title>participant</title>", encoding="utf-8")
    (static / "admin.html").write_text("<!doctype html><title>dashboard</title>", encoding="utf-8")
    (static / "app.js").write_text("export const x = 1;", encoding="utf-8")
    with TestClient(create_app(settings, experiment=experiment, simulator=simulator)) as c:
        assert "participant" in c.get("/?PROLIFIC_PID=abc").text
        assert "dashboard" in c.get("/admin").text
        js = c.get("/static/app.js")
        assert js.status_code == 200 and "javascript" in js.headers["content-type"]
        assert c.get("/static/missing.js").json()["error"]["code"] == "not_found"
        assert c.get("/api/health").json()["status"] == "ok"
