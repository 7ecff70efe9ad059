"""Subcommands of ``vtlab analysis``: one module each, with ``register(subparsers)``.

``vtlab/cli.py`` calls ``register`` on every entry of ``vtlab/commands/``, packages included, so
this package has a no-op ``register``: its modules are added by ``vtlab/commands/analysis.py``.
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Nothing at the top level; see ``vtlab.commands.analysis``."""
