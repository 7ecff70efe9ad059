"""Fit the full model's tuned parameters to people's first placements (``vtlab model fit``).

The parameters are epsilon (``act_threshold``), the prior spreads ``sigma_x`` and ``sigma_y`` and
the two collision-noise sigmas. The objective is the log-likelihood of every participant's *first*
placement on every level under the full model with an empty memory (the published fitting target):
per level, ``n_samples`` model first placements give a density (``analysis.sessions.density``),
evaluated at each person's first placement. Every parameter set sees the same random numbers on a
level (common random numbers), so differences between sets are not sampling noise of the seeds.

Search: coordinate search over a grid per parameter (each round sweeps every parameter in turn,
the others held at the best values so far), or the full grid. Evaluations run over a process pool
and are cached, so a point met twice costs nothing. Output: the fitted values, the likelihood
surface (every evaluated point) as CSV, and a picture of the sweeps.
"""

from __future__ import annotations

import argparse
import itertools
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from analysis.attempts import HumanAttempt
from analysis.model.agent import ModelState
from analysis.model.params import DEFAULT_PARAMS, ModelParams
from analysis.parallel import progress_bar, run_tasks
from analysis.sessions.density import DEFAULT_DENSITY, DensitySettings, PlacementDensity
from game.level import Level

FIT_PARAMS = ("act_threshold", "sigma_x", "sigma_y", "collision_direction", "collision_elasticity")
DEFAULT_GRID: dict[str, tuple[float, ...]] = {
    "act_threshold": (0.3, 0.5, 0.7, 0.9),
    "sigma_x": (10.0, 20.0, 40.0, 80.0),
    "sigma_y": (10.0, 20.0, 40.0, 80.0),
    "collision_direction": (0.05, 0.1, 0.2, 0.4),
    "collision_elasticity": (0.05, 0.1, 0.2, 0.4),
}
Point = tuple[float, ...]  # values of FIT_PARAMS, in that order


def first_placements(rows: Sequence[HumanAttempt]) -> dict[str, list[tuple[str, float, float]]]:
    """Per level: each participant's first placement (tool, x, y), participants in name order."""
    first: dict[tuple[str, str], HumanAttempt] = {}
    for r in rows:
        key = (r.Trial, r.ID)
        if key not in first or r.AttemptNum < first[key].AttemptNum:
            first[key] = r
    out: dict[str, list[tuple[str, float, float]]] = {}
    for (level, _), r in sorted(first.items()):
        out.setdefault(level, []).append((r.Tool, r.PosX, r.PosY))
    return out


@dataclass(frozen=True)
class EvalTask:
    level: Level
    params: ModelParams
    placements: tuple[tuple[str, float, float], ...]
    n_samples: int
    seed: int
    density: DensitySettings


def level_seed(seed: int, level_id: str) -> np.random.SeedSequence:
    """The same stream for every parameter set on a level (common random numbers)."""
    return np.random.SeedSequence([seed, zlib.crc32(level_id.encode())])


def evaluate_level(task: EvalTask) -> float:
    """Sum of log-densities of the people's first placements under the full model's first move."""
    state = ModelState(task.level, "full", task.params)
    samples = state.sample_next(task.n_samples, np.random.default_rng(level_seed(task.seed, task.level.id)))
    world = (task.level.world.width, task.level.world.height)
    density = PlacementDensity(samples, len(state.tools), world, task.density)
    return float(sum(density.log_density(state.tool_index(t), x, y) for t, x, y in task.placements))


@dataclass
class FitResult:
    """The best point, every evaluated point with its per-level log-likelihoods, and the sweeps."""

    best: dict[str, float]
    best_log_lik: float
    n_placements: int
    surface: dict[Point, dict[str, float]] = field(default_factory=dict)
    sweeps: list[tuple[int, str, list[float], list[float]]] = field(default_factory=list)  # round, name, xs, lls

    def total(self, point: Point) -> float:
        return float(sum(self.surface[point].values()))


class Fitter:
    """Evaluates parameter points on levels (cached, in parallel) for the search strategies."""

    def __init__(
        self,
        levels: Mapping[str, Level],
        firsts: Mapping[str, list[tuple[str, float, float]]],
        *,
        base: ModelParams = DEFAULT_PARAMS,
        n_samples: int = 100,
        seed: int = 0,
        workers: int = 1,
        density: DensitySettings = DEFAULT_DENSITY,
        progress: bool = False,
    ):
        self.levels = {lv: levels[lv] for lv in sorted(firsts) if lv in levels}
        if not self.levels:
            raise ValueError("no level with both a level file and people's first placements")
        for lv in self.levels:
            tools = set(self.levels[lv].tools)
            bad = sorted({t for t, _, _ in firsts[lv] if t not in tools})
            if bad:
                raise ValueError(f"level {lv}: people used tool(s) {', '.join(bad)} that the level file does not have")
        self.firsts = {lv: tuple(firsts[lv]) for lv in self.levels}
        self.base, self.n_samples, self.seed = base, n_samples, seed
        self.workers, self.density, self.progress = workers, density, progress
        self.surface: dict[Point, dict[str, float]] = {}

    def params(self, point: Point) -> ModelParams:
        return self.base.with_(**dict(zip(FIT_PARAMS, point, strict=True)))

    def evaluate(self, points: Sequence[Point]) -> list[float]:
        """Total log-likelihood of each point (new points are computed, in parallel)."""
        todo = [p for p in dict.fromkeys(points) if p not in self.surface]
        tasks = [
            EvalTask(self.levels[lv], self.params(p), self.firsts[lv], self.n_samples, self.seed, self.density)
            for p in todo
            for lv in self.levels
        ]
        with progress_bar(len(tasks), "fit", enabled=self.progress) as update:
            values = iter(run_tasks(evaluate_level, tasks, workers=self.workers, progress=update))
        for p in todo:
            self.surface[p] = {lv: next(values) for lv in self.levels}
        return [float(sum(self.surface[p].values())) for p in points]

    def _result(self, best: Point, sweeps: list[tuple[int, str, list[float], list[float]]]) -> FitResult:
        return FitResult(
            dict(zip(FIT_PARAMS, best, strict=True)),
            float(sum(self.surface[best].values())),
            sum(len(f) for f in self.firsts.values()),
            dict(self.surface),
            sweeps,
        )

    def coordinate(self, grid: Mapping[str, Sequence[float]], rounds: int = 2) -> FitResult:
        """Sweep each parameter over its grid in turn, keeping the best; stop early when a round changes nothing."""
        current: Point = tuple(float(getattr(self.base, n)) for n in FIT_PARAMS)
        best_ll = self.evaluate([current])[0]
        sweeps: list[tuple[int, str, list[float], list[float]]] = []
        for rnd in range(rounds):
            moved = False
            for i, name in enumerate(FIT_PARAMS):
                xs = sorted(set(float(v) for v in grid.get(name, ())) | {current[i]})
                points = [current[:i] + (x,) + current[i + 1 :] for x in xs]
                lls = self.evaluate(points)
                sweeps.append((rnd, name, xs, lls))
                j = int(np.argmax(lls))
                if lls[j] > best_ll:
                    current, best_ll, moved = points[j], lls[j], True
            if not moved:
                break
        return self._result(current, sweeps)

    def full_grid(self, grid: Mapping[str, Sequence[float]]) -> FitResult:
        """Every combination of the grid values (parameters without a grid stay at the base value)."""
        axes = [sorted(set(float(v) for v in grid.get(n, ()))) or [float(getattr(self.base, n))] for n in FIT_PARAMS]
        points = list(itertools.product(*axes))
        lls = self.evaluate(points)
        return self._result(points[int(np.argmax(lls))], [])


def parse_grid(
    specs: Sequence[str], base: Mapping[str, Sequence[float]] = DEFAULT_GRID
) -> dict[str, tuple[float, ...]]:
    """``name=v1,v2,...`` options on top of ``base``; ValueError naming the bad one."""
    grid = {k: tuple(v) for k, v in base.items()}
    for spec in specs:
        name, sep, values = spec.partition("=")
        name = name.strip()
        if not sep or name not in FIT_PARAMS:
            raise ValueError(f"--grid {spec!r}: write NAME=v1,v2,... with NAME one of {', '.join(FIT_PARAMS)}")
        try:
            grid[name] = tuple(float(v) for v in values.split(",") if v.strip())
        except ValueError:
            raise ValueError(f"--grid {spec!r}: the values must be numbers separated by commas") from None
        if not grid[name]:
            raise ValueError(f"--grid {spec!r}: give at least one value")
    return grid


def surface_rows(result: FitResult) -> list[dict[str, Any]]:
    """One row per evaluated point: the parameters, the total and per-level log-likelihoods."""
    rows = []
    for point, per_level in sorted(result.surface.items(), key=lambda kv: -sum(kv[1].values())):
        total = float(sum(per_level.values()))
        rows.append(
            {
                **dict(zip(FIT_PARAMS, point, strict=True)),
                "log_lik": total,
                "mean_log_lik": total / max(1, result.n_placements),
                **{f"log_lik_{lv}": v for lv, v in per_level.items()},
            }
        )
    return rows


def plot_sweeps(result: FitResult, path: Path) -> Path:
    """One panel per parameter: log-likelihood along each sweep of it, the fitted value marked."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.2 * len(FIT_PARAMS), 3.4), dpi=100)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.17, top=0.85, wspace=0.35)
    for ax, name in zip(fig.subplots(1, len(FIT_PARAMS)), FIT_PARAMS, strict=True):
        for rnd, swept, xs, lls in result.sweeps:
            if swept == name:
                ax.plot(xs, lls, marker="o", label=f"round {rnd + 1}")
        ax.axvline(result.best[name], color="grey", linestyle="--", linewidth=1)
        ax.set_xlabel(name)
        ax.set_title(f"fit {result.best[name]:g}", fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.axes[0].set_ylabel("log-likelihood of first placements")
    fig.suptitle(f"full model, {result.n_placements} first placements: best log-likelihood {result.best_log_lik:.1f}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png")
    return path


def write_fit(result: FitResult, out: Path) -> list[Path]:
    """fitted.csv (the best values), surface.csv (every point) and surface.png (the sweeps) in ``out``."""
    from analysis.sessions.summary import write_csv

    fitted = [{"parameter": n, "value": v} for n, v in result.best.items()]
    fitted += [
        {"parameter": "log_lik", "value": result.best_log_lik},
        {"parameter": "first_placements", "value": result.n_placements},
    ]
    paths = [write_csv(out / "fitted.csv", fitted), write_csv(out / "surface.csv", surface_rows(result))]
    if result.sweeps:
        paths.append(plot_sweeps(result, out / "surface.png"))
    return paths


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``vtlab model fit`` (for the command module that registers it)."""
    p.add_argument("--human", type=Path, required=True, help="human attempts CSV (published layout or export)")
    p.add_argument(
        "--levels",
        type=Path,
        action="append",
        required=True,
        help="folder of level files, vtlab or original format (may be repeated)",
    )
    p.add_argument("--level", action="append", default=None, metavar="ID", help="only these levels")
    p.add_argument("--method", choices=("coordinate", "grid"), default="coordinate")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=V1,V2,...",
        help=f"values to try for a parameter (defaults: {'; '.join(f'{k}={v}' for k, v in DEFAULT_GRID.items())})",
    )
    p.add_argument("--rounds", type=int, default=2, help="coordinate-search rounds (default 2)")
    p.add_argument("--samples", type=int, default=100, help="model first placements per level and point")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument(
        "--param",
        action="append",
        default=None,
        metavar="NAME=VALUE",
        help="fixed model parameter (the starting point for the fitted ones)",
    )
    p.add_argument("--out", type=Path, default=Path("model-fit"), help="folder for the results (default model-fit)")
    p.add_argument("--no-progress", action="store_true")


def main(args: argparse.Namespace) -> int:
    """``vtlab model fit``: run the fit from parsed arguments and print the fitted values."""
    from analysis.attempts import read_human
    from analysis.parallel import default_workers
    from game.level import load_levels

    base = ModelParams.from_strings(args.param or [])
    workers = default_workers() if args.workers is None else args.workers
    if workers < 1 or args.samples < 2 or args.rounds < 1:
        raise ValueError("--workers and --rounds must be >= 1, --samples >= 2")
    grid = parse_grid(args.grid)
    table_notes: list[str] = []
    rows = read_human(args.human, notes=table_notes)
    problems: list[str] = []
    levels = load_levels(*args.levels, problems=problems)
    firsts = first_placements(rows)
    if args.level:
        firsts = {lv: f for lv, f in firsts.items() if lv in args.level}
    skipped = sorted(set(firsts) - set(levels))
    for note in table_notes + problems + ([f"no level file for {', '.join(skipped)}: left out"] if skipped else []):
        print(f"note: {note}")
    fitter = Fitter(
        levels,
        firsts,
        base=base,
        n_samples=args.samples,
        seed=args.seed,
        workers=workers,
        progress=not args.no_progress,
    )
    result = fitter.coordinate(grid, args.rounds) if args.method == "coordinate" else fitter.full_grid(grid)
    print(
        f"fitted on {result.n_placements} first placements, {len(fitter.levels)} level(s), "
        f"{len(result.surface)} points: log-likelihood {result.best_log_lik:.2f}"
    )
    for name, value in result.best.items():
        print(f"  {name} = {value:g}")
    for path in write_fit(result, args.out):
        print(f"wrote {path}")
    return 0
