"""``grasspixel demo [--quick] [--out DIR]``: the paper's experiment on its digital twin.

The ISO 3664 booth and the classroom, d in {1, 2, 3} m, theta in {0, 30, 60, 90} deg, 21 lengths,
per-viewpoint calibration from the paper's ranges (Section 5). The reference measurements are
simulated: by default (``--reference spectral``) photographs made by :mod:`grasspixel.reference`
(spectral transport, the booth LED's spectrum, spectral chart and grass reflectances, another blade
placement, a Nikon's sensitivities, sensor noise, the paper's raw development) and measured like
real photos; with ``--reference rgb`` the twin's own renders with hidden colours, gains and noise.
Either is a *synthetic reference, not real measurements*, which every output says plainly, with
its kind. ``--quick`` runs fewer viewpoints and
lengths at lower quality, for a first look and for CI. ``--write-experiment FILE`` writes the
experiment as TOML instead of running it (a start for one's own: ``grasspixel run FILE`` runs it).

To fit a 2-core machine, the demo renders the grasses with the thin-translucent material model
at 8 samples per pixel; ``docs/experiment.md`` says how to run the paper's
settings.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from grasspixel.commands._options import add_progress_option

__all__ = ["register", "run", "demo_experiment", "experiment_toml", "write_experiment", "DEMO_CLOSEUP_WIDTH_PX",
           "DEMO_CLOSEUP_SPP"]

#: The full demo's close-ups: a quarter of the 2470 px frame's width (618 x 409 px), 16 spp.
DEMO_CLOSEUP_WIDTH_PX = 618
DEMO_CLOSEUP_SPP = 16


def demo_experiment(quick: bool = False, reference: str = "spectral") -> dict[str, Any]:
    """The demo's experiment as a TOML-shaped dict (what ``grasspixel run`` would read).

    ``reference`` is the kind of synthetic reference: ``"spectral"`` or ``"rgb"``.

    Examples
    --------
    >>> demo_experiment(quick=True)["viewpoints"]
    {'distances_m': [1.0, 3.0], 'angles_deg': [0.0], 'pixel_top_height_m': 0.3}
    >>> demo_experiment(reference="rgb")["synthetic_reference"]["kind"]
    'rgb'
    >>> demo_experiment()["report"]["closeups"], demo_experiment(quick=True)["report"]["closeups"]
    (True, False)
    """
    from grasspixel.experiment.config import DEFAULT_PIXEL_TOP_HEIGHT_M
    from grasspixel.measure.measurement import setting_default

    # The measurement and the pixel's height spelled out (the paper leaves the height open: its frame
    # stands on the floor), so a user who saves this file sees the knobs. The crop and height at their
    # defaults; the estimator is ``tiff``, not the default jackknife, because the twin is calibrated to
    # synthetic photographs rendered at 32 spp and measured as photographs are (clipped), which carry
    # the tiff measurement's own drift: a drift-free twin put it into the colours, and the calibration
    # at (booth, 1 m, 60 deg) went out of the GA's reach (dE00 1.03 at 0 mm with yellow_b at its bound;
    # docs/reference.md). Against real photographs (converged by the camera) the default is right.
    measurement = {name: setting_default(name) for name in ("crop", "crop_size")}
    measurement["estimator"] = "tiff"
    experiment: dict[str, Any] = {
        "experiment": {"name": "demo-quick" if quick else "demo"},
        "environments": [{"preset": "iso3664"}, {"preset": "classroom"}],
        "viewpoints": {"distances_m": [1.0, 2.0, 3.0], "angles_deg": [0.0, 30.0, 60.0, 90.0],
                       "pixel_top_height_m": DEFAULT_PIXEL_TOP_HEIGHT_M},
        "measurement": measurement,
        "lengths": {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 0.75},
        "materials": {"model": "thin"},
        # 16 spp: at 8 the twin's noise alone put one Table 3 maximum over the paper's 3.0 (booth,
        # 3 m, 60 deg, where the crop is 25 x 25 px: 3.08 at 8 spp, 2.26 at 16; bench/table3.py,
        # docs/reference.md). The quick demo keeps 8 (its two views are at 0 deg).
        "quality": {"preset": "draft", "spp": 16, "seed": 0},
        # Hidden materials of the RGB reference (within the GA's ranges): an orange-yellow and a
        # blue-green, so that the twin is mappable, dE00(0, 15 mm) >= 12, at (1, 2, 3 m, 0 deg) in
        # both rooms, as the paper's pixel was (Section 5.3.2): 15.4 - 25.4 on the default crop
        # (docs/rendering.md, "The paper's crop"). The spectral reference's grass spectra near them
        # are in grasspixel.reference.spectra.
        "synthetic_reference": {"yellow": [1.0, 0.7, 0.0], "green": [0.0, 1.2, 1.0],
                                "exposure": 0.85, "white_balance": [1.06, 1.0, 0.9], "noise": 0.01,
                                "seed": 12345, "kind": reference},
        "calibration": {"method": "fast", "mode": "per-viewpoint"},
        "mapping": {"levels": 5, "tolerance": 3.0},
        # Close-ups at issue 10's lengths, a quarter of the frame's width at 16 spp (their time on 2
        # cores: docs/figures.md, bench/closeups.py), enough to see the slits, the yellow field
        # and the green above it; the full frame at this spp would take about 16 times as long.
        "report": {"closeups": True, "closeup_width_px": DEMO_CLOSEUP_WIDTH_PX, "closeup_spp": DEMO_CLOSEUP_SPP},
    }
    if quick:
        experiment["environments"] = [{"preset": "iso3664"}]
        experiment["viewpoints"] = {"distances_m": [1.0, 3.0], "angles_deg": [0.0],
                                    "pixel_top_height_m": DEFAULT_PIXEL_TOP_HEIGHT_M}
        experiment["lengths"] = {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 1.5}
        experiment["quality"] = {"preset": "draft", "spp": 8, "seed": 0}
        experiment["report"] = {"closeups": False}  # a first look and CI: no close-ups
    return experiment


def experiment_toml(data: dict[str, Any], title: str) -> str:
    """``data`` (an experiment as a TOML-shaped dict) as TOML text, with a comment line on top.

    Examples
    --------
    >>> print(experiment_toml({"experiment": {"name": "x"}}, "an example"))
    # an example
    <BLANKLINE>
    [experiment]
    name = "x"
    <BLANKLINE>
    """
    import tomli_w

    return f"# {title}\n\n" + tomli_w.dumps(data)


def write_experiment(path: Path, quick: bool, reference: str) -> Path:
    """Write the demo's experiment to ``path`` as TOML (checked first: it parses as an experiment)."""
    from grasspixel.experiment import parse_experiment
    from grasspixel.fileio import check_writable_file, write_text

    check_writable_file(path, "--write-experiment")
    data = demo_experiment(quick=quick, reference=reference)
    parse_experiment(data, Path(path).resolve().parent, default_name=data["experiment"]["name"])
    flags = (" --quick" if quick else "") + (f" --reference {reference}" if reference != "spectral" else "")
    return write_text(path, experiment_toml(data, f"The experiment of `grasspixel demo{flags}`; run it with "
                                                  f"`grasspixel run {Path(path).name}` (docs/experiment.md)."))


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="the paper's experiment on its digital twin (synthetic reference), with a report",
        description="Runs the paper's Section 5 on the digital twin: ISO booth and classroom, 12 viewpoints, "
        "21 lengths, per-viewpoint calibration against a synthetic reference (not real measurements).",
    )
    parser.add_argument("--quick", action="store_true", help="2 viewpoints, 11 lengths, low quality (docs/figures.md: its measured time)")
    parser.add_argument("--out", type=Path, default=None, help="results directory (default: results/demo)")
    parser.add_argument("--cache", type=Path, default=None, help="render cache folder")
    parser.add_argument("--reference", choices=("spectral", "rgb"), default="spectral",
                        help="synthetic reference: simulated spectral photographs (default) or the twin's own "
                        "RGB renders")
    parser.add_argument("--write-experiment", type=Path, default=None, metavar="FILE",
                        help="write the demo's experiment (with --quick, --reference) to FILE as TOML and "
                        "exit, without running it")
    add_progress_option(parser)
    from grasspixel.commands.render import add_engine_argument
    from grasspixel.commands.run import add_cluster_arguments, add_plan_only_option, add_yes_option

    add_engine_argument(parser, default=None)
    add_plan_only_option(parser)
    add_yes_option(parser)
    add_cluster_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from grasspixel.commands.run import check_output_locations, cluster_settings, print_plan, print_summary
    from grasspixel.experiment import parse_experiment
    from grasspixel.experiment.records import SYNTHETIC_NOTICE
    from grasspixel.experiment.runner import run_experiment

    if args.write_experiment is not None:
        print(f"wrote {write_experiment(args.write_experiment, args.quick, args.reference)}")
        return 0
    cluster = cluster_settings(args)
    data = demo_experiment(quick=args.quick, reference=args.reference)
    if args.engine is not None:
        data.setdefault("render", {})["engine"] = args.engine
    config = parse_experiment(data, Path.cwd(), default_name=data["experiment"]["name"])
    if args.plan_only:
        print_plan(config, args.cache)
        return 0
    check_output_locations(args.out if args.out is not None else config.output, args.cache)
    console = Console(stderr=True)
    console.print(f"grasspixel demo{' --quick' if args.quick else ''}: the paper's experiment on its digital twin "
                  f"({SYNTHETIC_NOTICE}; reference: {args.reference}).")
    from grasspixel.experiment.distributed import viewpoint_processes

    summary = run_experiment(config, out_dir=args.out, cache_dir=args.cache, console=console,
                             progress=not args.no_progress,
                             command_hint=f"grasspixel demo{' --quick' if args.quick else ''}", cluster=cluster,
                             yes=args.yes, viewpoint_processes=viewpoint_processes())
    print_summary(summary, console)
    return 0
