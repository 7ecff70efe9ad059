"""The Gaussian-process memory: what it learns, EI, and when hyper-parameters are refitted."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.model.memory import GPMemory, bounded_reward, real_value
from analysis.model.params import ModelParams
from tests.analysis.model_helpers import one_blas_thread


def _memory() -> GPMemory:
    m = GPMemory(3, ModelParams())
    m.add(0, 100, 100, 0.9, real=False)
    m.add(0, 300, 300, -0.2, real=True)
    m.add(0, 320, 310, -0.1, real=False)
    return m


def test_empty_memory_predicts_the_prior() -> None:
    m = GPMemory(3, ModelParams(gp_amplitude=0.25))
    mean, std = m.predict(np.array([[0, 10, 10], [2, 500, 500]]))
    assert mean.tolist() == [0.0, 0.0]
    np.testing.assert_allclose(std, [0.5, 0.5])
    assert m.incumbent() == 0.0


def test_memory_learns_where_reward_is_high() -> None:
    m = _memory()
    mean, std = m.predict(np.array([[0, 102, 98], [0, 305, 300], [0, 580, 20]]))
    assert mean[0] > 0.6 and mean[1] < 0 and abs(mean[2]) < 0.05
    assert std[0] < std[2] and std[1] < std[2]  # known places are certain, far ones are not
    # other tools remember nothing yet
    m1, s1 = m.predict(np.array([[1, 100, 100]]))
    assert m1[0] == 0.0 and s1[0] > std[0]


def test_expected_improvement_prefers_promising_and_unknown_over_known_failures() -> None:
    m = _memory()
    ei = m.expected_improvement(np.array([[0, 110, 105], [0, 310, 305], [0, 560, 560]]))
    assert ei[0] > ei[1]  # near the imagined success rather than at the failures
    assert ei[2] > ei[1]  # unexplored rather than known to fail
    assert (ei >= 0).all()


def test_a_real_outcome_outweighs_an_imagined_one_at_the_same_spot() -> None:
    m = GPMemory(3, ModelParams())
    m.add(1, 200, 200, 1.0, real=False)
    m.add(1, 200, 200, 0.0, real=True)
    mean, _ = m.predict(np.array([[1, 200, 200]]))
    assert mean[0] < 0.5


def test_hyperparameters_change_only_on_refit() -> None:
    m = _memory()
    before = m._kernels[0]
    m.add(0, 120, 90, 0.8, real=False)
    m.predict(np.array([[0, 1, 1]]))
    assert m._kernels[0] is before and m.n_fits == 0  # fixed hyper-parameters between real attempts
    m.refit()
    assert m.n_fits == 1  # only tool 0 has points
    assert m._kernels[0].get_params() != before.get_params()
    m.refit()
    assert m.n_fits == 1  # nothing new since the last fit: no work


def _near_miss_memory(discount: float = 0.5) -> GPMemory:
    """Imagined rollouts around (300, 400) all said 0.93 for tool 0: a near miss outside the goal."""
    m = GPMemory(2, ModelParams(real_failure_discount=discount))
    for dx, dy in [(0, 0), (15, 0), (0, 15), (-15, 0), (0, -15), (30, 30)]:
        m.add(0, 300 + dx, 400 + dy, 0.93, real=False)
    m.add(0, 100, 100, 0.4, real=False)
    return m


@pytest.mark.parametrize("discount", [0.5, 0.8])  # the value fixed until 2026-12-24, and the fitted one
def test_a_real_failure_scoring_09_lowers_its_neighbourhood_for_that_tool(discount: float) -> None:
    m = _near_miss_memory(discount)
    spot, beside = np.array([0, 300, 400]), np.array([0, 310, 405])
    before_spot, before_beside = m.value(spot), m.value(beside)
    failed = real_value(0.93, False, m.params.real_failure_discount)
    gap = before_spot - failed  # what the failure says the spot is worth less than imagined
    assert gap > 0.15
    m.add(0, 300, 400, failed, real=True)
    m.refit()
    # the posterior moves a good part of the way: the imagined near misses around it still count
    # (0.42 of the gap: at 0.5 that is the 0.2 this test asked for before it was made relative)
    assert m.value(spot) < before_spot - 0.42 * gap
    assert m.value(beside) < before_beside - 0.4 * gap
    # the correction the agent adds to an imagined estimate: nearly the whole gap at the spot, nothing
    # far away or for another tool
    fix = m.correction(np.array([[0, 300, 400], [0, 305, 403], [0, 560, 60], [1, 300, 400]]))
    assert fix[0] < -0.9 * gap and fix[1] < -0.85 * gap
    assert abs(fix[2]) < 0.01 and fix[3] == 0.0
    # the failed spot is no longer the incumbent's neighbourhood: EI prefers the unknown elsewhere
    ei = m.expected_improvement(np.array([[0, 300, 400], [0, 500, 250]]))
    assert ei[0] < ei[1]


@pytest.mark.parametrize("discount", [0.5, 0.8])
def test_a_real_failure_that_scores_1_still_counts_as_a_failure(discount: float) -> None:
    # touching the goal without staying in it: distance 0, reward 1, not solved
    assert real_value(1.0, False, discount) == discount
    assert real_value(0.2, True, discount) == 1.0
    m = _near_miss_memory(discount)
    before = m.value(np.array([0, 300, 400]))
    m.add(0, 300, 400, real_value(1.0, False, m.params.real_failure_discount), real=True)
    assert m.correction(np.array([[0, 300, 400]]))[0] < -0.9 * (before - discount)


def test_a_real_failure_worth_1_does_not_raise_its_neighbourhood() -> None:
    # at a discount of 1, touching the goal without holding it is worth 1, as a success is
    m = _shrunk_memory()
    m.add(0, 300, 400, real_value(1.0, False, 1.0), real=True, expected=0.5)
    assert m.correction(np.array([[0, 300, 400]]))[0] <= 0.0


def _shrunk_memory() -> GPMemory:
    """A tool whose first looks did nothing: refitted on them, its amplitude runs to the lower bound,
    and the posterior then shrinks a later imagined near miss (0.94) far towards 0 (as on Catapult)."""
    m = GPMemory(2, ModelParams(real_failure_discount=0.8))
    for x, y in [(100, 100), (500, 150), (250, 500), (450, 450)]:
        m.add(0, x, y, 0.0, real=False)
    m.refit()
    m.add(0, 300, 400, 0.94, real=False)
    return m


def test_a_real_near_miss_is_corrected_against_what_imagination_said_not_the_shrunk_posterior() -> None:
    m = _shrunk_memory()
    assert m.value(np.array([0, 300, 400])) < 0.5  # the posterior says far less than the 0.94 imagined
    failed = real_value(0.94, False, m.params.real_failure_discount)  # 0.75: more than the posterior
    m.add(0, 300, 400, failed, real=True, expected=0.94)
    fix = m.correction(np.array([[0, 300, 400], [0, 306, 404], [1, 300, 400]]))
    # the next imagined 0.94 beside it is worth clearly less (before: +0.29, a pull towards the failure)
    assert fix[0] < -0.1 and fix[1] < -0.1 and fix[2] == 0.0


def test_a_real_failure_never_raises_its_neighbourhood() -> None:
    # a participant's placement the model never imagined: the shrunk posterior is all there is
    m = _shrunk_memory()
    m.add(0, 300, 400, real_value(0.94, False, m.params.real_failure_discount), real=True)
    assert m.correction(np.array([[0, 300, 400]]))[0] <= 0.0
    # a success does raise it, above what imagination said
    m.add(1, 100, 500, 0.3, real=False)
    m.add(1, 100, 500, 1.0, real=True, expected=0.3, solved=True)
    assert m.correction(np.array([[1, 100, 500]]))[0] > 0.3


def test_rewards_are_bounded() -> None:
    # a failure on a level with a small no-action distance can score -11.5
    assert bounded_reward(-11.5) == 0.0
    assert bounded_reward(0.42) == 0.42
    assert bounded_reward(None) == 0.0 and bounded_reward(float("nan")) == 0.0
    assert bounded_reward(1.7) == 1.0


def test_local_candidates_refine_the_best_remembered_point() -> None:
    m = _near_miss_memory()
    cands = m.local_candidates(200, np.random.default_rng(0))
    assert cands.shape == (200, 3) and set(cands[:, 0].tolist()) == {0.0}
    # around the 0.93 cluster, not around the 0.4 point
    assert np.median(np.hypot(cands[:, 1] - 300, cands[:, 2] - 400)) < 60
    assert GPMemory(2, ModelParams()).local_candidates(5, np.random.default_rng(0)).shape == (0, 3)


def test_copy_is_independent() -> None:
    m = _memory()
    c = m.copy()
    c.add(0, 500, 500, 1.0, real=True, solved=True)
    assert len(c) == len(m) + 1
    mean_m, _ = m.predict(np.array([[0, 500, 500]]))
    mean_c, _ = c.predict(np.array([[0, 500, 500]]))
    assert abs(mean_m[0]) < 0.05 and mean_c[0] > 0.9


__all__ = ["one_blas_thread"]  # the module-wide fixture from model_helpers


def test_hyper_parameter_fits_in_threads_stay_quiet() -> None:
    """Bots run the model in threads; the bound warning of one fit must not escape in another.

    ``warnings.catch_warnings`` swaps process-wide state, so without the memory's lock one thread's
    exit can restore the "error" filter while another thread is still fitting.
    """
    import threading

    errors: list[BaseException] = []

    def fit_many(seed: int) -> None:
        rng = np.random.default_rng(seed)
        try:
            for _ in range(15):
                m = GPMemory(1, ModelParams())
                for _ in range(6):  # a flat reward surface drives the length scale to its bound
                    m.add(0, float(rng.uniform(0, 600)), float(rng.uniform(0, 600)), 0.5, real=True)
                m.refit()
        except BaseException as exc:  # noqa: BLE001 - collected and asserted below
            errors.append(exc)

    threads = [threading.Thread(target=fit_many, args=(s,)) for s in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors[:1]


def test_the_search_turns_away_from_a_near_miss_that_really_failed() -> None:
    # imagination rates the whole basin around (300, 400) at 0.93; one real attempt there failed.
    # The search's next candidate -- the best Expected Improvement among scene-wide and local
    # candidates, as the agent draws them -- must leave the basin, not refine it. (In this small
    # basin the posterior alone already lets EI leave it; what only the known value gets right is
    # the last check: the failed spot itself is worth little.)
    m = _near_miss_memory()
    m.add(0, 300, 400, real_value(0.93, False, m.params.real_failure_discount), real=True)
    m.refit()
    assert m.incumbent() < 0.8  # the failed basin is no longer the best the memory knows
    inside = 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        scene = np.column_stack([rng.integers(0, 2, 300), rng.uniform(0, 600, (300, 2))])
        candidates = np.vstack([scene, m.local_candidates(60, rng)])
        best = candidates[int(np.argmax(m.expected_improvement(candidates)))]
        inside += bool(best[0] == 0 and np.hypot(best[1] - 300, best[2] - 400) < 50)
    assert inside <= 4
    # what the memory knows at the failed spot is little, whatever the imagined rollouts there said
    known, _ = m.known_values(np.array([[0, 300, 400], [0, 305, 403]]))
    assert (known < 0.3).all()


def test_tool_weights_follow_the_tool_whose_placements_do_well() -> None:
    m = GPMemory(3, ModelParams(tool_lr=1.0))
    assert not m.learns_tools()  # nothing remembered: the prior's uniform tools
    rng = np.random.default_rng(0)
    for k in range(12):  # tool 1's looks come close (0.9), the others' do not, one of them a real 0.9 failure
        m.add(k % 3, 100.0 + 20 * k, 200.0, 0.9 if k % 3 == 1 else 0.1, real=False)
    m.add(2, 400.0, 300.0, real_value(0.9, False, 0.5), real=True)
    assert m.learns_tools()
    p = m.tool_weights.probabilities()
    assert p[1] > 0.6 and p[1] > 2 * max(p[0], p[2])
    drawn = np.bincount([m.sample_tool(rng) for _ in range(400)], minlength=3) / 400
    np.testing.assert_allclose(drawn, p, atol=0.07)
    other = m.copy()
    other.add(0, 50.0, 50.0, 1.0, real=True, solved=True)
    np.testing.assert_array_equal(m.tool_weights.probabilities(), p)  # the copy learns on its own


def test_without_a_tool_rate_the_tools_stay_uniform() -> None:
    m = GPMemory(3, ModelParams(tool_lr=0.0))
    m.add(1, 100.0, 100.0, 1.0, real=False)
    assert not m.learns_tools()
    np.testing.assert_allclose(m.tool_weights.probabilities(), [1 / 3] * 3)
