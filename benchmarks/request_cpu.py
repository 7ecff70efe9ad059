"""The server's own CPU per request, by kind of request, over real HTTP against a real ``vtlab serve``.

    python benchmarks/request_cpu.py                          # PostgreSQL, 150 participants
    python benchmarks/request_cpu.py --database sqlite --participants 100
    python benchmarks/request_cpu.py --profile var/spy       # also a py-spy profile of each kind (py-spy installed)

One client sends the participant flow's requests one at a time, kind by kind: ``GET /api/experiment`` (the HTTP
stack's own cost: no database, no simulation), every participant's session
start, then every consent, every instructions, every state read, ``--placements`` missing placements each, one
solving placement each, and every "next". For each kind the server process's CPU time (user + system, from
/proc) is divided by the requests: a figure that, unlike latency, does not depend on what else runs on the
machine (the server is otherwise idle between the requests). The simulation workers' CPU is reported apart.
The levels are vtlab's synthetic sample levels (``server.samples``).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from load_placements import cpu_seconds, drop_schema, free_port, postgres_schema_url, start_server  # noqa: E402

from server.samples import MISSING, SOLVING, write_sample_experiment  # noqa: E402


def measure(pid: int, kind: str, calls: list[Callable[[], object]], spy: Path | None) -> dict[str, object]:
    profiler = None
    if spy is not None:
        spy.mkdir(parents=True, exist_ok=True)
        profiler = subprocess.Popen(["py-spy", "record", "--pid", str(pid), "--format", "raw", "--rate", "500", "--gil",
                                     "--output", str(spy / f"{kind}.txt")], stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL)
        time.sleep(1.0)
    before = cpu_seconds(pid)
    t0 = time.perf_counter()
    for call in calls:
        call()
    wall = time.perf_counter() - t0
    after = cpu_seconds(pid)
    if profiler is not None:
        profiler.send_signal(signal.SIGINT)
        profiler.wait(timeout=60)
    n = max(1, len(calls))
    return {"kind": kind, "requests": len(calls),
            "server_cpu_ms": round(1000 * (after["server"] - before["server"]) / n, 2),
            "worker_cpu_ms": round(1000 * (after["workers"] - before["workers"]) / n, 2),
            "wall_ms": round(1000 * wall / n, 2)}


def run(url: str, participants: int, placements: int, spy: Path | None, tmp: Path) -> list[dict[str, object]]:
    experiment = write_sample_experiment(tmp / "levels")
    port = free_port()
    proc = start_server(url, experiment, tmp / "levels", port, 1)
    base = f"http://127.0.0.1:{port}"
    rows: list[dict[str, object]] = []
    try:
        with httpx.Client(base_url=base, timeout=30) as c:
            def post(path: str, body: object, ok: tuple[int, ...] = (200, 201)) -> httpx.Response:
                r = c.post(path, json=body)
                if r.status_code not in ok:
                    raise SystemExit(f"{path}: {r.status_code} {r.text[:300]}")
                return r

            for _ in range(20):  # warm the server: first requests compile statements and fill caches
                t = post("/api/sessions", {"params": {}}).json()["token"]
                post(f"/api/sessions/{t}/consent", {"agree": True})
                post(f"/api/sessions/{t}/instructions", {})
                c.get(f"/api/sessions/{t}")
            # the HTTP stack alone: a small answer, no database, no simulation
            rows.append(measure(proc.pid, "experiment", [lambda: c.get("/api/experiment")] * participants, spy))
            tokens: list[str] = []
            rows.append(measure(proc.pid, "start", [
                lambda i=i: tokens.append(post("/api/sessions", {"params": {"PROLIFIC_PID": f"cpu{i:06d}"}})
                                          .json()["token"]) for i in range(participants)], spy))
            rows.append(measure(proc.pid, "consent", [
                lambda t=t: post(f"/api/sessions/{t}/consent", {"agree": True}) for t in tokens], spy))
            states: dict[str, dict] = {}  # type: ignore[type-arg]
            rows.append(measure(proc.pid, "instructions", [
                lambda t=t: states.__setitem__(t, post(f"/api/sessions/{t}/instructions", {}).json())
                for t in tokens], spy))
            rows.append(measure(proc.pid, "state", [lambda t=t: c.get(f"/api/sessions/{t}") for t in tokens], spy))

            def place(t: str, k: int, at: tuple[float, float]) -> httpx.Response:
                trial = states[t]["trial"]
                return post(f"/api/sessions/{t}/placements", {
                    "trial_index": trial["index"], "level_id": trial["level_id"], "tool": "obj1", "x": at[0],
                    "y": at[1], "client_time_ms": 1000.0 * (k + 1), "attempt_id": f"cpu-{t[:12]}-{k:04d}"})

            # one placement per session in turn: a session's rate limit (2 per s) never refuses one
            rows.append(measure(proc.pid, "placement", [
                lambda t=t, k=k: place(t, k, MISSING) for k in range(placements) for t in tokens], spy))
            rows.append(measure(proc.pid, "placement_solving", [
                lambda t=t: place(t, placements, SOLVING) for t in tokens], spy))
            rows.append(measure(proc.pid, "next", [
                lambda t=t: post(f"/api/sessions/{t}/next", {"trial_index": states[t]["trial"]["index"]})
                for t in tokens], spy))
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--database", choices=["sqlite", "postgres"], default="postgres")
    ap.add_argument("--participants", type=int, default=150)
    ap.add_argument("--placements", type=int, default=4, help="missing placements per participant")
    ap.add_argument("--profile", type=Path, help="write a py-spy profile (raw, collapsed stacks) per kind here")
    args = ap.parse_args()
    schema = None
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if args.database == "sqlite":
            url = f"sqlite:///{tmp / 'cpu.db'}"
        else:
            url, schema = postgres_schema_url()
        try:
            rows = run(url, args.participants, args.placements, args.profile, tmp)
        finally:
            if schema:
                drop_schema(schema)
    print(f"{'request':18} {'n':>6} {'server cpu ms':>14} {'worker cpu ms':>14} {'wall ms':>8}")
    for r in rows:
        print(f"{r['kind']:18} {r['requests']:>6} {r['server_cpu_ms']:>14} {r['worker_cpu_ms']:>14} {r['wall_ms']:>8}")
    print(json.dumps({"database": args.database, "load": os.getloadavg(), "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
