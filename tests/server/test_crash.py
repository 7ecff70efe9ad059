"""Crash test: a real ``vtlab serve`` process is SIGKILLed while several clients place tools; after a restart
every acknowledged attempt is in the database and every session resumes where it was."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

from server.samples import write_sample_experiment
from tests.server.conftest import ADMIN

pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _serve(db_url: str, experiment: Path, port: int, log: Path, token: str | None = ADMIN) -> subprocess.Popen[bytes]:
    env = dict(os.environ, VTLAB_PLACEMENT_RATE="1000", VTLAB_PLACEMENT_BURST="1000")
    env.pop("VTLAB_ADMIN_TOKEN", None)
    if token is not None:
        env["VTLAB_ADMIN_TOKEN"] = token
    cmd = [sys.executable, "-m", "vtlab.cli", "serve", "--database", db_url, "--experiment", str(experiment),
           "--levels", str(experiment.parent.parent), "--port", str(port), "--workers", "1"]
    # its own process group, so SIGKILL takes the simulation workers down with it, like a crashed machine
    proc = subprocess.Popen(cmd, env=env, stdout=log.open("ab"), stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"vtlab serve exited with {proc.returncode}:\n{log.read_text()}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    proc.kill()
    raise AssertionError(f"vtlab serve did not come up:\n{log.read_text()}")


def _kill(proc: subprocess.Popen[bytes]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=10)


def test_sigkill_loses_no_acknowledged_attempt(db_url: str, tmp_path: Path) -> None:
    experiment = write_sample_experiment(tmp_path / "levels")
    port = _free_port()
    base = f"http://127.0.0.1:{port}"
    log = tmp_path / "serve.log"
    proc = _serve(db_url, experiment, port, log, token=None)
    # without VTLAB_ADMIN_TOKEN the server made one up and printed it, once
    printed = [line for line in log.read_text().splitlines() if "experimenter token" in line]
    assert len(printed) == 1
    generated = printed[0].rsplit(" ", 1)[1]
    assert len(generated) >= 43
    assert httpx.get(f"{base}/api/admin/sessions", headers={"Authorization": f"Bearer {generated}"}).status_code == 200
    acked: dict[str, list[tuple[str, int]]] = {}
    stop = threading.Event()
    errors: list[str] = []

    def participant(k: int) -> None:
        with httpx.Client(base_url=base, timeout=10) as c:
            token = c.post("/api/sessions", json={"params": {"PROLIFIC_PID": f"crash{k}"}}).json()["token"]
            c.post(f"/api/sessions/{token}/consent", json={"agree": True})
            trial = c.post(f"/api/sessions/{token}/instructions", json={}).json()["trial"]
            acked[token] = []
            i = 0
            while not stop.is_set():
                i += 1
                body = {"trial_index": trial["index"], "level_id": trial["level_id"], "tool": "obj1",
                        "x": 60.0 + (i % 80), "y": 300.0, "client_time_ms": 10.0 * i, "attempt_id": f"c{k}-{i:06d}"}
                try:
                    r = c.post(f"/api/sessions/{token}/placements", json=body)
                except httpx.HTTPError:
                    return  # the server is gone: this placement was never acknowledged
                if r.status_code != 200:
                    errors.append(r.text)
                    return
                acked[token].append((body["attempt_id"], r.json()["attempt"]["attempt_num"]))

    threads = [threading.Thread(target=participant, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    deadline = time.monotonic() + 30
    while sum(len(v) for v in acked.values()) < 40 and time.monotonic() < deadline:
        time.sleep(0.05)
    _kill(proc)  # mid-stream: requests are in flight
    stop.set()
    for t in threads:
        t.join(timeout=20)
    assert not errors, errors
    assert len(acked) == 4 and sum(len(v) for v in acked.values()) >= 40

    proc = _serve(db_url, experiment, port, log)
    assert sum("experimenter token" in line for line in log.read_text().splitlines()) == 1  # a set one is not shown
    try:
        with httpx.Client(base_url=base, timeout=10) as c:
            for token, attempts in acked.items():
                state = c.post(f"/api/sessions/{token}/resume", json={}).json()
                assert state["phase"] == "practice"
                stored = {(a["attempt_num"]) for a in state["trial"]["attempts"]}
                assert {num for _, num in attempts} <= stored
                # numbering has no holes: every stored attempt is a consecutive number from 0
                assert sorted(stored) == list(range(len(stored)))
                # a retry of an acknowledged attempt after the restart is a replay, not a new row
                aid, num = attempts[-1]
                i = int(aid.split("-")[1])
                retry = {"trial_index": 0, "level_id": state["trial"]["level_id"], "tool": "obj1",
                         "x": 60.0 + (i % 80), "y": 300.0, "client_time_ms": 10.0 * i, "attempt_id": aid}
                r = c.post(f"/api/sessions/{token}/placements", json=retry)
                assert r.status_code == 200 and r.json()["replayed"] and r.json()["attempt"]["attempt_num"] == num
            csv_text = c.get("/api/admin/export/attempts.csv", headers={"Authorization": f"Bearer {ADMIN}"}).text
        for attempts in acked.values():
            for aid, _ in attempts:
                assert f",{aid}," in csv_text
    finally:
        _kill(proc)
