"""Options and help text shared by every sub-command (not a command: the name starts with ``_``).

- :func:`add_logging_options`: ``-q/--quiet`` and ``-v/--verbose``, added to every command by
  :mod:`grasspixel.cli`, which also calls :func:`configure_logging` before the command runs;
- :func:`add_progress_option`: ``--no-progress``, for the commands that show progress bars;
- :func:`add_renamed_option`: an option whose name now carries its unit (``--lengths-mm``), the
  old name kept as a hidden alias that warns once;
- :func:`plain_help`: help text without reStructuredText markup (the docstrings double as
  ``--help`` descriptions, and a user should not read ``double backticks`` or ``:func:`` roles).
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
from pathlib import Path

__all__ = ["add_bands_option", "add_logging_options", "add_progress_option", "add_renamed_option", "configure_logging",
           "log_level", "plain_help", "LOG_FORMAT"]

#: How a log record reads on stderr.
LOG_FORMAT = "grasspixel: %(levelname)s: %(message)s"


def add_logging_options(parser: argparse.ArgumentParser) -> None:
    """``-q/--quiet`` (errors only, no progress bars) and ``-v/--verbose`` (repeat for debug)."""
    group = parser.add_argument_group("output")
    quiet_or_verbose = group.add_mutually_exclusive_group()
    quiet_or_verbose.add_argument("-q", "--quiet", action="store_true",
                                  help="no warnings or information, no progress bars (errors and results only)")
    quiet_or_verbose.add_argument("-v", "--verbose", action="count", default=0,
                                  help="more log messages: -v for information, -vv for debugging")


def add_progress_option(parser: argparse.ArgumentParser) -> None:
    """``--no-progress``: the one definition, for every command that shows progress."""
    parser.add_argument("--no-progress", action="store_true", help="no progress bars (-q implies it)")


class _DeprecatedName(argparse.Action):
    """Stores like the option it is an old name of, with one warning per name and process."""

    warned: set[str] = set()

    def __init__(self, option_strings, dest, new_name: str = "", **kwargs) -> None:
        self.new_name = new_name
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        if option_string not in self.warned:
            self.warned.add(option_string)
            logging.getLogger("grasspixel").warning("%s is deprecated; use %s (the same values)", option_string,
                                                    self.new_name)
        setattr(namespace, self.dest, values)


def add_renamed_option(parser: argparse.ArgumentParser, name: str, old_name: str, **kwargs) -> None:
    """``name`` (with its unit) as ``parser.add_argument`` would add it, and ``old_name`` as a hidden
    alias: the same value, and a warning, once, that it is deprecated.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_renamed_option(parser, "--lengths-mm", "--lengths", default="0,15")
    >>> parser.parse_args(["--lengths", "0,7.5"]).lengths_mm, parser.parse_args([]).lengths_mm
    ('0,7.5', '0,15')
    """
    action = parser.add_argument(name, **kwargs)
    parser.add_argument(old_name, dest=action.dest, action=_DeprecatedName, new_name=name, default=argparse.SUPPRESS,
                        type=kwargs.get("type"), help=argparse.SUPPRESS)


def log_level(quiet: bool, verbose: int) -> int:
    """The level of the ``grasspixel`` logger for ``-q`` / ``-v`` counts.

    Examples
    --------
    >>> [logging.getLevelName(log_level(q, v)) for q, v in ((True, 0), (False, 0), (False, 1), (False, 2))]
    ['ERROR', 'WARNING', 'INFO', 'DEBUG']
    """
    if quiet:
        return logging.ERROR
    return {0: logging.WARNING, 1: logging.INFO}.get(verbose, logging.DEBUG)


class _StderrHandler(logging.StreamHandler):
    """Writes to the ``sys.stderr`` of the moment (a test's captured stream, a redirected one)."""

    @property
    def stream(self):  # type: ignore[override]
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:
        pass


def configure_logging(args: argparse.Namespace) -> None:
    """Set the ``grasspixel`` logger from ``-q`` / ``-v``, with one stderr handler; ``-q`` also
    turns off the progress bars of a command that has ``--no-progress``."""
    quiet = bool(getattr(args, "quiet", False))
    logger = logging.getLogger("grasspixel")
    logger.setLevel(log_level(quiet, int(getattr(args, "verbose", 0) or 0)))
    if not any(isinstance(h, _StderrHandler) for h in logger.handlers):
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter(LOG_FORMAT))
        logger.addHandler(handler)
    if quiet and hasattr(args, "no_progress"):
        args.no_progress = True


_ROLE = re.compile(r":[a-z]+(?::[a-z]+)?:`(~?)([^`<]*?)\s*(?:<([^`>]*)>)?`")


def _role(match: re.Match) -> str:
    short, text, target = match.groups()
    if target is not None:
        return text
    return text.rsplit(".", 1)[-1] if short else text


def plain_help(text: str | None) -> str | None:
    """``text`` with reStructuredText markup turned into plain words.

    Examples
    --------
    >>> plain_help("Writes ``lab.csv`` with :func:`~grasspixel.measure.sweep.sweep` (see :mod:`grasspixel.tables`).")
    'Writes lab.csv with sweep (see grasspixel.tables).'
    >>> plain_help("Example::")
    'Example:'
    >>> plain_help(":data:`the schema <grasspixel.tables.COMPARISON_COLUMNS>`, `x`")
    'the schema, x'
    """
    if not text:
        return text
    text = _ROLE.sub(_role, text)
    text = re.sub(r"``([^`]+)``", r"\1", text)
    text = re.sub(r"(?<![\w`])`([^`]+)`(?![\w`])", r"\1", text)
    return re.sub(r"::$", ":", text, flags=re.MULTILINE)


def add_bands_option(parser: argparse.ArgumentParser, where: str = "mapping.csv and the report") -> None:
    """``--bands FILE``: a sensitivity study's ``bands.csv`` (``run``, ``map``, ``report``)."""
    help_text = (f"a sensitivity study's bands.csv (grasspixel sensitivity --out DIR): each chosen length's band "
                 f"(5 - 95 %% over the plausible designs) goes into {where}, matched by viewpoint and level")
    parser.add_argument("--bands", type=Path, default=None, metavar="FILE",
                        help=help_text)
