"""Model predictions off the server's process: a dedicated, lazily started, single-worker process pool.

The server never imports ``analysis``: the worker functions below import it *inside the worker process*
(the one adapter to the model is ``analysis.model.predict``). One worker, separate from the simulation pool,
so a prediction (seconds of noisy rollouts) never delays a participant's placement more than one CPU's share.
The first task of a new pool asks the worker for the model parameters' fingerprint, part of the cache key;
until it answers (a few seconds after the start) requests are answered "pending" without a job.
The worker runs the model's shipped parameters unless the predictor is given others (``NAME=VALUE`` texts,
``VTLAB_MODEL_PARAMS``); they are parsed in the worker, so a wrong one is the worker's start error.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import secrets
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any, Literal, get_args

# the model variants of analysis.model.variants (a test checks that the two lists agree)
VariantName = Literal["full", "ps", "pm", "sm", "prior", "guess", "ssup"]
VARIANT_NAMES: tuple[str, ...] = get_args(VariantName)


_worker_params: tuple[str, ...] = ()  # (in the worker) the NAME=VALUE texts it was started with


def _init_worker(params: tuple[str, ...] = ()) -> None:
    # one BLAS thread, and the worker ends itself if the server dies without closing the pool
    from analysis.parallel import start_local_worker

    global _worker_params
    _worker_params = params
    start_local_worker()


def _model_params() -> Any:
    """(in the worker) The model parameters: the shipped ones with the worker's texts on top."""
    from analysis.model.params import ModelParams

    return ModelParams.from_strings(_worker_params)


def model_fingerprint() -> str:
    """(in the worker) A hash of every model parameter the predictions depend on."""
    from analysis.model.predict import params_fingerprint

    text = json.dumps(params_fingerprint(_model_params()), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def compute(level_json: str, variant: str, n: int, seed: int) -> dict[str, Any]:
    """(in the worker) The predicted placements for a level given as canonical JSON, and the time taken."""
    from analysis.model.predict import predict_placements
    from game.level import parse_level

    start = time.perf_counter()
    level = parse_level(json.loads(level_json), "<prediction level>")
    placements = predict_placements(level, variant, n, seed, params=_model_params())
    return {"placements": placements, "seconds": round(time.perf_counter() - start, 3)}


def prediction_seed(level_hash: str, variant: str, n: int, params_hash: str) -> int:
    """A reproducible 63-bit seed per cache key: a recomputation gives the same placements."""
    digest = hashlib.sha256(f"{level_hash}|{variant}|{n}|{params_hash}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


class Predictor:
    """The prediction worker pool and the jobs running in it (by job id); thread-safe."""

    def __init__(self, params: Sequence[str] = ()) -> None:
        """params: model parameters other than the shipped ones, as ``NAME=VALUE`` (``--param``'s form)."""
        self.params = tuple(params)
        self.runner_id = secrets.token_hex(8)  # names this process's jobs in the database (their lease)
        self._lock = threading.Lock()
        self._pool: ProcessPoolExecutor | None = None
        self._fingerprint: Future[str] | None = None
        self._jobs: dict[str, Future[dict[str, Any]]] = {}
        self.submitted = 0  # computations started by this predictor

    def _ensure_pool(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._pool is None:
                # spawn, not fork: the server has threads
                ctx = multiprocessing.get_context("spawn")
                self._pool = ProcessPoolExecutor(1, mp_context=ctx, initializer=_init_worker, initargs=(self.params,))
                self._fingerprint = self._pool.submit(model_fingerprint)  # first in the queue
            return self._pool

    def params_hash(self, wait: float = 0.5) -> str | None:
        """The model parameters' fingerprint, or None while the worker is still starting (after ``wait`` s).

        Raises what the worker raised if it could not start or import the model.
        """
        self._ensure_pool()
        assert self._fingerprint is not None
        try:
            return self._fingerprint.result(timeout=wait)
        except TimeoutError:
            return None

    def running(self, job_id: str) -> bool:
        with self._lock:
            return job_id in self._jobs

    def running_jobs(self) -> list[str]:
        with self._lock:
            return list(self._jobs)

    def submit(
        self,
        job_id: str,
        level_json: str,
        variant: str,
        n: int,
        seed: int,
        on_done: Callable[[Future[dict[str, Any]]], None],
    ) -> None:
        """Start a job unless it is already running; ``on_done`` gets its future (also when it failed)."""
        pool = self._ensure_pool()
        with self._lock:
            if job_id in self._jobs:
                return
            fut = pool.submit(compute, level_json, variant, n, seed)
            self._jobs[job_id] = fut
            self.submitted += 1

        def finished(f: Future[dict[str, Any]]) -> None:
            try:
                on_done(f)
            finally:
                with self._lock:
                    self._jobs.pop(job_id, None)

        fut.add_done_callback(finished)

    def close(self) -> None:
        """Stop the worker; unfinished jobs stay pending in the database and restart on the next request."""
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
