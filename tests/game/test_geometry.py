"""Polygon helpers: convexity, winding, container walls and exact separations."""

from __future__ import annotations

import pytest

from game import geometry

SQUARE = [(0.0, 0.0), (0.0, 10.0), (10.0, 10.0), (10.0, 0.0)]


def test_convexity_and_winding() -> None:
    assert geometry.is_convex(SQUARE)
    assert not geometry.is_convex([(0, 0), (10, 0), (5, 2), (10, 10), (0, 10)])
    assert not geometry.is_convex([(0, 0), (1, 1), (2, 2)])  # degenerate
    assert geometry.signed_area(geometry.clockwise(list(reversed(SQUARE)))) == -100
    assert geometry.centroid(SQUARE) == (5.0, 5.0)


def test_container_walls_are_convex_clockwise_and_follow_the_cup() -> None:
    walls = geometry.container_walls([(100, 200), (100, 50), (300, 50), (300, 200)], 10)
    assert len(walls) == 3
    assert all(geometry.is_convex(w) and geometry.signed_area(w) < 0 for w in walls)
    xmin, ymin, xmax, ymax = geometry.bounding_box(walls)
    assert (xmin, ymin, xmax, ymax) == (95, 45, 305, 200)


@pytest.mark.parametrize(("other", "gap"), [
    ([(10, 0), (10, 10), (20, 10), (20, 0)], 0.0),  # touching along an edge
    ([(11, 0), (11, 10), (20, 10), (20, 0)], 1.0),
    ([(5, 5), (5, 15), (15, 15)], -5.0),
    ([(13, 13), (13, 20), (20, 20), (20, 13)], 3.0),  # apart diagonally: the gap on the best axis
])
def test_polygon_separation(other: list[tuple[float, float]], gap: float) -> None:
    assert geometry.polygon_separation(SQUARE, other) == pytest.approx(gap)


def test_capsule_and_circle_separation() -> None:
    assert geometry.capsule_polygon_separation((15, 5), (15, 5), 5, SQUARE) == pytest.approx(0)
    assert geometry.capsule_polygon_separation((5, 5), (5, 5), 1, SQUARE) == -1
    assert geometry.capsule_polygon_separation((13, 14), (13, 14), 1, SQUARE) == pytest.approx(4)
    assert geometry.capsule_polygon_separation((12, -5), (12, 20), 2, SQUARE) == pytest.approx(0)
    assert geometry.capsule_polygon_separation((-5, 5), (20, 5), 1, SQUARE) == -1
