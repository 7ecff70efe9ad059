"""What each object of a base level is for: the target, the goal, the frame, what rests on what.

Templates vary a scene by role ("the table the ball rests on", "the goal cup", "the plank"),
never by object name, so a generator keeps working when the designer of ``levels/Basic.json``
renames or rebuilds an object. Roles are read from the level's goal condition and from the
contacts of the initial scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pymunk

from analysis.generators.transform import bbox
from game.level import AnyInGoal, Level, ManyInGoal, SpecificInGoal, SpecificTouch
from game.settings import DEFAULT
from game.world import World, build_world

# Two objects closer than this (world units) count as touching: resting contacts in an authored
# scene are exact, within pymunk's collision slop, or a small drop the designer left on purpose.
TOUCH_TOLERANCE = 3.0
# An object whose bounding box spans this share of the world's width or height is part of the
# frame (a wall, the floor, a ceiling) and is never moved.
FRAME_SPAN = 0.9
# A contact supports an object when its normal is within about 45 degrees of vertical.
RESTING_NORMAL = 0.7
# A plank is a movable object at least this wide (units): a lever, a table top.
PLANK_WIDTH = 60.0

Box = tuple[float, float, float, float]


@dataclass
class Scene:
    """A level's objects with their bounding boxes, contacts and roles.

    ``contacts[a][b]`` lists points on ``a``'s outline within the tolerance of ``b``; ``below[a][b]``
    those of them where ``b`` lies below the point (``a`` rests on ``b`` there).
    """

    level: Level
    boxes: dict[str, Box]
    dynamic: set[str]
    frame: set[str]
    contacts: dict[str, dict[str, list[tuple[float, float]]]] = field(default_factory=dict)
    below: dict[str, dict[str, list[tuple[float, float]]]] = field(default_factory=dict)

    def touching(self, name: str) -> set[str]:
        """Objects in contact with ``name`` (seen from either side)."""
        return set(self.contacts.get(name, {})) | {o for o, c in self.contacts.items() if name in c}

    @property
    def targets(self) -> list[str]:
        return [n for n in self.level.target_names() if n in self.boxes]

    @property
    def target(self) -> str:
        """The first target (the ball of most levels)."""
        if not self.targets:
            raise ValueError(f"{self.level.id}: the goal condition names no target object")
        return self.targets[0]

    @property
    def goal(self) -> str | None:
        """The goal region's name (the touched object for a touch goal)."""
        g = self.level.goal
        if isinstance(g, (SpecificInGoal, ManyInGoal, AnyInGoal)):
            return g.goal
        if isinstance(g, SpecificTouch):
            return g.objects[0]
        return None

    def centre(self, name: str) -> tuple[float, float]:
        x0, y0, x1, y1 = self.boxes[name]
        return ((x0 + x1) / 2.0, (y0 + y1) / 2.0)

    def supports(self, name: str) -> list[str]:
        """Non-frame objects ``name`` rests on: touching it at a point where they lie below it.

        Sorted by the lowest such contact (the main support first).
        """
        found = sorted(
            (min(p[1] for p in pts), o) for o, pts in self.below.get(name, {}).items() if o not in self.frame
        )
        return [o for _, o in found]

    def contact_x(self, name: str, other: str) -> float:
        """Mean x of the points where ``name`` rests on ``other``."""
        pts = self.below[name][other]
        return sum(p[0] for p in pts) / len(pts)

    def above(self, name: str) -> set[str]:
        """Everything resting on ``name``, directly or through other objects (not ``name`` itself)."""
        found: set[str] = set()
        todo = [name]
        while todo:
            n = todo.pop()
            for o in self.contacts:
                if o not in found and o != name and o not in self.frame and n in self.supports(o):
                    found.add(o)
                    todo.append(o)
        return found

    def cluster(self, name: str) -> set[str]:
        """``name`` and every non-frame object connected to it by contacts (excluding the goal)."""
        found = {name}
        todo = [name]
        while todo:
            n = todo.pop()
            for o in self.touching(n):
                if o not in found and o not in self.frame and o != self.goal:
                    found.add(o)
                    todo.append(o)
        return found

    def plank(self) -> str | None:
        """The widest movable object that is not a target (a lever, a table top), if any."""
        cands = [
            n for n in self.dynamic
            if n not in self.targets and n != self.goal and self.boxes[n][2] - self.boxes[n][0] >= PLANK_WIDTH
        ]  # fmt: skip
        return max(cands, key=lambda n: self.boxes[n][2] - self.boxes[n][0]) if cands else None


def analyse(level: Level) -> Scene:
    """The roles of ``level``'s objects, from its data and its initial scene's contacts."""
    data = level.model_dump(mode="json")
    boxes = {name: bbox(obj) for name, obj in data["objects"].items()}
    w, h = level.world.width, level.world.height
    frame = {
        n
        for n, (x0, y0, x1, y1) in boxes.items()
        if not level.is_dynamic(n) and ((x1 - x0) >= FRAME_SPAN * w or (y1 - y0) >= FRAME_SPAN * h)
    }
    scene = Scene(level, boxes, set(level.dynamic_names()), frame)
    _find_contacts(scene, build_world(level, DEFAULT))
    return scene


def _outline(shape: pymunk.Shape, n_circle: int = 32) -> list[tuple[float, float]]:
    """Points on a shape's outline: polygon corners and points along the edges, or a circle's rim."""
    body = shape.body
    if body is None:
        return []
    if isinstance(shape, pymunk.Circle):
        c = body.local_to_world(shape.offset)
        r = shape.radius
        angles = np.linspace(0, 2 * math.pi, n_circle, endpoint=False)
        return [(c.x + r * math.cos(a), c.y + r * math.sin(a)) for a in angles]
    if isinstance(shape, pymunk.Poly):
        pts = [body.local_to_world(v) for v in shape.get_vertices()]
        out: list[tuple[float, float]] = []
        for i, a in enumerate(pts):
            b = pts[(i + 1) % len(pts)]
            # about every 10 units along each edge, so a ball on a long plank is seen
            k = max(1, int(a.get_distance(b) / 10.0))
            out.extend((a.x + (b.x - a.x) * j / k, a.y + (b.y - a.y) * j / k) for j in range(k))
        return out
    if isinstance(shape, pymunk.Segment):
        a, b = body.local_to_world(shape.a), body.local_to_world(shape.b)
        return [(a.x + (b.x - a.x) * j / 8, a.y + (b.y - a.y) * j / 8) for j in range(9)]
    return []


def _find_contacts(scene: Scene, world: World) -> None:
    """Record, for every solid object, the points of its outline within the tolerance of another.

    Point queries see contacts that sit just apart as well as exact ones: a ball dropped into a
    cradle a little above it, or a plank authored a hair above its post, rests there a moment later.
    """
    filt = pymunk.ShapeFilter()
    for name, shapes in world.shapes.items():
        for s in shapes:
            if s.sensor:
                continue
            for x, y in _outline(s):
                for info in world.space.point_query((x, y), TOUCH_TOLERANCE, filt):
                    other = world.owner.get(info.shape)
                    if other is None or other == name or info.shape.sensor:
                        continue
                    scene.contacts.setdefault(name, {}).setdefault(other, []).append((x, y))
                    # the gradient points from the other object's surface to this point: mostly
                    # up means this object rests on it there, mostly down that it rests on this one
                    g = info.gradient.y
                    if g > RESTING_NORMAL:
                        scene.below.setdefault(name, {}).setdefault(other, []).append((x, y))
                    elif g < -RESTING_NORMAL:
                        scene.below.setdefault(other, {}).setdefault(name, []).append((x, y))
