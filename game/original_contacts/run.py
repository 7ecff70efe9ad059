"""One run's original contacts: the compiled engine, installed into a built world's space."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pymunk
from pymunk._chipmunk import ffi, lib

from game.errors import SimulationError
from game.level import Level
from game.original_contacts import _native
from game.original_contacts.shapes import add_shapes
from game.world import World

DETECTION_MARGIN = 1e-9  # world units; only decides which pairs Chipmunk 7 hands to the engine


def _address(cdata: Any) -> int:
    return int(ffi.cast("uintptr_t", cdata))


class OriginalContacts:
    """chipmunk-js's arbiters for one world's space (see the package docstring).

    ``install(handler_types)`` points the collision handlers of those type pairs at the compiled
    pre-solve, which also keeps the original's late contacts (``hold_late``); ``__call__`` is the same
    pre-solve for a Python callback. ``check()`` raises ``SimulationError`` once the engine has failed."""

    def __init__(self, world: World, level: Level | None = None, substep: float = 0.01):
        space = world.space
        self.space = space
        # pairs exactly touching in the original can be a rounding error apart in vtlab's geometry: the
        # engine gives every solid polygon a hair of radius (margin) so that Chipmunk 7 looks at them too
        self.engine = _native.Engine(dt=substep, slop=space.collision_slop,
                                     bias_coef=1 - space.collision_bias ** substep,  # as both engines compute it
                                     persistence=int(space.collision_persistence), margin=DETECTION_MARGIN)
        add_shapes(self.engine, level, world)  # in the original's order, which decides the late pairs
        # Chipmunk 7's own tree finds the candidate pairs (``missed_pairs`` counts any the original collides
        # that it did not hand over). Without sleeping its order does not matter, as the arbiters are put into
        # the original's order; it does decide the order of the collision noise's draws, and what sleeps when
        # the C callbacks find the engine through the space; the space keeps the engine alive
        lib.cpSpaceSetUserData(space._space, ffi.cast("void *", self.engine.address))
        space._vtlab_original_contacts = self  # type: ignore[attr-defined]
        # the hooks run once per step on a body of their own, which never sleeps (a constraint on a
        # sleeping body is not stepped) and touches nothing: a rotary limit without limits, whose
        # impulse is zero and which Chipmunk's solver skips at once in each of its iterations
        self.hook_body = pymunk.Body(1.0, 1.0)
        self.hook = pymunk.RotaryLimitJoint(space.static_body, self.hook_body, -math.inf, math.inf)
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

    def hold_late(self, late: dict[pymunk.Body, set[pymunk.Shape]],
                  begins: Callable[[pymunk.Arbiter, pymunk.Space, Any], None] | None = None) -> None:
        """The original's late contacts (game.late_contacts), kept by the compiled pre-solve: while a body has
        not moved from its pose now, its pairs with those static shapes are ignored and held; a held pair
        begins (``begins(arbiter, space, None)``, as a pymunk callback) when the pre-solve first lets it through."""
        for body, statics in late.items():
            self.engine.add_late(_address(body._body), [_address(s._shape) for s in statics])
        if begins is not None:
            space = self.space

            def held_begins(address: int) -> None:
                begins(pymunk.Arbiter(ffi.cast("cpArbiter *", address), space), space, None)
            self.engine.late_begins = held_begins

    def is_late(self, arb: pymunk.Arbiter) -> bool:
        """Whether this arbiter's pair is a late contact now."""
        return self.engine.is_late(_address(arb._arbiter))

    def release_held(self, a: pymunk.Shape, b: pymunk.Shape) -> bool:
        """Forget a held pair that separates without having begun; whether it was held."""
        return self.engine.release_held(_address(a._shape), _address(b._shape))

    def settle_late(self) -> int:
        """After a frame: forget the late bodies that have moved; how many are still late."""
        return self.engine.settle_late()

    def rotate_next(self, arb: pymunk.Arbiter, angle: float) -> None:
        """Rotate the normal of this arbiter's contacts by ``angle`` this step (collision noise)."""
        self.engine.rotate_next(int(ffi.cast("uintptr_t", arb._arbiter)), angle)

    def first_pairs(self) -> list[tuple[int, int]]:
        """This step's broad phase now: the pairs the tree reports, as hash ids (for tests)."""
        return self.engine.prepare()

    @property
    def missed_pairs(self) -> int:
        """Pair-steps so far that the original collided but Chipmunk 7 did not hand to the pre-solve: zero in a
        run without sleeping (a pair of sleeping bodies is not collided by Chipmunk)."""
        return self.engine.missed_pairs

    def check(self) -> None:
        error = self.engine.error
        if error is not None:
            raise SimulationError(f"the original contacts failed: {error}")
