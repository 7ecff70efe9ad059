"""``vtlab bots --url URL --n N --variant full``: model-driven participants playing a running experiment.

    vtlab bots --url http://127.0.0.1:8000 --n 5 --variant full [--experiment-id ID] [--seed S]
               [--count-in-balancing] [--param name=value ...]

Each bot goes through the real participant API (see analysis/bots.py) and prints its completion code.
They are ``test`` sessions unless ``--count-in-balancing``. A level left unsolved is waited out on the
server's clock, so run them against an experiment with a short ``time_limit_s`` for a quick demo.
"""

from __future__ import annotations

import argparse
import sys

from vtlab.cli import CommandError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("bots", help="simulated participants: the model plays an experiment through its HTTP API")
    p.add_argument("--url", required=True, help="the server's base URL, e.g. http://127.0.0.1:8000")
    p.add_argument("--n", type=int, default=1, help="bots to run at once (default 1)")
    p.add_argument("--variant", default="full", help="model variant: full, ps, pm, sm, prior, guess, ssup")
    p.add_argument("--experiment-id", help="refuse to play unless the server runs this experiment")
    p.add_argument("--seed", type=int, default=0, help="base seed; bot i uses (seed, i)")
    p.add_argument(
        "--count-in-balancing",
        action="store_true",
        help="create live sessions (counted in balancing) instead of test sessions",
    )
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="a model parameter")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from analysis.bots import run_bots
    from analysis.model import ModelParams, get_variant

    if args.n < 1:
        raise CommandError(f"--n must be at least 1, got {args.n}")
    try:
        get_variant(args.variant)
        params = ModelParams.from_strings(args.param)
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    if not args.url.startswith(("http://", "https://")):
        raise CommandError(f"--url must be an http(s) URL, got {args.url!r}")
    results = run_bots(
        args.url.rstrip("/"),
        args.n,
        variant=args.variant,
        seed=args.seed,
        params=params,
        count_in_balancing=args.count_in_balancing,
        experiment_id=args.experiment_id,
        log=lambda line: print(line, file=sys.stderr, flush=True),
    )
    for r in results:
        if r.completion_code:
            print(f"{r.session_id}\t{r.completion_code}")
    failed = [r for r in results if r.error]
    if failed:
        raise CommandError(f"{len(failed)} of {len(results)} bots failed; first: {failed[0].error}")
    return 0
