"""Run independent tasks in order, in this process or over a local process pool, with a progress bar.

Results come back in task order whatever the number of workers, and every task carries its own
seed, so one worker and many give the same numbers. Workers use one BLAS/OpenMP thread each: with
two cores, nested threading only makes the GP fits slower (ssr-model.md §4).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

from tqdm import tqdm

T = TypeVar("T")
R = TypeVar("R")


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _one_thread() -> None:
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)


def run_tasks(
    fn: Callable[[T], R], tasks: Sequence[T], *, workers: int = 1, progress: bool = False, desc: str = "tasks"
) -> Iterator[R]:
    """``fn(task)`` for every task, yielded in task order. ``fn`` must be a module-level function."""
    bar: Any = tqdm(total=len(tasks), desc=desc, disable=not progress, unit="task")
    try:
        if workers <= 1 or len(tasks) <= 1:
            for t in tasks:
                yield fn(t)
                bar.update(1)
            return
        # spawn, not fork: the parent may hold threads (progress bar, BLAS pools) that fork copies mid-state
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(min(workers, len(tasks)), mp_context=ctx, initializer=_one_thread) as pool:
            for r in pool.map(fn, tasks):
                yield r
                bar.update(1)
    finally:
        bar.close()
