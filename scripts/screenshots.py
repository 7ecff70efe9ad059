"""Regenerate the README's screenshots (docs/screenshots/*.png): `make screenshots`.

Starts `vtlab serve` with the demo experiment on a throw-away SQLite database, plays a small synthetic
study through the HTTP API (placements near the levels' reference solutions, with a seeded generator, so
the pictures are the same every time up to timing), then drives Debian's Chromium (never a downloaded one)
over the participant's page and the dashboard. The PNGs are reduced to a palette to stay small.
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from game.legality import check_placement  # noqa: E402
from game.level import Level, load_levels  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
PARTICIPANTS = 24
THINK_S = 3.0  # at most this long between two placements


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def serve(folder: Path, token: str) -> tuple[subprocess.Popen[bytes], str]:
    port = free_port()
    env = {**os.environ, "VTLAB_ADMIN_TOKEN": token, "VTLAB_PLACEMENT_RATE": "1000", "VTLAB_PLACEMENT_BURST": "1000"}
    log = (folder / "serve.log").open("wb")
    proc = subprocess.Popen([sys.executable, "-m", "vtlab.cli", "serve", "--database", f"sqlite:///{folder / 'db.sqlite'}",
                             "--port", str(port), "--workers", "1"], cwd=ROOT, env=env, stdout=log,
                            stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 90
    while True:
        try:
            with urllib.request.urlopen(url + "/api/health", timeout=2):
                return proc, url
        except (urllib.error.URLError, ConnectionError, TimeoutError):
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                raise SystemExit(f"vtlab serve did not start; see {folder / 'serve.log'}") from None
            time.sleep(0.3)


def call(url: str, method: str, path: str, body: Any = None) -> Any:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url + path, data=data, method=method, headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=60) as resp:
            return json.loads(resp.read())
    except urllib.error.HTTPError as err:
        return json.loads(err.read())


def near_solution(level: Level, rng: np.random.Generator, spread: float) -> tuple[str, float, float]:
    """A legal placement: a reference solution moved by a random offset (or, failing that, anywhere)."""
    for _ in range(200):
        if level.solutions and rng.random() < 0.8:
            sol = level.solutions[int(rng.integers(len(level.solutions)))]
            tool, x, y = sol.tool, sol.x + rng.normal(0, spread), sol.y + rng.normal(0, spread)
        else:
            tool = sorted(level.tools)[int(rng.integers(len(level.tools)))]
            x, y = rng.uniform(20, 580), rng.uniform(20, 580)
        if check_placement(level, tool, x, y).legal:
            return tool, round(float(x), 1), round(float(y), 1)
    raise RuntimeError(f"no legal placement found on {level.id}")


def participant(url: str, levels: dict[str, Level], i: int, seed: int) -> None:
    """One participant who tries each level a few times, a few seconds apart, getting closer, and moves on
    when they solve it (the server's clock times them, so they really wait)."""
    rng = np.random.default_rng([seed, i])
    token = call(url, "POST", "/api/sessions", {"params": {"PROLIFIC_PID": f"demo-{i:02d}", "STUDY_ID": "readme"}})[
        "token"]
    call(url, "POST", f"/api/sessions/{token}/consent", {"agree": True})
    call(url, "POST", f"/api/sessions/{token}/instructions", {})
    for _level_number in range(int(rng.integers(2, 6))):
        trial = call(url, "GET", f"/api/sessions/{token}")["trial"]
        level = levels[trial["level_id"]]
        started = time.monotonic()
        for n in range(int(rng.integers(2, 6))):
            time.sleep(float(rng.uniform(0.5, THINK_S)))
            tool, x, y = near_solution(level, rng, spread=60 / (n + 1))
            body = {"trial_index": trial["index"], "level_id": level.id, "tool": tool, "x": x, "y": y,
                    "client_time_ms": 1000.0 * (time.monotonic() - started), "attempt_id": secrets.token_hex(12)}
            if call(url, "POST", f"/api/sessions/{token}/placements", body).get("attempt", {}).get("outcome") == "solved":
                break
        if not call(url, "POST", f"/api/sessions/{token}/next", {"trial_index": trial["index"]}).get("phase"):
            return  # not solved and time left: this participant is still on the level


def play_study(url: str, levels: dict[str, Level], seed: int) -> None:
    """The participants, all at once (each waits between placements)."""
    with ThreadPoolExecutor(PARTICIPANTS) as pool:
        list(pool.map(lambda i: participant(url, levels, i, seed), range(PARTICIPANTS)))


def small_png(path: Path) -> None:
    img = Image.open(path).convert("RGB")
    img.quantize(colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(path, optimize=True)


def shoot(url: str, token: str, levels: dict[str, Level], out: Path) -> None:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        # the participant's page: the practice level with a tool chosen and its ghost under the pointer
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(f"{url}/?PROLIFIC_PID=readme-shot&STUDY_ID=readme")
        page.click("#consent-agree")
        page.click("#instructions-done")
        page.wait_for_selector("#screen-game:not([hidden])")
        sol = levels["Practice"].solutions[0]
        page.click(f"button.tool[data-tool={sol.tool}]")
        box = page.evaluate("(() => { const c = document.querySelector('canvas.scene'); const r = c.getBoundingClientRect();"
                            " return [r.left + c.clientLeft, r.top + c.clientTop, c.clientWidth]; })()")
        k = box[2] / 600
        page.mouse.move(box[0] + sol.x * k - 5, box[1] + (600 - sol.y) * k)
        page.mouse.move(box[0] + sol.x * k, box[1] + (600 - sol.y) * k)
        page.screenshot(path=str(out / "participant.png"))
        page.close()
        # a phone held sideways: the scene takes the height, the rest goes beside it
        phone = browser.new_context(viewport={"width": 667, "height": 375}, device_scale_factor=2, is_mobile=True,
                                    has_touch=True)
        page = phone.new_page()
        page.goto(f"{url}/?PROLIFIC_PID=readme-phone&STUDY_ID=readme")
        page.click("#consent-agree")
        page.click("#instructions-done")
        page.wait_for_selector("#screen-game:not([hidden])")
        page.wait_for_timeout(300)
        page.screenshot(path=str(out / "participant-phone.png"), scale="css")
        phone.close()
        # the dashboard: live sessions and the study, then one level's pictures
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.goto(url + "/admin")
        page.fill("#token", token)
        page.click("#login button[type=submit]")
        page.wait_for_function("document.querySelector('#dashboard').dataset.refreshed")
        page.locator("#live").screenshot(path=str(out / "dashboard-live.png"))
        page.locator("#study").screenshot(path=str(out / "dashboard-study.png"))
        # the model's predicted first placements beside the people's (computed once, a few seconds)
        page.click("#predict")
        page.wait_for_function("(JSON.parse(document.querySelector('#pic-model').dataset.drawn || '{}').n || 0) > 0",
                               timeout=300_000)
        page.locator("#levels .scenes").screenshot(path=str(out / "dashboard-level.png"))
        browser.close()
    for png in out.glob("*.png"):
        small_png(png)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "screenshots")
    ap.add_argument("--seed", type=int, default=14)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    levels = load_levels(ROOT / "levels")
    token = secrets.token_urlsafe(24)
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = serve(Path(tmp), token)
        try:
            play_study(url, levels, args.seed)
            shoot(url, token, levels, args.out)
        finally:
            proc.terminate()
            proc.wait(timeout=20)
    for png in sorted(args.out.glob("*.png")):
        print(f"{png.relative_to(ROOT)}  {png.stat().st_size // 1024} KiB")


if __name__ == "__main__":
    main()
