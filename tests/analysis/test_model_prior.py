"""The object-based and uniform priors: legality, redraws, where samples fall."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.model.prior import NoLegalPlacement, ObjectPrior, UniformPrior, make_prior
from game import check_placement
from tests.analysis.model_helpers import boxed_level, full_level, one_blas_thread, push_level


def _nearest_object_distance(prior: ObjectPrior | UniformPrior, samples: np.ndarray) -> np.ndarray:
    centres = ObjectPrior(prior.level, 1.0, 1.0).centres
    d = np.linalg.norm(samples[:, None, 1:] - centres[None, :, :], axis=2)
    return np.asarray(d.min(axis=1))


def test_object_prior_centres_are_the_movable_objects() -> None:
    prior = ObjectPrior(push_level(ball_x=240.0), 20.0, 20.0)
    # the ball's centre and the block's centroid; static objects and the goal are not candidates
    assert prior.centres.tolist() == [[240.0, 266.0], [485.0, 270.0]]


def test_object_prior_samples_are_legal_and_near_objects() -> None:
    level = push_level()
    prior = ObjectPrior(level, 20.0, 20.0)
    rng = np.random.default_rng(1)
    samples = np.array([prior.sample(rng) for _ in range(200)])
    for tool, x, y in samples[:50]:
        assert check_placement(level, prior.tools[int(tool)], x, y).legal
    # a 2-D normal with sigma 20 rarely lands 80 units away; redraws push samples off the objects a little
    assert np.percentile(_nearest_object_distance(prior, samples), 95) < 80
    counts = np.bincount(samples[:, 0].astype(int), minlength=3)
    assert counts.min() > 40  # the tool is uniform over the three (expected 66.7 each)


def test_object_prior_follows_the_objects() -> None:
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    prior_a, prior_b = ObjectPrior(push_level(ball_x=230.0), 20, 20), ObjectPrior(push_level(ball_x=400.0), 20, 20)
    left = np.array([prior_a.sample(rng_a) for _ in range(100)])
    right = np.array([prior_b.sample(rng_b) for _ in range(100)])
    # about half the samples centre on the ball, which moved 170 units right
    assert right[:, 1].mean() - left[:, 1].mean() > 50


def test_uniform_prior_ignores_the_objects() -> None:
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    prior_a, prior_b = UniformPrior(push_level(ball_x=230.0)), UniformPrior(push_level(ball_x=400.0))
    left = np.array([prior_a.sample(rng_a) for _ in range(300)])
    right = np.array([prior_b.sample(rng_b) for _ in range(300)])
    assert abs(right[:, 1].mean() - left[:, 1].mean()) < 30
    # spread over the scene: far more of it lies away from the objects than near them
    assert np.median(_nearest_object_distance(UniformPrior(push_level()), left)) > 100
    assert left[:, 1].min() < 100 and left[:, 1].max() > 500


def test_illegal_object_samples_fall_back_to_uniform_legal() -> None:
    level = boxed_level()
    prior = ObjectPrior(level, 5.0, 5.0, max_redraws=20)
    rng = np.random.default_rng(0)
    for _ in range(10):
        tool, x, y = prior.sample(rng)
        assert check_placement(level, prior.tools[int(tool)], x, y).legal


def test_no_legal_placement_is_reported_not_looped_forever() -> None:
    prior = make_prior(full_level(), "object", 20.0, 20.0, max_redraws=5)
    prior.uniform_tries = 300
    with pytest.raises(NoLegalPlacement, match="no legal placement"):
        prior.sample(np.random.default_rng(0))


def test_fast_legality_prefilter_agrees_with_the_game() -> None:
    level = push_level()
    prior = UniformPrior(level)
    near = ObjectPrior(level, 30.0, 30.0).sample_raw(400, np.random.default_rng(4))  # many near misses
    candidates = np.vstack([prior.sample_raw(400, np.random.default_rng(3)), near])
    for tool, x, y in candidates:
        expected = check_placement(level, prior.tools[int(tool)], x, y).legal
        assert prior._maybe_legal(int(tool), float(x), float(y)) == expected


def test_unknown_prior_kind() -> None:
    with pytest.raises(ValueError, match="unknown prior 'gaussian'"):
        make_prior(push_level(), "gaussian", 1.0, 1.0)


__all__ = ["one_blas_thread"]  # the module-wide fixture from model_helpers
