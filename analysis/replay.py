"""Replay recorded attempts through vtlab's engine and count agreement with the recorded outcome.

The input is the published attempt table of the Virtual Tools experiment
(``ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace``; y-up world
coordinates, ``Trial`` = level id). Each placement is re-simulated noise-free, by default with
game.settings.DEFAULT (ORIGINAL_ENGINE: the original browser engine step by step), and its outcome compared with
``SuccessPlace``. Bad rows and rows for levels we
do not have are counted and listed, never fatal.

A recorded placement that vtlab's legality check refuses counts as refused, a failure, as the
original game counted it: every such row of the published data is a recorded failure (14 of the
6,103 placements; none of the 1,183 recorded successes is one), although 1 of the 14 (and 4 of the
held-out validation data's) would succeed if simulated, in vtlab and in chipmunk-js alike.
``simulate_illegal=True`` simulates them anyway (docs/fidelity.md).
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from game.level import Level, LevelError, level_files, load_level
from game.original import import_file
from game.settings import DEFAULT, WorldSettings
from game.simulate import Outcome, Placement, simulate

REQUIRED_COLUMNS = ("Trial", "Tool", "PosX", "PosY", "SuccessPlace")
_TRUE = {"true", "1", "1.0", "yes", "t"}
_FALSE = {"false", "0", "0.0", "no", "f"}


@dataclass(frozen=True)
class Attempt:
    """One recorded placement: ``line`` is its line number in the CSV file (header = 1)."""

    line: int
    level: str
    tool: str
    x: float
    y: float
    success: bool
    id: str = ""


@dataclass(frozen=True)
class Malformed:
    line: int
    problem: str


def _parse_bool(text: str) -> bool | None:
    t = text.strip().lower()
    if t in _TRUE:
        return True
    if t in _FALSE:
        return False
    return None


def parse_row(line: int, row: dict[str, str | None]) -> Attempt | Malformed:
    """One CSV row as an Attempt, or a Malformed naming the column that is wrong."""
    missing = [c for c in REQUIRED_COLUMNS if not (row.get(c) or "").strip()]
    if missing:
        return Malformed(line, f"empty or missing {', '.join(missing)}")
    try:
        x, y = float(row["PosX"] or ""), float(row["PosY"] or "")
    except ValueError:
        return Malformed(line, f"PosX/PosY must be numbers, got {row['PosX']!r}, {row['PosY']!r}")
    if not (math.isfinite(x) and math.isfinite(y)):
        return Malformed(line, f"PosX/PosY must be finite, got {x}, {y}")
    success = _parse_bool(row["SuccessPlace"] or "")
    if success is None:
        return Malformed(line, f"SuccessPlace must be True/False or 1/0, got {row['SuccessPlace']!r}")
    return Attempt(line, (row["Trial"] or "").strip(), (row["Tool"] or "").strip(), x, y, success,
                   (row.get("ID") or "").strip())


def read_attempts(path: str | Path) -> tuple[list[Attempt], list[Malformed]]:
    """All rows of an attempt CSV; raises ValueError only when the file or its header is unusable."""
    p = Path(path)
    try:
        handle = p.open(newline="", encoding="utf-8-sig")
    except OSError as exc:
        raise ValueError(f"{p}: cannot read: {exc.strerror}") from None
    attempts: list[Attempt] = []
    bad: list[Malformed] = []
    with handle:
        reader = csv.DictReader(handle)
        header = reader.fieldnames or []
        absent = [c for c in REQUIRED_COLUMNS if c not in header]
        if absent:
            raise ValueError(f"{p}: the header lacks column(s) {', '.join(absent)}; expected the published layout "
                             "ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace")
        try:
            for row in reader:
                parsed = parse_row(reader.line_num, row)
                (attempts if isinstance(parsed, Attempt) else bad).append(parsed)  # type: ignore[arg-type]
        except (csv.Error, UnicodeDecodeError) as exc:
            bad.append(Malformed(reader.line_num, f"unreadable CSV: {exc}"))
    return attempts, bad


def is_original_format(data: Any) -> bool:
    """The original game's files have a top-level ``world`` holding ``objects`` and ``gcond``."""
    return (isinstance(data, dict) and isinstance(data.get("world"), dict)
            and "objects" in data["world"] and "gcond" in data["world"])


def load_level_any(path: Path) -> Level:
    """A level file in vtlab's format or in the original game's (detected by content)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise LevelError(f"{path}: cannot read as JSON: {exc}") from None
    return import_file(path) if is_original_format(data) else load_level(path)


def load_level_dirs(dirs: Iterable[str | Path]) -> tuple[dict[str, Level], list[str]]:
    """Levels of several folders by id (later folders win) and the problems met while loading."""
    levels: dict[str, Level] = {}
    problems: list[str] = []
    for d in dirs:
        folder = Path(d)
        if not folder.is_dir():
            problems.append(f"{folder}: not a folder")
            continue
        for path in level_files(folder):
            try:
                level = load_level_any(path)
            except LevelError as exc:
                problems.append(str(exc))
                continue
            levels[level.id] = level
    return levels, problems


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


# --- the work done per attempt, in worker processes -------------------------------------------

_LEVELS: dict[str, Level] = {}
_SETTINGS: WorldSettings = DEFAULT
_SIMULATE_ILLEGAL = False


def _init_worker(levels: dict[str, Level], settings: WorldSettings, simulate_illegal: bool = False) -> None:
    global _LEVELS, _SETTINGS, _SIMULATE_ILLEGAL
    _LEVELS, _SETTINGS, _SIMULATE_ILLEGAL = levels, settings, simulate_illegal


def _replay_one(a: Attempt) -> tuple[bool, bool]:
    """(re-simulated success, legal). An illegal placement is refused (not solved), as the original game
    refused it; with simulate_illegal it is simulated anyway."""
    level = _LEVELS[a.level]
    res = simulate(level, Placement(a.tool, a.x, a.y), settings=_SETTINGS, record_every=0)
    if res.outcome is Outcome.ILLEGAL:
        if a.tool not in level.tools or not _SIMULATE_ILLEGAL:
            return False, False
        res = simulate(level, Placement(a.tool, a.x, a.y), settings=_SETTINGS, record_every=0,
                       check_legality=False)
        return res.solved, False
    return res.solved, True


def replay(attempts: Sequence[Attempt], levels: dict[str, Level], *, workers: int = 1,
           settings: WorldSettings = DEFAULT, simulate_illegal: bool = False) -> Report:
    """Re-simulate every attempt whose level is known; count agreement per level and in total."""
    report = Report()
    known = [a for a in attempts if a.level in levels]
    for a in attempts:
        if a.level not in levels:
            report.unknown_levels[a.level] = report.unknown_levels.get(a.level, 0) + 1
    if workers <= 1 or len(known) < 8:
        _init_worker(levels, settings, simulate_illegal)
        outcomes = [_replay_one(a) for a in known]
    else:
        used = {a.level: levels[a.level] for a in known}
        with ProcessPoolExecutor(workers, initializer=_init_worker,
                                 initargs=(used, settings, simulate_illegal)) as pool:
            outcomes = list(pool.map(_replay_one, known, chunksize=max(1, len(known) // (workers * 8))))
    for a, (solved, legal) in zip(known, outcomes, strict=True):
        tally = report.levels.setdefault(a.level, Tally())
        tally.add(a.success, solved, not legal)
        report.total.add(a.success, solved, not legal)
        if solved != a.success or not legal:
            report.disagreements.append({"line": a.line, "level": a.level, "tool": a.tool, "x": a.x, "y": a.y,
                                         "recorded": a.success, "simulated": solved, "legal": legal})
    return report


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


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
