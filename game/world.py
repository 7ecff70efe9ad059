"""Build a pymunk space from a level: bodies in file order, the tool last.

Geometry follows the original game: dynamic bodies sit at their area centroid (a container at the
centroid of its points polygon), static objects are attached to the space's static body,
materials combine by product (Chipmunk's rule), goals, container interiors and forbidden regions
are sensors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pymunk
from pymunk._chipmunk import ffi as _ffi  # direct Chipmunk calls: pymunk's Python properties cost
from pymunk._chipmunk import lib as _cp  # several microseconds each

from game import geometry
from game.level import Ball, Compound, Container, Goal, Level, Poly, Segment
from game.settings import WorldSettings

# Collision types, as in the original game.
SOLID = 100
SENSOR = 101
PLACED = 102
BLOCKED = 103

TOOL_NAME = "PLACED"
TOOL_DENSITY = 1.0



def body_pose(body: pymunk.Body) -> tuple[float, float, float]:
    """(x, y, angle) of a body, read cheaply (same values as body.position and body.angle)."""
    h = body._body
    v = _cp.cpBodyGetPosition(h)
    return (v.x, v.y, _cp.cpBodyGetAngle(h))


def point_distance(shape: pymunk.Shape, x: float, y: float) -> float:
    """Signed distance from (x, y) to ``shape`` (negative inside), as Shape.point_query gives it."""
    return float(_cp.cpShapePointQuery(shape._shape, (x, y), _ffi.NULL))


@dataclass
class World:
    """A built space and the names of what is in it."""

    space: pymunk.Space
    bodies: dict[str, pymunk.Body] = field(default_factory=dict)
    shapes: dict[str, list[pymunk.Shape]] = field(default_factory=dict)
    owner: dict[pymunk.Shape, str] = field(default_factory=dict)
    regions: dict[str, pymunk.Shape] = field(default_factory=dict)
    dynamic: list[str] = field(default_factory=list)
    # every shape in the order it entered the space (owner name, shape); the original engine's
    # spatial index depends on this order (see game.late_contacts)
    inserted: list[tuple[str, pymunk.Shape]] = field(default_factory=list)
    tool_polys: list[list[tuple[float, float]]] = field(default_factory=list)  # placed, world coordinates
    # where each dynamic body was built (its angle is 0 there); position noise moves bodies later, but their
    # shapes' local vertices stay those of this pose (game.original_contacts.shapes matches vertices here)
    start_positions: dict[str, tuple[float, float]] = field(default_factory=dict)

    def add(self, name: str, body: pymunk.Body | None, shapes: list[pymunk.Shape]) -> None:
        if body is not None:
            self.space.add(body, *shapes)
            self.bodies[name] = body
            self.dynamic.append(name)
            p = body.position
            self.start_positions[name] = (p.x, p.y)
        else:
            self.space.add(*shapes)
        self.shapes[name] = shapes
        for s in shapes:
            self.owner[s] = name
            self.inserted.append((name, s))

    def position(self, name: str) -> tuple[float, float]:
        body = self.bodies.get(name)
        if body is None:
            return _static_centre(self.shapes[name])
        p = body.position
        return (p.x, p.y)


def _static_centre(shapes: list[pymunk.Shape]) -> tuple[float, float]:
    bb = shapes[0].bb
    for s in shapes[1:]:
        bb = bb.merge(s.bb)
    return ((bb.left + bb.right) / 2.0, (bb.bottom + bb.top) / 2.0)


def new_space(level: Level, settings: WorldSettings, gravity_factor: float = 1.0) -> pymunk.Space:
    space = pymunk.Space()
    g = level.world.gravity if settings.gravity is None else settings.gravity
    space.gravity = (0.0, -g * gravity_factor)
    space.iterations = settings.iterations
    space.collision_slop = settings.collision_slop
    space.collision_bias = settings.collision_bias
    space.collision_persistence = settings.collision_persistence
    space.sleep_time_threshold = settings.sleep_time_threshold
    return space


def _material(shape: pymunk.Shape, friction: float, elasticity: float, ctype: int) -> pymunk.Shape:
    h = shape._shape  # the setters pymunk's properties call, without their Python overhead
    _cp.cpShapeSetFriction(h, friction)
    _cp.cpShapeSetElasticity(h, elasticity)
    _cp.cpShapeSetCollisionType(h, ctype)
    return shape


def build_world(
    level: Level,
    settings: WorldSettings,
    gravity_factor: float = 1.0,
    tool: tuple[str, float, float] | None = None,
) -> World:
    """The level's initial scene; with ``tool=(name, x, y)`` the placed tool too.

    Insertion order is the original's: the level's objects in file order, then the tool, then the
    forbidden regions (the original added the tool to the object list before building the world).
    """
    world = World(space=new_space(level, settings, gravity_factor))
    d = level.defaults
    static = world.space.static_body
    for name, obj in level.objects.items():
        if isinstance(obj, Goal):
            shape = pymunk.Poly(static, obj.vertices)
            shape.sensor = True
            shape.collision_type = SENSOR
            world.add(name, None, [shape])
            world.regions[name] = shape
            continue
        rho = level.density_of(obj)
        mu = d.friction if obj.friction is None else obj.friction
        e = d.elasticity if obj.elasticity is None else obj.elasticity
        body, shapes, sensor = _make_object(obj, rho, static)
        for s in shapes:
            _material(s, mu, e, SOLID)
        if sensor is not None:
            sensor.sensor = True
            sensor.collision_type = SENSOR
            shapes.append(sensor)
            world.regions[name] = sensor
        if body is not None:
            body.velocity = obj.velocity
        world.add(name, body, shapes)
    if tool is not None:
        add_tool(world, level, *tool)
    for name, region in level.forbidden.items():
        shape = pymunk.Poly(static, region.vertices)
        shape.sensor = True
        shape.collision_type = BLOCKED
        world.add(name, None, [shape])
    return world


def _make_object(
    obj: Ball | Poly | Compound | Segment | Container, rho: float, static: pymunk.Body
) -> tuple[pymunk.Body | None, list[pymunk.Shape], pymunk.Shape | None]:
    """Body (None when static), solid shapes and, for a container, its inner sensor."""
    dynamic = rho > 0
    if isinstance(obj, Ball):
        r = obj.radius
        if not dynamic:
            return None, [pymunk.Circle(static, r, obj.position)], None
        m = rho * math.pi * r * r
        body = pymunk.Body(m, pymunk.moment_for_circle(m, 0, r))
        body.position = obj.position
        return body, [pymunk.Circle(body, r)], None
    if isinstance(obj, Poly):
        return (*_compound([obj.vertices], rho, static), None)
    if isinstance(obj, Compound):
        return (*_compound(obj.polys, rho, static), None)
    if isinstance(obj, Segment):
        r = obj.width / 2.0
        if not dynamic:
            return None, [pymunk.Segment(static, obj.p1, obj.p2, r)], None
        (x1, y1), (x2, y2) = obj.p1, obj.p2
        c = ((x1 + x2) / 2.0, (y1 + y2) / 2.0)
        a = (x1 - c[0], y1 - c[1])
        b = (x2 - c[0], y2 - c[1])
        m = rho * r * (math.pi * r + 2.0 * math.dist(obj.p1, obj.p2))
        # the original evaluates Chipmunk 6's thin-segment moment on the absolute end points
        # (before re-centring), so its moment is too large; reproduced as it was
        body = pymunk.Body(m, pymunk.moment_for_segment(m, obj.p1, obj.p2, 0.0))
        body.position = c
        return body, [pymunk.Segment(body, a, b, r)], None
    return _container(obj, rho, static)


def _compound(
    polys: list[list[tuple[float, float]]], rho: float, static: pymunk.Body
) -> tuple[pymunk.Body | None, list[pymunk.Shape]]:
    if rho <= 0:
        return None, [pymunk.Poly(static, p) for p in polys]
    areas = [geometry.area(p) for p in polys]
    cents = [geometry.centroid(p) for p in polys]
    total = sum(areas)
    cx = sum(a * c[0] for a, c in zip(areas, cents, strict=True)) / total
    cy = sum(a * c[1] for a, c in zip(areas, cents, strict=True)) / total
    local = [geometry.translate(p, -cx, -cy) for p in polys]
    moment = sum(pymunk.moment_for_poly(rho * a, p) for a, p in zip(areas, local, strict=True))
    body = pymunk.Body(rho * total, moment)
    body.position = (cx, cy)
    return body, [pymunk.Poly(body, p) for p in local]


def _container(
    obj: Container, rho: float, static: pymunk.Body
) -> tuple[pymunk.Body | None, list[pymunk.Shape], pymunk.Shape]:
    walls = geometry.container_walls(obj.points, obj.width)
    if rho <= 0:
        return None, [pymunk.Poly(static, w) for w in walls], pymunk.Poly(static, obj.points)
    r = obj.width / 2.0
    cx, cy = geometry.centroid(obj.points)
    pts = [(p[0] - cx, p[1] - cy) for p in obj.points]
    seg_lengths = [math.dist(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]
    mass = rho * (math.pi * r * r + sum(2.0 * r * ln for ln in seg_lengths))
    # The original sums Chipmunk 6's moment of a thin segment (no radius term) about the body
    # origin; Chipmunk 7's moment_for_segment adds the radius, so pass 0 to match.
    moment = sum(
        pymunk.moment_for_segment(rho * 2.0 * r * ln, pts[i], pts[i + 1], 0.0)
        for i, ln in enumerate(seg_lengths)
    )
    body = pymunk.Body(mass, moment)
    body.position = (cx, cy)
    shapes: list[pymunk.Shape] = [pymunk.Poly(body, geometry.translate(w, -cx, -cy)) for w in walls]
    return body, shapes, pymunk.Poly(body, pts)


def tool_polygons(level: Level, tool: str, x: float, y: float) -> list[list[tuple[float, float]]]:
    """The tool's polygons in world coordinates for a click at (x, y)."""
    return [geometry.translate(p, x, y) for p in level.tools[tool]]


def add_tool(world: World, level: Level, tool: str, x: float, y: float) -> None:
    """Add the placed tool last, as a dynamic compound of density 1 at rest."""
    world.tool_polys = tool_polygons(level, tool, x, y)
    body, shapes = _compound(world.tool_polys, TOOL_DENSITY, world.space.static_body)
    assert body is not None
    d = level.defaults
    for s in shapes:
        _material(s, d.friction, d.elasticity, PLACED)
    world.add(TOOL_NAME, body, shapes)
