"""Which contacts the original engine misses at the start of a run (a chipmunk-js 6.1 quirk).

chipmunk-js keeps, per dynamic shape, the list of candidate pairs its bounding-box tree found when
the shape was last (re)inserted, and only re-queries a shape once its bounding box changes. A
pair with a static shape is only recorded at insertion when the static leaf's time stamp is
older than the new leaf's, and the stamps are shared oddly between the static and the dynamic
tree (the static tree borrows the dynamic tree's counter once that counter is non-zero). The
upshot, verified against the engine: a dynamic ball or polygon that starts at rest does not
touch some of the static shapes it rests on or overlaps until it first moves - typically it
falls freely for one 0.01 s sub-step and then lands. Compound bodies (the placed tool) and
dynamic containers are unaffected: the original adds their shapes before it positions the body,
so they are re-indexed on the first step anyway.

``missing_static_pairs`` replays that bookkeeping over a built world's insertion order; the
simulation then ignores those (body, static shape) contacts until the body has moved.
"""

from __future__ import annotations

import pymunk

from game.level import Ball, Level, Poly
from game.world import TOOL_NAME, World

BB = tuple[float, float, float, float]


def _bb(shape: pymunk.Shape, at_origin: pymunk.Body | None) -> BB:
    b = shape.bb
    if at_origin is None:
        return (b.left, b.bottom, b.right, b.top)
    # the original computes the bounding box before it positions the body: body at (0, 0)
    px, py = at_origin.position
    return (b.left - px, b.bottom - py, b.right - px, b.top - py)


def _touch(a: BB, b: BB) -> bool:
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


def missing_static_pairs(level: Level, world: World) -> dict[str, set[pymunk.Shape]]:
    """Per affected dynamic body: the static shapes it overlaps but the original does not pair."""
    active_stamp = 0  # the dynamic tree's counter
    static_stamp = 0  # the static tree's own counter (used only while the other is still 0)
    active: list[tuple[str, BB]] = []
    static: list[tuple[pymunk.Shape, int, BB]] = []
    paired: set[tuple[str, pymunk.Shape]] = set()
    affected: dict[str, BB] = {}
    for name, shape in world.inserted:
        body = world.bodies.get(name)
        if body is None:  # a static shape
            stamp = active_stamp if active_stamp else static_stamp
            bb = _bb(shape, None)
            for other, obb in active:
                if _touch(bb, obb):
                    paired.add((other, shape))
            static.append((shape, stamp, bb))
            if active_stamp:
                active_stamp += 1
            else:
                static_stamp += 1
            continue
        obj = level.objects.get(name) if name != TOOL_NAME else None
        positioned = isinstance(obj, (Ball, Poly))
        bb = _bb(shape, None if positioned else body)
        stamp = active_stamp
        for sshape, sstamp, sbb in static:
            if sstamp < stamp and _touch(sbb, bb):
                paired.add((name, sshape))
        active.append((name, bb))
        if positioned and body.velocity == (0, 0):
            affected[name] = bb
        active_stamp += 1
    missing: dict[str, set[pymunk.Shape]] = {}
    for name, bb in affected.items():
        lost = {s for s, _, sbb in static if not s.sensor and _touch(sbb, bb) and (name, s) not in paired}
        if lost:
            missing[name] = lost
    return missing
