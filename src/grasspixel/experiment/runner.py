"""The runner: the paper's whole Section 5 for every environment and viewpoint of an experiment.

For each environment and viewpoint, named steps in order (pvlib's ModelChain style):

1. ``reference``: the measurements to compare with: read from the Lab and chart tables, or made
   by the simulator from hidden materials with camera perturbations (a *synthetic* reference, as
   the demo uses; every output then says so);
2. ``calibrate``: fit M_Y, M_G to the reference at the calibration lengths D (Section 4.3), per
   viewpoint or jointly, with held-out viewpoints predicted (beyond the paper);
3. ``sweep``: render and measure every length with the calibrated materials, corrected to the
   reference chart (Section 4.2); in prediction mode (no reference) with the default materials,
   corrected to the datasheet chart;
4. ``compare``: Table 3 (dE00 per length, mean and max), the chart check (mean dE00 of the 24
   patches, real vs CG, Section 5.1.2), the colour-scale mappings of CG and reference (Section
   5.3.1) and their comparison (Section 5.3.2).

Every render goes through the content-hash render cache, so a run stopped at any moment (Ctrl-C,
``kill -9``) and started again redoes no finished render. Result files are written atomically at the
end; the report is built last.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np

from grasspixel import __version__
from grasspixel.errors import ConfigError, GrassPixelError
from grasspixel.experiment.config import ExperimentConfig
from grasspixel.fileio import write_json, write_text

__all__ = ["RunSummary", "run_experiment", "SYNTHETIC_NOTICE", "image_stem"]

#: Said plainly in the manifest, the console and the report whenever the reference is simulated.
SYNTHETIC_NOTICE = "synthetic reference, not real measurements"


def image_stem(environment: str, distance_m: float, angle_deg: float, length_mm: float) -> str:
    """File stem of a window image in ``images/`` (the results-directory contract).

    Examples
    --------
    >>> image_stem("iso3664", 1, 0, 7.5)
    'iso3664_d1.00_t0.00_L7.50'
    """
    return f"{environment}_d{distance_m:.2f}_t{angle_deg:.2f}_L{length_mm:.2f}"


@dataclass
class RunSummary:
    """What a run produced."""

    out_dir: Path
    report: Path | None
    renders: int
    cache_hits: int
    wall_s: float
    synthetic_reference: bool
    table3: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class _View:
    environment: str
    distance_m: float
    angle_deg: float
    evaluator: Any = None
    reference: Any = None  # LabSeries or None
    reference_chart: Any = None  # ChartMeasurement or None
    calibration: Any = None
    cg_series: Any = None

    @property
    def key(self) -> tuple[str, float, float]:
        return (self.environment, self.distance_m, self.angle_deg)


class _Steps:
    """A rich progress display over the named steps, with counts of renders and cache hits."""

    def __init__(self, total: int, console: Any, enabled: bool) -> None:
        self.total = total
        self.console = console
        self.enabled = enabled
        self._progress = None
        self._task = None

    def __enter__(self) -> "_Steps":
        if self.enabled:
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            self._progress = Progress(TextColumn("{task.description:<48}"), BarColumn(), MofNCompleteColumn(),
                                      TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                                      console=self.console, transient=False)
            self._progress.__enter__()
            self._task = self._progress.add_task("starting", total=self.total)
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._progress is not None:
            self._progress.__exit__(*exc)

    def describe(self, text: str) -> None:
        if self._progress is not None:
            self._progress.update(self._task, description=text)

    def advance(self, steps: float = 1.0) -> None:
        if self._progress is not None:
            self._progress.advance(self._task, steps)


def _environment(spec: Any) -> Any:
    from grasspixel.scene import environment_from_name, hdri

    if spec.preset is not None:
        return environment_from_name(spec.preset)
    return hdri(spec.hdri, rotation_deg=spec.rotation_deg, scale=spec.scale)


def _design(config: ExperimentConfig) -> Any:
    from grasspixel.pixel import GrassPixelDesign

    try:
        return GrassPixelDesign(**config.design_overrides)
    except TypeError as error:
        raise ConfigError(f"design: {error}") from None


def _placeholder_target(view: _View, lengths: Sequence[float], chart_name: str) -> Any:
    """A prediction target: the datasheet chart as the correction target, no measured Lab.

    The evaluator only uses the target's chart in prediction mode; the Lab rows are a neutral
    placeholder never compared with anything.
    """
    from grasspixel.calibrate import CalibrationTarget
    from grasspixel.color import get_chart
    from grasspixel.tables import ChartMeasurement, LabSeries

    chart = get_chart(chart_name)
    series = LabSeries(view.environment, view.distance_m, view.angle_deg, np.asarray(lengths, float),
                       np.tile([50.0, 0.0, 0.0], (len(lengths), 1)))
    measurement = ChartMeasurement(view.environment, view.distance_m, view.angle_deg, tuple(chart.patch_ids),
                                   np.asarray(chart.reflectance_acescg, float))
    return CalibrationTarget(series, measurement, (float(lengths[0]),))


def _load_reference(config: ExperimentConfig, views: list[_View]) -> None:
    from grasspixel.tables import read_chart_table, read_lab_table

    series = {s.key: s for s in read_lab_table(config.measurements_lab)}
    charts = {c.key: c for c in read_chart_table(config.measurements_chart)}
    for view in views:
        for name, table, path in (("Lab", series, config.measurements_lab),
                                  ("chart", charts, config.measurements_chart)):
            if view.key not in table:
                raise ConfigError(
                    f"measurements: the {name} table {str(path)!r} has no rows for environment "
                    f"{view.environment!r} at d={view.distance_m:g} m, theta={view.angle_deg:g} deg; "
                    f"it has: " + ", ".join(f"{k[0]} d={k[1]:g} theta={k[2]:g}" for k in sorted(table))
                )
        view.reference = series[view.key]
        view.reference_chart = charts[view.key]
        missing = [v for v in config.lengths_mm if not np.any(np.isclose(view.reference.lengths_mm, v, atol=1e-6))]
        if missing:
            raise ConfigError(
                f"measurements.lab: {view.environment} d={view.distance_m:g} m theta={view.angle_deg:g} deg "
                f"lacks the lengths {', '.join(f'{v:g}' for v in missing)} mm of [lengths]"
            )


def _simulator_options(config: ExperimentConfig, design: Any, cache: Any) -> dict[str, Any]:
    from grasspixel.scene import GrassMaterials

    return dict(spp=config.spp, quality=config.quality_preset, seed=config.seed, design=design,
                materials=GrassMaterials(model=config.material_model,
                                         scattering_radius_mm=config.scattering_radius_mm),
                chart=config.chart, height_m=config.camera_height_m, cache=cache)


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def _versions() -> dict[str, str]:
    versions = {"grasspixel": __version__, "python": platform.python_version()}
    for name in ("mitsuba", "drjit", "numpy", "colour"):
        with contextlib.suppress(Exception):
            versions[name] = __import__(name).__version__
    with contextlib.suppress(Exception):
        from grasspixel.render import active_variant

        versions["variant"] = active_variant() or ""
    return versions


@contextlib.contextmanager
def _interrupt_message(console: Any, command_hint: str) -> Iterator[None]:
    try:
        yield
    except KeyboardInterrupt:
        console.print(f"[yellow]interrupted.[/] Finished renders are cached; run `{command_hint}` again to "
                      "resume where it stopped.")
        raise


def run_experiment(
    config: ExperimentConfig,
    out_dir: str | Path | None = None,
    cache_dir: str | Path | None = None,
    console: Any = None,
    progress: bool = True,
    report: bool = True,
    command_hint: str = "grasspixel run",
) -> RunSummary:
    """Run an experiment and write its results directory (see ``docs/experiment.md``).

    Parameters
    ----------
    config
        A validated experiment (:func:`grasspixel.experiment.load_experiment`).
    out_dir
        Results directory (default ``config.output``).
    cache_dir
        Render cache folder (default ``$XDG_CACHE_HOME/grasspixel``).
    console
        A ``rich.console.Console`` for messages (default: a new one on stderr).
    progress
        Show progress bars.
    report
        Build figures and ``report.html`` at the end.

    Returns
    -------
    RunSummary
    """
    from rich.console import Console

    from grasspixel.calibrate import calibrate, make_evaluator_factory
    from grasspixel.calibrate.joint import holdout_prediction
    from grasspixel.calibrate.objective import CalibrationTarget
    from grasspixel.calibrate.twin import CameraPerturbation, describe_perturbation, make_twin_reference
    from grasspixel.render.cache import RenderCache
    from grasspixel.render.output import write_exr, write_png_preview

    console = console or Console(stderr=True)
    out = Path(out_dir) if out_dir is not None else config.output
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output: {str(out)!r} exists and is not a directory")
    started_wall = time.perf_counter()
    started = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    cache = RenderCache(cache_dir)
    design = _design(config)
    environments = {spec.name: _environment(spec) for spec in config.environments}
    views = [_View(name, d, a) for name in environments for d, a in config.viewpoints]
    lengths = list(config.lengths_mm)
    synthetic = config.synthetic_reference is not None
    if config.measurements_lab is not None:
        _load_reference(config, views)
    options = _simulator_options(config, design, cache)

    renders_per_view = len(lengths) + (len(lengths) + 24 if synthetic else 0) + (12 if config.has_reference else 0)
    with _interrupt_message(console, command_hint), \
            _Steps(len(views) * renders_per_view, console, progress) as steps:
        # 1. reference
        reference_info = None
        if synthetic:
            spec = config.synthetic_reference
            perturbation = CameraPerturbation(exposure_gain=spec.exposure, white_balance_gains=spec.white_balance,
                                              noise_relative=spec.noise, noise_floor=spec.noise / 20.0)
            if spec.kind == "spectral":
                from grasspixel.reference.photograph import experiment_reference

                steps.describe(f"reference  spectral photographs of {len(views)} viewpoints")
                reference_info = experiment_reference(config, views, environments, design, cache, out, steps.advance)
            for view in (views if spec.kind == "rgb" else []):
                steps.describe(f"reference  {view.environment} d={view.distance_m:g} theta={view.angle_deg:g}")
                series, charts = make_twin_reference(
                    environments[view.environment], [(view.distance_m, view.angle_deg)], spec.yellow, spec.green,
                    lengths, perturbation, seed=spec.seed, environment_name=view.environment,
                    **{k: v for k, v in options.items() if k not in ("seed", "height_m")})
                view.reference, view.reference_chart = series[0], charts[0]
                steps.advance(len(lengths) + 24)

        # 2-3. calibrate and sweep. Per viewpoint, each viewpoint is finished (calibrated, swept,
        # its chart measured) and its loaded scenes released before the next, so memory stays
        # bounded; a joint fit needs every viewpoint's evaluator at once.
        from grasspixel.scene import GrassMaterials
        from grasspixel.tables import LabSeries

        calibrations: list[dict[str, Any]] = []
        holdouts: list[dict[str, Any]] = []
        default = GrassMaterials()
        images_dir = out / "images"
        window_images: dict[tuple[str, float, float, float], np.ndarray] = {}
        chart_means = []

        def evaluator_for(view: _View) -> Any:
            factory = make_evaluator_factory(environment=environments[view.environment], **options)
            if view.reference is not None:
                target = CalibrationTarget(view.reference, view.reference_chart, config.calibration_lengths_mm)
            else:
                target = _placeholder_target(view, lengths, config.chart)
            return factory(target)

        def sweep(view: _View) -> None:
            steps.describe(f"sweep      {view.environment} d={view.distance_m:g} theta={view.angle_deg:g}")
            yellow = view.calibration.yellow if view.calibration is not None else default.yellow_scattering_color
            green = view.calibration.green if view.calibration is not None else default.green_scattering_color
            labs = []
            for length in lengths:
                image = view.evaluator.image(yellow, green, length)
                labs.append(view.evaluator.measure(image))
                window_images[view.key + (length,)] = image
                steps.advance(1)
            view.cg_series = LabSeries(view.environment, view.distance_m, view.angle_deg,
                                       np.asarray(lengths, float), np.array(labs))
            chart_means.append(_rendered_chart(view))
            view.evaluator.correction  # fitted (kept) before the scenes go
            release = getattr(view.evaluator.simulator, "release", None)
            if release is not None:
                release()

        if not config.has_reference or config.calibration_mode == "per-viewpoint":
            for view in views:
                view.evaluator = evaluator_for(view)
                if config.has_reference:
                    steps.describe(f"calibrate  {view.environment} d={view.distance_m:g} theta={view.angle_deg:g}")
                    view.calibration = calibrate(view.evaluator, method=config.calibration_method)
                    calibrations.append(view.calibration.to_dict())
                    steps.advance(12)
                sweep(view)
        else:
            for view in views:
                view.evaluator = evaluator_for(view)
            fitted = [v for v in views if (v.distance_m, v.angle_deg) not in config.holdout]
            steps.describe(f"calibrate  joint over {len(fitted)} viewpoints")
            if config.calibration_method == "fast":
                result = calibrate([v.evaluator for v in fitted], method="fast", require_criterion=False)
            else:
                result = calibrate([v.evaluator for v in fitted], method=config.calibration_method)
            result.settings["joint"] = True
            calibrations.append(result.to_dict())
            for view in views:
                view.calibration = result
                if (view.distance_m, view.angle_deg) in config.holdout:
                    prediction = holdout_prediction([v.evaluator for v in fitted] + [view.evaluator],
                                                    view.evaluator, method=config.calibration_method,
                                                    levels=config.levels, tolerance=config.tolerance)
                    holdouts.append(prediction.to_dict())
            steps.advance(12 * len(views))
            for view in views:
                sweep(view)

    # 4. compare, map, check: pure computation on the measured series.
    results = _analyse(config, views)
    _write_results(config, out, views, results, calibrations, holdouts, chart_means, window_images, images_dir,
                   write_exr, write_png_preview)
    finished = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    renders = cache.stats.misses
    manifest = {
        "experiment": _jsonable(config.source),
        "name": config.name,
        "mode": config.mode,
        "synthetic_reference": synthetic,
        "notice": (f"{SYNTHETIC_NOTICE} ({config.synthetic_reference.kind})" if synthetic else None),
        "synthetic_reference_settings": None if not synthetic else reference_info or {
            "kind": "rgb",
            "hidden_yellow": list(config.synthetic_reference.yellow),
            "hidden_green": list(config.synthetic_reference.green),
            "perturbation": describe_perturbation(perturbation),
            "seed": config.synthetic_reference.seed,
        },
        "versions": _versions(),
        "seeds": {"render": config.seed,
                  "reference": None if not synthetic else config.synthetic_reference.seed},
        "quality": {"preset": config.quality_preset, "spp": config.spp, "material_model": config.material_model},
        "started": started,
        "finished": finished,
        "wall_s": round(time.perf_counter() - started_wall, 3),
        "renders": renders,
        "cache_hits": cache.stats.hits,
        "cache_dir": str(cache.directory),
        "viewpoints": [{"environment": v.environment, "distance_m": v.distance_m, "angle_deg": v.angle_deg}
                       for v in views],
        "lengths_mm": lengths,
        "levels": config.levels,
        "tolerance": config.tolerance,
    }
    write_json(out / "manifest.json", manifest)
    report_path = None
    if report:
        from grasspixel.report import build_report

        report_path = build_report(out)
    return RunSummary(out_dir=out, report=report_path, renders=renders, cache_hits=cache.stats.hits,
                      wall_s=time.perf_counter() - started_wall, synthetic_reference=synthetic,
                      table3=results["table3"])


def _rendered_chart(view: _View) -> Any:
    from grasspixel.measure.window import patch_means
    from grasspixel.tables import ChartMeasurement

    evaluator = view.evaluator
    image, boxes = evaluator.simulator.chart_image()
    rgb = patch_means(evaluator.develop(image), boxes, inset=evaluator.patch_inset)
    return ChartMeasurement(view.environment, view.distance_m, view.angle_deg,
                            tuple(view.evaluator.target.chart.patch_ids), rgb)


def _analyse(config: ExperimentConfig, views: list[_View]) -> dict[str, Any]:
    from grasspixel.mapping import color_scale_mapping, compare_mappings, compare_series

    table3, mappings, comparisons, checks = [], [], [], []
    for view in views:
        head = {"environment": view.environment, "distance_m": view.distance_m, "angle_deg": view.angle_deg}
        cg = color_scale_mapping(view.cg_series.lengths_mm, view.cg_series.labs, config.levels, config.tolerance)
        mappings.append(dict(head, source="cg", **_mapping_entry(cg)))
        if view.reference is None:
            continue
        real_labs = _labs_at(view.reference, view.cg_series.lengths_mm)
        series = compare_series(view.cg_series.labs, real_labs, view.cg_series.lengths_mm)
        real = color_scale_mapping(view.cg_series.lengths_mm, real_labs, config.levels, config.tolerance)
        mappings.append(dict(head, source="real", **_mapping_entry(real)))
        comparison = compare_mappings(cg, real)
        entry = dict(head, **series.to_dict())
        table3.append(entry)
        comparisons.append(dict(head, series=series.to_dict(), mapping=comparison.to_dict()))
        residual = np.asarray(view.evaluator.correction.residual_delta_e, float)
        checks.append(dict(head, mean_delta_e=float(residual.mean()), max_delta_e=float(residual.max()),
                           passed=bool(residual.mean() < 3.0)))
    return {"table3": table3, "mappings": mappings, "comparisons": comparisons, "chart_checks": checks}


def _labs_at(series: Any, lengths: Sequence[float]) -> np.ndarray:
    rows = []
    for length in lengths:
        index = int(np.argmin(np.abs(series.lengths_mm - length)))
        rows.append(series.labs[index])
    return np.array(rows)


def _mapping_entry(mapping: Any) -> dict[str, Any]:
    data = mapping.to_dict()
    for key in ("environment", "distance_m", "angle_deg"):
        data.pop(key, None)
    return data


def _write_results(config, out, views, results, calibrations, holdouts, chart_means, window_images, images_dir,
                   write_exr, write_png_preview) -> None:
    from grasspixel.tables import write_chart_table, write_lab_table

    out.mkdir(parents=True, exist_ok=True)
    write_lab_table(out / "lab.csv", [v.cg_series for v in views])
    write_chart_table(out / "chart.csv", chart_means)
    if any(v.reference is not None for v in views):
        write_lab_table(out / "lab_real.csv", [v.reference for v in views if v.reference is not None])
        write_chart_table(out / "chart_real.csv", [v.reference_chart for v in views if v.reference is not None])
        write_json(out / "comparison.json", _jsonable({"viewpoints": results["comparisons"]}))
        write_text(out / "comparison.csv", _table_csv(results["table3"], ("environment", "distance_m", "angle_deg",
                                                                          "mean_delta_e", "max_delta_e")))
        write_json(out / "chart_check.json", _jsonable({"viewpoints": results["chart_checks"]}))
        write_text(out / "chart_check.csv", _table_csv(results["chart_checks"], ("environment", "distance_m",
                                                                                "angle_deg", "mean_delta_e",
                                                                                "max_delta_e", "passed")))
        write_json(out / "calibration.json", _jsonable({"calibrations": calibrations, "holdouts": holdouts}))
    write_json(out / "mapping.json", _jsonable({"mappings": results["mappings"]}))
    write_text(out / "mapping.csv", _mapping_csv(results["mappings"]))
    for (environment, distance, angle, length), image in window_images.items():
        stem = image_stem(environment, distance, angle, length)
        write_exr(images_dir / f"{stem}.exr", image)
        write_png_preview(images_dir / f"{stem}.png", np.clip(image, 0.0, None))


def _table_csv(rows: list[dict[str, Any]], columns: Sequence[str]) -> str:
    lines = [",".join(columns)]
    for row in rows:
        lines.append(",".join(_cell(row.get(c)) for c in columns))
    return "\n".join(lines) + "\n"


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return repr(round(value, 6))
    return str(value)


def _mapping_csv(entries: list[dict[str, Any]]) -> str:
    lines = ["source,environment,distance_m,angle_deg,level,lengths_mm,best_length_mm,best_delta_e,feasible"]
    for entry in entries:
        for level in entry.get("levels_detail", []):
            lengths = ";".join(f"{v:g}" for v in level.get("lengths_mm", []))
            best = level.get("best_length_mm")
            best_de = level.get("best_delta_e")
            lines.append(",".join([entry["source"], entry["environment"], _cell(entry["distance_m"]),
                                   _cell(entry["angle_deg"]), str(level["level"]), lengths,
                                   "" if best is None else f"{best:g}",
                                   "" if best_de is None else _cell(float(best_de)), str(entry["feasible"])]))
    return "\n".join(lines) + "\n"
