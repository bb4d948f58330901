"""The ``grasspixel`` command.

Each sub-command lives in its own module under :mod:`grasspixel.commands` and exposes
``register(subparsers)``; this module discovers them, so stages add commands without touching it.
A :class:`~grasspixel.errors.GrassPixelError` becomes one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import Sequence

from grasspixel import __version__
from grasspixel.errors import GrassPixelError

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every sub-command found in :mod:`grasspixel.commands`."""
    import grasspixel.commands as commands

    parser = argparse.ArgumentParser(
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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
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
