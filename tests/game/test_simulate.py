"""The simulation: determinism, the original's frame clock, outcomes, trajectories, late contacts."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from game import CHIPMUNK7_CONTACTS, DEFAULT, MODEL_DEFAULT, Outcome, Placement, WorldSettings, parse_level, simulate
from game.simulate import no_action_distance
from game.world import build_world
from tests.game.helpers import WALLS, table_level

LEVEL = parse_level(table_level())
PUSH = Placement("obj1", 270, 260)  # a box dropped right of the ball, on the table


def free_fall_level() -> dict[str, Any]:
    """A ball high in the air and a goal it can never reach."""
    return table_level(
        id="FreeFall",
        objects={
            **WALLS,
            "Ball": {"type": "Ball", "density": 1, "position": [300, 550], "radius": 10},
            "Target": {"type": "Goal", "vertices": [[10, 10], [10, 20], [20, 20], [20, 10]]},
        },
        goal={"type": "SpecificInGoal", "goal": "Target", "object": "Ball", "duration": 1},
    )


def test_same_inputs_give_bit_identical_trajectories() -> None:
    a = simulate(LEVEL, PUSH)
    b = simulate(LEVEL, PUSH)
    assert a.trajectory is not None and b.trajectory is not None
    assert a.trajectory.poses == b.trajectory.poses  # exact float equality, every frame
    assert (a.outcome, a.success_time, a.min_distance) == (b.outcome, b.success_time, b.min_distance)


def test_noisy_runs_repeat_with_the_same_seed_and_differ_with_another() -> None:
    def run(seed: int) -> dict[str, list[tuple[float, float, float]]]:
        r = simulate(LEVEL, PUSH, noise=MODEL_DEFAULT, rng=np.random.default_rng(seed))
        assert r.trajectory is not None
        return r.trajectory.poses

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_noisy_run_needs_a_generator() -> None:
    with pytest.raises(ValueError, match="rng"):
        simulate(LEVEL, PUSH, noise=MODEL_DEFAULT)


@pytest.mark.parametrize("frames", [1, 5, 11])
def test_free_fall_runs_eleven_substeps_per_frame(frames: int) -> None:
    """Chipmunk integrates position before velocity: after n steps a body has fallen g dt^2 n(n-1)/2."""
    level = parse_level(free_fall_level())
    r = simulate(level, None, settings=DEFAULT.with_(max_time=frames * 0.1 + 1e-9))
    assert r.trajectory is not None
    y0, y = r.trajectory.poses["Ball"][0][1], r.trajectory.poses["Ball"][frames][1]
    n = 11 * frames
    assert y0 - y == pytest.approx(200 * 0.01**2 * n * (n - 1) / 2, rel=1e-9)


def test_bug_free_stepping_is_a_setting() -> None:
    level = parse_level(free_fall_level())
    settings = DEFAULT.with_(substeps_per_frame=None, max_time=1.0 + 1e-9)
    r = simulate(level, None, settings=settings)
    assert r.trajectory is not None
    n = 10 * 10  # ten frames of ten steps
    assert 550 - r.trajectory.poses["Ball"][10][1] == pytest.approx(200 * 1e-4 * n * (n - 1) / 2, rel=1e-9)


def test_failed_run_goes_to_the_time_limit_on_the_frame_clock() -> None:
    r = simulate(parse_level(free_fall_level()), None)
    assert r.outcome is Outcome.NOT_SOLVED
    assert r.trajectory is not None and len(r.trajectory.times) == 201  # frame 0 + 200 frames
    assert r.end_time == pytest.approx(20.0)


def test_success_stops_the_run_at_a_frame() -> None:
    r = simulate(LEVEL, Placement("obj1", 254, 400))  # a box dropped on the ball's right knocks it in
    assert r.solved and r.success_time is not None
    assert r.reward == 1.0
    assert r.trajectory is not None and r.trajectory.times[-1] == r.success_time
    assert r.end_time == r.success_time < DEFAULT.max_time
    frames = r.success_time / DEFAULT.frame
    assert abs(frames - round(frames)) < 1e-6  # on the 0.1 s frame clock


def test_trajectory_subsampling_and_json() -> None:
    r = simulate(LEVEL, PUSH, record_every=10)
    assert r.trajectory is not None
    assert r.trajectory.fps == pytest.approx(1.0)
    assert set(r.trajectory.poses) == {"Ball", "PLACED"}
    js = r.to_json()
    assert len(js["trajectory"]["bodies"]["Ball"]) == 3 * len(r.trajectory.times)
    assert simulate(LEVEL, PUSH, record_every=0).trajectory is None


def test_reward_against_the_no_action_baseline() -> None:
    base = no_action_distance(LEVEL)
    r = simulate(LEVEL, Placement("obj3", 500, 500))
    assert r.baseline_distance == base > 0
    assert r.reward == pytest.approx(1 - min(r.min_distance.values()) / base)


def test_illegal_placement_is_an_outcome_not_an_error() -> None:
    r = simulate(LEVEL, Placement("obj1", 400, 100))  # inside the table
    assert r.outcome is Outcome.ILLEGAL and r.reason and "Table" in r.reason
    forced = simulate(LEVEL, Placement("obj1", 400, 100), check_legality=False)
    assert forced.outcome is not Outcome.ILLEGAL


def test_tool_is_added_before_forbidden_regions() -> None:
    level = parse_level(table_level(forbidden={"Zone": {"vertices": [[300, 400], [300, 500], [400, 500], [400, 400]]}}))
    world = build_world(level, DEFAULT, tool=("obj1", 100, 400))
    order = [name for name, _ in world.inserted]
    assert order.index("PLACED") < order.index("Zone")


def test_resting_ball_falls_one_substep_before_the_table_holds_it() -> None:
    """The original engine does not pair a resting ball with the static table until it moves: on Chipmunk 7's
    contacts, late_static_contacts reproduces that (the original engine's own tree does it by itself)."""
    level = parse_level(table_level(objects={**table_level()["objects"], "Ball": {
        "type": "Ball", "density": 1, "position": [400, 215], "radius": 15}}))
    late = simulate(level, None, settings=CHIPMUNK7_CONTACTS.with_(max_time=0.1 + 1e-9))
    eager = simulate(level, None, settings=CHIPMUNK7_CONTACTS.with_(max_time=0.1 + 1e-9, late_static_contacts=False))
    tree = simulate(level, None, settings=DEFAULT.with_(max_time=0.1 + 1e-9))
    assert tree.trajectory is not None and late.trajectory is not None
    assert tree.trajectory.poses["Ball"][1] == late.trajectory.poses["Ball"][1]
    assert late.trajectory is not None and eager.trajectory is not None
    assert eager.trajectory.poses["Ball"][1][1] == 215.0  # held from the start
    assert late.trajectory.poses["Ball"][1][1] < 215.0  # one free step, then caught
    assert late.trajectory.poses["Ball"][1][1] > 214.9


def test_settings_round_trip() -> None:
    s = WorldSettings(max_time=5.0, late_static_contacts=False)
    assert WorldSettings.from_dict(s.as_dict()) == s
    assert math.isinf(WorldSettings.from_dict(DEFAULT.as_dict()).sleep_time_threshold)
    with pytest.raises(ValueError):
        WorldSettings(frame=0)


# --- sleeping (the model's imagined rollouts; authoritative runs never sleep) ---------------------

SLEEPY = DEFAULT.with_(sleep_time_threshold=0.5)


def drop_level(goal: dict[str, Any]) -> dict[str, Any]:
    """A box that falls onto a static pad with a goal region around it, and comes to rest there."""
    return table_level(
        id="DropBox",
        objects={
            **WALLS,
            "Pad": {"type": "Poly", "density": 0, "vertices": [[250, 1], [250, 20], [350, 20], [350, 1]]},
            "Box": {"type": "Poly", "density": 1, "vertices": [[290, 100], [290, 120], [310, 120], [310, 100]]},
            "Zone": {"type": "Goal", "vertices": [[240, 1], [240, 60], [360, 60], [360, 1]]},
        },
        goal=goal,
    )


DROP_GOALS = [
    {"type": "SpecificInGoal", "goal": "Zone", "object": "Box", "duration": 3},
    {"type": "SpecificTouch", "objects": ["Box", "Pad"], "duration": 3},
]
BESIDE = Placement("obj1", 500, 22)  # the tool lands on the floor, far from the box


def frames_with_sleep(level: Any, placement: Placement, settings: WorldSettings) -> list[tuple[bool, bool, bool]]:
    """(box sleeping, goal timer running, goal met) after each frame of a noiseless run to the time limit."""
    from game.contacts import RunState
    from game.noise import NO_NOISE
    from game.simulate import _build

    world = _build(level, placement, settings, NO_NOISE, None)
    run = RunState(level, world, NO_NOISE, None)
    box = world.bodies["Box"]
    out = []
    for _ in range(round(settings.max_time / settings.frame)):
        run.time += settings.frame
        for _ in range(settings.steps_per_frame):
            world.space.step(settings.substep)
        run.settle_late_contacts()
        out.append((box.is_sleeping, run.tracker.time_in(run.time) >= 0, run.tracker.met(run.time)))
    return out


@pytest.mark.parametrize("goal", DROP_GOALS, ids=lambda g: g["type"])
def test_a_body_asleep_in_its_goal_keeps_the_goal_timer(goal: dict[str, Any]) -> None:
    level = parse_level(drop_level(goal))
    frames = frames_with_sleep(level, BESIDE, SLEEPY)
    asleep_timing = [i for i, (sleeping, timing, met) in enumerate(frames) if sleeping and timing and not met]
    assert asleep_timing, "the box should fall asleep in the goal while its timer runs"
    later = frames[asleep_timing[-1] + 1]
    assert later == (True, True, True)  # met while still asleep: sleeping kept the contact
    awake = simulate(level, BESIDE, record_every=0)
    for stop in (0.0, 1.0):
        sleepy = simulate(level, BESIDE, settings=SLEEPY, record_every=0, stop_at_rest=stop)
        assert sleepy.solved and awake.solved and sleepy.success_time == awake.success_time


def test_a_scene_that_falls_asleep_ends_at_once() -> None:
    """With sleeping, a run stops once every body sleeps, long before ``stop_at_rest`` would stop it."""
    never_goal = {"type": "SpecificInGoal", "goal": "Zone", "object": "Box", "duration": 3}
    level = parse_level(drop_level(never_goal) | {"objects": {**drop_level(never_goal)["objects"], "Zone": {
        "type": "Goal", "vertices": [[10, 500], [10, 590], [60, 590], [60, 500]]}}})
    asleep = simulate(level, BESIDE, settings=SLEEPY, record_every=0, stop_at_rest=100.0)
    awake = simulate(level, BESIDE, record_every=0, stop_at_rest=100.0)
    resting = simulate(level, BESIDE, record_every=0, stop_at_rest=1.0)
    assert awake.end_time == pytest.approx(DEFAULT.max_time)
    assert asleep.end_time < resting.end_time < DEFAULT.max_time
    assert not asleep.solved and not awake.solved
    assert asleep.reward == pytest.approx(awake.reward, abs=1e-6)
    full = simulate(level, BESIDE, settings=SLEEPY, record_every=0)  # stop_at_rest=0: sleeping alone never ends a run
    assert full.end_time == pytest.approx(DEFAULT.max_time) and full.reward == asleep.reward


def test_sleeping_bodies_count_as_still() -> None:
    import pymunk

    from game.simulate import _asleep, _still

    space = pymunk.Space()
    space.sleep_time_threshold = 0.5
    body = pymunk.Body(1, 10)
    space.add(body, pymunk.Circle(body, 5))
    body.velocity = (1.0, 0.0)  # above REST_SPEED
    assert not _still([body], sleeping=True)
    body.sleep()
    assert body.is_sleeping and body.velocity.x == 1.0
    assert _still([body], sleeping=True) and _asleep([body])
    assert not _still([body])  # without sleeping settings only the velocity counts
    other = pymunk.Body(1, 10)
    space.add(other, pymunk.Circle(other, 5, (100, 0)))
    bodies = [body, other]
    assert not _asleep(bodies) and bodies[0] is other  # the awake one moves to the front
