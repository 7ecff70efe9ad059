"""Where the model looks first: the object-based prior and the uniform prior of the ablations.

Object prior (SSR's "Sample" step): the tool is uniform over the level's three tools; one of the
level's movable objects is picked uniformly, and the click is ``N(object position, sigma)`` per axis,
the position being the object's initial centre of mass (area centroid of a polygon, centre of a
ball). The uniform prior draws the click uniformly over the scene. Illegal samples are redrawn
(they cost no simulation); after ``max_redraws`` the prior falls back to uniform legal samples, so
a level whose objects are all boxed in still gets placements.

An action is a float triple ``(tool index, x, y)``; the tool index is into ``list(level.tools)``.
"""

from __future__ import annotations

import numpy as np
import pymunk

from game.legality import check_placement
from game.level import Level
from game.settings import ORIGINAL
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
        self._scene = build_world(level, ORIGINAL)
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
        out[:, 1:] = self._positions(n, rng)
        return out

    def _positions(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self._uniform_positions(n, rng)

    def _uniform_positions(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.column_stack([rng.uniform(0.0, self.width, size=n), rng.uniform(0.0, self.height, size=n)])

    def sample(self, rng: np.random.Generator, tool: int | None = None) -> np.ndarray:
        """One legal action. The tool (unless given) is drawn once, so it stays uniform over the
        three; its position is redrawn while illegal, then drawn uniformly over the scene."""
        if tool is None:
            tool = int(rng.integers(0, len(self.tools)))
        left = self.max_redraws + 1
        while left > 0:  # draws in batches: one numpy call per position was most of a redraw's cost
            batch = self._positions(min(left, _BATCH), rng)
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
    """Clicks Gaussian around a uniformly chosen movable object (SSR's prior)."""

    kind = "object"

    def __init__(self, level: Level, sigma_x: float, sigma_y: float, max_redraws: int = 200):
        super().__init__(level, max_redraws)
        self.sigma = np.array([sigma_x, sigma_y], dtype=float)
        world = build_world(level, ORIGINAL)
        self.centres = np.array([world.position(n) for n in level.dynamic_names()], dtype=float).reshape(-1, 2)

    def _positions(self, n: int, rng: np.random.Generator) -> np.ndarray:
        if len(self.centres) == 0:  # nothing movable: the object prior has nothing to centre on
            return self._uniform_positions(n, rng)
        which = rng.integers(0, len(self.centres), size=n)
        return np.asarray(self.centres[which] + rng.normal(0.0, 1.0, size=(n, 2)) * self.sigma)


def make_prior(level: Level, kind: str, sigma_x: float, sigma_y: float, max_redraws: int = 200) -> Prior:
    """The prior of a variant: ``"object"`` or ``"uniform"``."""
    if kind == "object":
        return ObjectPrior(level, sigma_x, sigma_y, max_redraws)
    if kind == "uniform":
        return UniformPrior(level, max_redraws)
    raise ValueError(f"unknown prior {kind!r}; use 'object' or 'uniform'")
