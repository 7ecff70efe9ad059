"""The authoritative simulation, off the event loop, in a pool of worker processes.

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
import threading
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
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


class Simulator:
    """A process pool that knows a set of levels. ``workers=0`` runs inline (only for debugging)."""

    engine_version = ENGINE_VERSION

    def __init__(self, levels: Iterable[Level], workers: int | None = None, baseline: WorldSettings | None = None):
        """``baseline``: the engine settings whose no-action baselines each worker computes when it starts."""
        self._texts = {lv.content_hash: lv.canonical_json() for lv in levels}
        self._baseline = baseline
        self.workers = max(1, os.cpu_count() or 1) if workers is None else workers
        self._lock = threading.Lock()
        self._pool: ProcessPoolExecutor | None = None
        if self.workers == 0:
            _init_worker(self._texts, baseline)
        else:
            self._pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        # spawn, not fork: the server has threads, and forking a threaded process can deadlock
        ctx = multiprocessing.get_context("spawn")
        return ProcessPoolExecutor(self.workers, mp_context=ctx, initializer=_init_worker,
                                   initargs=(self._texts, self._baseline))

    def knows(self, level_hash: str) -> bool:
        return level_hash in self._texts

    def warm_up(self) -> None:
        """Start every worker now rather than on the first participant's placement."""
        if self._pool is not None:
            list(self._pool.map(_noop, range(self.workers * 2)))

    def run(self, level_hash: str, tool: str, x: float, y: float, *, settings: WorldSettings) -> SimOutcome:
        """Run a placement with these engine settings and wait for it (call from a worker thread, never from the
        event loop)."""
        if self._pool is None:
            return run_placement(level_hash, tool, x, y, settings)
        pool = self._pool
        try:
            return pool.submit(run_placement, level_hash, tool, x, y, settings).result(timeout=60)
        except BrokenProcessPool:
            # a worker died (e.g. killed by the OS): replace the pool so later placements work again
            with self._lock:
                if self._pool is pool:
                    self._pool = self._new_pool()
            raise SimulationUnavailable("the simulation worker stopped; please retry the placement") from None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _noop(i: int) -> int:
    return i
