"""vtlab's own level library (levels/*.json): conventions, checksums, reference solutions, determinism.

The checksum test pins every level file to a reviewed version. After reviewing a change to a
level (or adding one), update the record with:

    python tests/game/test_levels_library.py --update-checksums
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from game import Placement, simulate
from game.geometry import signed_area
from game.level import Container, Goal, Level, load_level, load_levels

ROOT = Path(__file__).resolve().parents[2]
LEVELS = ROOT / "levels"
CHECKSUMS = Path(__file__).with_name("level_checksums.json")

EXPERIMENT_IDS = {
    "Basic",
    "Bridge",
    "Catapult",
    "Chaining",
    "Gap",
    "SeeSaw",
    "Unbox",
    "Unsupport",
    "Falling_A",
    "Falling_B",
    "Launch_A",
    "Launch_B",
    "Prevention_A",
    "Prevention_B",
    "Shafts_A",
    "Shafts_B",
    "Table_A",
    "Table_B",
    "Towers_A",
    "Towers_B",
}
WALLS = {
    "_LeftWall": (-1, -1, 1, 601),
    "_BottomWall": (-1, -1, 601, 1),
    "_RightWall": (599, -1, 601, 601),
    "_TopWall": (-1, 599, 601, 601),
}


def level_paths() -> list[Path]:
    return sorted(p for p in LEVELS.glob("*.json") if not p.name.endswith(".schema.json"))


def library() -> dict[str, Level]:
    return load_levels(LEVELS)


def current_checksums() -> dict[str, str]:
    return {p.name: load_level(p).content_hash for p in level_paths()}


def test_library_has_the_experiment_levels_and_practice() -> None:
    assert set(library()) == EXPERIMENT_IDS | {"Practice"}


def test_level_files_match_their_reviewed_checksums() -> None:
    recorded = json.loads(CHECKSUMS.read_text(encoding="utf-8"))
    current = current_checksums()
    changed = sorted(n for n in current if recorded.get(n) != current[n])
    removed = sorted(n for n in recorded if n not in current)
    assert not changed and not removed, (
        f"level files changed without review: changed/new {changed}, removed {removed}. Review the change "
        "(vtlab levels check levels; vtlab levels render ...), then record it with "
        "`python tests/game/test_levels_library.py --update-checksums` and commit tests/game/level_checksums.json"
    )


@pytest.mark.parametrize("path", level_paths(), ids=lambda p: p.stem)
def test_level_follows_the_library_conventions(path: Path) -> None:
    level = load_level(path)
    assert level.concept and level.intended_solutions and level.instruction
    assert list(level.tools) == ["obj1", "obj2", "obj3"]
    assert level.world.width == level.world.height == 600 and level.world.gravity == 200
    for name, (x0, y0, x1, y1) in WALLS.items():
        wall = level.objects[name]
        assert wall.type == "Poly" and level.density_of(wall) == 0
        xs = sorted({v[0] for v in wall.vertices})
        ys = sorted({v[1] for v in wall.vertices})
        assert (xs, ys) == ([x0, x1], [y0, y1]), name
    # the colour code players learn: red target, green goal, blue movable, black static
    targets = set(level.target_names())
    for name, obj in level.objects.items():
        if isinstance(obj, Goal):
            assert obj.color == "green", name
        elif isinstance(obj, Container) and obj.inner_color is not None:
            assert obj.inner_color == "green", name
        elif name in targets:
            assert obj.color == "red", name
        elif level.is_dynamic(name):
            assert obj.color == "blue", name
        else:
            assert obj.color == "black", name
    for region in level.forbidden.values():
        assert region.color == "grey"
    for polys in level.tools.values():
        for poly in polys:
            assert signed_area(poly) < 0  # stored clockwise
            xs = [v[0] for v in poly]
            ys = [v[1] for v in poly]
            assert max(xs) - min(xs) <= 100 and max(ys) - min(ys) <= 100


@pytest.mark.parametrize("path", level_paths(), ids=lambda p: p.stem)
def test_reference_solutions_solve_and_no_action_does_not(path: Path) -> None:
    level = load_level(path)
    assert level.solutions, "every level needs at least one reference solution"
    assert not simulate(level, None, record_every=0).solved
    for sol in level.solutions:
        result = simulate(level, Placement(sol.tool, sol.x, sol.y), record_every=0)
        assert result.solved, f"{level.id}: {sol.tool} at ({sol.x}, {sol.y}) is {result.outcome.value}"


@pytest.mark.parametrize("level_id", ["Basic", "Catapult", "Towers_B", "Unsupport"])
def test_same_placement_gives_the_identical_trajectory(level_id: str) -> None:
    level = library()[level_id]
    sol = level.solutions[0]
    runs = [simulate(level, Placement(sol.tool, sol.x, sol.y)) for _ in range(2)]
    assert runs[0].trajectory is not None and runs[1].trajectory is not None
    assert runs[0].trajectory.poses == runs[1].trajectory.poses
    assert runs[0].success_time == runs[1].success_time


def test_pairs_differ_but_share_their_tools() -> None:
    levels = library()
    for a in sorted(i for i in levels if i.endswith("_A")):
        b = a[:-2] + "_B"
        assert levels[a].tools == levels[b].tools, f"{a}/{b} should offer the same tools"
        assert levels[a].content_hash != levels[b].content_hash


if __name__ == "__main__":
    if sys.argv[1:] == ["--update-checksums"]:
        CHECKSUMS.write_text(json.dumps(current_checksums(), indent=1, sort_keys=True) + "\n", encoding="utf-8")
        print(f"recorded {len(current_checksums())} level checksums in {CHECKSUMS}")
    else:
        print(__doc__)
