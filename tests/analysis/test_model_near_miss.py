"""A near miss outside the goal must not capture the model: real failures that score 0.9.

The landscape is the hard case of the published levels (a ball resting against the *outside* of the
cup scores 0.92-0.94): a wide basin of placements whose every rollout, imagined or real, fails with
reward 0.93, and a small solving region far from it. Before real failures were discounted and
corrected for, the basin's best point became Expected Improvement's incumbent and the best of T,
and runs repeated it nine times out of ten. Legality and tools are those of vtlab's own Catapult
level; the outcomes come from the landscape, so the test is fast and exact.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from analysis.model.agent import run_model
from game.level import load_level
from game.simulate import Outcome, Placement, Result
from tests.analysis.model_helpers import FAST

LEVEL = load_level(Path(__file__).resolve().parents[2] / "levels" / "Catapult.json")
BASIN = (300.0, 450.0)  # the near miss: anything within 70 units of it
SOLUTION = (80.0, 520.0)  # the solving region: within 25 units of it


class NearMissLandscape:
    """``game.simulate``'s signature over a made-up outcome landscape (legality from the real level)."""

    def __init__(self) -> None:
        self.real: list[tuple[str, float, float]] = []

    def __call__(self, level: Any, placement: Placement | None, **kw: Any) -> Result:
        assert placement is not None
        if kw.get("rng") is None:
            self.real.append((placement.tool, placement.x, placement.y))
        if math.dist((placement.x, placement.y), SOLUTION) < 25:
            return Result(Outcome.SOLVED, reward=1.0)
        d = math.dist((placement.x, placement.y), BASIN)
        reward = 0.93 if d < 70 else max(0.0, 0.6 - d / 1000)
        return Result(Outcome.NOT_SOLVED, reward=reward)


def repeats(placements: list[tuple[str, float, float]]) -> int:
    """Later placements with the same tool within 10 units of an earlier one (all earlier ones failed)."""
    return sum(
        any(t == u and math.dist((x, y), (a, b)) <= 10 for u, a, b in placements[:i])
        for i, (t, x, y) in enumerate(placements)
    )


def test_a_real_near_miss_does_not_capture_the_full_model() -> None:
    total_repeats = total_later = in_basin = total_placed = 0
    for seed in range(16):  # over many runs: one run may well spend most of its attempts in a basin this wide
        sim = NearMissLandscape()
        params = FAST.with_(act_threshold=0.9, n_candidates=150, n_local_candidates=30)
        attempts = run_model(LEVEL, "full", params, np.random.default_rng(seed), simulator=sim)
        placed = [(a.tool, a.x, a.y) for a in attempts if not a.success]
        total_repeats += repeats(placed)
        total_later += max(0, len(placed) - 1)
        in_basin += sum(math.dist((x, y), BASIN) < 70 for _, x, y in placed)
        total_placed += len(placed)
    # the basin is 0.93 everywhere and holds 3-5 % of the prior's mass: it may be tried, but not for most
    # of the runs' attempts (48 % here, 31 % with a prior without objects' ends; without the discount
    # of real failures, about 70 %)
    assert in_basin <= 0.55 * total_placed, (in_basin, total_placed)
    # people repeat a failed placement in 12 % of their later attempts; the old model in 90 %
    assert total_repeats <= 0.25 * total_later, total_repeats
