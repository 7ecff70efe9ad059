"""One run's original contacts: the compiled engine, installed into a built world's space."""

from __future__ import annotations

from typing import Any

import pymunk
from pymunk._chipmunk import ffi, lib

from game.errors import SimulationError
from game.level import Level
from game.original_contacts import _native
from game.original_contacts.shapes import add_shapes
from game.world import World

SPATIAL_HASH_CELL, SPATIAL_HASH_CELLS = 150.0, 31  # cell size (world units) and table size: a small
# table is much cheaper to re-hash every step (any size finds the same pairs; Chipmunk's order of them, which
# the collision noise follows, changes with it)
DETECTION_MARGIN = 1e-9  # world units; only decides which pairs Chipmunk 7 hands to the engine


class OriginalContacts:
    """chipmunk-js's arbiters for one world's space (see the package docstring).

    ``install(handler_types)`` points the collision handlers of those type pairs at the compiled
    pre-solve; ``__call__`` is the same pre-solve for a Python callback that decides first (the late
    contacts at the start). ``check()`` raises ``SimulationError`` once the engine has failed."""

    def __init__(self, world: World, level: Level | None = None, substep: float = 0.01, perturbed: bool = False):
        space = world.space
        self.space = space
        # pairs exactly touching in the original can be a rounding error apart in vtlab's geometry: the
        # engine gives every solid polygon a hair of radius (margin) so that Chipmunk 7 looks at them too
        self.engine = _native.Engine(dt=substep, slop=space.collision_slop,
                                     bias_coef=1 - space.collision_bias ** substep,  # as both engines compute it
                                     persistence=int(space.collision_persistence), margin=DETECTION_MARGIN)
        add_shapes(self.engine, level, world, perturbed)  # in the original's order, which decides the late pairs
        # Chipmunk 7's tree caches pairs and misses some that the original reports (a ball resting
        # on a lever at the start); its spatial hash tests every overlapping pair every step, and
        # its order no longer matters, as the arbiters are put into the original's order
        space.use_spatial_hash(SPATIAL_HASH_CELL, SPATIAL_HASH_CELLS)
        # the C callbacks find the engine through the space; the space keeps the engine alive
        lib.cpSpaceSetUserData(space._space, ffi.cast("void *", self.engine.address))
        space._vtlab_original_contacts = self  # type: ignore[attr-defined]
        # the hooks run once per step on a body of their own, which never sleeps (a constraint on a
        # sleeping body is not stepped) and touches nothing: zero stiffness and damping
        self.hook_body = pymunk.Body(1.0, 1.0)
        self.hook = pymunk.DampedRotarySpring(space.static_body, self.hook_body, 0.0, 0.0, 0.0)
        space.add(self.hook_body, self.hook)
        handle = self.hook._constraint
        lib.cpConstraintSetPreSolveFunc(handle, ffi.cast("cpConstraintPreSolveFunc", _native.HOOK_PRE_SOLVE))
        lib.cpConstraintSetPostSolveFunc(handle, ffi.cast("cpConstraintPostSolveFunc", _native.HOOK_POST_SOLVE))

    def install(self, type_pairs: list[tuple[int, int]]) -> None:
        """Make the compiled pre-solve the pre-solve of these collision type pairs' handlers."""
        for a, b in type_pairs:
            handler = lib.cpSpaceAddCollisionHandler(self.space._space, a, b)
            handler.preSolveFunc = ffi.cast(ffi.typeof(handler.preSolveFunc), _native.COLLISION_PRE_SOLVE)

    def __call__(self, arb: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        self.engine.pre_solve(int(ffi.cast("uintptr_t", arb._arbiter)))

    def rotate_next(self, arb: pymunk.Arbiter, angle: float) -> None:
        """Rotate the normal of this arbiter's contacts by ``angle`` this step (collision noise)."""
        self.engine.rotate_next(int(ffi.cast("uintptr_t", arb._arbiter)), angle)

    def first_pairs(self) -> list[tuple[int, int]]:
        """This step's broad phase now: the pairs the tree reports, as hash ids (for tests)."""
        return self.engine.prepare()

    def check(self) -> None:
        error = self.engine.error
        if error is not None:
            raise SimulationError(f"the original contacts failed: {error}")
