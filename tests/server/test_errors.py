"""Every bad input gets a 4xx in the one error shape; nothing recorded is lost or changed."""

from __future__ import annotations

import json

import pytest

from server.samples import SOLVING
from tests.server.conftest import ADMIN, Participant, auth


def assert_error(r, status: int, code: str | None = None) -> dict:
    assert r.status_code == status, r.text
    body = r.json()
    assert set(body) == {"error"} and set(body["error"]) == {"code", "message", "detail"}
    assert isinstance(body["error"]["message"], str) and body["error"]["message"]
    assert isinstance(body["error"]["detail"], dict)
    if code is not None:
        assert body["error"]["code"] == code
    return body["error"]


GOOD = {"trial_index": 0, "level_id": "P", "tool": "obj1", "x": 450.0, "y": 300.0, "client_time_ms": 5.0,
        "attempt_id": "good-attempt-1"}


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"x": "NaN"}, "x"),
        ({"y": 1e9}, "y"),
        ({"tool": ""}, "tool"),
        ({"attempt_id": "short"}, "attempt_id"),
        ({"client_time_ms": -1}, "client_time_ms"),
        ({"extra": 1}, "extra"),
        ({"trial_index": "zero"}, "trial_index"),
        ({"level_id": "../etc/passwd"}, "level_id"),
    ],
)
def test_bad_placements_are_422_and_name_the_field(client, change: dict, field: str) -> None:
    p = Participant.start(client)
    p.begin()
    body = dict(GOOD, **change)
    raw = json.dumps(body).replace('"NaN"', "NaN")
    r = client.post(p.url("/placements"), content=raw, headers={"Content-Type": "application/json"})
    err = assert_error(r, 422, "validation_error")
    assert field in err["message"]
    assert p.state()["trial"]["attempts"] == []


def test_missing_fields_and_broken_json(client) -> None:
    p = Participant.start(client)
    p.begin()
    err = assert_error(p.post("/placements", {"tool": "obj1"}), 422, "validation_error")
    assert {e["field"] for e in err["detail"]["errors"]} >= {"body.x", "body.attempt_id"}
    r = client.post(p.url("/placements"), content=b"{not json", headers={"Content-Type": "application/json"})
    assert_error(r, 400, "invalid_json")
    assert_error(client.post("/api/sessions", json=[1, 2]), 422, "validation_error")


def test_unknown_session_path_and_method(client) -> None:
    assert_error(client.get("/api/sessions/nope"), 404, "unknown_session")
    assert_error(client.post("/api/sessions/nope/placements", json=GOOD), 404, "unknown_session")
    assert_error(client.get("/api/nothing"), 404, "not_found")
    assert_error(client.delete("/api/experiment"), 405, "method_not_allowed")


def test_oversized_body_is_413_and_changes_nothing(client) -> None:
    p = Participant.start(client)
    p.begin()
    assert p.place(*SOLVING).status_code == 200
    huge = {"events": [{"type": "other", "data": {"blob": "x" * 70_000}}]}
    assert_error(p.post("/events", huge), 413, "body_too_large")
    assert len(p.state()["trial"]["attempts"]) == 1


def test_admin_endpoints_need_the_token(client) -> None:
    for path in ("/api/admin/sessions", "/api/admin/stats", "/api/admin/export/attempts.csv",
                 "/api/admin/export/data.json"):
        assert_error(client.get(path), 401, "unauthorized")
        assert_error(client.get(path, headers={"Authorization": "Bearer " + ADMIN[:-1]}), 401, "unauthorized")
        assert client.get(path, headers=auth()).status_code == 200
    assert_error(client.get("/api/admin/sessions/unknown", headers=auth()), 404, "unknown_session")
    assert_error(client.get("/api/admin/export/secrets.csv", headers=auth()), 422, "validation_error")


def test_rate_limit_per_session(db_url, sample_dir, experiment, simulator, clock) -> None:
    from server.db import upgrade
    from server.main import create_app
    from tests.server.conftest import TestClient, make_settings

    upgrade(db_url)
    app = create_app(make_settings(db_url, sample_dir, placement_rate=0.5, placement_burst=2),
                     experiment=experiment, simulator=simulator, clock=clock)
    with TestClient(app) as c:
        p, q = Participant.start(c), Participant.start(c)
        p.begin()
        q.begin()
        assert p.place(100, 300).status_code == 200
        assert p.place(110, 300).status_code == 200
        err = assert_error(p.place(120, 300), 429, "rate_limited")
        assert err["detail"]["retry_after_ms"] > 0
        assert q.place(100, 300).status_code == 200  # another session is not affected
        assert len(p.state()["trial"]["attempts"]) == 2


def test_a_changed_level_or_another_experiment_is_refused_not_mixed(db_url, sample_dir, experiment, simulator,
                                                                    tmp_path) -> None:
    from game.level import write_level
    from server.db import upgrade
    from server.experiment import load_experiment
    from server.main import create_app
    from server.samples import sample_level, write_sample_experiment
    from server.simulator import Simulator
    from tests.server.conftest import TestClient, make_settings

    upgrade(db_url)
    settings = make_settings(db_url, sample_dir)
    with TestClient(create_app(settings, experiment=experiment, simulator=simulator)) as c:
        p = Participant.start(c)
        p.begin()
        assert p.place(100, 300).status_code == 200
    # the same experiment restarted with an edited practice level
    edited = tmp_path / "edited"
    write_sample_experiment(edited)
    write_level(sample_level("P", ball_x=123.0), edited / "P.json")
    exp2 = load_experiment(edited / "experiments" / "sample.yaml", edited)
    with TestClient(create_app(settings, experiment=exp2, simulator=Simulator(exp2.levels.values(), 0))) as c:
        p.client = c
        assert_error(p.place(110, 300), 409, "level_changed")
    # another experiment on the same database
    other = tmp_path / "other"
    exp3 = load_experiment(write_sample_experiment(other, experiment_id="other"), other)
    with TestClient(create_app(settings, experiment=exp3, simulator=Simulator(exp3.levels.values(), 0))) as c:
        assert_error(c.get(p.url()), 409, "other_experiment")
        p.client = c
        assert_error(p.post("/placements", GOOD), 409, "other_experiment")


def test_oversized_streamed_body_without_length_is_refused(client) -> None:
    p = Participant.start(client)

    def chunks():
        yield b'{"events": [{"type": "other", "data": {"blob": "'
        for _ in range(100):
            yield b"x" * 1000
        yield b'"}}]}'

    r = client.post(p.url("/events"), content=chunks(), headers={"Content-Type": "application/json"})
    assert_error(r, 413, "body_too_large")
