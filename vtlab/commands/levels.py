"""``vtlab levels``: import/export the original format, check a level library, render pictures, write the schema.

vtlab levels import SRC... --out DIR        original game files -> vtlab level files
vtlab levels export SRC... --out DIR        vtlab level files -> original game files
vtlab levels check DIR [--json] [--grid N] [--workers N]
vtlab levels render LEVEL --out FILE.png [--tool NAME --x X --y Y]
vtlab levels render --all DIR --out SHEET.png
vtlab levels schema [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from game import original
from game.level import LevelError, json_schema, level_files, load_level, write_level
from game.simulate import Placement
from vtlab.cli import CommandError
from vtlab.commands.simulate import DEFAULT_LEVELS, resolve_level
from vtlab.level_checks import DEFAULT_GRID, MAX_CHANCE, LevelReport, check_levels


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("levels", help="import, export, check, render and generate level files")
    lsub = p.add_subparsers(dest="levels_command", metavar="SUBCOMMAND")
    lsub.required = True

    from analysis.generators.cli import register_generate

    register_generate(lsub, error=CommandError)  # vtlab levels generate TEMPLATE --n N --seed S --out DIR

    imp = lsub.add_parser("import", help="convert original Virtual Tools level files into vtlab's format")
    imp.add_argument("sources", nargs="+", type=Path, metavar="SRC", help="original .json files or folders of them")
    imp.add_argument("--out", type=Path, required=True, help="folder to write <id>.json files into")
    imp.set_defaults(func=run_import)

    exp = lsub.add_parser("export", help="write vtlab level files in the original game's format")
    exp.add_argument("sources", nargs="+", type=Path, metavar="SRC", help="vtlab level files or folders of them")
    exp.add_argument("--out", type=Path, required=True, help="folder to write <id>.json files into")
    exp.set_defaults(func=run_export)

    chk = lsub.add_parser("check", help="check every level of a folder (exit 1 when one fails)")
    chk.add_argument("directory", type=Path, metavar="DIR")
    chk.add_argument("--json", action="store_true", help="print one JSON report")
    chk.add_argument(
        "--grid",
        type=int,
        default=DEFAULT_GRID,
        help=f"chance grid size per axis, N x N placements per tool (default {DEFAULT_GRID})",
    )
    chk.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    chk.add_argument(
        "--max-chance",
        type=float,
        default=MAX_CHANCE,
        help=f"a level fails at this chance rate or above (default {MAX_CHANCE})",
    )
    chk.set_defaults(func=run_check)

    ren = lsub.add_parser("render", help="draw a level (optionally a placement and its paths) as a PNG")
    ren.add_argument("level", nargs="?", help="a level file, or a level id in --levels")
    ren.add_argument("--all", type=Path, metavar="DIR", help="draw every level of DIR as one contact sheet")
    ren.add_argument("--levels", type=Path, default=DEFAULT_LEVELS, help="folder of level files (default: levels)")
    ren.add_argument("--out", type=Path, required=True, help="the PNG file to write")
    ren.add_argument("--tool")
    ren.add_argument("--x", type=float)
    ren.add_argument("--y", type=float)
    ren.add_argument("--size", type=int, default=600, help="picture size in pixels (default 600)")
    ren.add_argument("--columns", type=int, default=5, help="contact sheet columns (default 5)")
    ren.set_defaults(func=run_render)

    sch = lsub.add_parser("schema", help="write the level format's JSON Schema")
    sch.add_argument("--out", type=Path, help="file to write (default: standard output)")
    sch.set_defaults(func=run_schema)


def _expand(sources: list[Path]) -> list[Path]:
    files: list[Path] = []
    for src in sources:
        if src.is_dir():
            files.extend(level_files(src))
        elif src.exists():
            files.append(src)
        else:
            raise CommandError(f"{src}: no such file or folder")
    if not files:
        raise CommandError("no .json files found in " + ", ".join(map(str, sources)))
    return files


def run_import(args: argparse.Namespace) -> int:
    args.out.mkdir(parents=True, exist_ok=True)
    failed = 0
    for path in _expand(args.sources):
        try:
            level = original.import_file(path)
        except LevelError as exc:
            print(exc, file=sys.stderr)
            failed += 1
            continue
        write_level(level, args.out / f"{level.id}.json")
        print(f"{path} -> {args.out / (level.id + '.json')}")
    return 1 if failed else 0


def run_export(args: argparse.Namespace) -> int:
    args.out.mkdir(parents=True, exist_ok=True)
    failed = 0
    for path in _expand(args.sources):
        try:
            level = load_level(path)
        except LevelError as exc:
            print(exc, file=sys.stderr)
            failed += 1
            continue
        target = args.out / f"{level.id}.json"
        target.write_text(json.dumps(original.to_original(level), indent=1) + "\n", encoding="utf-8")
        print(f"{path} -> {target}")
    return 1 if failed else 0


def _report_line(r: LevelReport) -> str:
    name = r.id or Path(r.path).stem
    if not r.valid:
        return f"FAIL {name}: invalid\n" + "\n".join(f"     {e}" for e in r.errors)
    sols = ", ".join(f"{s['tool']}@({s['x']:g},{s['y']:g}) {s['outcome']}" for s in r.solutions) or "none"
    tools = " ".join(
        f"{c.tool} {c.rate:.1%} ({c.solved}/{c.legal})" if c.rate is not None else f"{c.tool} -"
        for c in r.chance.values()
    )
    rate = "-" if r.chance_rate is None else f"{r.chance_rate:.1%}"
    head = "ok  " if r.passed else "FAIL"
    no_action = "SOLVED" if r.no_action_solved else "not solved"
    line = f"{head} {name}: no action {no_action}; solutions {sols}; chance {rate} [{tools}]"
    return line + "".join(f"\n     problem: {p}" for p in r.problems)


def run_check(args: argparse.Namespace) -> int:
    if not args.directory.is_dir():
        raise CommandError(f"{args.directory}: not a folder of level files")
    if args.grid < 1 or args.grid > 200:
        raise CommandError("--grid must be between 1 and 200")
    if args.workers is not None and args.workers < 1:
        raise CommandError("--workers must be at least 1")
    paths = level_files(args.directory)
    if not paths:
        raise CommandError(f"{args.directory}: no level files (*.json)")
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    reports = check_levels(paths, grid=args.grid, workers=workers, max_chance=args.max_chance)
    failed = [r for r in reports if not r.passed]
    if args.json:
        print(
            json.dumps(
                {
                    "grid": args.grid,
                    "max_chance": args.max_chance,
                    "passed": not failed,
                    "levels": [r.to_json() for r in reports],
                },
                indent=1,
            )
        )
    else:
        for r in reports:
            print(_report_line(r))
        print(f"{len(reports) - len(failed)} of {len(reports)} levels pass (chance grid {args.grid}x{args.grid})")
    return 1 if failed else 0


def run_render(args: argparse.Namespace) -> int:
    from vtlab.render import contact_sheet, render_level, save  # Pillow is only needed here

    if not 16 <= args.size <= 4000:
        raise CommandError("--size must be between 16 and 4000 pixels")
    if args.all is not None:
        if args.level or args.tool:
            raise CommandError("--all draws a contact sheet; give no LEVEL and no placement with it")
        levels = [load_level(p) for p in level_files(args.all)]
        if not levels:
            raise CommandError(f"{args.all}: no level files (*.json)")
        save(contact_sheet(levels, tile=max(16, args.size // args.columns), columns=max(1, args.columns)), args.out)
        print(f"{len(levels)} levels -> {args.out}")
        return 0
    if not args.level:
        raise CommandError("give a LEVEL to draw, or --all DIR for a contact sheet")
    level = resolve_level(args.level, args.levels)
    given = [v is not None for v in (args.tool, args.x, args.y)]
    if any(given) and not all(given):
        raise CommandError("a placement needs all of --tool, --x and --y")
    placement = Placement(args.tool, args.x, args.y) if all(given) else None
    image, result = render_level(level, placement, size=args.size)
    save(image, args.out)
    summary = ""
    if result is not None:
        summary = f" ({result.outcome.value}{': ' + result.reason if result.reason else ''})"
    print(f"{level.id}{summary} -> {args.out}")
    return 0


def run_schema(args: argparse.Namespace) -> int:
    text = json.dumps(json_schema(), indent=1) + "\n"
    if args.out is None:
        sys.stdout.write(text)
    else:
        args.out.write_text(text, encoding="utf-8")
        print(f"level schema -> {args.out}")
    return 0
