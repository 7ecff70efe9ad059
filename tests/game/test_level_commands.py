"""``vtlab levels``: check, import/export of the original format, render, schema; malformed files."""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from game import original
from game.geometry import signed_area
from game.level import LevelError, json_schema, load_level, parse_level
from vtlab.cli import main
from vtlab.level_checks import check_levels, grid_points

ROOT = Path(__file__).resolve().parents[2]
LEVELS = ROOT / "levels"
# the original game's files live beside the project (never inside it); CI gets a copy of shared/
VT_LEVELS = Path(os.environ.get("VTLAB_VT_LEVELS", ROOT.parent / "shared" / "vt-levels"))
# a coarse grid keeps the library check fast in CI; the figures in docs/levels.md use the default 25
CI_GRID = "6"


def basic() -> dict[str, Any]:
    data: dict[str, Any] = json.loads((LEVELS / "Basic.json").read_text(encoding="utf-8"))
    return data


def write(directory: Path, data: dict[str, Any]) -> Path:
    path = directory / f"{data['id']}.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_the_level_library_passes_its_checks(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["levels", "check", str(LEVELS), "--grid", CI_GRID])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "21 of 21 levels pass" in out


def test_check_reports_each_problem_and_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = basic()
    solved_already = copy.deepcopy(good)
    solved_already["id"] = "InTheCup"
    solved_already["objects"]["Ball"]["position"] = [278, 40]  # starts inside the cup
    bad_solution = copy.deepcopy(good)
    bad_solution["id"] = "BadSolution"
    bad_solution["solutions"] = [{"tool": "obj1", "x": 440, "y": 235, "note": "overlaps the ball"}]
    broken = copy.deepcopy(good)
    broken["id"] = "Broken"
    broken["objects"]["Ball"]["radius"] = -3
    for data in (good, solved_already, bad_solution, broken):
        write(tmp_path, data)
    code = main(["levels", "check", str(tmp_path), "--grid", "3", "--workers", "1", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 1 and report["passed"] is False
    by_file = {Path(r["path"]).stem: r for r in report["levels"]}
    assert by_file["Basic"]["passed"] and by_file["Basic"]["chance_rate"] is not None
    assert any("no action" in p for p in by_file["InTheCup"]["problems"])
    assert any("illegal" in p for p in by_file["BadSolution"]["problems"])
    assert not by_file["Broken"]["valid"]
    assert any(
        e.endswith("objects.Ball.radius: must be > 0") and "Broken.json" in e for e in by_file["Broken"]["errors"]
    )


def test_a_too_easy_level_fails_the_chance_threshold(tmp_path: Path) -> None:
    path = write(tmp_path, basic())
    (report,) = check_levels([path], grid=4, workers=1, max_chance=0.0)
    assert not report.passed and any("chance rate" in p for p in report.problems)
    assert set(report.chance) == {"obj1", "obj2", "obj3"}
    assert all(c.legal > 0 for c in report.chance.values())


def test_chance_grid_covers_the_world_inside_its_border() -> None:
    level = load_level(LEVELS / "Basic.json")
    points = grid_points(level, 25)
    assert len(points) == 625
    assert min(p[0] for p in points) == 12 and max(p[1] for p in points) == 588


def test_check_of_a_missing_folder_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["levels", "check", "/no/such/folder"]) == 2
    assert "not a folder" in capsys.readouterr().err


def original_files() -> list[Path]:
    return sorted(VT_LEVELS.glob("*/*.json"))


needs_vt_levels = pytest.mark.skipif(
    not original_files(), reason=f"the original Virtual Tools levels are not at {VT_LEVELS} (set VTLAB_VT_LEVELS)"
)


@needs_vt_levels
def test_every_original_file_imports_and_round_trips(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    files = original_files()
    imported, exported, again = tmp_path / "imported", tmp_path / "exported", tmp_path / "again"
    assert main(["levels", "import", *map(str, files), "--out", str(imported)]) == 0
    assert main(["levels", "export", str(imported), "--out", str(exported)]) == 0
    assert main(["levels", "import", str(exported), "--out", str(again)]) == 0
    capsys.readouterr()
    assert len(list(imported.glob("*.json"))) == len({f.stem for f in files})
    for f in files:
        first = load_level(imported / f"{f.stem}.json")
        assert first.content_hash == original.import_file(f).content_hash
        assert load_level(again / f"{f.stem}.json").content_hash == first.content_hash, f.stem


def test_own_levels_export_to_the_original_format_and_back(tmp_path: Path) -> None:
    for path in sorted(LEVELS.glob("*.json")):
        if path.name.endswith(".schema.json"):
            continue
        level = load_level(path)
        back = original.from_original(original.to_original(level), level.id)
        # the original format has no concept, intended solutions or reference solutions
        stripped = level.model_copy(update={"concept": "", "intended_solutions": "", "solutions": []})
        assert back.content_hash == stripped.content_hash, level.id


def test_import_of_a_file_that_is_not_a_level_fails_cleanly(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "Nope.json"
    bad.write_text('{"world": 3}', encoding="utf-8")
    assert main(["levels", "import", str(bad), "--out", str(tmp_path / "out")]) == 1
    assert "Nope.json" in capsys.readouterr().err


def test_malformed_file_messages_name_file_field_and_problem(tmp_path: Path) -> None:
    data = basic()
    data["objects"]["Ball"]["radius"] = 0
    with pytest.raises(LevelError, match=r"Basic\.json: objects\.Ball\.radius: must be > 0"):
        load_level(write(tmp_path, data))
    data = basic()
    data["tools"]["obj1"] = [[[0, 0], [40, 0], [10, 10], [0, 40]]]  # an arrow head: concave
    with pytest.raises(LevelError, match=r"Basic\.json: tools\.obj1\.0: .*convex"):
        load_level(write(tmp_path, data))


def test_counter_clockwise_polygons_are_accepted_and_stored_clockwise(tmp_path: Path) -> None:
    data = basic()
    data["objects"]["Table"]["vertices"] = list(reversed(data["objects"]["Table"]["vertices"]))
    data["tools"]["obj3"] = [list(reversed(data["tools"]["obj3"][0]))]
    assert signed_area(data["tools"]["obj3"][0]) > 0
    level = load_level(write(tmp_path, data))
    assert signed_area(level.tools["obj3"][0]) < 0
    assert signed_area(level.objects["Table"].vertices) < 0  # type: ignore[union-attr]
    assert level.content_hash == load_level(LEVELS / "Basic.json").content_hash


JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**6), 10**6) | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)


def paths_into(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    found = [prefix]
    if isinstance(data, dict):
        for k, v in data.items():
            found += paths_into(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            found += paths_into(v, (*prefix, i))
    return found


BASIC_PATHS = paths_into(basic())[1:]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(where=st.sampled_from(BASIC_PATHS), value=JSON, drop=st.booleans())
def test_malformed_level_files_raise_only_level_error(
    tmp_path: Path, where: tuple[Any, ...], value: Any, drop: bool
) -> None:
    data = basic()
    node = data
    for key in where[:-1]:
        node = node[key]
    if drop and isinstance(node, dict):
        del node[where[-1]]
    else:
        node[where[-1]] = value
    path = tmp_path / "Basic.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    try:
        load_level(path)
    except LevelError as exc:
        assert str(exc).startswith(str(path))


@given(text=st.text(max_size=60))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_arbitrary_file_contents_raise_only_level_error(tmp_path: Path, text: str) -> None:
    path = tmp_path / "Basic.json"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(LevelError):
        load_level(path)


def red_at(image: Image.Image, x: float, y: float, scale: float = 1.0) -> bool:
    """Whether the picture is red at world point (x, y) (y up, so the row is flipped)."""
    px = image.getpixel((int(x * scale), int(image.height - y * scale)))
    assert isinstance(px, tuple)
    return px[0] > 200 and px[1] < 60 and px[2] < 60


def test_render_draws_the_target_red_where_it_is(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "basic.png"
    assert main(["levels", "render", "Basic", "--levels", str(LEVELS), "--out", str(out)]) == 0
    image = Image.open(out).convert("RGB")
    assert image.size == (600, 600)
    ball = load_level(LEVELS / "Basic.json").objects["Ball"]
    bx, by = ball.position  # type: ignore[union-attr]
    assert red_at(image, bx, by) and not red_at(image, bx, by + 40)
    small = tmp_path / "small.png"
    assert main(["levels", "render", str(LEVELS / "Basic.json"), "--out", str(small), "--size", "300"]) == 0
    image = Image.open(small).convert("RGB")
    assert image.size == (300, 300) and red_at(image, bx, by, scale=0.5)
    capsys.readouterr()


def test_render_with_a_placement_reports_its_outcome(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sol = load_level(LEVELS / "Basic.json").solutions[0]
    out = tmp_path / "solved.png"
    args = ["levels", "render", "Basic", "--levels", str(LEVELS), "--out", str(out)]
    assert main([*args, "--tool", sol.tool, "--x", str(sol.x), "--y", str(sol.y)]) == 0
    assert "solved" in capsys.readouterr().out and out.exists()
    assert main([*args, "--tool", "obj1"]) == 2  # a placement needs x and y too
    assert main([*args, "--tool", "nope", "--x", "1", "--y", "1"]) == 0
    assert "illegal" in capsys.readouterr().out


def test_contact_sheet_holds_every_level(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sheet.png"
    assert main(["levels", "render", "--all", str(LEVELS), "--out", str(out), "--size", "500", "--columns", "5"]) == 0
    image = Image.open(out)
    assert image.width == 500 and image.height > 5 * 100  # 21 levels: five rows of 100-pixel tiles
    capsys.readouterr()


def test_schema_command_writes_the_generated_schema(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "level.schema.json"
    assert main(["levels", "schema", "--out", str(out)]) == 0
    assert json.loads(out.read_text(encoding="utf-8")) == json_schema()
    published = json.loads((LEVELS / "level.schema.json").read_text(encoding="utf-8"))
    assert published == json_schema(), (
        "levels/level.schema.json is stale: run `vtlab levels schema --out levels/level.schema.json`"
    )
    capsys.readouterr()


def test_parse_level_accepts_every_library_level_as_data() -> None:
    benchmark_levels = sorted((ROOT / "benchmarks" / "levels").glob("*.json"))
    assert benchmark_levels  # the benchmarks' own scenes are levels too
    for path in sorted(LEVELS.glob("*.json")) + benchmark_levels:
        if not path.name.endswith(".schema.json"):
            assert parse_level(json.loads(path.read_text(encoding="utf-8")), str(path)).id == path.stem
