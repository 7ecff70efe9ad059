"""The dashboard in Chromium: the live monitor (current level, time left, last activity, filters, paging, the
session dialog) and every picture of the study drawn with the right data, checked in the data the canvas
says it drew and in its pixels."""

from __future__ import annotations

import json
import urllib.request
from collections.abc import Iterator
from typing import Any

import pytest

from tests.browser.conftest import Server, screenshot, start_server, stop_server

pytestmark = pytest.mark.browser

PRACTICE = "ui_practice"
# (participant, [(tool, x, y, solves)]) on the practice level; P1 and P2 then move on to their first trial
PLAN = {
    "dash-p1": [("obj1", 140.0, 420.0, True)],
    "dash-p2": [("obj2", 500.0, 200.0, False), ("obj2", 150.0, 400.0, True)],
    "dash-p3": [("obj3", 400.0, 450.0, False), ("obj1", 300.0, 300.0, False)],
    "dash-p4": [("obj1", 120.0, 450.0, False)],
}
N_WAITING = 11  # sessions still at the consent screen
PREDICTED = [(300.0 + dx, 500.0 + dy) for dx in (-10, 0, 10) for dy in (-10, 0, 10)]

# JS: [r, g, b] of a canvas's backing-store pixel
PIXEL = """([sel, x, y]) => {
  const d = document.querySelector(sel).getContext('2d').getImageData(Math.round(x), Math.round(y), 1, 1).data;
  return [d[0], d[1], d[2]];
}"""


def call(server: Server, method: str, path: str, body: Any = None) -> Any:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(server.url + path, data=data, method=method,
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as resp:
        return json.loads(resp.read())


def participant(server: Server, pid: str) -> str:
    created = call(server, "POST", "/api/sessions", {"params": {"PROLIFIC_PID": pid, "STUDY_ID": "s"}})
    return str(created["token"])


def place(server: Server, token: str, tool: str, x: float, y: float, n: int) -> dict[str, Any]:
    trial = call(server, "GET", f"/api/sessions/{token}")["trial"]
    body = {"trial_index": trial["index"], "level_id": trial["level_id"], "tool": tool, "x": x, "y": y,
            "client_time_ms": 1000.0 * (n + 1), "attempt_id": f"dash-{token[:10]}-{n}"}
    return dict(call(server, "POST", f"/api/sessions/{token}/placements", body))


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server with a pair of levels and a small study in it: four participants on the practice level
    (two solved it and moved on), N_WAITING more at the consent screen."""
    srv = start_server(tmp_path_factory.mktemp("vtlab-dashboard"), time_limit_s=300,
                       overrides={"levels": ["ui_drop"], "pairs": {"mixed": ["ui_mixed", "ui_drop_b"]}})
    try:
        for pid, steps in PLAN.items():
            token = participant(srv, pid)
            call(srv, "POST", f"/api/sessions/{token}/consent", {"agree": True})
            call(srv, "POST", f"/api/sessions/{token}/instructions", {})
            for n, (tool, x, y, solves) in enumerate(steps):
                assert (place(srv, token, tool, x, y, n)["attempt"]["outcome"] == "solved") == solves, (pid, n)
            if steps[-1][3]:
                call(srv, "POST", f"/api/sessions/{token}/next", {"trial_index": 0})
        for i in range(N_WAITING):
            participant(srv, f"dash-wait-{i}")
    except Exception:
        stop_server(srv)
        raise
    yield srv
    stop_server(srv)


@pytest.fixture
def dashboard(browser: Any, study: Server) -> Iterator[Any]:
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000}, device_scale_factor=2)
    page = ctx.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    requested: list[str] = []
    page.on("request", lambda r: requested.append(r.url))
    page.goto(study.url + "/admin")
    page.fill("#token", study.token)
    page.click("#login button[type=submit]")
    page.wait_for_function("document.querySelector('#dashboard').dataset.refreshed")
    yield page
    assert errors == []
    assert [u for u in requested if not u.startswith((study.url, "data:", "blob:"))] == [], "nothing from other hosts"
    ctx.close()


def drawn(page: Any, sel: str) -> Any:
    return json.loads(page.get_attribute(sel, "data-drawn"))


def close(rgb: list[int], hex_color: str, tol: int = 12) -> bool:
    want = [int(hex_color[i:i + 2], 16) for i in (1, 3, 5)]
    return all(abs(a - b) <= tol for a, b in zip(rgb, want, strict=True))


def test_the_live_monitor_filters_pages_and_opens_a_session_in_place(dashboard: Any, study: Server) -> None:
    page = dashboard
    live = study.admin_json("/api/admin/dashboard/sessions?status=active&limit=100")["sessions"]
    p1 = next(s for s in live if s["recruiter_id"] == "dash-p1")
    row = f"#sessions tr[data-session-id='{p1['session_id']}']"
    level_now = page.text_content(f"{row} [data-role=level]")
    assert level_now == f"1 / 2: {p1['current_level_id']} (0 tries)", level_now
    left = page.text_content(f"{row} [data-role=time-left]")
    minutes, seconds = left.split(":")
    assert 0 < 60 * int(minutes) + int(seconds) <= 300 and abs(60 * int(minutes) + int(seconds)
                                                               - p1["remaining_ms"] / 1000) < 30, left
    assert page.text_content(f"{row} [data-role=last-activity]").endswith(" s ago")
    p3 = next(s for s in live if s["recruiter_id"] == "dash-p3")
    assert page.text_content(f"#sessions tr[data-session-id='{p3['session_id']}'] [data-role=level]") == \
        f"practice: {PRACTICE} (2 tries)"

    # 15 active sessions, 10 a page
    page.select_option("#filters select[name=limit]", "10")
    page.wait_for_function("document.querySelector('#page-info').textContent === '1–10 of 15'")
    assert page.locator("#sessions tbody tr").count() == 10
    page.click("#page-next")
    page.wait_for_function("document.querySelector('#page-info').textContent === '11–15 of 15'")
    assert page.locator("#sessions tbody tr").count() == 5 and page.is_disabled("#page-next")
    # filters: the phase, a search
    page.select_option("#filters select[name=phase]", "practice")
    page.wait_for_function("document.querySelector('#page-info').textContent === '1–2 of 2'")
    page.fill("#filters input[name=q]", "dash-p4")
    page.wait_for_function("document.querySelector('#page-info').textContent === '1–1 of 1'")
    assert "dash-p4" in page.text_content("#sessions tbody")
    screenshot(page, "30-dashboard-filtered")

    # a session opens in a dialog in view, with its replay
    page.click("#sessions tbody tr button")
    page.wait_for_selector("#detail[open] [data-role=attempts] button")
    box = page.evaluate("(() => { const r = document.querySelector('#detail').getBoundingClientRect();"
                        " return [r.top, r.bottom, innerHeight]; })()")
    assert 0 <= box[0] and box[1] <= box[2], box
    page.click("#detail [data-role=attempts] button:text('replay')")
    page.wait_for_function("document.querySelector('#replay-caption').textContent.includes(' at (120.0, 450.0)')")
    page.keyboard.press("Escape")
    assert not page.is_visible("#detail")


def test_every_picture_of_a_level_is_drawn_from_the_data(dashboard: Any, study: Server) -> None:
    page = dashboard
    page.click(f"#stats tr[data-level-id='{PRACTICE}'] button")
    page.wait_for_function(f"document.querySelector('#level-name').textContent === '{PRACTICE}'")
    page.wait_for_function("JSON.parse(document.querySelector('#pic-all').dataset.drawn || '[]').length === 6")
    server = study.admin_json(f"/api/admin/dashboard/levels/{PRACTICE}")
    colors = page.evaluate("async () => (await import('/static/js/placement-maps.js')).TOOL_COLORS")
    tool_color = dict(zip(server["tools"], colors, strict=False))

    # every placement, at its position, in its tool's colour; the solving ones ringed
    markers = drawn(page, "#pic-all")
    planned = sorted((t, x, y, s) for steps in PLAN.values() for (t, x, y, s) in steps)
    assert sorted((m["tool"], m["x"], m["y"], m["solved"]) for m in markers) == planned
    side = page.evaluate("document.querySelector('#pic-all').width")
    for m in markers:
        assert abs(m["px"] - m["x"] * side / 600) < 1 and abs(m["py"] - (600 - m["y"]) * side / 600) < 1, m
        assert close(page.evaluate(PIXEL, ["#pic-all", m["px"], m["py"]]), tool_color[m["tool"]]), m
        ring = page.evaluate(PIXEL, ["#pic-all", m["px"] - 6.5 * 2, m["py"]])  # 5 CSS px + 1.5 out, at DPR 2
        assert (max(ring) < 80) == m["solved"], (m, ring)

    # first placements apart: one per participant
    firsts = drawn(page, "#pic-first")
    assert sorted((m["tool"], m["x"], m["y"]) for m in firsts) == sorted(
        (steps[0][0], steps[0][1], steps[0][2]) for steps in PLAN.values())
    later = [m for m in markers if (m["tool"], m["x"], m["y"]) not in {(f["tool"], f["x"], f["y"]) for f in firsts}]
    for m in later:
        assert not close(page.evaluate(PIXEL, ["#pic-first", m["px"], m["py"]]), tool_color[m["tool"]], 40), m

    # the heat map is hottest where three placements lie close together (around 137, 423), cold far away
    heat = drawn(page, "#pic-heat")
    assert heat["n"] == 6 and abs(heat["peak"]["x"] - 137) <= 25 and abs(heat["peak"]["y"] - 423) <= 25, heat
    hot = page.evaluate(PIXEL, ["#pic-heat", heat["peak"]["px"], heat["peak"]["py"]])
    assert hot[0] > 180 and hot[2] < 120 and hot[1] < 150, hot
    far = page.evaluate(PIXEL, ["#pic-heat", 560 * side / 600, 40 * side / 600])
    assert min(far) > 200, far

    # the solution curve: this level's shares (1 of 4 within one attempt, 2 of 4 within two)
    curve = {s["name"]: s for s in drawn(page, "#chart-curve")["series"]}
    assert [(p["x"], p["y"]) for p in curve[PRACTICE]["points"]] == [(1, 0.25), (2, 0.5)]
    summary = study.admin_json("/api/admin/dashboard/summary")
    assert [(p["x"], p["y"]) for p in curve["all levels"]["points"]] == [(p["k"], p["share"]) for p in summary["curve"]]
    for p in curve[PRACTICE]["points"]:
        assert close(page.evaluate(PIXEL, ["#chart-curve", p["px"], p["py"]]), "#d62728", 30), p

    # solve times and attempts per participant: bars that count the participants, in their series' colours
    times = drawn(page, "#chart-times")["bars"]
    assert sum(b["value"] for b in times if b["series"] == PRACTICE) == 2
    attempts = drawn(page, "#chart-attempts")["bars"]
    mine = {b["group"]: b["value"] for b in attempts if b["series"] == "on this level"}
    assert sum(mine.values()) == 4 and mine.get("1") == 2 and mine.get("2") == 2, mine
    for chart, bars in (("#chart-times", times), ("#chart-attempts", attempts)):
        for b in bars:
            if b["value"]:
                rgb = page.evaluate(PIXEL, [chart, b["x"] + b["w"] / 2, b["y"] + b["h"] - 2])
                assert close(rgb, "#d62728" if b["series"] in (PRACTICE, "on this level") else "#555555"), (b, rgb)

    # the pair members' balance: as the server counts it, fifteen live sessions split evenly
    pairs = drawn(page, "#chart-pairs")["bars"]
    (pair,) = summary["pairs"]
    assert [b["value"] for b in pairs] == [m["sessions"] for m in pair["members"]]
    assert sum(b["value"] for b in pairs) == 15 and abs(pairs[0]["value"] - pairs[1]["value"]) <= 1
    for b, color in zip(pairs, ("#1f77b4", "#ff7f0e"), strict=True):
        assert close(page.evaluate(PIXEL, ["#chart-pairs", b["x"] + b["w"] / 2, b["y"] + b["h"] - 2]), color), b
    screenshot(page, "31-dashboard-level")


def test_the_model_s_predicted_first_placements_are_drawn_beside_the_people_s(dashboard: Any) -> None:
    """From the predictions endpoint (answered here by the test: the model itself is tested in tests/server),
    including its 202 while the model works."""
    page = dashboard
    answers = iter([
        (202, {"status": "pending", "job_id": "j1", "poll": f"/api/levels/{PRACTICE}/predictions?n=20"}),
        (200, {"status": "done", "job_id": "j1", "level_id": PRACTICE, "level_hash": "h", "variant": "full", "n": 9,
               "params_hash": "p", "seconds": 1.0,
               "placements": [{"tool": "obj1", "x": x, "y": y, "p_success": 0.5, "reward": 0.5}
                              for x, y in PREDICTED]}),
    ])
    asked: list[str] = []

    def answer(route: Any) -> None:
        asked.append(route.request.headers.get("authorization", ""))
        status, body = next(answers)
        route.fulfill(status=status, content_type="application/json", body=json.dumps(body))

    page.route(f"**/api/levels/{PRACTICE}/predictions*", answer)
    page.click(f"#stats tr[data-level-id='{PRACTICE}'] button")
    page.wait_for_function(f"document.querySelector('#level-name').textContent === '{PRACTICE}'")
    page.click("#predict")
    page.wait_for_function("(JSON.parse(document.querySelector('#pic-model').dataset.drawn || '{}').n || 0) === 9",
                           timeout=15000)
    assert len(asked) == 2 and all(a.startswith("Bearer ") for a in asked), "polled with the experimenter token"
    model = drawn(page, "#pic-model")
    assert abs(model["peak"]["x"] - 300) <= 10 and abs(model["peak"]["y"] - 500) <= 10, model
    rgb = page.evaluate(PIXEL, ["#pic-model", model["peak"]["px"], model["peak"]["py"]])
    assert rgb[2] > 180 and rgb[0] < 120, rgb
    assert "full model, 9 placements" in page.text_content("#model-status")
    screenshot(page, "32-dashboard-model")
