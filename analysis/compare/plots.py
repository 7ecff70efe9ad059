"""The comparison's pictures, drawn with matplotlib's Agg canvas (no display, no pyplot state).

- per-level scatter of model against people, attempts and accuracy, with the identity line;
- cumulative solution curves (share solved within k placements) for people and each model;
- heat maps of a model's first and solving actions over a level's scene, human placements on top.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from analysis.attempts import MAX_ATTEMPTS, HumanAttempt, ModelAttempt
from analysis.compare.outcomes import Outcomes
from analysis.compare.scene import draw_scene
from analysis.compare.stats import Comparison, mean_curve
from game.level import Level

TOOL_MARKERS = ("o", "s", "^", "D", "v")
LABELS = {"attempts": "placements", "accuracy": "accuracy", "accuracy10": "solved within 10"}


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    # no bbox_inches="tight": it draws every figure twice, and the margins below are set by hand
    fig.savefig(path, format="png")
    return path


def _scatter_panel(ax: Axes, cmp: Comparison, measure: str) -> None:
    h, m = cmp.human[measure], cmp.model[measure]
    # people may place more than 10 times; widen the square to fit them
    lo, hi = (1.0, max(float(MAX_ATTEMPTS), *h, *m)) if measure == "attempts" else (0.0, 1.0)
    ax.plot([lo, hi], [lo, hi], color="grey", linestyle="--", linewidth=1, label="identity")
    hci, mci = cmp.human_level_ci.get(measure), cmp.model_level_ci.get(measure)
    xerr = np.abs(hci - h) if hci is not None and np.all(np.isfinite(hci)) else None
    yerr = np.abs(mci - m) if mci is not None and np.all(np.isfinite(mci)) else None
    ax.errorbar(h, m, xerr=xerr, yerr=yerr, fmt="o", color="tab:blue", ecolor="lightsteelblue", markersize=5)
    for x, y, name in zip(h, m, cmp.levels, strict=True):
        ax.annotate(name, (x, y), fontsize=6, xytext=(3, 3), textcoords="offset points")
    r, e = cmp.r.get(measure), cmp.rmse.get(measure)
    title = LABELS[measure]
    if r is not None and e is not None:
        title += f"\nr = {r.fmt()}, RMSE = {e.fmt()}"
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(f"people: {LABELS[measure]}")
    ax.set_ylabel(f"{cmp.variant}: {LABELS[measure]}")
    pad = 0.05 * (hi - lo)
    ax.set_xlim(lo - pad, hi + pad)
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_aspect("equal")


def scatter(cmp: Comparison, path: Path) -> Path:
    """Per-level model-vs-people scatter for attempts and accuracy, with 95 % bootstrap error bars."""
    fig = _figure(10, 5.4)
    fig.subplots_adjust(left=0.08, right=0.97, bottom=0.11, top=0.82, wspace=0.3)
    for ax, measure in zip(fig.subplots(1, 2), ("attempts", "accuracy"), strict=True):
        _scatter_panel(ax, cmp, measure)
    fig.suptitle(f"{cmp.variant} against people ({len(cmp.levels)} levels)")
    return _save(fig, path)


def cumulative(
    human: Mapping[str, Outcomes], models: Mapping[str, Mapping[str, Outcomes]], levels: list[str], path: Path
) -> Path:
    """Share of levels' players solved after k placements (k = 1..10), averaged over ``levels``."""
    fig = _figure(6, 4.5)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.12, top=0.9)
    ax = fig.subplots()
    k = np.arange(1, MAX_ATTEMPTS + 1)
    ax.plot(k, mean_curve(human, levels), color="black", linewidth=2.5, marker="o", label="people")
    for name, groups in models.items():
        shared = [lv for lv in levels if lv in groups]
        ax.plot(k, mean_curve(groups, shared), marker=".", label=name)
    ax.set_xlabel("placements k")
    ax.set_ylabel("share solved within k")
    ax.set_ylim(0, 1)
    ax.set_xticks(k)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"cumulative solution curves ({len(levels)} levels)")
    return _save(fig, path)


def _heat_panel(
    ax: Axes,
    level: Level | None,
    world: tuple[float, float],
    model: Sequence[ModelAttempt],
    human: Sequence[HumanAttempt],
    title: str,
) -> None:
    w, h = world
    if level is not None:
        draw_scene(ax, level)
    if model:
        xs = np.array([r.PosX for r in model])
        ys = np.array([r.PosY for r in model])
        counts, xe, ye = np.histogram2d(xs, ys, bins=30, range=[[0, w], [0, h]])
        masked = np.ma.masked_equal(counts.T, 0)
        mesh = ax.pcolormesh(xe, ye, masked, cmap="magma_r", alpha=0.75, zorder=1)
        ax.figure.colorbar(mesh, ax=ax, fraction=0.046, pad=0.04, label="model runs")
    tools = sorted({r.Tool for r in human} | {r.Tool for r in model})
    for i, tool in enumerate(tools):
        pts = [(r.PosX, r.PosY) for r in human if r.Tool == tool]
        if pts:
            px, py = zip(*pts, strict=True)
            ax.scatter(
                px,
                py,
                marker=TOOL_MARKERS[i % len(TOOL_MARKERS)],
                s=18,
                facecolors="none",
                edgecolors="tab:cyan",
                linewidths=1,
                zorder=2,
                label=f"people, {tool}",
            )
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")
    ax.set_title(f"{title}\nmodel n = {len(model)}, people n = {len(human)}", fontsize=9)
    if human:
        ax.legend(fontsize=6, loc="upper right")


def heatmap(
    level_id: str,
    variant: str,
    level: Level | None,
    model_first: Sequence[ModelAttempt],
    model_solving: Sequence[ModelAttempt],
    human_first: Sequence[HumanAttempt],
    human_solving: Sequence[HumanAttempt],
    path: Path,
) -> Path:
    """Two panels over the scene: the model's first actions with people's first placements, and the
    model's solving actions with people's solving placements."""
    world = (level.world.width, level.world.height) if level is not None else (600.0, 600.0)
    fig = _figure(11, 5.4)
    fig.subplots_adjust(left=0.05, right=0.97, bottom=0.07, top=0.83, wspace=0.25)
    a, b = fig.subplots(1, 2)
    _heat_panel(a, level, world, model_first, human_first, "first actions")
    _heat_panel(b, level, world, model_solving, human_solving, "solving actions")
    fig.suptitle(f"{level_id}: {variant}")
    return _save(fig, path)
