"""Run a placement: the one simulation used by the server, the browser replay and the model.

``simulate(level, placement)`` is the authoritative (noiseless) run; the model's imagined runs
are the same call with ``noise=`` and ``rng=``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
import pymunk

from game.goals import make_tracker
from game.legality import check_placement
from game.level import Level, SpecificTouch
from game.noise import NO_NOISE, NoiseParams, truncated_normal
from game.settings import ORIGINAL, WorldSettings
from game.world import PLACED, SENSOR, SOLID, TOOL_NAME, World, add_tool, build_world


class Outcome(str, Enum):
    SOLVED = "solved"
    NOT_SOLVED = "not_solved"
    ILLEGAL = "illegal"


@dataclass(frozen=True)
class Placement:
    tool: str
    x: float
    y: float


@dataclass
class Trajectory:
    """Pose of every dynamic body at ``fps`` frames per second of game time.

    ``poses[name]`` is a list of (x, y, angle) per recorded frame; frame 0 is the initial scene.
    """

    fps: float
    times: list[float]
    poses: dict[str, list[tuple[float, float, float]]]

    def to_json(self, digits: int = 2) -> dict[str, Any]:
        """A compact form for the browser: flat lists rounded to ``digits`` (angles to 4)."""
        return {
            "fps": self.fps,
            "times": [round(t, 3) for t in self.times],
            "bodies": {
                name: [v for (x, y, a) in frames for v in (round(x, digits), round(y, digits), round(a, 4))]
                for name, frames in self.poses.items()
            },
        }


@dataclass
class Result:
    outcome: Outcome
    reason: str | None = None
    success_time: float | None = None
    end_time: float = 0.0
    min_distance: dict[str, float] = field(default_factory=dict)
    baseline_distance: float | None = None
    reward: float | None = None
    trajectory: Trajectory | None = None

    @property
    def solved(self) -> bool:
        return self.outcome is Outcome.SOLVED

    @property
    def legal(self) -> bool:
        return self.outcome is not Outcome.ILLEGAL

    def to_json(self, trajectory: bool = True) -> dict[str, Any]:
        return {
            "outcome": self.outcome.value,
            "reason": self.reason,
            "success_time": self.success_time,
            "end_time": round(self.end_time, 6),
            "min_distance": self.min_distance,
            "baseline_distance": self.baseline_distance,
            "reward": self.reward,
            "trajectory": self.trajectory.to_json() if (trajectory and self.trajectory) else None,
        }


class _Run:
    """One run's mutable state, shared with the collision callbacks."""

    def __init__(self, level: Level, world: World, noise: NoiseParams, rng: np.random.Generator | None):
        self.level = level
        self.world = world
        self.time = 0.0
        self.tracker = make_tracker(level.goal)
        self.noise = noise
        self.rng = rng
        space = world.space
        if self.tracker.uses_regions:
            for a in (SOLID, PLACED):
                space.on_collision(a, SENSOR, begin=self._region_begin, separate=self._region_separate)
        touch = not self.tracker.uses_regions
        if touch or noise.collision:
            begin = self._solid_begin if (touch or noise.collision) else None
            separate = self._solid_separate if touch else None
            space.on_collision(SOLID, SOLID, begin=begin, separate=separate)
            space.on_collision(PLACED, SOLID, begin=begin, separate=separate)

    def _centre_inside(self, obj: str, region: str) -> bool:
        shape = self.world.regions[region]
        return shape.point_query(self.world.position(obj)).distance < 0

    def _region_begin(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        a, b = arb.shapes
        self.tracker.entered(self.world.owner[a], self.world.owner[b], self.time)

    def _region_separate(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        a, b = arb.shapes
        if a in self.world.owner and b in self.world.owner:
            self.tracker.left(self.world.owner[a], self.world.owner[b], self._centre_inside)

    def _solid_begin(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        if not self.tracker.uses_regions:
            a, b = arb.shapes
            self.tracker.entered(self.world.owner[a], self.world.owner[b], self.time)
        if self.noise.collision and self.rng is not None:
            _perturb_contact(arb, self.noise, self.rng)

    def _solid_separate(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        a, b = arb.shapes
        if a in self.world.owner and b in self.world.owner:
            self.tracker.left(self.world.owner[a], self.world.owner[b], self._centre_inside)


def _perturb_contact(arb: pymunk.Arbiter, noise: NoiseParams, rng: np.random.Generator) -> None:
    """Noise on a new contact: restitution += TruncNormal(0, sd, lower=-e); normal rotated."""
    if noise.collision_elasticity > 0:
        e = arb.restitution
        arb.restitution = e + truncated_normal(rng, 0.0, noise.collision_elasticity, -e)
    if noise.collision_direction > 0:
        cps = arb.contact_point_set
        angle = float(rng.normal(0.0, noise.collision_direction)) % (2 * math.pi)
        n = cps.normal.rotated(angle)
        arb.contact_point_set = pymunk.ContactPointSet(n, cps.points)


def _distance_functions(level: Level, world: World) -> dict[str, Any]:
    """Per target: a function giving its current distance to the goal (0 inside)."""
    g = level.goal
    funcs: dict[str, Any] = {}
    if isinstance(g, SpecificTouch):
        a, b = g.objects
        shapes_a = world.shapes[a]

        def touch_distance() -> float:
            p = world.position(b)
            return max(0.0, min(s.point_query(p).distance for s in shapes_a))

        funcs[b] = touch_distance
        return funcs
    region = world.regions[g.goal]
    for name in level.target_names():
        if name not in world.shapes:
            continue

        def region_distance(name: str = name) -> float:
            return max(0.0, region.point_query(world.position(name)).distance)

        funcs[name] = region_distance
    return funcs


def _perturb_positions(world: World, sd: float, rng: np.random.Generator, tries: int = 20) -> None:
    """Displace each dynamic body by N(0, sd) per axis, keeping which objects it touches.

    A displacement that changes the set of touching objects is undone and redrawn (up to
    ``tries`` rounds); bodies that never find one stay where they were.
    """
    space = world.space

    def touching(name: str) -> frozenset[str]:
        hit: set[str] = set()
        for s in world.shapes[name]:
            if s.sensor:
                continue
            for info in space.shape_query(s):
                other = world.owner.get(info.shape)
                if other is not None and other != name and not info.shape.sensor:
                    hit.add(other)
        return frozenset(hit)

    pending = list(world.dynamic)
    original = {n: world.bodies[n].position for n in pending}
    contacts = {n: touching(n) for n in pending}
    for _ in range(tries):
        if not pending:
            break
        for n in pending:
            dx, dy = rng.normal(0.0, sd, size=2)
            world.bodies[n].position = original[n] + (float(dx), float(dy))
            space.reindex_shapes_for_body(world.bodies[n])
        rejected = [n for n in pending if touching(n) != contacts[n]]
        for n in rejected:
            world.bodies[n].position = original[n]
            space.reindex_shapes_for_body(world.bodies[n])
        pending = rejected


_BASELINES: dict[tuple[str, WorldSettings], float] = {}


def no_action_distance(level: Level, settings: WorldSettings = ORIGINAL) -> float:
    """Smallest distance of the targets to the goal over a noiseless run without a tool (cached)."""
    key = (level.content_hash, settings)
    if key not in _BASELINES:
        res = _run(level, None, settings, NO_NOISE, None, record_every=0, baseline=None)
        _BASELINES[key] = min(res.min_distance.values()) if res.min_distance else 0.0
    return _BASELINES[key]


def simulate(
    level: Level,
    placement: Placement | None,
    *,
    settings: WorldSettings = ORIGINAL,
    noise: NoiseParams = NO_NOISE,
    rng: np.random.Generator | None = None,
    record_every: int = 1,
    check_legality: bool = True,
) -> Result:
    """Simulate ``placement`` (or no action when None) on ``level``.

    record_every: keep the trajectory every n-th frame (1 = every 0.1 s frame; 0 = no trajectory).
    An illegal placement returns ``Outcome.ILLEGAL`` with a reason; nothing is simulated.
    Noisy runs need ``rng``; the same level, placement, settings, noise and generator state give
    bit-identical results. ``check_legality=False`` simulates whatever the placement overlaps (for
    replaying recorded placements that the browser accepted, e.g. exact touching ties).
    """
    if noise.any and rng is None:
        raise ValueError("a noisy simulation needs rng=numpy.random.Generator")
    if placement is not None and check_legality:
        legality = check_placement(level, placement.tool, placement.x, placement.y)
        if not legality.legal:
            return Result(Outcome.ILLEGAL, reason=legality.reason)
    baseline = no_action_distance(level, settings)
    return _run(level, placement, settings, noise, rng, record_every, baseline)


def _run(
    level: Level,
    placement: Placement | None,
    settings: WorldSettings,
    noise: NoiseParams,
    rng: np.random.Generator | None,
    record_every: int,
    baseline: float | None,
) -> Result:
    gravity_factor = 1.0
    if noise.gravity > 0 and rng is not None:
        gravity_factor = truncated_normal(rng, 1.0, noise.gravity, 0.0)
    world = build_world(level, settings, gravity_factor)
    if placement is not None:
        add_tool(world, level, placement.tool, float(placement.x), float(placement.y))
    if noise.position > 0 and rng is not None:
        _perturb_positions(world, noise.position, rng)
    run = _Run(level, world, noise, rng)
    space = world.space
    step = space.step
    dt = settings.substep
    n_sub = settings.steps_per_frame
    frame = settings.frame
    max_time = settings.max_time
    dist_funcs = list(_distance_functions(level, world).items())
    dmin = {name: f() for name, f in dist_funcs}
    names = list(world.dynamic)
    bodies = [world.bodies[n] for n in names]
    times: list[float] = []
    poses: dict[str, list[tuple[float, float, float]]] = {n: [] for n in names}

    def record(t: float) -> None:
        times.append(t)
        for n, b in zip(names, bodies):
            p = b.position
            poses[n].append((p.x, p.y, b.angle))

    if record_every:
        record(0.0)
    t = 0.0
    k = 0
    success_time: float | None = None
    while True:
        run.time += frame  # the original advances its clock before the frame's physics
        for _ in range(n_sub):
            step(dt)
        t += frame
        k += 1
        for name, f in dist_funcs:
            d = f()
            if d < dmin[name]:
                dmin[name] = d
        if success_time is None and run.tracker.met(run.time):
            success_time = t
        if record_every and (k % record_every == 0 or success_time is not None):
            record(t)
        if (success_time is not None and settings.stop_on_success) or t >= max_time:
            break
    outcome = Outcome.SOLVED if success_time is not None else Outcome.NOT_SOLVED
    reward: float | None = None
    if baseline is not None:
        if outcome is Outcome.SOLVED:
            reward = 1.0
        elif baseline > 0 and dmin:
            reward = 1.0 - min(dmin.values()) / baseline
        else:
            reward = 0.0
    traj = Trajectory(fps=1.0 / (frame * record_every), times=times, poses=poses) if record_every else None
    return Result(
        outcome,
        success_time=success_time,
        end_time=t,
        min_distance=dmin,
        baseline_distance=baseline,
        reward=reward,
        trajectory=traj,
    )
