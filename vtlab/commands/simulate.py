"""``vtlab simulate LEVEL --tool NAME --x X --y Y [--json]``: one authoritative run."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from game import Placement, simulate
from game.level import Level, load_level
from vtlab.cli import CommandError

DEFAULT_LEVELS = Path("levels")


def resolve_level(spec: str, levels_dir: Path = DEFAULT_LEVELS) -> Level:
    """A level given as a file path or as a level id in ``levels_dir``."""
    path = Path(spec)
    if path.suffix == ".json" or path.exists():
        return load_level(path)
    candidate = levels_dir / f"{spec}.json"
    if not candidate.exists():
        raise CommandError(f"no level {spec!r}: not a file, and {candidate} does not exist")
    return load_level(candidate)


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("simulate", help="simulate one placement on a level")
    p.add_argument("level", help="a level file, or a level id in --levels")
    p.add_argument("--levels", type=Path, default=DEFAULT_LEVELS, help="folder of level files (default: levels)")
    p.add_argument("--tool", required=True)
    p.add_argument("--x", type=float, required=True)
    p.add_argument("--y", type=float, required=True)
    p.add_argument("--json", action="store_true", help="print the full result (with trajectory) as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    level = resolve_level(args.level, args.levels)
    result = simulate(level, Placement(args.tool, args.x, args.y))
    if args.json:
        print(json.dumps(result.to_json()))
        return 0
    if not result.legal:
        print(f"{level.id}: illegal placement: {result.reason}")
        return 0
    line = f"{level.id}: {result.outcome.value}"
    if result.success_time is not None:
        line += f" at {result.success_time:.1f} s"
    dists = ", ".join(f"{k} {v:.1f}" for k, v in result.min_distance.items())
    line += f"; min distance to goal: {dists} (no action: {result.baseline_distance:.1f}); reward {result.reward:.3f}"
    print(line)
    return 0
