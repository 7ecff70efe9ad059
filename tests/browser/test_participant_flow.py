"""A whole participant run in headless Chromium against a real `vtlab serve`, checked in the database.

consent -> instructions -> practice (solved) -> two trials in the server's random order: ui_drop solved
with its reference solution by clicking on the canvas; ui_mixed with an illegal click (shown, recorded
as nothing), a failed attempt and a reset, a reload (same remaining time), the dashboard showing the
session in progress, and the move-on rule (Next refused until the shortened limit has passed) ->
debrief with the completion code. Then the attempts export holds exactly those three attempts.
"""

from __future__ import annotations

import csv
import io
import json
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest

from game.legality import check_placement
from tests.browser import levels
from tests.browser.conftest import TIME_LIMIT_S, Server, csp_violations, screenshot

pytestmark = pytest.mark.browser

SCENE = "canvas.scene"
# JS: world point -> page (CSS) point on the scene canvas's content box (inside its border)
TO_PAGE = """([x, y]) => {
  const c = document.querySelector('canvas.scene');
  const r = c.getBoundingClientRect();
  return [r.left + c.clientLeft + x * c.clientWidth / 600, r.top + c.clientTop + (600 - y) * c.clientHeight / 600];
}"""


def state(server: Server, page: Any) -> dict[str, Any]:
    token = page.evaluate("localStorage.getItem('vtlab.token')")
    with urllib.request.urlopen(f"{server.url}/api/sessions/{token}", timeout=10) as resp:
        return dict(json.loads(resp.read()))


def click_world(page: Any, x: float, y: float) -> None:
    px, py = page.evaluate(TO_PAGE, [x, y])
    page.mouse.move(px, py)
    page.mouse.click(px, py)


def hover_world(page: Any, x: float, y: float) -> None:
    px, py = page.evaluate(TO_PAGE, [x, y])
    page.mouse.move(px - 5, py)
    page.mouse.move(px, py)


def wait_mode(page: Any, mode: str, timeout_s: float = 30) -> None:
    # predicates are functions, not expressions: the page's CSP forbids the eval Playwright polls an expression with
    page.wait_for_function(f"() => document.querySelector('{SCENE}').dataset.mode === '{mode}'",
                           timeout=timeout_s * 1000)


def solve(page: Any, level_id: str) -> float:
    """Place the level's reference solution by clicking; returns the level time of the click (s, test clock)."""
    sol = {lv.id: lv for lv in levels.all_levels()}[level_id].solutions[0]
    page.click(f"button.tool[data-tool={sol.tool}]")
    hover_world(page, sol.x, sol.y)
    assert page.get_attribute(SCENE, "data-ghost") == "legal"
    click_world(page, sol.x, sol.y)
    clicked = time.monotonic()
    wait_mode(page, "shown")
    assert "Solved" in page.text_content("[data-role=status]")
    assert page.is_enabled("[data-role=next]")
    return clicked


def next_level(page: Any, title: str) -> None:
    page.click("[data-role=next]")
    page.wait_for_function(
        f"() => (document.querySelector('[data-role=title]').textContent.startsWith({json.dumps(title)}))"
        " || !document.querySelector('#screen-debrief').hidden"
    )


def remaining_ms(page: Any) -> int:
    return int(page.get_attribute("[data-role=timer]", "data-remaining-ms"))


def check_dashboard(browser: Any, server: Server, session_id: str) -> None:
    """The experimenter's dashboard lists the session, in the trials phase, while it is in progress."""
    ctx = browser.new_context(viewport={"width": 1200, "height": 800})
    try:
        admin = ctx.new_page()
        refused = csp_violations(admin)
        admin.goto(server.url + "/admin")
        admin.fill("#token", server.token)
        admin.click("#login button[type=submit]")
        row = f"#sessions tr[data-session-id='{session_id}'][data-phase='trials']"
        admin.wait_for_selector(row, timeout=10000)
        assert "e2e-1" in admin.text_content(row)
        screenshot(admin, "08-dashboard")
        # a logged attempt replays from the server's re-simulation, drawn on the dashboard's canvas
        admin.click(f"{row} button")
        admin.click("#detail [data-role=attempts] button:text('replay')")
        admin.wait_for_function(
            "() => document.querySelector('#replay-caption').textContent.includes(' at (')", timeout=10000)
        caption = admin.text_content("#replay-caption")
        assert caption and "Cannot" not in caption and "no replay endpoint" not in caption
        admin.wait_for_timeout(500)
        painted = admin.evaluate("""() => {
            const c = document.querySelector('#replay');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let tool = 0;  // the placed tool's purple (#9b2fce)
            for (let i = 0; i < d.length; i += 4) if (d[i] > 120 && d[i + 1] < 90 && d[i + 2] > 160) tool++;
            return tool; }""")
        assert painted > 100, "the replay canvas shows no pixels of the placed tool"
        screenshot(admin, "08b-dashboard-replay")
        admin.keyboard.press("Escape")  # the session's dialog closes; the page behind it is usable again
        assert not admin.is_visible("#detail")
        # the export buttons download with the token (a plain link could not carry it)
        with admin.expect_download() as download:
            admin.click("[data-export='attempts.csv']")
        header = Path(download.value.path()).read_text(encoding="utf-8").splitlines()[0]
        assert header.startswith("ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace")
        assert not refused, f"the dashboard broke its Content-Security-Policy: {refused}"
    finally:
        ctx.close()


def mixed_level_steps(page: Any, browser: Any, server: Server) -> float:
    """Illegal click, failed attempt + reset, reload, dashboard, move-on rule. Returns the failed click's time."""
    placements: list[str] = []
    page.on("request", lambda r: placements.append(r.url) if r.url.endswith("/placements") else None)
    before = len(state(server, page)["trial"]["attempts"])

    # an illegal placement: on the blue block. The ghost says so; nothing is sent or recorded.
    page.click("button.tool[data-tool=obj2]")
    hover_world(page, 145, 60)
    assert page.get_attribute(SCENE, "data-ghost") == "illegal"
    screenshot(page, "05-ghost-illegal")
    click_world(page, 145, 60)
    assert "cannot go there" in page.text_content("[data-role=status]")
    assert placements == []
    assert len(state(server, page)["trial"]["attempts"]) == before

    # a failed attempt, interrupted by Reset while the scene plays
    tool, x, y = levels.FAILING_PLACEMENT
    assert check_placement(levels.mixed_level(), tool, x, y).legal
    hover_world(page, x, y)
    assert page.get_attribute(SCENE, "data-ghost") == "legal"
    click_world(page, x, y)
    clicked = time.monotonic()
    wait_mode(page, "playing")
    screenshot(page, "06-playing")
    assert len(placements) == 1
    page.click("[data-role=reset]")
    wait_mode(page, "ready")
    assert not page.is_enabled("[data-role=next]"), "not solved and time left: no moving on"

    # the move-on rule on the server too: too early is refused with the time left
    token = page.evaluate("localStorage.getItem('vtlab.token')")
    trial_index = state(server, page)["trial"]["index"]
    refused = page.evaluate(
        """async ([token, index]) => {
      const r = await fetch(`/api/sessions/${token}/next`, {method: 'POST', headers: {'Content-Type': 'application/json'},
                            body: JSON.stringify({trial_index: index})});
      return [r.status, (await r.json()).error?.code];
    }""",
        [token, trial_index],
    )
    assert refused == [409, "too_early"]

    # a reload resumes the level with the same remaining time (server clock)
    left = remaining_ms(page)
    page.reload()
    page.wait_for_selector("#screen-game:not([hidden])")
    page.wait_for_function("() => document.querySelector('[data-role=timer]').dataset.remainingMs !== undefined")
    after = remaining_ms(page)
    # the client counts down from its last answer, so it may run a network latency behind the server
    assert -500 <= left - after < 3000, (left, after)
    screenshot(page, "07-after-reload")

    check_dashboard(browser, server, state(server, page)["session_id"])

    # the limit passes: Next becomes available without solving
    page.wait_for_function("() => !document.querySelector('[data-role=next]').disabled",
                           timeout=(TIME_LIMIT_S + 5) * 1000)
    assert "Time is up" in page.text_content("[data-role=status]")
    screenshot(page, "09-time-up")
    return clicked


def test_full_participant_run(browser: Any, server: Server, page: Any) -> None:
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    requested: list[str] = []
    page.on("request", lambda r: requested.append(r.url))
    page.goto(server.url + "/?PROLIFIC_PID=e2e-1&STUDY_ID=study-1&SESSION_ID=sess-1")
    page.wait_for_selector("#screen-consent:not([hidden])")
    screenshot(page, "01-consent")
    page.click("#consent-agree")
    page.wait_for_selector("#screen-instructions:not([hidden])")
    page.wait_for_timeout(1500)  # let the example animate
    screenshot(page, "02-instructions")
    page.click("#instructions-done")
    page.wait_for_selector("#screen-game:not([hidden])")
    assert page.text_content("[data-role=title]") == "Practice level"
    level_start = {"ui_practice": time.monotonic() - (TIME_LIMIT_S * 1000 - remaining_ms(page)) / 1000}
    screenshot(page, "03-practice")
    clicks = {"ui_practice": solve(page, "ui_practice")}
    screenshot(page, "04-practice-solved")

    for n in (1, 2):
        next_level(page, f"Level {n} of 2")
        current = state(server, page)["trial"]["level_id"]
        level_start[current] = time.monotonic() - (TIME_LIMIT_S * 1000 - remaining_ms(page)) / 1000
        if current == "ui_drop":
            clicks[current] = solve(page, current)
            screenshot(page, f"10-level{n}-solved")
        else:
            assert current == "ui_mixed"
            clicks[current] = mixed_level_steps(page, browser, server)
    page.click("[data-role=next]")
    page.wait_for_selector("#screen-debrief:not([hidden])")
    assert page.text_content("#completion-code") == "BROWSER-OK"
    assert page.get_attribute("#completion-link", "href") == "https://example.invalid/complete?cc=BROWSER-OK"
    screenshot(page, "11-debrief")
    assert errors == []
    foreign = [u for u in requested if not u.startswith(server.url) and not u.startswith(("data:", "blob:"))]
    assert foreign == [], "every asset and request is served by vtlab itself"

    # the database holds exactly the three attempts, with the positions clicked and plausible times
    session_id = state(server, page)["session_id"]
    rows = [
        r
        for r in csv.DictReader(io.StringIO(server.admin("/api/admin/export/attempts.csv").decode()))
        if r["ID"] == session_id
    ]
    assert [r["Trial"] for r in sorted(rows, key=lambda r: int(r["trial_index"]))][0] == "ui_practice"
    by_level = {r["Trial"]: r for r in rows}
    assert len(rows) == 3 and set(by_level) == {"ui_practice", "ui_drop", "ui_mixed"}
    expected = {
        lv.id: (lv.solutions[0].tool, lv.solutions[0].x, lv.solutions[0].y)
        for lv in (levels.practice_level(), levels.drop_level())
    }
    expected["ui_mixed"] = levels.FAILING_PLACEMENT
    for level_id, (tool, x, y) in expected.items():
        r = by_level[level_id]
        assert r["Tool"] == tool and r["AttemptNum"] == "0"
        assert abs(float(r["PosX"]) - x) <= 1.5 and abs(float(r["PosY"]) - y) <= 1.5, r
        solved = level_id != "ui_mixed"
        assert r["SuccessPlace"] == r["SuccessTrial"] == str(solved), r
        clicked_at_ms = (clicks[level_id] - level_start[level_id]) * 1000
        assert abs(float(r["Time"]) - clicked_at_ms) <= 1500, (level_id, r["Time"], clicked_at_ms)
        assert 0 <= int(r["server_elapsed_ms"]) <= TIME_LIMIT_S * 1000
    assert by_level["ui_practice"]["practice"] == "True"

    # paradata: the browser's facts on the session row, and the page's events (reset by the client, reload
    # logged by the server on resume, the illegal click reported by the client)
    sess = [
        r
        for r in csv.DictReader(io.StringIO(server.admin("/api/admin/export/sessions.csv").decode()))
        if r["ID"] == session_id
    ][0]
    assert "Chrome" in sess["user_agent"] and sess["window"] == "1200x800" and sess["timezone"], sess
    assert sess["completion_code"] == "BROWSER-OK" and sess["status"] == "completed"
    events = [
        r
        for r in csv.DictReader(io.StringIO(server.admin("/api/admin/export/events.csv").decode()))
        if r["ID"] == session_id
    ]
    types = [e["type"] for e in events]
    assert {"reset", "reload", "tool_select"} <= set(types), types
    illegal = [json.loads(e["data_json"]) for e in events if e["type"] == "other"]
    assert any(d.get("kind") == "illegal_click" for d in illegal), illegal
