"""The original engine's broad and narrow phase around Chipmunk 7's solver (``original_narrow_phase``).

chipmunk-js 6.1, the engine the human data were recorded in, and Chipmunk 7 share their solver
(sequential impulses with cached, bias and bounce terms) but not what they feed it: chipmunk-js
reports every penetrating vertex of a polygon pair (Chipmunk 7 at most two clipped points), gives
them all the pair's depth, applies each impulse at one point for both bodies, matches contacts
from step to step by its own vertex hashes, and visits the pairs in the order its bounding-box
tree reports them. This module gives Chipmunk 7's solver exactly that:

* every step, the original's tree (game.bbtree) is re-indexed over the shapes' boxes; the pairs it
  reports, in its order and with its first shape, are collided with chipmunk-js's collision
  functions (``collide``: circle-circle, circle-segment, circle-polygon, segment-polygon,
  polygon-polygon; chipmunk-js never collides two segments);
* a pre-solve callback ignores a Chipmunk 7 arbiter the original does not have this step, and
  points the others at an array of exactly the original's contacts (Chipmunk 7 keeps the count
  per arbiter), with the impulses carried over by the original's hashes, its normal and its
  first-collision state;
* Chipmunk 7 computes a contact's depth from the two lever arms, which here are the same point, so
  a zero-strength constraint's pre-solve hook, which Chipmunk runs after every arbiter's pre-step
  and before the impulses, writes the original's position bias, and permutes the arbiters' solver
  data into the original's order (its post-solve hook puts them back).

Left: the last bits (JavaScript's and C's rounding differ), which can flip one of the tree's
re-index decisions on a nearly still body late in a run; a segment-polygon pair's contacts get one
normal (Chipmunk 7 has one per arbiter). Python on every contact every step: about 33 times the
cost of ORIGINAL, so it is opt-in (``game.settings.FAITHFUL``). See docs/fidelity.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pymunk
from pymunk._chipmunk import ffi as _ffi
from pymunk._chipmunk import lib as _lib

from game import geometry
from game.bbtree import BBTree
from game.level import Ball, Compound, Container, Level, Poly
from game.world import TOOL_NAME, World

CIRCLE, SEGMENT, POLY = 0, 1, 2
_FIRST_COLLISION, _NORMAL = _lib.CP_ARBITER_STATE_FIRST_COLLISION, _lib.CP_ARBITER_STATE_NORMAL
SPATIAL_HASH_CELL, SPATIAL_HASH_CELLS = 50.0, 2000  # cell size (world units) and table size
DETECTION_MARGIN = 1e-9  # world units; only decides which pairs Chipmunk 7 hands to the callback
# (x, y, nx, ny, dist, hash): one contact as chipmunk-js makes it
Contact = tuple[float, float, float, float, float, Any]


class Geom:
    """One solid shape as chipmunk-js sees it, with its transformed data cached per step."""

    __slots__ = ("kind", "hashid", "body", "handle", "sensor", "r", "c", "a", "b", "n", "verts", "planes",
                 "stamp", "tc", "ta", "tb", "tn", "tverts", "tplanes", "bb_l", "bb_b", "bb_r", "bb_t")

    def __init__(self, kind: int, hashid: int, body: pymunk.Body | None, handle: Any, sensor: bool = False):
        self.kind = kind
        self.sensor = sensor
        self.bb_l = self.bb_b = self.bb_r = self.bb_t = 0.0
        self.hashid = hashid
        self.body = body  # None: static (chipmunk-js's static body sits at the origin, unrotated)
        self.handle = handle
        self.r = 0.0
        self.c = (0.0, 0.0)
        self.a = self.b = self.n = (0.0, 0.0)
        self.verts: list[tuple[float, float]] = []  # clockwise, in the original's order
        self.planes: list[tuple[float, float, float]] = []
        self.stamp = -1
        self.tc = self.ta = self.tb = self.tn = (0.0, 0.0)
        self.tverts: list[tuple[float, float]] = []
        self.tplanes: list[tuple[float, float, float]] = []

    def set_polygon(self, verts: list[tuple[float, float]]) -> None:
        """Vertices clockwise (y up), as chipmunk-js 6 requires; its planes point outwards."""
        if geometry.signed_area(verts) > 0:
            verts = verts[::-1]
        planes = []
        for i, (ax, ay) in enumerate(verts):
            bx, by = verts[(i + 1) % len(verts)]
            px, py = -(by - ay), bx - ax  # vperp
            inv = 1 / math.sqrt(px * px + py * py)
            nx, ny = px * inv, py * inv
            planes.append((nx, ny, nx * ax + ny * ay))
        self.verts, self.planes = list(verts), planes
        self.tverts, self.tplanes = self.verts, planes

    def update(self, stamp: int) -> None:
        """chipmunk-js's cacheData for this step's body pose (a static shape: once)."""
        if self.stamp == stamp or (self.body is None and self.stamp >= 0):
            return
        self.stamp = stamp
        if self.body is None:
            self.cache(0.0, 0.0, 0.0)
        else:
            px, py = self.body.position
            self.cache(px, py, self.body.angle)

    def cache(self, px: float, py: float, angle: float) -> None:
        """Transformed vertices, planes and bounding box for a body at (px, py), turned by angle."""
        rx, ry = math.cos(angle), math.sin(angle)
        if self.kind == POLY:
            tplanes = []
            for nx0, ny0, d0 in self.planes:
                nx = nx0 * rx - ny0 * ry
                ny = nx0 * ry + ny0 * rx
                tplanes.append((nx, ny, px * nx + py * ny + d0))
            self.tplanes = tplanes
            tv = self.tverts = [(px + x * rx - y * ry, py + x * ry + y * rx) for x, y in self.verts]
            xs = [v[0] for v in tv]
            ys = [v[1] for v in tv]
            self.bb_l, self.bb_b, self.bb_r, self.bb_t = min(xs), min(ys), max(xs), max(ys)
        elif self.kind == CIRCLE:
            cx, cy = self.c
            x, y = self.tc = (cx * rx - cy * ry + px, cx * ry + cy * rx + py)
            r = self.r
            self.bb_l, self.bb_b, self.bb_r, self.bb_t = x - r, y - r, x + r, y + r
        else:
            (ax, ay), (bx, by), (nx, ny) = self.a, self.b, self.n
            ta = self.ta = (px + (ax * rx - ay * ry), py + (ax * ry + ay * rx))
            tb = self.tb = (px + (bx * rx - by * ry), py + (bx * ry + by * rx))
            self.tn = (nx * rx - ny * ry, nx * ry + ny * rx)
            left, right = (ta[0], tb[0]) if ta[0] < tb[0] else (tb[0], ta[0])
            bottom, top = (ta[1], tb[1]) if ta[1] < tb[1] else (tb[1], ta[1])
            r = self.r
            self.bb_l, self.bb_b, self.bb_r, self.bb_t = left - r, bottom - r, right + r, top + r


# --- chipmunk-js 6.1's collision functions, on Geom data ------------------------------------

def _hash_pair(a: int, b: int) -> tuple[int, int]:
    return (a, b) if a < b else (b, a)  # chipmunk-js's order-free "a b" key


def _circle_query(p1: tuple[float, float], p2: tuple[float, float], r1: float, r2: float) -> Contact | None:
    mindist = r1 + r2
    dx, dy = p2[0] - p1[0], p2[1] - p1[1]
    distsq = dx * dx + dy * dy
    if distsq >= mindist * mindist:
        return None
    dist = math.sqrt(distsq)
    f = 0.5 + (r1 - 0.5 * mindist) / (dist if dist else math.inf)
    if dist:
        inv = 1 / dist
        nx, ny = dx * inv, dy * inv
    else:
        nx, ny = 1.0, 0.0
    return (p1[0] + dx * f, p1[1] + dy * f, nx, ny, dist - mindist, 0)


def circle2circle(a: Geom, b: Geom) -> list[Contact]:
    c = _circle_query(a.tc, b.tc, a.r, b.r)
    return [c] if c else []


def circle2segment(circ: Geom, seg: Geom) -> list[Contact]:
    (ax, ay), (bx, by) = seg.ta, seg.tb
    cx, cy = circ.tc
    dx, dy = bx - ax, by - ay
    t = (dx * (cx - ax) + dy * (cy - ay)) / (dx * dx + dy * dy)
    t = max(0.0, min(t, 1.0))
    c = _circle_query(circ.tc, (ax + dx * t, ay + dy * t), circ.r, seg.r)
    return [c] if c else []  # no end-cap tangents in the game: nothing is rejected


def _value_on_axis(poly: Geom, nx: float, ny: float, d: float) -> float:
    return min([nx * x + ny * y for x, y in poly.tverts]) - d


def _find_msa(poly: Geom, planes: list[tuple[float, float, float]]) -> tuple[int, float]:
    """Index and value of the axis of least penetration of ``poly`` into ``planes`` (-1 if apart)."""
    tv = poly.tverts
    values = [min([nx * x + ny * y for x, y in tv]) - d for nx, ny, d in planes]
    best = max(values)
    if best > 0:
        return -1, 0.0
    return values.index(best), best  # the first of equal values, as the original's strict '>'


def _contains(poly: Geom, vx: float, vy: float) -> bool:
    for nx, ny, d in poly.tplanes:
        if nx * vx + ny * vy - d > 0:
            return False
    return True


def _contains_partial(poly: Geom, vx: float, vy: float, n: tuple[float, float]) -> bool:
    for nx, ny, d in poly.tplanes:
        if nx * n[0] + ny * n[1] < 0:
            continue
        if nx * vx + ny * vy - d > 0:
            return False
    return True


def _find_verts(p1: Geom, p2: Geom, nx: float, ny: float, dist: float) -> list[Contact]:
    out: list[Contact] = []
    for k, (x, y) in enumerate(p1.tverts):
        if _contains(p2, x, y):
            out.append((x, y, nx, ny, dist, _hash_pair(p1.hashid, k)))
    for k, (x, y) in enumerate(p2.tverts):
        if _contains(p1, x, y):
            out.append((x, y, nx, ny, dist, _hash_pair(p2.hashid, k)))
    if out:
        return out
    # the degenerate overlap with no vertex inside (hashed on the flat array index 2k, as in the original)
    for k, (x, y) in enumerate(p1.tverts):
        if _contains_partial(p2, x, y, (-nx, -ny)):
            out.append((x, y, nx, ny, dist, _hash_pair(p1.hashid, 2 * k)))
    for k, (x, y) in enumerate(p2.tverts):
        if _contains_partial(p1, x, y, (nx, ny)):
            out.append((x, y, nx, ny, dist, _hash_pair(p2.hashid, 2 * k)))
    return out


def poly2poly(p1: Geom, p2: Geom) -> list[Contact]:
    mini1, min1 = _find_msa(p2, p1.tplanes)
    if mini1 < 0:
        return []
    mini2, min2 = _find_msa(p1, p2.tplanes)
    if mini2 < 0:
        return []
    if min1 > min2:
        nx, ny, _ = p1.tplanes[mini1]
        return _find_verts(p1, p2, nx, ny, min1)
    nx, ny, _ = p2.tplanes[mini2]
    return _find_verts(p1, p2, -nx, -ny, min2)


def _seg_value_on_axis(seg: Geom, nx: float, ny: float, d: float) -> float:
    a = nx * seg.ta[0] + ny * seg.ta[1] - seg.r
    b = nx * seg.tb[0] + ny * seg.tb[1] - seg.r
    return min(a, b) - d


def _points_behind_seg(out: list[Contact], seg: Geom, poly: Geom, dist: float, coef: float) -> None:
    (tnx, tny), (ax, ay), (bx, by) = seg.tn, seg.ta, seg.tb
    dta = tnx * ay - tny * ax
    dtb = tnx * by - tny * bx
    nx, ny = tnx * coef, tny * coef
    limit = (tnx * ax + tny * ay) * coef + seg.r
    for k, (vx, vy) in enumerate(poly.tverts):
        if vx * nx + vy * ny < limit:
            dt = tnx * vy - tny * vx
            if dta >= dt >= dtb:
                out.append((vx, vy, nx, ny, dist, _hash_pair(poly.hashid, 2 * k)))


def seg2poly(seg: Geom, poly: Geom) -> list[Contact]:
    planes = poly.tplanes
    tnx, tny = seg.tn
    seg_d = tnx * seg.ta[0] + tny * seg.ta[1]
    min_norm = _value_on_axis(poly, tnx, tny, seg_d) - seg.r
    min_neg = _value_on_axis(poly, -tnx, -tny, -seg_d) - seg.r
    if min_neg > 0 or min_norm > 0:
        return []
    mini = 0
    poly_min = _seg_value_on_axis(seg, *planes[0])
    if poly_min > 0:
        return []
    for i in range(len(planes)):
        dist = _seg_value_on_axis(seg, *planes[i])
        if dist > 0:
            return []
        if dist > poly_min:
            poly_min, mini = dist, i
    pnx, pny = -planes[mini][0], -planes[mini][1]
    out: list[Contact] = []
    va = (seg.ta[0] + pnx * seg.r, seg.ta[1] + pny * seg.r)
    vb = (seg.tb[0] + pnx * seg.r, seg.tb[1] + pny * seg.r)
    if _contains(poly, *va):
        out.append((va[0], va[1], pnx, pny, poly_min, _hash_pair(seg.hashid, 0)))
    if _contains(poly, *vb):
        out.append((vb[0], vb[1], pnx, pny, poly_min, _hash_pair(seg.hashid, 1)))
    if min_norm >= poly_min or min_neg >= poly_min:
        if min_norm > min_neg:
            _points_behind_seg(out, seg, poly, min_norm, 1.0)
        else:
            _points_behind_seg(out, seg, poly, min_neg, -1.0)
    if not out:  # try the end points against the polygon's closest edge's vertices
        v = poly.tverts
        pa, pb = v[mini], v[(mini + 1) % len(v)]
        for end, corner in ((seg.ta, pa), (seg.tb, pa), (seg.ta, pb), (seg.tb, pb)):
            c = _circle_query(end, corner, seg.r, 0.0)
            if c:
                return [c]
    return out


def circle2poly(circ: Geom, poly: Geom) -> list[Contact]:
    planes = poly.tplanes
    cx, cy = circ.tc
    r = circ.r
    mini = 0
    best = planes[0][0] * cx + planes[0][1] * cy - planes[0][2] - r
    for i in range(len(planes)):
        nx, ny, d = planes[i]
        dist = nx * cx + ny * cy - d - r
        if dist > 0:
            return []
        if dist > best:
            best, mini = dist, i
    nx, ny, _ = planes[mini]
    v = poly.tverts
    ax, ay = v[mini]
    bx, by = v[(mini + 1) % len(v)]
    dta = nx * ay - ny * ax
    dtb = nx * by - ny * bx
    dt = nx * cy - ny * cx
    if dt < dtb:
        c = _circle_query(circ.tc, (bx, by), r, 0.0)
        return [c] if c else []
    if dt < dta:
        f = r + best / 2
        return [(cx - nx * f, cy - ny * f, -nx, -ny, best, 0)]
    c = _circle_query(circ.tc, (ax, ay), r, 0.0)
    return [c] if c else []


_COLLIDE: dict[tuple[int, int], Callable[[Geom, Geom], list[Contact]] | None] = {
    (CIRCLE, CIRCLE): circle2circle,
    (CIRCLE, SEGMENT): circle2segment,
    (CIRCLE, POLY): circle2poly,
    (SEGMENT, SEGMENT): None,  # chipmunk-js 6.1 has no segment-segment collision
    (SEGMENT, POLY): seg2poly,
    (POLY, POLY): poly2poly,
}


def collide(a: Geom, b: Geom) -> list[Contact]:
    """chipmunk-js's contacts for shapes a, b (a's type code <= b's), with the normal from a to b."""
    fn = _COLLIDE[(a.kind, b.kind)]
    return fn(a, b) if fn is not None else []


# --- building the shapes' original data ----------------------------------------------------

def _original_polygons(level: Level | None, world: World, name: str) -> list[list[tuple[float, float]]] | None:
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


def _cap(dx: float, dy: float, x: float, y: float, r: float) -> tuple[tuple[float, float], tuple[float, float]]:
    ang = math.atan2(dy, dx)
    q = math.pi / 4
    if -3 * q <= ang <= -q:
        return (x - r, y), (x + r, y)
    if q <= ang <= 3 * q:
        return (x + r, y), (x - r, y)
    if -q <= ang <= q:
        return (x, y - r), (x, y + r)
    return (x, y + r), (x, y - r)


def original_wall_order(points: list[tuple[float, float]], r: float) -> list[list[tuple[float, float]]]:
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


def _ordered_local(shape: pymunk.Poly, world_poly: list[tuple[float, float]] | None) -> list[tuple[float, float]]:
    """The shape's local vertices (Chipmunk 7 keeps them counter-clockwise from its own start) put
    in the original's clockwise order, matched through the world-coordinate polygon."""
    local = [(v.x, v.y) for v in shape.get_vertices()]
    body = shape.body
    ox, oy = (0.0, 0.0) if body is None or body.body_type == pymunk.Body.STATIC else body.position
    if world_poly is None or len(world_poly) != len(local):
        return local[::-1]
    out = []
    for wx, wy in world_poly:
        out.append(min(local, key=lambda v: (v[0] + ox - wx) ** 2 + (v[1] + oy - wy) ** 2))
    return out


def build_geoms(level: Level | None, world: World) -> list[Geom]:
    """A Geom per shape (sensors too) in the original's creation order, which is its hash id.

    Each has the bounding box the original indexed it with: at the body's position for a ball or
    polygon, but at the origin for the shapes of a compound, container, segment or the tool, which
    the original adds before it positions their body (see game.broadphase); the first step then
    re-indexes them at their real place."""
    geoms: list[Geom] = []
    hashid = -1
    static = world.space.static_body
    for name, shapes in world.shapes.items():
        polys = _original_polygons(level, world, name)
        poly_index = 0
        for s in shapes:
            hashid += 1  # chipmunk-js numbers every shape it creates from 0 (sensors too)
            body = None if s.body is None or s.body is static else s.body
            if isinstance(s, pymunk.Circle):
                g = Geom(CIRCLE, hashid, body, s._shape, s.sensor)
                g.r = s.radius
                g.c = (s.offset.x, s.offset.y)
                g.tc = g.c
            elif isinstance(s, pymunk.Segment):
                g = Geom(SEGMENT, hashid, body, s._shape, s.sensor)
                g.r = s.radius
                g.a, g.b = (s.a.x, s.a.y), (s.b.x, s.b.y)
                dx, dy = g.b[0] - g.a[0], g.b[1] - g.a[1]
                inv = 1 / math.sqrt(dx * dx + dy * dy)
                g.n = (-(dy * inv), dx * inv)  # vperp(vnormalize(b - a))
                g.ta, g.tb, g.tn = g.a, g.b, g.n
            elif isinstance(s, pymunk.Poly):
                g = Geom(POLY, hashid, body, s._shape, s.sensor)
                wp = None
                if not s.sensor:
                    wp = polys[poly_index] if polys is not None and poly_index < len(polys) else None
                    poly_index += 1
                g.set_polygon(_ordered_local(s, wp))
            else:  # pragma: no cover
                continue
            positioned = body is None or isinstance(level.objects.get(name) if level else None, (Ball, Poly))
            if positioned:
                g.update(0)
            else:
                g.cache(0.0, 0.0, 0.0)  # indexed at the origin; the first step re-caches it
            geoms.append(g)
    return geoms


class _Record:
    """A shape pair's contacts of the last step it touched (their accumulated impulses after the solve)."""

    __slots__ = ("step", "array", "hashes")

    def __init__(self, step: int, array: Any, hashes: list[Any]):
        self.step, self.array, self.hashes = step, array, hashes


class OriginalNarrowPhase:
    """Pre-solve callback plus constraint hooks that give Chipmunk 7 chipmunk-js's arbiters.

    Each step, before the first pre-solve (or in the hook when Chipmunk 7 found no pair), the
    original's tree (game.bbtree) is re-indexed over the shapes' boxes and reports the overlapping
    pairs in the original's order and with the original's first shape; each pair's contacts are
    generated then. A Chipmunk 7 arbiter whose pair the original does not report this step is
    ignored for the step; the others get the original's contacts. After Chipmunk's pre-step the
    arbiters' solver data are permuted into the original's order (and put back after the solve).
    """

    def __init__(self, world: World, level: Level | None = None, substep: float = 0.01):
        space = world.space
        geoms = build_geoms(level, world)
        self.geoms = {g.handle: g for g in geoms if not g.sensor}
        self.moving = [g for g in geoms if g.body is not None]
        self.static_tree = BBTree()
        self.tree = BBTree(self.static_tree)
        for g in geoms:  # inserted in the original's order, which decides the late pairs
            (self.static_tree if g.body is None else self.tree).insert(g, g.hashid)
        # Chipmunk 7's tree caches pairs and misses some that the original reports (a ball resting
        # on a lever at the start); its spatial hash tests every overlapping pair every step, and
        # its order no longer matters, as the arbiters are put into the original's order
        space.use_spatial_hash(SPATIAL_HASH_CELL, SPATIAL_HASH_CELLS)
        # and pairs exactly touching in the original can be a rounding error apart in vtlab's
        # geometry: a hair of radius on every solid polygon makes Chipmunk 7 look at them too
        for shape in space.shapes:
            if isinstance(shape, pymunk.Poly) and not shape.sensor:
                shape.unsafe_set_radius(DETECTION_MARGIN)
        self.persistence = space.collision_persistence
        self.slop = space.collision_slop
        self.dt = substep
        self.bias_coef = 1 - space.collision_bias ** substep  # as both engines compute it per step
        self.step = 0
        self.prepared = -1
        self.frame: dict[tuple[int, int], tuple[Geom, Geom, list[Contact]]] = {}
        self.order: list[tuple[int, int]] = []
        self.kept: list[tuple[tuple[int, int], Any]] = []
        self.restore: list[tuple[Any, tuple[Any, ...]]] = []
        self.records: dict[tuple[int, int], _Record] = {}
        self.pending: list[tuple[Any, list[float]]] = []
        self.rotations: dict[Any, float] = {}  # collision noise for an arbiter's first step
        self.hook: pymunk.Constraint | None = None
        dynamic = [b for b in world.bodies.values() if b is not None and b.body_type == pymunk.Body.DYNAMIC]
        if dynamic:
            self.hook = pymunk.DampedRotarySpring(space.static_body, dynamic[0], 0.0, 0.0, 0.0)
            self.hook.pre_solve = self._after_pre_step
            self.hook.post_solve = self._after_solve
            space.add(self.hook)

    def rotate_next(self, arb: pymunk.Arbiter, angle: float) -> None:
        """Rotate the normal of this arbiter's contacts by ``angle`` this step (collision noise)."""
        self.rotations[_ffi.cast("struct cpArbiter *", arb._arbiter)] = angle

    # --- the original's broad phase, once per step ----------------------------------------
    def _prepare(self) -> None:
        if self.prepared == self.step:
            return
        self.prepared = self.step
        for g in self.moving:
            g.update(self.step)
        self.frame = {}
        self.order = []
        self.tree.reindex_query(self._pair)

    def _pair(self, a: Geom, b: Geom) -> None:
        """The original's collideShapes up to its narrow phase, for one reported pair."""
        if not (a.bb_l <= b.bb_r and b.bb_l <= a.bb_r and a.bb_b <= b.bb_t and b.bb_b <= a.bb_t):
            return
        if a.body is b.body or a.sensor or b.sensor:
            return
        if a.kind > b.kind:
            a, b = b, a
        key = _hash_pair(a.hashid, b.hashid)
        if key in self.frame:
            return
        contacts = collide(a, b)
        if contacts:
            self.frame[key] = (a, b, contacts)
            self.order.append(key)

    # --- Chipmunk 7's arbiters ----------------------------------------------------------
    def __call__(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        # (process_collision is sticky in pymunk 7: this callback sets it every step it runs)
        h = _ffi.cast("struct cpArbiter *", arb._arbiter)
        ga, gb = self.geoms.get(h.a), self.geoms.get(h.b)
        if ga is None or gb is None:
            return
        self._prepare()
        key = _hash_pair(ga.hashid, gb.hashid)
        found = self.frame.get(key)
        if found is None:  # the original does not collide this pair this step
            arb.process_collision = False
            return
        arb.process_collision = True
        first, _, contacts = found
        flipped = first is not ga
        rec = self.records.get(key)
        old: list[tuple[Any, float, float]] = []
        if rec is not None and self.step - rec.step <= self.persistence:
            # Swapping the bodies flips the normal and the tangent together, so the accumulated
            # impulses read the same in either engine's frame (and the original copies them
            # unchanged even when its first shape changes between steps)
            arr0 = rec.array
            old = [(hsh, arr0[i].jnAcc, arr0[i].jtAcc) for i, hsh in enumerate(rec.hashes)]
        k = len(contacts)
        arr = _ffi.new("struct cpContact[]", k)
        pa = _lib.cpBodyGetPosition(h.body_a)
        pb = _lib.cpBodyGetPosition(h.body_b)
        sign = -1.0 if flipped else 1.0  # the original's normal is from its first shape to its second
        slop, coef, dt = self.slop, self.bias_coef, self.dt
        biases = []
        hashes = []
        for j, (px, py, _nx, _ny, dist, hsh) in enumerate(contacts):
            con = arr[j]
            con.r1.x, con.r1.y = px - pa.x, py - pa.y
            con.r2.x, con.r2.y = px - pb.x, py - pb.y
            jn = jt = 0.0
            for ohash, ojn, ojt in old:  # the last matching old contact wins, as in the original
                if ohash == hsh:
                    jn, jt = ojn, ojt
            con.jnAcc = jn
            con.jtAcc = jt
            biases.append(-coef * min(0.0, dist + slop) / dt)
            hashes.append(hsh)
        nx, ny = contacts[0][2], contacts[0][3]
        if self.rotations:
            angle = self.rotations.pop(h, None)
            if angle is not None:
                c, s = math.cos(angle), math.sin(angle)
                nx, ny = nx * c - ny * s, nx * s + ny * c
        h.n.x, h.n.y = nx * sign, ny * sign
        h.contacts = arr
        h.count = k
        # the original skips the cached impulses on an arbiter that is new or was idle last step
        # (its jnAcc/jtAcc still start from the old contacts' values)
        fresh = rec is None or rec.step != self.step - 1
        h.state = _FIRST_COLLISION if fresh else _NORMAL
        self.records[key] = _Record(self.step, arr, hashes)
        self.pending.append((arr, biases))
        self.kept.append((key, h))

    def _after_pre_step(self, constraint: pymunk.Constraint, space: pymunk.Space) -> None:
        """Runs after every arbiter's pre-step: the original's depth bias, then its order."""
        self._prepare()  # a step in which Chipmunk 7 found no pair still re-indexes the tree
        for arr, biases in self.pending:
            for j, b in enumerate(biases):
                arr[j].bias = b
        self.pending.clear()
        kept = self.kept
        if len(kept) > 1:
            index = {key: i for i, (key, _) in enumerate(kept)}
            target = [index[key] for key in self.order if key in index]
            if len(target) < len(kept):
                chosen = set(target)
                target += [i for i in range(len(kept)) if i not in chosen]
            if any(i != t for i, t in enumerate(target)):
                snaps = [_snapshot(h) for _, h in kept]
                for slot, src in enumerate(target):
                    if slot != src:
                        _write(kept[slot][1], snaps[src])
                        self.restore.append((kept[slot][1], snaps[slot]))
        self.kept = []
        self.rotations.clear()  # noise is drawn when a contact begins and applies to that step only
        self.step += 1

    def _after_solve(self, constraint: pymunk.Constraint, space: pymunk.Space) -> None:
        """Give every permuted arbiter its own data back before Chipmunk 7's bookkeeping."""
        for h, snap in self.restore:
            _write(h, snap)
        self.restore.clear()


def _snapshot(h: Any) -> tuple[Any, ...]:
    """The fields of an arbiter the solver reads."""
    return (h.body_a, h.body_b, h.n.x, h.n.y, h.u, h.surface_vr.x, h.surface_vr.y, h.contacts, h.count, h.state)


def _write(h: Any, snap: tuple[Any, ...]) -> None:
    h.body_a, h.body_b, h.n.x, h.n.y, h.u, h.surface_vr.x, h.surface_vr.y, h.contacts, h.count, h.state = snap
