"""Model-predicted placements for a level: what the model would do next, and how well it expects it to go.

``predict_placements`` draws ``n`` first placements from the model's predictive distribution (its
proposal loop with imagined rollouts, ``ModelState.sample_next``) and scores each with fresh noisy
rollouts: the share that succeed is the predicted probability of success under noise, the mean
reward the model's reward estimate. The server's predictions endpoint runs this in its own worker
process; it is a pure function of its arguments.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from analysis.model.agent import ModelState
from analysis.model.params import DEFAULT_PARAMS, ModelParams
from game.level import Level
from game.simulate import Placement, simulate

DEFAULT_ROLLOUTS = 10  # scoring rollouts per placement: success shares in steps of 0.1


def params_fingerprint(params: ModelParams = DEFAULT_PARAMS, rollouts: int = DEFAULT_ROLLOUTS) -> dict[str, Any]:
    """Everything the predictions depend on besides level, variant, n and seed (JSON-able)."""
    return {"params": params.as_dict(), "rollouts": rollouts}


def score(
    level: Level, tool: str, x: float, y: float, params: ModelParams, rollouts: int, rng: np.random.Generator
) -> tuple[float, float]:
    """(share of noisy rollouts that solve the level, mean noisy reward) of one placement.

    These are the model's expectations, so the rollouts are imagined ones (``imagined_settings``).
    """
    placement = Placement(tool, x, y)
    solved = 0
    total = 0.0
    for _ in range(rollouts):
        res = simulate(
            level,
            placement,
            settings=params.imagined_settings,
            noise=params.noise,
            rng=rng,
            record_every=0,
            stop_at_rest=params.rest_time,
        )
        solved += int(res.solved)
        total += res.reward if res.reward is not None else 0.0
    return solved / rollouts, total / rollouts


def predict_placements(
    level: Level,
    variant: str,
    n: int,
    seed: int,
    *,
    params: ModelParams = DEFAULT_PARAMS,
    rollouts: int = DEFAULT_ROLLOUTS,
) -> list[dict[str, Any]]:
    """``n`` model-predicted first placements on ``level``, best expected reward first.

    Each item: ``{"tool", "x", "y", "p_success", "reward"}``. The same arguments give the same list.
    """
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    if rollouts < 1:
        raise ValueError(f"rollouts must be at least 1, got {rollouts}")
    rng = np.random.default_rng(seed)
    state = ModelState(level, variant, params)
    samples = state.sample_next(n, rng)
    out: list[dict[str, Any]] = []
    for tool_i, x, y in samples:
        tool = state.tools[int(tool_i)]
        p, reward = score(level, tool, float(x), float(y), params, rollouts, rng)
        out.append(
            {"tool": tool, "x": round(float(x), 3), "y": round(float(y), 3), "p_success": p, "reward": round(reward, 6)}
        )
    # stable sort: ties keep the sampling order, so the list is reproducible
    out.sort(key=lambda d: (-d["reward"], -d["p_success"]))
    return out
