"""How well the object prior explains people's first placements, against the uniform density.

The prior draws a tool (uniformly, or with ``tool_size`` in proportion to area ** tool_size: ``w_tool``)
and then redraws a click while it is illegal, so its density of a legal placement (tool, x, y) is
``w_tool * q_tool(x, y) / Z_tool`` (``w_tool`` = 1/3 for uniform tools): ``q_tool`` the prior's click density
of that tool (``ObjectPrior.density``; it depends on the tool through the contact and top shares) and ``Z_tool`` its mass over the tool's legal clicks. The uniform density
over legal placements is ``1/3 * 1 / A_tool``, ``A_tool`` the legal area. Both masses are sums over
a grid of cell centres (``cell`` world units; 5 by default, 14,400 cells per tool on a 600 x 600
scene), each cell judged by the prior's own legality test, so the two densities share one grid.

These are closed-form and need no simulation, so the prior's spreads can be fitted to tens of
thousands of points per second (``analysis.fit.fit_prior``) and the table of docs/model.md is
exact up to the grid.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from analysis.model.params import PriorShape
from analysis.model.prior import Prior, tool_areas
from analysis.model.prior_density import object_densities, object_densities_on_grid, size_weights
from analysis.model.scene_boxes import object_boxes, support_heights, tool_boxes
from game.level import Level

Placement = tuple[str, float, float]  # tool name, x, y


@dataclass(frozen=True)
class LegalGrid:
    """Which cell centres of a level are legal clicks, per tool."""

    level_id: str
    tools: tuple[str, ...]
    cell: float
    centres: np.ndarray  # (n, 2) cell centres: every x of ``xs`` with every y of ``ys``, x-major
    legal: np.ndarray  # (n_tools, n) bool
    boxes: np.ndarray  # the movable objects' boxes (analysis.model.scene_boxes.object_boxes)
    scene: tuple[float, float]  # width, height
    tool_boxes: np.ndarray  # each tool's box relative to its click (analysis.model.scene_boxes.tool_boxes)
    supports: np.ndarray  # where each tool rests under each object (analysis.model.scene_boxes.support_heights)
    tool_areas: np.ndarray  # each tool's area (analysis.model.prior.tool_areas)

    # derived once per grid (cached_property writes the instance __dict__, which a frozen dataclass allows)
    @cached_property
    def xs(self) -> np.ndarray:
        return np.asarray(np.unique(self.centres[:, 0]))

    @cached_property
    def ys(self) -> np.ndarray:
        return np.asarray(np.unique(self.centres[:, 1]))

    def area(self, tool: int) -> float:
        return float(self.legal[tool].sum()) * self.cell**2


def legal_grid(level: Level, cell: float = 5.0) -> LegalGrid:
    """The legality of every cell centre of the scene for every tool (about 1 s a level)."""
    prior = Prior(level)
    xs = np.arange(cell / 2, prior.width, cell)
    ys = np.arange(cell / 2, prior.height, cell)
    centres = np.array([(x, y) for x in xs for y in ys], dtype=float)
    legal = np.array([[prior.is_legal(t, x, y) for x, y in centres] for t in range(len(prior.tools))], dtype=bool)
    if not legal.any(axis=1).all():
        raise ValueError(f"level {level.id}: a tool has no legal click on the {cell:g}-unit grid")
    return LegalGrid(
        level.id,
        tuple(prior.tools),
        float(cell),
        centres,
        legal,
        object_boxes(level),
        (prior.width, prior.height),
        tool_boxes(level),
        support_heights(level),
        tool_areas(level),
    )


@dataclass(frozen=True)
class PriorScore:
    """Mean log-likelihood per first placement on one level: the prior's and the uniform density's."""

    level: str
    n: int
    prior: float
    uniform: float

    @property
    def gain(self) -> float:
        """Nats per placement by which the prior beats uniform (negative: worse than uniform)."""
        return self.prior - self.uniform


def prior_log_likelihoods(grid: LegalGrid, placements: Sequence[Placement], shape: PriorShape) -> np.ndarray:
    """log p(tool, x, y) of each placement under the object prior truncated to legal clicks."""
    tools = np.array([grid.tools.index(t) for t, _, _ in placements], dtype=int)
    xy = np.array([(x, y) for _, x, y in placements], dtype=float).reshape(-1, 2)
    if len(grid.xs) * len(grid.ys) != len(grid.centres):
        raise ValueError(f"level {grid.level_id}: the legality grid's centres are not a full x-by-y grid")
    rests = grid.supports if shape.support > 0 else None
    cells = object_densities_on_grid(grid.xs, grid.ys, grid.boxes, shape, grid.scene, grid.tool_boxes, rests)
    masses = (grid.legal * cells.reshape(len(grid.tools), -1)).sum(axis=1) * grid.cell**2  # Z of each tool
    at = object_densities(xy, grid.boxes, shape, grid.scene, grid.tool_boxes, rests)
    with np.errstate(divide="ignore", invalid="ignore"):  # a spread too narrow to reach a point: -inf
        log_w = np.log(size_weights(grid.tool_areas, shape.tool_size))  # tool_size 0: log(1/3), as before
        out = np.log(at[tools, np.arange(len(tools))]) - np.log(masses[tools]) + log_w[tools]
    return np.asarray(np.where(np.isnan(out), -np.inf, out))


def uniform_log_likelihoods(grid: LegalGrid, placements: Sequence[Placement]) -> np.ndarray:
    """log p(tool, x, y) of each placement under the uniform density over legal placements."""
    areas = np.array([grid.area(t) for t in range(len(grid.tools))])
    tools = [grid.tools.index(t) for t, _, _ in placements]
    return np.asarray(-np.log(areas[tools]) - math.log(len(grid.tools)))


def score_prior(
    grids: Mapping[str, LegalGrid], firsts: Mapping[str, Sequence[Placement]], shape: PriorShape
) -> list[PriorScore]:
    """Per level (in name order), the prior's and the uniform density's mean log-likelihood."""
    out = []
    for lv in sorted(set(firsts) & set(grids)):
        pts = firsts[lv]
        p = prior_log_likelihoods(grids[lv], pts, shape)
        u = uniform_log_likelihoods(grids[lv], pts)
        out.append(PriorScore(lv, len(pts), float(p.mean()), float(u.mean())))
    return out


def total(scores: Sequence[PriorScore], which: str = "prior") -> float:
    """Mean log-likelihood per placement over all levels (``which``: "prior" or "uniform")."""
    n = sum(s.n for s in scores)
    return float(sum(getattr(s, which) * s.n for s in scores) / max(1, n))
