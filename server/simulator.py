"""The authoritative simulation, off the event loop, in worker processes (one pipe each).

Each worker receives every level of the experiment once (its canonical JSON, keyed by content hash) and a
task names a level by hash, so a task carries a few numbers, not a level. A placement's legality is checked
in the worker too (illegal is a status of ``simulate``), which keeps pymunk out of the server's threads.
Every task also carries the engine settings to run with (a small frozen value): the experiment's engine for
a new placement, the row's own recorded settings when a stored attempt is re-simulated. The worker answers the
run's JSON already encoded: the trajectory (thousands of floats) then crosses the process boundary as one
bytes object, and the server passes it into the answer without decoding or encoding it again.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import threading
from collections.abc import Iterable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.context import BaseContext
from typing import Any

import orjson

from game.level import Level, parse_level
from game.settings import ENGINE_VERSION, WorldSettings
from game.simulate import Placement, no_action_distance, simulate

_LEVELS: dict[str, Level] = {}


@dataclass(frozen=True)
class SimOutcome:
    """What the server needs from one run: the browser's JSON (``result``, encoded: ``Result.to_json()``) and the
    fields of the attempt row."""

    legal: bool
    reason: str | None
    outcome: str
    success_time: float | None
    reward: float | None
    result: bytes

    @property
    def result_json(self) -> dict[str, Any]:
        """The browser's JSON decoded (for the answers that are pydantic models, not the placement's)."""
        decoded: dict[str, Any] = orjson.loads(self.result)
        return decoded


def _init_worker(levels: dict[str, str], baseline: WorldSettings | None = None) -> None:
    """Parse the levels; with ``baseline`` also run each level's no-action baseline now (cached per level
    and settings), so no participant's first placement on a level waits for it (up to ~1.5 s with FAITHFUL)."""
    import json

    for digest, text in levels.items():
        _LEVELS[digest] = parse_level(json.loads(text), f"<level {digest[:12]}>")
        if baseline is not None:
            no_action_distance(_LEVELS[digest], baseline)


def run_placement(level_hash: str, tool: str, x: float, y: float, settings: WorldSettings) -> SimOutcome:
    """Simulate one placement on the level with this content hash (in a worker, or inline).

    The reward's no-action baseline is run with the same settings (``simulate`` caches it per level and
    settings in the worker, so the first placement on a level costs one extra run).
    """
    level = _LEVELS[level_hash]
    result = simulate(level, Placement(tool, x, y), settings=settings)
    return SimOutcome(
        legal=result.legal,
        reason=result.reason,
        outcome=result.outcome.value,
        success_time=result.success_time,
        reward=result.reward,
        result=orjson.dumps(result.to_json()),
    )


class SimulationUnavailable(RuntimeError):
    pass


_TIMEOUT_S = 60.0  # a run this long is a stuck worker: it is replaced and the placement answered 503


def _serve(conn: Connection, levels: dict[str, str], baseline: WorldSettings | None) -> None:
    """A worker process: set up the levels, then answer each task sent on ``conn`` until it is closed."""
    _init_worker(levels, baseline)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return  # the server closed its end (or stopped)
        if task is None:
            conn.send(("ok", None))  # warm_up's ping
            continue
        try:
            answer: tuple[str, Any] = ("ok", run_placement(*task))
        except Exception as exc:  # the server re-raises it (SimulationError: answered 500, nothing recorded)
            answer = ("error", exc)
        try:
            conn.send(answer)
        except Exception as exc:  # an exception that does not pickle: send what it said
            conn.send(("error", RuntimeError(f"{type(exc).__name__} in the simulation worker: {answer[1]!r}")))


class _Worker:
    """One simulation process and the server's end of its pipe."""

    def __init__(self, ctx: BaseContext, levels: dict[str, str], baseline: WorldSettings | None):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(child, levels, baseline), daemon=True,  # type: ignore[attr-defined]
                                   name="vtlab-simulation")
        self.process.start()
        child.close()

    def call(self, task: tuple[Any, ...] | None) -> Any:
        """Send ``task``, wait for its answer; SimulationUnavailable when the worker died or hung."""
        try:
            self.conn.send(task)
            if not self.conn.poll(_TIMEOUT_S):
                raise SimulationUnavailable(f"the simulation took longer than {_TIMEOUT_S:g} s; please retry")
            status, value = self.conn.recv()
        except (EOFError, OSError):
            raise SimulationUnavailable("the simulation worker stopped; please retry the placement") from None
        if status == "error":
            raise value
        return value

    def stop(self, timeout: float = 5.0) -> None:
        self.conn.close()  # the worker's recv ends with EOFError
        self.process.join(timeout)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()


class Simulator:
    """A pool of worker processes that know a set of levels. ``workers=0`` runs inline (only for debugging).

    Each worker is one process with a pipe of its own; a request thread takes an idle worker, sends it the task
    and waits on the pipe for the answer, so a run costs one pickled task, one pickled answer and one wake-up of
    the waiting thread (``concurrent.futures.ProcessPoolExecutor`` adds a manager thread, a feeder thread and
    their wake-ups, about 0.6 ms of the server's CPU per run). A worker that dies or hangs is replaced, and the
    placement it was running is answered 503 ``simulation_unavailable``.
    """

    engine_version = ENGINE_VERSION

    def __init__(self, levels: Iterable[Level], workers: int | None = None, baseline: WorldSettings | None = None):
        """``baseline``: the engine settings whose no-action baselines each worker computes when it starts."""
        self._texts = {lv.content_hash: lv.canonical_json() for lv in levels}
        self._baseline = baseline
        self.workers = max(1, os.cpu_count() or 1) if workers is None else workers
        # spawn, not fork: the server has threads, and forking a threaded process can deadlock
        self._ctx = multiprocessing.get_context("spawn")
        self._idle: queue.Queue[_Worker] = queue.Queue()
        self._all: list[_Worker] = []
        self._lock = threading.Lock()
        self._closed = False
        if self.workers == 0:
            _init_worker(self._texts, baseline)
        for _ in range(self.workers):
            self._start_worker()

    def _start_worker(self) -> None:
        worker = _Worker(self._ctx, self._texts, self._baseline)
        with self._lock:
            self._all.append(worker)
        self._idle.put(worker)

    def knows(self, level_hash: str) -> bool:
        return level_hash in self._texts

    def warm_up(self) -> None:
        """Wait until every worker has started and set up its levels (rather than on a participant's placement)."""
        taken = [self._take() for _ in range(self.workers)]
        try:
            for worker in taken:
                worker.call(None)
        finally:
            for worker in taken:
                self._idle.put(worker)

    def _take(self) -> _Worker:
        if self._closed:
            raise SimulationUnavailable("the server is shutting down")
        try:
            return self._idle.get(timeout=_TIMEOUT_S)
        except queue.Empty:
            raise SimulationUnavailable(f"no simulation worker was free within {_TIMEOUT_S:g} s; please retry") from None

    def run(self, level_hash: str, tool: str, x: float, y: float, *, settings: WorldSettings) -> SimOutcome:
        """Run a placement with these engine settings and wait for it (call from a worker thread, never from the
        event loop)."""
        if self.workers == 0:
            return run_placement(level_hash, tool, x, y, settings)
        worker = self._take()
        try:
            outcome: SimOutcome = worker.call((level_hash, tool, x, y, settings))
        except SimulationUnavailable:
            # the worker died (e.g. killed by the OS) or hung: replace it so later placements work again
            with self._lock:
                self._all.remove(worker)
            worker.stop(timeout=0)
            if not self._closed:
                self._start_worker()
            raise
        except Exception:
            self._idle.put(worker)  # the engine's own error: the worker is fine
            raise
        self._idle.put(worker)
        return outcome

    def close(self) -> None:
        self._closed = True
        with self._lock:
            workers, self._all = self._all, []
        for worker in workers:
            worker.stop()
