"""Hostile input, answered the same on SQLite and PostgreSQL: spreadsheet-safe exports, no NUL or NaN stored,
strict types, MTurk's own origins only, no hints to participants, normalised identities, per-trial attempt ids."""

from __future__ import annotations

import csv
import io
import json

import pytest

from server.export import spreadsheet_safe
from server.samples import MISSING, SOLVING
from server.services.views import mturk_submit_url
from tests.server.conftest import FakeClock, Participant, auth
from tests.server.test_errors import GOOD, assert_error

FORMULA = '=HYPERLINK("http://evil.example/?leak="&B2,"Click")'


def _csv(client, table: str) -> list[dict[str, str]]:
    r = client.get(f"/api/admin/export/{table}.csv", headers=auth())
    assert r.status_code == 200
    return list(csv.DictReader(io.StringIO(r.text)))


def test_formula_cells_are_neutralised_in_csv_and_exact_in_json(client) -> None:
    prolific = {"PROLIFIC_PID": FORMULA, "STUDY_ID": "+1+1", "SESSION_ID": "-2+3"}
    p = Participant.start(client, params=prolific, client={"user_agent": "@SUM(A1)", "language": "＝1+1"})
    p.begin()
    assert p.place(*MISSING, attempt_id="-1-attempt-id").status_code == 200
    q = Participant.start(client, params={"workerId": "@w1", "assignmentId": "=A1", "hitId": "-h"})
    q.begin()
    assert q.place(*MISSING).status_code == 200
    sessions = _csv(client, "sessions")
    assert sessions[0]["recruiter_id"] == "'" + FORMULA.casefold()
    assert sessions[0]["user_agent"] == "'@SUM(A1)" and sessions[0]["language"] == "'＝1+1"
    assert sessions[1]["recruiter_id"] == "'@W1"
    attempts = _csv(client, "attempts")
    first, second = attempts
    assert first["recruiter_id"] == "'" + FORMULA.casefold()
    assert (first["prolific_study_id"], first["prolific_session_id"]) == ("'+1+1", "'-2+3")
    assert first["attempt_id"] == "'-1-attempt-id" and first["PosX"] == "100.0"
    assert (second["mturk_assignment_id"], second["mturk_hit_id"]) == ("'=A1", "'-h")
    for row in sessions + attempts:
        assert not any(cell.startswith(("=", "+", "-", "@")) for cell in row.values())
    data = client.get("/api/admin/export/data.json", headers=auth()).json()
    assert data["sessions"][0]["recruiter_id"] == FORMULA.casefold()
    assert json.loads(data["sessions"][0]["params_json"]) == prolific
    assert data["attempts"][0]["attempt_id"] == "-1-attempt-id"
    notes = {r["column"]: r["description"] for r in data["dictionary"] if r["table"] == "attempts"}
    assert "spreadsheets do not run it as a formula" in notes["recruiter_id"]


def test_spreadsheet_safe_is_reversible_and_leaves_numbers_alone() -> None:
    for text in ("=1", "+1", "-1", "@a", "\t=1", "\r=1", "＝1", "'=1", "'"):
        assert spreadsheet_safe(text) == "'" + text
    for value in ("plain", "1-2", "", -3.5, 0, None):
        assert spreadsheet_safe(value) == ("" if value is None else value)


@pytest.mark.parametrize("value", ["a\x00b", "\x00", "x\x1b[31m", "bell\x07", "\ud800", "tab\there", "del\x7f"])
def test_control_characters_and_lone_surrogates_are_refused_on_both_databases(client, value: str) -> None:
    raw = json.dumps({"params": {"PROLIFIC_PID": value}})  # \u escapes: the JSON is valid, the text is not
    r = client.post("/api/sessions", content=raw, headers={"Content-Type": "application/json"})
    err = assert_error(r, 422, "validation_error")
    assert err["detail"]["errors"][0]["field"] == "body.params.PROLIFIC_PID"
    assert "control character" in err["message"] or "surrogate" in err["message"]
    assert client.get("/api/admin/sessions", headers=auth()).json() == []


@pytest.mark.parametrize("data", ['{"v": NaN}', '{"v": [1, {"w": Infinity}]}', '{"v": -Infinity}', '{"v": 1e400}',
                                  '{"v": "a\\u0000b"}', '{"a\\u0000": 1}', '{"v": 18446744073709551616}',
                                  '{"v": ' + "[" * 12 + "]" * 12 + "}"])
def test_event_data_is_json_every_database_stores(client, data: str) -> None:
    p = Participant.start(client)
    raw = '{"events": [{"type": "other", "data": ' + data + "}]}"
    r = client.post(p.url("/events"), content=raw, headers={"Content-Type": "application/json"})
    err = assert_error(r, 422, "validation_error")
    assert err["detail"]["errors"][0]["field"].startswith("body.events.0.data")
    assert [e["type"] for e in _csv(client, "events")] == []


def test_an_id_no_session_can_have_is_404_not_a_server_error(client) -> None:
    for sid in ("%00", "a%00b", "%ED%A0%80", "x" * 64, "0123456789abcdeF"):
        assert_error(client.get(f"/api/admin/sessions/{sid}", headers=auth()), 404, "unknown_session")
    assert_error(client.get("/api/sessions/%00"), 404, "unknown_session")


def test_invalid_utf8_is_the_documented_invalid_json(client) -> None:
    p = Participant.start(client)
    encoded_surrogate = b'{"events": [{"type": "blur", "data": {"v": "\xed\xa0\x80"}}]}'  # UTF-8 forbids these
    for raw in (b'{"params": {"PROLIFIC_PID": "\xff"}}', encoded_surrogate):
        path = "/api/sessions" if b"params" in raw else p.url("/events")
        r = client.post(path, content=raw, headers={"Content-Type": "application/json"})
        assert_error(r, 400, "invalid_json")


@pytest.mark.parametrize(("change", "field"), [({"x": "300"}, "x"), ({"trial_index": "0"}, "trial_index"),
                                               ({"x": True}, "x"), ({"client_time_ms": "5"}, "client_time_ms"),
                                               ({"tool": 1}, "tool"), ({"y": None}, "y")])
def test_types_are_strict(client, change: dict, field: str) -> None:
    p = Participant.start(client)
    p.begin()
    err = assert_error(p.post("/placements", dict(GOOD, **change)), 422, "validation_error")
    assert field in err["message"]
    assert p.state()["trial"]["attempts"] == []


def test_consent_must_be_a_boolean(client) -> None:
    p = Participant.start(client)
    for agree in ("yes", 1, "true", None):
        assert_error(p.post("/consent", {"agree": agree}), 422, "validation_error")
    assert p.state()["phase"] == "consent"
    assert_error(client.post("/api/sessions", json={"client": {"screen_width": "1920"}}), 422, "validation_error")


@pytest.mark.parametrize("submit_to", [
    "https://evilmturk.com", "javascript://www.mturk.com/%0Aalert(1)", "http://www.mturk.com",
    "https://www.mturk.com.evil.example", "https://www.mturk.com:8443", "https://user@www.mturk.com",
    "https://mturk.com", "//www.mturk.com", "https://www.mturk.com:99999", ""])
def test_mturk_submit_goes_only_to_mturks_own_origins(submit_to: str) -> None:
    assert mturk_submit_url(submit_to) is None


def test_mturk_origins_accepted_are_rebuilt_from_the_host() -> None:
    assert mturk_submit_url("https://www.mturk.com/") == "https://www.mturk.com/mturk/externalSubmit"
    assert mturk_submit_url("https://workersandbox.mturk.com/anything?x=1") == (
        "https://workersandbox.mturk.com/mturk/externalSubmit")


def test_a_forged_turk_submit_to_gets_no_submit_form(client, clock: FakeClock) -> None:
    params = {"workerId": "W9", "assignmentId": "A9", "hitId": "h", "turkSubmitTo": "https://evilmturk.com"}
    p = Participant.start(client, params=params)
    state = p.begin()
    while state["phase"] != "done":
        clock.advance(121)
        state = p.post("/next", {"trial_index": state["trial"]["index"]}).json()
    assert state["completion"]["mturk"] is None and state["completion"]["code"] == "SAMPLE-DONE"


def test_levels_sent_to_participants_carry_no_concept(client) -> None:
    p = Participant.start(client)
    level = p.begin()["trial"]["level"]
    assert "concept" not in level and "solutions" not in level and "intended_solutions" not in level


def test_the_same_recruiter_id_trimmed_or_in_another_case_resumes_the_unfinished_session(client) -> None:
    p = Participant.start(client, params={"PROLIFIC_PID": "5F3aBc", "SESSION_ID": "s1"})
    p.begin()
    assert p.place(*MISSING).status_code == 200
    sid = p.state()["session_id"]
    r = client.post("/api/sessions", json={"params": {"PROLIFIC_PID": " 5f3abc\u00a0", "SESSION_ID": "s1 "}})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["resumed"] and body["state"]["session_id"] == sid and body["token"] != p.token
    assert [a["outcome"] for a in body["state"]["trial"]["attempts"]] == ["not_solved"]
    assert_error(client.get(p.url()), 404, "unknown_session")  # the old device's token no longer works
    q = Participant(client, body["token"])
    assert q.place(*SOLVING).status_code == 200
    assert len(client.get("/api/admin/sessions", headers=auth()).json()) == 1
    reloads = [e for e in _csv(client, "events") if e["type"] == "reload"]
    assert '"via": "recruiter_id"' in reloads[-1]["data_json"]
    # MTurk worker ids fold to upper case
    Participant.start(client, params={"workerId": "a1b2", "assignmentId": "x"})
    assert client.post("/api/sessions", json={"params": {"workerId": "A1B2 ", "assignmentId": "x"}}).status_code == 200


def test_a_finished_session_is_not_resumed(client) -> None:
    p = Participant.start(client, params={"PROLIFIC_PID": "abc"})
    assert p.post("/consent", {"agree": False}).status_code == 200
    r = client.post("/api/sessions", json={"params": {"PROLIFIC_PID": "ABC "}})
    assert_error(r, 409, "already_participated")


def test_an_attempt_id_belongs_to_one_trial(client, clock: FakeClock) -> None:
    p = Participant.start(client)
    p.begin()
    assert p.place(*SOLVING, attempt_id="practice-attempt").status_code == 200
    clock.advance(1)
    state = p.post("/next", {"trial_index": 0}).json()
    assert state["trial"]["index"] == 1
    r = p.place(*SOLVING, attempt_id="practice-attempt")  # same tool and position, now on trial 1
    err = assert_error(r, 409, "attempt_id_reused")
    assert err["detail"]["trial_index"] == 0
    assert p.state()["trial"]["attempts"] == []
