"""The Sample-Simulate-Remember loop: one model run playing one level like a participant.

Per real attempt the model considers up to T proposals. Each comes from the prior, or -- once the
memory holds something -- is the legal candidate with the highest Expected Improvement among
``n_candidates`` prior samples. With simulation, a proposal is imagined ``n_rollouts`` times with
collision noise and the mean (bounded) reward goes into the memory. The proposal's value is that
estimate plus what the real outcomes nearby teach (``GPMemory.correction``: each real outcome's
difference from what imagination said of that action, never above 0 for a failure) -- so a spot
next to a real failure is worth little however well it is imagined. The model acts as soon as a value
reaches the act threshold, otherwise on the proposal of highest value among the T of this attempt
-- or, with ``fallback_recall``, on a proposal of an earlier attempt, if what the memory now knows
it is worth (``GPMemory.known_values``: imagined, then corrected by the real outcomes since) is
higher: a good idea set aside for a better-looking one that then failed is taken up again.
Without simulation it acts on its first proposal. The real attempt is the noiseless authoritative
``game.simulate``; its value (``memory.real_value``: 1 on success, a discounted reward on failure)
goes into the memory (hyper-parameters are refitted then), and the run ends on success or after
``max_attempts``.

A fresh prior sample tries a tool drawn uniformly, or, with ``tool_lr`` > 0, from the tool weights
the GP memory learns from every value it remembers (``GPMemory.sample_tool``; off by default).

The SSUP variant swaps the GP for a policy (``analysis.model.policy``): proposals are policy
samples (or, with probability ssup_epsilon, prior samples), 4 rollouts each, and every outcome
is a policy-gradient step.

``ModelState`` holds the model's knowledge between real attempts, so the same code plays a run
(``run_model``) and predicts a participant's next placement from their earlier outcomes
(``ModelState.sample_next``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from analysis.model.memory import GPMemory, bounded_reward, real_value
from analysis.model.params import DEFAULT_PARAMS, ModelParams
from analysis.model.policy import PolicyMemory
from analysis.model.prior import Prior, model_prior
from analysis.model.variants import Variant, get_variant
from game.level import Level
from game.simulate import Placement, Result, simulate

Memory = GPMemory | PolicyMemory
Simulator = Callable[..., Result]
"""Anything with ``game.simulate``'s signature (tests inject counting wrappers)."""


@dataclass(frozen=True)
class ModelAttempt:
    """One real attempt of a model run."""

    attempt_num: int  # from 0, as in the published tables
    tool: str
    x: float
    y: float
    success: bool
    reward: float
    imagined_reward: float | None  # the proposal's mean rollout reward (recalled: its known value); None: no sims
    n_proposals: int  # proposals considered for this attempt
    n_rollouts: int  # noisy simulations run for this attempt


@dataclass(frozen=True)
class Choice:
    """The action the model decided to take for its next real attempt, and what it cost."""

    action: np.ndarray  # (tool index, x, y)
    imagined_reward: float | None
    n_proposals: int
    n_rollouts: int


def explores(memory: Memory | None, params: ModelParams, rng: np.random.Generator) -> bool:
    """Whether the next (non-SSUP) proposal is a fresh prior sample: always with nothing remembered,
    otherwise with probability ``explore_share``."""
    return memory is None or len(memory) == 0 or (params.explore_share > 0 and rng.uniform() < params.explore_share)


def recalls(params: ModelParams, rng: np.random.Generator) -> bool:
    """Whether this attempt's fallback may take an earlier attempt's proposal: with probability
    ``fallback_recall`` (no random draw at 0 or 1)."""
    share = params.fallback_recall
    return share >= 1 or (share > 0 and rng.uniform() < share)


def propose(
    prior: Prior, memory: Memory | None, params: ModelParams, rng: np.random.Generator, fresh: bool | None = None
) -> np.ndarray:
    """One legal proposal (tool index, x, y): a prior sample, the best legal EI candidate, or (SSUP)
    a sample of the policy. With a memory, a share ``explore_share`` of proposals are still fresh prior
    samples: Expected Improvement alone kept refining near misses where a fresh look found solutions.
    ``fresh`` gives that choice (``explores``) when the caller has already made it."""
    if isinstance(memory, PolicyMemory):
        return memory.propose(prior, rng)
    if fresh is None:
        fresh = explores(memory, params, rng)
    if fresh or memory is None:
        return prior.sample(rng, fresh_tool(memory, rng))
    candidates = prior.sample_raw(params.n_candidates, rng)
    if params.n_local_candidates:
        candidates = np.vstack([candidates, memory.local_candidates(params.n_local_candidates, rng)])
    ei = memory.expected_improvement(candidates)
    # check legality lazily in EI order: only the first legal one is needed, and candidates inside
    # objects (where EI is high for lack of data) are rejected by the prior's cheap pre-filter
    for i in np.argsort(-ei, kind="stable"):
        tool, x, y = candidates[i]
        if prior.is_legal(int(tool), float(x), float(y)):
            return np.asarray(candidates[i])
    return prior.sample(rng)


def fresh_tool(memory: Memory | None, rng: np.random.Generator) -> int | None:
    """The tool of a fresh prior sample: learned by the GP memory when it learns tools, else the
    prior's uniform choice (None)."""
    if memory is None or isinstance(memory, PolicyMemory) or not memory.learns_tools():
        return None
    return memory.sample_tool(rng)


class ImaginedLooks:
    """Fresh prior samples with their imagined rewards, drawn once and shared by many predictions.

    A fresh prior proposal and its rollouts depend neither on the memory nor on anything remembered
    (the memory only decides *whether* a proposal is fresh, which tool it tries, and what it is worth
    afterwards), so predictions of one level that differ only in their history -- the replay of
    logged sessions -- can take them from one pool instead of imagining their own. Each prediction
    (``start``) takes them in a new random order, so within it they are distinct, as fresh ones would
    be; only when a prediction needs more than the pool holds (of the tool asked for) does an order
    start again.
    """

    def __init__(self, actions: np.ndarray, rewards: np.ndarray):
        self.actions = np.asarray(actions, dtype=float).reshape(-1, 3)
        self.rewards = np.asarray(rewards, dtype=float).reshape(len(self.actions), -1)
        if not len(self.actions):
            raise ValueError("a pool of imagined looks needs at least one")
        self._tools = self.actions[:, 0].astype(int)
        self._order = np.arange(len(self.actions))
        self._used = np.zeros(len(self.actions), dtype=bool)

    def start(self, rng: np.random.Generator) -> None:
        """Begin one prediction: the looks in a new random order."""
        self._order = rng.permutation(len(self.actions))
        self._used[:] = False

    def take(self, rng: np.random.Generator, tool: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The next look (of ``tool``, if given and the pool holds one): (action, its rollouts' rewards)."""
        if tool is not None and not (self._tools == tool).any():
            tool = None  # the tool fits nowhere the prior looked: any look will do
        wanted = ~self._used[self._order]
        if tool is not None:
            wanted &= self._tools[self._order] == tool
        if not wanted.any():
            self.start(rng)
            return self.take(rng, tool)
        i = int(self._order[int(np.argmax(wanted))])
        self._used[i] = True
        return self.actions[i].copy(), self.rewards[i].copy()


class ModelState:
    """What one model "participant" knows on a level: its prior and its memory of outcomes.

    ``tools`` gives the tool order of actions: an action (tool, x, y) carries ``tools.index(name)``.
    """

    def __init__(
        self,
        level: Level,
        variant: str | Variant = "full",
        params: ModelParams = DEFAULT_PARAMS,
        *,
        simulator: Simulator = simulate,
    ):
        self.level = level
        self.variant = get_variant(variant)
        self.params = params.validate()
        self.simulator = simulator
        self.prior = model_prior(level, self.variant.prior, self.params)
        self.tools = self.prior.tools
        self.memory: Memory | None = None
        if self.variant.policy:
            self.memory = PolicyMemory(self.prior, params)
        elif self.variant.memory:
            self.memory = GPMemory(len(self.tools), params)
        self.n_rollouts = params.ssup_rollouts if self.variant.policy else params.n_rollouts
        self.n_real = 0
        # fresh prior proposals come from here, already imagined, when set (analysis.sessions does)
        self.looks: ImaginedLooks | None = None

    def tool_index(self, tool: str | int | float) -> int:
        if isinstance(tool, str):
            if tool not in self.tools:
                raise ValueError(f"unknown tool {tool!r}; level {self.level.id} has {', '.join(self.tools)}")
            return self.tools.index(tool)
        return int(tool)

    def propose(self, rng: np.random.Generator, memory: Memory | None = None) -> np.ndarray:
        """One proposal from this state's prior and memory (or the given memory)."""
        return propose(self.prior, self.memory if memory is None else memory, self.params, rng)

    def imagine(self, action: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Rewards of ``n_rollouts`` noisy simulations of ``action`` (1.0 = an imagined success).

        Imagined rollouts run ``params.imagined_settings`` (bodies may sleep) and stop at rest; the
        real attempts of ``run_model`` run ``params.settings`` in full. With ``placement_noise`` each
        rollout shifts the tool by N(0, sigma) in x and y, unless the shifted spot is illegal.
        """
        p = self.params
        placement = Placement(self.tools[int(action[0])], float(action[1]), float(action[2]))
        rewards = np.empty(self.n_rollouts)
        for k in range(self.n_rollouts):
            where = placement
            if p.placement_noise > 0:
                x, y = action[1:3] + rng.normal(0.0, p.placement_noise, 2)
                if self.prior.is_legal(int(action[0]), x, y):
                    where = Placement(placement.tool, float(x), float(y))
            res = self.simulator(
                self.level,
                where,
                settings=p.imagined_settings,
                noise=p.noise,
                rng=rng,
                record_every=0,
                stop_at_rest=p.rest_time,
            )
            rewards[k] = bounded_reward(res.reward)
        return rewards

    def _initialise_policy(self, memory: Memory | None, rng: np.random.Generator) -> int:
        """SSUP starts by imagining a few prior samples per tool; returns the rollouts spent."""
        if not isinstance(memory, PolicyMemory) or memory.initialised:
            return 0
        for tool in range(len(self.tools)):
            for _ in range(self.params.ssup_init):
                a = self.prior.sample(rng, tool)
                memory.add(tool, float(a[1]), float(a[2]), float(np.mean(self.imagine(a, rng))), real=False)
        memory.initialised = True
        return len(self.tools) * self.params.ssup_init * self.n_rollouts

    def _choose(self, memory: Memory | None, rng: np.random.Generator) -> Choice:
        p = self.params
        if not self.variant.simulate:
            return Choice(propose(self.prior, memory, p, rng), None, 1, 0)
        spent = self._initialise_policy(memory, rng)
        best: tuple[float, float, np.ndarray] | None = None  # value, estimate, action
        earlier = memory.remembered() if recalls(p, rng) and isinstance(memory, GPMemory) else None
        for k in range(1, p.n_proposals + 1):
            action, rewards = self._proposal(memory, rng)
            estimate = float(np.mean(rewards))
            value = estimate
            if memory is not None:
                memory.add(int(action[0]), float(action[1]), float(action[2]), estimate, real=False)
                if isinstance(memory, GPMemory):  # imagination corrected by the real outcomes nearby
                    value = estimate + float(memory.correction(action)[0])
            if value >= p.act_threshold:
                return Choice(action, estimate, k, spent + k * self.n_rollouts)
            if best is None or value > best[0]:
                best = (value, estimate, action)
        assert best is not None
        if earlier is not None and len(earlier) and isinstance(memory, GPMemory):
            values = memory.known_values(earlier)[0]  # what earlier attempts imagined, as the memory knows it now
            i = int(np.argmax(values))
            if values[i] > best[0]:
                best = (float(values[i]), float(values[i]), earlier[i])
        return Choice(best[2], best[1], p.n_proposals, spent + p.n_proposals * self.n_rollouts)

    def _proposal(self, memory: Memory | None, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """One proposal and its imagined rewards; a fresh one from ``looks`` when there are looks."""
        fresh = None
        if self.looks is not None and not isinstance(memory, PolicyMemory):
            fresh = explores(memory, self.params, rng)
            if fresh:
                return self.looks.take(rng, fresh_tool(memory, rng))
        action = propose(self.prior, memory, self.params, rng, fresh=fresh)
        return action, self.imagine(action, rng)

    def draw_looks(self, n: int, rng: np.random.Generator) -> ImaginedLooks:
        """``n`` fresh prior samples of this state's prior, each imagined ``n_rollouts`` times."""
        actions = np.array([self.prior.sample(rng) for _ in range(n)]).reshape(-1, 3)
        return ImaginedLooks(actions, np.array([self.imagine(a, rng) for a in actions]))

    def choose(self, rng: np.random.Generator) -> Choice:
        """Decide the next real action; imagined outcomes are remembered (this state changes)."""
        return self._choose(self.memory, rng)

    def observe_real(
        self, tool: str | int, x: float, y: float, reward: float | None, *, solved: bool, imagined: float | None = None
    ) -> None:
        """Remember a real outcome (the model's own or a participant's) and refit the memory's kernel.

        ``imagined``: the mean imagined reward of this action, when the model chose it
        (``Choice.imagined_reward``); what the real outcome corrects (``GPMemory.add``).
        """
        self.n_real += 1
        if self.memory is not None:
            value = real_value(reward, solved, self.params.real_failure_discount)
            if isinstance(self.memory, GPMemory):
                self.memory.add(self.tool_index(tool), x, y, value, real=True, expected=imagined, solved=solved)
            else:
                self.memory.add(self.tool_index(tool), x, y, value, real=True)
            self.memory.refit()

    def sample_next(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` independent draws of the next real placement, as an (n, 3) array (tool index, x, y).

        Each draw runs the whole proposal loop (with its imagined rollouts) on a private copy of the
        memory, so this state is left unchanged.
        """
        self._initialise_policy(self.memory, rng)  # once, shared by all draws (as in a real run)
        if self.looks is not None:
            self.looks.start(rng)  # distinct looks across this prediction's draws
        out = np.empty((n, 3))
        for i in range(n):
            memory = self.memory.copy() if self.memory is not None else None
            out[i] = self._choose(memory, rng).action
        return out


def run_model(
    level: Level,
    variant: str | Variant = "full",
    params: ModelParams = DEFAULT_PARAMS,
    rng: np.random.Generator | None = None,
    *,
    simulator: Simulator = simulate,
) -> list[ModelAttempt]:
    """Play ``level`` until success or ``params.max_attempts`` real attempts; one entry per attempt."""
    if rng is None:
        raise ValueError("run_model needs rng=numpy.random.Generator (e.g. numpy.random.default_rng(seed))")
    state = ModelState(level, variant, params, simulator=simulator)
    attempts: list[ModelAttempt] = []
    for num in range(params.max_attempts):
        choice = state.choose(rng)
        tool = state.tools[int(choice.action[0])]
        x, y = float(choice.action[1]), float(choice.action[2])
        res = simulator(level, Placement(tool, x, y), settings=params.settings, record_every=0)
        reward = bounded_reward(res.reward)
        state.observe_real(tool, x, y, res.reward, solved=res.solved, imagined=choice.imagined_reward)
        attempts.append(
            ModelAttempt(
                num, tool, x, y, res.solved, reward, choice.imagined_reward, choice.n_proposals, choice.n_rollouts
            )
        )
        if res.solved:
            break
    return attempts


def describe(attempts: list[ModelAttempt]) -> dict[str, Any]:
    """A one-line summary of a run (attempts used, solved, rollouts)."""
    return {
        "attempts": len(attempts),
        "solved": bool(attempts and attempts[-1].success),
        "rollouts": sum(a.n_rollouts for a in attempts),
    }
