"""``vtlab analysis replay --attempts FILE.csv --levels DIR [--levels DIR ...] [--json] [--workers N]
[--set NAME=VALUE ...]``.

Re-simulates recorded placements and prints how often the outcome agrees with the recording.
The engine is the default, game.settings.ORIGINAL_ENGINE, which follows the original browser engine step by
step. ``--set`` changes engine settings (game.settings.WorldSettings fields; values are JSON), e.g.
``--set original_narrow_phase=false`` for Chipmunk 7's own contacts (CHIPMUNK7_CONTACTS).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from analysis.parallel import default_workers
from analysis.replay import format_table, read_attempts, replay
from game.level import load_levels
from game.settings import DEFAULT, WorldSettings
from vtlab.cli import CommandError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("replay", help="re-simulate recorded placements and measure agreement with their outcomes")
    p.add_argument("--attempts", type=Path, required=True, help="attempt CSV (published layout or vtlab's export)")
    p.add_argument("--levels", type=Path, action="append", required=True,
                   help="folder of level files, vtlab or original format (may be given several times)")
    p.add_argument("--workers", type=int, default=None, help="processes to use (default: all cores)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--simulate-illegal", action="store_true",
                   help="simulate placements vtlab's legality check refuses (default: counted as refused, a failure)")
    p.add_argument("--set", dest="changes", action="append", default=[], metavar="NAME=VALUE",
                   help="change an engine setting (WorldSettings field, JSON value); may be repeated")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        attempts, malformed = read_attempts(args.attempts)
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    problems: list[str] = []
    levels = load_levels(*args.levels, problems=problems)
    if not levels:
        raise CommandError("no usable level in " + ", ".join(map(str, args.levels))
                           + (": " + "; ".join(problems) if problems else ""))
    workers = args.workers if args.workers is not None else default_workers()
    if workers < 1:
        raise CommandError("--workers must be at least 1")
    report = replay(attempts, levels, workers=workers, settings=settings_from(args.changes),
                    simulate_illegal=args.simulate_illegal)
    report.malformed = malformed
    report.level_problems = problems
    if args.json:
        print(json.dumps(report.to_json()))
    else:
        print(format_table(report))
    return 0


def settings_from(changes: list[str]) -> WorldSettings:
    """The default settings with ``NAME=VALUE`` changes; a bad name or value is a one-line CommandError."""
    updates: dict[str, object] = {}
    for change in changes:
        name, sep, raw = change.partition("=")
        if not sep:
            raise CommandError(f"--set {change!r}: expected NAME=VALUE, e.g. original_narrow_phase=false")
        try:
            updates[name.strip()] = json.loads(raw)
        except json.JSONDecodeError:
            updates[name.strip()] = raw
    try:
        return DEFAULT.with_(**updates)
    except (TypeError, ValueError) as exc:
        fields = ", ".join(DEFAULT.as_dict())
        raise CommandError(f"--set: {exc} (settings are: {fields})") from None
