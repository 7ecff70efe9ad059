"""``vtlab model run`` and ``vtlab model fit``: many runs of the SSR model (or an ablation) over levels, into a CSV.

    vtlab model run --levels levels --variant full --runs 250 --seed 1 --out full.csv --workers 2
    vtlab model run --levels levels --level Basic --variant guess --runs 50 --seed 1 --out g.csv \\
        --scheduler tcp://10.0.0.5:8786

Rows are the published model layout (Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY) plus
variant, seed, success, reward; see ``analysis.model.records``. The same seed gives the same
file whether the runs go through a local pool or a Dask cluster.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from analysis.model.params import ModelParams
from analysis.model.records import write_records
from analysis.model.runner import run_many
from analysis.model.variants import VARIANTS
from analysis.parallel import progress_bar
from game.level import Level, load_levels
from vtlab.cli import CommandError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("model", help="run the Sample-Simulate-Remember model and its ablations")
    inner = p.add_subparsers(dest="model_command", metavar="SUBCOMMAND")
    inner.required = True
    _register_run(inner)
    _register_fit(inner)
    _register_report(inner)


def _register_fit(inner: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from analysis.fit import add_arguments
    from analysis.fit import main as fit_main

    f = inner.add_parser("fit", help="fit epsilon, sigma_x/y and collision noise to people's first placements")
    add_arguments(f)

    def fit(args: argparse.Namespace) -> int:
        try:
            return fit_main(args)
        except ValueError as exc:  # bad options, tables or parameters: one line, not a traceback
            raise CommandError(str(exc)) from None

    f.set_defaults(func=fit)


def _register_report(inner: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    r = inner.add_parser("report", help="docs/model.md: every variant and the published runs against people")
    r.add_argument("--human", type=Path, required=True, help="human attempts CSV (published layout or export)")
    r.add_argument("--levels", type=Path, action="append", required=True, help="folder of level files (repeatable)")
    r.add_argument("--published", type=Path, default=None, help="folder of the published model runs (optional)")
    r.add_argument("--runs", type=int, default=250, help="runs per level and variant (default 250)")
    r.add_argument("--seed", type=int, default=1)
    r.add_argument("--workers", type=int, default=1, help="local worker processes (default: 1)")
    r.add_argument("--reps", type=int, default=1000, help="bootstrap repetitions (default 1000)")
    r.add_argument("--variant", action="append", default=None, choices=list(VARIANTS), help="only these variants")
    r.add_argument("--sessions", type=Path, default=None, help="a markdown table of participants to include")
    r.add_argument("--out", type=Path, default=Path("docs/model.md"), help="markdown to write (default docs/model.md)")
    r.add_argument(
        "--work",
        type=Path,
        default=Path("docs/model/runs"),
        help="folder for the runs ({variant}.csv.gz; default docs/model/runs, kept in the repository)",
    )
    r.add_argument("--reuse", action="store_true", help="take the runs an earlier report left in --work")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=report)


def report(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from analysis.compare.model_doc import VARIANT_ORDER, build_model_doc
    from game.level import load_levels

    if args.runs < 1 or args.workers < 1:
        raise CommandError("--runs and --workers must be at least 1")
    problems: list[str] = []
    levels = load_levels(*args.levels, problems=problems)
    for problem in problems:
        print(f"note: {problem}")
    if not levels:
        raise CommandError(f"--levels: no level files in {', '.join(map(str, args.levels))}")
    variants = args.variant or list(VARIANT_ORDER)
    bar = tqdm(total=len(levels) * args.runs * len(variants), unit="run", disable=args.no_progress, file=sys.stderr)
    try:
        doc = build_model_doc(
            args.human,
            levels,
            args.out,
            published_dir=args.published,
            work=args.work,
            runs=args.runs,
            seed=args.seed,
            workers=args.workers,
            reps=args.reps,
            variants=variants,
            command=args.command_line,
            progress=bar.update,
            sessions_markdown=args.sessions.read_text(encoding="utf-8") if args.sessions else None,
            reuse=args.reuse,
        )
    finally:
        bar.close()
    print(f"wrote {doc.path} and {len(doc.pictures)} pictures in {doc.path.parent / doc.path.stem}")
    return 0


def _register_run(inner: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    r = inner.add_parser("run", help="model runs over levels, one CSV row per model attempt")
    r.add_argument(
        "--levels",
        type=Path,
        action="append",
        required=True,
        help="folder of level files, vtlab or original format (may be repeated)",
    )
    r.add_argument("--level", action="append", default=[], metavar="ID", help="only this level (repeatable)")
    r.add_argument("--variant", default="full", choices=list(VARIANTS), help="model or ablation (default: full)")
    r.add_argument("--runs", type=int, required=True, help="runs per level")
    r.add_argument("--seed", type=int, required=True, help="base seed; each run's seed derives from it")
    r.add_argument("--out", type=Path, required=True, help="CSV file to write")
    r.add_argument("--workers", type=int, default=1, help="local worker processes (default: 1)")
    r.add_argument("--scheduler", metavar="URL", help="a Dask scheduler, tcp://HOST:PORT (needs vtlab[dask])")
    r.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a model parameter, e.g. act_threshold=0.7 or max_time=10 (repeatable)",
    )
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=run)


def _select(levels_dirs: list[Path], wanted: list[str]) -> list[Level]:
    levels = load_levels(*levels_dirs)  # LevelError (one line per problem) if a folder or file is unusable
    where = ", ".join(map(str, levels_dirs))
    if not levels:
        raise CommandError(f"--levels {where}: no level files (*.json) found")
    unknown = [w for w in wanted if w not in levels]
    if unknown:
        raise CommandError(f"--level: no level {', '.join(unknown)} in {where}; there are {', '.join(levels)}")
    return [levels[w] for w in dict.fromkeys(wanted)] if wanted else list(levels.values())


def _params(pairs: list[str]) -> ModelParams:
    try:
        return ModelParams.from_strings(pairs)
    except ValueError as exc:
        raise CommandError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    if args.runs < 1:
        raise CommandError(f"--runs must be at least 1, got {args.runs}")
    if args.workers < 1:
        raise CommandError(f"--workers must be at least 1, got {args.workers}")
    if args.out.parent and not args.out.parent.exists():
        raise CommandError(f"--out {args.out}: the folder {args.out.parent} does not exist")
    levels = _select(args.levels, args.level)
    params = _params(args.param)
    total = len(levels) * args.runs
    start = time.perf_counter()
    try:
        with progress_bar(total, args.variant, enabled=not args.no_progress, unit="run") as update:
            rows = run_many(
                levels,
                args.variant,
                params,
                args.runs,
                args.seed,
                workers=args.workers,
                scheduler=args.scheduler,
                progress=update,
            )
    except RuntimeError as exc:  # e.g. Dask missing or its scheduler unreachable
        raise CommandError(str(exc)) from None
    n = write_records(args.out, rows)
    solved = sum(1 for r in rows if r.success)
    elapsed = time.perf_counter() - start
    print(f"{args.out}: {n} rows, {total} runs on {len(levels)} level(s), {solved} solved ({elapsed:.1f} s)")
    return 0
