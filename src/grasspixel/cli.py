"""The ``grasspixel`` command.

Each sub-command lives in its own module under :mod:`grasspixel.commands` and exposes
``register(subparsers)``; this module discovers them, so stages add commands without touching it.
A :class:`~grasspixel.errors.GrassPixelError` or a usage error becomes one line on stderr and exit
code 2. What every command shares is added here, in one place: ``-q/--quiet`` and ``-v/--verbose``
(wired to the ``grasspixel`` logger) and help text without reStructuredText markup
(:mod:`grasspixel.commands._options`). Building the parser imports no heavy module: each command
imports what it needs when it runs, so that ``--help`` is quick.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import Sequence

from grasspixel import __version__
from grasspixel.commands._options import add_logging_options, configure_logging, plain_help
from grasspixel.errors import GrassPixelError

__all__ = ["main", "build_parser", "UsageError"]


class UsageError(Exception):
    """A command line argparse rejects (unknown option, invalid choice, missing value)."""

    def __init__(self, prog: str, message: str) -> None:
        super().__init__(f"{prog}: error: {message} (see {prog} --help)")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (raised, turned into exit 2 by :func:`main`)."""

    def error(self, message: str):  # type: ignore[override]
        raise UsageError(self.prog, message)


def _finish(subparsers: argparse._SubParsersAction) -> None:
    """Add the shared options to every sub-command and strip markup from every help text."""
    for action in subparsers._choices_actions:
        action.help = plain_help(action.help)
    for sub in {id(p): p for p in subparsers.choices.values()}.values():
        add_logging_options(sub)
        sub.description = plain_help(sub.description)
        sub.epilog = plain_help(sub.epilog)
        for action in sub._actions:
            action.help = plain_help(action.help)


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every sub-command found in :mod:`grasspixel.commands`."""
    import grasspixel.commands as commands

    parser = _Parser(
        prog="grasspixel",
        description="Digital twin of an artificial grass pixel: render, measure, calibrate, map.",
    )
    parser.add_argument("--version", action="version", version=f"grasspixel {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"grasspixel.commands.{info.name}")
        module.register(subparsers)
    _finish(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as error:
        print(error, file=sys.stderr)
        return 2
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    configure_logging(args)
    try:
        result = args.func(args)
    except GrassPixelError as error:
        print(f"grasspixel {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"grasspixel {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
