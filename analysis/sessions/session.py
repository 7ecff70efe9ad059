"""Replay one participant's session on one level against the model, placement by placement.

Before the participant's k-th placement the model's memory holds exactly that participant's k
earlier real outcomes on the level (re-simulated with the authoritative ``game.simulate`` to get
their rewards, as the participant saw them). The model's predictive distribution over the next
placement is sampled (``ModelState.sample_next``) and evaluated at the placement the person made.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from analysis.attempts import HumanAttempt
from analysis.model.agent import ModelState
from analysis.model.params import DEFAULT_PARAMS, ModelParams
from analysis.sessions.density import DEFAULT_DENSITY, DensitySettings, PlacementDensity
from game.level import Level
from game.simulate import Placement, simulate


class State(Protocol):
    """What the replay needs of a model state (``analysis.model.agent.ModelState`` has it)."""

    tools: list[str]
    n_real: int

    def tool_index(self, tool: str | int | float) -> int: ...
    def observe_real(self, tool: str | int, x: float, y: float, reward: float) -> None: ...
    def sample_next(self, n: int, rng: np.random.Generator) -> np.ndarray: ...


StateFactory = Callable[[Level, str, ModelParams], State]


def model_state(level: Level, variant: str, params: ModelParams) -> State:
    """The default factory: the SSR model's own state."""
    return ModelState(level, variant, params)


@dataclass(frozen=True)
class AttemptScore:
    """The model's prediction of one human placement."""

    participant: str
    level: str
    variant: str
    attempt: int  # 0-based position in the participant's sequence on the level
    memory: int  # real outcomes the model had observed before predicting this placement
    tool: str
    x: float
    y: float
    log_lik: float
    percentile: float
    p_tool: float
    reward: float  # the placement's re-simulated reward (what went into the memory afterwards)
    solved: bool
    recorded_success: bool
    uniform_log_lik: float  # log-likelihood of the same placement under uniformly random play (a baseline)


def session_placements(rows: Sequence[HumanAttempt]) -> list[HumanAttempt]:
    """A participant's placements on a level in order, up to and including the first success."""
    ordered = sorted(rows, key=lambda r: r.AttemptNum)
    for i, r in enumerate(ordered):
        if r.SuccessPlace:
            return ordered[: i + 1]
    return ordered


def real_outcome(level: Level, p: HumanAttempt, params: ModelParams) -> tuple[float, bool]:
    """Reward and success of a recorded placement, re-simulated noise-free.

    Legality is not re-checked: the participant's browser accepted the placement, and a touching
    tie that our legality test would call illegal must still be replayed (its reward counts).
    """
    res = simulate(
        level, Placement(p.Tool, p.PosX, p.PosY), settings=params.settings, record_every=0, check_legality=False
    )
    return (res.reward if res.reward is not None else 0.0), res.solved


def score_session(
    level: Level,
    rows: Sequence[HumanAttempt],
    variant: str,
    *,
    params: ModelParams = DEFAULT_PARAMS,
    n_samples: int = 50,
    rng: np.random.Generator,
    density: DensitySettings = DEFAULT_DENSITY,
    state_factory: StateFactory = model_state,
) -> list[AttemptScore]:
    """Score every placement of one participant on one level under ``variant``."""
    placements = session_placements(rows)
    if not placements:
        return []
    state = state_factory(level, variant, params)
    for p in placements:
        if p.Tool not in state.tools:
            raise ValueError(
                f"participant {p.ID} on {level.id}: tool {p.Tool!r} is not one of the level's "
                f"tools ({', '.join(state.tools)}); is this the level they played?"
            )
    world = (level.world.width, level.world.height)
    uniform = -math.log(len(state.tools)) - math.log(world[0] * world[1])
    scores: list[AttemptScore] = []
    for k, p in enumerate(placements):
        if state.n_real != k:  # the contract of the replay: memory = exactly the k earlier outcomes
            raise RuntimeError(f"model state holds {state.n_real} real outcomes before placement {k}")
        samples = state.sample_next(n_samples, rng)
        s = PlacementDensity(samples, len(state.tools), world, density).score(state.tool_index(p.Tool), p.PosX, p.PosY)
        reward, solved = real_outcome(level, p, params)
        scores.append(
            AttemptScore(
                p.ID,
                level.id,
                variant,
                k,
                state.n_real,
                p.Tool,
                p.PosX,
                p.PosY,
                s.log_lik,
                s.percentile,
                s.p_tool,
                reward,
                solved,
                p.SuccessPlace,
                uniform,
            )
        )
        if k + 1 < len(placements):  # nothing is predicted after the last placement
            state.observe_real(p.Tool, p.PosX, p.PosY, reward)
    return scores
