"""The optional SSUP variant: a policy memory learned by REINFORCE, 4 rollouts per proposal."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from analysis.model.agent import ModelState, run_model
from analysis.model.params import ModelParams, PriorShape
from analysis.model.policy import PolicyMemory
from analysis.model.prior import ObjectPrior
from game import NO_NOISE, Placement, Result, simulate
from tests.analysis.model_helpers import FAST, one_blas_thread, push_level


def test_policy_moves_towards_rewarded_actions_and_away_from_failures() -> None:
    prior = ObjectPrior(push_level(), PriorShape(20.0, 20.0))
    policy = PolicyMemory(prior, ModelParams())
    start = policy.mu[0].copy()
    policy.add(1, 300.0, 300.0, 0.0, real=False)  # sets the baseline near 0
    for _ in range(5):
        policy.add(0, 100.0, 100.0, 1.0, real=True)
    target = np.array([100.0, 100.0])
    assert np.linalg.norm(policy.mu[0] - target) < np.linalg.norm(start - target) / 2
    assert policy.tool_probabilities()[0] > 0.5
    before = policy.mu[2].copy()
    policy.add(2, float(before[0]) + 30, float(before[1]), -1.0, real=False)  # below baseline: move away
    assert policy.mu[2][0] < before[0]
    copy = policy.copy()
    copy.add(0, 500.0, 500.0, 1.0, real=True)
    assert not np.array_equal(copy.mu[0], policy.mu[0])


def test_ssup_initialises_from_prior_samples_and_uses_four_rollouts() -> None:
    noisy: list[int] = []

    def counting(level: Any, placement: Placement | None, **kw: Any) -> Result:
        if kw.get("noise", NO_NOISE).any:
            noisy.append(1)
        return simulate(level, placement, **kw)

    params = FAST.with_(max_attempts=2)
    attempts = run_model(push_level(), "ssup", params, np.random.default_rng(0), simulator=counting)
    init = 3 * params.ssup_init * params.ssup_rollouts  # three tools, imagined once per run
    assert len(noisy) == init + sum(a.n_proposals for a in attempts) * 4
    assert attempts[0].n_rollouts == init + attempts[0].n_proposals * 4


@pytest.mark.slow
def test_ssup_solves_in_fewer_attempts_than_guessing() -> None:
    level = push_level(block=False)
    ssup = [len(run_model(level, "ssup", FAST, np.random.default_rng(s))) for s in range(10)]
    guess = [len(run_model(level, "guess", FAST, np.random.default_rng(s))) for s in range(10)]
    assert np.mean(ssup) < np.mean(guess) - 1.5, (ssup, guess)


def test_ssup_predictive_samples_leave_the_policy_alone() -> None:
    state = ModelState(push_level(), "ssup", FAST.with_(act_threshold=0.2))
    state.observe_real("box", 250.0, 300.0, 0.0, solved=False)
    assert isinstance(state.memory, PolicyMemory)
    state.sample_next(2, np.random.default_rng(0))  # initialises the policy once, then draws on copies
    seen = len(state.memory)
    mu = state.memory.mu.copy()
    state.sample_next(2, np.random.default_rng(1))
    assert len(state.memory) == seen and np.array_equal(state.memory.mu, mu)


__all__ = ["one_blas_thread"]  # the module-wide fixture from model_helpers
