"""Many model runs over many levels: in this process, a local process pool, or a Dask cluster.

Each run is a pure function of (level, variant, parameters, run seed), and the run seed is derived
from (base seed, level id, run index) with ``numpy.random.SeedSequence``; results are put back in
(level, run) order. So the same arguments give the same rows whichever way the runs are executed,
and in whatever order they finish. The pool (and its one BLAS/OpenMP thread per worker) is
``analysis.parallel.run_tasks``.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from analysis.model.agent import run_model
from analysis.model.params import DEFAULT_PARAMS, ModelParams
from analysis.model.records import ModelRecord, records_for_run
from analysis.model.variants import get_variant
from analysis.parallel import Progress, run_tasks
from game.level import Level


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
    results = run_tasks(run_task, tasks, workers=workers, scheduler=scheduler, progress=progress)
    return [r for rows in results for r in rows]
