"""Several real ``vtlab serve`` processes on one PostgreSQL schema, with requests spread over them: balancing,
retried attempts, the per-level time limit and prediction jobs hold as they do with one process. And SQLite,
the embedded one-process database, refuses a second process."""

from __future__ import annotations

import secrets
import subprocess
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from server.db import upgrade
from server.samples import SOLVING, write_sample_experiment
from tests.server.conftest import PG_URL, auth, postgres_or_skip
from tests.server.serving import Server, children, free_port, serve_command, serve_env, servers, start

pytestmark = [pytest.mark.slow, pytest.mark.postgres]

TIME_LIMIT_S = 8.0  # short, so the time-limit test waits little; long enough for a loaded machine
PAIRS = {"PairA": ("PairA_1", "PairA_2"), "PairB": ("PairB_1", "PairB_2")}


@pytest.fixture(scope="module")
def pg_schema() -> Iterator[str]:
    """One PostgreSQL schema for the module's server processes (dropped afterwards)."""
    postgres_or_skip()
    schema = f"t_{secrets.token_hex(6)}"
    admin = create_engine(PG_URL, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE SCHEMA "{schema}"'))
    url = make_url(PG_URL).update_query_dict({"options": f"-csearch_path={schema}"})
    try:
        yield url.render_as_string(hide_password=False)
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()


@pytest.fixture(scope="module")
def experiment_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_sample_experiment(tmp_path_factory.mktemp("levels"), pairs=PAIRS, time_limit_s=TIME_LIMIT_S)


@pytest.fixture(scope="module")
def two(pg_schema: str, experiment_file: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[list[Server]]:
    with servers(pg_schema, experiment_file, tmp_path_factory.mktemp("logs")) as started:
        yield started


def query(db_url: str, sql: str, **params: Any) -> list[Any]:
    engine = create_engine(db_url)
    try:
        with engine.connect() as conn:
            return list(conn.execute(text(sql), params).all())
    finally:
        engine.dispose()


def at_once(calls: list[Callable[[], Any]]) -> list[Any]:
    """Run the calls in threads released together; their results in order (an exception is a result)."""
    gate = threading.Barrier(len(calls))
    out: list[Any] = [None] * len(calls)

    def run(i: int) -> None:
        gate.wait()
        try:
            out[i] = calls[i]()
        except Exception as exc:  # noqa: BLE001 - reported to the test as a result
            out[i] = exc

    threads = [threading.Thread(target=run, args=(i,)) for i in range(len(calls))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    return out


def begin(base: str, pid: str) -> tuple[str, dict[str, Any]]:
    """Start a live session on this server, consent, read the instructions; the token and the state."""
    r = httpx.post(f"{base}/api/sessions", json={"params": {"PROLIFIC_PID": pid}}, timeout=30)
    assert r.status_code == 201, r.text
    token = r.json()["token"]
    assert httpx.post(f"{base}/api/sessions/{token}/consent", json={"agree": True}, timeout=30).status_code == 200
    r = httpx.post(f"{base}/api/sessions/{token}/instructions", json={}, timeout=30)
    assert r.status_code == 200, r.text
    return token, r.json()


def placement(trial: dict[str, Any], xy: tuple[float, float], attempt_id: str | None = None) -> dict[str, Any]:
    return {"trial_index": trial["index"], "level_id": trial["level_id"], "tool": "obj1", "x": xy[0], "y": xy[1],
            "client_time_ms": 1000.0, "attempt_id": attempt_id or f"att-{secrets.token_hex(6)}"}


def test_pair_members_stay_balanced_under_concurrent_starts_on_both(two: list[Server], pg_schema: str) -> None:
    n = 24
    run = secrets.token_hex(3)

    def create(k: int) -> int:
        r = httpx.post(f"{two[k % 2].base}/api/sessions", json={"params": {"PROLIFIC_PID": f"bal-{run}-{k}"}},
                       timeout=60)
        return r.status_code

    assert at_once([lambda k=k: create(k) for k in range(n)]) == [201] * n  # type: ignore[misc]
    rows = query(pg_schema, "SELECT t.level_id, count(*) FROM trials t JOIN sessions s ON s.id = t.session_id "
                 "WHERE t.pair IS NOT NULL AND s.kind = 'live' AND s.status IN ('active', 'completed') "
                 "GROUP BY t.level_id")
    counts = dict(rows)
    # every start chose the member used least so far (ties at random), so the members' counts never differ by
    # more than one; decisions made side by side on stale counts would pile up on one member
    for a, b in PAIRS.values():
        assert counts.get(a, 0) + counts.get(b, 0) >= n
        assert abs(counts.get(a, 0) - counts.get(b, 0)) <= 1, counts


def test_one_recruiter_id_starting_on_both_at_once_gets_one_session(two: list[Server], pg_schema: str) -> None:
    pid = f"twice-{secrets.token_hex(4)}"

    def create(server: Server, submission: str) -> httpx.Response:
        params = {"PROLIFIC_PID": pid, "SESSION_ID": submission}
        return httpx.post(f"{server.base}/api/sessions", json={"params": params}, timeout=60)

    # four submissions of one person at once: one session, the other three refused
    answers = at_once([lambda s=s, k=k: create(s, f"sub{k}")  # type: ignore[misc]
                       for k, s in enumerate((two[0], two[1], two[0], two[1]))])
    assert sorted(a.status_code for a in answers) == [201, 409, 409, 409], answers
    assert {a.json()["error"]["code"] for a in answers if a.status_code == 409} == {"already_participated"}
    # the same submission four times at once (issue 13: a return by recruiter id resumes): still one session,
    # the others resume it (or, having raced its insert, are refused), never a 500
    pid = f"again-{secrets.token_hex(4)}"
    answers = at_once([lambda s=s: create(s, "one") for s in (two[0], two[1], two[0], two[1])])  # type: ignore[misc]
    codes = sorted(a.status_code for a in answers)
    assert codes.count(201) == 1 and set(codes) <= {200, 201, 409}, answers
    rows = query(pg_schema, "SELECT count(*) FROM sessions WHERE recruiter_id = :rid", rid=pid)
    assert rows[0][0] == 1


def test_a_retried_attempt_sent_to_both_is_recorded_once(two: list[Server], pg_schema: str) -> None:
    for round_ in range(3):
        token, state = begin(two[round_ % 2].base, f"retry-{secrets.token_hex(4)}")
        body = placement(state["trial"], SOLVING)

        def send(server: Server, token: str = token, body: dict[str, Any] = body) -> httpx.Response:
            return httpx.post(f"{server.base}/api/sessions/{token}/placements", json=body, timeout=60)

        answers = at_once([lambda s=s: send(s) for s in (two[0], two[1], two[0], two[1])])  # type: ignore[misc]
        assert all(isinstance(a, httpx.Response) and a.status_code == 200 for a in answers), answers
        bodies = [a.json() for a in answers]
        assert {b["attempt"]["attempt_num"] for b in bodies} == {0}
        assert sorted(b["replayed"] for b in bodies) == [False, True, True, True]
        stored = query(pg_schema, "SELECT count(*) FROM attempts WHERE client_attempt_id = :a", a=body["attempt_id"])
        assert stored[0][0] == 1
        trial = query(pg_schema, "SELECT t.n_attempts FROM trials t JOIN attempts a ON a.trial_id = t.id "
                      "WHERE a.client_attempt_id = :a", a=body["attempt_id"])
        assert trial[0][0] == 1


def test_the_time_limit_holds_with_next_and_placements_on_different_processes(two: list[Server]) -> None:
    a, b = two
    token, state = begin(a.base, f"clock-{secrets.token_hex(4)}")  # the level's clock started by process a
    trial = state["trial"]
    missing = (100.0, 300.0)
    # within the time: b refuses "next", a accepts a placement that does not solve the level
    r = httpx.post(f"{b.base}/api/sessions/{token}/next", json={"trial_index": trial["index"]}, timeout=30)
    assert r.status_code == 409 and r.json()["error"]["code"] == "too_early", r.text
    r = httpx.post(f"{a.base}/api/sessions/{token}/placements", json=placement(trial, missing), timeout=30)
    assert r.status_code == 200 and r.json()["attempt"]["outcome"] != "solved", r.text
    left_ms = r.json()["trial"]["remaining_ms"]
    assert 0 < left_ms <= TIME_LIMIT_S * 1000
    time.sleep(left_ms / 1000 + 0.3)
    # after it: b refuses a placement on the level, a lets the participant move on
    r = httpx.post(f"{b.base}/api/sessions/{token}/placements", json=placement(trial, SOLVING), timeout=30)
    assert r.status_code == 409 and r.json()["error"]["code"] == "time_up", r.text
    r = httpx.post(f"{a.base}/api/sessions/{token}/next", json={"trial_index": trial["index"]}, timeout=30)
    assert r.status_code == 200 and r.json()["trial"]["index"] == trial["index"] + 1, r.text
    # the next level's clock, started by a, is honoured by b: the old level is gone, the new one runs
    nxt = r.json()["trial"]
    r = httpx.post(f"{b.base}/api/sessions/{token}/placements", json=placement(trial, SOLVING), timeout=30)
    assert r.status_code == 409 and r.json()["error"]["code"] == "wrong_trial", r.text
    r = httpx.post(f"{b.base}/api/sessions/{token}/next", json={"trial_index": nxt["index"]}, timeout=30)
    assert r.status_code == 409 and r.json()["error"]["code"] == "too_early", r.text


def test_a_prediction_job_is_computed_once_whichever_process_is_asked(two: list[Server], pg_schema: str) -> None:
    url = "/api/levels/U1/predictions?variant=guess&n=2"
    deadline = time.monotonic() + 120
    job = None
    while job is None and time.monotonic() < deadline:  # until process 0's worker has started and taken a job
        r = httpx.get(two[0].base + url, headers=auth(), timeout=30)
        assert r.status_code in (200, 202), r.text
        if r.status_code == 200 or r.json()["job_id"] != "starting":
            job = r.json()["job_id"]
        else:
            time.sleep(0.3)
    assert job is not None
    runner = query(pg_schema, "SELECT runner FROM predictions WHERE job_id = :j", j=job)[0][0]
    assert runner
    seen: list[int] = []
    body: dict[str, Any] = {}
    while time.monotonic() < deadline:  # polled on the other process only
        r = httpx.get(two[1].base + url, headers=auth(), timeout=30)
        seen.append(r.status_code)
        assert r.status_code in (200, 202), r.text
        assert r.json()["job_id"] in (job, "starting")
        if r.status_code == 200:
            body = r.json()
            break
        time.sleep(0.3)
    assert body.get("status") == "done" and body["job_id"] == job and len(body["placements"]) == 2
    # the other process never took the job over: the process that first took it computed it
    assert query(pg_schema, "SELECT runner, status FROM predictions WHERE job_id = :j", j=job) == [(runner, "done")]
    again = httpx.get(two[0].base + url, headers=auth(), timeout=30)
    assert again.status_code == 200 and again.json() == body


def test_a_sessions_limits_hold_across_both_processes(
    pg_schema: str, experiment_file: Path, tmp_path: Path
) -> None:
    burst = 3
    env = {"VTLAB_PLACEMENT_RATE": "0.01", "VTLAB_PLACEMENT_BURST": str(burst)}
    with servers(pg_schema, experiment_file, tmp_path, env=env) as pair:
        token, state = begin(pair[0].base, f"limit-{secrets.token_hex(4)}")
        statuses = []
        for k in range(2 * burst):  # alternating: each process alone would allow a full burst
            r = httpx.post(f"{pair[k % 2].base}/api/sessions/{token}/placements",
                           json=placement(state["trial"], (100.0 + k, 300.0)), timeout=30)
            statuses.append(r.status_code)
        assert Counter(statuses) == {200: burst, 429: burst}, statuses


def test_the_processes_option_serves_from_several_processes_on_one_port(
    pg_schema: str, experiment_file: Path, tmp_path: Path
) -> None:
    server = start(pg_schema, experiment_file, tmp_path / "serve.log", extra=("--processes", "2"))
    try:
        # uvicorn's supervisor and its two server processes (each with its own simulation worker)
        serving = [c for c in children(server.proc.pid)
                   if "spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes().decode(errors="replace")]
        assert len(serving) == 2, serving
        for _ in range(4):  # a new connection each time: the kernel hands them to either process
            token, state = begin(server.base, f"procs-{secrets.token_hex(4)}")
            r = httpx.post(f"{server.base}/api/sessions/{token}/placements", json=placement(state["trial"], SOLVING),
                           timeout=60)
            assert r.status_code == 200 and r.json()["attempt"]["outcome"] == "solved", r.text
    finally:
        server.stop()


def test_sqlite_refuses_several_processes(tmp_path: Path) -> None:
    experiment = write_sample_experiment(tmp_path / "levels")
    db_url = f"sqlite:///{tmp_path / 'vtlab.db'}"
    cmd = serve_command(db_url, experiment, free_port()) + ["--processes", "2"]
    out = subprocess.run(cmd, env=serve_env(), capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    assert "--processes 2: SQLite is the embedded database of one server process" in out.stderr
    assert "PostgreSQL" in out.stderr


def test_sqlite_refuses_a_second_server_process(tmp_path: Path) -> None:
    experiment = write_sample_experiment(tmp_path / "levels")
    db_url = f"sqlite:///{tmp_path / 'vtlab.db'}"
    upgrade(db_url)
    first = start(db_url, experiment, tmp_path / "first.log")
    try:
        second = subprocess.run(serve_command(db_url, experiment, free_port()), env=serve_env(),
                                capture_output=True, text=True, timeout=120)
        assert second.returncode == 2, second.stderr
        assert f"pid {first.proc.pid}" in second.stderr
        assert "SQLite is the embedded database of one server process" in second.stderr
        assert "PostgreSQL" in second.stderr
        assert httpx.get(f"{first.base}/api/health", timeout=10).status_code == 200  # the first one serves on
    finally:
        first.stop()
    # once the first has stopped, a new process may serve the file
    again = start(db_url, experiment, tmp_path / "again.log")
    again.stop()
