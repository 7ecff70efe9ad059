"""The SSR loop and its ablations: each variant has exactly its parts, and the full model learns.

Simulations are counted through an injected simulator (a thin wrapper of ``game.simulate``), and
memory use through a spy on ``GPMemory``; everything runs with fixed seeds.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from analysis.model import agent as agent_module
from analysis.model.agent import ModelState, run_model
from analysis.model.memory import GPMemory
from game import NO_NOISE, Placement, Result, check_placement, simulate
from tests.analysis.model_helpers import FAST, one_blas_thread, push_level


class CountingSimulator:
    """``game.simulate`` that counts noisy (imagined) and noiseless (real) runs."""

    def __init__(self) -> None:
        self.noisy = 0
        self.imagined: list[dict[str, Any]] = []
        self.real: list[dict[str, Any]] = []

    def __call__(self, level: Any, placement: Placement | None, **kw: Any) -> Result:
        if kw.get("noise", NO_NOISE).any:
            self.noisy += 1
            self.imagined.append(kw)
        else:
            self.real.append(kw)
        return simulate(level, placement, **kw)


@pytest.fixture
def memory_adds(monkeypatch: pytest.MonkeyPatch) -> list[bool]:
    """Every ``GPMemory.add`` call's ``real`` flag, in order."""
    seen: list[bool] = []
    original = GPMemory.add

    def spy(self: GPMemory, tool: int, x: float, y: float, reward: float, *, real: bool, **kw: Any) -> None:
        seen.append(real)
        original(self, tool, x, y, reward, real=real, **kw)

    monkeypatch.setattr(GPMemory, "add", spy)
    return seen


@pytest.mark.slow
def test_full_model_needs_fewer_attempts_than_guessing() -> None:
    level = push_level(block=False)
    full = [len(run_model(level, "full", FAST, np.random.default_rng(s))) for s in range(12)]
    guess = [len(run_model(level, "guess", FAST, np.random.default_rng(s))) for s in range(12)]
    # measured with these seeds: 4.0 against 7.4; the margin leaves room for engine changes
    assert np.mean(full) < np.mean(guess) - 1.5, (full, guess)


@pytest.mark.parametrize("variant", ["pm", "prior", "guess"])
def test_variants_without_simulation_never_imagine(variant: str) -> None:
    sim = CountingSimulator()
    attempts = run_model(push_level(), variant, FAST, np.random.default_rng(0), simulator=sim)
    assert sim.noisy == 0
    assert len(sim.real) == len(attempts)
    assert all(a.n_rollouts == 0 and a.imagined_reward is None for a in attempts)


def test_pm_remembers_only_real_outcomes(memory_adds: list[bool]) -> None:
    attempts = run_model(push_level(), "pm", FAST, np.random.default_rng(0))
    assert memory_adds == [True] * len(attempts)


def test_full_and_sm_remember_imagined_and_real_outcomes(memory_adds: list[bool]) -> None:
    params = FAST.with_(max_attempts=3)
    for variant in ("full", "sm"):
        memory_adds.clear()
        sim = CountingSimulator()
        attempts = run_model(push_level(), variant, params, np.random.default_rng(1), simulator=sim)
        proposals = sum(a.n_proposals for a in attempts)
        assert sim.noisy == proposals * params.n_rollouts == sum(a.n_rollouts for a in attempts)
        assert memory_adds.count(False) == proposals and memory_adds.count(True) == len(attempts)


@pytest.mark.parametrize("variant", ["ps", "prior", "guess"])
def test_variants_without_memory_never_build_one(variant: str, monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args: Any, **kwargs: Any) -> None:
        raise AssertionError(f"variant {variant} built a memory")

    monkeypatch.setattr(agent_module, "GPMemory", refuse)
    attempts = run_model(push_level(), variant, FAST.with_(max_attempts=3), np.random.default_rng(0))
    assert attempts
    with pytest.raises(AssertionError, match="built a memory"):
        run_model(push_level(), "full", FAST, np.random.default_rng(0))


def _mean_distance_to_objects(level: Any, samples: np.ndarray) -> float:
    centres = np.array([[240.0, 266.0], [485.0, 270.0]])  # the ball and the block of push_level()
    d = np.linalg.norm(samples[:, None, 1:] - centres[None], axis=2).min(axis=1)
    return float(np.median(d))


def test_only_object_prior_variants_follow_the_objects() -> None:
    level = push_level()
    # a narrow prior around the objects' extents, whatever shares the shipped fit has
    narrow = FAST.with_(sigma_x=20.0, sigma_y=20.0, prior_uniform=0.0, prior_contact=0.0, prior_edge=0.0, prior_top=0.0)
    medians = {}
    for variant in ("full", "ps", "pm", "prior", "sm", "guess"):
        state = ModelState(level, variant, narrow)
        rng = np.random.default_rng(2)
        medians[variant] = _mean_distance_to_objects(level, np.array([state.propose(rng) for _ in range(150)]))
    for variant in ("full", "ps", "pm", "prior"):
        assert medians[variant] < 45, medians
    for variant in ("sm", "guess"):
        assert medians[variant] > 100, medians


def test_without_a_good_imagined_outcome_acts_on_the_best_of_T(memory_adds: list[bool]) -> None:
    params = FAST.with_(act_threshold=2.0, max_attempts=2)  # no imagined mean can reach 2
    sim = CountingSimulator()
    attempts = run_model(push_level(), "full", params, np.random.default_rng(3), simulator=sim)
    assert len(attempts) == 2 or attempts[-1].success
    for a in attempts:
        assert a.n_proposals == 5 and a.n_rollouts == 25
    assert sim.noisy == 25 * len(attempts)


def test_best_of_T_is_the_highest_imagined_mean() -> None:
    level = push_level()
    params = FAST.with_(act_threshold=2.0)
    state = ModelState(level, "ps", params)
    estimates: list[float] = []
    imagine = state.imagine

    def recording(action: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        rewards = imagine(action, rng)
        estimates.append(float(np.mean(rewards)))
        return rewards

    state.imagine = recording  # type: ignore[method-assign]
    choice = state.choose(np.random.default_rng(4))
    assert len(estimates) == 5 and choice.imagined_reward == max(estimates)


def _state_remembering_a_good_earlier_proposal(recall: float) -> tuple[ModelState, np.ndarray]:
    """A full-model state whose memory holds one proposal an earlier attempt imagined at 0.85, and
    whose imagination finds nothing this attempt (every rollout scores 0)."""
    state = ModelState(push_level(), "full", FAST.with_(fallback_recall=recall))
    spot = np.array([0.0, 100.0, 400.0])
    assert state.prior.is_legal(0, 100.0, 400.0) and state.memory is not None
    state.memory.add(0, 100.0, 400.0, 0.85, real=False)
    state.imagine = lambda action, rng: np.zeros(5)  # type: ignore[method-assign,assignment]
    return state, spot


def test_when_nothing_reaches_the_threshold_the_fallback_recalls_an_earlier_proposal() -> None:
    state, spot = _state_remembering_a_good_earlier_proposal(recall=1.0)
    choice = state.choose(np.random.default_rng(0))
    assert choice.n_proposals == 5  # all T proposals were imagined first
    assert np.allclose(choice.action, spot) and choice.imagined_reward > 0.5


def test_without_recall_the_fallback_is_the_best_of_this_attempt() -> None:
    state, spot = _state_remembering_a_good_earlier_proposal(recall=0.0)
    choice = state.choose(np.random.default_rng(0))
    assert choice.n_proposals == 5 and not np.allclose(choice.action, spot) and choice.imagined_reward == 0.0


def test_a_recalled_proposal_next_to_a_real_failure_loses_its_value() -> None:
    state, spot = _state_remembering_a_good_earlier_proposal(recall=1.0)
    state.observe_real(state.tools[0], 100.0, 400.0, 0.0, solved=False)  # it was tried and did nothing
    choice = state.choose(np.random.default_rng(0))
    assert choice.imagined_reward < 0.5


def test_a_run_corrects_its_real_failures_against_what_it_imagined(monkeypatch: pytest.MonkeyPatch) -> None:
    expected: list[float | None] = []
    original = GPMemory.add

    def spy(self: GPMemory, tool: int, x: float, y: float, reward: float, *, real: bool, **kw: Any) -> None:
        if real:
            expected.append(kw.get("expected"))
        original(self, tool, x, y, reward, real=real, **kw)

    monkeypatch.setattr(GPMemory, "add", spy)
    params = FAST.with_(act_threshold=2.0, max_attempts=3)  # never reached: the best of T each time
    attempts = run_model(push_level(), "full", params, np.random.default_rng(0))
    assert expected == [a.imagined_reward for a in attempts]
    assert all(e is not None for e in expected)


def test_a_good_imagined_outcome_is_acted_on_at_once() -> None:
    params = FAST.with_(act_threshold=-100.0, max_attempts=3)
    attempts = run_model(push_level(), "full", params, np.random.default_rng(0))
    assert all(a.n_proposals == 1 and a.n_rollouts == 5 for a in attempts)


def test_real_attempts_are_the_authoritative_noiseless_run() -> None:
    sim = CountingSimulator()
    attempts = run_model(push_level(), "full", FAST.with_(max_attempts=3), np.random.default_rng(0), simulator=sim)
    assert len(sim.real) == len(attempts)
    for kw in sim.real:
        assert kw.get("stop_at_rest", 0.0) == 0.0 and kw["settings"] == FAST.settings
    for a in attempts:
        res = simulate(push_level(), Placement(a.tool, a.x, a.y), settings=FAST.settings)
        assert res.solved == a.success and res.reward == a.reward


def test_imagined_rollouts_sleep_and_real_attempts_do_not() -> None:
    sim = CountingSimulator()
    params = FAST.with_(max_attempts=2, sleep_time=0.7)
    run_model(push_level(), "full", params, np.random.default_rng(0), simulator=sim)
    assert sim.imagined and sim.real
    for kw in sim.imagined:
        assert kw["settings"] == params.imagined_settings and kw["settings"].sleep_time_threshold == 0.7
        assert kw["stop_at_rest"] == params.rest_time
    for kw in sim.real:
        assert kw["settings"] == params.settings and kw["settings"].sleep_time_threshold == math.inf


def test_gravity_noise_reaches_the_imagined_rollouts_only() -> None:
    sim = CountingSimulator()
    params = FAST.with_(max_attempts=2, collision_direction=0.0, collision_elasticity=0.0, gravity_noise=0.15)
    run_model(push_level(), "full", params, np.random.default_rng(0), simulator=sim)
    assert sim.imagined and sim.real  # gravity noise alone makes a rollout noisy
    for kw in sim.imagined:
        assert kw["noise"].gravity == 0.15 and not kw["noise"].collision
    assert all(not kw.get("noise", NO_NOISE).any for kw in sim.real)


class PlacementRecorder(CountingSimulator):
    """Also keeps where each imagined and each real run put the tool."""

    def __init__(self) -> None:
        super().__init__()
        self.imagined_at: list[Placement] = []
        self.real_at: list[Placement] = []

    def __call__(self, level: Any, placement: Placement | None, **kw: Any) -> Result:
        assert placement is not None
        noisy = kw.get("noise", NO_NOISE).any
        (self.imagined_at if noisy else self.real_at).append(placement)
        return super().__call__(level, placement, **kw)


def test_placement_noise_spreads_the_imagined_tool_around_the_click() -> None:
    level = push_level()
    click = np.array([0.0, 120.0, 400.0])  # open air above the table's left end
    sim = PlacementRecorder()
    state = ModelState(level, "full", FAST.with_(placement_noise=8.0, n_rollouts=60), simulator=sim)
    state.imagine(click, np.random.default_rng(3))
    xs = np.array([p.x for p in sim.imagined_at])
    ys = np.array([p.y for p in sim.imagined_at])
    assert len(xs) == 60 and all(p.tool == state.tools[0] for p in sim.imagined_at)
    assert 5.0 < xs.std() < 11.0 and 5.0 < ys.std() < 11.0  # N(0, 8) around the click, in x and in y
    assert abs(xs.mean() - 120.0) < 3.0 and abs(ys.mean() - 400.0) < 3.0
    for p in sim.imagined_at:
        assert check_placement(level, p.tool, p.x, p.y).legal

    still = PlacementRecorder()
    ModelState(level, "full", FAST.with_(placement_noise=0.0, n_rollouts=5), simulator=still).imagine(
        click, np.random.default_rng(3)
    )
    assert [(p.x, p.y) for p in still.imagined_at] == [(120.0, 400.0)] * 5  # no noise: the click itself


def test_placement_noise_keeps_the_click_where_a_shifted_tool_would_be_illegal() -> None:
    level = push_level()
    state = ModelState(level, "full", FAST.with_(placement_noise=30.0, n_rollouts=40))
    tool = state.tools[0]
    # find a legal spot next to the table whose surroundings are partly inside it
    spot = next(
        (x, y) for y in np.arange(250.0, 330.0, 2.0) for x in (300.0, 360.0) if check_placement(level, tool, x, y).legal
    )
    sim = PlacementRecorder()
    state.simulator = sim
    state.imagine(np.array([0.0, *spot]), np.random.default_rng(5))
    at_click = [p for p in sim.imagined_at if (p.x, p.y) == spot]
    assert at_click and len(at_click) < 40  # some shifts were illegal and stayed at the click, others moved
    for p in sim.imagined_at:
        assert check_placement(level, p.tool, p.x, p.y).legal


def test_placement_noise_leaves_the_real_attempts_at_the_click() -> None:
    sim = PlacementRecorder()
    attempts = run_model(
        push_level(), "full", FAST.with_(max_attempts=3, placement_noise=10.0), np.random.default_rng(2), simulator=sim
    )
    assert sim.imagined_at and [(p.tool, p.x, p.y) for p in sim.real_at] == [(a.tool, a.x, a.y) for a in attempts]


def test_a_negative_noise_sigma_is_named() -> None:
    with pytest.raises(ValueError, match="gravity_noise is a noise sigma and must be >= 0"):
        FAST.with_(gravity_noise=-0.1)
    with pytest.raises(ValueError, match="placement_noise is a noise sigma and must be >= 0"):
        FAST.with_(placement_noise=-2.0)


def test_runs_stop_at_success_or_after_max_attempts() -> None:
    level = push_level()
    for seed in range(15):
        attempts = run_model(level, "guess", FAST, np.random.default_rng(seed))
        successes = [a.success for a in attempts]
        assert 1 <= len(attempts) <= 10
        assert not any(successes[:-1])
        assert successes[-1] or len(attempts) == 10
        assert [a.attempt_num for a in attempts] == list(range(len(attempts)))
        for a in attempts:
            assert check_placement(level, a.tool, a.x, a.y).legal


def test_same_seed_same_run_other_seed_other_run() -> None:
    level = push_level()
    params = FAST.with_(max_attempts=3)
    a = run_model(level, "full", params, np.random.default_rng(11))
    b = run_model(level, "full", params, np.random.default_rng(11))
    c = run_model(level, "full", params, np.random.default_rng(12))
    assert a == b
    assert a != c


def test_run_model_requires_a_generator() -> None:
    with pytest.raises(ValueError, match="needs rng"):
        run_model(push_level(), "full", FAST)


def test_unknown_variant_is_named() -> None:
    with pytest.raises(ValueError, match="unknown model variant 'fancy'; choose one of full, ps"):
        ModelState(push_level(), "fancy")


__all__ = ["one_blas_thread"]  # the module-wide fixture from model_helpers


def test_explore_share_keeps_a_share_of_fresh_prior_proposals(monkeypatch: pytest.MonkeyPatch) -> None:
    state = ModelState(push_level(), "full", FAST.with_(explore_share=1.0))
    state.observe_real("box", 250.0, 300.0, 0.2, solved=False)

    def refuse(*args: Any, **kwargs: Any) -> np.ndarray:
        raise AssertionError("Expected Improvement was used")

    monkeypatch.setattr(GPMemory, "expected_improvement", refuse)
    rng = np.random.default_rng(0)
    for _ in range(5):
        state.propose(rng)  # every proposal a prior sample
    guided = ModelState(push_level(), "full", FAST.with_(explore_share=0.0))
    guided.observe_real("box", 250.0, 300.0, 0.2, solved=False)
    with pytest.raises(AssertionError, match="Expected Improvement"):
        guided.propose(rng)
    with pytest.raises(ValueError, match="explore_share"):
        FAST.with_(explore_share=1.5)


def test_fresh_proposals_try_the_tool_the_memory_learned_to_prefer() -> None:
    level = push_level()
    tools = list(level.tools)
    assert len(tools) >= 2
    rng = np.random.default_rng(4)
    counts = {}
    for rate in (0.0, 2.0):
        state = ModelState(level, "full", FAST.with_(explore_share=1.0, tool_lr=rate))
        assert isinstance(state.memory, GPMemory)
        for k in range(10):  # the last tool's looks come close, the others' do not
            tool = k % len(tools)
            state.memory.add(tool, 100.0 + 30 * k, 300.0, 0.9 if tool == len(tools) - 1 else 0.0, real=False)
        drawn = [int(state.propose(rng)[0]) for _ in range(200)]
        counts[rate] = drawn.count(len(tools) - 1) / len(drawn)
    assert abs(counts[0.0] - 1 / len(tools)) < 0.1  # no tool rate: the prior's uniform tools
    assert counts[2.0] > 1 / len(tools) + 0.2
    with pytest.raises(ValueError, match="tool_lr"):
        FAST.with_(tool_lr=-1.0)
