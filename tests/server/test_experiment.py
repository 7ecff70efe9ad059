"""Experiment files: validation with clear errors, levels by id, the demo file, balanced assignment."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from server.assignment import choose_members, plan_trials
from server.config import REPO
from server.experiment import ExperimentError, load_experiment, parse_definition
from server.samples import write_sample_experiment

DEMO_LEVELS = {"Basic", "Bridge", "Catapult", "Chaining", "Gap", "SeeSaw", "Unbox", "Unsupport", "Falling_A",
               "Falling_B", "Launch_A", "Launch_B", "Prevention_A", "Prevention_B", "Shafts_A", "Shafts_B",
               "Table_A", "Table_B", "Towers_A", "Towers_B", "Practice"}


def test_demo_names_vtlabs_21_levels() -> None:
    data = yaml.safe_load((REPO / "levels" / "experiments" / "demo.yaml").read_text(encoding="utf-8"))
    d = parse_definition(data, "demo.yaml")
    assert set(d.level_ids()) == DEMO_LEVELS and len(d.level_ids()) == 21
    assert d.practice == "Practice" and d.n_trials == 14 and d.time_limit_s == 120


def _base() -> dict:
    return {"id": "e", "title": "t", "consent": "c", "instructions": "i", "levels": ["A"],
            "completion_codes": {"completed": "X"}}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"levels": ["A", "A"]}, "levels.1: level 'A' is already used in levels.0"),
        ({"pairs": {"p": ["A", "B"]}}, "pairs.p: level 'A' is already used"),
        ({"time_limit_s": 0}, "time_limit_s: Input should be greater than 0"),
        ({"colour": "red"}, "colour: Extra inputs are not permitted"),
        ({"completion_codes": {}}, "completion_codes.completed: Field required"),
        ({"redirect_url": "javascript:alert(1)"}, "redirect_url: must be an http(s) URL"),
        ({"levels": [], "pairs": {}}, "at least one level"),
        ({"pairs": {"p": ["B"]}}, "pairs.p"),
    ],
)
def test_invalid_definitions_say_where_and_what(change: dict, message: str) -> None:
    with pytest.raises(ExperimentError) as exc:
        parse_definition({**_base(), **change}, "x.yaml")
    assert f"x.yaml: {message}" in str(exc.value) or message in str(exc.value)


def test_missing_levels_are_named(tmp_path: Path) -> None:
    path = write_sample_experiment(tmp_path)
    (tmp_path / "U2.json").unlink()
    with pytest.raises(ExperimentError, match=r"level 'U2': .*U2.json does not exist"):
        load_experiment(path, tmp_path)
    path.write_text("id: [unclosed", encoding="utf-8")
    with pytest.raises(ExperimentError, match="not valid YAML"):
        load_experiment(path, tmp_path)


def test_assignment_balances_and_orders(tmp_path: Path) -> None:
    exp = load_experiment(write_sample_experiment(tmp_path, pairs={"a": ("a1", "a2"), "b": ("b1", "b2")}), tmp_path)
    d = exp.definition
    rng = np.random.default_rng(1)
    assert choose_members(d, {"a1": 3, "a2": 2, "b1": 0, "b2": 1}, rng) == {"a": "a2", "b": "b1"}
    counts: dict[str, int] = {}
    for _ in range(40):
        for lid in choose_members(d, counts, rng).values():
            counts[lid] = counts.get(lid, 0) + 1
    assert counts == {"a1": 20, "a2": 20, "b1": 20, "b2": 20}
    plan = plan_trials(d, {"a": "a1", "b": "b2"}, np.random.default_rng(7))
    assert plan[0].practice and plan[0].trial_order is None
    assert sorted(t.level_id for t in plan[1:]) == ["U1", "U2", "a1", "b2"]
    assert [t.trial_order for t in plan[1:]] == [1, 2, 3, 4]
    again = plan_trials(d, {"a": "a1", "b": "b2"}, np.random.default_rng(7))
    assert plan == again  # the recorded seed reproduces the order


def test_demo_loads_once_its_levels_exist() -> None:
    missing = sorted(lid for lid in DEMO_LEVELS if not (REPO / "levels" / f"{lid}.json").exists())
    if missing:
        pytest.skip(f"the level designer has not written these demo levels yet: {', '.join(missing)}")
    exp = load_experiment(REPO / "levels" / "experiments" / "demo.yaml", REPO / "levels")
    assert set(exp.levels) == DEMO_LEVELS
