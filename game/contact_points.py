"""Contact points where the original engine put them (``WorldSettings.original_contact_points``).

chipmunk-js 6.1 and Chipmunk 7 agree on which shapes touch, along which normal and how deep, but
not on where the impulses act nor in which order the solver visits the contacts. This module
moves Chipmunk 7's contact points (and, for a pair of polygons, their order) to the original's
wherever that is possible through Chipmunk 7's contact-point API (see docs/fidelity.md).
"""

from __future__ import annotations

from typing import Any

import pymunk

from game.level import Compound, Level, Poly
from game.world import TOOL_NAME, World

try:
    from pymunk._chipmunk import ffi as _ffi
    from pymunk._chipmunk import lib as _lib
except ImportError:  # pragma: no cover - a pymunk without the cffi module
    _ffi = _lib = None

Point = tuple[float, float]


def _original_vertex_order(level: Level, world: World) -> dict[Any, dict[Point, int]]:
    """Per polygon shape (Chipmunk pointer): its local vertices -> their index in the original's
    vertex order (the file's order; the original visits a polygon's vertices in that order)."""
    order: dict[Any, dict[Point, int]] = {}
    for name, shapes in world.shapes.items():
        if name == TOOL_NAME:
            polys = [list(p) for p in world.tool_polys] if world.tool_polys else []
        else:
            obj = level.objects.get(name)
            if isinstance(obj, Poly):
                polys = [list(obj.vertices)]
            elif isinstance(obj, Compound):
                polys = [list(p) for p in obj.polys]
            else:
                continue  # balls have no vertices; container walls are built in another order
        for shape, poly in zip(shapes, polys, strict=False):
            if not isinstance(shape, pymunk.Poly):
                continue
            local = [(v.x, v.y) for v in shape.get_vertices()]
            body = shape.body
            ox, oy = (0.0, 0.0) if body is None or body is world.space.static_body else body.position
            index: dict[Point, int] = {}
            for v in local:  # match each Chipmunk vertex to the file vertex it came from
                best = min(range(len(poly)), key=lambda k: (poly[k][0] - ox - v[0]) ** 2 + (poly[k][1] - oy - v[1]) ** 2)
                index[v] = best
            order[shape._shape] = index
    return order


class OriginalContactPoints:
    """A pre-solve callback that puts a dynamic body's contact points where the original put them.

    For the same contact (same normal and depth), chipmunk-js applies the impulse of a polygon
    contact at the penetrating vertex and of a circle contact at the middle of the overlap, for
    both bodies; Chipmunk 7 applies it at a point on each body's own surface. Against a static
    shape (infinite mass, so its own lever arm is irrelevant) the difference can be removed: the
    dynamic body's point is moved to the original's and the static side's point keeps the
    depth. The friction torque then matches the original's exactly while the contact counts
    agree. Contacts the two engines count differently (chipmunk-js reports every penetrating
    vertex, Chipmunk 7 at most two points) cannot be matched and are left alone.
    A Python callback on every dynamic-static contact every step: several times slower.
    """

    def __init__(self, world: World, level: Level | None = None):
        space = world.space
        # without the level (a bare world) the original's vertex order is unknown: no reordering
        self.order = _original_vertex_order(level, world) if level is not None else {}
        self.slop = space.collision_slop
        self.static = space.static_body._body
        self.vertices: set[tuple[float, float]] = set()
        self.circles: set[Any] = set()
        self.bodies: dict[Any, pymunk.Body] = {}
        for s in space.shapes:
            if s.sensor:
                continue
            if s.body is space.static_body and isinstance(s, pymunk.Poly):
                self.vertices.update((v.x, v.y) for v in s.get_vertices())  # static: local = world
            elif isinstance(s, pymunk.Circle) and s.body is not space.static_body:
                self.circles.add(s._shape)
            if s.body is not space.static_body and s.body is not None:
                self.bodies[s._shape] = s.body
        self._ba, self._bb = _ffi.new("cpBody *[1]"), _ffi.new("cpBody *[1]")
        self._sa, self._sb = _ffi.new("cpShape *[1]"), _ffi.new("cpShape *[1]")

    def __call__(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        if not arb.process_collision:
            return
        h = arb._arbiter
        _lib.cpArbiterGetBodies(h, self._ba, self._bb)
        a_static = self._ba[0] == self.static
        if a_static == (self._bb[0] == self.static):
            self._dynamic_pair(h)
            return
        _lib.cpArbiterGetShapes(h, self._sa, self._sb)
        dynamic = self._sb[0] if a_static else self._sa[0]
        cps = _lib.cpArbiterGetContactPointSet(h)
        nx, ny = cps.normal.x, cps.normal.y
        changed = False
        for i in range(cps.count):
            pt = cps.points[i]
            d = pt.distance
            if dynamic in self.circles:  # the middle of the overlap, for both bodies
                mx, my = (pt.pointA.x + pt.pointB.x) * 0.5, (pt.pointA.y + pt.pointB.y) * 0.5
                pt.pointA = (mx - nx * d * 0.5, my - ny * d * 0.5)
                pt.pointB = (mx + nx * d * 0.5, my + ny * d * 0.5)
                changed = True
                continue
            sp = pt.pointA if a_static else pt.pointB
            key = (sp.x, sp.y)
            if key in self.vertices:  # a static vertex inside the body: the impulse acts there
                if a_static:
                    pt.pointB = key
                    pt.pointA = (key[0] - nx * d, key[1] - ny * d)
                else:
                    pt.pointA = key
                    pt.pointB = (key[0] + nx * d, key[1] + ny * d)
                changed = True
        if cps.count == 2 and self._reorder(cps, a_static, dynamic):
            changed = True
        if changed:
            _lib.cpArbiterSetContactPointSet(h, _ffi.addressof(cps))

    def _reorder(self, cps: Any, a_static: bool, dynamic: Any) -> bool:
        """Put a polygon pair's two contacts in the order the original's solver visits them.

        The original lists the vertices of its first shape that lie inside the second, in that
        shape's vertex order, then the second's inside the first. Its first shape is the
        dynamic one when the body moved this step (its index entry was refreshed) and the
        static one when it did not. Swapping is consistent from step to step, so the cached
        impulses stay with their points."""
        static = self._sa[0] if a_static else self._sb[0]
        s_order, d_order = self.order.get(static), self.order.get(dynamic)
        if s_order is None or d_order is None:
            return False
        body = self.bodies.get(dynamic)
        if body is None:
            return False
        moved = body.velocity != (0, 0) or body.angular_velocity != 0
        keys = []
        for i in range(2):
            pt = cps.points[i]
            sp = pt.pointA if a_static else pt.pointB
            if (sp.x, sp.y) in s_order:
                rank = 1 if moved else 0
                keys.append((rank, s_order[(sp.x, sp.y)]))
                continue
            dp = pt.pointB if a_static else pt.pointA
            k = self._dynamic_index(body, d_order, dp.x, dp.y)
            if k is None:
                return False
            keys.append((0 if moved else 1, k))
        if keys[0] <= keys[1]:
            return False
        p0, p1 = cps.points[0], cps.points[1]
        a0, b0 = (p0.pointA.x, p0.pointA.y), (p0.pointB.x, p0.pointB.y)
        p0.pointA, p0.pointB = (p1.pointA.x, p1.pointA.y), (p1.pointB.x, p1.pointB.y)
        p1.pointA, p1.pointB = a0, b0
        return True

    @staticmethod
    def _dynamic_index(body: pymunk.Body, order: dict[Point, int], x: float, y: float) -> int | None:
        c, s = body.rotation_vector
        px, py = body.position
        for (lx, ly), k in order.items():
            if abs(c * lx - s * ly + px - x) < 1e-9 and abs(s * lx + c * ly + py - y) < 1e-9:
                return k
        return None

    def _dynamic_pair(self, h: Any) -> None:
        """A ball against another dynamic body: the original acts at the middle of the overlap on
        both. Both points can be put there only while the depth is within the collision slop,
        where neither engine corrects the overlap (no bias), so the depth is then not needed."""
        _lib.cpArbiterGetShapes(h, self._sa, self._sb)
        if self._sa[0] not in self.circles and self._sb[0] not in self.circles:
            return
        cps = _lib.cpArbiterGetContactPointSet(h)
        changed = False
        for i in range(cps.count):
            pt = cps.points[i]
            if pt.distance + self.slop > 0:
                mid = ((pt.pointA.x + pt.pointB.x) * 0.5, (pt.pointA.y + pt.pointB.y) * 0.5)
                pt.pointA = mid
                pt.pointB = mid
                changed = True
        if changed:
            _lib.cpArbiterSetContactPointSet(h, _ffi.addressof(cps))
