"""Load benchmark: many simulated participants placing tools over real HTTP against a real ``vtlab serve``.

    python benchmarks/load_placements.py                       # SQLite and PostgreSQL, 50 participants, 60 s
    python benchmarks/load_placements.py --database sqlite     # one backend
    python benchmarks/load_placements.py --participants 100 --interval 2 --duration 30
    python benchmarks/load_placements.py --engine chipmunk7_contacts   # the experiment's engine set
    python benchmarks/load_placements.py --database postgres --servers 2 --participants 200   # two processes

Each participant arrives at a random moment of the first ``ramp`` seconds (default 10), starts a session,
consents, reads the instructions, then places a tool every ``interval``
seconds (first placement at a random offset, so arrivals are spread) for ``duration`` seconds, and moves on
with "next" whenever the level is solved, as the participant's page does. With ``--servers N`` that many
``vtlab serve`` processes share the database and every request goes to the next one in turn (a load balancer
without stickiness: the hardest case for shared state). The participants are driven by ``--clients``
processes (one uvloop event loop each, with aiohttp's client on kept-alive connections and orjson: the clients
run on the same cores as the servers, and httpx's asynchronous client cost about five times the CPU), so the
client is not the bottleneck it becomes in one Python process.
Reported: p50/p95/p99/max placement latency (request sent -> answer with trajectory received), placements
per second, every failed request of any kind (a non-2xx answer, a reset connection), the p99 latency of the
other requests, the clients' event-loop lag (a lagging client inflates the latencies it measures), the CPU
time per placement of the servers, of their simulation workers and of the clients, and the load averages
before and after.
The target on a 2-core machine: 200 participants every 3 s on two processes, p99 <= 250 ms, no errors.

By default the levels are vtlab's synthetic sample levels (``server.samples``), so the figure measures the
server rather than a particular level; ``--experiment`` runs any experiment file instead. ``--engine`` runs a
copy of the experiment file with its ``engine`` set (``original_engine``, the default, or ``chipmunk7_contacts``;
the former names ``faithful`` and ``original`` are accepted too).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import aiohttp
import httpx
import orjson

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


class Failed(Exception):
    """A request of the participant's flow that did not get the answer the flow needs."""


@dataclass(frozen=True, slots=True)
class Answer:
    """A complete HTTP answer: its status and its whole body."""

    status_code: int
    content: bytes

    def json(self) -> Any:
        return orjson.loads(self.content)

    @property
    def text(self) -> str:
        return self.content.decode("utf-8", "replace")


JSON_HEADERS = {"Content-Type": "application/json"}


class Driver:
    """One participant's HTTP requests, each to the next server in turn; records latencies and failures."""

    def __init__(self, session: aiohttp.ClientSession, bases: list[str], k: int,
                 out: dict[str, list]):  # type: ignore[type-arg]
        self.session, self.bases, self.turn, self.out = session, bases, k, out

    async def request(self, kind: str, path: str, body: object, ok: tuple[int, ...] = (200, 201),
                      counted: bool = True) -> Answer:
        base = self.bases[self.turn % len(self.bases)]
        self.turn += 1
        t0 = time.perf_counter()
        try:
            # the body is read inside the try: an answer cut short (ClientPayloadError) is no answer either
            async with self.session.post(base + path, data=orjson.dumps(body), headers=JSON_HEADERS) as resp:
                r = Answer(resp.status, await resp.read())
        except (aiohttp.ClientError, TimeoutError) as exc:  # reset, closed, malformed, or the 30 s timeout
            self.out["errors"].append(f"{kind}: {type(exc).__name__}: {exc}")
            raise Failed from None
        dt = time.perf_counter() - t0
        if r.status_code not in ok:
            self.out["errors"].append(f"{kind}: {r.status_code} {r.text[:200]}")
            raise Failed
        if counted:
            self.out["placement" if kind == "placement" else "other"].append(dt)
        return r


async def participant(d: Driver, k: int, interval: float, until: float, counted_from: float, ramp: float) -> None:
    rng = random.Random(k)
    await asyncio.sleep(rng.uniform(0, ramp))  # arrivals spread over the ramp, as a study's link fills up
    try:
        r = await d.request("start", "/api/sessions", {"params": {"PROLIFIC_PID": f"bench-{k}-{secrets.token_hex(3)}"}})
        token = r.json()["token"]
        await d.request("consent", f"/api/sessions/{token}/consent", {"agree": True})
        state = (await d.request("instructions", f"/api/sessions/{token}/instructions", {})).json()
    except Failed:
        return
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
        try:
            # an illegal placement (422) is a complete answer too (the level's own geometry)
            r = await d.request("placement", f"/api/sessions/{token}/placements", body, ok=(200, 422),
                                counted=time.monotonic() >= counted_from)
            if r.status_code == 422 and r.json()["error"]["code"] != "illegal_placement":
                d.out["errors"].append(f"placement: 422 {r.text[:200]}")
            elif r.status_code == 200 and r.json()["trial"]["can_advance"]:
                state = (await d.request("next", f"/api/sessions/{token}/next", {"trial_index": trial["index"]})).json()
        except Failed:
            pass
        await asyncio.sleep(max(0.0, interval - (time.perf_counter() - t0)))


async def _drive(bases: list[str], ks: range, interval: float, duration: float, warmup: float, ramp: float,
                 start: float) -> dict[str, list]:  # type: ignore[type-arg]
    out: dict[str, list] = {"placement": [], "other": [], "errors": [], "lag": []}  # type: ignore[type-arg]
    # idle connections are given up after 20 s, before the server's 30 s (VTLAB_KEEP_ALIVE_S) close them: a
    # request sent on a connection at the moment the server closes it fails with a reset (a browser resends it,
    # the participant's page retries it with the same attempt id; aiohttp resends no POST, so it counts an
    # error). limit=0: a connection for every request in flight (the default 100 would queue requests in the
    # client at 200 participants and count the wait as the server's latency).
    connector = aiohttp.TCPConnector(limit=0, keepalive_timeout=20.0)
    session = aiohttp.ClientSession(connector=connector, timeout=aiohttp.ClientTimeout(total=30))

    async def lag_probe() -> None:  # how late this client's event loop wakes up: its own overload
        while True:
            t = time.perf_counter()
            await asyncio.sleep(0.05)
            out["lag"].append(time.perf_counter() - t - 0.05)

    probe = asyncio.get_running_loop().create_task(lag_probe())
    try:
        until = start + warmup + duration
        await asyncio.gather(*(participant(Driver(session, bases, k, out), k, interval, until, start + warmup, ramp)
                               for k in ks))
    finally:
        await session.close()
    probe.cancel()
    return out


def _client_process(bases: list[str], ks: range, interval: float, duration: float, warmup: float, ramp: float,
                    start: float, results: multiprocessing.Queue[dict[str, list]]) -> None:  # type: ignore[type-arg]
    wait = start - time.time()
    if wait > 0:
        time.sleep(wait)
    import uvloop  # uvicorn's event loop (installed with uvicorn[standard]): the client's loop costs less CPU too

    cpu = time.process_time()
    with asyncio.Runner(loop_factory=uvloop.new_event_loop) as runner:
        out = runner.run(_drive(bases, ks, interval, duration, warmup, ramp, time.monotonic()))
    out["cpu_s"] = [time.process_time() - cpu]  # the client's own CPU: it shares the machine with the servers
    results.put(out)


def drive(bases: list[str], n: int, interval: float, duration: float, warmup: float, ramp: float,
          clients: int) -> dict[str, object]:
    """Run ``n`` participants from ``clients`` processes, all starting at the same moment."""
    ctx = multiprocessing.get_context("spawn")
    results: multiprocessing.Queue[dict[str, list]] = ctx.Queue()  # type: ignore[type-arg]
    start = time.time() + 3.0  # every client process has started by then
    procs = [ctx.Process(target=_client_process, args=(bases, range(i, n, clients), interval, duration, warmup,
                                                          ramp, start, results)) for i in range(clients)]
    for p in procs:
        p.start()
    parts = [results.get(timeout=duration + warmup + 300) for _ in procs]
    for p in procs:
        p.join(timeout=30)
    lat = sorted(x for part in parts for x in part["placement"])
    other = sorted(x for part in parts for x in part["other"])
    lag = sorted(x for part in parts for x in part["lag"])
    errors = [e for part in parts for e in part["errors"]]
    client_cpu = sum(x for part in parts for x in part["cpu_s"])
    n_all = max(1, len(lat) * (duration + warmup) / duration)

    def pct(values: list[float], p: float) -> float:
        return round(1000 * values[min(len(values) - 1, int(p * len(values)))], 1) if values else float("nan")

    return {"placements": len(lat), "errors": len(errors), "first_errors": errors[:3],
            "placements_per_s": round(len(lat) / duration, 2), "p50_ms": pct(lat, 0.50), "p95_ms": pct(lat, 0.95),
            "p99_ms": pct(lat, 0.99), "max_ms": round(1000 * lat[-1], 1) if lat else None,
            "mean_ms": round(1000 * statistics.fmean(lat), 1) if lat else None,
            "other_requests": len(other), "other_p99_ms": pct(other, 0.99),
            "client_lag_p99_ms": pct(lag, 0.99), "client_cpu_ms_per_placement": round(1000 * client_cpu / n_all, 1), "client_lag_max_ms": round(1000 * lag[-1], 1) if lag else None}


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
        if args.servers > 1:
            raise SystemExit("SQLite is the embedded database of one server process: --servers > 1 needs "
                             "--database postgres")
        url = f"sqlite:///{tmp / 'bench.db'}"
    else:
        url, schema = postgres_schema_url()
    workers = args.workers or max(1, (os.cpu_count() or 1) // args.servers)
    ports = [free_port() for _ in range(args.servers)]
    procs: list[subprocess.Popen[bytes]] = []
    try:
        for port in ports:  # one after the other: the first migrates the database
            procs.append(start_server(url, experiment, levels, port, workers))
        load_before = os.getloadavg()
        before = [cpu_seconds(p.pid) for p in procs]
        result = drive([f"http://127.0.0.1:{port}" for port in ports], args.participants, args.interval,
                       args.duration, args.warmup, args.ramp, args.clients)
        after = [cpu_seconds(p.pid) for p in procs]
        load_after = os.getloadavg()
        # CPU per placement is the load-independent figure: on a busy machine latency also measures the neighbours
        n_all = max(1, int(result["placements"]) * (args.duration + args.warmup) / args.duration)  # type: ignore[call-overload]
        for part in ("server", "workers"):
            used = sum(a[part] - b[part] for a, b in zip(after, before, strict=True))
            result[f"{'server' if part == 'server' else 'worker'}_cpu_ms_per_placement"] = round(1000 * used / n_all, 1)
    finally:
        for proc in procs:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=30)
        if schema:
            drop_schema(schema)
    return {"backend": backend, "engine": args.engine or "file's", "servers": args.servers, "workers": workers,
            "participants": args.participants, "interval_s": args.interval, "duration_s": args.duration,
            "warmup_s": args.warmup, "ramp_s": args.ramp, "load_before": [round(x, 2) for x in load_before],
            "load_after": [round(x, 2) for x in load_after], "cpus": os.cpu_count(), **result}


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
    ap.add_argument("--ramp", type=float, default=10.0,
                    help="the participants arrive (start their sessions) at random moments over these first seconds")
    ap.add_argument("--warmup", type=float, default=15.0,
                    help="seconds at the start (the ramp and the first placements) whose latencies are not counted; "
                    "errors are always counted")
    ap.add_argument("--servers", type=int, default=1, help="vtlab serve processes on the one database (PostgreSQL)")
    ap.add_argument("--workers", type=int, help="simulation workers of each server (default: CPUs / servers)")
    ap.add_argument("--clients", type=int, default=2, help="client processes the participants are spread over")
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
    print(f"\n{'backend':9} {'servers':>7} {'people':>6} {'placements':>10} {'per s':>7} {'p50 ms':>7} {'p95 ms':>7} "
          f"{'p99 ms':>7} {'max ms':>7} {'errors':>6} {'other p99':>9} {'client lag p99':>14} "
          f"{'cpu ms/placement (server+sim)':>30} {'client cpu ms':>13} {'load before':>16} {'load after':>16}")
    for r in results:
        print(f"{r['backend']:9} {r['servers']:>7} {r['participants']:>6} {r['placements']:>10} {r['placements_per_s']:>7} "
              f"{r['p50_ms']:>7} {r['p95_ms']:>7} {r['p99_ms']:>7} {r['max_ms']:>7} {r['errors']:>6} "
              f"{r['other_p99_ms']:>9} {r['client_lag_p99_ms']:>14} "
              f"{str(r['server_cpu_ms_per_placement']) + ' + ' + str(r['worker_cpu_ms_per_placement']):>30} "
              f"{r['client_cpu_ms_per_placement']:>13} "
              f"{' '.join(map(str, r['load_before'])):>16} {' '.join(map(str, r['load_after'])):>16}")  # type: ignore[call-overload]
    print(json.dumps(results))
    ok = all(r["errors"] == 0 and float(r["p99_ms"]) <= 250 for r in results)  # type: ignore[arg-type]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
