"""The browser client under harder conditions: lost connections, touch, 200 % zoom, keyboard only."""

from __future__ import annotations

import csv
import io
import json
from typing import Any

import pytest

from tests.browser import levels
from tests.browser.conftest import Server, screenshot
from tests.browser.test_participant_flow import SCENE, TO_PAGE, click_world, state, wait_mode

pytestmark = pytest.mark.browser


def start_practice(page: Any, server: Server, pid: str) -> None:
    page.goto(f"{server.url}/?PROLIFIC_PID={pid}&STUDY_ID=study-1&SESSION_ID={pid}")
    page.click("#consent-agree")
    page.click("#instructions-done")
    page.wait_for_selector("#screen-game:not([hidden])")


def attempts_of(server: Server, session_id: str) -> list[dict[str, str]]:
    data = server.admin("/api/admin/export/attempts.csv").decode()
    return [r for r in csv.DictReader(io.StringIO(data)) if r["ID"] == session_id]


def test_a_lost_answer_is_retried_with_the_same_attempt_id_and_recorded_once(server: Server, page: Any) -> None:
    start_practice(page, server, "lost-1")
    bodies: list[dict[str, Any]] = []
    lost = {"n": 0}

    def flaky(route: Any) -> None:
        bodies.append(json.loads(route.request.post_data))
        if lost["n"] == 0:
            lost["n"] += 1
            route.abort("connectionfailed")  # never reached the server
        elif lost["n"] == 1:
            lost["n"] += 1
            route.fetch()  # reached the server and was recorded; the answer is lost on the way back
            route.abort("connectionreset")
        else:
            route.continue_()

    page.route("**/placements", flaky)
    sol = levels.practice_level().solutions[0]
    page.click(f"button.tool[data-tool={sol.tool}]")
    click_world(page, sol.x, sol.y)
    page.wait_for_selector("#connection:not([hidden])", timeout=10000)
    screenshot(page, "12-connection-lost")
    wait_mode(page, "shown")
    assert page.is_hidden("#connection")
    assert "Solved" in page.text_content("[data-role=status]")
    assert len(bodies) == 3
    assert len({b["attempt_id"] for b in bodies}) == 1, "every try carries the same attempt id"
    assert len(attempts_of(server, state(server, page)["session_id"])) == 1, "recorded exactly once"


def test_a_placement_pending_at_reload_is_sent_again_not_lost(server: Server, page: Any) -> None:
    start_practice(page, server, "reload-1")
    page.route("**/placements", lambda route: route.abort("connectionfailed"))
    sol = levels.practice_level().solutions[0]
    page.click(f"button.tool[data-tool={sol.tool}]")
    click_world(page, sol.x, sol.y)
    page.wait_for_selector("#connection:not([hidden])", timeout=10000)
    pending = json.loads(page.evaluate("localStorage.getItem('vtlab.pendingPlacement')"))
    page.unroute("**/placements")
    page.reload()
    page.wait_for_selector("#screen-game:not([hidden])")
    wait_mode(page, "shown")
    assert "Solved" in page.text_content("[data-role=status]")
    rows = attempts_of(server, state(server, page)["session_id"])
    assert [r["attempt_id"] for r in rows] == [pending["placement"]["attempt_id"]]
    assert page.evaluate("localStorage.getItem('vtlab.pendingPlacement')") is None


def test_touch_at_200_percent_zoom_with_the_keyboard(browser: Any, server: Server) -> None:
    # 200 % zoom of a 1280x800 window = 640x400 CSS pixels at device pixel ratio 2
    ctx = browser.new_context(
        viewport={"width": 640, "height": 400}, device_scale_factor=2, has_touch=True, is_mobile=True
    )
    try:
        page = ctx.new_page()
        page.goto(f"{server.url}/?PROLIFIC_PID=touch-1&STUDY_ID=study-1&SESSION_ID=touch-1")
        page.wait_for_selector("#screen-consent:not([hidden])")
        # keyboard only: Tab to the consent button, Enter; then the instructions' button
        page.keyboard.press("Tab")
        assert page.evaluate("document.activeElement.id") == "consent-agree"
        page.keyboard.press("Enter")
        page.wait_for_selector("#screen-instructions:not([hidden])")
        page.focus("#instructions-done")
        page.keyboard.press("Enter")
        page.wait_for_selector("#screen-game:not([hidden])")
        # every control is a focusable button, in reading order; disabled ones (Reset before a placement,
        # Next before the level is solved or over) are skipped
        page.focus("button.tool[data-tool=obj1]")
        page.keyboard.press("Enter")
        assert page.get_attribute("button.tool[data-tool=obj1]", "aria-pressed") == "true"
        order = []
        for _ in range(2):
            page.keyboard.press("Tab")
            order.append(page.evaluate("document.activeElement.dataset.tool || document.activeElement.dataset.role"))
        assert order == ["obj2", "obj3"], order
        page.focus("button.tool[data-tool=obj2]")
        page.keyboard.press("Enter")
        page.focus("button.tool[data-tool=obj1]")
        page.keyboard.press("Enter")  # back to the bar, obj2 deselected
        assert page.get_attribute("button.tool[data-tool=obj2]", "aria-pressed") == "false"

        # the layout fits: no horizontal scrolling, the scene keeps its aspect ratio, drawn sharp at DPR 2
        assert page.evaluate("document.documentElement.scrollWidth <= window.innerWidth")
        size = page.evaluate(
            "(() => { const c = document.querySelector('canvas.scene');"
            " return [c.clientWidth, c.clientHeight, c.width, c.height]; })()"
        )
        assert size[0] == size[1] and size[2] == 2 * size[0], size
        screenshot(page, "13-zoom-200")

        # the keyboard places a tool too: arrows move the ghost from the centre, Enter places, Enter on Reset resets
        tool, fx, fy = levels.FAILING_PLACEMENT
        page.focus(f"button.tool[data-tool={tool}]")
        page.keyboard.press("Enter")
        page.focus(SCENE)
        for key, n in (("ArrowRight", round((fx - 300) / 10)), ("ArrowDown", round((300 - fy) / 10))):
            for _ in range(n):
                page.keyboard.press(key)
        assert "can go here" in page.text_content("[data-role=status]")
        page.keyboard.press("Enter")
        wait_mode(page, "playing")
        page.focus("[data-role=reset]")
        page.keyboard.press("Enter")
        wait_mode(page, "ready")
        page.focus("button.tool[data-tool=obj1]")
        page.keyboard.press("Enter")

        # a tap places the tool
        sol = levels.practice_level().solutions[0]
        px, py = page.evaluate(TO_PAGE, [sol.x, sol.y])
        page.touchscreen.tap(px, py)
        wait_mode(page, "shown")
        assert "Solved" in page.text_content("[data-role=status]")
        first, row = sorted(attempts_of(server, state(server, page)["session_id"]), key=lambda r: int(r["AttemptNum"]))
        assert (first["Tool"], float(first["PosX"]), float(first["PosY"])) == (tool, fx, fy), "keyboard steps are exact"
        # one CSS pixel is 600/size world units at this zoom
        tol = 1.5 * 600 / size[0]
        assert abs(float(row["PosX"]) - sol.x) <= tol and abs(float(row["PosY"]) - sol.y) <= tol, row
        page.focus("[data-role=reset]")
        page.keyboard.press("Tab")
        assert page.evaluate("document.activeElement.dataset.role") == "next", "Next is reachable once allowed"
        screenshot(page, "14-zoom-200-solved")
        assert page.get_attribute(SCENE, "data-ghost") == "none"
    finally:
        ctx.close()


def test_refusals_are_plain_pages(browser: Any, server: Server) -> None:
    """A second session for the same recruiter id, and an MTurk preview, get a clear page and no session."""
    for query, expected in (
        ("PROLIFIC_PID=twice-1&STUDY_ID=s&SESSION_ID=a", None),
        ("PROLIFIC_PID=twice-1&STUDY_ID=s&SESSION_ID=b", "already taken part"),
        ("assignmentId=ASSIGNMENT_ID_NOT_AVAILABLE&hitId=h1&workerId=w1", "accept the HIT"),
    ):
        ctx = browser.new_context()  # a new browser: no stored session token
        try:
            page = ctx.new_page()
            page.goto(f"{server.url}/?{query}")
            if expected is None:
                page.wait_for_selector("#screen-consent:not([hidden])")
                continue
            page.wait_for_selector("#screen-message:not([hidden])")
            assert expected in page.text_content("#message-text")
            assert page.evaluate("localStorage.getItem('vtlab.token')") is None
            screenshot(page, "15-refused" if "PROLIFIC" in query else "16-mturk-preview")
        finally:
            ctx.close()
