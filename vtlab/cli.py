"""The ``vtlab`` command. Each command group lives in its own module with a ``register`` function.

A command module only parses arguments, calls into ``game``/``server``/``analysis`` and formats the
result; it never holds domain logic.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

import vtlab.commands


class CommandError(Exception):
    """An error to show the user as one line (exit status 2), never as a traceback."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vtlab", description="The Virtual Tools experiment platform and model.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    # every module in vtlab/commands/ defines register(subparsers); they are added in name order
    for info in sorted(pkgutil.iter_modules(vtlab.commands.__path__), key=lambda m: m.name):
        importlib.import_module(f"vtlab.commands.{info.name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.command_line = " ".join(["vtlab", *argv])  # as typed, for provenance records (model fit, report)
    from analysis.attempts import TableError
    from game.level import LevelError

    try:
        code = args.func(args)
    except (CommandError, LevelError, TableError) as exc:  # bad input: one line naming what is wrong
        print(f"vtlab: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    return int(code or 0)


if __name__ == "__main__":
    # run as ``python -m vtlab.cli``: use the importable module's main, whose CommandError is the class the
    # command modules raise (this file's own copy, ``__main__.CommandError``, would not catch theirs)
    from vtlab.cli import main as cli_main

    sys.exit(cli_main())
