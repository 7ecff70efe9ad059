"""The collision callbacks of one run: goal timers, collision noise and the original's late contacts.

``RunState`` holds a run's mutable state (game clock, goal tracker, noise generator) and installs
only the callbacks the run needs, because every Python callback costs time on every contact.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pymunk
from pymunk._chipmunk import ffi as _ffi
from pymunk._chipmunk import lib as _lib

from game.errors import SimulationError
from game.goals import make_tracker
from game.late_contacts import missing_static_pairs
from game.level import Level
from game.noise import NoiseParams, truncated_normal
from game.original_contacts import OriginalContacts
from game.world import PLACED, SENSOR, SOLID, World

Callback = Callable[[pymunk.Arbiter, pymunk.Space, Any], None]


class RunState:
    """One run's clock, goal tracker and noise source, shared with the collision callbacks.

    pymunk prints and ignores an exception raised in a callback; every callback here is guarded
    instead: the first exception is kept, and ``check()`` (called after every frame) raises it as a
    ``SimulationError``, so a run whose callbacks failed never produces an outcome. An exception while
    setting the run up (the original contacts' shapes, the late contacts) is raised as a
    ``SimulationError`` at once."""

    def __init__(self, level: Level, world: World, noise: NoiseParams, rng: np.random.Generator | None,
                 late_contacts: bool = True, original_narrow_phase: bool = True, substep: float = 0.01):
        self.level = level
        self.world = world
        self.time = 0.0
        self.tracker = make_tracker(level.goal)
        self.noise = noise
        self.rng = rng if noise.collision else None
        self.error: BaseException | None = None
        try:
            self._set_up(late_contacts, original_narrow_phase, substep)
        except Exception as exc:  # a bug or a shape the engine cannot take: the run fails, with the cause chained
            raise SimulationError(f"level {level.id!r}: the engine could not be set up for this run ({exc!r}); "
                                  "nothing was simulated") from exc

    def _set_up(self, late_contacts: bool, original_narrow_phase: bool, substep: float) -> None:
        """Install the run's collision callbacks, late contacts and (``original_narrow_phase``) original contacts."""
        level, world = self.level, self.world
        space = world.space
        guard = self._guarded
        if self.tracker.uses_regions:
            for a in (SOLID, PLACED):
                space.on_collision(a, SENSOR, begin=guard(self._region_begin), separate=guard(self._region_separate))
        self.touch = not self.tracker.uses_regions
        if self.touch or self.rng is not None:
            separate = guard(self._solid_separate) if self.touch else None
            for a in (SOLID, PLACED):
                space.on_collision(a, SOLID, begin=guard(self._solid_begin), separate=separate)
        # (body, static shape) contacts the original engine does not see until the body moves
        self.late: dict[str, set[pymunk.Shape]] = missing_static_pairs(level, world) if late_contacts else {}
        self._start = {n: (world.bodies[n].position, world.bodies[n].angle) for n in self.late}
        self._held: set[tuple[pymunk.Shape, pymunk.Shape]] = set()
        self._narrow: OriginalContacts | None = None
        if original_narrow_phase:
            self._narrow = OriginalContacts(world, level, substep)
            self._narrow.install([(SOLID, SOLID), (PLACED, SOLID)])
            if self.late:  # kept by the compiled pre-solve, which calls Python only when a held pair begins
                begins = guard(self._held_begins) if self.touch or self.rng is not None else None
                self._narrow.hold_late({world.bodies[n]: shapes for n, shapes in self.late.items()}, begins)
        elif self.late:
            space.on_collision(SOLID, SOLID, pre_solve=guard(self._late_pre_solve))

    def _guarded(self, callback: Callback) -> Callback:
        @functools.wraps(callback)
        def guarded(arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
            try:
                callback(arb, space, data)
            except Exception as exc:  # kept and raised by check(): pymunk would print and ignore it
                if self.error is None:
                    self.error = exc
        return guarded

    def check(self) -> None:
        """Raise ``SimulationError`` if a callback or the compiled contacts failed so far."""
        if self.error is not None:
            raise SimulationError(f"a collision callback failed: {self.error!r}") from self.error
        if self._narrow is not None:
            self._narrow.check()

    # --- goal regions ----------------------------------------------------------------------
    def centre_inside(self, obj: str, region: str) -> bool:
        shape = self.world.regions[region]
        return bool(shape.point_query(self.world.position(obj)).distance < 0)

    def _region_begin(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        a, b = arb.shapes
        self.tracker.entered(self.world.owner[a], self.world.owner[b], self.time)

    def _region_separate(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        a, b = arb.shapes
        if a in self.world.owner and b in self.world.owner:
            self.tracker.left(self.world.owner[a], self.world.owner[b], self.centre_inside)

    # --- solid contacts --------------------------------------------------------------------
    def _solid_begin(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        if self.late and self._is_late(arb):
            return  # begins when the original first sees it (see _late_pre_solve)
        self._contact_begins(arb)

    def _contact_begins(self, arb: pymunk.Arbiter) -> None:
        if self.touch:
            a, b = arb.shapes
            self.tracker.entered(self.world.owner[a], self.world.owner[b], self.time)
        if self.rng is not None:
            perturb_contact(arb, self.noise, self.rng, self._narrow)

    def _solid_separate(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        a, b = arb.shapes
        if self._narrow is not None:
            if self._narrow.release_held(a, b):
                return  # never began as far as the original is concerned
        elif (a, b) in self._held or (b, a) in self._held:
            self._held.discard((a, b))
            self._held.discard((b, a))
            return
        if a in self.world.owner and b in self.world.owner:
            self.tracker.left(self.world.owner[a], self.world.owner[b], self.centre_inside)

    # --- the original's late contacts (game.late_contacts) --------------------------------
    # With the original's narrow phase the compiled pre-solve keeps them (OriginalContacts.hold_late);
    # with Chipmunk 7's contacts, the Python pre-solve below.
    def _unmoved(self, name: str) -> bool:
        body = self.world.bodies[name]
        p0, a0 = self._start[name]
        return body.position == p0 and body.angle == a0

    def _is_late(self, arb: pymunk.Arbiter) -> bool:
        if self._narrow is not None:
            return self._narrow.is_late(arb)
        a, b = arb.shapes
        for dyn, other in ((a, b), (b, a)):
            name = self.world.owner.get(dyn)
            if name in self.late and other in self.late[name] and self._unmoved(name):
                return True
        return False

    def _late_pre_solve(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        a, b = arb.shapes
        if self._is_late(arb):
            arb.process_collision = False
            self._held.add((a, b))
            return
        if (a, b) in self._held:
            self._held.discard((a, b))
            arb.process_collision = True
            self._contact_begins(arb)

    def _held_begins(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        self._contact_begins(arb)

    def settle_late_contacts(self) -> None:
        """After a frame: forget bodies that have moved; drop the pre-solve callback once none is left."""
        if not self.late:
            return
        if self._narrow is not None:
            if not self._narrow.settle_late():
                self.late = {}
            return
        for name in [n for n in self.late if not self._unmoved(n)]:
            del self.late[name]
        if not self.late and not self._held:
            self.world.space.on_collision(SOLID, SOLID, pre_solve=pymunk.empty_callback)


def set_normal(arb: pymunk.Arbiter, normal: pymunk.Vec2d) -> None:
    """Replace an arbiter's contact normal, keeping its points (pymunk's ContactPointSet setter
    would copy point 0 into every point)."""
    cps = _lib.cpArbiterGetContactPointSet(arb._arbiter)
    cps.normal = (normal.x, normal.y)
    _lib.cpArbiterSetContactPointSet(arb._arbiter, _ffi.addressof(cps))


def perturb_contact(arb: pymunk.Arbiter, noise: NoiseParams, rng: np.random.Generator,
                    narrow: OriginalContacts | None = None) -> None:
    """Noise on a new contact: restitution += TruncNormal(0, sd, lower=-e); normal rotated.

    With the original's narrow phase the rotation is handed to it, as it replaces the normal."""
    h = arb._arbiter  # Chipmunk's accessors directly (what pymunk's properties call): once per new contact
    if noise.collision_elasticity > 0:
        e = _lib.cpArbiterGetRestitution(h)
        _lib.cpArbiterSetRestitution(h, e + truncated_normal(rng, 0.0, noise.collision_elasticity, -e))
    if noise.collision_direction > 0:
        angle = float(rng.normal(0.0, noise.collision_direction)) % (2 * math.pi)
        if narrow is not None:
            narrow.rotate_next(arb, angle)
        else:
            n = _lib.cpArbiterGetNormal(h)
            set_normal(arb, pymunk.Vec2d(n.x, n.y).rotated(angle))
