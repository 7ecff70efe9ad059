"""Balanced assignment of matched-pair members and the random level order of a new session.

Pure functions: the caller counts how often each pair member is already in use (live sessions that are
started or completed) and passes a generator seeded with the session's recorded seed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from server.experiment import ExperimentDef


@dataclass(frozen=True)
class PlannedTrial:
    index: int
    level_id: str
    practice: bool
    trial_order: int | None
    pair: str | None


def choose_members(
    definition: ExperimentDef, counts: Mapping[str, int], rng: np.random.Generator
) -> dict[str, str]:
    """For each pair, the member used least so far (ties broken at random): pair name -> level id."""
    chosen: dict[str, str] = {}
    for name, (a, b) in definition.pairs.items():
        ca, cb = counts.get(a, 0), counts.get(b, 0)
        if ca == cb:
            chosen[name] = a if rng.random() < 0.5 else b
        else:
            chosen[name] = a if ca < cb else b
    return chosen


def plan_trials(definition: ExperimentDef, members: Mapping[str, str], rng: np.random.Generator) -> list[PlannedTrial]:
    """Practice first (if any), then the unmatched levels and the chosen pair members in a random order."""
    pool: list[tuple[str, str | None]] = [(lid, None) for lid in definition.levels]
    pool += [(members[name], name) for name in definition.pairs]
    order = rng.permutation(len(pool))
    trials: list[PlannedTrial] = []
    if definition.practice:
        trials.append(PlannedTrial(0, definition.practice, True, None, None))
    for k, i in enumerate(order, start=1):
        lid, pair = pool[int(i)]
        trials.append(PlannedTrial(len(trials), lid, False, k, pair))
    return trials
