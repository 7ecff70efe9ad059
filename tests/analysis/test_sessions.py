"""Trial-by-trial replay: the density, the memory contract, scores, summaries and the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from analysis.attempts import HumanAttempt
from analysis.model.agent import ModelState
from analysis.model.params import ModelParams
from analysis.sessions.density import DensitySettings, PlacementDensity
from analysis.sessions.run import replay_sessions
from analysis.sessions.session import real_outcome, score_session, subset
from analysis.sessions.summary import best_variants, by_level, by_participant, participants_markdown
from game.level import Level, parse_level
from tests.analysis import compare_data as data
from vtlab.cli import main

# tiny model settings so that a "full" sample costs a couple of short rollouts
FAST = ModelParams().with_(n_rollouts=1, n_proposals=2, n_candidates=30, act_threshold=2.0)


@pytest.fixture(scope="module")
def level() -> Level:
    return parse_level(data.ball_level("Shelf"))


def _session(pid: str = "p1", level_id: str = "Shelf") -> list[HumanAttempt]:
    spots = [("obj1", 300.0, 450.0), ("obj2", 150.0, 200.0), ("obj3", 400.0, 500.0), ("obj1", 320.0, 440.0)]
    return [
        HumanAttempt(
            ID=pid,
            Trial=level_id,
            AttemptNum=k,
            Tool=t,
            PosX=x,
            PosY=y,
            Time=1000.0 * k,
            SuccessTrial=False,
            TrialOrder=0,
            SuccessPlace=False,
        )
        for k, (t, x, y) in enumerate(spots)
    ]


def test_density_is_a_density_and_never_minus_infinity() -> None:
    rng = np.random.default_rng(0)
    n = 200
    samples = np.column_stack([np.zeros(n), rng.normal(300, 20, n), rng.normal(200, 20, n)])
    d = PlacementDensity(samples, 3, (600.0, 600.0))
    # integrate p(tool 0, x, y) over the scene on a grid: about P(tool 0)
    xs = np.linspace(0, 600, 241)
    grid = np.array([[d.log_density(0, x, y) for x in xs[::4]] for y in xs[::4]])
    cell = (xs[4] - xs[0]) ** 2
    assert float(np.exp(grid).sum() * cell) == pytest.approx(d._p_tool(0), rel=0.05)
    assert sum(d._p_tool(t) for t in range(3)) == pytest.approx(1.0)
    # far from every sample, and with a tool never sampled: finite, and lower
    near, far, other = d.score(0, 300, 200), d.score(0, 590, 590), d.score(2, 300, 200)
    assert all(math.isfinite(s.log_lik) for s in (near, far, other))
    assert near.log_lik > far.log_lik and near.log_lik > other.log_lik
    assert near.percentile > 90 and far.percentile == 0.0
    for s in (near, far, other):
        assert 0.0 <= s.percentile <= 100.0


def test_density_copes_with_identical_samples() -> None:
    samples = np.tile([1.0, 100.0, 100.0], (10, 1))
    d = PlacementDensity(samples, 3, (600.0, 600.0))
    assert d.bandwidths[1] == DensitySettings().min_bandwidth
    at, away = d.score(1, 100.0, 100.0), d.score(1, 130.0, 100.0)
    assert math.isfinite(at.log_lik) and at.percentile == 100.0 and away.percentile == 0.0
    with pytest.raises(ValueError):
        DensitySettings(floor=0.0)


class RecordingState:
    """A fake model state: samples like Guess, and records what the replay tells it."""

    def __init__(self, level: Level, variant: str, params: ModelParams) -> None:
        self.inner = ModelState(level, "guess", params)
        self.tools = self.inner.tools
        self.observed: list[tuple[str, float, float, float]] = []
        self.memory_at_sample: list[list[tuple[str, float, float, float]]] = []

    @property
    def n_real(self) -> int:
        return len(self.observed)

    def tool_index(self, tool: str | int | float) -> int:
        return self.inner.tool_index(tool)

    def observe_real(self, tool: str | int, x: float, y: float, reward: float | None, *, solved: bool) -> None:
        self.observed.append((str(tool), x, y, reward))

    def sample_next(self, n: int, rng: np.random.Generator) -> np.ndarray:
        self.memory_at_sample.append(list(self.observed))
        return self.inner.sample_next(n, rng)


def test_memory_before_attempt_k_holds_exactly_the_k_earlier_outcomes(level: Level) -> None:
    states: list[RecordingState] = []

    def factory(lv: Level, variant: str, params: ModelParams) -> RecordingState:
        states.append(RecordingState(lv, variant, params))
        return states[-1]

    rows = _session()
    scores = score_session(
        level, rows, "guess", params=FAST, n_samples=8, rng=np.random.default_rng(1), state_factory=factory
    )
    (state,) = states
    assert len(scores) == len(rows) == len(state.memory_at_sample)
    for k, memory in enumerate(state.memory_at_sample):
        assert scores[k].memory == k
        expected = [(r.Tool, r.PosX, r.PosY, real_outcome(level, r, FAST)[0]) for r in rows[:k]]
        assert memory == expected


class CountingModelState(ModelState):
    """The real model state, noting how many points its own memory holds at each prediction."""

    seen: list[tuple[int, int]] = []

    def sample_next(self, n: int, rng: np.random.Generator) -> np.ndarray:
        assert self.memory is not None
        CountingModelState.seen.append((self.n_real, len(self.memory)))
        return super().sample_next(n, rng)


def test_full_model_memory_holds_only_real_outcomes_between_predictions(level: Level) -> None:
    CountingModelState.seen = []
    score_session(
        level,
        _session()[:3],
        "full",
        params=FAST,
        n_samples=3,
        rng=np.random.default_rng(3),
        state_factory=lambda lv, v, p: CountingModelState(lv, v, p),
    )
    # imagined rollouts of the samples stay in private copies: the memory has exactly k real points
    assert CountingModelState.seen == [(0, 0), (1, 1), (2, 2)]


@pytest.mark.parametrize(("variant", "fresh_at"), [("full", [1, 2, 3]), ("ps", []), ("guess", [])])
def test_a_shared_pool_replaces_the_draws_that_do_not_depend_on_the_participant(
    level: Level, variant: str, fresh_at: list[int]
) -> None:
    states: list[RecordingState] = []

    def factory(lv: Level, v: str, params: ModelParams) -> RecordingState:
        states.append(RecordingState(lv, v, params))
        return states[-1]

    pool = ModelState(level, "guess", FAST).sample_next(40, np.random.default_rng(5))
    scores = score_session(
        level, _session(), variant, params=FAST, n_samples=8, rng=np.random.default_rng(1), state_factory=factory,
        shared=pool,
    )  # fmt: skip
    # the first placement (empty memory) always comes from the pool; later ones only without memory
    assert [len(memory) for memory in states[0].memory_at_sample] == fresh_at
    assert [s.memory for s in scores] == [0, 1, 2, 3] and all(math.isfinite(s.log_lik) for s in scores)
    with pytest.raises(ValueError, match="cannot give subsets of 8"):
        score_session(level, _session(), variant, params=FAST, n_samples=8, rng=np.random.default_rng(1),
                      shared=pool[:5])  # fmt: skip


def test_a_subset_of_the_pool_is_drawn_without_replacement() -> None:
    pool = np.column_stack([np.zeros(30), np.arange(30.0), np.arange(30.0)])
    rows = subset(pool, 12, np.random.default_rng(0))
    assert rows.shape == (12, 3) and len(set(rows[:, 1])) == 12 and set(rows[:, 1]) <= set(pool[:, 1])
    assert not np.array_equal(rows, subset(pool, 12, np.random.default_rng(1)))


def test_a_participants_scores_do_not_depend_on_who_else_is_replayed(level: Level) -> None:
    kw = {"params": FAST, "n_samples": 4, "pool_factor": 3, "seed": 2}
    alone = replay_sessions(_session("p1"), {"Shelf": level}, ["full", "guess"], **kw)  # type: ignore[arg-type]
    both = replay_sessions(_session("p1") + _session("p2"), {"Shelf": level}, ["full", "guess"], **kw)  # type: ignore[arg-type]
    assert alone.scores == [s for s in both.scores if s.participant == "p1"]
    assert both.pool_draws == {"full": 12, "guess": 12}  # one pool per level and variant


def test_per_participant_summary_as_markdown(level: Level) -> None:
    rows = _session("p1") + _session("p2")[:2]
    result = replay_sessions(rows, {"Shelf": level}, ["guess", "prior"], params=FAST, n_samples=5, seed=4)
    table = participants_markdown(result.scores, ["guess", "prior"])
    lines = table.splitlines()
    assert lines[0] == "| participant | placements | log-lik Guess | log-lik Prior | best | margin |"
    best = {str(r["participant"]): r for r in best_variants(result.scores, ["guess", "prior"])}
    for pid, n in (("p1", 4), ("p2", 2)):
        (row,) = [line for line in lines if line.startswith(f"| {pid} |")]
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[1] == str(n)
        assert float(cells[2]) == pytest.approx(best[pid]["log_lik_guess"], abs=0.05)
        assert cells[4] == {"guess": "Guess", "prior": "Prior"}[str(best[pid]["best"])]
    wins = sum(1 for r in best.values() if r["best"] == "guess")
    assert f"| Guess | {sum(float(best[p]['log_lik_guess']) for p in best):.1f} | {wins} of 2 |" in table  # type: ignore[arg-type]


def test_session_stops_at_the_first_success(level: Level) -> None:
    rows = _session()
    rows[1] = rows[1].model_copy(update={"SuccessPlace": True, "SuccessTrial": True})
    scores = score_session(level, rows, "guess", params=FAST, n_samples=4, rng=np.random.default_rng(0))
    assert [s.attempt for s in scores] == [0, 1] and scores[1].recorded_success


@pytest.mark.parametrize("variant", ["full", "pm", "guess"])
def test_scores_are_finite_percentiles_in_range(level: Level, variant: str) -> None:
    scores = score_session(level, _session()[:3], variant, params=FAST, n_samples=6, rng=np.random.default_rng(2))
    assert [s.memory for s in scores] == [0, 1, 2]
    for s in scores:
        assert math.isfinite(s.log_lik) and 0.0 <= s.percentile <= 100.0 and 0.0 < s.p_tool < 1.0
        assert s.variant == variant and math.isfinite(s.reward)
        assert s.uniform_log_lik == pytest.approx(-math.log(3) - math.log(600 * 600))


def test_unknown_tool_is_a_clear_error(level: Level) -> None:
    rows = [_session()[0].model_copy(update={"Tool": "hammer"})]
    with pytest.raises(ValueError, match="tool 'hammer' is not one of the level's tools"):
        score_session(level, rows, "guess", params=FAST, n_samples=4, rng=np.random.default_rng(0))


def test_replay_sessions_reproducible_and_summarised(level: Level) -> None:
    rows = _session("p1") + _session("p2")[:2] + _session("p3", level_id="Elsewhere")
    kw = {"params": FAST, "n_samples": 5, "seed": 4}
    a = replay_sessions(rows, {"Shelf": level}, ["guess", "prior"], **kw)  # type: ignore[arg-type]
    b = replay_sessions(list(reversed(rows)), {"Shelf": level}, ["guess", "prior"], workers=2, **kw)  # type: ignore[arg-type]
    assert a.scores == b.scores
    assert any("Elsewhere" in n for n in a.notes)
    assert len(a.scores) == 2 * (4 + 2)
    parts = by_participant(a.scores)
    p1_guess = next(r for r in parts if r["participant"] == "p1" and r["variant"] == "guess")
    assert p1_guess["attempts"] == 4
    assert p1_guess["total_log_lik"] == pytest.approx(
        sum(s.log_lik for s in a.scores if s.participant == "p1" and s.variant == "guess")
    )
    assert {r["level"] for r in by_level(a.scores)} == {"Shelf"}
    gain = p1_guess["mean_gain_over_uniform"]
    assert gain == pytest.approx(p1_guess["mean_log_lik"] + math.log(3) + math.log(600 * 600))  # type: ignore[operator]
    best = best_variants(a.scores, ["guess", "prior"])
    for r in best:
        totals = {v: r[f"log_lik_{v}"] for v in ("guess", "prior")}
        assert r["best"] == max(totals, key=lambda v: totals[v])  # type: ignore[arg-type,return-value]
        assert r["margin_log_lik"] == pytest.approx(abs(totals["guess"] - totals["prior"]))  # type: ignore[operator]


def test_cli_sessions(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    levels = tmp_path / "levels"
    levels.mkdir()
    (levels / "Shelf.json").write_text(json.dumps(data.ball_level("Shelf")), encoding="utf-8")
    attempts = data.write_csv(tmp_path / "h.csv", [r.model_dump() for r in _session()[:2]], data.HUMAN_HEADER)
    out = tmp_path / "out"
    code = main(
        [
            "analysis",
            "sessions",
            "--attempts",
            str(attempts),
            "--levels",
            str(levels),
            "--variant",
            "guess",
            "--variant",
            "prior",
            "--samples",
            "4",
            "--workers",
            "1",
            "--out",
            str(out),
            "--out-markdown",
            str(tmp_path / "participants.md"),
            "--no-progress",
        ]
    )
    printed = capsys.readouterr().out
    assert (tmp_path / "participants.md").read_text().startswith("| participant | placements | log-lik Guess |")
    assert code == 0 and "participants best explained" in printed
    assert {p.name for p in out.iterdir()} == {
        "attempts.csv",
        "participants.csv",
        "levels.csv",
        "by_attempt.csv",
        "best_variant.csv",
    }
    code = main(["analysis", "sessions", "--attempts", str(attempts), "--levels", str(levels), "--param", "sigma_x"])
    assert code == 2 and "NAME=VALUE" in capsys.readouterr().err


def test_a_predictions_fresh_proposals_come_from_the_looks_distinct_and_unimagined(level: Level) -> None:
    # nothing is acted on early: every draw considers T proposals, half of them fresh
    params = FAST.with_(act_threshold=2.0, explore_share=0.5)
    state = ModelState(level, "full", params)
    looks = state.draw_looks(40, np.random.default_rng(3))
    assert looks.rewards.shape == (40, params.n_rollouts) and np.all((looks.rewards >= 0) & (looks.rewards <= 1))
    assert all(state.prior.is_legal(int(t), x, y) for t, x, y in looks.actions)
    tool, x, y = looks.actions[0]
    state.observe_real(int(tool), float(x), float(y), 0.3, solved=False)  # now only a share of proposals is fresh
    state.looks = looks
    taken: list[tuple[float, ...]] = []
    take = looks.take

    def spy_take(rng: np.random.Generator, tool: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        action, rewards = take(rng, tool)
        taken.append(tuple(action))
        return action, rewards

    imagined: list[np.ndarray] = []
    imagine = state.imagine

    def spy_imagine(action: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        imagined.append(action)
        return imagine(action, rng)

    looks.take = spy_take  # type: ignore[method-assign]
    state.imagine = spy_imagine  # type: ignore[method-assign]
    draws = state.sample_next(4, np.random.default_rng(8))
    assert draws.shape == (4, 3)
    assert len(taken) + len(imagined) == 4 * params.n_proposals  # each proposal: a look, or imagined here
    assert 0 < len(taken) < 4 * params.n_proposals  # explore_share 0.5: some of each
    assert len(set(taken)) == len(taken)  # distinct within one prediction
    assert set(taken) <= {tuple(a) for a in looks.actions}
    assert state.n_real == 1  # the prediction left the state alone


def test_looks_start_a_new_order_when_used_up_and_need_a_model_state(level: Level) -> None:
    looks = ModelState(level, "full", FAST).draw_looks(3, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    looks.start(rng)
    first = {tuple(looks.take(rng)[0]) for _ in range(3)}
    assert first == {tuple(a) for a in looks.actions}
    assert tuple(looks.take(rng)[0]) in first  # a fourth: the order starts again


def test_looks_of_one_tool_are_distinct_until_that_tools_are_used_up(level: Level) -> None:
    looks = ModelState(level, "full", FAST).draw_looks(30, np.random.default_rng(0))
    rng = np.random.default_rng(2)
    looks.start(rng)
    tool = int(looks.actions[0, 0])
    of_tool = {tuple(a) for a in looks.actions if int(a[0]) == tool}
    taken = [tuple(looks.take(rng, tool)[0]) for _ in range(len(of_tool))]
    assert set(taken) == of_tool  # each look of that tool once, and only those
    others = [tuple(looks.take(rng)[0]) for _ in range(30 - len(of_tool))]
    assert not set(others) & of_tool  # untaken looks of any tool come next, then a new order
    assert tuple(looks.take(rng, tool)[0]) in of_tool
    with pytest.raises(TypeError, match="looks need a ModelState"):
        score_session(
            level, _session(), "full", params=FAST, n_samples=4, rng=rng, looks=looks,
            state_factory=lambda lv, v, p: RecordingState(lv, v, p),
        )  # fmt: skip


def test_replay_with_and_without_looks_scores_the_same_placements(level: Level) -> None:
    kw = {"params": FAST, "n_samples": 4, "pool_factor": 3, "seed": 2}
    rows = _session("p1")
    with_looks = replay_sessions(rows, {"Shelf": level}, ["full"], looks_factor=5, **kw)  # type: ignore[arg-type]
    without = replay_sessions(rows, {"Shelf": level}, ["full"], looks_factor=0, **kw)  # type: ignore[arg-type]
    key = [(s.attempt, s.memory, s.tool, s.x, s.y, s.reward) for s in with_looks.scores]
    assert key == [(s.attempt, s.memory, s.tool, s.x, s.y, s.reward) for s in without.scores]
    assert all(math.isfinite(s.log_lik) for s in with_looks.scores)
    # the first placement comes from the shared pool either way; the later ones' draws differ
    assert with_looks.scores[0].log_lik == without.scores[0].log_lik
    assert [s.log_lik for s in with_looks.scores[1:]] != [s.log_lik for s in without.scores[1:]]
    with pytest.raises(ValueError, match="looks_factor"):
        replay_sessions(rows, {"Shelf": level}, ["full"], looks_factor=-1, **kw)  # type: ignore[arg-type]
