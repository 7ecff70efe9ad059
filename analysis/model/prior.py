"""Where the model looks first: the object-based prior and the uniform prior of the ablations.

Object prior (SSR's "Sample" step): the tool is uniform over the level's three tools; one of the
level's movable objects is picked uniformly, and the click is drawn around that object's *extent*:
``x = U(left, right) + N(0, sigma_x)`` and ``y = U(bottom, top) + N(0, sigma_y)``, the box being the
object's initial bounding box. So the prior covers the object itself, the space above and below it
(drops from high above, supports under its far end) and beside it, the more so the larger the
object. A share ``edge`` of these clicks takes x at the object's left or right end instead
(``x = end + N(0, sigma_x)``): people's placements gather at objects' ends -- a support under the
end of a plank, a weight on the end of a lever, a push at the edge of a tower -- and on wide
objects a uniform x spreads them over the middle. Instead of that, a click may:

- with probability ``contact``, put the chosen tool *against* the object: touching its underside,
  its top, or one of its sides (chosen uniformly), anywhere along that side, with a spread
  ``sigma_contact`` -- a blocker beside a ball, a weight on a lever's end, the tool's own extent
  taken into account;
- with probability ``top``, drop the tool from the top of the scene onto the object: x as around
  its extent, y as high as the tool fits less a half-normal of spread ``sigma_top`` (43 % of
  people's first placements on the 20 original levels are in the top 100 units of the scene, 30 %
  in the top 50);
- with probability ``support``, put the tool *under* the object, resting on whatever is below it:
  x as around its extent, y where the tool, let down from the object's underside, comes to rest
  (``support_heights``) plus a half-normal of spread ``sigma_support`` -- a prop under a bridge's
  plank standing on the floor of the pit, a strut under a table's end, a bar across the gap a
  block would fall through (people place a tool within 5 units of a surface in 32 % of their first
  placements);
- with probability ``uniform``, fall uniformly over the scene (people's first placements are
  broad: 89 % of them lie more than 60 units from every movable object's centre).

The uniform prior draws every click uniformly. Illegal samples are redrawn (they cost no
simulation); after ``max_redraws`` the prior falls back to uniform legal samples, so a level whose
objects are all boxed in still gets placements.

``ObjectPrior.density`` is the prior's density of one tool's clicks (before the legality truncation),
which the fit and docs/model.md use to score people's first placements against the uniform density.

An action is a float triple ``(tool index, x, y)``; the tool index is into ``list(level.tools)``.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable

import numpy as np
import pymunk
from scipy.special import ndtr

from analysis.model.params import ModelParams, check_object_prior
from game.legality import check_placement, polygon_hits
from game.level import Level
from game.settings import CHIPMUNK7_CONTACTS  # geometry only: legality and boxes need no contacts
from game.world import build_world

_BATCH = 16  # prior positions drawn at once while redrawing


class NoLegalPlacement(RuntimeError):
    """The level seems to have no legal placement at all (every sample was illegal)."""


class Prior:
    """Base: the level's tools and scene size, legality, and legal sampling with redraws."""

    kind = "uniform"
    uniform_tries = 5000  # uniform draws tried after the prior's own redraws before giving up

    def __init__(self, level: Level, max_redraws: int = 200):
        self.level = level
        self.tools: list[str] = list(level.tools)
        self.width = float(level.world.width)
        self.height = float(level.world.height)
        self.max_redraws = max_redraws
        self._scene = build_world(level, CHIPMUNK7_CONTACTS)
        self._filter = pymunk.ShapeFilter()
        # one probe per tool, moved to each candidate: building pymunk shapes per check was a third
        # of the legality cost
        self._probes: list[tuple[pymunk.Body, list[pymunk.Poly], bool]] = []
        for name in self.tools:
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            shapes = [pymunk.Poly(body, poly) for poly in level.tools[name]]
            for shape in shapes:
                shape.sensor = True
                shape.cache_bb()
            # a click inside its own tool: a click point inside an object is then surely illegal
            covers_click = any(shape.point_query((0.0, 0.0)).distance < 0 for shape in shapes)
            self._probes.append((body, shapes, covers_click))

    def is_legal(self, tool: int, x: float, y: float) -> bool:
        """Whether the action is a legal placement (``game.check_placement`` has the last word)."""
        return self._maybe_legal(int(tool), float(x), float(y)) and self._legal(int(tool), float(x), float(y))

    def _legal(self, tool: int, x: float, y: float) -> bool:
        return check_placement(self.level, self.tools[tool], x, y).legal

    def _maybe_legal(self, tool: int, x: float, y: float) -> bool:
        """The same overlap test as ``game.check_placement``, on a scene kept here, cheapest first.

        ``check_placement`` hashes the whole level to find its cached scene (~0.14 ms a call), and
        an exact shape query builds contact sets for every hit; EI search and prior redraws may test
        hundreds of candidates per proposal. So: bounds; a click point inside an object (surely
        illegal when the tool covers its click point); no object near the tool's bounding box
        (surely legal); only then the exact shape query.
        """
        if not (0 < x < self.width and 0 < y < self.height):
            return False
        space = self._scene.space
        body, shapes, covers_click = self._probes[tool]
        if covers_click and space.point_query_nearest((x, y), 0.0, self._filter) is not None:
            return False
        body.position = (x, y)
        bb = None
        for shape in shapes:
            shape_bb = shape.cache_bb()
            bb = shape_bb if bb is None else bb.merge(shape_bb)
        if bb is None or not space.bb_query(bb, self._filter):
            return True
        return not any(space.shape_query(shape) for shape in shapes)

    def sample_raw(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` actions as an (n, 3) array, legal or not (cheap: used as EI candidates)."""
        out = np.empty((n, 3))
        out[:, 0] = rng.integers(0, len(self.tools), size=n)
        out[:, 1:] = self._positions(out[:, 0].astype(int), rng)
        return out

    def _positions(self, tools: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One click per entry of ``tools`` (tool indices), as an (n, 2) array."""
        return self._uniform_positions(len(tools), rng)

    def _uniform_positions(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.column_stack([rng.uniform(0.0, self.width, size=n), rng.uniform(0.0, self.height, size=n)])

    def sample(self, rng: np.random.Generator, tool: int | None = None) -> np.ndarray:
        """One legal action. The tool (unless given) is drawn once, so it stays uniform over the
        three; its position is redrawn while illegal, then drawn uniformly over the scene."""
        if tool is None:
            tool = int(rng.integers(0, len(self.tools)))
        left = self.max_redraws + 1
        while left > 0:  # draws in batches: one numpy call per position was most of a redraw's cost
            batch = self._positions(np.full(min(left, _BATCH), tool), rng)
            left -= len(batch)
            for x, y in batch:
                if self.is_legal(tool, float(x), float(y)):
                    return np.array([tool, x, y], dtype=float)
        for k in range(self.uniform_tries):
            t = (
                tool if k < self.uniform_tries // 2 else int(rng.integers(0, len(self.tools)))
            )  # this tool may fit nowhere
            x, y = self._uniform_positions(1, rng)[0]
            if self.is_legal(t, x, y):
                return np.array([t, x, y], dtype=float)
        raise NoLegalPlacement(
            f"level {self.level.id}: no legal placement found in {self.uniform_tries} uniform samples; "
            "check that the tools fit somewhere in the scene"
        )


class UniformPrior(Prior):
    """Clicks uniform over the scene (the S+M and Guess ablations)."""


class ObjectPrior(Prior):
    """Clicks around the extent of a uniformly chosen movable object, against it, or uniform (SSR's prior)."""

    kind = "object"

    def __init__(
        self,
        level: Level,
        sigma_x: float,
        sigma_y: float,
        *,
        uniform: float = 0.0,
        contact: float = 0.0,
        sigma_contact: float = 15.0,
        edge: float = 0.0,
        top: float = 0.0,
        sigma_top: float = 10.0,
        support: float = 0.0,
        sigma_support: float = 3.0,
        max_redraws: int = 200,
    ):
        super().__init__(level, max_redraws)
        check_object_prior(uniform, contact, edge, top, sigma_contact, sigma_top, support, sigma_support)
        self.sigma = np.array([sigma_x, sigma_y], dtype=float)
        self.uniform = float(uniform)
        self.contact = float(contact)
        self.sigma_contact = float(sigma_contact)
        self.edge = float(edge)
        self.top = float(top)
        self.sigma_top = float(sigma_top)
        self.support = float(support)
        self.sigma_support = float(sigma_support)
        self.boxes = object_boxes(level)  # (n, 4): left, right, bottom, top
        self.tool_boxes = tool_boxes(level)  # (tools, 4), relative to the click
        # where each tool comes to rest under each object (tools, objects, columns); only when used
        self.supports = support_heights(level) if self.support > 0 else None

    def _positions(self, tools: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        n = len(tools)
        if len(self.boxes) == 0:  # nothing movable: the object prior has nothing to centre on
            return self._uniform_positions(n, rng)
        chosen = rng.integers(0, len(self.boxes), size=n)
        box = self.boxes[chosen]
        inside = rng.uniform(0.0, 1.0, size=(n, 2))
        out = np.column_stack(
            [box[:, 0] + inside[:, 0] * (box[:, 1] - box[:, 0]), box[:, 2] + inside[:, 1] * (box[:, 3] - box[:, 2])]
        )
        if self.edge > 0:  # at the object's left or right end instead of anywhere across it
            at_end = rng.uniform(0.0, 1.0, size=n) < self.edge
            side = rng.integers(0, 2, size=n)
            out[at_end, 0] = box[at_end, side[at_end]]
        out += rng.normal(0.0, 1.0, size=(n, 2)) * self.sigma
        which = rng.uniform(0.0, 1.0, size=n)
        if self.contact > 0:
            touch = which < self.contact
            out[touch] = _contact_positions(box[touch], self.tool_boxes[tools[touch]], self.sigma_contact, rng)
        if self.uniform > 0:
            flat = (which >= self.contact) & (which < self.contact + self.uniform)
            out[flat] = self._uniform_positions(int(flat.sum()), rng)
        if self.top > 0:  # x as around the extent (drawn above, spread included), y from the top down
            shares = self.contact + self.uniform
            drop = (which >= shares) & (which < shares + self.top)
            highest = self.height - self.tool_boxes[tools[drop], 3]
            out[drop, 1] = highest - np.abs(rng.normal(0.0, self.sigma_top, size=int(drop.sum())))
        if self.supports is not None:  # x as around the extent, y where the tool rests under the object
            shares = self.contact + self.uniform + self.top
            under = (which >= shares) & (which < shares + self.support)
            rest = self.supports[tools[under], chosen[under], _column(out[under, 0], self.supports.shape[2])]
            out[under, 1] = rest + np.abs(rng.normal(0.0, self.sigma_support, size=int(under.sum())))
        return out

    def density(self, xy: np.ndarray, tool: int = 0) -> np.ndarray:
        """The density of the prior's clicks of ``tool`` at each (x, y) row (per unit area, over the plane)."""
        return object_density(
            xy,
            self.boxes,
            self.sigma,
            self.uniform,
            (self.width, self.height),
            contact=self.contact,
            sigma_contact=self.sigma_contact,
            tool_box=self.tool_boxes[tool],
            edge=self.edge,
            top=self.top,
            sigma_top=self.sigma_top,
            support=self.support,
            sigma_support=self.sigma_support,
            supports=None if self.supports is None else self.supports[tool],
        )


def _contact_rectangle(box: np.ndarray, tool_box: np.ndarray) -> tuple[np.ndarray, ...]:
    """(x_lo, x_hi, y_lo, y_hi) of the clicks whose tool box meets each object box (boxes row by row).

    The tool touches its object exactly when the click lies on this rectangle's edge: its bottom and
    top edges put the tool under and on top of the object, its left and right edges beside it."""
    left, right, bottom, top = box.T
    t_left, t_right, t_bottom, t_top = tool_box.T
    return left - t_right, right - t_left, bottom - t_top, top - t_bottom


def _contact_positions(box: np.ndarray, tool_box: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Clicks that put each tool against its object (one of the four sides, uniformly), spread by ``sigma``."""
    n = len(box)
    x_lo, x_hi, y_lo, y_hi = _contact_rectangle(box, tool_box)
    side = rng.integers(0, 4, size=n)
    along = rng.uniform(0.0, 1.0, size=n)
    horizontal = side < 2
    x = np.where(horizontal, x_lo + along * (x_hi - x_lo), np.where(side == 2, x_lo, x_hi))
    y = np.where(horizontal, np.where(side == 0, y_lo, y_hi), y_lo + along * (y_hi - y_lo))
    return np.asarray(np.column_stack([x, y]) + rng.normal(0.0, sigma, size=(n, 2)))


def object_density(
    xy: np.ndarray,
    boxes: np.ndarray,
    sigma: np.ndarray,
    uniform: float,
    scene: tuple[float, float],
    *,
    contact: float = 0.0,
    sigma_contact: float = 15.0,
    tool_box: np.ndarray | None = None,
    edge: float = 0.0,
    top: float = 0.0,
    sigma_top: float = 10.0,
    support: float = 0.0,
    sigma_support: float = 3.0,
    supports: np.ndarray | None = None,
) -> np.ndarray:
    """``ObjectPrior``'s click density of one tool (its box ``tool_box``, needed when ``contact`` or
    ``top`` > 0; its rests under the objects ``supports`` (objects, columns), needed when ``support``
    > 0) at each (x, y) row, from the objects' boxes (see the module doc)."""
    if (contact > 0 or top > 0 or support > 0) and tool_box is None and len(boxes):
        raise ValueError("the contact, top and support shares' densities depend on the tool: give tool_box")
    tools = None if tool_box is None else np.asarray(tool_box, dtype=float).reshape(1, 4)
    rests = None if supports is None else np.asarray(supports, dtype=float)[None]
    shares = dict(contact=contact, sigma_contact=sigma_contact, edge=edge, top=top, sigma_top=sigma_top)
    shares |= dict(support=support, sigma_support=sigma_support)
    return np.asarray(object_densities(xy, boxes, sigma, uniform, scene, tools, supports=rests, **shares)[0])


def object_densities(
    xy: np.ndarray,
    boxes: np.ndarray,
    sigma: np.ndarray,
    uniform: float,
    scene: tuple[float, float],
    tool_boxes: np.ndarray | None,
    supports: np.ndarray | None = None,
    **shares: float,
) -> np.ndarray:
    """``object_density`` of every tool (a row per box of ``tool_boxes``; ``supports`` as
    ``support_heights`` gives them) at each (x, y) row: an array (tools, points). ``shares``:
    ``object_density``'s share and spread keywords."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    return _densities(xy[:, 0], xy[:, 1], None, boxes, sigma, uniform, scene, tool_boxes, supports, **shares)


def object_densities_on_grid(
    xs: np.ndarray,
    ys: np.ndarray,
    boxes: np.ndarray,
    sigma: np.ndarray,
    uniform: float,
    scene: tuple[float, float],
    tool_boxes: np.ndarray | None,
    supports: np.ndarray | None = None,
    **shares: float,
) -> np.ndarray:
    """``object_densities`` averaged over each cell of the grid of cell centres ``xs`` x ``ys``
    (evenly spaced): an array (tools, len(xs), len(ys)). Averages, not the values at the centres, so
    that the grid's sum is the prior's mass even where a spread is narrower than a cell (drops and
    rests pile up against a line). Every term of the density is a function of x times one of y (the
    support share's, of y less a function of x), so the grid costs one evaluation per row and
    column, not per cell."""
    xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    cell = (_spacing(xs), _spacing(ys))
    return _densities(xs, ys, cell, boxes, sigma, uniform, scene, tool_boxes, supports, **shares)


def _densities(
    x: np.ndarray,
    y: np.ndarray,
    cell: tuple[float, float] | None,
    boxes: np.ndarray,
    sigma: np.ndarray,
    uniform: float,
    scene: tuple[float, float],
    tool_boxes: np.ndarray | None,
    supports: np.ndarray | None,
    *,
    contact: float = 0.0,
    sigma_contact: float = 15.0,
    edge: float = 0.0,
    top: float = 0.0,
    sigma_top: float = 10.0,
    support: float = 0.0,
    sigma_support: float = 3.0,
) -> np.ndarray:
    """The object prior's density of each tool, every term written as ``product(f(x), g(y))``:
    elementwise at points (``cell`` None), the outer product of cell averages for a grid of cells
    ``cell`` = (width, height). The clicks around the objects' extents do not depend on the tool, so
    they are computed once; the top, contact and support shares are computed per tool."""
    product: Callable[[np.ndarray, np.ndarray], np.ndarray] = np.multiply.outer if cell else np.multiply
    ax, ay = (_Axis(cell[0]), _Axis(cell[1])) if cell is not None else (_Axis(0.0), _Axis(0.0))
    n_tools = 1 if tool_boxes is None else len(tool_boxes)
    width, height = scene
    inside = product(((x > 0) & (x < width)).astype(float), ((y > 0) & (y < height)).astype(float)) / (width * height)
    if len(boxes) == 0:  # nothing movable: the object prior draws uniformly
        return np.asarray(np.broadcast_to(inside, (n_tools, *inside.shape)).copy())
    dens = np.zeros_like(inside)
    x_only = np.zeros(len(x))  # the x density of the clicks around the extents, for the top share
    for left, right, bottom, box_top in boxes:
        across = _across(ax, x, left, right, sigma[0], edge)
        dens += product(across, ay.box(y, bottom, box_top, sigma[1]))
        x_only += across
    shared = (1.0 - uniform - contact - top - support) * dens / len(boxes) + uniform * inside
    out = np.tile(shared, (n_tools,) + (1,) * shared.ndim)
    if contact <= 0 and top <= 0 and support <= 0:
        return out
    if tool_boxes is None:
        raise ValueError("the contact, top and support shares' densities depend on the tool: give the tools' boxes")
    if support > 0 and supports is None:
        raise ValueError("the support share's density needs where the tools rest (support_heights)")
    for t, tool_box in enumerate(np.asarray(tool_boxes, dtype=float)):
        if support > 0:
            assert supports is not None
            out[t] += support / len(boxes) * _rests_density(x, y, cell, boxes, supports[t], sigma[0], edge, sigma_support)
        if top > 0:
            highest = height - float(tool_box[3])
            below = ay.half_normal(highest - y, sigma_top)
            out[t] += top / len(boxes) * product(x_only, below)
        if contact > 0:
            rectangles = _contact_rectangle(boxes, np.broadcast_to(tool_box, boxes.shape))
            touch = np.zeros_like(inside)
            for x_lo, x_hi, y_lo, y_hi in zip(*rectangles, strict=True):
                ends_y = ay.normal(y, y_lo, sigma_contact) + ay.normal(y, y_hi, sigma_contact)
                touch += product(ax.box(x, x_lo, x_hi, sigma_contact), ends_y)
                ends_x = ax.normal(x, x_lo, sigma_contact) + ax.normal(x, x_hi, sigma_contact)
                touch += product(ends_x, ay.box(y, y_lo, y_hi, sigma_contact))
            out[t] += contact / (4 * len(boxes)) * touch
    return out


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
    rests: np.ndarray,
    sigma_x: float,
    edge: float,
    sigma_support: float,
) -> np.ndarray:
    """The support share's density (before its weight) of one tool, whose rests under the objects
    are ``rests`` (objects, columns): x as around an object's extent, y a half-normal above the
    rest at x. On a grid the rests change within a cell, so each cell's x is sampled at points a
    column apart (or closer) and the y factor is its exact cell mean."""
    if cell is None:
        out = np.zeros(len(x))
        for o, (left, right, _, _) in enumerate(boxes):
            above = y - rests[o, _column(x, rests.shape[1])]
            out += _across(_Axis(0.0), x, left, right, sigma_x, edge) * _Axis(0.0).half_normal(above, sigma_support)
        return out
    n = max(1, int(np.ceil(2.0 * cell[0] / SUPPORT_STEP)))
    sub = x[:, None] + ((np.arange(n) + 0.5) / n - 0.5)[None, :] * cell[0]  # (cells, n) in x
    edges = np.append(y - cell[1] / 2, y[-1] + cell[1] / 2)  # of the cells in y
    grid = np.zeros((len(x), len(y)))
    for o, (left, right, _, _) in enumerate(boxes):
        across = _across(_Axis(0.0), sub, left, right, sigma_x, edge) / n
        # few distinct rests (a floor, a ledge): the y factor once per rest, as differences of its CDF
        rests_at, which = np.unique(rests[o, _column(sub, rests.shape[1])], return_inverse=True)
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


def object_boxes(level: Level) -> np.ndarray:
    """The initial bounding box (left, right, bottom, top) of each movable object, in file order."""
    world = build_world(level, CHIPMUNK7_CONTACTS)
    boxes = []
    for name in level.dynamic_names():
        bb = world.shapes[name][0].cache_bb()
        for shape in world.shapes[name][1:]:
            bb = bb.merge(shape.cache_bb())
        boxes.append((bb.left, bb.right, bb.bottom, bb.top))
    return np.array(boxes, dtype=float).reshape(-1, 4)


SUPPORT_STEP = 2.0  # world units between the columns of support_heights
_SUPPORTS: OrderedDict[str, np.ndarray] = OrderedDict()  # by level version


def support_heights(level: Level) -> np.ndarray:
    """Where each tool comes to rest under each movable object: an array (tools, objects, columns)
    of click heights y, for clicks x = 0, SUPPORT_STEP, ... up to the scene's width.

    The tool starts just under the object (its top at the object's bottom) and is let straight
    down until its bounding box would touch something solid (the floor, a ledge, another object):
    a support under a bridge's plank, a prop under a table's end, a bar across the gap a block would
    fall through. Where it does not fit under the object at all, the start. To within a unit
    (bisection on the swept box); computed once per level version.
    """
    key = level.content_hash
    if key in _SUPPORTS:
        _SUPPORTS.move_to_end(key)
        return _SUPPORTS[key]
    boxes, tools = object_boxes(level), tool_boxes(level)
    columns = np.arange(0.0, float(level.world.width) + 1e-9, SUPPORT_STEP)
    out = np.empty((len(tools), len(boxes), len(columns)))
    for t, tool_box in enumerate(tools):
        for o, box in enumerate(boxes):
            ceiling = float(box[2]) - 0.5  # just under the object: it is not what the tool rests on
            rest: float | None = None
            for c, x in enumerate(columns):
                rest = out[t, o, c] = _rest(level, float(x), tool_box, ceiling, rest)
    _SUPPORTS[key] = out
    if len(_SUPPORTS) > 64:
        _SUPPORTS.popitem(last=False)
    return out


def _rest(level: Level, x: float, tool_box: np.ndarray, ceiling: float, guess: float | None = None) -> float:
    """The click y at which a tool (box ``tool_box`` relative to its click) at x, let down from under
    ``ceiling``, comes to rest (to within a unit above it); the start where it does not fit under the
    ceiling. ``guess`` (the neighbouring column's answer) is checked first: two queries, not ten."""
    left, right, low, high = (float(v) for v in tool_box)

    def blocked(y: float) -> bool:  # the box swept from the start down to y touches something solid
        poly = [(x + left, y + low), (x + right, y + low), (x + right, ceiling), (x + left, ceiling)]
        return bool(polygon_hits(level, poly, solid_only=True))

    start, floor = ceiling - high, -low  # floor: the tool on the scene's bottom edge
    if blocked(start):
        return start
    if guess is not None and floor <= guess < start and not blocked(guess):
        if guess - 1.0 < floor or blocked(guess - 1.0):  # the rest lies within a unit below the guess
            return guess
    lo, hi = floor, start  # hi is free; lo may be blocked
    if not blocked(lo):
        return lo
    while hi - lo > 1.0:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if blocked(mid) else (lo, mid)
    return hi


def _column(x: np.ndarray, n: int) -> np.ndarray:
    """The column of ``support_heights`` nearest to each x (the end columns beyond the scene)."""
    return np.asarray(np.clip(np.rint(np.asarray(x) / SUPPORT_STEP), 0, n - 1).astype(int))


def tool_boxes(level: Level) -> np.ndarray:
    """Each tool's bounding box (left, right, bottom, top) relative to its click point, in tool order."""
    out = []
    for polys in level.tools.values():
        pts = np.array([p for poly in polys for p in poly], dtype=float).reshape(-1, 2)
        out.append((pts[:, 0].min(), pts[:, 0].max(), pts[:, 1].min(), pts[:, 1].max()))
    return np.array(out, dtype=float).reshape(-1, 4)


def model_prior(level: Level, kind: str, params: ModelParams) -> Prior:
    """The prior of a model with these parameters (``kind``: its variant's prior, "object" or "uniform")."""
    if kind == "object":
        return ObjectPrior(
            level,
            params.sigma_x,
            params.sigma_y,
            uniform=params.prior_uniform,
            contact=params.prior_contact,
            sigma_contact=params.sigma_contact,
            edge=params.prior_edge,
            top=params.prior_top,
            sigma_top=params.sigma_top,
            support=params.prior_support,
            sigma_support=params.sigma_support,
            max_redraws=params.max_redraws,
        )
    if kind == "uniform":
        return UniformPrior(level, params.max_redraws)
    raise ValueError(f"unknown prior {kind!r}; use 'object' or 'uniform'")
