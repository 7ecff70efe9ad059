"""Many model runs over many levels: in this process, a local process pool, or a Dask cluster.

Each run is a pure function of (level, variant, parameters, run seed), and the run seed is derived
from (base seed, level id, run index) with ``numpy.random.SeedSequence``; results are put back in
(level, run) order. So the same arguments give the same rows whichever way the runs are executed,
and in whatever order they finish. Every worker uses one BLAS/OpenMP thread: the machine's cores
are already busy with one run each, and a fixed thread count keeps floating point reproducible.
"""

from __future__ import annotations

import hashlib
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

import numpy as np

from analysis.model.agent import run_model
from analysis.model.params import DEFAULT_PARAMS, ModelParams
from analysis.model.records import ModelRecord, records_for_run
from analysis.model.variants import get_variant
from game.level import Level

Progress = Callable[[int], None]
"""Called with the number of runs just finished."""

_SINGLE_THREAD = False
CONNECT_TIMEOUT = "10s"  # to reach a Dask scheduler


def single_thread() -> None:
    """Limit BLAS/OpenMP to one thread in this process (once; cheap to call again)."""
    global _SINGLE_THREAD
    if not _SINGLE_THREAD:
        from threadpoolctl import threadpool_limits

        # env vars for libraries loaded later; threadpoolctl for those already loaded (numpy's and
        # scipy's OpenBLAS are separate libraries). Oversubscribed BLAS threads made a 20 x 500
        # triangular solve 25x slower on a busy 2-core machine.
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[var] = "1"
        threadpool_limits(limits=1)
        _SINGLE_THREAD = True


def level_key(level_id: str) -> int:
    """A stable 64-bit number for a level id (Python's hash() changes between processes)."""
    return int.from_bytes(hashlib.sha256(level_id.encode("utf-8")).digest()[:8], "little")


def run_seed(base_seed: int, level_id: str, run_index: int) -> int:
    """The seed of run ``run_index`` on ``level_id``: independent streams for every (level, run)."""
    ss = np.random.SeedSequence([int(base_seed), level_key(level_id), int(run_index)])
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))  # 63 bits: fits a signed column


@dataclass(frozen=True)
class RunTask:
    """One model run to do: everything a worker needs, picklable."""

    level: Level
    variant: str
    params: ModelParams
    run_index: int
    seed: int


def run_task(task: RunTask) -> list[ModelRecord]:
    """Do one run and return its rows (the function sent to workers)."""
    single_thread()
    attempts = run_model(task.level, task.variant, task.params, np.random.default_rng(task.seed))
    return records_for_run(task.level.id, task.run_index, attempts, task.variant, task.seed, task.params.max_attempts)


def make_tasks(levels: Sequence[Level], variant: str, params: ModelParams, runs: int, base_seed: int) -> list[RunTask]:
    """Runs ``0..runs-1`` on every level, level by level."""
    get_variant(variant)
    params.validate()
    if runs < 1:
        raise ValueError(f"runs must be at least 1, got {runs}")
    return [
        RunTask(level, variant, params, i, run_seed(base_seed, level.id, i)) for level in levels for i in range(runs)
    ]


def run_many(
    levels: Sequence[Level],
    variant: str = "full",
    params: ModelParams = DEFAULT_PARAMS,
    runs: int = 1,
    seed: int = 0,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Progress | None = None,
) -> list[ModelRecord]:
    """All rows of ``runs`` runs of ``variant`` on each level, in (level, run, attempt) order.

    workers: processes of a local pool (1 = in this process). scheduler: the address of a Dask
    distributed scheduler (``tcp://HOST:PORT``); when given, the runs go there instead.
    """
    tasks = make_tasks(levels, variant, params, runs, seed)
    if scheduler is not None:
        results = _run_dask(tasks, scheduler, progress)
    elif workers <= 1:
        results = []
        for t in tasks:
            results.append(run_task(t))
            if progress:
                progress(1)
    else:
        results = _run_pool(tasks, workers, progress)
    return [r for rows in results for r in rows]


def _run_pool(tasks: list[RunTask], workers: int, progress: Progress | None) -> list[list[ModelRecord]]:
    out: list[list[ModelRecord] | None] = [None] * len(tasks)
    # spawn, not fork: the parent may hold threads (progress bar, BLAS pools) that fork would copy mid-state
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=single_thread) as pool:
        futures = {pool.submit(run_task, t): i for i, t in enumerate(tasks)}
        for fut in as_completed(futures):
            out[futures[fut]] = fut.result()
            if progress:
                progress(1)
    return [rows for rows in out if rows is not None]


def _run_dask(tasks: list[RunTask], scheduler: str, progress: Progress | None) -> list[list[ModelRecord]]:
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise RuntimeError(
            "running on a Dask scheduler needs the dask extra: pip install 'vtlab[dask]' "
            "(or pip install 'dask[distributed]')"
        ) from None
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)  # type: ignore[no-untyped-call]
    except OSError as exc:
        raise RuntimeError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    try:
        futures = client.map(run_task, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        out: list[list[ModelRecord] | None] = [None] * len(tasks)
        for fut in dask_completed(futures):  # type: ignore[no-untyped-call]
            out[index[fut.key]] = fut.result()
            if progress:
                progress(1)
    finally:
        client.close()  # type: ignore[no-untyped-call]
    return [rows for rows in out if rows is not None]
