"""Goal conditions on the original's frame clock: entry stamps, durations, exits, any-of semantics."""

from __future__ import annotations

from game import Placement, parse_level, simulate
from game.goals import (
    AnyInGoalTracker,
    ManyInGoalTracker,
    SpecificInGoalTracker,
    SpecificTouchTracker,
    make_tracker,
)
from game.level import AnyInGoal, ManyInGoal, SpecificInGoal, SpecificTouch
from tests.game.helpers import WALLS, table_level


def inside(_obj: str, _region: str) -> bool:
    return True


def outside(_obj: str, _region: str) -> bool:
    return False


def frame_clock(n: int) -> float:
    """The game time after n frames, accumulated the way the original does (0.1 added per frame)."""
    t = 0.0
    for _ in range(n):
        t += 0.1
    return t


def specific(duration: float = 2.0) -> SpecificInGoalTracker:
    return SpecificInGoalTracker(SpecificInGoal(type="SpecificInGoal", goal="Cup", object="Ball", duration=duration))


def test_duration_is_counted_on_the_accumulated_frame_clock() -> None:
    """Entry in the frame shown as 5.0 with a 2 s duration first passes at the frame shown as 7.1:
    the accumulated 0.1 steps fall just short at 7.0 (as in the original game)."""
    tr = specific()
    tr.entered("Ball", "Cup", frame_clock(50))
    assert not tr.met(frame_clock(70))
    assert tr.met(frame_clock(71))


def test_separate_with_the_centre_inside_keeps_the_timer() -> None:
    tr = specific(1.0)
    tr.entered("Ball", "Cup", 1.0)
    tr.left("Ball", "Cup", inside)
    assert tr.met(2.0)
    tr.left("Ball", "Cup", outside)
    assert not tr.met(5.0)


def test_reentry_restarts_the_timer() -> None:
    tr = specific(1.0)
    tr.entered("Ball", "Cup", 1.0)
    tr.entered("Ball", "Cup", 1.5)  # a second begin (another shape pair) re-stamps
    assert not tr.met(2.4)
    assert tr.met(2.5)


def test_other_objects_and_regions_are_ignored() -> None:
    tr = specific(0.0)
    tr.entered("Box", "Cup", 1.0)
    tr.entered("Ball", "Other", 1.0)
    assert not tr.met(10.0)


def test_many_in_goal_needs_one_object_with_uninterrupted_occupancy() -> None:
    tr = ManyInGoalTracker(ManyInGoal(type="ManyInGoal", goal="Cup", objects=["A", "B", "C"], duration=1.0))
    tr.entered("A", "Cup", 1.0)
    tr.entered("B", "Cup", 1.5)
    tr.left("A", "Cup", inside)  # no centre check: A is out, but B keeps the cup occupied
    assert tr.met(2.0)  # timer from A's entry: occupancy never lapsed
    tr.left("B", "Cup", inside)
    assert not tr.met(3.0)  # empty again: reset
    tr.entered("C", "Cup", 4.0)
    assert not tr.met(4.9) and tr.met(5.0)
    tr.entered("X", "Cup", 0.0)  # not listed
    assert tr.time_in(5.0) == 4.0


def test_any_in_goal_uses_the_earliest_entry_and_honours_exclusions() -> None:
    tr = AnyInGoalTracker(AnyInGoal(type="AnyInGoal", goal="Cup", exclude=["Wall"], duration=1.0))
    tr.entered("Wall", "Cup", 0.0)
    assert not tr.met(5.0)
    tr.entered("A", "Cup", 1.0)
    tr.entered("B", "Cup", 1.2)
    tr.left("A", "Cup", outside)
    assert not tr.met(2.1) and tr.met(2.2)


def test_specific_touch_has_no_centre_check() -> None:
    tr = SpecificTouchTracker(SpecificTouch(type="SpecificTouch", objects=("Ball", "Floor"), duration=0.0))
    assert not tr.uses_regions
    tr.entered("Floor", "Ball", 3.0)  # either order
    assert tr.met(3.0)
    tr.left("Ball", "Floor", inside)
    assert not tr.met(3.1)


def test_make_tracker_picks_the_kind() -> None:
    assert isinstance(make_tracker(SpecificInGoal(type="SpecificInGoal", goal="G", object="B", duration=1)),
                      SpecificInGoalTracker)


def test_a_touch_of_the_goal_region_counts_not_containment() -> None:
    """A ball coming to rest on the floor dips into a thin floor strip: that is 'in the goal'."""
    level = parse_level(table_level(
        id="FloorGoal",
        objects={**WALLS,
                 "Ball": {"type": "Ball", "density": 1, "position": [300, 300], "radius": 15},
                 "Floor": {"type": "Goal", "vertices": [[100, 1], [100, 3], [500, 3], [500, 1]]}},
        goal={"type": "SpecificInGoal", "goal": "Floor", "object": "Ball", "duration": 1.0},
    ))
    r = simulate(level, None)
    assert r.solved and r.success_time is not None and r.trajectory is not None
    ys = [y for _, y, _ in r.trajectory.poses["Ball"]]
    assert ys[-1] - 15 < 3  # resting: overlapping the strip, far from contained in it
    # the last frame that ended with the ball clear of the strip; it entered during the next one
    last_out = max(i for i, y in enumerate(ys) if y - 15 >= 3)
    entry = r.trajectory.times[last_out + 1]
    assert entry + 1.0 - 1e-9 <= r.success_time <= entry + 1.1 + 1e-9


def test_placed_tool_can_satisfy_a_touch_goal() -> None:
    level = parse_level(table_level(
        id="TouchGoal",
        objects={**WALLS, "Pad": {"type": "Poly", "density": 0, "vertices": [[250, 1], [250, 30], [350, 30], [350, 1]]},
                 "Ball": {"type": "Ball", "density": 1, "position": [300, 300], "radius": 15}},
        goal={"type": "SpecificTouch", "objects": ["Pad", "Ball"], "duration": 0},
    ))
    assert simulate(level, None).solved
    blocked = simulate(level, Placement("obj2", 300, 200))  # a bar under the ball catches it
    assert not blocked.solved
