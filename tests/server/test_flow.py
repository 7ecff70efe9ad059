"""The participant flow over the HTTP API, on SQLite and PostgreSQL."""

from __future__ import annotations

import csv
import io

from server.samples import ILLEGAL, MISSING, SOLVING
from tests.server.conftest import FakeClock, Participant, auth


def test_whole_flow_gives_the_code_only_at_the_end(client, clock: FakeClock) -> None:
    p = Participant.start(client, params={"PROLIFIC_PID": "pp1", "STUDY_ID": "st", "SESSION_ID": "se"})
    assert p.state()["phase"] == "consent"
    state = p.begin()
    assert state["phase"] == "practice" and state["trial"]["practice"] and state["trial"]["trial_order"] is None
    seen = []
    while state["phase"] in ("practice", "trials"):
        trial = state["trial"]
        assert state["completion"] is None
        assert "solutions" not in trial["level"] and "intended_solutions" not in trial["level"]
        seen.append(trial["level_id"])
        miss = p.place(*MISSING)
        assert miss.status_code == 200 and miss.json()["attempt"]["outcome"] == "not_solved"
        hit = p.place(*SOLVING)
        body = hit.json()
        assert body["attempt"]["outcome"] == "solved" and body["attempt"]["attempt_num"] == 1
        assert body["result"]["trajectory"]["bodies"]["PLACED"]
        assert body["trial"]["solved"] and body["trial"]["can_advance"]
        clock.advance(5)
        r = p.post("/next", {"trial_index": trial["index"]})
        assert r.status_code == 200, r.text
        state = r.json()
    assert state["phase"] == "done"
    assert state["completion"]["code"] == "SAMPLE-DONE"
    assert state["completion"]["redirect_url"].endswith("cc=SAMPLE-DONE")
    # practice + 2 unmatched + one member of the pair, each exactly once
    assert len(seen) == 4 and seen[0] == "P" and {"U1", "U2"} <= set(seen)
    assert len({s for s in seen if s.startswith("Pair1_")}) == 1
    # a repeated "next" after the end is harmless
    assert p.post("/next", {"trial_index": 3}).json()["phase"] == "done"
    rows = list(csv.DictReader(io.StringIO(client.get("/api/admin/export/attempts.csv", headers=auth()).text)))
    assert len(rows) == 8
    assert [r["AttemptNum"] for r in rows[:2]] == ["0", "1"]
    assert {r["recruiter_id"] for r in rows} == {"pp1"} and {r["prolific_study_id"] for r in rows} == {"st"}
    assert [r["TrialOrder"] for r in rows[::2]] == ["0", "1", "2", "3"]
    assert all(r["SuccessTrial"] == "True" for r in rows)
    assert [r["SuccessPlace"] for r in rows[:2]] == ["False", "True"]


def test_reload_resumes_exactly_and_is_logged(client, clock: FakeClock) -> None:
    p = Participant.start(client, params={})
    p.begin()
    assert p.place(*MISSING).status_code == 200
    clock.advance(30)
    r = p.post("/resume", {"client": {"window_width": 800, "window_height": 600}})
    assert r.status_code == 200
    trial = r.json()["trial"]
    assert trial["index"] == 0 and trial["remaining_ms"] == 90_000
    assert [a["outcome"] for a in trial["attempts"]] == ["not_solved"]
    events = client.get("/api/admin/export/events.csv", headers=auth()).text
    rows = [r for r in csv.DictReader(io.StringIO(events)) if r["type"] == "reload"]
    assert len(rows) == 1 and '"remaining_ms": 90000' in rows[0]["data_json"]


def test_two_minute_rule_is_kept_by_the_server_clock(client, clock: FakeClock) -> None:
    p = Participant.start(client)
    p.begin()
    r = p.post("/next", {"trial_index": 0})
    assert r.status_code == 409 and r.json()["error"]["code"] == "too_early"
    assert r.json()["error"]["detail"]["remaining_ms"] == 120_000
    clock.advance(119.9)
    assert p.place(*MISSING, client_time_ms=1.0).status_code == 200  # the client's clock is not trusted
    clock.advance(0.2)
    r = p.place(*MISSING)
    assert r.status_code == 409 and r.json()["error"]["code"] == "time_up"
    assert p.state()["trial"]["can_advance"]
    r = p.post("/next", {"trial_index": 0})
    assert r.status_code == 200 and r.json()["trial"]["index"] == 1 and r.json()["trial"]["remaining_ms"] == 120_000


def test_a_retry_returns_the_first_answer_and_records_nothing_twice(client) -> None:
    p = Participant.start(client)
    p.begin()
    first = p.place(*SOLVING, attempt_id="retry-me-0001")
    again = p.place(*SOLVING, attempt_id="retry-me-0001")
    assert first.status_code == again.status_code == 200
    assert again.json()["replayed"] and not first.json()["replayed"]
    assert again.json()["attempt"] == first.json()["attempt"]
    # answered from the stored row, not simulated again: the outcome without the trajectory
    kept = {k: first.json()["result"][k] for k in ("outcome", "success_time", "reward")}
    assert again.json()["result"] == {**kept, "reason": None, "trajectory": None}
    other = p.place(*MISSING, attempt_id="retry-me-0001")
    assert other.status_code == 409 and other.json()["error"]["code"] == "attempt_id_reused"
    assert len(p.state()["trial"]["attempts"]) == 1


def test_illegal_placements_are_events_not_attempts(client) -> None:
    p = Participant.start(client)
    p.begin()
    r = p.place(*ILLEGAL)
    assert r.status_code == 422 and r.json()["error"]["code"] == "illegal_placement"
    assert "Goal" in r.json()["error"]["detail"]["reason"]
    r = p.place(300, 300, tool="hammer")
    assert r.status_code == 422 and "unknown tool" in r.json()["error"]["detail"]["reason"]
    assert p.state()["trial"]["attempts"] == []
    events = list(csv.DictReader(io.StringIO(client.get("/api/admin/export/events.csv", headers=auth()).text)))
    assert [e["type"] for e in events].count("illegal_placement") == 2
    assert client.get("/api/admin/export/attempts.csv", headers=auth()).text.count("\n") == 1


def test_placements_must_fit_phase_and_trial(client) -> None:
    p = Participant.start(client)
    body = {"trial_index": 0, "level_id": "P", "tool": "obj1", "x": 1.0, "y": 1.0, "client_time_ms": 0,
            "attempt_id": "early-attempt"}
    r = p.post("/placements", body)
    assert r.status_code == 409 and r.json()["error"]["code"] == "wrong_phase"
    p.begin()
    r = p.place(*SOLVING, trial_index=1)
    assert r.status_code == 409 and r.json()["error"]["detail"] == {"current_index": 0, "current_level": "P"}
    assert p.place(*SOLVING).status_code == 200
    r = p.place(*SOLVING)
    assert r.status_code == 409 and r.json()["error"]["code"] == "already_solved"
    assert p.post("/consent", {"agree": True}).json()["error"]["code"] == "wrong_phase"


def test_declining_consent_ends_the_session(client) -> None:
    p = Participant.start(client)
    state = p.post("/consent", {"agree": False}).json()
    assert state["phase"] == "declined" and state["completion"]["code"] == "SAMPLE-NOCONSENT"
    assert p.post("/instructions", {}).status_code == 409


def test_recruiter_ids_normalised_params_verbatim_and_one_session_each(client) -> None:
    params = {"PROLIFIC_PID": "5f3 odd/ID ü", "STUDY_ID": "s-1", "SESSION_ID": "x", "extra": "kept"}
    p = Participant.start(client, params=params)
    # another submission (no SESSION_ID) of the same person: refused, not resumed
    r = client.post("/api/sessions", json={"params": {"PROLIFIC_PID": "5f3 odd/ID ü"}})
    assert r.status_code == 409 and r.json()["error"]["code"] == "already_participated"
    assert "already taken part" in r.json()["error"]["message"]
    sid = p.state()["session_id"]
    detail = client.get(f"/api/admin/sessions/{sid}", headers=auth()).json()
    assert detail["params"] == params and detail["recruiter"] == "prolific"
    assert detail["recruiter_id"] == "5f3 odd/id ü"  # trimmed and case-folded; params keep it verbatim


def test_mturk_preview_does_not_start_and_submit_goes_to_mturk(client, clock: FakeClock) -> None:
    preview = {"assignmentId": "ASSIGNMENT_ID_NOT_AVAILABLE", "hitId": "h"}
    r = client.post("/api/sessions", json={"params": preview})
    assert r.status_code == 409 and r.json()["error"]["code"] == "mturk_preview"
    assert client.get("/api/admin/sessions", headers=auth()).json() == []
    params = {"workerId": "W1", "assignmentId": "A1", "hitId": "h", "turkSubmitTo": "https://workersandbox.mturk.com"}
    p = Participant.start(client, params=params)
    state = p.begin()
    while state["phase"] != "done":
        clock.advance(121)
        state = p.post("/next", {"trial_index": state["trial"]["index"]}).json()
    assert state["completion"]["mturk"] == {"submit_url": "https://workersandbox.mturk.com/mturk/externalSubmit",
                                            "assignment_id": "A1"}
    assert client.post("/api/sessions", json={"params": {"workerId": "W1"}}).status_code == 409


def test_pairs_are_balanced_over_live_sessions_only(client) -> None:
    def members() -> list[str]:
        out = []
        for s in client.get("/api/admin/sessions", headers=auth()).json():
            d = client.get(f"/api/admin/sessions/{s['session_id']}", headers=auth()).json()
            if d["kind"] == "live":
                out += [t["level_id"] for t in d["trials"] if t["pair"]]
        return out

    for _ in range(3):
        Participant.start(client, kind="test")
    for _ in range(6):
        Participant.start(client)
    got = members()
    assert got.count("Pair1_A") == got.count("Pair1_B") == 3
    # marking a live session as test takes it out of the counts
    first = client.get("/api/admin/sessions", headers=auth()).json()[3]
    r = client.post(f"/api/admin/sessions/{first['session_id']}/kind", json={"kind": "pilot"}, headers=auth())
    assert r.status_code == 200 and r.json()["kind"] == "pilot"
    assert len(members()) == 5


def test_level_order_is_random_and_seeded(client) -> None:
    orders = set()
    seeds = set()
    for _ in range(8):
        p = Participant.start(client)
        d = client.get(f"/api/admin/sessions/{p.state()['session_id']}", headers=auth()).json()
        orders.add(tuple(t["level_id"][:2] for t in d["trials"]))
        seeds.add(d["seed"])
        assert d["trials"][0]["level_id"] == "P"
    assert len(orders) > 1 and len(seeds) == 8


def test_events_are_recorded_with_times(client) -> None:
    p = Participant.start(client, client={"user_agent": "UA/1", "screen_width": 1920, "screen_height": 1080,
                                          "device_pixel_ratio": 2, "language": "en", "timezone": "UTC"})
    p.begin()
    events = [{"type": t, "client_time_ms": 1.7e12 + i, "level_time_ms": 10.0 * i, "data": {"i": i}}
              for i, t in enumerate(["focus", "blur", "visibility", "resize", "reset"])]
    r = p.post("/events", {"events": events})
    assert r.status_code == 200 and r.json() == {"recorded": 5}
    rows = list(csv.DictReader(io.StringIO(client.get("/api/admin/export/events.csv", headers=auth()).text)))
    assert [r["type"] for r in rows] == ["paradata", "focus", "blur", "visibility", "resize", "reset"]
    assert all(r["server_time"].endswith("+00:00") for r in rows)
    assert rows[1]["trial_index"] == "0" and rows[2]["level_time_ms"] == "10.0"
    sessions = list(csv.DictReader(io.StringIO(client.get("/api/admin/export/sessions.csv", headers=auth()).text)))
    assert sessions[0]["user_agent"] == "UA/1" and sessions[0]["screen"] == "1920x1080"


def test_a_token_reaches_only_its_own_session(client) -> None:
    a = Participant.start(client)
    b = Participant.start(client)
    assert a.state()["session_id"] != b.state()["session_id"]
    assert len(a.token) >= 43  # 256 bits, URL-safe base64
    r = client.get(f"/api/sessions/{a.token[:-1]}x")
    assert r.status_code == 404 and r.json()["error"]["code"] == "unknown_session"


def test_live_stats(client, clock: FakeClock) -> None:
    for _ in range(2):
        p = Participant.start(client)
        p.begin()
        p.place(*MISSING)
        clock.advance(10)
        p.place(*SOLVING)
    Participant.start(client, kind="test").begin()
    stats = {s["level_id"]: s for s in client.get("/api/admin/stats", headers=auth()).json()}
    assert stats["P"]["participants"] == 2 and stats["P"]["attempts"] == 4 and stats["P"]["solve_rate"] == 1.0
    assert stats["P"]["median_attempts_to_solve"] == 2
    assert stats["P"]["median_solve_time_ms"] is not None and stats["P"]["median_solve_time_ms"] >= 10_000
    everyone = {s["level_id"]: s for s in client.get("/api/admin/stats?include_test=true", headers=auth()).json()}
    assert everyone["P"]["participants"] == 3


def test_admin_replay_resimulates_a_logged_attempt(client) -> None:
    p = Participant.start(client)
    p.begin()
    first = p.place(*SOLVING).json()
    sid = p.state()["session_id"]
    r = client.get(f"/api/admin/sessions/{sid}/trials/0/attempts/0/replay", headers=auth())
    assert r.status_code == 200, r.text
    assert r.json()["result"] == first["result"] and r.json()["attempt"] == first["attempt"]
    assert r.json()["level"]["id"] == "P" and "solutions" not in r.json()["level"]
    missing = client.get(f"/api/admin/sessions/{sid}/trials/0/attempts/5/replay", headers=auth())
    assert missing.status_code == 404 and missing.json()["error"]["code"] == "unknown_attempt"
