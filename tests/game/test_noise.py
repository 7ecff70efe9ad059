"""Noise: a frozen value object, randomness only from the passed generator, applied where the original did."""

from __future__ import annotations

import random

import numpy as np
import pymunk
import pytest

from game import MODEL_DEFAULT, NO_NOISE, NoiseParams, Placement, parse_level, simulate
from game.contacts import set_normal
from game.noise import truncated_normal
from tests.game.helpers import table_level

LEVEL = parse_level(table_level())
PUSH = Placement("obj1", 254, 400)


def test_parameters_are_validated_and_frozen() -> None:
    with pytest.raises(ValueError, match="collision_direction"):
        NoiseParams(collision_direction=-0.1)
    with pytest.raises(ValueError):
        NoiseParams(gravity=float("nan"))
    with pytest.raises(AttributeError):
        MODEL_DEFAULT.gravity = 1.0  # type: ignore[misc]
    assert not NO_NOISE.any and MODEL_DEFAULT.collision
    assert NoiseParams(**MODEL_DEFAULT.as_dict()) == MODEL_DEFAULT


def test_randomness_comes_only_from_the_passed_generator() -> None:
    np.random.seed(123)
    random.seed(123)
    global_np, global_py = np.random.get_state()[1].copy(), random.getstate()
    rng = np.random.default_rng(5)
    before = rng.bit_generator.state
    simulate(LEVEL, PUSH, noise=NoiseParams(0.2, 0.2, 0.1, 2.0), rng=rng)
    assert rng.bit_generator.state != before  # the generator was used ...
    assert (np.random.get_state()[1] == global_np).all() and random.getstate() == global_py  # ... nothing else


@pytest.mark.parametrize("noise", [NoiseParams(collision_direction=0.2), NoiseParams(collision_elasticity=0.3),
                                   NoiseParams(gravity=0.2), NoiseParams(position=3.0)])
def test_each_source_changes_the_run(noise: NoiseParams) -> None:
    plain = simulate(LEVEL, PUSH)
    noisy = simulate(LEVEL, PUSH, noise=noise, rng=np.random.default_rng(0))
    assert plain.trajectory is not None and noisy.trajectory is not None
    assert plain.trajectory.poses != noisy.trajectory.poses


def test_zero_noise_with_a_generator_equals_the_authoritative_run() -> None:
    a = simulate(LEVEL, PUSH)
    b = simulate(LEVEL, PUSH, noise=NO_NOISE, rng=np.random.default_rng(0))
    assert a.trajectory is not None and b.trajectory is not None
    assert a.trajectory.poses == b.trajectory.poses


def test_truncated_normal_respects_the_bound() -> None:
    rng = np.random.default_rng(1)
    draws = [truncated_normal(rng, 0.0, 1.0, -0.25) for _ in range(500)]
    assert min(draws) >= -0.25 and max(draws) > 0.5
    assert truncated_normal(rng, 1.0, 0.0, 0.0) == 1.0


def test_rotating_the_normal_keeps_both_contact_points() -> None:
    """pymunk's ContactPointSet setter copies point 0 into every point; set_normal must not."""
    space = pymunk.Space()
    space.gravity = (0, -100)
    floor = pymunk.Poly(space.static_body, [(0, 0), (0, 10), (100, 10), (100, 0)])
    body = pymunk.Body(1, 100)
    body.position = (50, 14.9)
    box = pymunk.Poly.create_box(body, (20, 10))
    space.add(floor, body, box)
    seen: list[tuple[int, list[pymunk.Vec2d], pymunk.Vec2d]] = []

    def pre(arb: pymunk.Arbiter, s: pymunk.Space, d: object) -> None:
        before = [p.point_a for p in arb.contact_point_set.points]
        set_normal(arb, arb.normal.rotated(0.1))
        after = arb.contact_point_set
        seen.append((len(before), [p.point_a for p in after.points], after.normal))
        assert [round(p.x, 6) for p in before] == [round(p.point_a.x, 6) for p in after.points]

    space.on_collision(pre_solve=pre)
    space.step(0.01)
    assert seen and seen[0][0] == 2
