"""Checks a level library must pass: valid, reference solutions solve, no action fails, not trivial.

The chance rate of a tool is the share of *legal* placements on a regular grid over the world that
solve the level; the level's chance rate is the mean over its three tools (a player who picks a
tool at random and clicks at a random legal spot). A level fails when that is ``MAX_CHANCE`` or more.
Grid cells are independent simulations, so they are spread over a process pool.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from analysis.parallel import default_workers, run_tasks
from game.level import Level, LevelError, load_level, parse_level
from game.simulate import Placement, simulate

MAX_CHANCE = 0.30
DEFAULT_GRID = 25


@dataclass(frozen=True)
class ToolChance:
    tool: str
    legal: int
    solved: int

    @property
    def rate(self) -> float | None:
        return self.solved / self.legal if self.legal else None


@dataclass
class LevelReport:
    """The outcome of every check on one level file; ``problems`` is empty when it passes."""

    path: str
    id: str | None = None
    content_hash: str | None = None
    valid: bool = False
    errors: list[str] = field(default_factory=list)
    solutions: list[dict[str, Any]] = field(default_factory=list)
    no_action_solved: bool | None = None
    chance: dict[str, ToolChance] = field(default_factory=dict)
    grid: int = 0
    problems: list[str] = field(default_factory=list)

    @property
    def chance_rate(self) -> float | None:
        rates = [c.rate for c in self.chance.values() if c.rate is not None]
        return sum(rates) / len(rates) if rates else None

    @property
    def passed(self) -> bool:
        return not self.problems

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["chance"] = {t: {**asdict(c), "rate": c.rate} for t, c in self.chance.items()}
        data["chance_rate"] = self.chance_rate
        data["passed"] = self.passed
        return data


def grid_points(level: Level, n: int) -> list[tuple[float, float]]:
    """Centres of an n x n grid of cells over the world (so no point lies on the border)."""
    w, h = level.world.width, level.world.height
    return [((i + 0.5) * w / n, (j + 0.5) * h / n) for j in range(n) for i in range(n)]


_WORKER_LEVELS: dict[str, Level] = {}


ChanceJob = tuple[dict[str, Any], str, str, list[tuple[float, float]]]
"""(level as JSON data, its content hash, tool, grid points): one task of the chance-rate pool."""


def _run_cells(job: ChanceJob) -> tuple[int, int]:
    """(legal, solved) over the job's points for one tool; runs in a worker, which caches parsed levels by hash."""
    data, key, tool, points = job
    level = _WORKER_LEVELS.get(key)
    if level is None:
        level = _WORKER_LEVELS[key] = parse_level(data, data["id"])
    legal = solved = 0
    for x, y in points:
        result = simulate(level, Placement(tool, x, y), record_every=0)
        if result.legal:
            legal += 1
            solved += result.solved
    return legal, solved


def _chance_jobs(level: Level, grid: int) -> list[ChanceJob]:
    # one job per grid row and tool: small enough to balance the pool, large enough to amortise pickling
    data = level.model_dump(mode="json")
    points = grid_points(level, grid)
    rows = [points[r * grid : (r + 1) * grid] for r in range(grid)]
    return [(data, level.content_hash, tool, row) for tool in level.tools for row in rows]


def _static_checks(report: LevelReport, level: Level) -> None:
    if not level.solutions:
        report.problems.append("no reference solution (add one to 'solutions')")
    for sol in level.solutions:
        result = simulate(level, Placement(sol.tool, sol.x, sol.y), record_every=0)
        entry = {
            "tool": sol.tool,
            "x": sol.x,
            "y": sol.y,
            "outcome": result.outcome.value,
            "success_time": result.success_time,
        }
        report.solutions.append(entry)
        if not result.solved:
            why = f" ({result.reason})" if result.reason else ""
            report.problems.append(
                f"reference solution {sol.tool} at ({sol.x:g}, {sol.y:g}) is {result.outcome.value}{why}"
            )
    report.no_action_solved = simulate(level, None, record_every=0).solved
    if report.no_action_solved:
        report.problems.append("solved with no action (the level needs no tool)")


def check_levels(
    paths: Iterable[str | Path], *, grid: int = DEFAULT_GRID, workers: int | None = None, max_chance: float = MAX_CHANCE
) -> list[LevelReport]:
    """Run every check on each level file; a file that does not load is reported, not raised."""
    reports: list[LevelReport] = []
    levels: list[tuple[LevelReport, Level]] = []
    for path in paths:
        report = LevelReport(path=str(path), grid=grid)
        reports.append(report)
        try:
            level = load_level(path)
        except LevelError as exc:
            report.errors = str(exc).splitlines()
            report.problems.append("invalid level file")
            continue
        report.valid, report.id, report.content_hash = True, level.id, level.content_hash
        levels.append((report, level))
    jobs = [(i, job) for i, (_, level) in enumerate(levels) for job in _chance_jobs(level, grid)]
    n_workers = max(1, workers if workers is not None else default_workers())
    outcomes = run_tasks(_run_cells, [job for _, job in jobs], workers=n_workers)
    tallies: dict[tuple[int, str], list[int]] = {}
    for (i, (_, _, tool, _)), (legal, solved) in zip(jobs, outcomes, strict=True):
        t = tallies.setdefault((i, tool), [0, 0])
        t[0] += legal
        t[1] += solved
    for i, (report, level) in enumerate(levels):
        _static_checks(report, level)
        report.chance = {tool: ToolChance(tool, *tallies.get((i, tool), [0, 0])) for tool in level.tools}
        rate = report.chance_rate
        if rate is None:
            report.problems.append("no legal placement on the chance grid")
        elif rate >= max_chance:
            report.problems.append(f"chance rate {rate:.1%} is not below {max_chance:.0%} (the level is too easy)")
    return reports

