"""Placement legality, as in the original game: an illegal placement is a status with a reason.

A placement is legal when the click lies strictly inside the world and no polygon of the tool
overlaps or touches anything in the initial scene: solid objects, walls, goal regions, container
interiors and forbidden regions alike.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import pymunk

from game.geometry import capsule_polygon_separation, polygon_separation
from game.level import Level
from game.settings import DEFAULT
from game.world import World, build_world, tool_polygons

_CACHE: OrderedDict[str, World] = OrderedDict()
_CACHE_SIZE = 64


@dataclass(frozen=True)
class Legality:
    legal: bool
    reason: str | None = None
    hits: tuple[str, ...] = ()


def _scene(level: Level) -> World:
    """The level's initial scene for shape queries, built once per level version."""
    key = level.content_hash
    world = _CACHE.get(key)
    if world is None:
        world = build_world(level, DEFAULT)
        _CACHE[key] = world
        if len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(key)
    return world


# Chipmunk's GJK occasionally reports a contact for shapes that are clearly apart when an edge of
# one lies exactly on the line of an edge of the other (seen at round click coordinates, e.g. 17
# units apart). Every reported hit is therefore confirmed by an exact separating-axis test, with
# touching (a gap of 0, up to rounding) still counting as a hit.
_TOUCH_TOLERANCE = 1e-9


def _really_touches(shape: pymunk.Shape, poly: list[tuple[float, float]]) -> bool:
    body = shape.body
    if body is None:
        return True
    if isinstance(shape, pymunk.Poly):
        verts = [tuple(body.local_to_world(v)) for v in shape.get_vertices()]
        return polygon_separation(verts, poly) <= _TOUCH_TOLERANCE
    if isinstance(shape, pymunk.Circle):
        c = tuple(body.local_to_world(shape.offset))
        return capsule_polygon_separation(c, c, shape.radius, poly) <= _TOUCH_TOLERANCE
    if isinstance(shape, pymunk.Segment):
        a, b = tuple(body.local_to_world(shape.a)), tuple(body.local_to_world(shape.b))
        return capsule_polygon_separation(a, b, shape.radius, poly) <= _TOUCH_TOLERANCE
    return True


def polygon_hits(level: Level, poly: list[tuple[float, float]], *, solid_only: bool = False) -> list[str]:
    """The objects (and, unless ``solid_only``, the goal and forbidden regions) that the convex
    polygon ``poly`` (world coordinates) would overlap or touch in the level's initial scene."""
    world = _scene(level)
    probe = pymunk.Poly(pymunk.Body(body_type=pymunk.Body.STATIC), poly)
    probe.sensor = True
    probe.cache_bb()
    hits: list[str] = []
    for info in world.space.shape_query(probe):
        if solid_only and info.shape.sensor:
            continue
        name = world.owner.get(info.shape)
        if name is not None and name not in hits and _really_touches(info.shape, poly):
            hits.append(name)
    return hits


def check_placement(level: Level, tool: str, x: float, y: float) -> Legality:
    """Whether ``tool`` may be placed with its origin at (x, y); never raises for bad input."""
    if not isinstance(tool, str) or tool not in level.tools:
        return Legality(False, f"unknown tool {tool!r}; this level's tools are {', '.join(level.tools)}")
    try:
        fx, fy = float(x), float(y)
    except (TypeError, ValueError, OverflowError):
        return Legality(False, "the position must be two finite numbers")
    if not (math.isfinite(fx) and math.isfinite(fy)):
        return Legality(False, "the position must be finite numbers")
    w, h = level.world.width, level.world.height
    if not (0 < fx < w and 0 < fy < h):
        return Legality(False, f"the click ({fx:g}, {fy:g}) is outside the world (0..{w:g}, 0..{h:g})")
    hits: list[str] = []
    for poly in tool_polygons(level, tool, fx, fy):
        hits += [name for name in polygon_hits(level, poly) if name not in hits]
    if hits:
        return Legality(False, f"the tool would overlap or touch {', '.join(hits)}", tuple(hits))
    return Legality(True)
