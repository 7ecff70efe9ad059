"""Fitting the full model to first placements: recovers a known prior spread, reproducible, outputs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from analysis.attempts import HumanAttempt
from analysis.fit import (
    FIT_PARAMS,
    EvalTask,
    Fitter,
    evaluate_level,
    first_placements,
    parse_grid,
    write_fit,
)
from analysis.model.agent import ModelState
from analysis.model.params import ModelParams
from analysis.sessions.density import DensitySettings
from game.level import Level, parse_level
from tests.analysis import compare_data as data
from vtlab.cli import main as vtlab_main

# act_threshold below any reward: the model acts on its first proposal after one rollout, so its first
# placement is a prior sample and the prior spread is what the data identify. The search starts far
# from the truth (sigma 80), and must find sigma 10.
BASE = ModelParams().with_(n_rollouts=1, n_proposals=1, n_candidates=20, act_threshold=-1.0, sigma_x=80.0, sigma_y=80.0)
GRID = {"sigma_x": (10.0, 80.0), "sigma_y": (10.0, 80.0)}


@pytest.fixture(scope="module")
def level() -> Level:
    return parse_level(data.ball_level("Shelf"))


@pytest.fixture(scope="module")
def people(level: Level) -> list[HumanAttempt]:
    """30 "participants" whose first placements come from the model with sigma 10 (and a later one each)."""
    truth = BASE.with_(sigma_x=10.0, sigma_y=10.0)
    samples = ModelState(level, "full", truth).sample_next(30, np.random.default_rng(99))
    rows = []
    for i, (t, x, y) in enumerate(samples):
        tool = list(level.tools)[int(t)]
        for k, (px, py) in enumerate([(x, y), (50.0, 500.0)]):
            rows.append(
                HumanAttempt(
                    ID=f"p{i}",
                    Trial="Shelf",
                    AttemptNum=k,
                    Tool=tool,
                    PosX=px,
                    PosY=py,
                    Time=0.0,
                    SuccessTrial=False,
                    TrialOrder=0,
                    SuccessPlace=False,
                )
            )
    return rows


def test_first_placements_are_the_lowest_attempt_numbers(people: list[HumanAttempt]) -> None:
    firsts = first_placements(list(reversed(people)))
    assert list(firsts) == ["Shelf"] and len(firsts["Shelf"]) == 30
    assert all((x, y) != (50.0, 500.0) for _, x, y in firsts["Shelf"])


def test_fit_recovers_the_prior_spread(level: Level, people: list[HumanAttempt]) -> None:
    fitter = Fitter({"Shelf": level}, first_placements(people), base=BASE, n_samples=60, seed=1)
    result = fitter.coordinate(GRID, rounds=1)
    assert result.best["sigma_x"] == 10.0 and result.best["sigma_y"] == 10.0
    assert result.n_placements == 30
    # the best point is the best of the surface, and each total is the sum over its levels
    assert result.best_log_lik == max(result.total(p) for p in result.surface)
    assert np.isfinite(result.best_log_lik)
    # the sweeps of sigma_x evaluated both grid values
    (sweep,) = [s for s in result.sweeps if s[1] == "sigma_x"]
    assert sweep[2] == [10.0, 80.0] and sweep[3][0] > sweep[3][1]


def test_common_random_numbers_and_cache(level: Level, people: list[HumanAttempt]) -> None:
    placements = tuple(first_placements(people)["Shelf"])
    task = EvalTask(level, BASE, placements, 20, 5, DensitySettings())
    assert evaluate_level(task) == evaluate_level(task)
    # a different seed gives different samples, so (almost surely) a different value
    assert evaluate_level(task) != evaluate_level(EvalTask(level, BASE, placements, 20, 6, DensitySettings()))
    fitter = Fitter({"Shelf": level}, {"Shelf": list(placements)}, base=BASE, n_samples=20, seed=5)
    first = fitter.full_grid({"sigma_x": (10.0, 40.0)})
    assert len(first.surface) == 2
    calls = []
    fitter.params = lambda point: calls.append(point) or Fitter.params(fitter, point)  # type: ignore[method-assign]
    again = fitter.full_grid({"sigma_x": (10.0, 40.0, 80.0)})
    assert len(calls) == 1 and len(again.surface) == 3  # only the new point was computed
    assert {p: again.surface[p] for p in first.surface} == first.surface


def test_outputs_and_cli(
    tmp_path: Path, level: Level, people: list[HumanAttempt], capsys: pytest.CaptureFixture[str]
) -> None:
    levels = tmp_path / "levels"
    levels.mkdir()
    (levels / "Shelf.json").write_text(json.dumps(data.ball_level("Shelf")), encoding="utf-8")
    human = data.write_csv(tmp_path / "h.csv", [r.model_dump() for r in people[:20]], data.HUMAN_HEADER)
    out = tmp_path / "fit"
    argv = [
        "model",
        "fit",
        "--human",
        str(human),
        "--levels",
        str(levels),
        "--samples",
        "10",
        "--rounds",
        "1",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        str(out),
        "--grid",
        "sigma_x=10,40",
        "--grid",
        "sigma_y=20",
        "--grid",
        "act_threshold=-1",
        "--grid",
        "collision_direction=0.2",
        "--grid",
        "collision_elasticity=0.2",
        "--param",
        "n_rollouts=1",
        "--param",
        "n_proposals=1",
    ]
    assert vtlab_main(argv) == 0  # through the real command line: vtlab model fit
    printed = capsys.readouterr().out
    assert "sigma_x =" in printed
    assert {p.name for p in out.iterdir()} == {"fitted.csv", "surface.csv", "surface.png"}
    header = (out / "surface.csv").read_text().splitlines()[0].split(",")
    assert header[: len(FIT_PARAMS)] == list(FIT_PARAMS) and "log_lik_Shelf" in header


def test_grid_options_are_checked() -> None:
    assert parse_grid(["sigma_x=5,15"])["sigma_x"] == (5.0, 15.0)
    for bad in ("sigma=5", "sigma_x", "sigma_x=a,b", "sigma_x="):
        with pytest.raises(ValueError, match="--grid"):
            parse_grid([bad])
    with pytest.raises(ValueError, match="tool"):
        Fitter({"L": parse_level(data.ball_level("L"))}, {"L": [("hammer", 1.0, 2.0)]})


def test_write_fit_without_sweeps(tmp_path: Path, level: Level, people: list[HumanAttempt]) -> None:
    fitter = Fitter({"Shelf": level}, first_placements(people[:6]), base=BASE, n_samples=5, seed=0)
    paths = write_fit(fitter.full_grid({}), tmp_path)
    assert [p.name for p in paths] == ["fitted.csv", "surface.csv"]
