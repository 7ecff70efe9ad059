"""The scene as the object prior sees it: the movable objects' boxes, the tools' boxes, where a
tool touches an object, and where a tool let down under an object comes to rest.

All in world units; boxes are (left, right, bottom, top), a tool's relative to its click point.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from game.legality import polygon_hits
from game.level import Level
from game.settings import CHIPMUNK7_CONTACTS  # geometry only: boxes need no contacts
from game.world import build_world


def object_boxes(level: Level) -> np.ndarray:
    """The initial bounding box (left, right, bottom, top) of each movable object, in file order."""
    world = build_world(level, CHIPMUNK7_CONTACTS)
    boxes = []
    for name in level.dynamic_names():
        bb = world.shapes[name][0].cache_bb()
        for shape in world.shapes[name][1:]:
            bb = bb.merge(shape.cache_bb())
        boxes.append((bb.left, bb.right, bb.bottom, bb.top))
    return np.array(boxes, dtype=float).reshape(-1, 4)


SUPPORT_STEP = 2.0  # world units between the columns of support_heights
_SUPPORTS: OrderedDict[str, np.ndarray] = OrderedDict()  # by level version


def support_heights(level: Level) -> np.ndarray:
    """Where each tool comes to rest under each movable object: an array (tools, objects, columns)
    of click heights y, for clicks x = 0, SUPPORT_STEP, ... up to the scene's width.

    The tool starts just under the object (its top at the object's bottom) and is let straight
    down until its bounding box would touch something solid (the floor, a ledge, another object):
    a support under a bridge's plank, a prop under a table's end, a bar across the gap a block would
    fall through. Where it does not fit under the object at all, the start. To within a unit
    (bisection on the swept box); computed once per level version.
    """
    key = level.content_hash
    if key in _SUPPORTS:
        _SUPPORTS.move_to_end(key)
        return _SUPPORTS[key]
    boxes, tools = object_boxes(level), tool_boxes(level)
    columns = np.arange(0.0, float(level.world.width) + 1e-9, SUPPORT_STEP)
    out = np.empty((len(tools), len(boxes), len(columns)))
    for t, tool_box in enumerate(tools):
        for o, box in enumerate(boxes):
            ceiling = float(box[2]) - 0.5  # just under the object: it is not what the tool rests on
            rest: float | None = None
            for c, x in enumerate(columns):
                rest = out[t, o, c] = _rest(level, float(x), tool_box, ceiling, rest)
    _SUPPORTS[key] = out
    if len(_SUPPORTS) > 64:
        _SUPPORTS.popitem(last=False)
    return out


def _rest(level: Level, x: float, tool_box: np.ndarray, ceiling: float, guess: float | None = None) -> float:
    """The click y at which a tool (box ``tool_box`` relative to its click) at x, let down from under
    ``ceiling``, comes to rest (to within a unit above it); the start where it does not fit under the
    ceiling. ``guess`` (the neighbouring column's answer) is checked first: two queries, not ten."""
    left, right, low, high = (float(v) for v in tool_box)

    def blocked(y: float) -> bool:  # the box swept from the start down to y touches something solid
        poly = [(x + left, y + low), (x + right, y + low), (x + right, ceiling), (x + left, ceiling)]
        return bool(polygon_hits(level, poly, solid_only=True))

    start, floor = ceiling - high, -low  # floor: the tool on the scene's bottom edge
    if blocked(start):
        return start
    if guess is not None and floor <= guess < start and not blocked(guess):
        if guess - 1.0 < floor or blocked(guess - 1.0):  # the rest lies within a unit below the guess
            return guess
    lo, hi = floor, start  # hi is free; lo may be blocked
    if not blocked(lo):
        return lo
    while hi - lo > 1.0:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if blocked(mid) else (lo, mid)
    return hi


def support_column(x: np.ndarray, n: int) -> np.ndarray:
    """The column of ``support_heights`` nearest to each x (the end columns beyond the scene)."""
    return np.asarray(np.clip(np.rint(np.asarray(x) / SUPPORT_STEP), 0, n - 1).astype(int))


def tool_boxes(level: Level) -> np.ndarray:
    """Each tool's bounding box (left, right, bottom, top) relative to its click point, in tool order."""
    out = []
    for polys in level.tools.values():
        pts = np.array([p for poly in polys for p in poly], dtype=float).reshape(-1, 2)
        out.append((pts[:, 0].min(), pts[:, 0].max(), pts[:, 1].min(), pts[:, 1].max()))
    return np.array(out, dtype=float).reshape(-1, 4)


def contact_rectangles(box: np.ndarray, tool_box: np.ndarray) -> tuple[np.ndarray, ...]:
    """(x_lo, x_hi, y_lo, y_hi) of the clicks whose tool box meets each object box (boxes row by row).

    The tool touches its object exactly when the click lies on this rectangle's edge: its bottom and
    top edges put the tool under and on top of the object, its left and right edges beside it."""
    left, right, bottom, top = box.T
    t_left, t_right, t_bottom, t_top = tool_box.T
    return left - t_right, right - t_left, bottom - t_top, top - t_bottom
