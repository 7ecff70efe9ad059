"""``vtlab analysis sessions --attempts FILE.csv --levels DIR [--variant V ...] [--out DIR]``.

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
from analysis.sessions.run import replay_sessions
from analysis.sessions.summary import format_summary, write_outputs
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
        default=50,
        help="model samples per predicted placement (default 50; each runs the full proposal loop)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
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
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    variants = args.variant or ["full"]
    try:
        params = ModelParams.from_strings(args.param or [])
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    workers = default_workers() if args.workers is None else args.workers
    if workers < 1 or args.samples < 2:
        raise CommandError("--workers must be >= 1 and --samples >= 2")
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
    result = replay_sessions(
        rows,
        levels,
        variants,
        params=params,
        n_samples=args.samples,
        seed=args.seed,
        workers=workers,
        participants=args.participant,
        level_ids=args.level,
        density=density,
        progress=True,
    )
    for note in table_notes + problems + result.notes:
        print(f"note: {note}")
    if not result.scores:
        raise CommandError("no session could be replayed (check that the levels match the attempts' Trial column)")
    print(format_summary(result.scores, variants))
    if args.out is not None:
        for path in write_outputs(result.scores, variants, args.out):
            print(f"wrote {path}")
    return 0
