"""``vtlab bots``: two model-driven participants play a real ``vtlab serve`` over HTTP to the debrief."""

from __future__ import annotations

import csv
import io
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator

import httpx
import pytest

from server.samples import write_sample_experiment
from vtlab.cli import main as vtlab

pytestmark = pytest.mark.slow

ADMIN = "bots-test-admin-token-" + "y" * 16


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A real server: SQLite in a temp folder, a practice level and one trial of the tiny sample levels,
    3 s per level (an unsolved level is waited out)."""
    tmp = tmp_path_factory.mktemp("bots")
    experiment = write_sample_experiment(tmp / "levels", levels=("U1",), pairs={}, time_limit_s=3.0)
    port = _free_port()
    env = dict(os.environ, VTLAB_ADMIN_TOKEN=ADMIN)
    log = tmp / "serve.log"
    cmd = [
        sys.executable,
        "-m",
        "vtlab.cli",
        "serve",
        "--database",
        f"sqlite:///{tmp / 'bots.db'}",
        "--experiment",
        str(experiment),
        "--levels",
        str(experiment.parent.parent),
        "--port",
        str(port),
        "--workers",
        "1",
    ]
    proc = subprocess.Popen(cmd, env=env, stdout=log.open("ab"), stderr=subprocess.STDOUT, start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            if proc.poll() is not None or time.monotonic() > deadline:
                raise AssertionError(f"vtlab serve did not come up:\n{log.read_text()}")
            try:
                if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        yield base
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)


def _export(base: str, table: str) -> list[dict[str, str]]:
    r = httpx.get(f"{base}/api/admin/export/{table}.csv", headers={"Authorization": f"Bearer {ADMIN}"}, timeout=30)
    assert r.status_code == 200, r.text
    return list(csv.DictReader(io.StringIO(r.text)))


def test_two_bots_reach_the_debrief(server: str, capsys: pytest.CaptureFixture[str]) -> None:
    start = time.monotonic()
    code = vtlab(["bots", "--url", server, "--n", "2", "--variant", "full", "--seed", "1", "--experiment-id", "sample"])
    out = capsys.readouterr()
    assert code == 0, out.err
    printed = [line.split("\t") for line in out.out.splitlines()]
    assert len(printed) == 2 and all(c == "SAMPLE-DONE" for _, c in printed), out
    sessions = {row["ID"]: row for row in _export(server, "sessions")}
    ids = [sid for sid, _ in printed]
    for sid in ids:
        s = sessions[sid]
        assert s["phase"] == "done" and s["status"] == "completed" and s["completion_code"] == "SAMPLE-DONE"
        assert s["kind"] == "test"  # bots stay out of balancing by default
        assert s["level_order"].split(";") == ["P", "U1"]
        assert s["user_agent"] == "vtlab-bot/full"
    attempts = [a for a in _export(server, "attempts") if a["ID"] in ids]
    assert {a["ID"] for a in attempts} == set(ids)
    for sid in ids:
        mine = [a for a in attempts if a["ID"] == sid]
        for trial in ("P", "U1"):
            nums = [int(a["AttemptNum"]) for a in mine if a["Trial"] == trial]
            assert nums == list(range(len(nums))) and 1 <= len(nums) <= 10
    assert time.monotonic() - start < 60


def test_wrong_experiment_id_fails_cleanly(server: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert vtlab(["bots", "--url", server, "--n", "1", "--experiment-id", "other"]) == 2
    assert "runs experiment 'sample', not 'other'" in capsys.readouterr().err


def test_bad_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    assert vtlab(["bots", "--url", "http://127.0.0.1:1", "--variant", "best"]) == 2
    assert "unknown model variant" in capsys.readouterr().err
    assert vtlab(["bots", "--url", "127.0.0.1:1"]) == 2
    assert "http(s) URL" in capsys.readouterr().err
