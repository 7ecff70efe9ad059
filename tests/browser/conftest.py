"""Fixtures for the browser tests: Debian's Chromium driven by Playwright, and a real `vtlab serve`.

The browser is never downloaded: Playwright drives /usr/bin/chromium (`apt-get install -y chromium`).
Locally a missing Chromium skips the browser tests; in CI (CI=true) it fails them, so a broken
install cannot pass as green.
"""

from __future__ import annotations

import json
import os
import secrets
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from game.level import write_level
from tests.browser import levels

CHROMIUM = Path("/usr/bin/chromium")
ROOT = Path(__file__).resolve().parents[2]
SCREENSHOTS = ROOT / "artifacts" / "screenshots"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
TIME_LIMIT_S = 15.0


def _unavailable(why: str) -> None:
    if os.environ.get("CI") == "true":
        pytest.fail(f"{why}; CI must run the browser tests (.ci/run installs chromium)")
    pytest.skip(why)


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    """One headless Chromium for the whole session."""
    if not CHROMIUM.exists():
        _unavailable(f"{CHROMIUM} is missing (apt-get install -y chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("playwright is not installed (pip install playwright)")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Server:
    url: str
    token: str
    process: subprocess.Popen[bytes]
    log: Path

    def admin(self, path: str) -> bytes:
        req = urllib.request.Request(self.url + path, headers={"Authorization": f"Bearer {self.token}"})
        with urllib.request.urlopen(req, timeout=10) as resp:
            return bytes(resp.read())

    def admin_json(self, path: str) -> Any:
        return json.loads(self.admin(path))


def _experiment(folder: Path, time_limit_s: float = TIME_LIMIT_S, overrides: dict[str, Any] | None = None) -> Path:
    lv = folder / "levels"
    lv.mkdir()
    for level in [*levels.all_levels(), levels.pair_level()]:
        write_level(level, lv / f"{level.id}.json")
    exp = folder / "experiment.json"
    exp.write_text(
        json.dumps(
            {
                "id": "browser-test",
                "title": "Virtual Tools (browser test)",
                "consent": "This is a test of the browser client.\n\nBy continuing you agree to take part.",
                "instructions": "Get the red ball into the green goal. Choose a tool, then click in the scene.",
                "practice": "ui_practice",
                "levels": ["ui_drop", "ui_mixed"],
                "time_limit_s": time_limit_s,
                "completion_codes": {"completed": "BROWSER-OK", "declined": "BROWSER-NO"},
                "redirect_url": "https://example.invalid/complete?cc={code}",
                **(overrides or {}),
            }
        ),
        encoding="utf-8",
    )
    return exp


def start_server(folder: Path, time_limit_s: float = TIME_LIMIT_S, overrides: dict[str, Any] | None = None) -> Server:
    """`vtlab serve` as a real process on a free port, with a fresh SQLite database in `folder`; `overrides`
    replace fields of the browser-test experiment."""
    exp = _experiment(folder, time_limit_s, overrides)
    port = free_port()
    token = secrets.token_urlsafe(24)
    log = folder / "serve.log"
    env = {**os.environ, "VTLAB_ADMIN_TOKEN": token}
    cmd = [
        sys.executable,
        "-m",
        "vtlab.cli",
        "serve",
        "--database",
        f"sqlite:///{folder / 'vtlab.db'}",
        "--experiment",
        str(exp),
        "--levels",
        str(folder / "levels"),
        "--port",
        str(port),
        "--workers",
        "1",
    ]
    with log.open("wb") as out:
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while True:
        try:
            with urllib.request.urlopen(url + "/api/health", timeout=2):
                break
        except (urllib.error.URLError, ConnectionError, TimeoutError):
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                proc.wait()
                raise RuntimeError(f"vtlab serve did not start:\n{log.read_text(errors='replace')[-3000:]}") from None
            time.sleep(0.2)
    return Server(url, token, proc, log)


def stop_server(server: Server) -> None:
    server.process.terminate()
    try:
        server.process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        server.process.kill()
        server.process.wait()


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """One real `vtlab serve` for all browser tests (each test uses its own participant and session)."""
    try:
        srv = start_server(tmp_path_factory.mktemp("vtlab-serve"))
    except RuntimeError as exc:
        pytest.fail(str(exc))
    yield srv
    stop_server(srv)


@pytest.fixture
def page(browser: Any) -> Iterator[Any]:
    """A fresh browser context (own localStorage) and page, 1200x800."""
    context = browser.new_context(viewport={"width": 1200, "height": 800})
    p = context.new_page()
    refused = csp_violations(p)
    yield p
    context.close()
    assert not refused, f"the page broke its Content-Security-Policy: {refused}"


def csp_violations(page: Any) -> list[str]:
    """What the server's Content-Security-Policy blocks on ``page`` from now on (the app must need none of it)."""
    refused: list[str] = []
    page.on("console", lambda m: refused.append(m.text) if "Content Security Policy" in m.text else None)
    return refused


def screenshot(page: Any, name: str) -> None:
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SCREENSHOTS / f"{name}.png"))
