"""``grasspixel sensitivity EXPERIMENT.toml --out DIR``: how far the level lengths hang on the guesses.

A global sensitivity study (:mod:`grasspixel.uncertainty`) at the experiment's viewpoints over the
plausible ranges of the values the paper never gave (``docs/uncertainty.md``; ``[uncertainty]`` of
the experiment file picks the parameters, their ranges and the sampling): Morris screening, then
Sobol indices on the few that matter, every simulation a length sweep of the twin through the render
cache. A study of the spectral reference's parameters (or ``[uncertainty] calibrate = true``)
calibrates the twin to the reference photographs first in every simulation, as a run does
(:func:`make_simulator`). It prints its plan (sweeps, renders, the calibrations' and the reference
photographs' renders, estimated minutes) before the study starts and writes

- ``sensitivity.csv``: parameter, range, effect on each level's length (mm), indices (long form);
- ``bands.csv``: each level's chosen length at the nominal values and its 5 - 95 % band;
- ``figures/tornado_*.png|svg`` and ``figures/bands_*.png|svg``, one of each per viewpoint;
- ``next_measurements.csv``: the parameters that move the level lengths, largest first, with the
  photograph or measurement of a real pixel that would narrow each (the report's "What to
  photograph next");
- ``study.json``: the plan, the parameters screened and selected, the timings.

Every input is checked before anything renders; a range outside a parameter's rule is one line and
exit code 2. This module imports nothing heavy at import time (no scipy, matplotlib, colour,
Mitsuba or SALib): building the command line stays fast.
"""

from __future__ import annotations

import argparse
from typing import Any


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sensitivity",
        help="global sensitivity study of the level lengths over the values the paper never gave",
        description="Morris screening, then Sobol indices (SALib) of each level's chosen length and dE00(0, 15 mm) "
                    "at the experiment's viewpoints over the plausible ranges of docs/uncertainty.md "
                    "([uncertainty] in the experiment file overrides them). Writes sensitivity.csv, bands.csv, "
                    "a tornado and a band chart per viewpoint, next_measurements.csv and study.json into DIR.",
    )
    parser.add_argument("experiment", metavar="EXPERIMENT.toml", help="experiment file (docs/experiment.md)")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for the study's files")
    parser.add_argument("--cache", metavar="DIR", default=None,
                        help="render cache folder (default: DIR/cache); a study started again re-renders nothing")
    parser.add_argument("--dry-run", action="store_true", help="print the plan and stop")
    parser.add_argument("--seconds-per-sweep", type=float, default=None, metavar="S",
                        help="estimate the minutes from S seconds per sweep instead of timing the first one")
    from grasspixel.commands.run import add_yes_option

    add_yes_option(parser)
    parser.set_defaults(func=run)


def baselines(config: Any) -> dict[tuple, tuple[Any, Any]]:
    """``(environment, distance_m, angle_deg)`` -> ``(Configuration, Viewpoint)`` of an experiment:
    its design, environment (the booth's lamps above the pixel top wherever it stands), materials,
    measurement settings (engine included) and pixel height, as a run of the experiment measures them,
    and, with a spectral reference, the settings it is photographed with."""
    from grasspixel.errors import ConfigError
    from grasspixel.measure.measurement import MeasurementSettings
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import GrassMaterials, Viewpoint, environment_from_name, hdri
    from grasspixel.uncertainty.parameters import Configuration

    try:
        design = GrassPixelDesign(**config.design_overrides)
    except TypeError as error:
        raise ConfigError(f"design: {error}") from None
    materials = GrassMaterials(model=config.material_model, scattering_radius_mm=config.scattering_radius_mm)
    settings = MeasurementSettings(quality=config.quality_preset, spp=config.spp, seed=config.seed, chart=config.chart,
                                   estimator=config.estimator, crop=config.crop, crop_size=config.crop_size,
                                   engine=config.engine)
    reference = None
    if config.synthetic_reference is not None and config.synthetic_reference.kind == "spectral":
        from grasspixel.reference.photograph import experiment_reference_settings

        reference = experiment_reference_settings(config)  # what the run photographs with
    out = {}
    for spec in config.environments:
        if spec.preset is not None:
            environment = environment_from_name(spec.preset, config.pixel_top_height_m)
        else:
            environment = hdri(spec.hdri, rotation_deg=spec.rotation_deg, scale=spec.scale)
        configuration = Configuration(design, environment, materials, settings, config.pixel_top_height_m, reference)
        for distance, angle in config.viewpoints:
            out[(spec.name, distance, angle)] = (configuration,
                                                 Viewpoint(distance, angle, height_m=config.camera_height_m))
    return out


def make_simulator(config: Any) -> Any:
    """The study's simulator: :class:`~grasspixel.uncertainty.simulators.CalibratingSimulator` (the
    run's procedure: photograph, calibrate, sweep) when ``[uncertainty] calibrate`` resolves true,
    else :class:`~grasspixel.uncertainty.simulators.SweepSimulator` (the uncalibrated twin)."""
    from grasspixel.uncertainty.simulators import CalibratingSimulator, SweepSimulator

    if config.uncertainty is not None and config.uncertainty.calibrate:
        return CalibratingSimulator(baselines(config), config.lengths_mm, config.calibration_lengths_mm,
                                    config.calibration_method)
    return SweepSimulator(baselines(config), config.lengths_mm)


def study_ranges(config: Any, simulator: Any) -> dict[tuple, dict[str, Any]]:
    """The ranges of each viewpoint: the listed parameters (every one of the twin when none is listed,
    and of the spectral reference in a calibrating study) that apply there (the booth's lamps not in
    the classroom, the thin model's transmissions only with the thin model), the experiment's ranges
    over the registry's, each checked on the viewpoint's baseline before anything renders."""
    from grasspixel.uncertainty.parameters import PARAMETERS, parameter_range, validate_ranges

    spec = config.uncertainty
    listed = spec.parameters if spec is not None else None
    overrides = spec.ranges if spec is not None else {}
    stages = ("twin", "reference") if spec is not None and spec.calibrate else ("twin",)
    names = list(listed) if listed is not None else [n for n, p in PARAMETERS.items() if p.stage in stages]
    simulator.check(names)
    out = {}
    for key, (baseline, _) in simulator.baselines.items():
        here = {n: overrides.get(n) or parameter_range(n) for n in names if simulator.applies(n, key)}
        validate_ranges(baseline, here)
        out[key] = here
    return out


def plan_of(simulator: Any, ranges: dict, settings: Any) -> Any:
    """The :class:`~grasspixel.uncertainty.study.StudyPlan` of a study: its sweeps, their renders and,
    for a calibrating simulator, the calibrations' and the reference photographs' renders."""
    from grasspixel.uncertainty.study import study_plan

    first = next(iter(ranges))
    calibration = getattr(simulator, "calibration_renders_per_simulation", None)
    reference = getattr(simulator, "reference_renders", None)
    return study_plan(list(ranges.values()), settings, simulator.renders_per_simulation(first),
                      reference_renders=reference(ranges) if callable(reference) else 0,
                      calibration_renders_per_simulation=calibration(first) if callable(calibration) else 0)


def _print_plan(plan: Any, ranges: dict, settings: Any, seconds_per_sweep: float | None) -> None:
    varying = sorted({n for r in ranges.values() for n, v in r.items() if not v.held})
    print(f"plan: {plan.viewpoints} viewpoint(s), {len(varying)} parameter(s) varied; Morris {settings.morris_trajectories} "
          f"trajectories, Sobol N = {settings.sobol_base_samples} on at most {settings.sobol_parameters}")
    print(f"plan: {plan.simulations} sweeps at most ({', '.join(str(n) for n in plan.simulations_per_viewpoint)} per "
          f"viewpoint), {plan.renders} renders at most ({plan.renders_per_simulation} per sweep; the render cache "
          "skips any it has)")
    if plan.calibration_renders_per_simulation or plan.reference_renders:
        print(f"plan: each sweep of the twin calibrated first to the spectral reference: of its "
              f"{plan.renders_per_simulation} renders at most, {plan.calibration_renders_per_simulation} are the "
              f"calibration's; {plan.reference_renders} spectral renders of the reference photographs (each distinct "
              "reference once per viewpoint)")
    if seconds_per_sweep is not None:
        print(f"plan: about {plan.minutes(seconds_per_sweep):.1f} min at {seconds_per_sweep:.1f} s per sweep")


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from grasspixel.experiment.config import load_experiment
    from grasspixel.fileio import check_writable_dir
    from grasspixel.uncertainty.study import StudySettings

    if args.seconds_per_sweep is not None and not args.seconds_per_sweep > 0:
        from grasspixel.errors import InputError

        raise InputError(f"--seconds-per-sweep: {args.seconds_per_sweep!r} must be > 0")
    config = load_experiment(args.experiment)
    out = check_writable_dir(args.out, "--out")
    settings = (config.uncertainty.settings if config.uncertainty is not None
                else StudySettings(levels=config.levels, tolerance=config.tolerance))
    simulator = make_simulator(config)
    ranges = study_ranges(config, simulator)
    first = next(iter(ranges))
    plan = plan_of(simulator, ranges, settings)
    if config.spp is not None:  # a quality preset's spp is bounded by the preset
        from grasspixel.experiment.plan import check_command_limit

        check_command_limit(plan.renders, config.spp, min(d for d, _ in config.viewpoints),
                            f"{config.engine}:{config.material_model}", args.cache, args.yes, "sensitivity")
    _print_plan(plan, ranges, settings, args.seconds_per_sweep)
    if args.dry_run:
        return 0
    from grasspixel.render.cache import RenderCache

    simulator.cache = RenderCache(Path(args.cache) if args.cache else out / "cache")
    seconds = args.seconds_per_sweep
    if seconds is None:  # the nominal sweep of the first viewpoint: the study's own first simulation
        start = time.perf_counter()
        simulator.lab_series({n: r.value_at(0.0) for n, r in ranges[first].items() if r.held}, first)
        seconds = time.perf_counter() - start
        what = ("simulation (its reference photographs, calibration and sweep)" if plan.calibration_renders_per_simulation
                else "sweep")
        print(f"plan: the first {what} took {seconds:.1f} s: about {plan.minutes(seconds):.1f} min in all")
    studies = _run(simulator, ranges, settings)
    _write(out, studies, plan, simulator)
    _print_next(studies)
    print(f"sensitivity: {out / 'sensitivity.csv'}, {out / 'bands.csv'}, figures in {out / 'figures'}")
    return 0


def _run(simulator: Any, ranges: dict, settings: Any) -> list:
    from grasspixel.uncertainty.study import study_viewpoint

    studies = []
    for i, (key, here) in enumerate(ranges.items()):
        print(f"study {i + 1}/{len(ranges)}: {key[0]}, {key[1]:g} m, {key[2]:g} deg", flush=True)
        study = study_viewpoint(simulator, key, here, settings)
        print(f"  {study.simulations} sweeps in {study.seconds / 60:.1f} min; Sobol on "
              f"{', '.join(study.selected) or 'none'}", flush=True)
        studies.append(study)
    return studies


def _print_next(studies: list) -> None:
    """What to photograph or measure next: the parameters that move the levels most."""
    from grasspixel.uncertainty.parameters import get_parameter
    from grasspixel.uncertainty.study import dominant_parameters

    for name, effect in dominant_parameters(studies):
        print(f"to narrow the bands: {name} (moves a level by up to {effect:.2f} mm): "
              f"{get_parameter(name).narrowed_by}")


def _write(out: Any, studies: list, plan: Any, simulator: Any) -> None:
    from grasspixel.fileio import write_json
    from grasspixel.mapping.shape import TABLE4_REAL_LISTS_MM, TABLE4_VIEW
    from grasspixel.report.figures import write_figure
    from grasspixel.report.uncertainty import figure_bands, figure_tornado
    from grasspixel.tables import write_band_table, write_next_measurements_table, write_sensitivity_table
    from grasspixel.uncertainty.parameters import get_parameter
    from grasspixel.uncertainty.study import band_rows, dominant_parameters, next_measurements, sensitivity_rows

    rows = [r for s in studies for r in sensitivity_rows(s)]
    bands = [r for s in studies for r in band_rows(s)]
    write_sensitivity_table(out / "sensitivity.csv", rows)
    write_band_table(out / "bands.csv", bands)
    write_next_measurements_table(out / "next_measurements.csv", next_measurements(rows))
    (out / "figures").mkdir(exist_ok=True)
    for study in studies:
        key = tuple(study.key)
        real = TABLE4_REAL_LISTS_MM if (key[0], float(key[1]), float(key[2])) == TABLE4_VIEW else None
        write_figure(figure_tornado(key, rows), out / "figures")
        write_figure(figure_bands(key, bands, real), out / "figures")
    write_json(out / "study.json", {
        "plan": {"sweeps_at_most": plan.simulations, "renders_at_most": plan.renders},
        "viewpoints": [{"environment": s.key[0], "distance_m": s.key[1], "angle_deg": s.key[2],
                        "screened": list(s.screened), "selected": list(s.selected), "sweeps": s.simulations,
                        "seconds": s.seconds, "band_source": s.band_source} for s in studies],
        "next_measurements": [{"parameter": name, "largest_mu_star_mm": effect,
                               "narrowed_by": get_parameter(name).narrowed_by}
                              for name, effect in dominant_parameters(studies)],
        "renders": simulator.renders, "cache_hits": simulator.cache_hits, "sweeps": simulator.sweeps,
        "sweep_seconds": simulator.seconds,
        "calibrating": hasattr(simulator, "calibrations"),
        "references": len(getattr(simulator, "references", {})),
        "reference_seconds": getattr(simulator, "reference_seconds", 0.0),
        "calibrations": getattr(simulator, "calibrations", []),
    })
