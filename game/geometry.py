"""Plain 2-D polygon helpers (y-up world coordinates).

The original game requires convex polygons wound clockwise in the y-up frame; vtlab accepts either
winding and stores clockwise, so these helpers work with any orientation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Point = tuple[float, float]
Polygon = list[Point]


def signed_area(vertices: Sequence[Sequence[float]]) -> float:
    """Shoelace area: positive for counter-clockwise, negative for clockwise (y up)."""
    total = 0.0
    n = len(vertices)
    for i in range(n):
        x1, y1 = vertices[i][0], vertices[i][1]
        x2, y2 = vertices[(i + 1) % n][0], vertices[(i + 1) % n][1]
        total += x1 * y2 - x2 * y1
    return total / 2.0


def area(vertices: Sequence[Sequence[float]]) -> float:
    return abs(signed_area(vertices))


def centroid(vertices: Sequence[Sequence[float]]) -> Point:
    """Area centroid of a simple polygon (either winding)."""
    a2 = 0.0
    cx = cy = 0.0
    n = len(vertices)
    for i in range(n):
        x1, y1 = vertices[i][0], vertices[i][1]
        x2, y2 = vertices[(i + 1) % n][0], vertices[(i + 1) % n][1]
        cross = x1 * y2 - x2 * y1
        a2 += cross
        cx += (x1 + x2) * cross
        cy += (y1 + y2) * cross
    if a2 == 0.0:
        xs = [v[0] for v in vertices]
        ys = [v[1] for v in vertices]
        return (sum(xs) / n, sum(ys) / n)
    return (cx / (3.0 * a2), cy / (3.0 * a2))


def is_convex(vertices: Sequence[Sequence[float]]) -> bool:
    """True when every turn goes the same way (collinear points allowed) and the area is non-zero."""
    n = len(vertices)
    if n < 3 or area(vertices) == 0.0:
        return False
    sign = 0
    for i in range(n):
        ax, ay = vertices[i][0], vertices[i][1]
        bx, by = vertices[(i + 1) % n][0], vertices[(i + 1) % n][1]
        cx, cy = vertices[(i + 2) % n][0], vertices[(i + 2) % n][1]
        cross = (bx - ax) * (cy - by) - (by - ay) * (cx - bx)
        if cross == 0:
            continue
        s = 1 if cross > 0 else -1
        if sign == 0:
            sign = s
        elif s != sign:
            return False
    # A star polygon turns one way at every vertex but winds more than once; reject it.
    turning = 0.0
    for i in range(n):
        ax, ay = vertices[i][0], vertices[i][1]
        bx, by = vertices[(i + 1) % n][0], vertices[(i + 1) % n][1]
        cx, cy = vertices[(i + 2) % n][0], vertices[(i + 2) % n][1]
        a1 = math.atan2(by - ay, bx - ax)
        a2 = math.atan2(cy - by, cx - bx)
        d = (a2 - a1 + math.pi) % (2 * math.pi) - math.pi
        turning += d
    return abs(abs(turning) - 2 * math.pi) < 1e-6


def clockwise(vertices: Sequence[Sequence[float]]) -> Polygon:
    """The polygon wound clockwise in the y-up frame (the original game's convention)."""
    pts = [(float(v[0]), float(v[1])) for v in vertices]
    if signed_area(pts) > 0:
        pts.reverse()
    return pts


def translate(vertices: Sequence[Sequence[float]], dx: float, dy: float) -> Polygon:
    return [(v[0] + dx, v[1] + dy) for v in vertices]


def bounding_box(polygons: Sequence[Sequence[Sequence[float]]]) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) over all vertices of all polygons."""
    xs = [v[0] for poly in polygons for v in poly]
    ys = [v[1] for poly in polygons for v in poly]
    return (min(xs), min(ys), max(xs), max(ys))


def point_in_convex(point: Sequence[float], vertices: Sequence[Sequence[float]]) -> bool:
    """Strictly inside a convex polygon of either winding."""
    px, py = point[0], point[1]
    sign = 0
    n = len(vertices)
    for i in range(n):
        ax, ay = vertices[i][0], vertices[i][1]
        bx, by = vertices[(i + 1) % n][0], vertices[(i + 1) % n][1]
        cross = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
        if cross == 0:
            return False
        s = 1 if cross > 0 else -1
        if sign == 0:
            sign = s
        elif s != sign:
            return False
    return True


def _axis_offsets(dx: float, dy: float, r: float) -> tuple[Point, Point]:
    """End-cap offsets for a wall segment: perpendicular to the segment's dominant axis.

    The original game snaps the square end caps of container walls to the nearest axis, so a wall
    that leans a little still ends in a horizontal or vertical edge.
    """
    ang = math.atan2(dy, dx)
    q = math.pi / 4.0
    if -3 * q <= ang <= -q:  # going down
        return (-r, 0.0), (r, 0.0)
    if q <= ang <= 3 * q:  # going up
        return (r, 0.0), (-r, 0.0)
    if -q <= ang <= q:  # going right
        return (0.0, -r), (0.0, r)
    return (0.0, r), (0.0, -r)  # going left


def container_walls(points: Sequence[Sequence[float]], width: float) -> list[Polygon]:
    """The wall polygons of a container: each segment of the open poly-line thickened by ±width/2.

    Joints are mitred on the diagonal of the corner's bisector and the two ends get square caps
    snapped to an axis, which reproduces the original game's wall shapes for its (axis-aligned)
    cups. Every returned polygon is convex and clockwise.
    """
    r = width / 2.0
    pts = [(float(p[0]), float(p[1])) for p in points]
    (ox1, oy1), (ox2, oy2) = _axis_offsets(pts[1][0] - pts[0][0], pts[1][1] - pts[0][1], r)
    prev1 = (pts[0][0] + ox1, pts[0][1] + oy1)
    prev2 = (pts[0][0] + ox2, pts[0][1] + oy2)
    walls: list[Polygon] = []
    for i in range(1, len(pts) - 1):
        px, py = pts[i]
        am = math.atan2(pts[i - 1][1] - py, pts[i - 1][0] - px)
        ap = math.atan2(pts[i + 1][1] - py, pts[i + 1][0] - px)
        bis = ap + ((am - ap) % (2 * math.pi)) / 2.0
        sx = r if math.cos(bis) >= 0 else -r
        sy = r if math.sin(bis) >= 0 else -r
        a = (px + sx, py + sy)
        b = (px - sx, py - sy)
        walls.append(clockwise(_hull([prev1, prev2, a, b])))
        prev1, prev2 = a, b  # each wall shares its mitre edge with the next one
    (ex1, ey1), (ex2, ey2) = _axis_offsets(pts[-2][0] - pts[-1][0], pts[-2][1] - pts[-1][1], r)
    n3 = (pts[-1][0] + ex1, pts[-1][1] + ey1)
    n4 = (pts[-1][0] + ex2, pts[-1][1] + ey2)
    walls.append(clockwise(_hull([prev1, prev2, n3, n4])))
    return walls


def _hull(points: Sequence[Point]) -> Polygon:
    """Convex hull (monotone chain), counter-clockwise; used to order a wall's four corners."""
    pts = sorted(set(points))
    if len(pts) <= 2:
        return list(pts)

    def cross(o: Point, a: Point, b: Point) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: Polygon = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: Polygon = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


# --- exact separations (touching = 0), used to confirm the engine's contact queries -----------


def _projection(poly: Sequence[Sequence[float]], ax: float, ay: float) -> tuple[float, float]:
    d = [p[0] * ax + p[1] * ay for p in poly]
    return min(d), max(d)


def polygon_separation(a: Sequence[Sequence[float]], b: Sequence[Sequence[float]]) -> float:
    """Separating-axis gap of two convex polygons: > 0 apart, 0 touching, < 0 overlapping.

    A polygon may be degenerate (two points: a segment); its one normal is then tested as well.
    """
    gap = -math.inf
    for poly in (a, b):
        n = len(poly)
        for i in range(n if n > 2 else 1):
            ex = poly[(i + 1) % n][0] - poly[i][0]
            ey = poly[(i + 1) % n][1] - poly[i][1]
            length = math.hypot(ex, ey)
            if length == 0:
                continue
            ax, ay = -ey / length, ex / length
            amin, amax = _projection(a, ax, ay)
            bmin, bmax = _projection(b, ax, ay)
            gap = max(gap, bmin - amax, amin - bmax)
    return gap


def _point_segment_distance(p: Sequence[float], a: Sequence[float], b: Sequence[float]) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / length2))
    return math.hypot(p[0] - (a[0] + t * dx), p[1] - (a[1] + t * dy))


def _edges(poly: Sequence[Sequence[float]]) -> list[tuple[Sequence[float], Sequence[float]]]:
    n = len(poly)
    return [(poly[i], poly[(i + 1) % n]) for i in range(n)]


def capsule_polygon_separation(
    p1: Sequence[float], p2: Sequence[float], radius: float, poly: Sequence[Sequence[float]]
) -> float:
    """Gap between a capsule (segment p1-p2 thickened by radius; a circle when p1 == p2) and a polygon."""
    core = [p1] if (p1[0] == p2[0] and p1[1] == p2[1]) else [p1, p2]
    crosses = point_in_convex(p1, poly) if len(core) == 1 else polygon_separation(core, poly) <= 0
    if crosses:
        return -radius
    d = min(_point_segment_distance(c, a, b) for c in core for a, b in _edges(poly))
    if len(core) == 2:
        d = min(d, min(_point_segment_distance(v, p1, p2) for v in poly))
    return d - radius
