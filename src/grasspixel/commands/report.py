"""``grasspixel report DIR``: rebuild the figures and report.html of a results directory."""

from __future__ import annotations

import argparse

from grasspixel.commands._options import add_bands_option, add_progress_option

# The default of --max-levels, kept here so that building the parser does not import matplotlib.
MAX_LEVELS = 12


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "report",
        help="rebuild figures/ and report.html from a results directory",
        description="Rebuild figures/*.png, figures/*.svg and report.html of a results directory (the output of "
                    "`grasspixel run` or `grasspixel demo`) from its files. Nothing is rendered.",
    )
    parser.add_argument("directory", metavar="DIR", help="results directory (with a manifest.json)")
    parser.add_argument("--max-levels", type=int, default=MAX_LEVELS,
                        help=f"largest number of levels the viewpoint map tries (default {MAX_LEVELS})")
    add_bands_option(parser, "the report's mapping tables and its What to photograph next (default: DIR/bands.csv, "
                             "if any)")
    add_progress_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from grasspixel.errors import InputError
    from grasspixel.report import build_report

    if args.max_levels < 2:
        raise InputError(f"--max-levels: {args.max_levels} is too few; allowed: a whole number >= 2")
    from pathlib import Path

    from grasspixel.fileio import check_no_link_out, check_writable_dir, confined_to

    if Path(args.directory).is_dir():  # a missing directory is the reader's one-line error
        check_writable_dir(args.directory, "DIR")
        check_no_link_out(args.directory, "DIR")
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  transient=True, disable=args.no_progress) as bar:
        task = bar.add_task("reading the results", total=None)

        def progress(done: int, total: int, what: str) -> None:
            bar.update(task, completed=done, total=total, description=what)

        with confined_to(args.directory, "DIR"):
            path = build_report(args.directory, max_levels=args.max_levels, progress=progress,
                                bands_file=args.bands)
    print(f"report: {path}")
    return 0
