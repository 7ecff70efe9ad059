"""Placement legality: a status with a reason, never an exception; checked against brute force."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from game import check_placement, load_level, parse_level, simulate
from game.geometry import container_walls
from game.level import Ball, Compound, Container, Goal, Level, Poly
from game.simulate import Outcome, Placement
from tests.game.helpers import table_level

LEVEL = parse_level(table_level(
    objects={**table_level()["objects"],
             "Target": {"type": "Goal", "vertices": [[300, 300], [300, 350], [350, 350], [350, 300]]}},
    forbidden={"Zone": {"vertices": [[420, 420], [420, 520], [520, 520], [520, 420]]}},
))


def test_a_clear_spot_is_legal() -> None:
    assert check_placement(LEVEL, "obj1", 450, 300).legal


def test_touching_counts_as_illegal() -> None:
    # the box (40 x 40) resting exactly on the table top (y = 200)
    verdict = check_placement(LEVEL, "obj1", 450, 220)
    assert not verdict.legal and verdict.hits == ("Table",)
    assert check_placement(LEVEL, "obj1", 450, 220.001).legal


@pytest.mark.parametrize(("x", "y", "hit"), [
    (325, 325, "Target"),  # a goal region
    (100, 60, "Cup"),  # the interior of a container, clear of its walls
    (470, 470, "Zone"),  # a forbidden region
    (230, 240, "Ball"),
    (20, 300, "_LeftWall"),
])
def test_regions_and_solids_make_a_placement_illegal(x: float, y: float, hit: str) -> None:
    verdict = check_placement(LEVEL, "obj1", x, y)
    assert not verdict.legal
    assert hit in verdict.hits and verdict.reason and hit in verdict.reason


@pytest.mark.parametrize(("x", "y"), [(0, 300), (300, 0), (600, 300), (300, 600), (-5, 300), (300, 1e300)])
def test_click_must_be_strictly_inside_the_world(x: float, y: float) -> None:
    verdict = check_placement(LEVEL, "obj3", x, y)
    assert not verdict.legal and verdict.reason and "outside" in verdict.reason


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "abc", None, [1, 2]])
def test_non_numbers_are_illegal_with_a_reason(bad: object) -> None:
    verdict = check_placement(LEVEL, "obj1", bad, 300)  # type: ignore[arg-type]
    assert not verdict.legal and verdict.reason


@pytest.mark.parametrize("tool", ["obj4", "", None, 3])
def test_unknown_tool_is_illegal(tool: object) -> None:
    verdict = check_placement(LEVEL, tool, 300, 300)  # type: ignore[arg-type]
    assert not verdict.legal and verdict.reason and "unknown tool" in verdict.reason
    assert simulate(LEVEL, Placement(tool, 300, 300)).outcome is Outcome.ILLEGAL  # type: ignore[arg-type]


# --- brute force: exact polygon/circle overlap from the level definition ------------------------

Poly2 = Sequence[Sequence[float]]


def _project(poly: Poly2, ax: float, ay: float) -> tuple[float, float]:
    d = [p[0] * ax + p[1] * ay for p in poly]
    return min(d), max(d)


def polygon_gap(a: Poly2, b: Poly2) -> float:
    """Largest separation along any edge normal: > 0 apart, <= 0 overlapping or touching."""
    gap = -math.inf
    for poly in (a, b):
        n = len(poly)
        for i in range(n):
            ex, ey = poly[(i + 1) % n][0] - poly[i][0], poly[(i + 1) % n][1] - poly[i][1]
            length = math.hypot(ex, ey)
            ax, ay = -ey / length, ex / length
            amin, amax = _project(a, ax, ay)
            bmin, bmax = _project(b, ax, ay)
            gap = max(gap, bmin - amax, amin - bmax)
    return gap


def circle_gap(poly: Poly2, c: Sequence[float], r: float) -> float:
    """Distance from the circle to the polygon (<= 0 overlapping or touching)."""
    n = len(poly)
    inside = all(
        (poly[(i + 1) % n][0] - poly[i][0]) * (c[1] - poly[i][1])
        - (poly[(i + 1) % n][1] - poly[i][1]) * (c[0] - poly[i][0]) <= 0
        for i in range(n)
    )  # clockwise polygon
    if inside:
        return -r
    best = math.inf
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        dx, dy = x2 - x1, y2 - y1
        t = max(0.0, min(1.0, ((c[0] - x1) * dx + (c[1] - y1) * dy) / (dx * dx + dy * dy)))
        best = min(best, math.hypot(c[0] - (x1 + t * dx), c[1] - (y1 + t * dy)))
    return best - r


def scene_gaps(level: Level, tool: str, x: float, y: float) -> list[float]:
    gaps = []
    for part in level.tools[tool]:
        placed = [(vx + x, vy + y) for vx, vy in part]
        for obj in level.objects.values():
            if isinstance(obj, Ball):
                gaps.append(circle_gap(placed, obj.position, obj.radius))
            elif isinstance(obj, (Poly, Goal)):
                gaps.append(polygon_gap(placed, obj.vertices))
            elif isinstance(obj, Compound):
                gaps.extend(polygon_gap(placed, p) for p in obj.polys)
            elif isinstance(obj, Container):
                gaps.extend(polygon_gap(placed, w) for w in container_walls(obj.points, obj.width))
                gaps.append(polygon_gap(placed, obj.points))
        gaps.extend(polygon_gap(placed, f.vertices) for f in level.forbidden.values())
    return gaps


coords = st.floats(min_value=-100, max_value=700, allow_nan=False)
anything = st.one_of(coords, st.floats(), st.integers(-10**400, 10**400), st.none(), st.text(max_size=3))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tool=st.sampled_from(["obj1", "obj2", "obj3"]), x=coords, y=coords)
def test_legality_agrees_with_brute_force_overlap(tool: str, x: float, y: float) -> None:
    verdict = check_placement(LEVEL, tool, x, y)
    if not (0 < x < 600 and 0 < y < 600):
        assert not verdict.legal
        return
    gaps = scene_gaps(LEVEL, tool, x, y)
    if min(abs(g) for g in gaps) < 1e-7:
        return  # an exact tie at touching: floating point decides, not the rule
    assert verdict.legal == all(g > 0 for g in gaps)


@settings(max_examples=200, deadline=None)
@given(tool=st.one_of(st.sampled_from(["obj1", "obj2", "obj3"]), st.text(max_size=4)), x=anything, y=anything)
def test_check_placement_never_raises(tool: str, x: object, y: object) -> None:
    verdict = check_placement(LEVEL, tool, x, y)  # type: ignore[arg-type]
    assert isinstance(verdict.legal, bool)
    assert verdict.legal or verdict.reason


LIBRARY = Path(__file__).resolve().parents[2] / "levels"


@pytest.mark.parametrize("level_id", ["Bridge", "Falling_A"])
def test_legality_agrees_with_brute_force_on_a_grid_of_library_placements(level_id: str) -> None:
    """Round click coordinates used to hit a Chipmunk quirk: a contact reported for shapes that are
    several units apart when edges line up exactly. Every verdict must match the exact overlap."""
    level = load_level(LIBRARY / f"{level_id}.json")
    wrong = []
    for tool in level.tools:
        for x in range(10, 600, 10):
            for y in range(10, 600, 10):
                gap = min(scene_gaps(level, tool, x, y))
                if abs(gap) < 1e-6:
                    continue  # exact touching is a tie that floating point may decide either way
                if check_placement(level, tool, x, y).legal != (gap > 0):
                    wrong.append((tool, x, y, gap))
    assert not wrong, wrong[:10]
