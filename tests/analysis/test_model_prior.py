"""The object-based and uniform priors: legality, redraws, where samples fall."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.special import ndtr

from analysis.model.likelihood import legal_grid, prior_log_likelihoods
from analysis.model.params import ModelParams, PriorShape
from analysis.model.prior import NoLegalPlacement, ObjectPrior, UniformPrior, model_prior, tool_areas
from analysis.model.prior_density import object_densities, object_densities_on_grid
from analysis.model.scene_boxes import SUPPORT_STEP, support_heights
from game import check_placement
from tests.analysis.model_helpers import boxed_level, bridge_level, full_level, one_blas_thread, push_level


def _nearest_object_distance(prior: ObjectPrior | UniformPrior, samples: np.ndarray) -> np.ndarray:
    boxes = ObjectPrior(prior.level, PriorShape(1.0, 1.0)).boxes
    centres = np.column_stack([(boxes[:, 0] + boxes[:, 1]) / 2, (boxes[:, 2] + boxes[:, 3]) / 2])
    d = np.linalg.norm(samples[:, None, 1:] - centres[None, :, :], axis=2)
    return np.asarray(d.min(axis=1))


def test_object_prior_boxes_are_the_movable_objects() -> None:
    prior = ObjectPrior(push_level(ball_x=240.0), PriorShape(20.0, 20.0))
    # the ball's and the block's bounding boxes; static objects and the goal are not candidates
    assert prior.boxes.tolist() == [[225.0, 255.0, 251.0, 281.0], [470.0, 500.0, 250.0, 290.0]]


def test_object_prior_reaches_above_and_below_an_object_as_its_spread_says() -> None:
    # sigma_y 150: drops from high above the ball and supports far below it are within reach;
    # sigma_x 10 keeps the clicks over the objects' width
    prior = ObjectPrior(push_level(block=False), PriorShape(10.0, 150.0))
    xy = prior.sample_raw(4000, np.random.default_rng(2))[:, 1:]
    assert np.mean(xy[:, 1] > 281 + 150) > 0.1 and np.mean(xy[:, 1] < 251 - 150) > 0.1
    assert np.mean(np.abs(xy[:, 0] - 240) < 15 + 25) > 0.9


def test_uniform_share_of_the_object_prior() -> None:
    prior = ObjectPrior(push_level(block=False), PriorShape(5.0, 5.0, uniform=0.3))
    xy = prior.sample_raw(4000, np.random.default_rng(3))[:, 1:]
    far = np.hypot(xy[:, 0] - 240, xy[:, 1] - 266) > 60
    # a uniform click lands within 60 units of the ball with probability pi 60^2 / 600^2 ~ 3 %
    assert 0.3 * 0.9 < far.mean() < 0.3 + 0.02  # 0.29 expected; 4000 samples: +-0.007
    with pytest.raises(ValueError, match="uniform weight"):
        ObjectPrior(push_level(), PriorShape(5.0, 5.0, uniform=1.0))


CELL = 10.0  # the density tests' grid: 60 x 60 cells over the 600 x 600 scene
CENTRES = np.array([(x, y) for x in np.arange(5, 600, CELL) for y in np.arange(5, 600, CELL)])


def _assert_density_matches_samples(dens: np.ndarray, xy: np.ndarray) -> None:
    """The density at CENTRES integrates to about 1 over the scene and predicts where ``xy`` fell."""
    # all of the uniform share and nearly all of the objects' share lie inside the scene
    assert 0.97 < dens.sum() * CELL**2 <= 1.0 + 1e-6
    cells = (np.clip(xy[:, 0] // CELL, 0, 59) * 60 + np.clip(xy[:, 1] // CELL, 0, 59)).astype(int)
    inside = (xy[:, 0] > 0) & (xy[:, 0] < 600) & (xy[:, 1] > 0) & (xy[:, 1] < 600)
    counts = np.bincount(cells[inside], minlength=3600).reshape(60, 60)
    expected = (dens * CELL**2 * len(xy)).reshape(60, 60)
    # compare on 60 x 60-unit blocks: sampling noise is a few per cent there
    block_counts = counts.reshape(10, 6, 10, 6).sum(axis=(1, 3))
    block_expected = expected.reshape(10, 6, 10, 6).sum(axis=(1, 3))
    busy = block_expected > 200
    assert busy.sum() >= 10
    assert np.allclose(block_counts[busy], block_expected[busy], rtol=0.15)


def test_object_prior_density_matches_its_samples() -> None:
    prior = ObjectPrior(push_level(), PriorShape(30.0, 80.0, uniform=0.1))
    xy = prior.sample_raw(20000, np.random.default_rng(4))[:, 1:]
    _assert_density_matches_samples(prior.density(CENTRES), xy)


def _separation(tool_box: np.ndarray, xy: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Chebyshev separation of each placed tool's box from ``box``: 0 touching, < 0 overlapping."""
    left, right, bottom, top = box
    sep_x = np.maximum(left - (xy[:, 0] + tool_box[1]), (xy[:, 0] + tool_box[0]) - right)
    sep_y = np.maximum(bottom - (xy[:, 1] + tool_box[3]), (xy[:, 1] + tool_box[2]) - top)
    return np.asarray(np.maximum(sep_x, sep_y))


def test_contact_share_puts_the_tool_against_an_object() -> None:
    level = push_level(block=False)
    touching, apart = (ObjectPrior(level, PriorShape(30.0, 30.0, contact=c, sigma_contact=2.0)) for c in (0.9, 0.0))
    rng = np.random.default_rng(6)
    for prior, low, high in ((touching, 0.85, 1.0), (apart, 0.0, 0.3)):
        raw = prior.sample_raw(3000, rng)
        tools = raw[:, 0].astype(int)
        sep = np.concatenate([_separation(prior.tool_boxes[t], raw[tools == t, 1:], prior.boxes[0]) for t in range(3)])
        assert low <= np.mean(np.abs(sep) < 6.0) <= high  # within 3 sigma_contact of touching the ball
    # under, on top of, left of and right of the ball, about a quarter each
    raw = touching.sample_raw(4000, rng)
    left, right, bottom, top = touching.boxes[0]
    below = np.mean(raw[:, 2] < bottom - 10)
    assert 0.15 < below < 0.35
    with pytest.raises(ValueError, match="contact weight"):
        ObjectPrior(level, PriorShape(5.0, 5.0, uniform=0.5, contact=0.5))


def test_contact_density_matches_its_samples_for_each_tool() -> None:
    prior = ObjectPrior(push_level(), PriorShape(30.0, 80.0, uniform=0.1, contact=0.4, sigma_contact=10.0))
    rng = np.random.default_rng(8)
    for tool in range(3):
        _assert_density_matches_samples(prior.density(CENTRES, tool), prior._positions(np.full(20000, tool), rng))


def test_edge_density_matches_its_samples_and_puts_clicks_at_the_ends() -> None:
    level = push_level()
    prior = ObjectPrior(level, PriorShape(8.0, 40.0, uniform=0.05, contact=0.1, sigma_contact=10.0, edge=0.8))
    rng = np.random.default_rng(12)
    _assert_density_matches_samples(prior.density(CENTRES, 1), prior._positions(np.full(20000, 1), rng))
    # with a narrow spread, an object's ends hold more clicks than its middle, unlike the prior without ends
    left, right, bottom, top = prior.boxes[0]
    mid, end = np.array([[(left + right) / 2, (bottom + top) / 2]]), np.array([[left, (bottom + top) / 2]])
    ends, flat = (ObjectPrior(level, PriorShape(2.0, 40.0, edge=e)) for e in (0.8, 0.0))
    assert ends.density(end, 1)[0] > 4 * ends.density(mid, 1)[0]
    assert flat.density(end, 1)[0] < flat.density(mid, 1)[0]
    with pytest.raises(ValueError, match="edge share"):
        ObjectPrior(level, PriorShape(5.0, 5.0, edge=1.5))


def test_top_share_drops_the_tool_from_the_top_of_the_scene_above_an_object() -> None:
    level = push_level(block=False)
    dropping = ObjectPrior(level, PriorShape(5.0, 40.0, top=0.9, sigma_top=4.0))
    rng = np.random.default_rng(21)
    raw = dropping.sample_raw(4000, rng)
    highest = dropping.height - dropping.tool_boxes[raw[:, 0].astype(int), 3]
    below_top = highest - raw[:, 2]
    assert np.all(below_top >= 0)  # never above where the tool still fits
    near_top = below_top < 12.0  # within 3 sigma_top
    assert 0.85 < near_top.mean() < 0.95  # the top share, plus the few column clicks that land there
    left, right = dropping.boxes[0, :2]
    x = raw[near_top, 1]
    assert np.mean((x > left - 15) & (x < right + 15)) > 0.95  # over the ball, as its x spread says
    without = ObjectPrior(level, PriorShape(5.0, 40.0))
    raw = without.sample_raw(4000, rng)
    assert np.mean(without.height - without.tool_boxes[raw[:, 0].astype(int), 3] - raw[:, 2] < 12.0) < 0.02
    with pytest.raises(ValueError, match="top weight"):
        ObjectPrior(level, PriorShape(5.0, 5.0, uniform=0.3, contact=0.3, top=0.4))
    with pytest.raises(ValueError, match="sigma_top"):
        ObjectPrior(level, PriorShape(5.0, 5.0, top=0.2, sigma_top=0.0))


def test_top_density_matches_its_samples_for_each_tool() -> None:
    # the drops pile up against the highest click that fits, so integrate on a 2-unit grid, not CELL
    prior = ObjectPrior(
        push_level(), PriorShape(20.0, 60.0, uniform=0.1, contact=0.1, edge=0.5, top=0.3, sigma_top=15.0)
    )
    rng = np.random.default_rng(22)
    fine = np.array([(x, y) for x in np.arange(1, 600, 2.0) for y in np.arange(1, 600, 2.0)])
    for tool in range(3):
        dens = prior.density(fine, tool)
        assert 0.97 < dens.sum() * 4.0 <= 1.0 + 1e-6
        expected = (dens * 4.0).reshape(10, 30, 10, 30).sum(axis=(1, 3)) * 20000
        xy = prior._positions(np.full(20000, tool), rng)
        inside = (xy[:, 0] > 0) & (xy[:, 0] < 600) & (xy[:, 1] > 0) & (xy[:, 1] < 600)
        blocks = (xy[inside] // 60).astype(int)
        counts = np.bincount(blocks[:, 0] * 10 + blocks[:, 1], minlength=100).reshape(10, 10)
        busy = expected > 400  # sampling noise is at most 5 % there
        assert busy.sum() >= 8 and expected[:, 9].sum() > 0.3 * 20000  # the top row (y 540-600) holds the drops
        assert np.allclose(counts[busy], expected[busy], rtol=0.15)


def test_density_on_a_grid_is_the_mean_density_over_each_cell() -> None:
    # the fit scores the prior on the legality grid through the x-by-y product form of cell means:
    # for every tool, with every share on, they are the means of the density at points in the cell
    prior = ObjectPrior(
        bridge_level(), PriorShape(20.0, 60.0, uniform=0.1, contact=0.2, edge=0.5, top=0.2, sigma_top=15.0, support=0.2)
    )
    xs, ys = np.arange(5, 600, CELL), np.arange(5, 600, CELL)
    shares = dict(contact=0.2, sigma_contact=15.0, edge=0.5, top=0.2, sigma_top=15.0, support=0.2, sigma_support=3.0)
    assert prior.supports is not None
    scene = (600.0, 600.0)
    grid = object_densities_on_grid(
        xs, ys, prior.boxes, PriorShape(*prior.sigma, 0.1, **shares), scene, prior.tool_boxes, prior.supports
    )
    assert grid.shape == (3, len(xs), len(ys))
    # 10 x 40 points per 10-unit cell (the rests are constant across a 2-unit column, so x at its centre)
    sub_x = (np.arange(0, 600, 2.0) + 1.0)[:, None] + np.array([-0.5, 0.5])[None, :]
    sub_y = np.arange(0.125, 600, 0.25)
    for tool in (0, 1):
        pts = np.column_stack([np.repeat(sub_x.ravel(), len(sub_y)), np.tile(sub_y, sub_x.size)])
        means = prior.density(pts, tool).reshape(60, 10, 60, 40).mean(axis=(1, 3))
        assert np.allclose(grid[tool], means, rtol=0.05, atol=1e-9)
    assert not np.allclose(grid[0], grid[1])  # the tools' boxes differ, so their contact and top terms do
    # with spreads far narrower than a cell, the cell means still hold the prior's mass; the values at
    # the cell centres do not
    sharp = dict(shares, sigma_top=0.5, sigma_support=0.5, sigma_contact=1.0)
    grid = object_densities_on_grid(
        xs, ys, prior.boxes, PriorShape(*prior.sigma, 0.1, **sharp), scene, prior.tool_boxes, prior.supports
    )
    centres = np.column_stack([np.repeat(xs, len(ys)), np.tile(ys, len(xs))])
    at_centres = object_densities(
        centres, prior.boxes, PriorShape(*prior.sigma, 0.1, **sharp), scene, prior.tool_boxes, prior.supports
    )
    assert np.allclose(grid.reshape(3, -1).sum(axis=1) * CELL**2, 1.0, atol=0.03)
    assert np.abs(at_centres.sum(axis=1) * CELL**2 - 1.0).max() > 0.05


def test_a_tool_let_down_under_an_object_rests_on_what_is_below() -> None:
    level = bridge_level()
    rests = support_heights(level)  # (tools, objects, columns): tools box, bar, wedge; objects Plank, Ball
    assert rests.shape == (3, 2, int(600 / SUPPORT_STEP) + 1)
    box, plank = 0, 0

    def at(x: float) -> float:
        return float(rests[box, plank, int(round(x / SUPPORT_STEP))])

    assert 21.0 <= at(260) < 22.0  # on the floor between the pillars (box bottom 20 below the click)
    assert 80.0 <= at(320) < 81.0  # on the ledge
    assert at(200) == pytest.approx(149.5 - 20.0)  # over a pillar: no room under the plank, the start
    assert 21.0 <= at(560) < 22.0  # beside the bridge: the floor
    # the ball lies on the plank: no room under it either, the start (the tool's top at its bottom)
    ball = 1
    assert float(rests[box, ball, 150]) == pytest.approx(159.5 - 20.0)
    prior = ObjectPrior(level, PriorShape(3.0, 10.0, support=0.9, sigma_support=1.0))
    raw = prior.sample_raw(4000, np.random.default_rng(30))
    # box clicks under the plank clear of the pillars and the ledge (the ball's lie within 276-324)
    between = (raw[:, 0] == box) & (raw[:, 1] > 245) & (raw[:, 1] < 272)
    assert between.sum() > 50
    assert np.mean((raw[between, 2] >= 21.0) & (raw[between, 2] < 26.0)) > 0.85  # at rest on the floor
    with pytest.raises(ValueError, match="support weight"):
        ObjectPrior(level, PriorShape(5.0, 5.0, uniform=0.3, top=0.3, support=0.4))


def test_support_density_matches_its_samples_for_each_tool() -> None:
    prior = ObjectPrior(
        bridge_level(), PriorShape(20.0, 60.0, uniform=0.1, edge=0.3, top=0.1, support=0.5, sigma_support=6.0)
    )
    rng = np.random.default_rng(31)
    for tool in range(3):
        _assert_fine_density_matches_samples(prior, tool, rng)


# the rests change from one support column (2 units) to the next and the clicks pile up just above
# them, so the support share's density is integrated on a fine grid: 1 unit in x, half a unit in y
FINE = np.column_stack([np.repeat(np.arange(0.5, 600, 1.0), 1200), np.tile(np.arange(0.25, 600, 0.5), 600)])


def _assert_fine_density_matches_samples(prior: ObjectPrior, tool: int, rng: np.random.Generator) -> np.ndarray:
    """``tool``'s density on FINE integrates to about 1 and predicts, on 60 x 60-unit blocks, where
    20,000 of its clicks fall; returns the density."""
    dens = prior.density(FINE, tool)
    assert 0.97 < dens.sum() * 0.5 < 1.01
    expected = (dens * 0.5).reshape(10, 60, 10, 120).sum(axis=(1, 3)) * 20000
    xy = prior._positions(np.full(20000, tool), rng)
    inside = (xy[:, 0] > 0) & (xy[:, 0] < 600) & (xy[:, 1] > 0) & (xy[:, 1] < 600)
    blocks = (xy[inside] // 60).astype(int)
    counts = np.bincount(blocks[:, 0] * 10 + blocks[:, 1], minlength=100).reshape(10, 10)
    busy = expected > 400
    assert busy.sum() >= 6
    assert np.allclose(counts[busy], expected[busy], rtol=0.15)
    return np.asarray(dens)


def test_object_prior_samples_are_legal_and_near_objects() -> None:
    level = push_level()
    prior = ObjectPrior(level, PriorShape(20.0, 20.0))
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
    prior_a, prior_b = (
        ObjectPrior(push_level(ball_x=230.0), PriorShape(20, 20)),
        ObjectPrior(push_level(ball_x=400.0), PriorShape(20, 20)),
    )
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
    prior = ObjectPrior(level, PriorShape(5.0, 5.0), max_redraws=20)
    rng = np.random.default_rng(0)
    for _ in range(10):
        tool, x, y = prior.sample(rng)
        assert check_placement(level, prior.tools[int(tool)], x, y).legal


def test_no_legal_placement_is_reported_not_looped_forever() -> None:
    prior = ObjectPrior(full_level(), PriorShape(20.0, 20.0), max_redraws=5)
    prior.uniform_tries = 300
    with pytest.raises(NoLegalPlacement, match="no legal placement"):
        prior.sample(np.random.default_rng(0))


def test_fast_legality_prefilter_agrees_with_the_game() -> None:
    level = push_level()
    prior = UniformPrior(level)
    near = ObjectPrior(level, PriorShape(30.0, 30.0)).sample_raw(400, np.random.default_rng(4))  # many near misses
    candidates = np.vstack([prior.sample_raw(400, np.random.default_rng(3)), near])
    for tool, x, y in candidates:
        expected = check_placement(level, prior.tools[int(tool)], x, y).legal
        assert prior._maybe_legal(int(tool), float(x), float(y)) == expected


def test_tool_size_draws_big_tools_in_proportion_to_their_area() -> None:
    level = push_level()  # box 40 x 40 (area 1600), bar 80 x 12 (960), wedge (400)
    assert tool_areas(level).tolist() == [1600.0, 960.0, 400.0]
    big = ObjectPrior(level, PriorShape(20.0, 20.0, tool_size=1.0))
    assert big.tool_probabilities() == pytest.approx(np.array([1600, 960, 400]) / 2960)
    raw = big.sample_raw(30_000, np.random.default_rng(4))[:, 0].astype(int)
    assert np.bincount(raw, minlength=3) / len(raw) == pytest.approx(big.tool_probabilities(), abs=0.01)
    rng = np.random.default_rng(5)
    legal = np.array([big.sample(rng)[0] for _ in range(600)], dtype=int)  # one tool draw each, kept while redrawn
    assert np.mean(legal == 0) == pytest.approx(0.54, abs=0.06) and np.mean(legal == 2) == pytest.approx(0.135, abs=0.05)
    small = ObjectPrior(level, PriorShape(20.0, 20.0, tool_size=-1.0))
    assert int(np.argmax(small.tool_probabilities())) == 2  # a negative power prefers small tools


def test_tool_size_zero_keeps_the_uniform_tools_and_their_random_stream() -> None:
    # the paper's prior, and every run made before tool_size existed: the same draws, to the bit
    prior = ObjectPrior(push_level(), PriorShape(20.0, 20.0))
    assert prior.tool_probabilities() == pytest.approx([1 / 3] * 3)
    tools = prior.sample_raw(500, np.random.default_rng(9))[:, 0]
    assert tools.tolist() == np.random.default_rng(9).integers(0, 3, size=500).astype(float).tolist()
    first = prior.sample(np.random.default_rng(11))
    assert first[0] == np.random.default_rng(11).integers(0, 3)


def test_object_size_centres_clicks_on_big_objects_in_proportion_to_their_box_area() -> None:
    level = bridge_level()  # the plank's box 200 x 10 (2000 square units), the ball's 30 x 30 (900)
    big = ObjectPrior(level, PriorShape(5.0, 5.0, object_size=1.0))
    assert big.boxes.tolist() == [[200.0, 400.0, 150.0, 160.0], [285.0, 315.0, 160.0, 190.0]]
    assert big.object_chances == pytest.approx([2000 / 2900, 900 / 2900])
    y = big.sample_raw(20_000, np.random.default_rng(3))[:, 2]
    # a click's y: uniform over its object's box (plank 150-160, ball 160-190) plus N(0, 5)
    plank, ball = np.linspace(150, 160, 1001), np.linspace(160, 190, 1001)

    def share_below(v: float) -> float:  # of the clicks, under the chances 2000 : 900
        return float((2000 * ndtr((v - plank) / 5).mean() + 900 * ndtr((v - ball) / 5).mean()) / 2900)

    assert np.mean(y < 157.0) == pytest.approx(share_below(157.0), abs=0.015)  # 0.45; uniform objects: 0.33
    assert np.mean(y > 170.0) == pytest.approx(1 - share_below(170.0), abs=0.015)  # 0.21; uniform: 0.33
    small = ObjectPrior(level, PriorShape(5.0, 5.0, object_size=-1.0))
    assert small.object_chances == pytest.approx([900 / 2900, 2000 / 2900])  # a negative power: small objects
    assert ObjectPrior(level, PriorShape(5.0, 5.0)).object_chances is None  # 0: uniform, the paper's draws


def test_object_size_density_matches_its_samples_with_every_share_on() -> None:
    shape = PriorShape(20.0, 60.0, uniform=0.1, contact=0.1, edge=0.3, top=0.1, support=0.3, sigma_support=6.0)
    prior = ObjectPrior(bridge_level(), replace(shape, object_size=2.0))
    flat = ObjectPrior(bridge_level(), shape)
    rng = np.random.default_rng(37)
    for tool in range(3):
        dens = _assert_fine_density_matches_samples(prior, tool, rng)
        # and it is another density than the uniform objects' (the plank, 2000 square units, draws 0.83)
        assert not np.allclose(dens, flat.density(FINE, tool), rtol=0.05)


def _placements_drawn_by(prior: ObjectPrior, n: int, seed: int) -> list[tuple[str, float, float]]:
    """``n`` legal placements (tool name, x, y) drawn by ``prior``."""
    rng = np.random.default_rng(seed)
    return [(prior.tools[int(t)], float(x), float(y)) for t, x, y in (prior.sample(rng) for _ in range(n))]


def test_first_placement_likelihood_prefers_the_object_size_the_clicks_were_drawn_with() -> None:
    level = bridge_level()
    grid = legal_grid(level, cell=10.0)
    pts = _placements_drawn_by(ObjectPrior(level, PriorShape(15.0, 40.0, uniform=0.1, object_size=2.0)), 300, seed=8)
    ll = {
        s: prior_log_likelihoods(grid, pts, PriorShape(15.0, 40.0, uniform=0.1, object_size=s)).mean()
        for s in (-1.0, 0.0, 2.0)
    }
    assert ll[2.0] > ll[0.0] + 0.05 and ll[0.0] > ll[-1.0]


def test_first_placement_likelihood_counts_the_tool_weights() -> None:
    # on the same grid, a placement's log-likelihood under tool_size differs from the uniform tools'
    # by exactly log(w_tool) + log(3); placements drawn with big tools favoured prefer that prior
    level = push_level()
    grid = legal_grid(level, cell=20.0)
    prior = ObjectPrior(level, PriorShape(20.0, 60.0, uniform=0.1, tool_size=1.0))
    pts = _placements_drawn_by(prior, 150, seed=6)
    shapes = {size: PriorShape(20.0, 60.0, uniform=0.1, tool_size=size) for size in (-1.0, 0.0, 1.0)}
    ll = {size: prior_log_likelihoods(grid, pts, shape) for size, shape in shapes.items()}
    tools = [prior.tools.index(t) for t, _, _ in pts]
    expected = np.log(prior.tool_probabilities()[tools]) + math.log(3)
    assert ll[1.0] - ll[0.0] == pytest.approx(expected)
    assert ll[1.0].mean() > ll[0.0].mean() > ll[-1.0].mean()


def test_unknown_prior_kind() -> None:
    with pytest.raises(ValueError, match="unknown prior 'gaussian'"):
        model_prior(push_level(), "gaussian", ModelParams())


__all__ = ["one_blas_thread"]  # the module-wide fixture from model_helpers


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"prior_uniform": 1.0}, r"uniform weight \(prior_uniform\) must be in \[0, 1\), got 1.0"),
        ({"prior_uniform": 0.5, "prior_contact": 0.5}, r"contact weight \(prior_contact\)"),
        ({"prior_uniform": 0.3, "prior_contact": 0.3, "prior_top": 0.4}, r"top weight \(prior_top\)"),
        ({"prior_top": -0.1}, r"top weight \(prior_top\) must be >= 0"),
        ({"prior_edge": 1.5}, r"edge share \(prior_edge\) must be in \[0, 1\], got 1.5"),
        ({"sigma_top": 0.0}, "sigma_top must be a finite number > 0, got 0.0"),
        ({"sigma_contact": float("nan")}, "sigma_contact must be a finite number > 0"),
        ({"tool_size": float("inf")}, "tool_size must be a finite number, got inf"),
        ({"object_size": float("nan")}, "object_size must be a finite number, got nan"),
    ],
)
def test_model_parameters_and_the_prior_refuse_the_same_bad_shares(changes: dict[str, float], message: str) -> None:
    # one check serves both: the parameters a run is given, and a prior built by hand
    with pytest.raises(ValueError, match=message):
        ModelParams().with_(**changes)
    p = {"prior_uniform": 0.0, "prior_contact": 0.0, "prior_edge": 0.0, "prior_top": 0.0, "tool_size": 0.0}
    p |= {"object_size": 0.0}
    p |= {"sigma_contact": 15.0, "sigma_top": 10.0} | changes
    with pytest.raises(ValueError, match=message):
        ObjectPrior(
            push_level(),
            PriorShape(
                20.0,
                20.0,
                uniform=p["prior_uniform"],
                contact=p["prior_contact"],
                edge=p["prior_edge"],
                top=p["prior_top"],
                sigma_contact=p["sigma_contact"],
                sigma_top=p["sigma_top"],
                tool_size=p["tool_size"],
                object_size=p["object_size"],
            ),
        )
