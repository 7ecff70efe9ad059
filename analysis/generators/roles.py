"""What each object of a base level is for: the target, the goal, the frame, what rests on what.

Templates vary a scene by role ("the table the ball rests on", "the goal cup"), never by object
name, so a generator keeps working when the designer of ``levels/Basic.json`` renames or rebuilds
an object. Roles are read from the level's goal condition and from the initial scene's contacts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from game.level import AnyInGoal, Level, ManyInGoal, SpecificInGoal, SpecificTouch
from game.settings import ORIGINAL
from game.world import build_world

from analysis.generators.transform import bbox

# Two objects closer than this (world units) count as touching: resting contacts in an authored
# scene are exact or within pymunk's collision slop.
TOUCH_TOLERANCE = 1.0
# An object whose bounding box spans this share of the world's width or height is part of the
# frame (a wall, the floor, a ceiling) and is never moved.
FRAME_SPAN = 0.9


@dataclass
class Scene:
    """A level's objects with their bounding boxes, contacts and roles."""

    level: Level
    boxes: dict[str, tuple[float, float, float, float]]
    dynamic: set[str]
    frame: set[str]
    touching: dict[str, set[str]] = field(default_factory=dict)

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
        """The goal region's name (None for a touch goal)."""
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
        """Non-frame objects ``name`` rests on: touching it, with their centre below its centre."""
        cy = self.centre(name)[1]
        return sorted(
            (o for o in self.touching.get(name, ()) if o not in self.frame and self.centre(o)[1] < cy),
            key=lambda o: -self.boxes[o][3],
        )

    def above(self, name: str) -> set[str]:
        """Everything resting on ``name``, directly or through other objects (not ``name`` itself)."""
        found: set[str] = set()
        todo = [name]
        while todo:
            n = todo.pop()
            cy = self.centre(n)[1]
            for o in self.touching.get(n, ()):
                if o in found or o == name or o in self.frame:
                    continue
                if self.centre(o)[1] > cy:
                    found.add(o)
                    todo.append(o)
        return found

    def cluster(self, name: str) -> set[str]:
        """``name`` and every non-frame object connected to it by contacts (excluding the goal)."""
        found = {name}
        todo = [name]
        while todo:
            n = todo.pop()
            for o in self.touching.get(n, ()):
                if o not in found and o not in self.frame and o != self.goal:
                    found.add(o)
                    todo.append(o)
        return found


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
    world = build_world(level, ORIGINAL)
    for name, shapes in world.shapes.items():
        for s in shapes:
            if s.sensor:
                continue
            for info in world.space.shape_query(s):
                other = world.owner.get(info.shape)
                if other is None or other == name or info.shape.sensor:
                    continue
                # the space reports overlapping and exactly touching shapes alike
                scene.touching.setdefault(name, set()).add(other)
                scene.touching.setdefault(other, set()).add(name)
    _near_contacts(scene)
    return scene


def _near_contacts(scene: Scene) -> None:
    """Add resting contacts that sit just apart (within the tolerance), which shape queries miss."""
    names = list(scene.boxes)
    for i, a in enumerate(names):
        ax0, ay0, ax1, ay1 = scene.boxes[a]
        for b in names[i + 1 :]:
            bx0, by0, bx1, by1 = scene.boxes[b]
            if ax0 > bx1 or bx0 > ax1:
                continue
            gap = max(ay0 - by1, by0 - ay1)
            if 0 <= gap <= TOUCH_TOLERANCE and not (a in scene.frame and b in scene.frame):
                scene.touching.setdefault(a, set()).add(b)
                scene.touching.setdefault(b, set()).add(a)
