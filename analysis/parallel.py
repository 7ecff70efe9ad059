"""One way to run many independent tasks: in this process, a local pool of worker processes, or a Dask cluster.

    results = run_tasks(simulate_batch, tasks, workers=2)                     # local, spawn-based
    results = run_tasks(simulate_batch, tasks, scheduler="tcp://10.0.0.5:8786")  # Dask (the dask extra)

Results come back in task order whatever the number of workers or the order in which tasks finish,
so a task that carries its own seed gives the same numbers everywhere. ``progress`` is called as
each task finishes, with 1 or the task's ``weight`` (a tqdm bar's ``update``; ``progress_bar``).
``fn`` must be a module-level function and the tasks picklable.

Why spawn and one thread: the local pool starts its workers with ``spawn``, never ``fork``: the
parent may hold threads (a progress bar, BLAS pools, pytest's or a server's) that fork would copy
mid-state. A local worker ends itself when its parent dies without shutting the pool
down (killed by SIGTERM or the OOM killer), so no orphans go on using the cores. Every worker --
local or Dask -- limits BLAS/OpenMP to one thread before its first task:
the cores are already busy with one task each, oversubscribed BLAS threads made the model's GP
algebra up to 25x slower on a busy 2-core machine, and a fixed thread count keeps floating point
reproducible. The experiment server keeps its own long-lived pools (``server.simulator``,
``server.predictions``): they live as long as the app, restart broken workers and never import
analysis.

This module is the lowest layer the callers share (analysis and the ``vtlab`` commands; the domain
package ``game`` imports nothing but pymunk, numpy and pydantic).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from functools import partial
from typing import TypeVar

from tqdm import tqdm

T = TypeVar("T")
R = TypeVar("R")

Progress = Callable[[int], None]
"""Called with the number of tasks just finished."""

CONNECT_TIMEOUT = "10s"  # to reach a Dask scheduler
PARENT_CHECK_SECONDS = 1.0  # how often a local worker checks that the process that started it is alive
_SINGLE_THREAD = False


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def single_thread() -> None:
    """Limit BLAS/OpenMP to one thread in this process (once; cheap to call again).

    Call it in any process that runs the model in a loop; every worker of ``run_tasks`` does.
    """
    global _SINGLE_THREAD
    if _SINGLE_THREAD:
        return
    # env vars for libraries loaded later; threadpoolctl for those already loaded (numpy's and
    # scipy's OpenBLAS are separate libraries)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)
    _SINGLE_THREAD = True


def _exit_when_orphaned(parent: int) -> None:
    while True:
        time.sleep(PARENT_CHECK_SECONDS)
        if os.getppid() != parent:  # re-parented: the parent died without shutting the pool down
            os._exit(1)


def start_local_worker() -> None:
    """The initializer of a local pool's worker: one BLAS thread, and it ends itself when its parent is gone.

    A parent killed by a signal (SIGTERM, the OOM killer) never shuts its pool down: its workers
    would go on with their tasks, using the cores, with no one left to take the results. Every local
    pool that runs the model starts its workers with it (``run_tasks`` and the server's prediction worker).
    """
    single_thread()
    parent = os.getppid()
    threading.Thread(target=_exit_when_orphaned, args=(parent,), name="parent-watch", daemon=True).start()


def _single_threaded(fn: Callable[[T], R], task: T) -> R:
    single_thread()
    return fn(task)


def run_tasks(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    *,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Progress | None = None,
    weight: Callable[[T], int] | None = None,
) -> list[R]:
    """``fn(task)`` for every task, in task order.

    workers: processes of a local pool (1 = in this process, no pool; this process then keeps one
    BLAS/OpenMP thread from here on, like a worker). scheduler: the address of a
    Dask distributed scheduler (``tcp://HOST:PORT``); when given, the tasks go there instead.
    progress: called with ``weight(task)`` (default 1) as each task finishes, e.g. a bar counting
    placements rather than tasks.
    """
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    done: Callable[[int], None] | None = None
    if progress is not None:
        report = progress
        weights = [weight(t) if weight else 1 for t in tasks]

        def done(i: int) -> None:
            report(weights[i])

    if scheduler is not None:
        return _run_dask(fn, tasks, scheduler, done)
    if workers == 1 or len(tasks) <= 1:
        single_thread()
        out: list[R] = []
        for i, task in enumerate(tasks):
            out.append(fn(task))
            if done:
                done(i)
        return out
    return _run_pool(fn, tasks, min(workers, len(tasks)), done)


def _collect(results: dict[int, R], n: int) -> list[R]:
    return [results[i] for i in range(n)]


def _run_pool(fn: Callable[[T], R], tasks: Sequence[T], workers: int, done: Callable[[int], None] | None) -> list[R]:
    ctx = multiprocessing.get_context("spawn")
    results: dict[int, R] = {}
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=start_local_worker) as pool:
        futures = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
        try:
            for fut in as_completed(futures):
                i = futures[fut]
                results[i] = fut.result()
                if done:
                    done(i)
        except BaseException:  # a failed task (or Ctrl-C): do not wait for the queue to drain
            for fut in futures:
                fut.cancel()
            raise
    return _collect(results, len(tasks))


def _run_dask(
    fn: Callable[[T], R], tasks: Sequence[T], scheduler: str, done: Callable[[int], None] | None
) -> list[R]:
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
    results: dict[int, R] = {}
    try:
        # pure=False: equal tasks (e.g. two runs that happen to pickle alike) must each run
        futures = client.map(partial(_single_threaded, fn), list(tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in dask_completed(futures):  # type: ignore[no-untyped-call]
            i = index[fut.key]
            results[i] = fut.result()
            if done:
                done(i)
    finally:
        client.close()  # type: ignore[no-untyped-call]
    return _collect(results, len(tasks))


@contextmanager
def progress_bar(total: int, desc: str, *, enabled: bool = True, unit: str = "task") -> Iterator[Progress]:
    """A tqdm bar on stderr for ``run_tasks``' ``progress``: ``with progress_bar(n, "runs") as update: ...``."""
    bar = tqdm(total=total, desc=desc, unit=unit, disable=not enabled, file=sys.stderr)
    try:
        yield bar.update
    finally:
        bar.close()
