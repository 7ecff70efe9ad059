"""The original engine's bounding-box tree (game/original_contacts/src/bbtree.c) and what the contacts take from
it."""

from __future__ import annotations

from pathlib import Path

import pytest

from game import Placement, load_level, simulate
from game.late_contacts import missing_static_pairs
from game.legality import check_placement
from game.level import level_files
from game.original import import_file
from game.original_contacts import OriginalContacts, _native
from game.original_contacts.shapes import shape_specs
from game.settings import DEFAULT, ORIGINAL_ENGINE
from game.world import build_world

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "vt-levels" / "Original"
NAMES = ["floor", "crate", "a", "b", "far"]


class Boxes:
    """Bare boxes in the compiled tree (hash id = index in NAMES)."""

    def __init__(self) -> None:
        self.engine = _native.Engine(dt=0.01, slop=0.1, bias_coef=0.1, persistence=3)
        self.boxes: dict[str, list[float]] = {}

    def insert(self, name: str, left: float, b: float, r: float, t: float, static: bool = False) -> None:
        self.boxes[name] = [left, b, r, t]
        self.engine.add_box(NAMES.index(name), static, left, b, r, t)

    def move(self, name: str, dx: float, dy: float) -> None:
        box = self.boxes[name]
        box[0] += dx
        box[2] += dx
        box[1] += dy
        box[3] += dy
        self.engine.set_box(NAMES.index(name), *box)

    def reported(self) -> list[tuple[str, str]]:
        return [(NAMES[a], NAMES[b]) for a, b in self.engine.tree_query()]


def test_a_body_at_rest_on_an_earlier_static_shape_is_not_paired_until_it_moves() -> None:
    tree = Boxes()
    tree.insert("floor", 0, -10, 100, 0, static=True)
    tree.insert("crate", 40, 0, 60, 20)  # touching the floor, inserted after it
    assert tree.reported() == []  # the original's quirk: no pair at insertion, none while unmoved
    assert tree.reported() == []
    tree.move("crate", 0, -0.01)  # its box leaves its leaf: re-inserted and queried, dynamic shape first
    assert tree.reported() == [("crate", "floor")]
    assert tree.reported() == [("floor", "crate")]  # unmoved again: the cached pair, static first


def test_pairs_between_moving_shapes_are_cached_and_dropped() -> None:
    tree = Boxes()
    tree.insert("a", 0, 0, 10, 10)
    tree.insert("b", 5, 5, 15, 15)
    tree.insert("far", 100, 100, 110, 110)
    assert tree.reported() == [("b", "a")]  # found when b was inserted (as b, a); reported while neither moves
    tree.move("b", 50, 50)  # b leaves a: its pairs are cleared and not found again
    assert tree.reported() == []
    tree.move("far", -40, -40)  # far now overlaps b
    assert sorted(map(sorted, tree.reported())) == [["b", "far"]]


def _levels() -> list[Path]:
    own = level_files(ROOT / "levels")
    shared = level_files(SHARED) if SHARED.is_dir() else []
    return own + shared


def _touch(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


@pytest.mark.parametrize("path", _levels(), ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_the_tree_misses_the_same_contacts_at_the_start_as_the_late_contact_model(path: Path) -> None:
    """Two independent models of the original's start-of-run quirk must agree: the stamp
    bookkeeping of game.late_contacts and the full tree of the compiled contacts."""
    level = load_level(path) if path.parent.name == "levels" else import_file(path)
    tool = next(iter(level.tools))
    place = next(((x, y) for y in range(560, 20, -60) for x in range(40, 580, 60)
                  if check_placement(level, tool, x, y).legal), None)
    world = build_world(level, DEFAULT, tool=None if place is None else (tool, *place))
    late = {(name, s) for name, shapes in missing_static_pairs(level, world).items() for s in shapes}
    shapes = [s for _, group in world.shapes.items() for s in group]  # in creation order: index = hash id
    owner = {s: name for name, group in world.shapes.items() for s in group}
    sensor = {spec[1] for spec, _ in shape_specs(level, world) if spec[4]}
    contacts = OriginalContacts(world, level)
    raw = {frozenset(p) for p in contacts.first_pairs()}  # the original's first step, at the initial poses
    boxes = {h: (static, tuple(box)) for h, static, *box in contacts.engine.boxes()}
    for d, (d_static, d_box) in boxes.items():
        body = shapes[d].body
        if d_static or d in sensor or body.velocity != (0, 0):
            continue
        for st, (st_static, st_box) in boxes.items():
            if not st_static or st in sensor or not _touch(d_box, st_box):
                continue
            is_late = (owner[shapes[d]], shapes[st]) in late
            assert (frozenset((d, st)) in raw) != is_late, (owner[shapes[d]], owner[shapes[st]])


def test_original_engine_runs_are_deterministic_and_reach_the_same_outcome_class() -> None:
    level = load_level(ROOT / "levels" / "Towers_A.json")
    solution = level.solutions[0]
    place = Placement(solution.tool, solution.x, solution.y)
    a = simulate(level, place, settings=ORIGINAL_ENGINE)
    b = simulate(level, place, settings=ORIGINAL_ENGINE)
    assert a.to_json() == b.to_json()
    assert a.solved  # the level's reference solution also solves in the original's engine
