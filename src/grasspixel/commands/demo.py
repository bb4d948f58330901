"""``grasspixel demo [--quick] [--out DIR]``: the paper's experiment on its digital twin.

The ISO 3664 booth and the classroom, d in {1, 2, 3} m, theta in {0, 30, 60, 90} deg, 21 lengths,
per-viewpoint calibration from the paper's ranges (Section 5). The reference measurements are made
by the simulator from hidden materials with camera perturbations and noise: a *synthetic reference,
not real measurements*, which every output says plainly. ``--quick`` runs fewer viewpoints and
lengths at lower quality, for a first look and for CI.

To fit a 2-core machine, the demo renders the grasses with the thin-translucent material model
at 8 samples per pixel; ``docs/experiment.md`` says how to run the paper's
settings.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["register", "run", "demo_experiment"]


def demo_experiment(quick: bool = False) -> dict[str, Any]:
    """The demo's experiment as a TOML-shaped dict (what ``grasspixel run`` would read).

    Examples
    --------
    >>> demo_experiment(quick=True)["viewpoints"]
    {'distances_m': [1.0, 3.0], 'angles_deg': [0.0]}
    """
    experiment: dict[str, Any] = {
        "experiment": {"name": "demo-quick" if quick else "demo"},
        "environments": [{"preset": "iso3664"}, {"preset": "classroom"}],
        "viewpoints": {"distances_m": [1.0, 2.0, 3.0], "angles_deg": [0.0, 30.0, 60.0, 90.0]},
        "lengths": {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 0.75},
        "materials": {"model": "thin"},
        "quality": {"preset": "draft", "spp": 8, "seed": 0},
        "synthetic_reference": {"yellow": [1.12, 0.92, 0.18], "green": [0.38, 0.86, 0.33],
                                "exposure": 0.85, "white_balance": [1.06, 1.0, 0.9], "noise": 0.01,
                                "seed": 12345},
        "calibration": {"method": "fast", "mode": "per-viewpoint"},
        "mapping": {"levels": 5, "tolerance": 3.0},
    }
    if quick:
        experiment["environments"] = [{"preset": "iso3664"}]
        experiment["viewpoints"] = {"distances_m": [1.0, 3.0], "angles_deg": [0.0]}
        experiment["lengths"] = {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 1.5}
        experiment["quality"] = {"preset": "draft", "spp": 8, "seed": 0}
    return experiment


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="the paper's experiment on its digital twin (synthetic reference), with a report",
        description="Runs the paper's Section 5 on the digital twin: ISO booth and classroom, 12 viewpoints, "
        "21 lengths, per-viewpoint calibration against a synthetic reference (not real measurements).",
    )
    parser.add_argument("--quick", action="store_true", help="2 viewpoints, 11 lengths, low quality (~minutes)")
    parser.add_argument("--out", type=Path, default=None, help="results directory (default: results/demo)")
    parser.add_argument("--cache", type=Path, default=None, help="render cache folder")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    from grasspixel.commands.run import add_cluster_arguments

    add_cluster_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from grasspixel.commands.run import cluster_settings, print_summary
    from grasspixel.experiment import parse_experiment
    from grasspixel.experiment.runner import SYNTHETIC_NOTICE, run_experiment

    cluster = cluster_settings(args)
    data = demo_experiment(quick=args.quick)
    config = parse_experiment(data, Path.cwd(), default_name=data["experiment"]["name"])
    console = Console(stderr=True)
    console.print(f"grasspixel demo{' --quick' if args.quick else ''}: the paper's experiment on its digital twin "
                  f"({SYNTHETIC_NOTICE}).")
    summary = run_experiment(config, out_dir=args.out, cache_dir=args.cache, console=console,
                             progress=not args.no_progress,
                             command_hint=f"grasspixel demo{' --quick' if args.quick else ''}", cluster=cluster)
    print_summary(summary, console)
    return 0
