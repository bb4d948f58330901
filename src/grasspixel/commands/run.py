"""``grasspixel run EXPERIMENT.toml [--out DIR] [--cache DIR]``: an experiment end to end."""

from __future__ import annotations

import argparse
from pathlib import Path

from grasspixel.commands._options import add_bands_option, add_progress_option

__all__ = ["register", "run", "print_summary", "viewpoint_line", "check_output_locations", "add_cluster_arguments",
           "cluster_settings", "add_plan_only_option", "print_plan", "add_yes_option"]


def check_output_locations(out: Path, cache: Path | None, out_option: str = "--out") -> None:
    """The results directory and the render cache can be written (before anything renders)."""
    from grasspixel.fileio import check_writable_dir
    from grasspixel.render.cache import default_cache_dir

    check_writable_dir(out, out_option)
    check_writable_dir(cache if cache is not None else default_cache_dir(), "--cache")


def add_plan_only_option(parser: argparse.ArgumentParser) -> None:
    """``--plan-only``: print the plan (renders, how many are cached, the time) and exit."""
    parser.add_argument("--plan-only", action="store_true",
                        help="print the plan (renders, how many are in the render cache, the time) and exit")


def add_yes_option(parser: argparse.ArgumentParser) -> None:
    """``--yes``: start a run whose plan is above the limit that asks first (the one definition)."""
    from grasspixel.render.rates import PLAN_LIMIT_S  # light: the parser stays cheap

    parser.add_argument("--yes", action="store_true",
                        help=f"start even if the plan's estimate is above {PLAN_LIMIT_S / 3600:g} h "
                        "(without it such a run is refused before any work)")


def print_plan(config, cache: Path | None) -> None:
    """The plan a run of ``config`` would print first, counted against the render cache ``cache``
    (on a machine without a rate record, after a short calibration render)."""
    from grasspixel.experiment.plan import make_plan
    from grasspixel.experiment.progress import SilentProgress
    from grasspixel.experiment.runner import ExperimentChain

    print(make_plan(ExperimentChain(config).prepare(None, cache, SilentProgress())).describe())


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "run",
        help="run an experiment file: calibrate, sweep, compare, map, report",
        description="Runs the experiment described by a TOML file (see docs/experiment.md) and writes a "
        "results directory with tables, figures and report.html. Finished renders are cached, so "
        "an interrupted run resumes where it stopped.",
    )
    parser.add_argument("experiment", type=Path, help="experiment file (TOML)")
    parser.add_argument("--out", type=Path, default=None, help="results directory (default: the file's output)")
    parser.add_argument("--cache", type=Path, default=None,
                        help="render cache folder (default: $XDG_CACHE_HOME/grasspixel)")
    add_progress_option(parser)
    from grasspixel.commands.render import add_engine_argument

    add_engine_argument(parser, default=None)
    add_plan_only_option(parser)
    add_yes_option(parser)
    parser.add_argument("--closeups", action="store_true",
                        help="also render close-ups of the pixel into closeups/ ([report] closeups = true; "
                        "its closeup_* keys set lengths, size and spp)")
    add_bands_option(parser, "mapping.csv and the report (overrides [uncertainty] bands)")
    add_cluster_arguments(parser)
    parser.set_defaults(func=run)



def add_cluster_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers N`` and ``--scheduler ADDRESS`` (docs/cluster.md), shared by ``run`` and ``demo``."""
    group = parser.add_argument_group("cluster (docs/cluster.md)")
    group.add_argument("--workers", type=int, default=None, metavar="N",
                       help="run the viewpoints on a local Dask cluster of N worker processes (at most the cores)")
    group.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run the viewpoints on a running Dask cluster, e.g. tcp://HOST:8786")


def cluster_settings(args: argparse.Namespace):
    """The :class:`~grasspixel.experiment.distributed.ClusterSettings` the flags ask for (None: none),
    checked before any work: at most one local worker per core, and a scheduler that answers."""
    if args.workers is None and args.scheduler is None:
        return None
    import importlib.util

    from grasspixel.errors import InputError
    from grasspixel.experiment.distributed import ClusterSettings, available_cores, check_scheduler_answers

    settings = ClusterSettings(workers=args.workers, scheduler=args.scheduler)
    if importlib.util.find_spec("distributed") is None:
        raise InputError("--workers/--scheduler: need Dask's distributed scheduler, which is not installed; "
                         "install it with pip install 'grasspixel[cluster]'")
    cores = available_cores()
    if settings.workers is not None and settings.workers > cores:
        # More local processes than cores only share the cores (and multiply the memory); a larger
        # cluster is a running scheduler with workers on other machines (--scheduler).
        raise InputError(f"--workers: {settings.workers} is more than this machine's {cores} cores; allowed: "
                         f"1 to {cores} (for more, start a Dask cluster and give --scheduler)")
    check_scheduler_answers(settings)
    return settings


def print_summary(summary, console) -> None:
    """The closing lines of a run: figures, where the results and the report are."""
    from rich.table import Table

    if summary.synthetic_reference:
        from grasspixel.experiment.records import SYNTHETIC_NOTICE

        kind = f" ({summary.reference_kind})" if getattr(summary, "reference_kind", None) else ""
        console.print(f"[bold yellow]Note:[/] {SYNTHETIC_NOTICE}{kind}.")
    if summary.table3:
        table = Table(title="CG vs reference, dE00 over lengths (Table 3)")
        for column in ("environment", "d [m]", "theta [deg]", "mean dE00", "max dE00"):
            table.add_column(column, justify="right")
        for row in summary.table3:
            table.add_row(row["environment"], f"{row['distance_m']:g}", f"{row['angle_deg']:g}",
                          f"{row['mean_delta_e']:.2f}", f"{row['max_delta_e']:.2f}")
        console.print(table)
    rows = getattr(summary, "viewpoints", [])
    if rows:
        console.print(f"Per viewpoint: the CG series' colour range, its colour-scale mapping ({rows[0]['levels']} "
                      f"levels at dE00 {rows[0]['tolerance']:g}) and the length of each level:", soft_wrap=True)
        for row in rows:
            console.print(viewpoint_line(row), soft_wrap=True, markup=False, highlight=False)
    corrupt = getattr(summary, "cache_corrupt", 0)
    broken = f", {corrupt} corrupt cache entr{'y' if corrupt == 1 else 'ies'} rendered again" if corrupt else ""
    console.print(f"{summary.renders} renders, {summary.cache_hits} cache hits{broken}, {summary.wall_s:.0f} s.")
    console.print(f"Results: {summary.out_dir}", soft_wrap=True)
    if summary.report is not None:
        console.print(f"Report: {summary.report}", soft_wrap=True)


def viewpoint_line(row: dict) -> str:
    """One viewpoint of the closing summary (a row of ``RunSummary.viewpoints``), with its units.

    Examples
    --------
    >>> print(viewpoint_line({"environment": "classroom", "distance_m": 3.0, "angle_deg": 0.0, "shortest_mm": 0.0,
    ...     "longest_mm": 15.0, "delta_e_ends": 14.23, "feasible": True, "chosen_lengths_mm": [0.0, 9.75, None, 12.75,
    ...     15.0], "reference_feasible": False, "chart_check_passed": False}))
    classroom 3 m 0 deg: dE00(0, 15 mm) 14.2, feasible, levels 0 / 9.75 / - / 12.75 / 15 mm; reference: not feasible; chart check FAILED
    """
    lengths = " / ".join("-" if v is None else f"{v:g}" for v in row["chosen_lengths_mm"])
    text = (f"{row['environment']} {row['distance_m']:g} m {row['angle_deg']:g} deg: "
            f"dE00({row['shortest_mm']:g}, {row['longest_mm']:g} mm) {row['delta_e_ends']:.1f}, "
            f"{'feasible' if row['feasible'] else 'not feasible'}, levels {lengths} mm")
    if "reference_feasible" in row:
        text += f"; reference: {'feasible' if row['reference_feasible'] else 'not feasible'}"
    if row.get("chart_check_passed") is False:
        text += "; chart check FAILED"
    return text


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from grasspixel.experiment import load_experiment
    from grasspixel.experiment.runner import run_experiment

    cluster = cluster_settings(args)
    config = load_experiment(args.experiment)
    import dataclasses

    if args.closeups:
        config = dataclasses.replace(config, closeups=True)
    if args.engine is not None:
        config = dataclasses.replace(config, engine=args.engine)
    if args.bands is not None:  # read and matched to the levels now, before anything renders
        from grasspixel.tables import read_level_bands

        read_level_bands(args.bands, config.levels)
        config = dataclasses.replace(config, bands=args.bands.resolve())
    if args.plan_only:
        print_plan(config, args.cache)
        return 0
    check_output_locations(args.out if args.out is not None else config.output, args.cache,
                           "--out" if args.out is not None else "experiment.output")
    console = Console(stderr=True)
    from grasspixel.experiment.distributed import viewpoint_processes

    summary = run_experiment(config, out_dir=args.out, cache_dir=args.cache, console=console,
                             progress=not args.no_progress,
                             command_hint=f"grasspixel run {args.experiment}", cluster=cluster, yes=args.yes,
                             viewpoint_processes=viewpoint_processes())
    print_summary(summary, console)
    return 0
