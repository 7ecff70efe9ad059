"""Replay recorded attempts through vtlab's engine and count agreement with the recorded outcome.

The input is a human attempt table (the published layout ``ID,Trial,AttemptNum,Tool,PosX,PosY,Time,
SuccessTrial,TrialOrder,SuccessPlace`` or vtlab's export; y-up world coordinates, ``Trial`` = level
id), read by ``analysis.attempts.read_human`` keeping every recorded row. Each placement is
re-simulated noise-free, by default with game.settings.DEFAULT (ORIGINAL_ENGINE: the original
browser engine step by step), and its outcome compared with ``SuccessPlace``. Bad rows and rows for
levels we do not have are counted and listed, never fatal.

A recorded placement that vtlab's legality check refuses counts as refused, a failure, as the
original game counted it: every such row of the published data is a recorded failure (14 of the
6,103 placements; none of the 1,183 recorded successes is one), although 1 of the 14 (and 4 of the
held-out validation data's) would succeed if simulated, in vtlab and in chipmunk-js alike.
``simulate_illegal=True`` simulates them anyway (docs/fidelity.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from analysis.attempts import HumanAttempt, Malformed, read_human
from analysis.parallel import run_tasks
from game.level import Level
from game.settings import DEFAULT, WorldSettings
from game.simulate import Outcome, Placement, simulate

BATCH = 64  # placements per task: one level's worth of pickling for many placements


def read_attempts(path: str | Path) -> tuple[list[HumanAttempt], list[Malformed]]:
    """Every recorded placement of an attempt table (practice and repeated rows included) and the rows
    that could not be read; raises TableError (a ValueError) only when the file or its header is unusable."""
    malformed: list[Malformed] = []
    rows = read_human(path, include_practice=True, dedupe=False, malformed=malformed)
    return rows, malformed


@dataclass
class Tally:
    n: int = 0
    agree: int = 0
    success_reproduced: int = 0  # recorded success, re-simulated success
    recorded_success: int = 0
    false_success: int = 0  # recorded failure, re-simulated success
    illegal: int = 0  # an illegal placement (refused, so a failure; simulated anyway with simulate_illegal)

    @property
    def rate(self) -> float | None:
        return self.agree / self.n if self.n else None

    def add(self, recorded: bool, simulated: bool, illegal: bool) -> None:
        self.n += 1
        self.agree += recorded == simulated
        self.recorded_success += recorded
        self.success_reproduced += recorded and simulated
        self.false_success += (not recorded) and simulated
        self.illegal += illegal


@dataclass
class Report:
    levels: dict[str, Tally] = field(default_factory=dict)
    total: Tally = field(default_factory=Tally)
    unknown_levels: dict[str, int] = field(default_factory=dict)
    malformed: list[Malformed] = field(default_factory=list)
    level_problems: list[str] = field(default_factory=list)
    disagreements: list[dict[str, Any]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        def brief(t: Tally) -> dict[str, Any]:
            return {"n": t.n, "agree": t.agree, "rate": t.rate}

        return {
            "levels": {k: brief(v) for k, v in sorted(self.levels.items())},
            "total": brief(self.total),
            "detail": {k: {"recorded_success": v.recorded_success, "success_reproduced": v.success_reproduced,
                           "false_success": v.false_success, "illegal": v.illegal}
                       for k, v in sorted(self.levels.items())},
            "unknown_levels": dict(sorted(self.unknown_levels.items())),
            "malformed": [{"line": m.line, "problem": m.problem} for m in self.malformed],
            "level_problems": self.level_problems,
            "disagreements": self.disagreements,
        }


@dataclass(frozen=True)
class ReplayBatch:
    """Placements of one level to re-simulate in one worker (a task of ``run_tasks``)."""

    level: Level
    settings: WorldSettings
    placements: tuple[tuple[str, float, float], ...]
    simulate_illegal: bool = False


def replay_batch(batch: ReplayBatch) -> list[tuple[bool, bool]]:
    """(re-simulated success, legal) per placement. An illegal placement is refused (not solved), as the
    original game refused it; with ``simulate_illegal`` it is simulated anyway."""
    out: list[tuple[bool, bool]] = []
    level = batch.level
    for tool, x, y in batch.placements:
        res = simulate(level, Placement(tool, x, y), settings=batch.settings, record_every=0)
        if res.outcome is not Outcome.ILLEGAL:
            out.append((res.solved, True))
        elif tool not in level.tools or not batch.simulate_illegal:
            out.append((False, False))
        else:
            res = simulate(level, Placement(tool, x, y), settings=batch.settings, record_every=0, check_legality=False)
            out.append((res.solved, False))
    return out


def replay(
    attempts: Sequence[HumanAttempt],
    levels: dict[str, Level],
    *,
    workers: int = 1,
    settings: WorldSettings = DEFAULT,
    simulate_illegal: bool = False,
) -> Report:
    """Re-simulate every attempt whose level is known; count agreement per level and in total."""
    report = Report()
    by_level: dict[str, list[int]] = {}  # level -> indices into attempts, in input order
    for i, a in enumerate(attempts):
        if a.Trial in levels:
            by_level.setdefault(a.Trial, []).append(i)
        else:
            report.unknown_levels[a.Trial] = report.unknown_levels.get(a.Trial, 0) + 1
    chunks = [(lv, idx[k : k + BATCH]) for lv, idx in by_level.items() for k in range(0, len(idx), BATCH)]
    batches = [
        ReplayBatch(
            levels[lv],
            settings,
            tuple((attempts[i].Tool, attempts[i].PosX, attempts[i].PosY) for i in idx),
            simulate_illegal,
        )
        for lv, idx in chunks
    ]
    outcomes: dict[int, tuple[bool, bool]] = {}
    for (_, idx), results in zip(chunks, run_tasks(replay_batch, batches, workers=workers), strict=True):
        outcomes.update(zip(idx, results, strict=True))
    for i in sorted(outcomes):
        a, (solved, legal) = attempts[i], outcomes[i]
        tally = report.levels.setdefault(a.Trial, Tally())
        tally.add(a.SuccessPlace, solved, not legal)
        report.total.add(a.SuccessPlace, solved, not legal)
        if solved != a.SuccessPlace or not legal:
            report.disagreements.append({"line": a.line, "level": a.Trial, "tool": a.Tool, "x": a.PosX, "y": a.PosY,
                                         "recorded": a.SuccessPlace, "simulated": solved, "legal": legal})
    return report


def format_table(report: Report) -> str:
    """A plain-text table: per level n, agreement, successes reproduced, false successes."""
    lines = [f"{'level':<14} {'n':>5} {'agree':>6} {'rate':>7} {'succ':>9} {'false+':>6} {'illegal':>7}"]

    def row(name: str, t: Tally) -> str:
        rate = f"{100 * t.rate:6.1f}%" if t.rate is not None else "     - "
        return (f"{name:<14} {t.n:>5} {t.agree:>6} {rate} {t.success_reproduced:>4}/{t.recorded_success:<4} "
                f"{t.false_success:>6} {t.illegal:>7}")

    for name, t in sorted(report.levels.items()):
        lines.append(row(name, t))
    lines.append(row("TOTAL", report.total))
    if report.unknown_levels:
        lines.append("unknown levels (rows skipped): "
                     + ", ".join(f"{k or '<empty>'} ({v})" for k, v in sorted(report.unknown_levels.items())))
    if report.malformed:
        lines.append(f"malformed rows: {len(report.malformed)}")
        lines.extend(f"  line {m.line}: {m.problem}" for m in report.malformed[:20])
        if len(report.malformed) > 20:
            lines.append(f"  ... and {len(report.malformed) - 20} more")
    lines.extend(f"level problem: {p}" for p in report.level_problems)
    return "\n".join(lines)
