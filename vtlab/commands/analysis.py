"""``vtlab analysis SUBCOMMAND``: the analysis command group.

Several engineers add analysis subcommands, so this module only defines the group; each
subcommand lives in its own module under ``vtlab/commands/analysis_cmds/`` with a
``register(subparsers)`` function, discovered automatically in name order (the same pattern as
``vtlab/cli.py`` uses for top-level commands). To add ``vtlab analysis foo``, create
``vtlab/commands/analysis_cmds/foo.py`` with ``register``; nothing here needs editing.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil

import vtlab.commands.analysis_cmds as _pkg

SUBCOMMANDS: list[str] = sorted(m.name for m in pkgutil.iter_modules(_pkg.__path__))
"""Module names under ``vtlab.commands.analysis_cmds`` that register a subcommand."""


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("analysis", help="analyses of recorded attempts (replay, comparison, ...)")
    inner = p.add_subparsers(dest="analysis_command", metavar="SUBCOMMAND")
    inner.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(f"{_pkg.__name__}.{name}").register(inner)
