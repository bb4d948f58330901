"""``grasspixel calibrate``: find the grass scattering colors from measurements (Section 4.3).

Reads the measured Lab table and the reference chart table, renders the pixel (corrected to the
real chart, measured like the photos) and finds M_Y, M_G with the fast calibrator (default) or
the paper's GA. Writes ``calibration.json`` to ``--out``:

- one viewpoint, or ``--joint``: one calibration object (keys ``method``, ``settings``,
  ``viewpoints``, ``yellow``, ``green``, ``delta_e``, ``max_delta_e``, ``renders``, ``wall_s``,
  ``history``, ``criterion_met``);
- several viewpoints without ``--joint``: ``{"calibrations": [one object per viewpoint]}``;
- ``--holdout D,T``: the joint calibration of the other viewpoints with a ``holdout`` entry
  (the held-out viewpoint's predicted series, Table 3 figures, mapping agreement).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any, Callable, Sequence

from grasspixel.color.correction import CORRECTION_METHODS
from grasspixel.commands._options import add_progress_option, add_renamed_option
from grasspixel.errors import InputError
from grasspixel.render.quality import QUALITY_PRESETS
from grasspixel.scene.materials import MATERIAL_MODELS

__all__ = ["register", "run", "read_targets", "fit", "parse_viewpoint", "CHART_NAME"]

#: The chart of the reference chart table (the paper's SpyderCheckr 24).
CHART_NAME = "spydercheckr24"


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "calibrate", help="fit the grass scattering colors to measured Lab -> calibration.json",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--measurements", required=True, help="measured Lab table (CSV)")
    parser.add_argument("--chart", required=True, help="reference chart table (CSV), all 24 patches per viewpoint")
    parser.add_argument("--environment", required=True,
                        help="iso3664 | classroom | park | an HDRI path (its name in the tables: the name or the file stem)")
    parser.add_argument("--viewpoint", action="append", default=None, metavar="D,T",
                        help="distance_m,angle_deg; repeat for several (default: every viewpoint of the environment)")
    parser.add_argument("--method", choices=("fast", "ga"), default="fast", help="fast (default) or ga (the paper's)")
    parser.add_argument("--joint", action="store_true", help="one pair of scattering colors for all viewpoints")
    parser.add_argument("--holdout", default=None, metavar="D,T",
                        help="calibrate jointly on the other viewpoints and predict this one's full series")
    add_renamed_option(parser, "--lengths-mm", "--lengths", default="0,15",
                       help="calibration lengths D in mm, comma list (default 0,15)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--spp", type=int, default=None, help="samples per pixel (default: from --quality)")
    group.add_argument("--quality", default="default", choices=tuple(QUALITY_PRESETS),
                       help="noise target preset (default: default)")
    parser.add_argument("--seed", type=int, default=0, help="render seed, fixed across candidates (default 0)")
    parser.add_argument("--max-depth", type=int, default=None, help="path depth (default: the materials' own)")
    parser.add_argument("--correction", default="plantcv", choices=tuple(CORRECTION_METHODS),
                        help="colour correction method (default plantcv, the paper's)")
    parser.add_argument("--model", choices=MATERIAL_MODELS, default="subsurface",
                        help="grass material model: subsurface (default, Table 2), refractive or the cheaper thin one")
    from grasspixel.commands.render import add_engine_argument

    add_engine_argument(parser)
    parser.add_argument("--cache", default=None, help="render cache folder (default: the user cache folder)")
    parser.add_argument("--no-cache", action="store_true", help="do not read or write the render cache")
    parser.add_argument("--out", required=True, help="output folder")
    add_progress_option(parser)
    from grasspixel.commands.run import add_yes_option

    add_yes_option(parser)
    parser.set_defaults(func=run)


def parse_viewpoint(text: str, option: str = "--viewpoint") -> tuple[float, float]:
    """``"D,T"`` -> (distance_m, angle_deg), by the one reader of viewpoints
    (:func:`grasspixel.scene.camera.read_viewpoint`).

    Examples
    --------
    >>> parse_viewpoint("1,30")
    (1.0, 30.0)
    """
    from grasspixel.scene.camera import read_viewpoint

    view = read_viewpoint(str(text), option)
    return (view.distance_m, view.angle_deg)



#: Plausible measured Lab of a grass pixel: L* of a reflective surface, chroma of real colours.
PLAUSIBLE_L = (1.0, 100.0)
PLAUSIBLE_CHROMA = 130.0


def _check_plausible(series: Any, path: str) -> None:
    import numpy as np

    for length, lab in zip(series.lengths_mm, series.labs):
        chroma = float(np.hypot(lab[1], lab[2]))
        if not (PLAUSIBLE_L[0] <= lab[0] <= PLAUSIBLE_L[1]) or chroma > PLAUSIBLE_CHROMA:
            raise InputError(
                f"--measurements {path}: Lab ({lab[0]:.1f}, {lab[1]:.1f}, {lab[2]:.1f}) at {length:g} mm "
                f"({series.environment}, d={series.distance_m:g} m, theta={series.angle_deg:g} deg) is not a "
                f"plausible measured colour; allowed L* in [{PLAUSIBLE_L[0]:g}, {PLAUSIBLE_L[1]:g}] and chroma "
                f"<= {PLAUSIBLE_CHROMA:g}"
            )


def _same(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=0, abs_tol=1e-9)


def _find(items: list, distance: float, angle: float) -> Any:
    for item in items:
        if _same(item.distance_m, distance) and _same(item.angle_deg, angle):
            return item
    return None


def _listing(items: list) -> str:
    return ", ".join(f"{i.distance_m:g},{i.angle_deg:g}" for i in items) or "none"


def _progress_display(enabled: bool):
    from contextlib import nullcontext

    if not enabled:
        return nullcontext(None)
    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    return Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                    console=Console(stderr=True), transient=False)


def read_targets(args: argparse.Namespace, lengths: Sequence[float]) -> tuple[list[Any], tuple[float, float] | None]:
    """The calibration targets the options ask for, read and checked before anything is rendered,
    and the held-out viewpoint (None without ``--holdout``)."""
    from grasspixel.calibrate.objective import CalibrationTarget
    from grasspixel.color import get_chart
    from grasspixel.tables import read_chart_table, read_lab_table

    wanted = [parse_viewpoint(v) for v in (args.viewpoint or [])]
    holdout = parse_viewpoint(args.holdout, "--holdout") if args.holdout else None
    series_all = read_lab_table(args.measurements, min_lengths=1)
    charts_all = read_chart_table(args.chart, patch_ids=get_chart(CHART_NAME).patch_ids)
    environment_key = args.environment
    names = {s.environment for s in series_all}
    if environment_key not in names and Path(environment_key).stem in names:
        environment_key = Path(environment_key).stem
    series_env = [s for s in series_all if s.environment == environment_key]
    charts_env = [c for c in charts_all if c.environment == environment_key]
    if not series_env:
        raise InputError(
            f"--environment: {args.environment!r} has no rows in {args.measurements}; environments there: "
            + ", ".join(sorted(names))
        )
    if not wanted:
        wanted = [(s.distance_m, s.angle_deg) for s in series_env]
    if holdout is not None and not any(_same(holdout[0], d) and _same(holdout[1], t) for d, t in wanted):
        wanted.append(holdout)
    targets = []
    for distance, angle in wanted:
        series = _find(series_env, distance, angle)
        if series is None:
            raise InputError(
                f"--viewpoint {distance:g},{angle:g}: not in {args.measurements} for {environment_key}; "
                f"viewpoints there: {_listing(series_env)}"
            )
        chart = _find(charts_env, distance, angle)
        if chart is None:
            raise InputError(
                f"--viewpoint {distance:g},{angle:g}: no reference chart in {args.chart} for {environment_key}; "
                f"viewpoints there: {_listing(charts_env)}"
            )
        _check_plausible(series, args.measurements)
        targets.append(CalibrationTarget(series, chart, lengths))
    if holdout is not None and len(targets) < 2:
        raise InputError("--holdout: needs at least one other viewpoint to calibrate on")
    return targets, holdout


def fit(args: argparse.Namespace, evaluators: Sequence[Any], holdout: tuple[float, float] | None,
        progress: Callable[[dict], None]) -> tuple[list[Any], dict | None]:
    """The calibrations the options ask for: one per viewpoint, one joint (``--joint``), or one on
    the others with the held-out viewpoint predicted (``--holdout``); and the holdout's entry."""
    from grasspixel.calibrate import calibrate
    from grasspixel.calibrate.joint import calibrate_joint, holdout_prediction

    if holdout is not None:
        held = next(ev for ev in evaluators if _same(ev.target.distance_m, holdout[0])
                    and _same(ev.target.angle_deg, holdout[1]))
        prediction = holdout_prediction(evaluators, held, method=args.method, progress=progress)
        return [prediction.calibration], prediction.to_dict()
    if args.joint and len(evaluators) > 1:
        return [calibrate_joint(evaluators, method=args.method, progress=progress)], None
    return [calibrate([ev], method=args.method, progress=progress) for ev in evaluators], None


def run(args: argparse.Namespace) -> int:
    from grasspixel.calibrate.objective import make_evaluator_factory
    from grasspixel.fileio import write_json
    from grasspixel.render.cache import RenderCache
    from grasspixel.render.quality import get_quality
    from grasspixel.scene import GrassMaterials, environment_from_name

    from grasspixel.fileio import check_writable_dir
    from grasspixel.render.cache import default_cache_dir
    from grasspixel.validation import check_quantity, read_lengths_mm

    lengths = read_lengths_mm(args.lengths_mm, "--lengths-mm")
    if args.spp is not None:
        check_quantity("spp", "--spp", args.spp)
    check_quantity("seed", "--seed", args.seed)
    quality = get_quality(args.quality)
    check_writable_dir(args.out, "--out")
    if not args.no_cache:
        check_writable_dir(args.cache if args.cache is not None else default_cache_dir(), "--cache")
    targets, holdout = read_targets(args, lengths)  # everything checked before anything is rendered
    if args.spp is not None:  # a quality preset's spp is bounded by the preset
        from grasspixel.experiment.plan import CALIBRATION_EVALUATIONS_ESTIMATE, check_command_limit

        windows = CALIBRATION_EVALUATIONS_ESTIMATE * len(lengths) * len(targets)
        check_command_limit(windows, args.spp, min(t.distance_m for t in targets), f"{args.engine}:{args.model}",
                            None if args.no_cache else args.cache, args.yes, "calibrate")

    environment = environment_from_name(args.environment)
    cache = RenderCache(args.cache, enabled=not args.no_cache)
    factory = make_evaluator_factory(environment=environment, spp=args.spp, quality=quality.name, seed=args.seed,
                                     max_depth=args.max_depth, cache=cache, correction_method=args.correction,
                                     chart=CHART_NAME, materials=GrassMaterials(model=args.model),
                                     engine=args.engine)
    evaluators = [factory(t) for t in targets]

    out = Path(args.out)
    with _progress_display(not args.no_progress) as bar:
        task = bar.add_task("calibrating", total=None) if bar else None

        def progress(entry: dict) -> None:
            if bar is None:
                return
            step = entry.get("generation", entry.get("iteration"))
            best = entry.get("best_max_delta_e", float("nan"))
            bar.update(task, description=f"{args.method}: step {step}, {entry.get('renders')} renders, "
                                          f"best max dE00 {best:.3f}")

        results, holdout_entry = fit(args, evaluators, holdout, progress)
    for result in results:
        result.settings["cache"] = cache.stats.as_dict()
    if len(results) == 1:
        document = results[0].to_dict()
        if holdout_entry is not None:
            document["holdout"] = holdout_entry
    else:
        document = {"calibrations": [r.to_dict() for r in results]}
    write_json(out / "calibration.json", document)
    for result in results:
        print(result.summary())
    if holdout_entry is not None:
        h = holdout_entry
        print(f"held-out {h['label']}: mean dE00 {h['comparison']['mean_delta_e']:.2f}, "
              f"max {h['comparison']['max_delta_e']:.2f}; mapping agrees: {h['mapping']['agrees']}")
    print(f"-> {out / 'calibration.json'} (cache: {cache.stats.hits} hits, {cache.stats.misses} misses)")
    return 0
