"""Level generators: determinism, validity, stored solutions, discard counts, roles, transforms, CLI."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import pytest

from analysis.generators import TEMPLATES, generate, get_template
from analysis.generators import transform as tf
from analysis.generators.cli import register_generate
from analysis.generators.generate import GenerationReport, overlaps
from analysis.generators.roles import analyse
from analysis.generators.strategy import Region, Strategy
from analysis.generators.templates import Ranges, Template
from game.level import load_levels, parse_level
from game.simulate import Placement, simulate
from tests.analysis.gen_fixtures import LEVELS_DIR, push_level, real_level
from vtlab.cli import main as vtlab_main

# the Basic template on the fixture level, with a smaller search to keep the tests fast
BASIC_LIKE = dataclasses.replace(
    TEMPLATES["Basic"],
    name="PushTest",
    bases=("PushTest",),
    strategy=dataclasses.replace(TEMPLATES["Basic"].strategy, nx=5, ny=3, max_simulations=20),
)


def _assert_solvable(level) -> None:  # type: ignore[no-untyped-def]
    assert level.solutions, f"{level.id} has no stored solution"
    sol = level.solutions[0]
    assert simulate(level, Placement(sol.tool, sol.x, sol.y), record_every=0).solved, f"{level.id}: {sol}"
    assert not simulate(level, None, record_every=0).solved, f"{level.id} is solved without a tool"


def test_fixture_level_is_what_the_template_expects() -> None:
    base = push_level()
    _assert_solvable(base)
    scene = analyse(base)
    assert scene.target == "Ball"
    assert scene.supports("Ball") == ["Bench"]
    assert scene.frame == {"_Floor", "_Left", "_Right", "_Top"}
    assert scene.cluster("Ball") == {"Ball", "Bench"}


def test_same_seed_same_levels_and_another_seed_other_levels() -> None:
    base = push_level()
    a, ra = generate(BASIC_LIKE, [base], 2, seed=11)
    b, rb = generate(BASIC_LIKE, [base], 2, seed=11)
    c, _ = generate(BASIC_LIKE, [base], 2, seed=12)
    assert [lv.canonical_json() for lv in a] == [lv.canonical_json() for lv in b]
    assert ra.to_json() == rb.to_json()
    assert {lv.content_hash for lv in a}.isdisjoint({lv.content_hash for lv in c})
    assert len({lv.content_hash for lv in a}) == 2  # the draws differ from one another


def test_generated_levels_are_valid_and_their_solutions_solve_them(tmp_path: Path) -> None:
    levels, report = generate(BASIC_LIKE, [push_level()], 3, seed=0, out=tmp_path)
    assert report.kept == len(levels) == 3
    assert report.draws == report.kept + sum(report.discarded.values())
    loaded = load_levels(tmp_path)  # the written files load back (and the manifest is skipped)
    assert sorted(loaded) == sorted(lv.id for lv in levels)
    for level in loaded.values():
        _assert_solvable(level)
        assert not (overlaps(level) - overlaps(push_level()))
    manifest = json.loads((tmp_path / "_generation.json").read_text())
    assert manifest["kept"] == 3 and manifest["requested"] == 3
    assert manifest["bases"] == {"PushTest": push_level().content_hash}


def test_the_draws_actually_vary_the_scene_and_the_tools() -> None:
    base = push_level()
    levels, _ = generate(BASIC_LIKE, [base], 3, seed=5)
    radii = {round(lv.objects["Ball"].radius, 3) for lv in levels}
    benches = {tuple(map(tuple, lv.objects["Bench"].vertices)) for lv in levels}
    tools = {json.dumps(lv.tools["wedge"]) for lv in levels}
    assert len(radii) == 3 and len(benches) == 3 and len(tools) == 3


def test_unsolvable_draws_are_discarded_and_counted() -> None:
    # a strategy that only tries the empty top-left corner cannot solve any draw
    corner = Strategy("corner", "nowhere useful", lambda scene: Region(10, 60, 540, 590), nx=2, ny=2)
    hopeless = dataclasses.replace(BASIC_LIKE, strategy=corner)
    levels, report = generate(hopeless, [push_level()], 2, seed=0, max_draws=5)
    assert levels == []
    assert report.draws == 5
    assert report.discarded["no_solution_found"] + report.discarded["overlap"] == 5
    assert report.discarded["no_solution_found"] >= 1


def test_overlapping_draws_are_discarded_as_overlap() -> None:
    # the goal pushed 60-90 units right lands inside the bench every time
    pushy = dataclasses.replace(
        BASIC_LIKE, ranges=Ranges(goal_shift=(60.0, 90.0), cluster_shift=(0.0, 0.0), mirror_p=0.0)
    )
    levels, report = generate(pushy, [push_level()], 1, seed=0, max_draws=4)
    assert levels == [] and report.discarded["overlap"] == 4


def test_report_lists_every_reason() -> None:
    data = GenerationReport("X", 1).to_json()
    assert set(data["discarded"]) == {"invalid", "overlap", "solved_without_tool", "no_solution_found"}


def test_mirror_twice_is_the_identity_and_tools_mirror_about_the_click() -> None:
    base = push_level()
    data = base.model_dump(mode="json")
    tf.mirror_level(data)
    once = parse_level(data, "m")
    assert once.objects["Ball"].position == (250.0, 175.0)
    assert once.solutions[0].x == 230.0
    tf.mirror_level(data)
    assert parse_level(data, "m").canonical_json() == base.canonical_json()
    wedge = tf.transform_tool(base.model_dump(mode="json")["tools"]["wedge"], 2.0, 1.0, mirror=True)
    assert sorted(tuple(p) for p in wedge[0]) == sorted([(60.0, 15.0), (-60.0, 15.0), (-60.0, -15.0)])


def test_unknown_template_and_missing_base_say_what_to_do(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="Basic, Catapult, Shafts, Table_A, Table_B"):
        get_template("Nope")
    with pytest.raises(Exception, match="needs a base level"):
        TEMPLATES["Basic"].load_bases(tmp_path)


def test_register_generate_adds_a_working_subcommand(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    levels_dir = tmp_path / "levels"
    levels_dir.mkdir()
    (levels_dir / "Basic.json").write_text(push_level("Basic").model_dump_json(), encoding="utf-8")
    parser = argparse.ArgumentParser(prog="levels")
    register_generate(parser.add_subparsers(dest="cmd"))
    args = parser.parse_args(["generate", "basic", "--n", "1", "--seed", "4", "--out", str(tmp_path / "out"),
                              "--levels", str(levels_dir), "--json"])  # fmt: skip
    assert args.func(args) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["kept"] == 1 and report["template"] == "Basic"
    assert len(load_levels(tmp_path / "out")) == 1
    # a host CLI gets user errors as its own exception type
    hosted = argparse.ArgumentParser(prog="levels")
    register_generate(hosted.add_subparsers(dest="cmd"), error=KeyError)
    bad = hosted.parse_args(["generate", "Basic", "--n", "0", "--out", str(tmp_path / "x")])
    with pytest.raises(KeyError, match="--n must be at least 1"):
        bad.func(bad)


def test_vtlab_generate_reports_user_errors_without_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert vtlab_main(["levels", "generate", "Nope", "--out", str(tmp_path)]) == 2
    assert "unknown template 'Nope'" in capsys.readouterr().err
    assert vtlab_main(["levels", "generate", "Basic", "--n", "0", "--out", str(tmp_path)]) == 2
    assert vtlab_main(["levels", "generate", "Basic", "--out", str(tmp_path), "--levels", str(tmp_path / "none")]) == 2
    assert "needs a base level" in capsys.readouterr().err


@pytest.mark.parametrize("name", list(TEMPLATES))
def test_each_template_generates_from_vtlabs_own_level(name: str) -> None:
    template: Template = TEMPLATES[name]
    for base in template.bases:
        real_level(base)  # skips while the base level is not designed yet
    bases = template.load_bases(LEVELS_DIR)
    levels, report = generate(template, bases, 1, seed=0, max_draws=30)
    assert report.kept == 1, report.to_json()
    for level in levels:
        _assert_solvable(level)
        assert level.id.startswith(f"{name}_s0_")
