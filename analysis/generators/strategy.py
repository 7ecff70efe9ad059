"""A template's prototypical strategy: a region of the scene where one tool placement should solve it.

A strategy names where to try ("drop a tool from above the ball": x over a range around the ball,
y over a band above it); ``find_solution`` searches that region on a jittered grid, every tool at
every point, and returns the first placement that solves the level. The search is what certifies
a generated level as solvable; the placement it finds is stored as the level's reference solution.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from analysis.generators.roles import Scene
from game.legality import check_placement
from game.level import Level, Solution
from game.simulate import Placement, simulate


@dataclass(frozen=True)
class Region:
    """An axis-aligned search region in world coordinates."""

    x0: float
    x1: float
    y0: float
    y1: float

    def clipped(self, width: float, height: float, margin: float = 2.0) -> Region:
        return Region(
            max(margin, min(self.x0, self.x1)),
            min(width - margin, max(self.x0, self.x1)),
            max(margin, min(self.y0, self.y1)),
            min(height - margin, max(self.y0, self.y1)),
        )


@dataclass(frozen=True)
class Strategy:
    """A named search region, computed from the roles of a (generated) level's scene."""

    name: str
    description: str
    region: Callable[[Scene], Region]
    nx: int = 8
    ny: int = 4
    max_simulations: int = 64


@dataclass(frozen=True)
class SearchResult:
    solution: Solution | None
    simulations: int
    legal_checks: int


def candidates(region: Region, nx: int, ny: int, rng: np.random.Generator) -> list[tuple[float, float]]:
    """A jittered nx-by-ny grid over ``region``, in a random order.

    Each point lies in its own grid cell (stratified), so the search covers the whole region
    while different draws of a template try different exact positions.
    """
    xs = region.x0 + (np.arange(nx) + rng.uniform(0.2, 0.8, size=nx)) * (region.x1 - region.x0) / nx
    ys = region.y0 + (np.arange(ny) + rng.uniform(0.2, 0.8, size=ny)) * (region.y1 - region.y0) / ny
    # rounded as stored, so the stored solution is exactly the simulated placement
    points = [(round(float(x), 2), round(float(y), 2)) for x in xs for y in ys]
    order = rng.permutation(len(points))
    return [points[i] for i in order]


def find_solution(
    level: Level,
    scene: Scene,
    strategy: Strategy,
    rng: np.random.Generator,
    max_simulations: int | None = None,
) -> SearchResult:
    """Search ``strategy``'s region for a placement that solves ``level`` with any of its tools.

    Illegal points cost only a shape query; at most ``max_simulations`` legal placements are
    simulated (default: the strategy's own budget). Returns the first solving placement, or
    ``solution=None`` when none was found.
    """
    budget = strategy.max_simulations if max_simulations is None else max_simulations
    region = strategy.region(scene).clipped(level.world.width, level.world.height)
    tools = list(level.tools)
    sims = checks = 0
    for x, y in candidates(region, strategy.nx, strategy.ny, rng):
        for k in rng.permutation(len(tools)):
            tool = tools[int(k)]
            checks += 1
            if not check_placement(level, tool, x, y).legal:
                continue
            if sims >= budget:
                return SearchResult(None, sims, checks)
            sims += 1
            # ending runs at rest only speeds up failures; a success is confirmed by a full run
            placement = Placement(tool, x, y)
            if (
                simulate(level, placement, record_every=0, stop_at_rest=1.0).solved
                and simulate(level, placement, record_every=0).solved
            ):
                note = f"found by the '{strategy.name}' search ({strategy.description})"
                return SearchResult(Solution(tool=tool, x=x, y=y, note=note), sims, checks)
    return SearchResult(None, sims, checks)
