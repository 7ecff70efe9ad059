"""``vtlab analysis sessions --attempts FILE.csv --levels DIR [--variant V ...] [--out DIR] [--out-markdown FILE]
[--workers N | --scheduler tcp://HOST:PORT]``.

Replays each participant's session against the model, placement by placement: log-likelihood and
percentile of every human placement under the model's predictive distribution, summaries per
participant and level, and which variant explains each participant best.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from analysis.attempts import TableError, read_human
from analysis.model.params import ModelParams
from analysis.model.variants import VARIANTS
from analysis.parallel import default_workers
from analysis.sessions.density import DensitySettings
from analysis.sessions.run import DEFAULT_LOOKS_FACTOR, DEFAULT_POOL_FACTOR, DEFAULT_SAMPLES, replay_sessions
from analysis.sessions.summary import format_summary, participants_markdown, write_outputs
from game.level import load_levels
from vtlab.cli import CommandError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("sessions", help="replay participants' sessions against the model, attempt by attempt")
    p.add_argument("--attempts", type=Path, required=True, help="human attempts CSV (published layout or export)")
    p.add_argument(
        "--levels",
        type=Path,
        action="append",
        required=True,
        help="folder of level files, vtlab or original format (may be repeated)",
    )
    p.add_argument(
        "--variant",
        action="append",
        choices=list(VARIANTS),
        default=None,
        help="model variant to test (repeatable; default: full). Give several to see which "
        "explains each participant best",
    )
    p.add_argument(
        "--samples",
        type=int,
        default=DEFAULT_SAMPLES,
        help=f"model samples per predicted placement (default {DEFAULT_SAMPLES}; each runs the full proposal loop)",
    )
    p.add_argument(
        "--pool-factor",
        type=int,
        default=DEFAULT_POOL_FACTOR,
        help="a level's shared pool of first-placement predictions holds this many times --samples draws "
        f"(default {DEFAULT_POOL_FACTOR})",
    )
    p.add_argument(
        "--looks-factor",
        type=int,
        default=DEFAULT_LOOKS_FACTOR,
        help="a level's pool of fresh prior proposals, imagined once and shared by the predictions after a "
        f"first placement, holds this many times --samples (default {DEFAULT_LOOKS_FACTOR}; 0 = none: every "
        "prediction imagines its own)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument("--scheduler", metavar="URL", help="a Dask scheduler, tcp://HOST:PORT (needs vtlab[dask])")
    p.add_argument("--participant", action="append", default=None, metavar="ID", help="only these participants")
    p.add_argument("--level", action="append", default=None, metavar="ID", help="only these levels")
    p.add_argument("--param", action="append", default=None, metavar="NAME=VALUE", help="model parameter")
    p.add_argument("--bandwidth", type=float, default=None, help="fixed KDE bandwidth (default: Scott's rule)")
    p.add_argument(
        "--session-kind",
        action="append",
        default=None,
        choices=("live", "test", "pilot"),
        help="vtlab export only: keep sessions of this kind (repeatable; default: all)",
    )
    p.add_argument("--out", type=Path, default=None, help="folder for attempts.csv and the summary CSVs")
    p.add_argument(
        "--out-markdown",
        type=Path,
        default=None,
        metavar="FILE",
        help="write the per-participant summary (log-likelihood per variant, best variant) as a Markdown table",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    variants = args.variant or ["full"]
    try:
        params = ModelParams.from_strings(args.param or [])
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    workers = default_workers() if args.workers is None else args.workers
    if workers < 1 or args.samples < 2 or args.pool_factor < 2 or args.looks_factor < 0:
        raise CommandError("--workers must be >= 1, --samples and --pool-factor >= 2, --looks-factor >= 0")
    if args.out_markdown is not None and not args.out_markdown.parent.is_dir():
        raise CommandError(f"--out-markdown {args.out_markdown}: the folder {args.out_markdown.parent} does not exist")
    try:
        table_notes: list[str] = []
        rows = read_human(args.attempts, kinds=args.session_kind, notes=table_notes)
        density = DensitySettings(bandwidth=args.bandwidth)
    except (TableError, ValueError) as exc:
        raise CommandError(str(exc)) from None
    problems: list[str] = []
    levels = load_levels(*args.levels, problems=problems)
    if not levels:
        raise CommandError(
            "no usable level in " + ", ".join(map(str, args.levels)) + (": " + "; ".join(problems) if problems else "")
        )
    try:
        result = replay_sessions(
            rows,
            levels,
            variants,
            params=params,
            n_samples=args.samples,
            pool_factor=args.pool_factor,
            looks_factor=args.looks_factor,
            seed=args.seed,
            workers=workers,
            scheduler=args.scheduler,
            participants=args.participant,
            level_ids=args.level,
            density=density,
            progress=not args.no_progress,
        )
    except RuntimeError as exc:  # e.g. Dask missing or its scheduler unreachable
        raise CommandError(str(exc)) from None
    for note in table_notes + problems + result.notes:
        print(f"note: {note}")
    if not result.scores:
        raise CommandError("no session could be replayed (check that the levels match the attempts' Trial column)")
    print(format_summary(result.scores, variants))
    if args.out is not None:
        for path in write_outputs(result.scores, variants, args.out):
            print(f"wrote {path}")
    if args.out_markdown is not None:
        args.out_markdown.write_text(participants_markdown(result.scores, variants), encoding="utf-8")
        print(f"wrote {args.out_markdown}")
    return 0
