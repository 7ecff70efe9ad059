"""Run a placement: the one simulation used by the server, the browser replay and the model.

``simulate(level, placement)`` is the authoritative (noiseless) run; the model's imagined runs
are the same call with ``noise=`` and ``rng=``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
import pymunk
from pymunk._chipmunk import ffi as _ffi
from pymunk._chipmunk import lib as _cp

from game.contacts import RunState
from game.goals import distance_functions
from game.legality import check_placement
from game.level import Level
from game.noise import NO_NOISE, NoiseParams, perturb_positions, truncated_normal
from game.original_contacts._native import step_space
from game.settings import DEFAULT, WorldSettings
from game.world import World, body_pose, build_world


class Outcome(StrEnum):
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


_BASELINES: dict[tuple[str, WorldSettings], float] = {}


def no_action_distance(level: Level, settings: WorldSettings = DEFAULT) -> float:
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
    settings: WorldSettings = DEFAULT,
    noise: NoiseParams = NO_NOISE,
    rng: np.random.Generator | None = None,
    record_every: int = 1,
    check_legality: bool = True,
    stop_at_rest: float = 0.0,
) -> Result:
    """Simulate ``placement`` (or no action when None) on ``level``.

    record_every: keep the trajectory every n-th frame (1 = every 0.1 s frame; 0 = no trajectory).
    An illegal placement returns ``Outcome.ILLEGAL`` with a reason; nothing is simulated.
    Noisy runs need ``rng``; the same level, placement, settings, noise and generator state give
    bit-identical results. ``check_legality=False`` simulates whatever the placement overlaps (for
    replaying recorded placements that the browser accepted, e.g. exact touching ties).
    ``stop_at_rest`` ends the run early (not solved) once every dynamic body has been still for this
    many seconds of game time with no goal timer running (0 = never; authoritative runs never do):
    a cheap shortcut for the model's imagined rollouts, as a scene at rest stays at rest. When the
    settings let bodies sleep, a sleeping body counts as still, and the run ends at once when every
    dynamic body sleeps with no goal timer running (a sleeping body keeps its contacts, so one asleep
    inside a goal region keeps its timer).

    Raises ``game.errors.SimulationError`` when the run fails inside the engine (a collision callback
    raised, or the compiled original contacts reported an error): such a run has no outcome.
    """
    if noise.any and rng is None:
        raise ValueError("a noisy simulation needs rng=numpy.random.Generator")
    if placement is not None and check_legality:
        legality = check_placement(level, placement.tool, placement.x, placement.y)
        if not legality.legal:
            return Result(Outcome.ILLEGAL, reason=legality.reason)
    baseline = no_action_distance(level, settings)
    return _run(level, placement, settings, noise, rng, record_every, baseline, stop_at_rest)


# Below these speeds (units/s, rad/s) a body counts as still for ``stop_at_rest``.
REST_SPEED = 0.5
REST_SPIN = 0.02


def _still(bodies: list[pymunk.Body], sleeping: bool = False) -> bool:
    """Whether no body moves. A body found moving is moved to the front of ``bodies``: it is most
    likely still moving next frame, so a busy scene costs one velocity read per frame, not one per body.
    With ``sleeping`` a sleeping body counts as still: Chipmunk keeps a sleeping body's last
    (small) velocity but does not move it."""
    for i, b in enumerate(bodies):
        h = b._body  # Chipmunk's getters directly: this runs every frame of every imagined rollout
        v = _cp.cpBodyGetVelocity(h)
        if abs(v.x) > REST_SPEED or abs(v.y) > REST_SPEED or abs(_cp.cpBodyGetAngularVelocity(h)) > REST_SPIN:
            if sleeping and _cp.cpBodyIsSleeping(h):
                continue
            if i:
                bodies.insert(0, bodies.pop(i))
            return False
    return True


def _asleep(bodies: list[pymunk.Body]) -> bool:
    """Whether every body sleeps; an awake one is moved to the front, as in ``_still``."""
    for i, b in enumerate(bodies):
        if not b.is_sleeping:
            if i:
                bodies.insert(0, bodies.pop(i))
            return False
    return True


def frame_stepper(space: pymunk.Space, dt: float, n: int) -> Callable[[], None]:
    """A no-argument function doing one frame, ``n`` physics steps of ``dt``, on ``space``.

    Space.step's Python bookkeeping (deferred adds and removes, post-step callbacks) is unused here:
    the steps are Chipmunk's own, called from C in one go, with the same results. The very first
    step goes through pymunk, which validates the bodies' mass and moment."""
    address = int(_ffi.cast("uintptr_t", space._space))
    first = [True]

    def step_frame() -> None:
        if first[0]:
            first[0] = False
            space.step(dt)
            step_space(address, dt, n - 1)
        else:
            step_space(address, dt, n)
    return step_frame


def _build(level: Level, placement: Placement | None, settings: WorldSettings, noise: NoiseParams,
           rng: np.random.Generator | None) -> World:
    gravity_factor = 1.0
    if noise.gravity > 0 and rng is not None:
        gravity_factor = truncated_normal(rng, 1.0, noise.gravity, 0.0)
    tool = None if placement is None else (placement.tool, float(placement.x), float(placement.y))
    world = build_world(level, settings, gravity_factor, tool=tool)
    if noise.position > 0 and rng is not None:
        perturb_positions(world, noise.position, rng)
    return world


def _run(
    level: Level,
    placement: Placement | None,
    settings: WorldSettings,
    noise: NoiseParams,
    rng: np.random.Generator | None,
    record_every: int,
    baseline: float | None,
    stop_at_rest: float = 0.0,
) -> Result:
    world = _build(level, placement, settings, noise, rng)
    # bodies moved by position noise are re-indexed on the first step in the original too, so
    # none of their contacts is late
    late = settings.late_static_contacts and not (noise.position > 0 and rng is not None)
    run = RunState(level, world, noise, rng, late_contacts=late,
                   original_narrow_phase=settings.original_narrow_phase, substep=settings.substep)
    dt = settings.substep
    n_sub = settings.steps_per_frame
    frame = settings.frame
    max_time = settings.max_time
    stop_on_success = settings.stop_on_success
    tracker = run.tracker
    dist_funcs = distance_functions(level, world)
    dmin = {name: f() for name, f in dist_funcs}
    names = list(world.dynamic)
    bodies = [world.bodies[n] for n in names]
    times: list[float] = []
    poses: dict[str, list[tuple[float, float, float]]] = {n: [] for n in names}
    tracks = [(poses[n], b) for n, b in zip(names, bodies, strict=True)]
    movers = list(bodies)  # reordered by _still and _asleep
    sleeping = math.isfinite(settings.sleep_time_threshold)

    def record(t: float) -> None:
        times.append(t)
        for track, b in tracks:
            track.append(body_pose(b))

    if record_every:
        record(0.0)
    t = 0.0
    k = 0
    success_time: float | None = None
    still_since: float | None = None
    step_frame = frame_stepper(world.space, dt, n_sub)
    while True:
        run.time += frame  # the original advances its clock before the frame's physics
        step_frame()
        run.check()
        if run.late:
            run.settle_late_contacts()
        t += frame
        k += 1
        for name, f in dist_funcs:
            d = f()
            if d < dmin[name]:
                dmin[name] = d
        if success_time is None and tracker.met(run.time):
            success_time = t
        if record_every and (k % record_every == 0 or success_time is not None):
            record(t)
        if (success_time is not None and stop_on_success) or t >= max_time:
            break
        if stop_at_rest > 0:
            if _still(movers, sleeping) and tracker.time_in(run.time) < 0:
                if sleeping and _asleep(movers):
                    break  # nothing outside a closed scene wakes a sleeping body: it cannot change any more
                still_since = t if still_since is None else still_since
                if t - still_since >= stop_at_rest - 1e-9:
                    break
            else:
                still_since = None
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
