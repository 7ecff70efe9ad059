"""``vtlab analysis compare --human FILE.csv --model FILE.csv [--model ...] --out DIR``.

Per-level attempts and accuracy of people and models, RMSE and Pearson r across levels with 95 %
bootstrap intervals, the ablation table, pictures, written as a Markdown report with PNGs and CSVs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from analysis.compare.report import build_report
from analysis.compare.stats import ablation_rows
from vtlab.cli import CommandError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("compare", help="compare model attempts with people's: statistics, pictures, report")
    p.add_argument("--human", type=Path, required=True, help="human attempts CSV (published layout or vtlab's export)")
    p.add_argument(
        "--model",
        type=Path,
        action="append",
        required=True,
        help="model attempts CSV (Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY[,variant,...]); "
        "repeat for several variants",
    )
    p.add_argument("--out", type=Path, required=True, help="folder for report.md, PNGs and CSV tables")
    p.add_argument(
        "--levels",
        type=Path,
        action="append",
        default=None,
        help="folder of level files to draw scenes under the heat maps (may be repeated)",
    )
    p.add_argument(
        "--heatmap",
        action="append",
        default=None,
        metavar="LEVEL",
        help="level to draw heat maps for (repeatable; 'all' for every level; default: the first four)",
    )
    p.add_argument("--reps", type=int, default=1000, help="bootstrap repetitions (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    p.add_argument("--no-pictures", action="store_true", help="write the tables and report.md only")
    p.add_argument(
        "--session-kind",
        action="append",
        default=None,
        choices=("live", "test", "pilot"),
        help="vtlab export only: keep sessions of this kind (repeatable; default: all)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.reps < 0:
        raise CommandError("--reps must be 0 (no intervals) or more")
    for path in [args.human, *args.model]:
        if not path.is_file():
            raise CommandError(f"{path}: no such file")
    for folder in args.levels or []:
        if not folder.is_dir():
            raise CommandError(f"--levels {folder}: not a folder")
    report = build_report(  # a bad table (TableError) is reported in one line by vtlab.cli
        args.human,
        args.model,
        args.out,
        levels_dirs=args.levels,
        heatmap_levels=args.heatmap,
        reps=args.reps,
        seed=args.seed,
        pictures=not args.no_pictures,
        kinds=args.session_kind,
    )
    for row in ablation_rows(report.comparisons):
        cells = [f"{row['variant']}:", f"placements {_text(row.get('mean_attempts'))}"]
        if row["variant"] != "Human":
            cells += [f"RMSE {_text(row.get('rmse_attempts'))}", f"r(accuracy) {_text(row.get('r_accuracy'))}"]
        print("  ".join(cells))
    for note in report.notes:
        print(f"note: {note}")
    print(f"report: {report.out / 'report.md'} ({len(report.files)} files)")
    return 0


def _text(v: object) -> str:
    fmt = getattr(v, "fmt", None)
    return str(fmt()) if callable(fmt) else "n/a"
