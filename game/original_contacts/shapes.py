"""Each shape of a built world as chipmunk-js 6.1 sees it: its creation order, vertex order and first box.

The original numbers every shape it creates from 0 (its hash id, which also seeds the contact
hashes), keeps polygon vertices clockwise in the file's order (container walls in the order its
loader builds their corners) and indexes some shapes at the origin before their body is placed.
``shape_specs`` describes exactly that; ``add_shapes`` gives it to a run's compiled engine, the level's
own shapes parsed once per level.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import pymunk
from pymunk._chipmunk import ffi

from game import geometry
from game.level import Ball, Compound, Container, Level, Poly
from game.original_contacts import _native
from game.world import TOOL_NAME, World

CIRCLE, SEGMENT, POLY = 0, 1, 2
Vec = tuple[float, float]
# (kind, hash id, body address or None, shape address, sensor, radius, centre, a, b, normal, vertices, planes)
Spec = tuple[int, int, int | None, int, bool, float, Vec, Vec, Vec, Vec, list[Vec], list[tuple[float, float, float]]]


def _address(cdata: Any) -> int:
    return int(ffi.cast("uintptr_t", cdata))


def _original_polygons(level: Level | None, world: World, name: str) -> list[list[Vec]] | None:
    """The world-coordinate polygons of an object in the original's vertex order, or None."""
    if name == TOOL_NAME:
        return [list(p) for p in world.tool_polys] if world.tool_polys else None
    if level is None:
        return None
    obj = level.objects.get(name)
    if isinstance(obj, Poly):
        return [list(obj.vertices)]
    if isinstance(obj, Compound):
        return [list(p) for p in obj.polys]
    if isinstance(obj, Container):
        return original_wall_order(obj.points, obj.width / 2.0)
    return None


def _cap(dx: float, dy: float, x: float, y: float, r: float) -> tuple[Vec, Vec]:
    ang = math.atan2(dy, dx)
    q = math.pi / 4
    if -3 * q <= ang <= -q:
        return (x - r, y), (x + r, y)
    if q <= ang <= 3 * q:
        return (x + r, y), (x - r, y)
    if -q <= ang <= q:
        return (x, y - r), (x, y + r)
    return (x, y + r), (x, y - r)


def original_wall_order(points: list[tuple[float, float]], r: float) -> list[list[Vec]]:
    """A container's wall polygons with their corners in the order the original game builds them
    (the same corners as game.geometry.container_walls; the order decides contact order)."""
    pts = [(float(x), float(y)) for x, y in points]
    prev1, prev2 = _cap(pts[1][0] - pts[0][0], pts[1][1] - pts[0][1], pts[0][0], pts[0][1], r)
    walls = []
    for i in range(1, len(pts) - 1):
        px, py = pts[i]
        am = math.atan2(pts[i - 1][1] - py, pts[i - 1][0] - px)
        ap = math.atan2(pts[i + 1][1] - py, pts[i + 1][0] - px)
        an = math.fmod(ap + math.fmod(am - ap, 2 * math.pi) / 2, 2 * math.pi)  # JavaScript's %
        if an < 0:
            an += 2 * math.pi
        dx = r if math.cos(an) >= 0 else -r
        dy = r if math.sin(an) >= 0 else -r
        n3, n4 = (px + dx, py + dy), (px - dx, py - dy)
        if (n3[0] - prev2[0]) * (n4[1] - prev2[1]) - (n3[1] - prev2[1]) * (n4[0] - prev2[0]) > 0:
            n3, n4 = n4, n3
        walls.append([prev1, prev2, n3, n4])
        prev1, prev2 = n4, n3
    n3, n4 = _cap(pts[-2][0] - pts[-1][0], pts[-2][1] - pts[-1][1], pts[-1][0], pts[-1][1], r)
    walls.append([prev1, prev2, n3, n4])
    return walls


def _ordered_local(shape: pymunk.Poly, world_poly: list[Vec] | None, origin: Vec) -> list[Vec]:
    """The shape's local vertices (Chipmunk 7 keeps them counter-clockwise from its own start) put
    in the original's clockwise order, matched through the world-coordinate polygon.

    origin: where build_world put the shape's body ((0, 0) for a static shape), the pose at which
    ``world_poly`` is the shape: matched at a body moved by position noise, a vertex could be nearest to
    two of the polygon's corners and be taken twice."""
    local = [(v.x, v.y) for v in shape.get_vertices()]
    ox, oy = origin
    if world_poly is None or len(world_poly) != len(local):
        return local[::-1]
    out = []
    for wx, wy in world_poly:  # the nearest local vertex, the first of equals (min with a key, unrolled: a tool's
        best = local[0]        # polygons are matched in every run)
        best_d = (best[0] + ox - wx) ** 2 + (best[1] + oy - wy) ** 2
        for v in local:
            d = (v[0] + ox - wx) ** 2 + (v[1] + oy - wy) ** 2
            if d < best_d:
                best, best_d = v, d
        out.append(best)
    return out


def clockwise_polygon(verts: list[Vec]) -> tuple[list[Vec], list[tuple[float, float, float]]]:
    """Vertices clockwise (y up), as chipmunk-js 6 requires, and its planes, which point outwards."""
    if geometry.signed_area(verts) > 0:
        verts = verts[::-1]
    planes = []
    for i, (ax, ay) in enumerate(verts):
        bx, by = verts[(i + 1) % len(verts)]
        px, py = -(by - ay), bx - ax  # vperp
        inv = 1 / math.sqrt(px * px + py * py)
        nx, ny = px * inv, py * inv
        planes.append((nx, ny, nx * ax + ny * ay))
    return list(verts), planes


def segment_normal(a: Vec, b: Vec) -> Vec:
    dx, dy = b[0] - a[0], b[1] - a[1]
    inv = 1 / math.sqrt(dx * dx + dy * dy)
    return (-(dy * inv), dx * inv)  # vperp(vnormalize(b - a))


# (level content hash, object, shape index) -> (body's built position, vertices, planes) of the last run built;
# a level's objects come out of build_world the same every run (only the tool differs; position noise moves
# bodies later, which changes neither their local vertices nor their order)
_POLYGONS: dict[tuple[str, str, int], tuple[Vec, list[Vec], list[tuple[float, float, float]]]] = {}
_MAX_POLYGONS = 20_000


def _polygon(level: Level | None, name: str, index: int, shape: pymunk.Poly, world_poly: list[Vec] | None,
             at: Vec) -> tuple[list[Vec], list[tuple[float, float, float]]]:
    """The original's clockwise vertices and planes of a polygon shape (its body built at ``at``), from a
    cache for the level's objects."""
    key = None if level is None or name == TOOL_NAME else (level.content_hash, name, index)
    if key is not None:
        hit = _POLYGONS.get(key)
        if hit is not None and hit[0] == at:
            return hit[1], hit[2]
    verts, planes = clockwise_polygon(_ordered_local(shape, world_poly, at))
    if key is not None:
        if len(_POLYGONS) >= _MAX_POLYGONS:
            _POLYGONS.clear()
        _POLYGONS[key] = (at, verts, planes)
    return verts, planes


def _specs_of(level: Level | None, world: World, name: str, shapes: list[pymunk.Shape],
              hashid: int) -> list[tuple[Spec, bool]]:
    """(spec, positioned) of one object's shapes, numbered from ``hashid``."""
    out: list[tuple[Spec, bool]] = []
    static = world.space.static_body
    zero = (0.0, 0.0)
    polys = _original_polygons(level, world, name)
    positioned_object = isinstance(level.objects.get(name) if level else None, (Ball, Poly))
    poly_index = 0
    for index, s in enumerate(shapes):
        body = None if s.body is None or s.body is static else s.body
        body_address = None if body is None else _address(body._body)
        spec: Spec
        if isinstance(s, pymunk.Circle):
            spec = (CIRCLE, hashid, body_address, _address(s._shape), s.sensor, s.radius,
                    (s.offset.x, s.offset.y), zero, zero, zero, [], [])
        elif isinstance(s, pymunk.Segment):
            a, b = (s.a.x, s.a.y), (s.b.x, s.b.y)
            spec = (SEGMENT, hashid, body_address, _address(s._shape), s.sensor, s.radius,
                    zero, a, b, segment_normal(a, b), [], [])
        elif isinstance(s, pymunk.Poly):
            wp = None
            if not s.sensor:
                wp = polys[poly_index] if polys is not None and poly_index < len(polys) else None
                poly_index += 1
            at = zero if body is None else world.start_positions[name]  # a static shape's are world coordinates
            verts, planes = _polygon(level, name, index, s, wp, at)
            spec = (POLY, hashid, body_address, _address(s._shape), s.sensor, 0.0, zero, zero, zero, zero,
                    verts, planes)
        else:  # pragma: no cover - build_world makes only these three
            raise TypeError(f"{name}: unsupported shape {type(s).__name__}")
        out.append((spec, body is None or positioned_object))
        hashid += 1  # chipmunk-js numbers every shape it creates from 0 (sensors too)
    return out


def shape_specs(level: Level | None, world: World) -> list[tuple[Spec, bool]]:
    """(spec, positioned) per shape (sensors too) in the original's creation order, which is its hash id.

    positioned: the original indexed it at its body's pose (a ball or polygon, or a static shape);
    otherwise at the origin, as the original adds the shapes of a compound, container, segment or the
    tool before it positions their body (see game.late_contacts); the first step re-indexes them."""
    out: list[tuple[Spec, bool]] = []
    for name, shapes in world.shapes.items():
        out += _specs_of(level, world, name, shapes, len(out))
    return out


@dataclass(frozen=True)
class _LevelShapes:
    """A level's own shapes (all but the tool's) parsed once for the compiled engine."""

    poses: tuple[Vec, ...]  # where build_world put the level's dynamic bodies, at which they were matched
    objects: _native.Shapes  # the level's objects' shapes (hash ids from 0)
    forbidden: _native.Shapes  # the forbidden regions' (hash ids from 0; a run's tool comes before them)


# level content hash -> its shapes; a level's objects come out of build_world the same every run
_LEVEL_SHAPES: dict[str, _LevelShapes] = {}
_MAX_LEVELS = 2_000


def _addresses(world: World, names: Iterable[str]) -> list[int]:
    """[body address or 0 (static), shape address, ...] of these objects' shapes, in order."""
    static = world.space.static_body
    out: list[int] = []
    for name in names:
        for s in world.shapes[name]:
            body = s.body
            out.append(0 if body is None or body is static else _address(body._body))
            out.append(_address(s._shape))
    return out


def _level_poses(level: Level, world: World) -> tuple[Vec, ...]:
    return tuple(world.start_positions[name] for name in level.objects if name in world.start_positions)


def _level_shapes(level: Level, world: World, poses: tuple[Vec, ...]) -> _LevelShapes:
    objects: list[tuple[Spec, bool]] = []
    for name in level.objects:
        objects += _specs_of(level, world, name, world.shapes[name], len(objects))
    forbidden: list[tuple[Spec, bool]] = []
    for name in level.forbidden:
        forbidden += _specs_of(level, world, name, world.shapes[name], len(forbidden))
    return _LevelShapes(poses, _native.Shapes(objects), _native.Shapes(forbidden))


def add_shapes(engine: _native.Engine, level: Level | None, world: World) -> None:
    """Give ``engine`` every shape of ``world`` as ``shape_specs`` describes it, in the same order.

    The level's own shapes are the same in every run of the level (only their addresses differ), so they
    are parsed once per level and copied; the tool's are made afresh. They hold local vertices only (each
    polygon's in the order matched where build_world put its body), so a run whose bodies position noise
    has moved (translated, never rotated: game.noise.perturb_positions) uses the same copy."""
    if level is None:
        for spec, positioned in shape_specs(level, world):
            engine.add(spec, positioned)
        return
    poses = _level_poses(level, world)
    cached = _LEVEL_SHAPES.get(level.content_hash)
    if cached is None or cached.poses != poses:
        cached = _level_shapes(level, world, poses)
        if len(_LEVEL_SHAPES) >= _MAX_LEVELS:
            _LEVEL_SHAPES.clear()
        _LEVEL_SHAPES[level.content_hash] = cached
    engine.add_shapes(cached.objects, _addresses(world, level.objects), 0)
    first = len(cached.objects)
    tool = world.shapes.get(TOOL_NAME)
    if tool is not None:
        for spec, positioned in _specs_of(level, world, TOOL_NAME, tool, first):
            engine.add(spec, positioned)
        first += len(tool)
    engine.add_shapes(cached.forbidden, _addresses(world, level.forbidden), first)
