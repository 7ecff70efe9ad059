"""The original engine's bounding-box tree (game.bbtree) and what game.narrow_phase takes from it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from game import ORIGINAL, Placement, load_level
from game.bbtree import BBTree
from game.broadphase import missing_static_pairs
from game.legality import check_placement
from game.level import level_files
from game.narrow_phase import OriginalNarrowPhase
from game.original import import_file
from game.world import build_world

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "vt-levels" / "Original"


@dataclass
class Box:
    name: str
    bb_l: float
    bb_b: float
    bb_r: float
    bb_t: float

    def move(self, dx: float, dy: float) -> None:
        self.bb_l += dx
        self.bb_r += dx
        self.bb_b += dy
        self.bb_t += dy


def reported(tree: BBTree) -> list[tuple[str, str]]:
    pairs: list[tuple[str, str]] = []
    tree.reindex_query(lambda a, b: pairs.append((a.name, b.name)))
    return pairs


def test_a_body_at_rest_on_an_earlier_static_shape_is_not_paired_until_it_moves() -> None:
    static = BBTree()
    tree = BBTree(static)
    floor = Box("floor", 0, -10, 100, 0)
    static.insert(floor, 0)
    crate = Box("crate", 40, 0, 60, 20)  # touching the floor, inserted after it
    tree.insert(crate, 1)
    assert reported(tree) == []  # the original's quirk: no pair at insertion, none while unmoved
    assert reported(tree) == []
    crate.move(0, -0.01)  # its box leaves its leaf: re-inserted and queried, dynamic shape first
    assert reported(tree) == [("crate", "floor")]
    assert reported(tree) == [("floor", "crate")]  # unmoved again: the cached pair, static first


def test_pairs_between_moving_shapes_are_cached_and_dropped() -> None:
    static = BBTree()
    tree = BBTree(static)
    a, b, far = Box("a", 0, 0, 10, 10), Box("b", 5, 5, 15, 15), Box("far", 100, 100, 110, 110)
    for i, box in enumerate((a, b, far)):
        tree.insert(box, i)
    assert reported(tree) == [("b", "a")]  # found when b was inserted (as b, a); reported while neither moves
    b.move(50, 50)  # b leaves a: its pairs are cleared and not found again
    assert reported(tree) == []
    far.move(-40, -40)  # far now overlaps b
    assert sorted(map(sorted, reported(tree))) == [["b", "far"]]


def _levels() -> list[Path]:
    own = level_files(ROOT / "levels")
    shared = level_files(SHARED) if SHARED.is_dir() else []
    return own + shared


@pytest.mark.parametrize("path", _levels(), ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_the_tree_misses_the_same_contacts_at_the_start_as_the_late_contact_model(path: Path) -> None:
    """Two independent models of the original's start-of-run quirk must agree: the stamp
    bookkeeping of game.broadphase and the full tree of game.bbtree."""
    level = load_level(path) if path.parent.name == "levels" else import_file(path)
    tool = next(iter(level.tools))
    place = next(((x, y) for y in range(560, 20, -60) for x in range(40, 580, 60)
                  if check_placement(level, tool, x, y).legal), None)
    world = build_world(level, ORIGINAL, tool=None if place is None else (tool, *place))
    late = {(name, s._shape) for name, shapes in missing_static_pairs(level, world).items() for s in shapes}
    phase = OriginalNarrowPhase(world, level)
    raw: set[frozenset[object]] = set()
    tree_pair = phase._pair

    def record(a: object, b: object) -> None:
        raw.add(frozenset((a.handle, b.handle)))  # type: ignore[attr-defined]
        tree_pair(a, b)  # type: ignore[arg-type]

    phase._pair = record  # type: ignore[method-assign]
    phase._prepare()  # the original's first step, at the initial poses
    owner = {s._shape: name for name, shapes in world.shapes.items() for s in shapes}
    geoms = list(phase.geoms.values())
    for d in geoms:
        if d.body is None or d.body.velocity != (0, 0):
            continue
        for st in geoms:
            if st.body is not None:
                continue
            if not (d.bb_l <= st.bb_r and st.bb_l <= d.bb_r and d.bb_b <= st.bb_t and st.bb_b <= d.bb_t):
                continue
            is_late = (owner[d.handle], st.handle) in late
            assert (frozenset((d.handle, st.handle)) in raw) != is_late, (owner[d.handle], owner[st.handle])


def test_faithful_runs_are_deterministic_and_reach_the_same_outcome_class() -> None:
    level = load_level(ROOT / "levels" / "Towers_A.json")
    solution = level.solutions[0]
    place = Placement(solution.tool, solution.x, solution.y)
    from game import simulate
    from game.settings import FAITHFUL

    a = simulate(level, place, settings=FAITHFUL)
    b = simulate(level, place, settings=FAITHFUL)
    assert a.to_json() == b.to_json()
    assert a.solved  # the level's reference solution also solves in the original's engine
