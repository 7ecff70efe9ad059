"""Real ``vtlab serve`` processes for the tests that need them (several on one database, a second on SQLite)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx

from tests.server.conftest import ADMIN


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Server:
    proc: subprocess.Popen[bytes]
    base: str
    log: Path

    def stop(self) -> None:
        try:
            os.killpg(self.proc.pid, signal.SIGTERM)
            self.proc.wait(timeout=30)
        except ProcessLookupError:
            pass
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)


def serve_command(db_url: str, experiment: Path, port: int) -> list[str]:
    return [sys.executable, "-m", "vtlab.cli", "serve", "--database", db_url, "--experiment", str(experiment),
            "--levels", str(experiment.parent.parent), "--port", str(port), "--workers", "1"]


def serve_env(env: Mapping[str, str] | None = None) -> dict[str, str]:
    # every test client is 127.0.0.1: the per-address limits (issue 13) would refuse the tests' many sessions
    out = dict(os.environ, VTLAB_ADMIN_TOKEN=ADMIN, VTLAB_PLACEMENT_RATE="1000", VTLAB_PLACEMENT_BURST="1000",
               VTLAB_SESSIONS_PER_ADDRESS_RATE="1000", VTLAB_SESSIONS_PER_ADDRESS_BURST="1000")
    out.update(env or {})
    return out


def start(db_url: str, experiment: Path, log: Path, env: Mapping[str, str] | None = None,
          extra: tuple[str, ...] = ()) -> Server:
    """A ``vtlab serve`` on a free port (its own process group), once it answers ``/api/health``."""
    port = free_port()
    proc = subprocess.Popen(serve_command(db_url, experiment, port) + list(extra), env=serve_env(env), stdout=log.open("ab"),
                            stderr=subprocess.STDOUT, start_new_session=True)
    server = Server(proc, f"http://127.0.0.1:{port}", log)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"vtlab serve exited with {proc.returncode}:\n{log.read_text()}")
        try:
            if httpx.get(f"{server.base}/api/health", timeout=1).status_code == 200:
                return server
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    server.stop()
    raise AssertionError(f"vtlab serve did not come up:\n{log.read_text()}")


def children(pid: int) -> list[int]:
    """The processes whose parent is ``pid``."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


@contextmanager
def servers(db_url: str, experiment: Path, logs: Path, n: int = 2,
            env: Mapping[str, str] | None = None) -> Iterator[list[Server]]:
    """``n`` server processes on one database; all stopped afterwards."""
    started: list[Server] = []
    try:
        for i in range(n):
            started.append(start(db_url, experiment, logs / f"serve{i}.log", env))
        yield started
    finally:
        for s in started:
            s.stop()
