"""Load benchmark: many simulated participants placing tools over real HTTP against a real ``vtlab serve``.

    python benchmarks/load_placements.py                       # SQLite and PostgreSQL, 50 participants, 60 s
    python benchmarks/load_placements.py --database sqlite     # one backend
    python benchmarks/load_placements.py --participants 100 --interval 2 --duration 30
    python benchmarks/load_placements.py --engine chipmunk7_contacts   # the experiment's engine set

Each participant starts a session, consents, reads the instructions, then places a tool every ``interval``
seconds (first placement at a random offset, so arrivals are spread) for ``duration`` seconds. Reported:
p50/p95/p99/max placement latency (request sent -> answer with trajectory received), placements per second,
and every non-200 answer. The target on a 2-core machine: 50 participants every 3 s, p99 <= 250 ms, no errors.

By default the levels are vtlab's synthetic sample levels (``server.samples``), so the figure measures the
server rather than a particular level; ``--experiment`` runs any experiment file instead. ``--engine`` runs a
copy of the experiment file with its ``engine`` set (``original_engine``, the default, or ``chipmunk7_contacts``;
the former names ``faithful`` and ``original`` are accepted too).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import secrets
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

PG = "postgresql+psycopg://postgres@127.0.0.1:5432/test"
TOKEN = "bench-" + secrets.token_hex(16)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(db_url: str, experiment: Path, levels: Path, port: int, workers: int | None) -> subprocess.Popen[bytes]:
    # every simulated participant comes from this machine's address: lift the per-address limits
    env = dict(os.environ, VTLAB_ADMIN_TOKEN=TOKEN, VTLAB_ADDRESS_FACTOR="1000", VTLAB_SESSIONS_PER_ADDRESS_BURST="10000")
    cmd = [sys.executable, "-m", "vtlab.cli", "serve", "--database", db_url, "--experiment", str(experiment),
           "--levels", str(levels), "--port", str(port)]
    if workers:
        cmd += ["--workers", str(workers)]
    proc = subprocess.Popen(cmd, env=env, cwd=REPO, start_new_session=True)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"vtlab serve exited with status {proc.returncode}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        time.sleep(0.3)
    raise SystemExit("vtlab serve did not come up within 90 s")


async def participant(c: httpx.AsyncClient, k: int, interval: float, until: float, counted_from: float,
                      lat: list[float], errors: list[str]) -> None:
    r = await c.post("/api/sessions", json={"params": {"PROLIFIC_PID": f"bench-{k}-{secrets.token_hex(3)}"}})
    token = r.json()["token"]
    await c.post(f"/api/sessions/{token}/consent", json={"agree": True})
    state = (await c.post(f"/api/sessions/{token}/instructions", json={})).json()
    rng = random.Random(k)
    await asyncio.sleep(rng.uniform(0, interval))
    i = 0
    while time.monotonic() < until and state["phase"] in ("practice", "trials"):
        trial = state["trial"]
        tools = list(trial["level"]["tools"]) if trial.get("level") else ["obj1"]
        i += 1
        body = {"trial_index": trial["index"], "level_id": trial["level_id"], "tool": rng.choice(tools),
                "x": rng.uniform(30, 380), "y": rng.uniform(160, 560), "client_time_ms": 1000.0 * i,
                "attempt_id": f"b{k}-{i:05d}-{secrets.token_hex(4)}"}
        t0 = time.perf_counter()
        counted = time.monotonic() >= counted_from
        try:
            r = await c.post(f"/api/sessions/{token}/placements", json=body)
        except httpx.HTTPError as exc:
            errors.append(f"{type(exc).__name__}: {exc}")
            await asyncio.sleep(interval)
            continue
        dt = time.perf_counter() - t0
        if r.status_code == 200:
            if counted:
                lat.append(dt)
            if r.json()["trial"]["can_advance"]:
                state = (await c.post(f"/api/sessions/{token}/next", json={"trial_index": trial["index"]})).json()
                if state.get("trial"):
                    trial = state["trial"]
        elif r.status_code == 422 and r.json()["error"]["code"] == "illegal_placement":
            if counted:
                lat.append(dt)  # a refusal is a complete answer too (the level's own geometry)
        else:
            errors.append(f"{r.status_code} {r.text[:200]}")
        await asyncio.sleep(max(0.0, interval - dt))


async def drive(base: str, n: int, interval: float, duration: float, warmup: float) -> dict[str, object]:
    lat: list[float] = []
    errors: list[str] = []
    limits = httpx.Limits(max_connections=n + 10, max_keepalive_connections=n + 10)
    async with httpx.AsyncClient(base_url=base, timeout=30, limits=limits) as c:
        start = time.monotonic()
        until = start + warmup + duration
        await asyncio.gather(*(participant(c, k, interval, until, start + warmup, lat, errors) for k in range(n)))
        elapsed = time.monotonic() - start - warmup
    lat.sort()

    def pct(p: float) -> float:
        return 1000 * lat[min(len(lat) - 1, int(p * len(lat)))] if lat else float("nan")

    return {"placements": len(lat), "errors": len(errors), "first_errors": errors[:3],
            "placements_per_s": round(len(lat) / elapsed, 2), "p50_ms": round(pct(0.50), 1),
            "p95_ms": round(pct(0.95), 1), "p99_ms": round(pct(0.99), 1), "max_ms": round(1000 * lat[-1], 1) if lat else None,
            "mean_ms": round(1000 * statistics.fmean(lat), 1) if lat else None}


def cpu_seconds(pid: int) -> dict[str, float]:
    """CPU time (user + system) used so far by the server process and, separately, by its children."""
    tick = os.sysconf("SC_CLK_TCK")

    def stat(p: int) -> tuple[int, float]:
        fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
        return int(fields[1]), (int(fields[11]) + int(fields[12])) / tick  # ppid, utime + stime

    out = {"server": stat(pid)[1], "workers": 0.0}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid, cpu = stat(int(entry.name))
            except (OSError, IndexError, ValueError):
                continue
            if ppid == pid:
                out["workers"] += cpu
    return out


def postgres_schema_url() -> tuple[str, str]:
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url

    schema = f"bench_{secrets.token_hex(4)}"
    eng = create_engine(PG, isolation_level="AUTOCOMMIT")
    with eng.connect() as conn:
        conn.execute(text(f'CREATE SCHEMA "{schema}"'))
    eng.dispose()
    url = make_url(PG).update_query_dict({"options": f"-csearch_path={schema}"}).render_as_string(hide_password=False)
    return url, schema


def drop_schema(schema: str) -> None:
    from sqlalchemy import create_engine, text

    eng = create_engine(PG, isolation_level="AUTOCOMMIT")
    with eng.connect() as conn:
        conn.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
    eng.dispose()


def run_one(backend: str, args: argparse.Namespace, experiment: Path, levels: Path, tmp: Path) -> dict[str, object]:
    schema = None
    if backend == "sqlite":
        url = f"sqlite:///{tmp / 'bench.db'}"
    else:
        url, schema = postgres_schema_url()
    port = free_port()
    proc = start_server(url, experiment, levels, port, args.workers)
    try:
        before = cpu_seconds(proc.pid)
        result = asyncio.run(drive(f"http://127.0.0.1:{port}", args.participants, args.interval, args.duration,
                                   args.warmup))
        after = cpu_seconds(proc.pid)
        # CPU per placement is the load-independent figure: on a busy machine latency also measures the neighbours
        n_all = max(1, int(result["placements"]) * (args.duration + args.warmup) / args.duration)
        result["server_cpu_ms_per_placement"] = round(1000 * (after["server"] - before["server"]) / n_all, 1)
        result["worker_cpu_ms_per_placement"] = round(1000 * (after["workers"] - before["workers"]) / n_all, 1)
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
        if schema:
            drop_schema(schema)
    return {"backend": backend, "engine": args.engine or "file's", "participants": args.participants,
            "interval_s": args.interval, "duration_s": args.duration, "warmup_s": args.warmup, "load_average_1m": os.getloadavg()[0],
            "cpus": os.cpu_count(), **result}


def with_engine(experiment: Path, engine: str, tmp: Path) -> Path:
    """A copy of the experiment file with its ``engine`` set (levels are still loaded from ``--levels``)."""
    import yaml

    text = experiment.read_text(encoding="utf-8")
    data = json.loads(text) if experiment.suffix == ".json" else yaml.safe_load(text)
    data["engine"] = engine
    out = tmp / f"{experiment.stem}-{engine}.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--database", choices=["sqlite", "postgres", "both"], default="both")
    ap.add_argument("--participants", type=int, default=50)
    ap.add_argument("--interval", type=float, default=3.0)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--warmup", type=float, default=5.0,
                    help="seconds at the start (50 sessions starting at once) whose latencies are not counted; "
                    "errors are always counted")
    ap.add_argument("--workers", type=int, help="simulation workers of the server (default: one per CPU)")
    ap.add_argument("--experiment", type=Path, help="experiment file (default: synthetic sample levels)")
    ap.add_argument("--levels", type=Path, default=REPO / "levels")
    ap.add_argument("--engine", choices=["original_engine", "chipmunk7_contacts", "faithful", "original"],
                    help="set the experiment's engine (default: the file's own, the default engine for the sample "
                         "levels)")
    args = ap.parse_args()
    from server.samples import write_sample_experiment

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if args.experiment:
            experiment, levels = args.experiment, args.levels
        else:
            experiment, levels = write_sample_experiment(tmp / "levels"), tmp / "levels"
        if args.engine:
            experiment = with_engine(experiment, args.engine, tmp)
        backends = ["sqlite", "postgres"] if args.database == "both" else [args.database]
        results = [run_one(b, args, experiment, levels, tmp) for b in backends]
    print(f"\n{'backend':9} {'placements':>10} {'per s':>7} {'p50 ms':>7} {'p95 ms':>7} {'p99 ms':>7} {'max ms':>7} "
          f"{'errors':>6} {'cpu ms/placement (server+sim)':>30} {'load avg':>8}")
    for r in results:
        print(f"{r['backend']:9} {r['placements']:>10} {r['placements_per_s']:>7} {r['p50_ms']:>7} {r['p95_ms']:>7} "
              f"{r['p99_ms']:>7} {r['max_ms']:>7} {r['errors']:>6} "
              f"{str(r['server_cpu_ms_per_placement']) + ' + ' + str(r['worker_cpu_ms_per_placement']):>30} "
              f"{r['load_average_1m']:>8.1f}")
    print(json.dumps(results))
    ok = all(r["errors"] == 0 and float(r["p99_ms"]) <= 250 for r in results)  # type: ignore[arg-type]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
