"""The object prior's density of clicks, in closed form (``analysis.model.prior`` draws them).

``object_density`` is one tool's density at points, ``object_densities`` every tool's, and
``object_densities_on_grid`` every tool's mean over each cell of a grid (what the likelihood's
normalising sums need). The fit and docs/model.md score people's first placements with them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.special import ndtr

from analysis.model.params import PriorShape
from analysis.model.scene_boxes import SUPPORT_STEP, contact_rectangles, support_column


def object_density(
    xy: np.ndarray,
    boxes: np.ndarray,
    shape: PriorShape,
    scene: tuple[float, float],
    tool_box: np.ndarray | None = None,
    supports: np.ndarray | None = None,
) -> np.ndarray:
    """``ObjectPrior``'s click density of one tool (its box ``tool_box``, needed when the contact or top
    share > 0; its rests under the objects ``supports`` (objects, columns), needed when the support share
    > 0) at each (x, y) row, from the objects' boxes (see the module doc)."""
    tools = None if tool_box is None else np.asarray(tool_box, dtype=float).reshape(1, 4)
    rests = None if supports is None else np.asarray(supports, dtype=float)[None]
    return np.asarray(object_densities(xy, boxes, shape, scene, tools, rests)[0])


def object_densities(
    xy: np.ndarray,
    boxes: np.ndarray,
    shape: PriorShape,
    scene: tuple[float, float],
    tool_boxes: np.ndarray | None,
    supports: np.ndarray | None = None,
) -> np.ndarray:
    """``object_density`` of every tool (a row per box of ``tool_boxes``; ``supports`` as
    ``support_heights`` gives them) at each (x, y) row: an array (tools, points)."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    return _densities(xy[:, 0], xy[:, 1], None, boxes, shape, scene, tool_boxes, supports)


def object_densities_on_grid(
    xs: np.ndarray,
    ys: np.ndarray,
    boxes: np.ndarray,
    shape: PriorShape,
    scene: tuple[float, float],
    tool_boxes: np.ndarray | None,
    supports: np.ndarray | None = None,
) -> np.ndarray:
    """``object_densities`` averaged over each cell of the grid of cell centres ``xs`` x ``ys``
    (evenly spaced): an array (tools, len(xs), len(ys)). Averages, not the values at the centres, so
    that the grid's sum is the prior's mass even where a spread is narrower than a cell (drops and
    rests pile up against a line). Every term of the density is a function of x times one of y (the
    support share's, of y less a function of x), so the grid costs one evaluation per row and
    column, not per cell."""
    xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    cell = (_spacing(xs), _spacing(ys))
    return _densities(xs, ys, cell, boxes, shape, scene, tool_boxes, supports)


def _densities(
    x: np.ndarray,
    y: np.ndarray,
    cell: tuple[float, float] | None,
    boxes: np.ndarray,
    shape: PriorShape,
    scene: tuple[float, float],
    tool_boxes: np.ndarray | None,
    supports: np.ndarray | None,
) -> np.ndarray:
    """The object prior's density of each tool, every term written as ``product(f(x), g(y))``:
    elementwise at points (``cell`` None), the outer product of cell averages for a grid of cells
    ``cell`` = (width, height). The clicks around the objects' extents do not depend on the tool, so
    they are computed once; the top, contact and support shares are computed per tool."""
    sigma, uniform, contact, sigma_contact = shape.sigma, shape.uniform, shape.contact, shape.sigma_contact
    edge, top, sigma_top, support, sigma_support = shape.edge, shape.top, shape.sigma_top, shape.support, shape.sigma_support
    product: Callable[[np.ndarray, np.ndarray], np.ndarray] = np.multiply.outer if cell else np.multiply
    ax, ay = (_Axis(cell[0]), _Axis(cell[1])) if cell is not None else (_Axis(0.0), _Axis(0.0))
    n_tools = 1 if tool_boxes is None else len(tool_boxes)
    width, height = scene
    inside = product(((x > 0) & (x < width)).astype(float), ((y > 0) & (y < height)).astype(float)) / (width * height)
    if len(boxes) == 0:  # nothing movable: the object prior draws uniformly
        return np.asarray(np.broadcast_to(inside, (n_tools, *inside.shape)).copy())
    chances = object_chances(boxes, shape.object_size)
    dens = np.zeros_like(inside)
    x_only = np.zeros(len(x))  # the x density of the clicks around the extents, for the top share
    for (left, right, bottom, box_top), chance in zip(boxes, chances, strict=True):
        across = chance * _across(ax, x, left, right, sigma[0], edge)
        dens += product(across, ay.box(y, bottom, box_top, sigma[1]))
        x_only += across
    shared = (1.0 - uniform - contact - top - support) * dens + uniform * inside
    out = np.tile(shared, (n_tools,) + (1,) * shared.ndim)
    if contact <= 0 and top <= 0 and support <= 0:
        return out
    if tool_boxes is None:
        raise ValueError("the contact, top and support shares' densities depend on the tool: give its box")
    if support > 0 and supports is None:
        raise ValueError("the support share's density needs where the tools rest (support_heights)")
    for t, tool_box in enumerate(np.asarray(tool_boxes, dtype=float)):
        if support > 0:
            assert supports is not None
            rests = _rests_density(x, y, cell, boxes, chances, supports[t], sigma[0], edge, sigma_support)
            out[t] += support * rests
        if top > 0:
            highest = height - float(tool_box[3])
            below = ay.half_normal(highest - y, sigma_top)
            out[t] += top * product(x_only, below)
        if contact > 0:
            rectangles = contact_rectangles(boxes, np.broadcast_to(tool_box, boxes.shape))
            touch = np.zeros_like(inside)
            for x_lo, x_hi, y_lo, y_hi, chance in zip(*rectangles, chances, strict=True):
                ends_y = ay.normal(y, y_lo, sigma_contact) + ay.normal(y, y_hi, sigma_contact)
                touch += chance * product(ax.box(x, x_lo, x_hi, sigma_contact), ends_y)
                ends_x = ax.normal(x, x_lo, sigma_contact) + ax.normal(x, x_hi, sigma_contact)
                touch += chance * product(ends_x, ay.box(y, y_lo, y_hi, sigma_contact))
            out[t] += contact / 4 * touch
    return out


def size_weights(areas: np.ndarray, power: float) -> np.ndarray:
    """Chances proportional to ``areas ** power`` (0 = uniform; > 0 prefers the big ones)."""
    logs = power * np.log(np.maximum(np.asarray(areas, dtype=float), 1e-9))
    w = np.exp(logs - logs.max())
    return np.asarray(w / w.sum())


def object_chances(boxes: np.ndarray, object_size: float) -> np.ndarray:
    """The chance that the prior centres a click on each movable object: in proportion to its box's
    area ** ``object_size`` (0 = uniform over the objects, the paper's prior)."""
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    if object_size == 0 or len(boxes) == 0:
        return np.full(len(boxes), 1.0 / max(1, len(boxes)))
    return size_weights((boxes[:, 1] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 2]), object_size)


def _across(axis: _Axis, x: np.ndarray, left: float, right: float, sigma_x: float, edge: float) -> np.ndarray:
    """The x density of the clicks around an object's extent (a share ``edge`` at its ends)."""
    across = axis.box(x, left, right, sigma_x)
    if edge > 0:
        ends = 0.5 * (axis.normal(x, left, sigma_x) + axis.normal(x, right, sigma_x))
        across = (1.0 - edge) * across + edge * ends
    return across


def _rests_density(
    x: np.ndarray,
    y: np.ndarray,
    cell: tuple[float, float] | None,
    boxes: np.ndarray,
    chances: np.ndarray,
    rests: np.ndarray,
    sigma_x: float,
    edge: float,
    sigma_support: float,
) -> np.ndarray:
    """The support share's density (before its weight) of one tool, whose rests under the objects
    are ``rests`` (objects, columns), each object weighted by its chance in ``chances``: x as around
    an object's extent, y a half-normal above the rest at x. On a grid the rests change within a
    cell, so each cell's x is sampled at points a column apart (or closer) and the y factor is its
    exact cell mean."""
    if cell is None:
        out = np.zeros(len(x))
        for o, (left, right, _, _) in enumerate(boxes):
            above = y - rests[o, support_column(x, rests.shape[1])]
            across = chances[o] * _across(_Axis(0.0), x, left, right, sigma_x, edge)
            out += across * _Axis(0.0).half_normal(above, sigma_support)
        return out
    n = max(1, int(np.ceil(2.0 * cell[0] / SUPPORT_STEP)))
    sub = x[:, None] + ((np.arange(n) + 0.5) / n - 0.5)[None, :] * cell[0]  # (cells, n) in x
    edges = np.append(y - cell[1] / 2, y[-1] + cell[1] / 2)  # of the cells in y
    grid = np.zeros((len(x), len(y)))
    for o, (left, right, _, _) in enumerate(boxes):
        across = chances[o] * _across(_Axis(0.0), sub, left, right, sigma_x, edge) / n
        # few distinct rests (a floor, a ledge): the y factor once per rest, as differences of its CDF
        rests_at, which = np.unique(rests[o, support_column(sub, rests.shape[1])], return_inverse=True)
        cdf = 2.0 * ndtr(np.maximum(edges[None, :] - rests_at[:, None], 0.0) / sigma_support) - 1.0
        weights = np.zeros((len(x), len(rests_at)))  # of each distinct rest in each cell's x
        np.add.at(weights, (np.repeat(np.arange(len(x)), n), which.ravel()), across.ravel())
        grid += weights @ (np.diff(cdf, axis=1) / cell[1])
    return grid


class _Axis:
    """The one-dimensional factors of the density along one axis: at points (``width`` 0), or
    averaged over cells of that width centred on the given values (exact: differences of the
    factors' integrals)."""

    def __init__(self, width: float):
        self.h = float(width)

    def normal(self, v: np.ndarray, mean: float, sigma: float) -> np.ndarray:
        """N(mean, sigma)."""
        if self.h == 0:
            return np.asarray(np.exp(-0.5 * ((v - mean) / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi)))
        a, b = (v - self.h / 2 - mean) / sigma, (v + self.h / 2 - mean) / sigma
        return np.asarray((ndtr(b) - ndtr(a)) / self.h)

    def box(self, v: np.ndarray, lo: float, hi: float, sigma: float) -> np.ndarray:
        """U(lo, hi) + N(0, sigma) (a normal when the box is a point)."""
        width = hi - lo
        if width < 1e-9:
            return self.normal(v, lo, sigma)
        if self.h == 0:
            return np.asarray((ndtr((v - lo) / sigma) - ndtr((v - hi) / sigma)) / width)

        def integral(u: np.ndarray) -> np.ndarray:  # of the density from -inf to u
            return np.asarray(sigma * (_ramp((u - lo) / sigma) - _ramp((u - hi) / sigma)) / width)

        return np.asarray((integral(v + self.h / 2) - integral(v - self.h / 2)) / self.h)

    def half_normal(self, d: np.ndarray, sigma: float) -> np.ndarray:
        """|N(0, sigma)| at d (nothing below 0)."""
        if self.h == 0:
            return np.asarray(np.where(d >= 0, 2.0 * self.normal(d, 0.0, sigma), 0.0))

        def cdf(u: np.ndarray) -> np.ndarray:
            return np.asarray(2.0 * ndtr(np.maximum(u, 0.0) / sigma) - 1.0)

        return np.asarray((cdf(d + self.h / 2) - cdf(d - self.h / 2)) / self.h)


def _ramp(z: np.ndarray) -> np.ndarray:
    """The integral of the standard normal CDF from -inf to z."""
    return np.asarray(z * ndtr(z) + np.exp(-0.5 * z**2) / np.sqrt(2 * np.pi))


def _spacing(v: np.ndarray) -> float:
    """The spacing of evenly spaced cell centres (1 for a single one)."""
    if len(v) < 2:
        return 1.0
    steps = np.diff(v)
    if not np.allclose(steps, steps[0]):
        raise ValueError("a density grid's cell centres must be evenly spaced")
    return float(steps[0])
