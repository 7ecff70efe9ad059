"""Replay every logged session (participant x level) under one or more model variants.

Each session gets its own seed, derived from the run's seed and the session's names, so results do
not depend on the number of workers, on the order of the input rows, or on which other sessions
were selected; every variant sees the same seed for a session.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from analysis.attempts import HumanAttempt
from analysis.model.params import DEFAULT_PARAMS, ModelParams
from analysis.model.variants import get_variant
from analysis.sessions.density import DEFAULT_DENSITY, DensitySettings
from analysis.sessions.pool import run_tasks
from analysis.sessions.session import AttemptScore, score_session
from game.level import Level


@dataclass(frozen=True)
class SessionTask:
    level: Level
    participant: str
    rows: tuple[HumanAttempt, ...]
    variant: str
    params: ModelParams
    n_samples: int
    seed: int
    density: DensitySettings


def session_seed(seed: int, level: str, participant: str) -> np.random.SeedSequence:
    """The seed of one session: stable across runs, selections and worker counts."""
    return np.random.SeedSequence([seed, zlib.crc32(f"{level}\0{participant}".encode())])


def _score(task: SessionTask) -> list[AttemptScore] | str:
    rng = np.random.default_rng(session_seed(task.seed, task.level.id, task.participant))
    try:
        return score_session(
            task.level,
            task.rows,
            task.variant,
            params=task.params,
            n_samples=task.n_samples,
            rng=rng,
            density=task.density,
        )
    except ValueError as exc:  # a session that does not fit its level is reported, not fatal
        return f"{task.variant}: {exc}"


@dataclass
class SessionsResult:
    scores: list[AttemptScore] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    variants: list[str] = field(default_factory=list)


def replay_sessions(
    rows: Iterable[HumanAttempt],
    levels: dict[str, Level],
    variants: Sequence[str],
    *,
    params: ModelParams = DEFAULT_PARAMS,
    n_samples: int = 50,
    seed: int = 0,
    workers: int = 1,
    participants: Sequence[str] | None = None,
    level_ids: Sequence[str] | None = None,
    density: DensitySettings = DEFAULT_DENSITY,
    progress: bool = False,
) -> SessionsResult:
    """Score every session in ``rows`` (optionally only some participants / levels) under each variant."""
    for v in variants:
        get_variant(v)  # unknown names fail before any work
    if n_samples < 2:
        raise ValueError("n_samples must be at least 2 (a density needs samples to compare with)")
    sessions: dict[tuple[str, str], list[HumanAttempt]] = {}
    for r in rows:
        if participants is not None and r.ID not in participants:
            continue
        if level_ids is not None and r.Trial not in level_ids:
            continue
        sessions.setdefault((r.Trial, r.ID), []).append(r)
    result = SessionsResult(variants=list(variants))
    missing = sorted({lv for lv, _ in sessions if lv not in levels})
    if missing:
        result.notes.append(f"no level file for {', '.join(missing)}: their sessions are skipped")
    tasks = [
        SessionTask(levels[lv], pid, tuple(rs), v, params, n_samples, seed, density)
        for (lv, pid), rs in sorted(sessions.items())
        if lv in levels
        for v in variants
    ]
    for out in run_tasks(_score, tasks, workers=workers, progress=progress, desc="sessions"):
        if isinstance(out, str):
            result.notes.append(out)
        else:
            result.scores.extend(out)
    return result
