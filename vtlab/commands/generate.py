"""``vtlab generate TEMPLATE --n N --seed S --out DIR``: random solvable levels from a template.

A stand-in until ``vtlab levels generate`` calls ``analysis.generators.cli.register_generate`` on
the levels group; both run the same code.
"""

from __future__ import annotations

import argparse

from vtlab.cli import CommandError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from analysis.generators.cli import register_generate

    register_generate(sub).set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from analysis.generators.cli import GenerateError, run_generate

    try:
        return run_generate(args)
    except GenerateError as exc:
        raise CommandError(str(exc)) from None
