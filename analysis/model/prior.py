"""Where the model looks first: the object-based prior and the uniform prior of the ablations.

Object prior (SSR's "Sample" step): the tool is uniform over the level's three tools (with
``tool_size`` != 0, drawn in proportion to its area ** tool_size: people reach for big tools); one of the
level's movable objects is picked uniformly (with ``object_size`` != 0, in proportion to the area of
its bounding box ** object_size: a table top draws more clicks than the ball on it), and the click
is drawn around that object's *extent*: ``x = U(left, right) + N(0, sigma_x)`` and
``y = U(bottom, top) + N(0, sigma_y)``, the box being the object's initial bounding box. So the
prior covers the object itself, the space above and below it (drops from high above, supports
under its far end) and beside it, the more so the larger the object. A share ``edge`` of these
clicks takes x at the object's left or right end instead (``x = end + N(0, sigma_x)``): people's
placements gather at objects' ends -- a support under the end of a plank, a weight on the end of a
lever, a push at the edge of a tower -- and on wide objects a uniform x spreads them over the
middle. Instead of that, a click may:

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
  (``scene_boxes.support_heights``) plus a half-normal of spread ``sigma_support`` -- a prop under a bridge's
  plank standing on the floor of the pit, a strut under a table's end, a bar across the gap a
  block would fall through (people place a tool within 5 units of a surface in 32 % of their first
  placements);
- with probability ``uniform``, fall uniformly over the scene (people's first placements are
  broad: 89 % of them lie more than 60 units from every movable object's centre).

The uniform prior draws every click uniformly. Illegal samples are redrawn (they cost no
simulation); after ``max_redraws`` the prior falls back to uniform legal samples, so a level whose
objects are all boxed in still gets placements.

``ObjectPrior.density`` is the prior's density of one tool's clicks (before the legality truncation;
``analysis.model.prior_density``), which the fit and docs/model.md use to score people's first
placements against the uniform density. Where things are: ``analysis.model.scene_boxes``.

An action is a float triple ``(tool index, x, y)``; the tool index is into ``list(level.tools)``.
"""

from __future__ import annotations

import numpy as np
import pymunk

from analysis.model.params import ModelParams, PriorShape
from analysis.model.prior_density import object_chances, object_density, size_weights
from analysis.model.scene_boxes import contact_rectangles, object_boxes, support_column, support_heights, tool_boxes
from game import geometry
from game.legality import check_placement
from game.level import Level
from game.settings import CHIPMUNK7_CONTACTS  # geometry only: legality needs no contacts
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
        self.tool_weights: np.ndarray | None = None  # None: tools uniform (ObjectPrior may prefer big ones)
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
        out[:, 0] = self._draw_tools(n, rng)
        out[:, 1:] = self._positions(out[:, 0].astype(int), rng)
        return out

    def _draw_tools(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` tool indices: uniform, or by ``tool_weights``. The uniform draw keeps the random stream of
        the paper's prior (one draw of ``n`` = 1 takes the same numbers as a scalar draw)."""
        if self.tool_weights is None:
            return rng.integers(0, len(self.tools), size=n)
        return rng.choice(len(self.tools), size=n, p=self.tool_weights)

    def tool_probabilities(self) -> np.ndarray:
        """The chance of each tool in a fresh sample."""
        if self.tool_weights is None:
            return np.full(len(self.tools), 1.0 / len(self.tools))
        return self.tool_weights.copy()

    def _positions(self, tools: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One click per entry of ``tools`` (tool indices), as an (n, 2) array."""
        return self._uniform_positions(len(tools), rng)

    def _uniform_positions(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.column_stack([rng.uniform(0.0, self.width, size=n), rng.uniform(0.0, self.height, size=n)])

    def sample(self, rng: np.random.Generator, tool: int | None = None) -> np.ndarray:
        """One legal action. The tool (unless given) is drawn once, so it keeps its chance
        (``tool_probabilities``); its position is redrawn while illegal, then drawn uniformly over the scene."""
        if tool is None:
            tool = int(self._draw_tools(1, rng)[0])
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
            )  # this tool may fit nowhere: then any tool will do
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

    def __init__(self, level: Level, shape: PriorShape, max_redraws: int = 200):
        super().__init__(level, max_redraws)
        self.shape = shape
        if shape.tool_size != 0:
            self.tool_weights = size_weights(tool_areas(level), shape.tool_size)
        self.sigma = shape.sigma  # (sigma_x, sigma_y), made once for the sampler
        self.boxes = object_boxes(level)  # (n, 4): left, right, bottom, top
        # which object a click centres on: uniform (None keeps the paper's draws), or by size
        self.object_chances = object_chances(self.boxes, shape.object_size) if shape.object_size != 0 else None
        self.tool_boxes = tool_boxes(level)  # (tools, 4), relative to the click
        # where each tool comes to rest under each object (tools, objects, columns); only when used
        self.supports = support_heights(level) if shape.support > 0 else None

    def _positions(self, tools: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        n, shape = len(tools), self.shape
        if len(self.boxes) == 0:  # nothing movable: the object prior has nothing to centre on
            return self._uniform_positions(n, rng)
        if self.object_chances is None:
            chosen = rng.integers(0, len(self.boxes), size=n)
        else:
            chosen = rng.choice(len(self.boxes), size=n, p=self.object_chances)
        box = self.boxes[chosen]
        inside = rng.uniform(0.0, 1.0, size=(n, 2))
        out = np.column_stack(
            [box[:, 0] + inside[:, 0] * (box[:, 1] - box[:, 0]), box[:, 2] + inside[:, 1] * (box[:, 3] - box[:, 2])]
        )
        if shape.edge > 0:  # at the object's left or right end instead of anywhere across it
            at_end = rng.uniform(0.0, 1.0, size=n) < shape.edge
            side = rng.integers(0, 2, size=n)
            out[at_end, 0] = box[at_end, side[at_end]]
        out += rng.normal(0.0, 1.0, size=(n, 2)) * self.sigma
        which = rng.uniform(0.0, 1.0, size=n)
        if shape.contact > 0:
            touch = which < shape.contact
            out[touch] = _contact_positions(box[touch], self.tool_boxes[tools[touch]], shape.sigma_contact, rng)
        if shape.uniform > 0:
            flat = (which >= shape.contact) & (which < shape.contact + shape.uniform)
            out[flat] = self._uniform_positions(int(flat.sum()), rng)
        if shape.top > 0:  # x as around the extent (drawn above, spread included), y from the top down
            shares = shape.contact + shape.uniform
            drop = (which >= shares) & (which < shares + shape.top)
            highest = self.height - self.tool_boxes[tools[drop], 3]
            out[drop, 1] = highest - np.abs(rng.normal(0.0, shape.sigma_top, size=int(drop.sum())))
        if self.supports is not None:  # x as around the extent, y where the tool rests under the object
            shares = shape.contact + shape.uniform + shape.top
            under = (which >= shares) & (which < shares + shape.support)
            rest = self.supports[tools[under], chosen[under], support_column(out[under, 0], self.supports.shape[2])]
            out[under, 1] = rest + np.abs(rng.normal(0.0, shape.sigma_support, size=int(under.sum())))
        return out

    def density(self, xy: np.ndarray, tool: int = 0) -> np.ndarray:
        """The density of the prior's clicks of ``tool`` at each (x, y) row (per unit area, over the plane)."""
        supports = None if self.supports is None else self.supports[tool]
        return object_density(xy, self.boxes, self.shape, (self.width, self.height), self.tool_boxes[tool], supports)


def _contact_positions(box: np.ndarray, tool_box: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Clicks that put each tool against its object (one of the four sides, uniformly), spread by ``sigma``."""
    n = len(box)
    x_lo, x_hi, y_lo, y_hi = contact_rectangles(box, tool_box)
    side = rng.integers(0, 4, size=n)
    along = rng.uniform(0.0, 1.0, size=n)
    horizontal = side < 2
    x = np.where(horizontal, x_lo + along * (x_hi - x_lo), np.where(side == 2, x_lo, x_hi))
    y = np.where(horizontal, np.where(side == 0, y_lo, y_hi), y_lo + along * (y_hi - y_lo))
    return np.asarray(np.column_stack([x, y]) + rng.normal(0.0, sigma, size=(n, 2)))


def tool_areas(level: Level) -> np.ndarray:
    """Each tool's area (its polygons' areas summed), in the level's tool order."""
    return np.array([sum(geometry.area(poly) for poly in level.tools[name]) for name in level.tools], dtype=float)


def model_prior(level: Level, kind: str, params: ModelParams) -> Prior:
    """The prior of a model with these parameters (``kind``: its variant's prior, "object" or "uniform")."""
    if kind == "object":
        return ObjectPrior(level, params.prior_shape, params.max_redraws)
    if kind == "uniform":
        return UniformPrior(level, params.max_redraws)
    raise ValueError(f"unknown prior {kind!r}; use 'object' or 'uniform'")
