"""Fitting the model to people: recovers a planted uniform share and spreads from the full model's first
placements, is reproducible, writes its outputs, and ships its result with provenance."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from analysis.attempts import HumanAttempt
from analysis.fit import (
    FIT_PARAMS,
    PRIOR_GRID,
    UNSOLVED,
    EvalTask,
    Fitter,
    attempt_categories,
    evaluate_level,
    first_placements,
    fit_prior,
    parse_grid,
    write_fit,
)
from analysis.model.agent import ModelState, run_model
from analysis.model.likelihood import LegalGrid, Placement, legal_grid, score_prior
from analysis.model.numerics import numeric_stack
from analysis.model.params import ADDED_LATER, FITTED_NAMES, ModelParams, PriorShape, fitted_file
from analysis.sessions.density import DensitySettings
from game.level import Level, parse_level
from game.settings import ENGINE_VERSION
from tests.analysis import compare_data as data
from tests.analysis.model_helpers import bridge_level
from vtlab.cli import main as vtlab_main

# small and quick: two rollouts per proposal, three proposals, runs of at most 6 s of game time
BASE = ModelParams().with_(
    n_rollouts=2,
    n_proposals=3,
    n_candidates=60,
    n_local_candidates=20,
    sigma_x=30.0,
    sigma_y=60.0,
    prior_uniform=0.1,
    prior_top=0.0,
    prior_support=0.0,
    # the rest as the tests were written against, not whatever the shipped fit holds
    prior_contact=0.039,
    sigma_contact=16.757,
    tool_size=0.0,  # uniform tools and objects unless a test plants a preference
    object_size=0.0,
    act_threshold=0.9,
    collision_direction=0.05,
    collision_elasticity=0.4,
    settings=ModelParams().settings.with_(max_time=3.0),
)
# On this small level a tool resting under the ball is also one touching its underside (there is no
# room below it), so the support and contact shares trade off; the tests of the other shares hold
# the support share at 0, as their planted priors have it.
NO_SUPPORT = {**PRIOR_GRID, "prior_support": (0.0,)}


@pytest.fixture(scope="module")
def level() -> Level:
    return parse_level(data.ball_level("Shelf"))


def _first_placements_of(
    level: Level, truth: ModelParams, n: int, seed: int, cell: float = 10.0
) -> tuple[dict[str, list[Placement]], dict[str, LegalGrid]]:
    """``n`` first placements of the full model with ``truth`` on ``level``, and the level's legality grid."""
    state = ModelState(level, "full", truth)
    pts = state.sample_next(n, np.random.default_rng(seed))
    firsts = {level.id: [(state.tools[int(t)], float(x), float(y)) for t, x, y in pts]}
    return firsts, {level.id: legal_grid(level, cell=cell)}


def _rows(runs: list[list[tuple[str, float, float, bool]]]) -> list[HumanAttempt]:
    rows = []
    for i, run in enumerate(runs):
        for k, (tool, x, y, success) in enumerate(run):
            rows.append(
                HumanAttempt(
                    ID=f"p{i}",
                    Trial="Shelf",
                    AttemptNum=k,
                    Tool=tool,
                    PosX=x,
                    PosY=y,
                    Time=0.0,
                    SuccessTrial=run[-1][3],
                    TrialOrder=0,
                    SuccessPlace=success,
                )
            )
    return rows


@pytest.fixture(scope="module")
def people(level: Level) -> list[HumanAttempt]:
    """15 "participants" played by the full model."""
    runs = []
    for seed in range(15):
        attempts = run_model(level, "full", BASE, np.random.default_rng(1000 + seed))
        runs.append([(a.tool, a.x, a.y, a.success) for a in attempts])
    return _rows(runs)


def test_first_placements_and_attempt_categories(people: list[HumanAttempt]) -> None:
    firsts = first_placements(list(reversed(people)))
    assert list(firsts) == ["Shelf"] and len(firsts["Shelf"]) == 15
    by_id: dict[str, list[HumanAttempt]] = {}
    for r in people:
        by_id.setdefault(r.ID, []).append(r)
    assert firsts["Shelf"][0] == next((r.Tool, r.PosX, r.PosY) for r in by_id["p0"] if r.AttemptNum == 0)
    cats = attempt_categories(people)["Shelf"]
    assert len(cats) == 15 and all(1 <= c <= UNSOLVED for c in cats)
    solved = [next((r.AttemptNum + 1 for r in v if r.SuccessPlace), UNSOLVED) for _, v in sorted(by_id.items())]
    assert sorted(cats) == sorted(solved)


def test_fit_recovers_a_planted_uniform_share_and_spreads_from_the_full_models_first_placements(level: Level) -> None:
    # the full model with an act threshold below any reward acts on its first proposal, so its first
    # placements follow the prior exactly: the data identify the prior's uniform share (planted 0.25)
    # as well as its spreads
    truth = BASE.with_(sigma_x=12.0, sigma_y=90.0, prior_uniform=0.25, prior_edge=0.0, act_threshold=-1.0, n_rollouts=1)
    firsts, grids = _first_placements_of(level, truth, 400, seed=5)
    fit = fit_prior(grids, firsts, NO_SUPPORT)
    assert fit.best["sigma_x"] == pytest.approx(12.0, rel=0.35)
    assert fit.best["sigma_y"] == pytest.approx(90.0, rel=0.25)
    assert fit.best["prior_uniform"] == pytest.approx(0.25, abs=0.08)
    assert fit.log_lik > fit.uniform_log_lik + 0.3  # the planted prior is far from uniform
    # the fitted point beats the planted one only by what sampling allows, and both beat a far-off one
    (planted_score,) = score_prior(grids, firsts, PriorShape(12.0, 90.0, 0.25))
    (far,) = score_prior(grids, firsts, PriorShape(150.0, 10.0, 0.0))
    assert planted_score.prior <= fit.log_lik + 1e-9 and far.prior < planted_score.prior - 0.2


def test_first_placements_with_a_planted_contact_share_prefer_it(level: Level) -> None:
    # samples of a prior whose clicks put the tool against an object in 40 % of cases score higher
    # under that share than without it, and the prior fit finds a share near it
    truth = BASE.with_(
        sigma_x=12.0, sigma_y=90.0, prior_uniform=0.1, prior_contact=0.4, sigma_contact=8.0, prior_edge=0.0
    )
    truth = truth.with_(act_threshold=-1.0, n_rollouts=1)
    firsts, grids = _first_placements_of(level, truth, 400, seed=9)
    (planted,) = score_prior(grids, firsts, PriorShape(12.0, 90.0, 0.1, 0.4, 8.0))
    (without,) = score_prior(grids, firsts, PriorShape(12.0, 90.0, 0.1, 0.0, 8.0))
    assert planted.prior > without.prior + 0.1
    fit = fit_prior(grids, firsts, NO_SUPPORT)
    assert fit.best["prior_contact"] == pytest.approx(0.4, abs=0.12)
    assert fit.best["sigma_contact"] == pytest.approx(8.0, rel=0.5)


def test_fit_recovers_a_planted_edge_share_from_the_full_models_first_placements(level: Level) -> None:
    # a planted share of clicks at the objects' ends (0.7) is found again by the prior fit, and
    # scores higher than clicks spread across the objects
    truth = BASE.with_(sigma_x=10.0, sigma_y=90.0, prior_uniform=0.1, prior_contact=0.0, prior_edge=0.7)
    firsts, grids = _first_placements_of(level, truth.with_(act_threshold=-1.0, n_rollouts=1), 400, seed=13)
    (planted,) = score_prior(grids, firsts, PriorShape(10.0, 90.0, 0.1, 0.0, 15.0, 0.7))
    (across,) = score_prior(grids, firsts, PriorShape(10.0, 90.0, 0.1, 0.0, 15.0, 0.0))
    assert planted.prior > across.prior + 0.05
    fit = fit_prior(grids, firsts, NO_SUPPORT)
    assert fit.best["prior_edge"] == pytest.approx(0.7, abs=0.2)


def test_fit_recovers_a_planted_top_share_from_the_full_models_first_placements(level: Level) -> None:
    # a planted share of drops from the top of the scene (0.3, spread 10 units) is found again by the
    # prior fit, and scores higher than the same prior without drops
    truth = BASE.with_(sigma_x=10.0, sigma_y=60.0, prior_uniform=0.1, prior_edge=0.0, prior_top=0.3, sigma_top=10.0)
    # 800 clicks: at 400 the top share and its spread trade off enough that one draw in five of the
    # stream found 0.42 (spread 16) where the others found 0.25-0.34
    firsts, grids = _first_placements_of(level, truth.with_(act_threshold=-1.0, n_rollouts=1), 800, seed=17)
    (planted,) = score_prior(grids, firsts, PriorShape(10.0, 60.0, 0.1, 0.0, 15.0, 0.0, 0.3, 10.0))
    (without,) = score_prior(grids, firsts, PriorShape(10.0, 60.0, 0.1, 0.0, 15.0, 0.0, 0.0, 10.0))
    assert planted.prior > without.prior + 0.2
    fit = fit_prior(grids, firsts, NO_SUPPORT)
    assert fit.best["prior_top"] == pytest.approx(0.3, abs=0.1)
    assert fit.best["sigma_top"] == pytest.approx(10.0, rel=0.5)


def test_fit_recovers_a_planted_support_share_from_the_full_models_first_placements() -> None:
    # a planted share of tools resting under the plank of a bridge (0.4, spread 4 units) is found
    # again by the prior fit, and scores higher than the same prior without it
    level = bridge_level()
    truth = BASE.with_(sigma_x=15.0, sigma_y=80.0, prior_uniform=0.1, prior_contact=0.1, prior_edge=0.2)
    truth = truth.with_(prior_support=0.4, sigma_support=4.0, act_threshold=-1.0, n_rollouts=1)
    firsts, grids = _first_placements_of(level, truth, 400, seed=19, cell=5.0)
    shares = (15.0, 80.0, 0.1, 0.1, truth.sigma_contact, 0.2, 0.0, 10.0)
    (planted,) = score_prior(grids, firsts, PriorShape(*shares, 0.4, 4.0))
    (without,) = score_prior(grids, firsts, PriorShape(*shares, 0.0, 4.0))
    assert planted.prior > without.prior + 0.2
    fit = fit_prior(grids, firsts)
    assert fit.best["prior_support"] == pytest.approx(0.4, abs=0.1)
    assert fit.best["sigma_support"] == pytest.approx(4.0, rel=0.5)


def test_fit_recovers_a_planted_tool_size_from_the_full_models_first_placements(level: Level) -> None:
    # the full model whose prior draws tools in proportion to area ** 1.5 (Shelf's tools: 400, 600 and
    # 150 square units, so chances 0.33, 0.60, 0.08): the prior fit finds that power again, and the
    # planted prior scores higher than the same prior with uniform tools
    truth = BASE.with_(sigma_x=12.0, sigma_y=90.0, prior_uniform=0.1, prior_edge=0.0, tool_size=1.5)
    firsts, grids = _first_placements_of(level, truth.with_(act_threshold=-1.0, n_rollouts=1), 600, seed=23)
    shares = (12.0, 90.0, 0.1, 0.0, 15.0, 0.0, 0.0, 10.0, 0.0, 3.0)
    (planted,) = score_prior(grids, firsts, PriorShape(*shares, 1.5))
    (uniform_tools,) = score_prior(grids, firsts, PriorShape(*shares, 0.0))
    assert planted.prior > uniform_tools.prior + 0.1
    fit = fit_prior(grids, firsts, NO_SUPPORT)
    assert fit.best["tool_size"] == pytest.approx(1.5, abs=0.4)


def test_fit_recovers_a_planted_object_size_from_the_full_models_first_placements() -> None:
    # the full model whose prior centres its clicks on the plank (box 2000 square units) and the ball
    # (900) in proportion to area ** 1.5 (chances 0.77, 0.23): the prior fit finds that power again,
    # and the planted prior scores higher than the same prior with uniform objects
    level = bridge_level()
    truth = BASE.with_(sigma_x=12.0, sigma_y=40.0, prior_uniform=0.1, prior_edge=0.0, object_size=1.5)
    firsts, grids = _first_placements_of(level, truth.with_(act_threshold=-1.0, n_rollouts=1), 600, seed=29)
    shares = (12.0, 40.0, 0.1, 0.0, 15.0, 0.0, 0.0, 10.0, 0.0, 3.0, 0.0)
    (planted,) = score_prior(grids, firsts, PriorShape(*shares, 1.5))
    (uniform_objects,) = score_prior(grids, firsts, PriorShape(*shares, 0.0))
    assert planted.prior > uniform_objects.prior + 0.05
    fit = fit_prior(grids, firsts, NO_SUPPORT)
    assert fit.best["object_size"] == pytest.approx(1.5, abs=0.5)


def test_common_random_numbers_and_cache(level: Level, people: list[HumanAttempt]) -> None:
    placements = tuple(first_placements(people)["Shelf"])
    cats = attempt_categories(people)["Shelf"]
    task = EvalTask(level, BASE, placements, cats, 3, 5, 5, DensitySettings())
    assert evaluate_level(task) == evaluate_level(task)
    # a different seed gives different samples, so (almost surely) a different value
    assert evaluate_level(task) != evaluate_level(EvalTask(level, BASE, placements, cats, 3, 5, 6, DensitySettings()))
    fitter = Fitter({"Shelf": level}, {"Shelf": list(placements)}, {"Shelf": cats}, base=BASE, runs=3, n_samples=5)
    first = fitter.full_grid({"act_threshold": (0.3, 0.9)})
    assert len(first.surface) == 2
    calls = []
    fitter.params = lambda point: calls.append(point) or Fitter.params(fitter, point)  # type: ignore[method-assign]
    again = fitter.full_grid({"act_threshold": (0.3, 0.9, 1.0)})
    assert len(set(calls)) == 1 and calls[0][0] == 1.0  # parameters of the new point only
    assert len(again.surface) == 3  # only the new point was computed
    assert {p: again.surface[p] for p in first.surface} == first.surface
    # a contact share that leaves the uniform share no room is no parameter set: -inf, never run
    result = fitter.full_grid({"prior_contact": (0.1, 1.0)})
    assert result.best["prior_contact"] == 0.1 and len(result.surface) == len(again.surface) + 1
    bad = tuple(1.0 if n == "prior_contact" else getattr(BASE, n) for n in FIT_PARAMS)
    assert fitter.evaluate([bad]) == [-math.inf] and bad not in fitter.surface


def test_a_parameter_of_later_attempts_leaves_the_first_placements_term_as_it_was(
    level: Level, people: list[HumanAttempt]
) -> None:
    # how much a real failure counts acts only once a run has failed: every run's first placement and
    # the extra draws stay the same, so only the attempts term may move
    placements = tuple(first_placements(people)["Shelf"])
    cats = attempt_categories(people)["Shelf"]
    fits = [
        evaluate_level(
            EvalTask(level, BASE.with_(real_failure_discount=d), placements, cats, 6, 5, 3, DensitySettings())
        )
        for d in (0.0, 1.0)
    ]
    assert fits[0].first == fits[1].first
    assert fits[0].mean_attempts > 1.5  # runs failed, so the discount had something to act on


def test_outputs_cli_and_shipping(
    tmp_path: Path, people: list[HumanAttempt], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    levels = tmp_path / "levels"
    levels.mkdir()
    (levels / "Shelf.json").write_text(json.dumps(data.ball_level("Shelf")), encoding="utf-8")
    human = data.write_csv(tmp_path / "h.csv", [r.model_dump() for r in people], data.HUMAN_HEADER)
    out = tmp_path / "fit"
    shipped = tmp_path / "fitted_params.json"
    monkeypatch.setattr("analysis.fit.FITTED_FILE", shipped)
    argv = ["model", "fit", "--human", str(human), "--levels", str(levels), "--runs", "2", "--samples", "4"]
    argv += ["--rounds", "1", "--workers", "1", "--no-progress", "--out", str(out), "--seed", "3", "--ship"]
    argv += ["--grid", "act_threshold=0.5,0.9", "--grid", "collision_direction=0.2"]
    argv += ["--grid", "collision_elasticity=0.2", "--grid", "prior_contact=0.1", "--grid", "sigma_contact=15"]
    argv += ["--grid", "explore_share=0.5", "--param", "explore_share=0.5"]
    argv += ["--param", "n_rollouts=1", "--param", "n_proposals=1"]
    argv += ["--param", "max_time=4", "--param", "act_threshold=0.5"]  # the sweep is then exactly 0.5, 0.9
    assert vtlab_main(argv) == 0  # through the real command line: vtlab model fit
    printed = capsys.readouterr().out
    assert "act_threshold =" in printed and "prior: sigma_x" in printed
    assert "at the edge of its grid" in printed  # two values only: the fitted one is at an edge
    assert {p.name for p in out.iterdir()} == {"fitted.csv", "surface.csv", "surface.png", "prior.csv"}
    header = (out / "surface.csv").read_text().splitlines()[0].split(",")
    assert header[: len(FIT_PARAMS)] == list(FIT_PARAMS) and "attempts_Shelf" in header
    saved = json.loads(shipped.read_text())
    assert set(saved["params"]) == set(FITTED_NAMES)
    prov = saved["provenance"]
    assert prov["seed"] == 3 and prov["objective"] == "both" and prov["levels"] == ["Shelf"]
    assert len(prov["data_sha256"]) == 64 and prov["command"].startswith("vtlab model fit --human")
    assert prov["engine"] == ENGINE_VERSION and prov["numerics"] == numeric_stack()
    assert prov["real_attempts"] == prov["imagined_rollouts"] == "original_engine"
    assert prov["prior_mean_log_lik"] < 0 and "prior_fitted_by" not in prov  # this fit fitted its prior
    # keeping the shipped prior: the provenance says which fit it came from, and its likelihoods
    argv = [a for a in argv if a != "--ship"] + ["--keep-prior", "--ship"]
    assert vtlab_main(argv) == 0
    assert "prior: sigma_x" not in capsys.readouterr().out
    kept, real = json.loads(shipped.read_text())["provenance"], fitted_file()["provenance"]
    assert kept["prior_fitted_by"] == real.get("prior_fitted_by", real["command"])
    assert kept["prior_mean_log_lik"] == real["prior_mean_log_lik"]


def test_the_shipped_fit_is_the_models_default() -> None:
    shipped = fitted_file()
    # every fitted name, except one added after this fit was made: that one is what the model was then
    assert set(shipped["params"]) <= set(FITTED_NAMES)
    assert set(FITTED_NAMES) - set(shipped["params"]) <= set(ADDED_LATER)
    for name, value in {**ADDED_LATER, **shipped["params"]}.items():
        assert getattr(ModelParams(), name) == value
    for key in ("data_sha256", "command", "seed", "objective_value", "engine", "numerics", "imagined_rollouts"):
        assert key in shipped["provenance"], key


def test_grid_options_are_checked(level: Level) -> None:
    assert parse_grid(["act_threshold=0.5,0.7"])["act_threshold"] == (0.5, 0.7)
    for bad in ("sigma=5", "act_threshold", "act_threshold=a,b", "act_threshold=", "sigma_x=5"):
        with pytest.raises(ValueError, match="--grid"):
            parse_grid([bad])
    with pytest.raises(ValueError, match="tool"):
        Fitter({"L": parse_level(data.ball_level("L"))}, {"L": [("hammer", 1.0, 2.0)]}, {"L": (1,)})
    with pytest.raises(ValueError, match="attempt counts"):
        Fitter({"Shelf": level}, {"Shelf": [("obj1", 1.0, 2.0)]})


def test_write_fit_without_sweeps(tmp_path: Path, level: Level, people: list[HumanAttempt]) -> None:
    fitter = Fitter({"Shelf": level}, first_placements(people[:6]), objective="first", base=BASE, runs=2, n_samples=3)
    paths = write_fit(fitter.full_grid({}), tmp_path)
    assert [p.name for p in paths] == ["fitted.csv", "surface.csv"]
    fitted = (tmp_path / "fitted.csv").read_text()
    assert "act_threshold" in fitted and "objective" in fitted
