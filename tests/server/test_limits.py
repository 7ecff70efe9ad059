"""Limits that hold: kept in the database (so several server processes share them), per session and per client
address, for placements (replays included, answered without simulating), events (count and bytes) and session
creation; idle sessions become abandoned and leave the balancing."""

from __future__ import annotations

import csv
import io
import threading
from collections.abc import Iterator
from typing import Any

import pytest

from server.db import make_engine, transaction, upgrade, write_sessionmaker
from server.limits import Bucket, Limiter
from server.main import create_app
from server.samples import MISSING, SOLVING
from server.services.sessions import member_counts
from server.simulator import Simulator
from tests.server.conftest import FakeClock, Participant, TestClient, auth, make_settings
from tests.server.test_errors import assert_error


class CountingSimulator:
    """The suite's simulator, counting the placements it runs."""

    def __init__(self, inner: Simulator):
        self.inner = inner
        self.runs = 0

    def run(self, *args: Any, **kwargs: Any) -> Any:
        self.runs += 1
        return self.inner.run(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


@pytest.fixture
def app_with(db_url, sample_dir, experiment, simulator, clock) -> Iterator[Any]:
    upgrade(db_url)
    clients: list[TestClient] = []

    def make(**settings: Any) -> tuple[TestClient, CountingSimulator]:
        counting = CountingSimulator(simulator)
        app = create_app(make_settings(db_url, sample_dir, **settings), experiment=experiment,
                         simulator=counting, clock=clock)  # type: ignore[arg-type]
        c = TestClient(app)
        c.__enter__()
        clients.append(c)
        return c, counting

    yield make
    for c in clients:
        c.__exit__(None, None, None)


def test_replays_spend_the_limit_and_are_never_simulated_again(app_with, clock: FakeClock) -> None:
    c, sim = app_with(placement_rate=0.5, placement_burst=3)
    p = Participant.start(c)
    p.begin()
    assert p.place(*MISSING, attempt_id="replayed-id-1").status_code == 200
    assert sim.runs == 1
    for _ in range(2):
        again = p.place(*MISSING, attempt_id="replayed-id-1")
        assert again.status_code == 200 and again.json()["replayed"]
    assert sim.runs == 1  # answered from the stored row
    err = assert_error(p.place(*MISSING, attempt_id="replayed-id-1"), 429, "rate_limited")
    assert err["detail"]["limit"] == "placements" and err["detail"]["per"] == "session"
    clock.advance(2)  # one token back
    assert p.place(*SOLVING).status_code == 200 and sim.runs == 2


def test_refused_placements_spend_the_limit_too(app_with) -> None:
    c, sim = app_with(placement_rate=0.01, placement_burst=2)
    p = Participant.start(c)
    p.begin()
    for _ in range(2):
        assert_error(p.place(*MISSING, trial_index=5), 409, "wrong_trial")
    assert_error(p.place(*MISSING), 429, "rate_limited")
    assert sim.runs == 0


def test_placements_are_limited_per_client_address(app_with) -> None:
    c, _ = app_with(placement_rate=0.01, placement_burst=2, address_factor=1.5)  # 3 per address
    p, q = Participant.start(c), Participant.start(c)
    p.begin()
    q.begin()
    assert p.place(100, 300).status_code == 200 and p.place(110, 300).status_code == 200
    assert q.place(100, 300).status_code == 200
    err = assert_error(q.place(110, 300), 429, "rate_limited")
    assert err["detail"]["per"] == "address"
    r = q.place(120, 300)
    assert int(r.headers["Retry-After"]) >= 1


def test_events_are_limited_in_count_and_bytes(app_with, clock: FakeClock) -> None:
    c, _ = app_with(events_rate=1.0, events_burst=150, event_bytes_rate=100.0, event_bytes_burst=64 * 1024)
    p = Participant.start(c)
    assert p.post("/events", {"events": [{"type": "blur"}] * 100}).status_code == 200
    err = assert_error(p.post("/events", {"events": [{"type": "blur"}] * 51}), 429, "rate_limited")
    assert err["detail"]["limit"] == "events"
    clock.advance(200)  # the count's bucket full again
    big = {"events": [{"type": "other", "data": {"blob": "x" * 400}} for _ in range(50)]}  # ~21 KB stored
    assert p.post("/events", big).status_code == 200
    assert p.post("/events", big).status_code == 200
    err = assert_error(p.post("/events", big), 429, "rate_limited")  # 64 KiB of bytes spent
    assert err["detail"]["limit"] == "event_bytes"
    events = list(csv.DictReader(io.StringIO(c.get("/api/admin/export/events.csv", headers=auth()).text)))
    assert len(events) == 200


def test_session_creation_is_limited_per_address(app_with, clock: FakeClock) -> None:
    c, _ = app_with(sessions_per_address_rate=0.1, sessions_per_address_burst=3)
    Participant.start(c, params={"PROLIFIC_PID": "p1"})
    Participant.start(c)
    assert c.post("/api/sessions", json={"params": {"PROLIFIC_PID": "p1"}}).status_code == 200  # a resume counts
    err = assert_error(c.post("/api/sessions", json={}), 429, "rate_limited")
    assert err["detail"]["limit"] == "address_sessions"
    clock.advance(10)
    assert c.post("/api/sessions", json={}).status_code == 201
    assert len(c.get("/api/admin/sessions", headers=auth()).json()) == 3


def test_the_limit_holds_across_server_processes(db_url) -> None:
    """Two engines (as two processes have) taking from one bucket at once never take more than the burst."""
    upgrade(db_url)
    limiter = Limiter({"placements": Bucket(rate=0.001, burst=10)})
    engines = [make_engine(db_url) for _ in range(2)]
    factories = [write_sessionmaker(e) for e in engines]
    taken: list[bool] = []
    lock = threading.Lock()

    def worker(k: int) -> None:
        for _ in range(10):
            with transaction(factories[k % 2]) as db:
                ok = limiter.take(db, "placements", "session:1", 1000.0) == 0
            with lock:
                taken.append(ok)

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for e in engines:
        e.dispose()
    assert len(taken) == 40 and sum(taken) == 10


def test_the_bucket_refills_and_answers_the_wait(db_url) -> None:
    upgrade(db_url)
    limiter = Limiter({"b": Bucket(rate=2.0, burst=2)})
    engine = make_engine(db_url)
    factory = write_sessionmaker(engine)
    with transaction(factory) as db:
        assert limiter.take(db, "b", "k", 0.0) == 0 and limiter.take(db, "b", "k", 0.0) == 0
        assert limiter.take(db, "b", "k", 0.0) == pytest.approx(0.5)
        assert limiter.take(db, "b", "k", 0.5) == 0  # half a second later one token is back
        assert limiter.take(db, "b", "other", 0.5) == 0  # buckets are per key
        assert limiter.take(db, "b", "k", 0.4) > 0  # an earlier clock (another process) refills nothing
        assert limiter.take(db, "b", "k", 100.0, cost=3) == pytest.approx(0.5)  # more than the burst: never
        assert limiter.purge(db, 100.0 + 2 * 24 * 3600) == 2
    engine.dispose()


def test_idle_sessions_are_abandoned_kept_flagged_and_left_out_of_balancing(app_with, clock: FakeClock) -> None:
    c, _ = app_with(abandon_after_minutes=10)
    gone = Participant.start(c, params={"PROLIFIC_PID": "gone", "SESSION_ID": "s"})
    gone.begin()
    assert gone.place(*MISSING).status_code == 200
    stays = Participant.start(c)
    clock.advance(9 * 60)
    stays.begin()  # activity keeps it active
    clock.advance(2 * 60)
    fresh = Participant.start(c)
    assert [s["status"] for s in c.get("/api/admin/sessions", headers=auth()).json()] == [
        "abandoned", "active", "active"]
    ctx = c.app.state.ctx  # type: ignore[attr-defined]
    with transaction(ctx.read) as db:
        assert sum(member_counts(db, ctx.experiment).values()) == 2  # stays and fresh, not gone
    rows = list(csv.DictReader(io.StringIO(c.get("/api/admin/export/sessions.csv", headers=auth()).text)))
    assert [r["status"] for r in rows] == ["abandoned", "active", "active"] and rows[0]["last_seen_at"]
    attempts = list(csv.DictReader(io.StringIO(c.get("/api/admin/export/attempts.csv", headers=auth()).text)))
    assert attempts[0]["session_status"] == "abandoned"
    assert len(attempts) == 1  # kept
    placement = {"trial_index": 0, "level_id": "P", "tool": "obj1", "x": SOLVING[0], "y": SOLVING[1],
                 "client_time_ms": 1.0, "attempt_id": "too-late-attempt"}
    assert_error(gone.post("/placements", placement), 409, "session_abandoned")
    assert_error(c.get(gone.url()), 409, "session_abandoned")
    r = c.post("/api/sessions", json={"params": {"PROLIFIC_PID": "gone", "SESSION_ID": "s"}})
    assert_error(r, 409, "session_abandoned")
    assert fresh.state()["phase"] == "consent"


def test_one_participants_concurrent_requests_are_limited_exactly_and_never_fail(app_with) -> None:
    """Placements (new and replayed) and events at once, from several threads: exactly the burst is admitted,
    the rest is 429, nothing deadlocks or answers 5xx (on PostgreSQL the row locks are taken in one order)."""
    c, sim = app_with(placement_rate=0.001, placement_burst=6, events_rate=0.001, events_burst=100)
    p = Participant.start(c)
    p.begin()
    base = {"trial_index": 0, "level_id": "P", "tool": "obj1", "y": 300.0, "client_time_ms": 1.0}
    codes: list[tuple[str, int]] = []
    lock = threading.Lock()

    def send(k: int) -> None:
        for i in range(4):
            if (k + i) % 3 == 0:
                r = p.post("/events", {"events": [{"type": "blur"}] * 20})
                kind = "events"
            else:
                n = (k * 4 + i) % 9  # some attempt ids are sent twice: replays
                r = p.post("/placements", dict(base, x=60.0 + n, attempt_id=f"concurrent-{n:04d}"))
                kind = "placements"
            with lock:
                codes.append((kind, r.status_code))

    threads = [threading.Thread(target=send, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(code in (200, 429) for _, code in codes), codes
    assert sum(1 for kind, code in codes if kind == "placements" and code == 200) == 6
    assert sum(1 for kind, code in codes if kind == "events" and code == 200) == 5  # 100 events, 20 a request
    stored = p.state()["trial"]["attempts"]
    # a duplicate sent while its twin was being simulated is simulated too, then answered as a replay
    assert len(stored) <= sim.runs <= 6 and sorted(a["attempt_num"] for a in stored) == list(range(len(stored)))
