"""Goal conditions, timed on the frame clock exactly as the original game timed them.

Trackers receive begin/separate events per shape pair (object name, region or object name) and
the current game time. The original stamps an entry with the time of the frame it happens in
(the clock is advanced *before* the frame's physics steps), and a condition is met when
``time - t_in >= duration``.
"""

from __future__ import annotations

from collections.abc import Callable

import pymunk

from game.level import AnyInGoal, GoalCondition, Level, ManyInGoal, SpecificInGoal, SpecificTouch
from game.world import World, body_pose, point_distance

NOT_IN = -1.0
CentreInside = Callable[[str, str], bool]


class Tracker:
    """Base: ``time_in`` is the game time since which the condition has held, or NOT_IN."""

    duration: float
    uses_regions: bool = True

    def entered(self, obj: str, region: str, time: float) -> None: ...

    def left(self, obj: str, region: str, centre_inside: CentreInside) -> None: ...

    def time_in(self, time: float) -> float:
        raise NotImplementedError

    def met(self, time: float) -> bool:
        t_in = self.time_in(time)
        return t_in != NOT_IN and time - t_in >= self.duration


class SpecificInGoalTracker(Tracker):
    def __init__(self, cond: SpecificInGoal) -> None:
        self.goal, self.obj, self.duration = cond.goal, cond.object, cond.duration
        self.t_in = NOT_IN

    def entered(self, obj: str, region: str, time: float) -> None:
        if region == self.goal and obj == self.obj:
            self.t_in = time

    def left(self, obj: str, region: str, centre_inside: CentreInside) -> None:
        # the original keeps the timer running when the object's centre is still inside
        if region == self.goal and obj == self.obj and not centre_inside(obj, region):
            self.t_in = NOT_IN

    def time_in(self, time: float) -> float:
        return self.t_in


class ManyInGoalTracker(Tracker):
    """Succeeds when at least one listed object has been in, occupancy uninterrupted."""

    def __init__(self, cond: ManyInGoal) -> None:
        self.goal, self.objs, self.duration = cond.goal, set(cond.objects), cond.duration
        self.inside: list[str] = []
        self.t_in = NOT_IN

    def entered(self, obj: str, region: str, time: float) -> None:
        if region == self.goal and obj in self.objs and obj not in self.inside:
            self.inside.append(obj)
            if len(self.inside) == 1:
                self.t_in = time

    def left(self, obj: str, region: str, centre_inside: CentreInside) -> None:
        if region == self.goal and obj in self.inside:
            self.inside.remove(obj)
            if not self.inside:
                self.t_in = NOT_IN

    def time_in(self, time: float) -> float:
        return self.t_in


class AnyInGoalTracker(Tracker):
    def __init__(self, cond: AnyInGoal) -> None:
        self.goal, self.excl, self.duration = cond.goal, set(cond.exclude), cond.duration
        self.ins: dict[str, float] = {}

    def entered(self, obj: str, region: str, time: float) -> None:
        if region == self.goal and obj not in self.ins and obj not in self.excl:
            self.ins[obj] = time

    def left(self, obj: str, region: str, centre_inside: CentreInside) -> None:
        if region == self.goal and obj in self.ins and not centre_inside(obj, region):
            del self.ins[obj]

    def time_in(self, time: float) -> float:
        return min(min(self.ins.values()), time) if self.ins else NOT_IN


class SpecificTouchTracker(Tracker):
    uses_regions = False

    def __init__(self, cond: SpecificTouch) -> None:
        self.pair = frozenset(cond.objects)
        self.duration = cond.duration
        self.t_in = NOT_IN

    def entered(self, obj: str, region: str, time: float) -> None:
        if frozenset((obj, region)) == self.pair:
            self.t_in = time

    def left(self, obj: str, region: str, centre_inside: CentreInside) -> None:
        if frozenset((obj, region)) == self.pair:
            self.t_in = NOT_IN

    def time_in(self, time: float) -> float:
        return self.t_in


def make_tracker(cond: GoalCondition) -> Tracker:
    if isinstance(cond, SpecificInGoal):
        return SpecificInGoalTracker(cond)
    if isinstance(cond, ManyInGoal):
        return ManyInGoalTracker(cond)
    if isinstance(cond, AnyInGoal):
        return AnyInGoalTracker(cond)
    return SpecificTouchTracker(cond)


def distance_functions(level: Level, world: World) -> list[tuple[str, Callable[[], float]]]:
    """Per target: a function giving its centre's current distance to the goal (0 inside).

    For a touch goal, the distance from the second object's centre to the first object's shapes.
    """
    g = level.goal
    if isinstance(g, SpecificTouch):
        a, b = g.objects
        shapes_a = world.shapes[a]
        body_b = world.bodies.get(b)

        def touch_distance() -> float:
            x, y = body_pose(body_b)[:2] if body_b is not None else world.position(b)
            return max(0.0, min(point_distance(s, x, y) for s in shapes_a))

        return [(b, touch_distance)]
    region = world.regions[g.goal]
    funcs: list[tuple[str, Callable[[], float]]] = []
    for name in level.target_names():
        if name not in world.shapes:
            continue
        body = world.bodies.get(name)
        if body is None:  # a static target never moves: its distance is a constant
            x, y = world.position(name)
            fixed = max(0.0, point_distance(region, x, y))

            def static_distance(fixed: float = fixed) -> float:
                return fixed

            funcs.append((name, static_distance))
            continue

        def region_distance(body: pymunk.Body = body) -> float:
            x, y, _ = body_pose(body)
            d = point_distance(region, x, y)
            return d if d > 0.0 else 0.0

        funcs.append((name, region_distance))
    return funcs
