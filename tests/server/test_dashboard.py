"""The dashboard's endpoints (live sessions, per-level placements and curves, the study summary) and a
participant's own attempt with its run, on SQLite and PostgreSQL."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from server.samples import MISSING, SOLVING
from tests.server.conftest import FakeClock, Participant, auth

DASH = "/api/admin/dashboard"


def get(client: TestClient, path: str) -> Any:
    r = client.get(path, headers=auth())
    assert r.status_code == 200, r.text
    return r.json()


def started(client: TestClient, pid: str, kind: str = "live") -> Participant:
    p = Participant.start(client, params={"PROLIFIC_PID": pid, "STUDY_ID": "s", "SESSION_ID": pid}, kind=kind)
    p.begin()
    return p


def session_id(p: Participant) -> str:
    return str(p.state()["session_id"])


def test_live_sessions_show_the_current_level_time_left_and_last_activity(client: TestClient,
                                                                         clock: FakeClock) -> None:
    p = started(client, "live-1")
    clock.advance(10)
    assert p.place(*MISSING).status_code == 200
    placed_at = clock.now()
    clock.advance(5)
    page = get(client, f"{DASH}/sessions")
    assert page["total"] == 1 and page["offset"] == 0 and page["limit"] == 25
    (s,) = page["sessions"]
    assert s["session_id"] == session_id(p) and s["recruiter_id"] == "live-1"
    assert (s["current_level_id"], s["practice"], s["current_trial_order"], s["current_attempts"]) == ("P", True,
                                                                                                      None, 1)
    assert s["remaining_ms"] == 120_000 - 15_000
    assert s["last_activity_at"] == placed_at.isoformat() and s["idle_ms"] == 5000

    # solve, move on: the first trial is current, its clock full, the move the last activity
    assert p.place(*SOLVING).status_code == 200
    clock.advance(2)
    assert p.post("/next", {"trial_index": 0}).status_code == 200
    moved_at = clock.now()
    clock.advance(1)
    (s,) = get(client, f"{DASH}/sessions")["sessions"]
    assert s["current_trial_order"] == 1 and s["practice"] is False and s["current_attempts"] == 0
    assert s["current_level_id"] == p.state()["trial"]["level_id"]
    assert s["remaining_ms"] == 120_000 - 1000
    assert s["last_activity_at"] == moved_at.isoformat() and s["idle_ms"] == 1000


def test_sessions_are_filtered_and_paged(client: TestClient, clock: FakeClock) -> None:
    people = []
    for i in range(5):
        people.append(started(client, f"worker-{i}"))
        clock.advance(1)
    declined = Participant.start(client, params={"PROLIFIC_PID": "no-thanks"})
    assert declined.post("/consent", {"agree": False}).status_code == 200
    r = client.post(f"/api/admin/sessions/{session_id(people[1])}/kind", json={"kind": "test"}, headers=auth())
    assert r.status_code == 200

    everyone = get(client, f"{DASH}/sessions")
    assert everyone["total"] == 6
    newest_first = [s["recruiter_id"] for s in everyone["sessions"]]
    assert newest_first == ["no-thanks", "worker-4", "worker-3", "worker-2", "worker-1", "worker-0"]
    page = get(client, f"{DASH}/sessions?limit=2&offset=2")
    assert page["total"] == 6 and [s["recruiter_id"] for s in page["sessions"]] == ["worker-3", "worker-2"]
    assert get(client, f"{DASH}/sessions?limit=2&offset=6")["sessions"] == []

    assert get(client, f"{DASH}/sessions?status=active")["total"] == 5
    assert [s["recruiter_id"] for s in get(client, f"{DASH}/sessions?status=declined")["sessions"]] == ["no-thanks"]
    assert [s["recruiter_id"] for s in get(client, f"{DASH}/sessions?kind=test")["sessions"]] == ["worker-1"]
    assert get(client, f"{DASH}/sessions?phase=practice&kind=live")["total"] == 4
    assert [s["recruiter_id"] for s in get(client, f"{DASH}/sessions?q=ker-3")["sessions"]] == ["worker-3"]
    sid = session_id(people[2])
    assert [s["session_id"] for s in get(client, f"{DASH}/sessions?q={sid[2:9]}")["sessions"]] == [sid]
    # the search is literal: LIKE's wildcards match only themselves
    assert get(client, f"{DASH}/sessions?q=worker_%25")["total"] == 0
    assert get(client, f"{DASH}/sessions?q=")["total"] == 6

    for bad in ("status=lost", "kind=real", "limit=0", "limit=201", "offset=-1", "phase=nowhere", "q=" + "x" * 201,
                "q=a%00b", "q=%0A"):
        r = client.get(f"{DASH}/sessions?{bad}", headers=auth())
        assert r.status_code == 422 and r.json()["error"]["code"] == "validation_error", (bad, r.text)
    for path in ("/sessions", "/summary", "/levels/P"):
        r = client.get(DASH + path)
        assert r.status_code == 401 and r.json()["error"]["code"] == "unauthorized"


def test_a_level_has_every_placement_and_the_people_s_solution_curve(client: TestClient, clock: FakeClock) -> None:
    first = started(client, "a")  # solves at once, after 4 s
    clock.advance(4)
    assert first.place(*SOLVING, tool="obj2").json()["attempt"]["outcome"] == "solved"
    third = started(client, "b")  # misses twice, then solves after 30 s
    for _ in range(2):
        clock.advance(5)
        assert third.place(*MISSING).json()["attempt"]["outcome"] == "not_solved"
    clock.advance(20)
    assert third.place(*SOLVING, tool="obj3").status_code == 200
    never = started(client, "c")  # one miss
    assert never.place(MISSING[0] + 10, MISSING[1]).status_code == 200
    tester = started(client, "t", kind="test")
    assert tester.place(*SOLVING).status_code == 200

    pic = get(client, f"{DASH}/levels/P")
    assert pic["level_id"] == "P" and pic["level"]["id"] == "P" and "solutions" not in pic["level"]
    assert pic["tools"] == ["obj1", "obj2", "obj3"]
    got = sorted((p["session_id"], p["attempt_num"], p["tool"], p["x"], p["y"], p["solved"], p["first"])
                 for p in pic["placements"])
    a, b, c = session_id(first), session_id(third), session_id(never)
    assert got == sorted([
        (a, 0, "obj2", *SOLVING, True, True),
        (b, 0, "obj1", *MISSING, False, True),
        (b, 1, "obj1", *MISSING, False, False),
        (b, 2, "obj3", *SOLVING, True, False),
        (c, 0, "obj1", MISSING[0] + 10, MISSING[1], False, True),
    ])
    people = {p["session_id"]: p for p in pic["participants"]}
    assert (people[a]["attempts"], people[a]["attempts_to_solve"], people[a]["solve_time_ms"]) == (1, 1, 4000)
    assert (people[b]["attempts"], people[b]["attempts_to_solve"], people[b]["solve_time_ms"]) == (3, 3, 30000)
    assert (people[c]["solved"], people[c]["attempts_to_solve"], people[c]["solve_time_ms"]) == (False, None, None)
    assert [(p["k"], p["solved"], round(p["share"], 4)) for p in pic["curve"]] == [
        (1, 1, 0.3333), (2, 1, 0.3333), (3, 2, 0.6667)]

    with_tests = get(client, f"{DASH}/levels/P?include_test=true")
    assert len(with_tests["placements"]) == 6 and len(with_tests["participants"]) == 4
    r = client.get(f"{DASH}/levels/nope", headers=auth())
    assert r.status_code == 404 and r.json()["error"]["code"] == "unknown_level"


def test_the_summary_counts_levels_participants_and_pair_members(client: TestClient, clock: FakeClock) -> None:
    people = [started(client, f"s{i}") for i in range(3)]
    started(client, "tester", kind="test")
    for p in people:  # practice solved at once, then one miss on the first trial
        assert p.place(*SOLVING).status_code == 200
        assert p.post("/next", {"trial_index": 0}).status_code == 200
        clock.advance(3)
        assert p.place(*MISSING).status_code == 200
    clock.advance(7)
    assert people[0].place(*SOLVING).status_code == 200  # the first person solves it at the second attempt

    summary = get(client, f"{DASH}/summary")
    (pair,) = summary["pairs"]
    assert pair["pair"] == "Pair1" and [m["level_id"] for m in pair["members"]] == ["Pair1_A", "Pair1_B"]
    assert sorted(m["sessions"] for m in pair["members"]) == [1, 2], "three live sessions, balanced; tests not counted"
    assert all(m["completed"] == 0 for m in pair["members"])
    levels = {lv["level_id"]: lv for lv in summary["levels"]}
    assert list(levels) == ["P", "U1", "U2", "Pair1_A", "Pair1_B"]
    assert levels["P"]["practice"] and (levels["P"]["participants"], levels["P"]["solved"]) == (3, 3)
    trial_levels = [people[i].state()["trial"]["level_id"] for i in range(3)]
    started_trials = sum(lv["participants"] for lid, lv in levels.items() if lid != "P")
    assert started_trials == 3 and sum(lv["solved"] for lid, lv in levels.items() if lid != "P") == 1
    assert levels[trial_levels[0]]["median_solve_time_ms"] == 16_000  # 3 + 3 + 3 + 7 s on the shared clock
    # overall (practice excluded): 3 trials started, one solved at the second attempt
    assert [(p["k"], p["solved"]) for p in summary["curve"]] == [(1, 0), (2, 1)]
    assert summary["solve_times_ms"] == [16_000]
    assert sorted(summary["attempts_per_participant"]) == [1, 1, 2]


def test_a_participant_gets_their_own_attempt_with_its_run(client: TestClient) -> None:
    p = started(client, "own-1")
    answer = p.place(*SOLVING).json()
    r = p.client.get(p.url("/trials/0/attempts/0"))
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["attempt"] == answer["attempt"]
    assert body["result"]["trajectory"] == answer["result"]["trajectory"], "the same run, re-simulated"
    for path, code in (("/trials/0/attempts/1", "unknown_attempt"), ("/trials/9/attempts/0", "unknown_trial")):
        r = p.client.get(p.url(path))
        assert r.status_code == 404 and r.json()["error"]["code"] == code
    r = client.get("/api/sessions/not-a-token/trials/0/attempts/0")
    assert r.status_code == 404 and r.json()["error"]["code"] == "unknown_session"
    assert p.client.get(p.url("/trials/-1/attempts/0")).status_code == 422
