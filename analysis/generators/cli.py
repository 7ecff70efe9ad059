"""Command-line glue for the level generators: ``generate TEMPLATE --n N --seed S --out DIR``.

``register_generate(subparsers)`` adds the ``generate`` subcommand to an argparse group; vtlab
wires it as ``vtlab levels generate`` (``vtlab/commands/levels.py``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from analysis.generators.generate import GenerationReport, generate
from analysis.generators.templates import TEMPLATES, get_template


class GenerateError(Exception):
    """A user error of the generate command (shown as one line, no traceback)."""


def register_generate(
    sub: argparse._SubParsersAction,  # type: ignore[type-arg]
    error: type[Exception] | None = None,
) -> argparse.ArgumentParser:
    """Add ``generate`` to the subparsers ``sub``; returns the new parser.

    ``error``: the exception type the host CLI shows as a one-line user error (``vtlab`` passes
    ``vtlab.cli.CommandError``); a GenerateError is re-raised as it. Wire ``vtlab levels generate``
    with ``register_generate(levels_subparsers, error=CommandError)``.
    """
    p: argparse.ArgumentParser = sub.add_parser(
        "generate",
        help="generate random solvable levels from a template",
        description="Draw random variations of a template's base level, keep those its prototypical strategy "
        "solves, and write them as level files plus _generation.json (counts of kept and discarded draws).",
    )
    p.add_argument("template", help=f"one of: {', '.join(TEMPLATES)}")
    p.add_argument("--n", type=int, default=1000, help="levels to generate (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="random seed; the same seed gives the same levels")
    p.add_argument("--out", type=Path, required=True, help="folder to write the levels to (created if missing)")
    p.add_argument("--levels", type=Path, default=Path("levels"), help="folder of the base levels (default: levels)")
    p.add_argument("--max-draws", type=int, default=None, help="give up after this many draws (default 20 n)")
    p.add_argument("--json", action="store_true", help="print the generation report as JSON")
    if error is None:
        p.set_defaults(func=run_generate)
    else:

        def run(args: argparse.Namespace) -> int:
            try:
                return run_generate(args)
            except GenerateError as exc:
                raise error(str(exc)) from None

        p.set_defaults(func=run)
    return p


def run_generate(args: argparse.Namespace) -> int:
    """Run the generate command; raises GenerateError (a ValueError's message) for bad input."""
    if args.n < 1:
        raise GenerateError(f"--n must be at least 1, not {args.n}")
    if args.seed < 0:
        raise GenerateError(f"--seed must be a non-negative integer, not {args.seed}")
    try:
        template = get_template(args.template)
    except ValueError as exc:
        raise GenerateError(str(exc)) from None
    bases = template.load_bases(args.levels)
    step = max(1, args.n // 10)

    def progress(r: GenerationReport) -> None:
        if r.kept % step == 0 and r.kept < args.n:
            print(f"{template.name}: {r.kept}/{args.n} levels ({r.draws} draws)", file=sys.stderr, flush=True)

    _, report = generate(template, bases, args.n, args.seed, out=args.out, max_draws=args.max_draws, progress=progress)
    data = report.to_json()
    if args.json:
        print(json.dumps(data))
    else:
        d = data["discarded"]
        print(
            f"{template.name}: {data['kept']} levels written to {args.out} from {data['draws']} draws; "
            f"discarded {data['discarded_total']} (invalid {d['invalid']}, overlapping {d['overlap']}, "
            f"solved without a tool {d['solved_without_tool']}, no solution found {d['no_solution_found']})",
        )
    if data["kept"] < args.n:
        print(f"{template.name}: only {data['kept']} of {args.n} levels found within the draw limit", file=sys.stderr)
        return 1
    return 0
