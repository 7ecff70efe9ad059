"""Per-level values, RMSE, Pearson r, bootstrap intervals and AUCCESS against hand-computed numbers."""

from __future__ import annotations

import math
import statistics
from pathlib import Path

import numpy as np
import pytest

from analysis.attempts import read_human, read_model
from analysis.compare.outcomes import Outcomes, human_outcomes, model_outcomes
from analysis.compare.stats import (
    ablation_rows,
    auccess,
    compare,
    compare_difference,
    level_value,
    mean_curve,
    pearson,
    rmse,
)
from analysis.fit import UNSOLVED, attempt_categories
from tests.analysis import compare_data as data

LEVELS = ["A", "B", "C"]


@pytest.fixture
def groups(tmp_path: Path) -> tuple[dict[str, Outcomes], dict[str, Outcomes]]:
    human = human_outcomes(read_human(data.write_human(tmp_path / "h.csv")))
    model = model_outcomes(read_model(data.write_model(tmp_path / "m.csv")))
    return human, model


def test_level_values_match_hand_computation(groups: tuple[dict[str, Outcomes], dict[str, Outcomes]]) -> None:
    human, model = groups
    for lv in LEVELS:
        assert human[lv].mean_attempts == pytest.approx(float(data.HUMAN_ATTEMPTS[lv]))
        assert human[lv].accuracy == pytest.approx(float(data.HUMAN_ACCURACY[lv]))
        assert human[lv].accuracy_within == pytest.approx(float(data.HUMAN_WITHIN10[lv]))
        assert model[lv].mean_attempts == pytest.approx(float(data.MODEL_ATTEMPTS[lv]))
        assert model[lv].accuracy == pytest.approx(float(data.MODEL_ACCURACY[lv]))
    # participant p1 on B solved on placement 13, which counts as attempts and as solved
    b = human["B"]
    assert dict(zip(b.players, b.attempts.tolist(), strict=True)) == {"p1": 13.0, "p2": 2.0, "p3": 1.0}
    assert dict(zip(b.players, b.solved_at.tolist(), strict=True))["p1"] == 13.0
    # an unsolved model run counts 10 attempts and never enters the solved-within-k curve
    assert model["C"].attempts.tolist() == [4.0, 10.0, 10.0, 1.0]
    assert model["C"].solved_within(10) == 0.5 and model["C"].solved_within(3) == 0.25


def test_rmse_and_r_across_levels(groups: tuple[dict[str, Outcomes], dict[str, Outcomes]]) -> None:
    human, model = groups
    cmp = compare(human, model, "full", reps=0)
    h = [float(data.HUMAN_ATTEMPTS[lv]) for lv in LEVELS]
    m = [float(data.MODEL_ATTEMPTS[lv]) for lv in LEVELS]
    # by hand: differences 3, -10/3, 23/12
    diffs = [3.0, -10 / 3, 25 / 4 - 13 / 3]
    assert [b - a for a, b in zip(h, m, strict=True)] == pytest.approx(diffs)
    assert cmp.rmse["attempts"].value == pytest.approx(math.sqrt(sum(d * d for d in diffs) / 3))
    assert cmp.r["attempts"].value == pytest.approx(statistics.correlation(h, m))
    ha = [float(data.HUMAN_ACCURACY[lv]) for lv in LEVELS]
    ma = [float(data.MODEL_ACCURACY[lv]) for lv in LEVELS]
    assert cmp.r["accuracy"].value == pytest.approx(statistics.correlation(ha, ma))
    assert cmp.rmse["accuracy"].value == pytest.approx(math.sqrt((1 / 6) ** 2 / 3))
    # people's solved-within-10 is constant over these levels: no correlation is defined
    assert math.isnan(cmp.r["accuracy10"].value)
    assert cmp.mean_attempts is not None and cmp.mean_attempts.value == pytest.approx(sum(m) / 3)
    assert cmp.human_mean_attempts is not None and cmp.human_mean_attempts.value == pytest.approx(sum(h) / 3)


def test_pearson_and_rmse_edge_cases() -> None:
    assert float(pearson(np.array([1.0, 2.0, 3.0]), np.array([2.0, 4.0, 6.0]))) == pytest.approx(1.0)
    assert math.isnan(float(pearson(np.array([0.1, 0.1, 0.1]), np.array([1.0, 2.0, 3.0]))))
    assert math.isnan(float(pearson(np.array([1.0]), np.array([2.0]))))
    assert float(rmse(np.array([1.0, 2.0]), np.array([2.0, 4.0]))) == pytest.approx(math.sqrt(2.5))
    rows = pearson(np.array([[1.0, 2.0, 3.0], [1.0, 1.0, 1.0]]), np.array([[3.0, 2.0, 1.0], [1.0, 2.0, 3.0]]))
    assert rows[0] == pytest.approx(-1.0) and math.isnan(rows[1])


def _random_groups(seed: int, levels: int = 6, people: int = 40, runs: int = 30) -> tuple[dict[str, Outcomes], ...]:
    rng = np.random.default_rng(seed)

    def make(n: int, p_solve: float) -> Outcomes:
        at = rng.integers(1, 11, size=n).astype(float)
        solved = rng.random(n) < p_solve
        at = np.where(solved, at, 10.0)
        return Outcomes(tuple(map(str, range(n))), at, solved, np.where(solved, at, np.inf))

    difficulty = np.linspace(0.2, 0.95, levels)
    human = {f"L{i}": make(people, p) for i, p in enumerate(difficulty)}
    model = {f"L{i}": make(runs, min(1.0, p + 0.05)) for i, p in enumerate(difficulty)}
    return human, model


def test_bootstrap_interval_contains_estimate_and_is_reproducible() -> None:
    human, model = _random_groups(1)
    a = compare(human, model, "full", reps=400, seed=11)
    b = compare(human, model, "full", reps=400, seed=11)
    c = compare(human, model, "full", reps=400, seed=12)
    for stat in (a.rmse["attempts"], a.r["attempts"], a.r["accuracy"], a.mean_attempts):
        assert stat is not None
        assert stat.low <= stat.value <= stat.high
        assert stat.low < stat.high
    assert a.rmse == b.rmse and a.r == b.r
    assert a.rmse["attempts"] != c.rmse["attempts"]
    # per-level intervals bracket the level values too
    lo, hi = a.human_level_ci["attempts"]
    assert np.all(lo <= a.human["attempts"]) and np.all(a.human["attempts"] <= hi)


def test_bootstrap_of_identical_players_collapses_to_the_estimate() -> None:
    def same(n: int, at: float) -> Outcomes:
        return Outcomes(tuple(map(str, range(n))), np.full(n, at), np.ones(n, bool), np.full(n, at))

    human = {"A": same(5, 2.0), "B": same(4, 6.0)}
    model = {"A": same(3, 3.0), "B": same(7, 4.0)}
    cmp = compare(human, model, reps=50, seed=0)
    e = cmp.rmse["attempts"]
    assert e.value == pytest.approx(math.sqrt((1 + 4) / 2)) and e.low == pytest.approx(e.value)
    assert e.high == pytest.approx(e.value)


def test_auccess_by_hand() -> None:
    def at(values: list[float]) -> Outcomes:
        arr = np.array(values)
        return Outcomes(tuple(map(str, range(len(arr)))), np.minimum(arr, 10), np.isfinite(arr), arr)

    assert auccess(at([1, 1])) == pytest.approx(1.0)
    assert auccess(at([math.inf])) == 0.0
    # everyone solves on the 2nd attempt: weights log(k+1)-log(k) from k=2 sum to log(101)-log(2)
    assert auccess(at([2, 2, 2])) == pytest.approx((math.log(101) - math.log(2)) / math.log(101))
    # half solve at once, half never
    assert auccess(at([1, math.inf])) == pytest.approx(0.5)


def test_cumulative_curve_and_ablation_rows(groups: tuple[dict[str, Outcomes], dict[str, Outcomes]]) -> None:
    human, model = groups
    curve = mean_curve(human, LEVELS)
    # after one placement: A 1/3 (p2), B 1/3 (p3), C 1/3 (p3)
    assert curve[0] == pytest.approx(1 / 3)
    # after ten: A 2/3, B 2/3, C 2/3
    assert curve[-1] == pytest.approx(2 / 3)
    assert np.all(np.diff(curve) >= 0)
    rows = ablation_rows([compare(human, model, "full", reps=20), compare(human, human, "copy", reps=20)])
    assert [r["variant"] for r in rows] == ["Human", "full", "copy"]
    copy = rows[2]
    assert copy["rmse_attempts"].value == 0.0  # type: ignore[union-attr]
    assert copy["r_accuracy"].value == pytest.approx(1.0)  # type: ignore[union-attr]


def test_success_without_a_flagged_placement_counts_only_by_success_trial(tmp_path: Path) -> None:
    # p1 and p2 solved by SuccessTrial, but no placement is flagged: the solving one was not logged;
    # p4 has a flagged solving placement (its 2nd of 3 logged)
    seqs = {"p1": (3, True), "p2": (10, True), "p3": (2, False), "p4": (3, True)}
    rows = [
        dict(
            ID=pid,
            Trial="A",
            AttemptNum=k,
            Tool="obj1",
            PosX=100.0,
            PosY=300.0,
            Time=1000 * (k + 1),
            SuccessTrial=solved,
            TrialOrder=0,
            SuccessPlace=pid == "p4" and k == 1,
        )
        for pid, (n, solved) in seqs.items()
        for k in range(n)
    ]
    rows_read = read_human(data.write_csv(tmp_path / "h.csv", rows, data.HUMAN_HEADER))
    o = human_outcomes(rows_read)["A"]
    by = dict(
        zip(o.players, zip(o.attempts.tolist(), o.solved.tolist(), o.solved_at.tolist(), strict=True), strict=True)
    )
    # the published definition: solved only by a logged solving placement; attempts are the logged placements
    assert by["p1"] == (3.0, False, math.inf)
    assert by["p2"] == (10.0, False, math.inf)
    assert by["p3"] == (2.0, False, math.inf)
    assert by["p4"] == (2.0, True, 2.0)
    assert o.accuracy == pytest.approx(1 / 4)
    assert o.accuracy_within == pytest.approx(1 / 4) and o.solved_within(1) == 0.0
    # by the participants' own record (SuccessTrial) three of four solved
    assert o.accuracy_reported == pytest.approx(3 / 4)
    assert level_value(o, "accuracy_reported") == pytest.approx(3 / 4)
    # the fit keeps counting an unlogged success as the placement after the last logged one
    assert dict(zip(o.players, attempt_categories(rows_read)["A"], strict=True)) == {
        "p1": 4, "p2": UNSOLVED, "p3": UNSOLVED, "p4": 2,
    }


def _shifted_groups(seed: int, shift: float) -> tuple[dict[str, Outcomes], dict[str, Outcomes], dict[str, Outcomes]]:
    """People (30 a level, widely spread), a model that plays like them (400 runs a level), and the same
    runs ``shift`` placements slower on every level."""
    rng = np.random.default_rng(seed)

    def make(at: np.ndarray) -> Outcomes:
        return Outcomes(tuple(map(str, range(len(at)))), at, np.ones(len(at), bool), at)

    human, base, other = {}, {}, {}
    for i, mean in enumerate(np.linspace(1.5, 8.0, 10)):
        human[f"L{i}"] = make(np.clip(rng.normal(mean, 2.5, 30), 1, None))
        runs = np.clip(rng.normal(mean, 2.5, 400), 1, None)
        base[f"L{i}"], other[f"L{i}"] = make(runs), make(runs + shift)
    return human, base, other


def test_paired_difference_resolves_what_two_intervals_cannot() -> None:
    human, base, other = _shifted_groups(3, 0.7)
    a, b = compare(human, base, reps=1000, seed=5), compare(human, other, reps=1000, seed=5)
    d = compare_difference(human, base, other, ("base", "slower"), reps=1000, seed=5)
    ra, rb, dr = a.rmse["attempts"], b.rmse["attempts"], d.rmse["attempts"]
    assert dr.value == pytest.approx(rb.value - ra.value)
    assert rb.low < ra.high  # the two intervals overlap ...
    assert 0 < dr.low <= dr.value <= dr.high  # ... the paired one says the slower model fits worse
    # a shift leaves the correlation as it is: r's difference is 0, and its interval says so
    r = d.r["attempts"]
    assert r.value == pytest.approx(0.0, abs=1e-12) and r.low < 0 < r.high and r.high - r.low < 0.05
    assert (d.base, d.other, d.levels) == ("base", "slower", sorted(human))


def test_paired_difference_of_a_model_with_itself_is_nil_and_reproducible() -> None:
    human, base, _ = _shifted_groups(4, 0.0)
    d = compare_difference(human, base, base, reps=300, seed=1)
    again = compare_difference(human, base, base, reps=300, seed=1)
    assert d.rmse["attempts"] == again.rmse["attempts"] and d.r["attempts"] == again.r["attempts"]
    for e in (d.rmse["attempts"], d.r["attempts"]):
        assert e.value == 0.0 and e.low < 0.0 < e.high
    assert d.rmse["attempts"] != compare_difference(human, base, base, reps=300, seed=2).rmse["attempts"]


def test_paired_difference_uses_the_levels_all_three_played() -> None:
    human, base, other = _shifted_groups(5, 0.5)
    del other["L0"], human["L9"]
    d = compare_difference(human, base, other, reps=50)
    assert d.levels == [f"L{i}" for i in range(1, 9)]
    assert compare_difference({}, base, other).rmse == {}
