"""How smoothly and how soon the browser plays a placement, in headless Chromium against a real server.

    python benchmarks/browser_playback.py [--placements 3]

Starts `vtlab serve` (SQLite, one simulation worker) with the browser tests' levels, plays the practice
level in Debian's Chromium (/usr/bin/chromium) and places the reference solution and a failing placement
alternately, pressing Reset in between. For each placement it reports the round trip (click to answer,
including the authoritative simulation and the durable write), the display frames drawn per second of
replay and the replay's wall time per game second (1.0 = real time).

Headless Chromium paces requestAnimationFrame at 60 Hz, so ~60 frames/s is the ceiling here; a real
display at 120 Hz gets up to 120.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.browser import levels  # noqa: E402
from tests.browser.conftest import CHROMIUM, CHROMIUM_ARGS, start_server, stop_server  # noqa: E402
from tests.browser.test_participant_flow import click_world, wait_mode  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--placements", type=int, default=3, help="failing ones play 20 s each; the last one solves")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    server = start_server(Path(tempfile.mkdtemp(prefix="vtlab-bench-")), time_limit_s=600)
    rows = []
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1200, "height": 800})
            page.goto(f"{server.url}/?vtlab_kind=test")
            page.click("#consent-agree")
            page.click("#instructions-done")
            page.wait_for_selector("#screen-game:not([hidden])")
            sol = levels.practice_level().solutions[0]
            tool, fx, fy = levels.FAILING_PLACEMENT
            for i in range(args.placements):
                # failing placements first: a solved level takes no more
                last = i == args.placements - 1
                t, x, y = (sol.tool, sol.x, sol.y) if last else (tool, fx, fy)
                button = f"button.tool[data-tool={t}]"
                if page.get_attribute(button, "aria-pressed") != "true":  # a second click deselects
                    page.click(button)
                click_world(page, x, y + (i % 3))
                wait_mode(page, "shown", timeout_s=60)
                rows.append(json.loads(page.get_attribute("canvas.scene", "data-last-playback")))
                if not last:
                    page.click("[data-role=reset]")
                    wait_mode(page, "ready")
            browser.close()
    finally:
        stop_server(server)
    print(f"{'round trip ms':>14} {'frames/s':>9} {'wall s / game s':>16}")
    for r in rows:
        print(f"{r['round_trip_ms']:14.0f} {r['frames'] / r['wall_s']:9.1f} {r['wall_s'] / r['game_s']:16.3f}")
    rt = [r["round_trip_ms"] for r in rows]
    fps = [r["frames"] / r["wall_s"] for r in rows]
    print(f"median round trip {statistics.median(rt):.0f} ms, median {statistics.median(fps):.1f} frames/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
