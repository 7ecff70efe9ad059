"""Replay one participant's session on one level against the model, placement by placement.

Before the participant's k-th placement the model's memory holds exactly that participant's k
earlier real outcomes on the level (re-simulated with the authoritative ``game.simulate`` to get
their rewards, as the participant saw them). The model's predictive distribution over the next
placement is sampled (``ModelState.sample_next``) and evaluated at the placement the person made.
Predictions that do not depend on the participant (the first placement; every placement of a
variant without memory) are scored on subsets of one pool of samples per level (``shared``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from analysis.attempts import HumanAttempt
from analysis.model.agent import ImaginedLooks, ModelState
from analysis.model.params import DEFAULT_PARAMS, ModelParams
from analysis.model.variants import get_variant
from analysis.sessions.density import DEFAULT_DENSITY, DensitySettings, PlacementDensity
from game.level import Level
from game.simulate import Placement, simulate


class State(Protocol):
    """What the replay needs of a model state (``analysis.model.agent.ModelState`` has it)."""

    tools: list[str]
    n_real: int

    def tool_index(self, tool: str | int | float) -> int: ...
    def observe_real(self, tool: str | int, x: float, y: float, reward: float | None, *, solved: bool) -> None: ...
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


def history_matters(variant: str) -> bool:
    """Whether the variant's prediction of a placement depends on the participant's earlier outcomes.

    A variant without memory (P+S, Prior, Guess) predicts every placement of a level from the same
    distribution, so one pool of samples per level serves every placement of every participant.
    """
    return get_variant(variant).memory


def subset(pool: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` rows of a pool of independent samples, drawn without replacement: themselves an independent
    sample of the same distribution, so a placement scored on them gets an estimate of the same size
    (and bias) as one scored on ``n`` fresh draws."""
    if len(pool) < n:
        raise ValueError(f"a shared pool of {len(pool)} samples cannot give subsets of {n}")
    return pool[rng.choice(len(pool), size=n, replace=False)]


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
    shared: np.ndarray | None = None,
    looks: ImaginedLooks | None = None,
) -> list[AttemptScore]:
    """Score every placement of one participant on one level under ``variant``.

    ``shared``: a pool of the model's samples for this level with an empty memory (more than
    ``n_samples`` rows; ``ModelState(level, variant, params).sample_next``). Every participant's
    first placement is predicted by that distribution, and -- for a variant without memory (see
    ``history_matters``) -- every later one too, so those placements are scored on ``n_samples``-row
    subsets of the pool instead of fresh draws of the proposal loop. Without it every placement gets
    fresh draws (the same distribution, at the full cost). ``looks``: the level's fresh prior proposals,
    already imagined (``ModelState.draw_looks``), for the draws of the other placements; the state
    must then be a ``ModelState``.
    """
    placements = session_placements(rows)
    if not placements:
        return []
    state = state_factory(level, variant, params)
    if looks is not None:
        if not isinstance(state, ModelState):
            raise TypeError(f"looks need a ModelState, and the state factory gave a {type(state).__name__}")
        state.looks = looks
    for p in placements:
        if p.Tool not in state.tools:
            raise ValueError(
                f"participant {p.ID} on {level.id}: tool {p.Tool!r} is not one of the level's "
                f"tools ({', '.join(state.tools)}); is this the level they played?"
            )
    world = (level.world.width, level.world.height)
    uniform = -math.log(len(state.tools)) - math.log(world[0] * world[1])
    memoryless = not history_matters(variant)
    scores: list[AttemptScore] = []
    for k, p in enumerate(placements):
        if state.n_real != k:  # the contract of the replay: memory = exactly the k earlier outcomes
            raise RuntimeError(f"model state holds {state.n_real} real outcomes before placement {k}")
        if shared is not None and (k == 0 or memoryless):
            samples = subset(shared, n_samples, rng)
        else:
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
            state.observe_real(p.Tool, p.PosX, p.PosY, reward, solved=solved)
    return scores
