"""Replay every logged session (participant x level) under one or more model variants.

The work goes level by level, in two rounds of tasks for ``analysis.parallel.run_tasks`` (local
processes or a Dask cluster):

1. one *pool* per level and variant: ``pool_factor x n_samples`` draws of the model's prediction
   with an empty memory. Every participant's first placement on the level is predicted by that same
   distribution, and so is every placement under a variant without memory (P+S, Prior, Guess); each
   such placement is scored on its own ``n_samples``-subset of the pool (``session.subset``), so it
   costs no model draws. The published table's 1,316 first placements (a fifth of its 5,892) used
   to re-sample that same distribution once each.
   With it, for a variant with memory and simulation (Full, S+M), a pool of *looks*
   (``looks_factor x n_samples`` fresh prior samples, each imagined ``n_rollouts`` times;
   ``analysis.model.agent.ImaginedLooks``): a fresh prior proposal and its rollouts do not depend on
   the memory, so every prediction of the level takes its fresh proposals from there, distinct
   within one prediction. A share ``explore_share`` (0.75 fitted) of the proposals after the first
   placement are fresh, so round 2 imagines only the rest.
2. *batches* of a few sessions of one level and variant: each placement after the first (of a
   variant with memory) gets ``n_samples`` fresh draws from the state holding exactly that
   participant's earlier outcomes.

Sharing makes the scores of different placements of a level correlated (they may draw on the same
looks, and first placements on the same pool); each placement's prediction has the distribution it
would have with fresh draws.

Each session gets its own seed, derived from the run's seed and the session's names, and each pool
its own from the seed and the level, so results do not depend on the number of workers, on the
order of the input rows, on which other sessions were selected, or on how sessions are batched;
every variant sees the same seed for a session.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from analysis.attempts import HumanAttempt
from analysis.model.agent import ImaginedLooks, ModelState
from analysis.model.params import DEFAULT_PARAMS, ModelParams
from analysis.model.variants import get_variant
from analysis.parallel import progress_bar, run_tasks
from analysis.sessions.density import DEFAULT_DENSITY, DensitySettings
from analysis.sessions.session import AttemptScore, history_matters, score_session, session_placements
from game.level import Level

SESSIONS_PER_BATCH = 4  # sessions of one level per task: enough to amortise a task, small enough to balance
# model draws per predicted placement: 2.5x cheaper than the old 50; the density's log-likelihood is then biased
# by about -0.6 nats per placement instead of -0.2 (prior variant, benchmarks/sessions_density.py)
DEFAULT_SAMPLES = 20
DEFAULT_POOL_FACTOR = 8  # a level's shared pool holds this many times n_samples draws
# a level's looks: this many times n_samples; a prediction takes about n_samples x T x explore_share (75 at
# the defaults) of them
DEFAULT_LOOKS_FACTOR = 20


def session_seed(seed: int, level: str, participant: str) -> np.random.SeedSequence:
    """The seed of one session: stable across runs, selections and worker counts."""
    return np.random.SeedSequence([seed, zlib.crc32(f"{level}\0{participant}".encode())])


def pool_seed(seed: int, level: str) -> np.random.SeedSequence:
    """The seed of a level's shared pool (the same for every variant, like a session's seed)."""
    return np.random.SeedSequence([seed, zlib.crc32(level.encode())], spawn_key=(1,))


def looks_seed(seed: int, level: str) -> np.random.SeedSequence:
    """The seed of a level's looks (the same for every variant)."""
    return np.random.SeedSequence([seed, zlib.crc32(level.encode())], spawn_key=(2,))


def shares_looks(variant: str) -> bool:
    """Whether the variant's predictions after a first placement imagine fresh prior proposals
    (memory and simulation, not SSUP's policy): they can take them from a pool of looks."""
    v = get_variant(variant)
    return v.memory and v.simulate and not v.policy


@dataclass(frozen=True)
class PoolTask:
    """Draw a level's shared pool of predictions with an empty memory, and its looks (``looks`` > 0)."""

    level: Level
    variant: str
    params: ModelParams
    size: int
    seed: int
    looks: int = 0


def draw_pool(task: PoolTask) -> tuple[np.ndarray, ImaginedLooks | None, float]:
    """The pool, the looks, and the CPU seconds they took (in the worker that drew them)."""
    start = time.process_time()
    state = ModelState(task.level, task.variant, task.params)
    pool = state.sample_next(task.size, np.random.default_rng(pool_seed(task.seed, task.level.id)))
    looks = None
    if task.looks:
        looks = state.draw_looks(task.looks, np.random.default_rng(looks_seed(task.seed, task.level.id)))
    return pool, looks, time.process_time() - start


@dataclass(frozen=True)
class SessionBatch:
    """Sessions of one level to score under one variant (one task)."""

    level: Level
    variant: str
    params: ModelParams
    n_samples: int
    seed: int
    density: DensitySettings
    pool: np.ndarray
    sessions: tuple[tuple[str, tuple[HumanAttempt, ...]], ...]  # (participant, rows)
    looks: ImaginedLooks | None = None

    @property
    def placements(self) -> int:
        return sum(len(session_placements(rows)) for _, rows in self.sessions)


def score_batch(batch: SessionBatch) -> tuple[list[list[AttemptScore] | str], float]:
    """Each session's scores, or a note for a session that does not fit its level; and the CPU seconds."""
    start = time.process_time()
    out: list[list[AttemptScore] | str] = []
    for participant, rows in batch.sessions:
        rng = np.random.default_rng(session_seed(batch.seed, batch.level.id, participant))
        try:
            out.append(
                score_session(
                    batch.level,
                    rows,
                    batch.variant,
                    params=batch.params,
                    n_samples=batch.n_samples,
                    rng=rng,
                    density=batch.density,
                    shared=batch.pool,
                    looks=batch.looks,
                )
            )
        except ValueError as exc:  # a session that does not fit its level is reported, not fatal
            out.append(f"{batch.variant}: {exc}")
    return out, time.process_time() - start


@dataclass
class SessionsResult:
    """Scores, notes, and per variant the work done: pool draws and CPU seconds of both rounds."""

    scores: list[AttemptScore] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    variants: list[str] = field(default_factory=list)
    pool_draws: dict[str, int] = field(default_factory=dict)
    cpu_pools: dict[str, float] = field(default_factory=dict)
    cpu_sessions: dict[str, float] = field(default_factory=dict)


def _batches(sessions: Sequence[tuple[str, tuple[HumanAttempt, ...]]], variant: str) -> list[slice]:
    # a variant without memory scores every placement from the pool: one task per level is enough
    step = SESSIONS_PER_BATCH if history_matters(variant) else max(1, len(sessions))
    return [slice(i, i + step) for i in range(0, len(sessions), step)]


def replay_sessions(
    rows: Iterable[HumanAttempt],
    levels: dict[str, Level],
    variants: Sequence[str],
    *,
    params: ModelParams = DEFAULT_PARAMS,
    n_samples: int = DEFAULT_SAMPLES,
    pool_factor: int = DEFAULT_POOL_FACTOR,
    looks_factor: int = DEFAULT_LOOKS_FACTOR,
    seed: int = 0,
    workers: int = 1,
    scheduler: str | None = None,
    participants: Sequence[str] | None = None,
    level_ids: Sequence[str] | None = None,
    density: DensitySettings = DEFAULT_DENSITY,
    progress: bool = False,
) -> SessionsResult:
    """Score every session in ``rows`` (optionally only some participants / levels) under each variant.

    workers: local processes; scheduler: a Dask scheduler address instead (``tcp://HOST:PORT``).
    looks_factor: a level's looks hold this many times ``n_samples`` (0 = no looks: every
    prediction imagines its own fresh proposals, as a model run does).
    """
    for v in variants:
        get_variant(v)  # unknown names fail before any work
    if n_samples < 2:
        raise ValueError("n_samples must be at least 2 (a density needs samples to compare with)")
    if pool_factor < 2:
        raise ValueError("pool_factor must be at least 2 (subsets of a pool must differ)")
    if looks_factor < 0:
        raise ValueError("looks_factor must be 0 (no looks) or more")
    by_level: dict[str, dict[str, list[HumanAttempt]]] = {}
    for r in rows:
        if participants is not None and r.ID not in participants:
            continue
        if level_ids is not None and r.Trial not in level_ids:
            continue
        by_level.setdefault(r.Trial, {}).setdefault(r.ID, []).append(r)
    result = SessionsResult(variants=list(variants))
    missing = sorted(lv for lv in by_level if lv not in levels)
    if missing:
        result.notes.append(f"no level file for {', '.join(missing)}: their sessions are skipped")
    sessions = {
        lv: tuple((pid, tuple(rs)) for pid, rs in sorted(by_pid.items()))
        for lv, by_pid in sorted(by_level.items())
        if lv in levels
    }
    # one size for every pool, whatever the selection: a participant's scores do not depend on who else is replayed
    pool_tasks = [
        PoolTask(
            levels[lv], v, params, pool_factor * n_samples, seed, looks_factor * n_samples if shares_looks(v) else 0
        )
        for lv in sessions
        for v in variants
    ]
    result.pool_draws = {v: 0 for v in variants}
    result.cpu_pools = {v: 0.0 for v in variants}
    result.cpu_sessions = {v: 0.0 for v in variants}
    with progress_bar(sum(_size(t) for t in pool_tasks), "shared pools", enabled=progress, unit="draw") as update:
        pools = run_tasks(draw_pool, pool_tasks, workers=workers, scheduler=scheduler, progress=update, weight=_size)
    batches = []
    for task, (pool, looks, cpu) in zip(pool_tasks, pools, strict=True):
        result.pool_draws[task.variant] += task.size
        result.cpu_pools[task.variant] += cpu
        level_sessions = sessions[task.level.id]
        batches += [
            SessionBatch(task.level, task.variant, params, n_samples, seed, density, pool, level_sessions[part], looks)
            for part in _batches(level_sessions, task.variant)
        ]
    total = sum(b.placements for b in batches)
    with progress_bar(total, "sessions", enabled=progress, unit="placement") as update:
        outs = run_tasks(
            score_batch, batches, workers=workers, scheduler=scheduler, progress=update, weight=_placements
        )
    for batch, (scored, cpu) in zip(batches, outs, strict=True):
        result.cpu_sessions[batch.variant] += cpu
        for out in scored:
            if isinstance(out, str):
                result.notes.append(out)
            else:
                result.scores.extend(out)
    order = {v: i for i, v in enumerate(variants)}
    result.scores.sort(key=lambda s: (s.level, s.participant, order[s.variant], s.attempt))
    return result


def _placements(batch: SessionBatch) -> int:
    return batch.placements


def _size(task: PoolTask) -> int:
    return task.size + task.looks // task.params.n_proposals  # a look is one proposal; a draw runs up to T
