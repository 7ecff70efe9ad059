"""The level screen as a participant meets it: sizes, the time-up state, when the outcome shows, reloads,
failing runs, colours, the debrief's buttons and the connection banner (issue 14, items 1-8)."""

from __future__ import annotations

import colorsys
import json
import time
from collections.abc import Iterator
from typing import Any

import pytest

from game.simulate import Placement, simulate
from tests.browser import levels
from tests.browser.conftest import Server, screenshot, start_server, stop_server
from tests.browser.test_participant_flow import SCENE, TO_PAGE, click_world, wait_mode

pytestmark = pytest.mark.browser

QUICK_LIMIT_S = 3.0
# JS: the [r, g, b] of the scene canvas's pixel under a world point
PIXEL = """([x, y]) => {
  const c = document.querySelector('canvas.scene');
  const k = c.width / 600;
  const d = c.getContext('2d').getImageData(Math.round(x * k), Math.round((600 - y) * k), 1, 1).data;
  return [d[0], d[1], d[2]];
}"""
RECT = "(sel) => { const r = document.querySelector(sel).getBoundingClientRect();" \
    " return {left: r.left, top: r.top, right: r.right, bottom: r.bottom, width: r.width, height: r.height}; }"


@pytest.fixture(scope="module")
def quick_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server whose levels last QUICK_LIMIT_S, for what happens when the time is up."""
    srv = start_server(tmp_path_factory.mktemp("vtlab-quick"), time_limit_s=QUICK_LIMIT_S)
    yield srv
    stop_server(srv)


def begin(page: Any, server: Server, pid: str) -> None:
    page.goto(f"{server.url}/?PROLIFIC_PID={pid}&STUDY_ID=study-1&SESSION_ID={pid}")
    page.click("#consent-agree")
    page.click("#instructions-done")
    page.wait_for_selector("#screen-game:not([hidden])")


def reload_game(page: Any) -> None:
    page.reload()
    page.wait_for_selector("#screen-game:not([hidden])")


def hue(rgb: list[int]) -> float:
    return 360 * colorsys.rgb_to_hsv(*(c / 255 for c in rgb))[0]


def is_red(rgb: list[int]) -> bool:
    return rgb[0] > 180 and rgb[1] < 90 and rgb[2] < 90


def final_poses(level_id: str, tool: str, x: float, y: float) -> dict[str, tuple[float, float, float]]:
    """Where every body ends up, from the engine itself (the page must show this after a reload)."""
    level = {lv.id: lv for lv in levels.all_levels()}[level_id]
    traj = simulate(level, Placement(tool, x, y)).trajectory
    assert traj is not None
    return {name: frames[-1] for name, frames in traj.poses.items()}


@pytest.mark.parametrize(
    ("width", "height", "name"),
    [(640, 400, "zoom-200"), (667, 375, "phone-landscape")],
)
def test_short_windows_draw_the_scene_as_large_as_fits(browser: Any, server: Server, width: int, height: int,
                                                       name: str) -> None:
    """200 % zoom of 1280x800, and a phone held sideways: the scene takes the window's height (it was 200 and
    175 CSS px), the tools stay tappable, and the timer, status and buttons stay on the screen."""
    ctx = browser.new_context(viewport={"width": width, "height": height}, device_scale_factor=2, is_mobile=True,
                              has_touch=True)
    try:
        page = ctx.new_page()
        begin(page, server, f"fit-{name}")
        page.wait_for_timeout(200)
        scene = page.evaluate(RECT, SCENE)
        assert scene["height"] >= height - 40, (scene, "the largest scene that fits the window's height")
        assert scene["width"] == scene["height"]
        assert scene["bottom"] <= height and scene["right"] <= width
        assert page.evaluate("document.documentElement.scrollWidth") <= width
        assert page.evaluate("document.documentElement.scrollHeight") <= height, "nothing to scroll to"
        for tool in ("obj1", "obj2", "obj3"):
            box = page.evaluate(RECT, f"button.tool[data-tool={tool}]")
            assert box["width"] >= 44 and box["height"] >= 44, (tool, box)
        for sel in ("[data-role=timer]", "[data-role=status]", "[data-role=reset]", "[data-role=next]"):
            r = page.evaluate(RECT, sel)
            assert 0 <= r["top"] and r["bottom"] <= height and r["right"] <= width, (sel, r)
            assert r["left"] >= scene["right"], f"{sel} beside the scene, not over it"
        # the drawing is sharp: the backing store follows the device pixel ratio
        assert page.evaluate("document.querySelector('canvas.scene').width") == round(2 * scene["width"] - 4)
        # and it still plays: a tap on the reference solution solves the practice level
        sol = levels.practice_level().solutions[0]
        page.tap(f"button.tool[data-tool={sol.tool}]")
        px, py = page.evaluate(TO_PAGE, [sol.x, sol.y])
        page.touchscreen.tap(px, py)
        wait_mode(page, "shown")
        assert "Solved" in page.text_content("[data-role=status]")
        screenshot(page, f"20-{name}")
    finally:
        ctx.close()


def test_time_up_after_a_reload_says_what_to_do(quick_server: Server, page: Any) -> None:
    begin(page, quick_server, "timeup-1")
    page.wait_for_function("!document.querySelector('[data-role=next]').disabled", timeout=15000)
    reload_game(page)
    page.wait_for_function("document.querySelector('[data-role=timer]').textContent === '0:00'")
    assert page.is_enabled("[data-role=next]")
    assert page.is_disabled("button.tool[data-tool=obj1]")
    assert "Time is up" in page.text_content("[data-role=status]")
    click_world(page, 300, 450)  # a click in the scene answers with the same advice
    assert "Time is up" in page.text_content("[data-role=status]")
    screenshot(page, "21-time-up-after-reload")


WATCH = """() => {
  window.__snapshots = [];
  const c = document.querySelector('canvas.scene');
  const take = () => window.__snapshots.push({mode: c.dataset.mode,
    next: document.querySelector('[data-role=next]').disabled,
    status: document.querySelector('[data-role=status]').textContent});
  new MutationObserver(take).observe(document.querySelector('#screen-game'),
    {attributes: true, subtree: true, childList: true, characterData: true});
}"""


def test_next_and_the_outcome_wait_for_the_animation(server: Server, page: Any) -> None:
    begin(page, server, "outcome-1")
    sol = levels.practice_level().solutions[0]
    page.click(f"button.tool[data-tool={sol.tool}]")
    page.evaluate(WATCH)
    click_world(page, sol.x, sol.y)
    wait_mode(page, "shown")
    snaps = page.evaluate("window.__snapshots")
    running = [s for s in snaps if s["mode"] in ("sending", "playing")]
    assert any(s["mode"] == "playing" for s in running), snaps[:5]
    assert all(s["next"] for s in running), [s for s in running if not s["next"]][:3]
    assert not any("Solved" in s["status"] for s in running)
    assert page.is_enabled("[data-role=next]") and "Solved" in page.text_content("[data-role=status]")


def test_a_failing_run_ends_when_the_scene_rests_and_a_reload_shows_the_last_run(server: Server, page: Any) -> None:
    """A failed run stops once nothing moves (the server's run lasts the full 20 s) and says that Reset stops
    it; after a reload the last run is shown as it ended (unless it was reset), and so is a solved level."""
    begin(page, server, "reload-end-1")
    tool, x, y = levels.FAILING_PLACEMENT
    tool_end = final_poses("ui_practice", tool, x, y)["PLACED"][:2]
    untouched = page.evaluate(PIXEL, list(tool_end))
    page.click(f"button.tool[data-tool={tool}]")
    click_world(page, x, y)
    clicked = time.monotonic()
    wait_mode(page, "playing")
    assert "Reset" in page.text_content("[data-role=status]"), "the hint that Reset stops a run"
    wait_mode(page, "shown", timeout_s=15)
    assert time.monotonic() - clicked < 8, "a run that has come to rest does not play on to 20 s"
    assert "Not solved" in page.text_content("[data-role=status]")

    reload_game(page)
    page.wait_for_function("/^\\d+:0$/.test(document.querySelector('canvas.scene').dataset.restored || '')")
    assert page.get_attribute(SCENE, "data-mode") == "shown"
    drawn = page.evaluate(PIXEL, list(tool_end))
    assert drawn != untouched, f"the tool where the run left it, {tool_end}: {drawn}"
    # the participant's tool is never a blue of the movable objects
    movable = page.evaluate("async () => (await import('/static/js/scene.js')).COLORS.movable")
    for blue in ([0, 0, 255], [int(movable[i:i + 2], 16) for i in (1, 3, 5)]):
        assert abs(hue(drawn) - hue(blue)) >= 30, (drawn, blue)
    assert not page.evaluate(PIXEL, [x, y]) == drawn, "not at the spot where it was placed (it fell)"
    assert "not solved" in page.text_content("[data-role=status]")
    screenshot(page, "22-reload-shows-last-run")

    # reset, reload: the start scene
    page.click("[data-role=reset]")
    reload_game(page)
    page.wait_for_timeout(500)
    assert page.get_attribute(SCENE, "data-restored") is None
    assert page.evaluate(PIXEL, list(tool_end)) == untouched

    # a solved level shows the solving run's end state: the ball in the goal, not on its ledge
    sol = levels.practice_level().solutions[0]
    page.click(f"button.tool[data-tool={sol.tool}]")
    click_world(page, sol.x, sol.y)
    wait_mode(page, "shown")
    reload_game(page)
    page.wait_for_function("/^\\d+:1$/.test(document.querySelector('canvas.scene').dataset.restored || '')")
    ball = final_poses("ui_practice", sol.tool, sol.x, sol.y)["Ball"]
    assert is_red(page.evaluate(PIXEL, [ball[0], ball[1]])), "the ball where the solving run left it"
    assert not is_red(page.evaluate(PIXEL, [185, 235])), "not back on the ledge"
    assert "Solved" in page.text_content("[data-role=status]") and page.is_enabled("[data-role=next]")


@pytest.mark.parametrize("completion", [
    {"code": "C-1", "redirect_url": None, "mturk": {"submit_url": "https://www.mturk.com/mturk/externalSubmit",
                                                     "assignment_id": "A1"}},
    {"code": "C-2", "redirect_url": None, "mturk": None},
])
def test_no_return_link_without_a_redirect(server: Server, page: Any, completion: dict[str, Any]) -> None:
    """The debrief of an MTurk session, or of an experiment without a redirect, has no dead link button."""
    state = {"session_id": "s1", "phase": "done", "experiment": {"id": "e", "title": "T"}, "trial": None,
             "completion": completion}
    page.route("**/api/sessions/*/resume", lambda route: route.fulfill(
        status=200, content_type="application/json", body=json.dumps(state)))
    page.goto(server.url + "/")
    page.evaluate("localStorage.setItem('vtlab.token', 'a-token-of-a-finished-session')")
    page.reload()
    page.wait_for_selector("#screen-debrief:not([hidden])")
    assert page.text_content("#completion-code") == completion["code"]
    assert not page.is_visible("#completion-link")
    assert page.is_visible("#mturk-form") == (completion["mturk"] is not None)


def test_the_connection_banner_keeps_next_on_a_1280x800_screen(browser: Any, server: Server) -> None:
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page = ctx.new_page()
        begin(page, server, "banner-1")
        page.route("**/placements", lambda route: route.abort("connectionfailed"))
        sol = levels.practice_level().solutions[0]
        page.click(f"button.tool[data-tool={sol.tool}]")
        click_world(page, sol.x, sol.y)
        page.wait_for_selector("#connection:not([hidden])", timeout=10000)
        page.wait_for_timeout(200)
        nxt = page.evaluate(RECT, "[data-role=next]")
        scene = page.evaluate(RECT, SCENE)
        assert nxt["bottom"] <= 800, nxt
        assert scene["top"] >= page.evaluate(RECT, "#connection")["bottom"], "the banner covers nothing"
        screenshot(page, "23-banner-1280x800")
        page.unroute("**/placements")
        wait_mode(page, "shown", timeout_s=30)
        assert page.is_hidden("#connection")
    finally:
        ctx.close()

