"""How often a player repeats a placement that already failed: people against the models.

A *repeat* is a later placement of the same run (participant on a level, or model run) with the same
tool within ``radius`` world units (10 by default) of an earlier placement that failed. The rate is
repeats over all later placements (second and after) up to and including the first success. People
repeat in 12.3 % of their later placements on the 20 original levels; a model that locks onto a near
miss repeats far more (the published SSUP runs: 23.6 %).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from analysis.attempts import MAX_ATTEMPTS, UNSOLVED_TOTAL, HumanAttempt, ModelAttempt

Step = tuple[str, float, float, bool]  # tool, x, y, solved


def repeat_counts(runs: Iterable[Sequence[Step]], radius: float = 10.0) -> tuple[int, int]:
    """(repeats, later placements) over all runs."""
    repeats = later = 0
    for run in runs:
        for i in range(1, len(run)):
            tool, x, y, _ = run[i]
            later += 1
            if any(t == tool and not ok and math.hypot(a - x, b - y) <= radius for t, a, b, ok in run[:i]):
                repeats += 1
    return repeats, later


def repeat_rate(runs: Iterable[Sequence[Step]], radius: float = 10.0) -> float:
    repeats, later = repeat_counts(runs, radius)
    return repeats / later if later else math.nan


def human_runs(rows: Iterable[HumanAttempt]) -> list[list[Step]]:
    """Each participant's placements on each level, in order, up to and including the first success."""
    by: dict[tuple[str, str], list[HumanAttempt]] = {}
    for r in rows:
        by.setdefault((r.Trial, r.ID), []).append(r)
    out = []
    for _, placements in sorted(by.items()):
        run: list[Step] = []
        for r in sorted(placements, key=lambda r: r.AttemptNum):
            run.append((r.Tool, r.PosX, r.PosY, r.SuccessPlace))
            if r.SuccessPlace:
                break
        out.append(run)
    return out


def model_runs(rows: Iterable[ModelAttempt]) -> list[list[Step]]:
    """Each model run's attempts, in order; the last one of a solved run is its success."""
    by: dict[tuple[str, int], list[ModelAttempt]] = {}
    for r in rows:
        if r.AttemptNum < MAX_ATTEMPTS:  # an unsolved published run's 11th placement is not counted
            by.setdefault((r.Trial, r.Idx), []).append(r)
    out = []
    for _, attempts in sorted(by.items()):
        attempts.sort(key=lambda r: r.AttemptNum)
        solved = attempts[-1].TotalAttempts != UNSOLVED_TOTAL
        out.append([(a.Tool, a.PosX, a.PosY, solved and k == len(attempts) - 1) for k, a in enumerate(attempts)])
    return out
