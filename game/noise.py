"""Noise for the model's imagined rollouts: a small frozen value object and the samplers.

All randomness comes from a ``numpy.random.Generator`` passed in by the caller; nothing here keeps
random state of its own. Collision noise is applied when a contact begins, as in the original
browser engine (its later steps are unperturbed because Chipmunk recomputes restitution and the
normal every step).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from game.world import World


@dataclass(frozen=True)
class NoiseParams:
    """Standard deviations of the noise sources; zero turns a source off.

    collision_direction: rotation of a new contact's normal (radians, wrapped normal).
    collision_elasticity: additive noise on a new contact's restitution (kept >= 0).
    gravity: multiplicative noise on gravity, factor ~ TruncNormal(1, sd, lower 0).
    position: displacement of each dynamic body before the run (units); a displacement that
              changes which objects touch is rejected and redrawn.
    """

    collision_direction: float = 0.0
    collision_elasticity: float = 0.0
    gravity: float = 0.0
    position: float = 0.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"noise {name} must be a finite number >= 0, got {value}")

    @property
    def collision(self) -> bool:
        return self.collision_direction > 0 or self.collision_elasticity > 0

    @property
    def any(self) -> bool:
        return self.collision or self.gravity > 0 or self.position > 0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


NO_NOISE = NoiseParams()
MODEL_DEFAULT = NoiseParams(collision_direction=0.2, collision_elasticity=0.2)


def truncated_normal(rng: np.random.Generator, mean: float, sd: float, lower: float) -> float:
    """One draw of N(mean, sd) truncated below at ``lower``, by rejection (cheap for these tails)."""
    if sd <= 0:
        return max(mean, lower)
    for _ in range(1000):
        x = float(rng.normal(mean, sd))
        if x >= lower:
            return x
    return lower


def perturb_positions(world: World, sd: float, rng: np.random.Generator, tries: int = 20) -> None:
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
