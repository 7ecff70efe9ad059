"""``vtlab generate TEMPLATE --n N --seed S --out DIR``: random solvable levels from a template.

A stand-in until ``vtlab levels generate`` calls ``analysis.generators.cli.register_generate`` on
the levels group; both run the same code.
"""

from __future__ import annotations

import argparse

from vtlab.cli import CommandError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from analysis.generators.cli import register_generate

    register_generate(sub, error=CommandError)
