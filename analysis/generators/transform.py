"""Geometric edits of a level's JSON form: move, scale and mirror objects, tools and regions.

Templates build new levels by editing ``level.model_dump(mode="json")`` with these functions and
validating the result with ``game.level.parse_level``. Every function works on any object type of
the level format (Ball, Poly, Compound, Segment, Container, Goal) and on forbidden regions, so a
template needs no knowledge of how the base level's author built a particular object.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

Obj = dict[str, Any]
PointMap = Callable[[float, float], tuple[float, float]]


def _map_points(points: Iterable[Any], f: PointMap) -> list[list[float]]:
    return [list(f(float(p[0]), float(p[1]))) for p in points]


def map_object(obj: Obj, f: PointMap, length_scale: float = 1.0) -> None:
    """Apply the point map ``f`` to every coordinate of ``obj`` in place.

    ``length_scale`` rescales the object's scalar lengths (a ball's radius, a segment's or a
    container's wall width); polygons are mapped vertex by vertex, so they stay convex under the
    affine maps used here (translations, axis scalings, mirrors). Mirrors flip the winding; the
    level parser re-winds polygons clockwise.
    """
    kind = obj.get("type")
    if kind == "Ball":
        obj["position"] = list(f(*map(float, obj["position"])))
        obj["radius"] = float(obj["radius"]) * length_scale
    elif kind in ("Poly", "Goal") or "vertices" in obj:
        obj["vertices"] = _map_points(obj["vertices"], f)
    elif kind == "Compound":
        obj["polys"] = [_map_points(p, f) for p in obj["polys"]]
    elif kind == "Segment":
        obj["p1"] = list(f(*map(float, obj["p1"])))
        obj["p2"] = list(f(*map(float, obj["p2"])))
        obj["width"] = float(obj["width"]) * length_scale
    elif kind == "Container":
        obj["points"] = _map_points(obj["points"], f)
        obj["width"] = float(obj["width"]) * length_scale
    else:
        raise ValueError(f"cannot transform an object of type {kind!r}")


def translate(obj: Obj, dx: float, dy: float) -> None:
    """Move ``obj`` by (dx, dy)."""
    map_object(obj, lambda x, y: (x + dx, y + dy))


def scale_about(obj: Obj, cx: float, cy: float, sx: float, sy: float) -> None:
    """Scale ``obj`` by (sx, sy) about the point (cx, cy); a ball's radius scales by sx."""
    map_object(obj, lambda x, y: (cx + (x - cx) * sx, cy + (y - cy) * sy), length_scale=1.0)
    if obj.get("type") == "Ball":
        obj["radius"] = float(obj["radius"]) * sx


def mirror_x(obj: Obj, width: float) -> None:
    """Mirror ``obj`` left-right in a world of the given width (x -> width - x)."""
    map_object(obj, lambda x, y: (width - x, y))
    # a velocity is a direction, not a point: it mirrors about zero
    if "velocity" in obj:
        vx, vy = obj["velocity"]
        obj["velocity"] = [-float(vx), float(vy)]


def mirror_level(data: dict[str, Any]) -> None:
    """Mirror a whole level left-right: objects, forbidden regions, tools and solutions."""
    width = float(data.get("world", {}).get("width", 600.0))
    for obj in data["objects"].values():
        mirror_x(obj, width)
    for region in data.get("forbidden", {}).values():
        region["vertices"] = _map_points(region["vertices"], lambda x, y: (width - x, y))
    for name, polys in data["tools"].items():
        data["tools"][name] = [_map_points(p, lambda x, y: (-x, y)) for p in polys]
    for sol in data.get("solutions", []):
        sol["x"] = width - float(sol["x"])


def transform_tool(polys: list[Any], sx: float, sy: float, mirror: bool) -> list[list[list[float]]]:
    """A tool resized by (sx, sy) about its click point and optionally mirrored left-right."""
    m = -1.0 if mirror else 1.0
    return [_map_points(p, lambda x, y: (m * sx * x, sy * y)) for p in polys]


def object_points(obj: Obj) -> list[tuple[float, float]]:
    """Every outline point of ``obj`` (for bounding boxes); a ball gives its four extreme points."""
    kind = obj.get("type")
    if kind == "Ball":
        (x, y), r = obj["position"], float(obj["radius"])
        return [(x - r, y - r), (x + r, y + r)]
    if kind == "Compound":
        return [(float(p[0]), float(p[1])) for poly in obj["polys"] for p in poly]
    if kind == "Segment":
        r = float(obj["width"]) / 2.0
        (x1, y1), (x2, y2) = obj["p1"], obj["p2"]
        return [(min(x1, x2) - r, min(y1, y2) - r), (max(x1, x2) + r, max(y1, y2) + r)]
    if kind == "Container":
        r = float(obj["width"]) / 2.0
        pts = obj["points"]
        xs = [float(p[0]) for p in pts]
        ys = [float(p[1]) for p in pts]
        return [(min(xs) - r, min(ys) - r), (max(xs) + r, max(ys) + r)]
    return [(float(p[0]), float(p[1])) for p in obj["vertices"]]


def bbox(obj: Obj) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) of ``obj``."""
    pts = object_points(obj)
    xs = [p[0] for p in pts]
    ys = [p[1] for p in pts]
    return (min(xs), min(ys), max(xs), max(ys))
