"""``analysis.model.predict``: reproducible model-predicted placements with their noisy success estimates."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.model import DEFAULT_PARAMS
from analysis.model.predict import predict_placements, score
from server.samples import MISSING, SOLVING, sample_level


def test_same_seed_same_placements_sorted_by_reward() -> None:
    level = sample_level("U1")
    a = predict_placements(level, "full", 4, seed=7, rollouts=3)
    assert a == predict_placements(level, "full", 4, seed=7, rollouts=3)
    assert a != predict_placements(level, "full", 4, seed=8, rollouts=3)
    assert len(a) == 4 and [p["reward"] for p in a] == sorted((p["reward"] for p in a), reverse=True)
    for p in a:
        assert set(p) == {"tool", "x", "y", "p_success", "reward"} and p["tool"] in level.tools
        assert p["p_success"] in {0.0, 1 / 3, 2 / 3, 1.0}


def test_score_tells_a_solving_placement_from_a_missing_one() -> None:
    level = sample_level("U1")
    rng = np.random.default_rng(0)
    exact = DEFAULT_PARAMS.with_(collision_direction=0.0, collision_elasticity=0.0)
    assert score(level, "obj1", *SOLVING, exact, 4, rng) == (1.0, 1.0)
    p, reward = score(level, "obj1", *MISSING, exact, 4, rng)
    assert p == 0.0 and reward < 1.0
    # with the shipped imagination's noise the two still come apart, by the share of rollouts that solve
    solving, _ = score(level, "obj1", *SOLVING, DEFAULT_PARAMS, 12, rng)
    missing, _ = score(level, "obj1", *MISSING, DEFAULT_PARAMS, 12, rng)
    assert solving > 0.5 > missing


def test_bad_arguments() -> None:
    level = sample_level("U1")
    with pytest.raises(ValueError, match="n must be at least 1"):
        predict_placements(level, "full", 0, seed=0)
    with pytest.raises(ValueError, match="unknown model variant"):
        predict_placements(level, "best", 1, seed=0)
