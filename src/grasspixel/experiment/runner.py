"""The runner: the paper's whole Section 5 for every environment and viewpoint of an experiment.

:class:`ExperimentChain` chains named steps, as pvlib's ``ModelChain`` does; each is a method with
typed inputs and outputs (the dataclasses below) and each can be replaced by a callable of the same
signature (``ExperimentChain(config, reference=my_reference)``):

1. ``reference`` (:class:`RunState` -> :class:`Reference`): the measurements to compare with, made by
   the method of :data:`REFERENCE_METHODS` that the experiment asks for: read from the Lab and chart
   tables (``"measurements"``), or made by the simulator from hidden materials with camera
   perturbations (``"rgb"``, a *synthetic* reference as the demo uses; every output then says so);
   none in prediction mode;
2. ``calibrate`` (evaluators by viewpoint -> :class:`Calibration`): fit M_Y, M_G to the reference at
   the calibration lengths D (Section 4.3), per viewpoint, or jointly with
   :func:`grasspixel.calibrate.joint.calibrate_joint` and the held-out viewpoints predicted (beyond
   the paper);
3. ``sweep`` (one viewpoint -> :class:`SweepOutcome`): render and measure every length with the
   calibrated materials, corrected to the reference chart (Section 4.2); in prediction mode with the
   default materials, corrected to the datasheet chart;
4. ``compare`` (-> :class:`Comparison`): Table 3 (dE00 per length, mean and max) and the chart check
   (mean dE00 of the 24 patches, real vs CG after correction, Section 5.1.2);
5. ``map`` (-> :class:`Mapping`): the colour-scale mappings of CG and reference (Section 5.3.1) and
   their comparison (Section 5.3.2);
   ``closeups`` (optional, ``[report] closeups``): close oblique pictures of the pixel at a few lengths;
6. ``report``: figures and ``report.html`` from the results directory (:mod:`grasspixel.report`).

Per viewpoint, each viewpoint is calibrated, swept and its loaded scenes released before the next,
so memory stays bounded; a joint fit needs every viewpoint's evaluator at once. The result files
are written (atomically, through the one writer of each table in :mod:`grasspixel.tables`) after
the ``map`` step, the report last. Every render goes through the content-hash render cache, so a run
stopped at any moment (Ctrl-C, ``kill -9``) and started again redoes no finished render.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from grasspixel import __version__
from grasspixel.errors import ConfigError
from grasspixel.experiment.config import ExperimentConfig
from grasspixel.experiment.plan import make_plan, record_run
from grasspixel.experiment.store import clean_up_interrupted, new_run_id, staged_results
from grasspixel.fileio import write_json

__all__ = [
    "RunSummary",
    "run_experiment",
    "SYNTHETIC_NOTICE",
    "image_stem",
    "ExperimentChain",
    "View",
    "SimulatorSettings",
    "RunState",
    "Reference",
    "Calibration",
    "SweepOutcome",
    "Comparison",
    "Mapping",
    "REFERENCE_METHODS",
    "reference_method",
    "reference_from_measurements",
    "reference_from_twin",
    "camera_perturbation",
    "prediction_target",
    "reference_labs_at",
    "write_results",
    "manifest",
]

#: Said plainly in the manifest, the console and the report whenever the reference is simulated.
SYNTHETIC_NOTICE = "synthetic reference, not real measurements"

#: Progress units of one calibration (its verification renders, as the bar counts them).
CALIBRATION_PROGRESS_UNITS = 12
#: Patches of the chart a synthetic reference measures per viewpoint (progress units).
REFERENCE_CHART_PATCHES = 24
#: The chart check passes when the mean dE00 of the patches is below this (Section 5.1.2).
CHART_CHECK_LIMIT_DELTA_E = 3.0

Key = tuple[str, float, float]


def image_stem(environment: str, distance_m: float, angle_deg: float, length_mm: float) -> str:
    """File stem of a window image in ``images/`` (the results-directory contract).

    Examples
    --------
    >>> image_stem("iso3664", 1, 0, 7.5)
    'iso3664_d1.00_t0.00_L7.50'
    """
    return f"{environment}_d{distance_m:.2f}_t{angle_deg:.2f}_L{length_mm:.2f}"


# --------------------------------------------------------------------------------------------------
# The data the steps pass on


@dataclass(frozen=True)
class View:
    """One environment and camera position of a run.

    Examples
    --------
    >>> View("iso3664", 1.0, 0.0).key, View("iso3664", 1.0, 0.0).label
    (('iso3664', 1.0, 0.0), 'iso3664 d=1 theta=0')
    """

    environment: str
    distance_m: float
    angle_deg: float

    @property
    def key(self) -> Key:
        """``(environment, distance_m, angle_deg)``, as :attr:`grasspixel.tables.LabSeries.key`."""
        return (self.environment, self.distance_m, self.angle_deg)

    @property
    def label(self) -> str:
        """Short text for the progress bar."""
        return f"{self.environment} d={self.distance_m:g} theta={self.angle_deg:g}"


@dataclass(frozen=True)
class SimulatorSettings:
    """How every viewpoint of a run is rendered: the sampling (a
    :class:`grasspixel.measure.measurement.MeasurementSettings`: spp or quality, seed, chart), the
    scene parts and the cache, in one place for the evaluators and the synthetic reference."""

    sampling: Any
    design: Any
    materials: Any
    height_m: float
    cache: Any
    pixel_top_height_m: float = 0.30

    @classmethod
    def from_config(cls, config: ExperimentConfig, design: Any, cache: Any) -> "SimulatorSettings":
        """The settings an experiment asks for (its ``[measurement]`` and pixel height included)."""
        from grasspixel.measure.measurement import MeasurementSettings
        from grasspixel.scene import GrassMaterials

        return cls(sampling=MeasurementSettings(quality=config.quality_preset, spp=config.spp, seed=config.seed,
                                                chart=config.chart, estimator=config.estimator, crop=config.crop,
                                                crop_size=config.crop_size, engine=config.engine),
                   design=design,
                   materials=GrassMaterials(model=config.material_model,
                                            scattering_radius_mm=config.scattering_radius_mm),
                   height_m=config.camera_height_m, cache=cache, pixel_top_height_m=config.pixel_top_height_m)

    def evaluator_options(self) -> dict[str, Any]:
        """Keyword arguments of :func:`grasspixel.calibrate.make_evaluator_factory`."""
        return dict(settings=self.sampling, design=self.design, materials=self.materials, height_m=self.height_m,
                    cache=self.cache, pixel_top_height_m=self.pixel_top_height_m)

    def twin_options(self) -> dict[str, Any]:
        """Keyword arguments of :func:`grasspixel.calibrate.twin.make_twin_reference`: the sampling
        and crop (the twin's photos are measured in the same window as the renders), not its seed (the
        twin renders at its own) nor the height (it comes with the viewpoint). A photo has no
        estimator: it is one image at the sampling's spp, the mean of the ``tiff`` estimator's two
        renders, whatever the run's estimator."""
        import dataclasses

        photo = dataclasses.replace(self.sampling, estimator="tiff")
        return dict(settings=photo, design=self.design, materials=self.materials,
                    cache=self.cache, pixel_top_height_m=self.pixel_top_height_m)


@dataclass
class RunState:
    """What every step of a run sees: the experiment, the scene parts and the progress display."""

    config: ExperimentConfig
    out_dir: Path
    cache: Any
    design: Any
    environments: dict[str, Any]
    views: list[View]
    simulator: SimulatorSettings
    progress: Any
    cluster: dict[str, Any] | None = None  # manifest record of a run on a Dask cluster

    @property
    def lengths_mm(self) -> list[float]:
        """The green lengths of every series."""
        return list(self.config.lengths_mm)


@dataclass
class Reference:
    """The reference measurements by viewpoint (empty in prediction mode).

    ``settings`` is what the manifest records about a synthetic reference (None for measured data).
    """

    series: dict[Key, Any] = field(default_factory=dict)
    charts: dict[Key, Any] = field(default_factory=dict)
    settings: dict[str, Any] | None = None
    files: Path | None = None  # a folder the results directory gets as reference/ (the photographs)

    def __bool__(self) -> bool:
        return bool(self.series)

    def subset(self, keys: Sequence[Key]) -> "Reference":
        """The reference of some viewpoints only (what one viewpoint's task needs)."""
        return Reference({k: self.series[k] for k in keys if k in self.series},
                         {k: self.charts[k] for k in keys if k in self.charts}, self.settings)


@dataclass
class Calibration:
    """Fitted materials by viewpoint, and the records of ``calibration.json``."""

    results: dict[Key, Any] = field(default_factory=dict)
    records: list[dict[str, Any]] = field(default_factory=list)
    holdouts: list[dict[str, Any]] = field(default_factory=list)

    def extend(self, other: "Calibration") -> None:
        """Add another step's fits (per-viewpoint mode calibrates one viewpoint at a time)."""
        self.results.update(other.results)
        self.records.extend(other.records)
        self.holdouts.extend(other.holdouts)


@dataclass
class SweepOutcome:
    """One viewpoint measured over the lengths.

    Attributes
    ----------
    view
        The viewpoint.
    series
        :class:`grasspixel.tables.LabSeries` of the CG Lab per length.
    chart
        :class:`grasspixel.tables.ChartMeasurement`: the rendered chart's patch means before correction.
    chart_residual_delta_e
        dE00 of each chart patch after the correction to the reference chart (the chart check).
    windows
        The rendered window image of each length (linear ACEScg).
    noise_de00
        Per length, the noise the measurement measured (``grasspixel.measure.measurement``).
    """

    view: View
    series: Any
    chart: Any
    chart_residual_delta_e: np.ndarray
    windows: dict[float, np.ndarray]
    noise_de00: list[dict[str, float]] = field(default_factory=list)


@dataclass
class Comparison:
    """CG against the reference: Table 3 and the chart check, by viewpoint."""

    series: dict[Key, Any] = field(default_factory=dict)  # grasspixel.mapping.SeriesComparison
    chart_checks: list[Any] = field(default_factory=list)  # grasspixel.tables.ChartCheck

    def table3(self) -> list[dict[str, Any]]:
        """Table 3 rows: the viewpoint and :meth:`SeriesComparison.to_dict`."""
        return [{"environment": key[0], "distance_m": key[1], "angle_deg": key[2], **s.to_dict()}
                for key, s in self.series.items()]


@dataclass
class Mapping:
    """The colour-scale mappings (``mapping.csv``) and their comparison (``comparison.csv``)."""

    mappings: list[Any] = field(default_factory=list)  # grasspixel.tables.ViewpointMapping
    comparisons: list[Any] = field(default_factory=list)  # grasspixel.tables.ViewpointComparison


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
    cache_corrupt: int = 0
    reference_kind: str | None = None  # "spectral" | "rgb" for a synthetic reference


# --------------------------------------------------------------------------------------------------
# Reference methods


def camera_perturbation(spec: Any) -> Any:
    """The :class:`grasspixel.calibrate.twin.CameraPerturbation` of a synthetic reference's settings;
    the noise floor is a twentieth of the relative noise (a dark-signal level well below it)."""
    from grasspixel.calibrate.twin import CameraPerturbation

    return CameraPerturbation(exposure_gain=spec.exposure, white_balance_gains=spec.white_balance,
                              noise_relative=spec.noise, noise_floor=spec.noise / 20.0)


def reference_from_measurements(state: RunState) -> Reference:
    """The Lab and chart tables of ``[measurements]``, checked to hold every viewpoint and length."""
    from grasspixel.tables import read_chart_table, read_lab_table

    config = state.config
    series = {s.key: s for s in read_lab_table(config.measurements_lab)}
    charts = {c.key: c for c in read_chart_table(config.measurements_chart)}
    reference = Reference()
    for view in state.views:
        for name, table, path in (("Lab", series, config.measurements_lab),
                                  ("chart", charts, config.measurements_chart)):
            if view.key not in table:
                raise ConfigError(
                    f"measurements: the {name} table {str(path)!r} has no rows for environment "
                    f"{view.environment!r} at d={view.distance_m:g} m, theta={view.angle_deg:g} deg; "
                    f"it has: " + ", ".join(f"{k[0]} d={k[1]:g} theta={k[2]:g}" for k in sorted(table))
                )
        measured = series[view.key]
        missing = [v for v in config.lengths_mm if not np.any(np.isclose(measured.lengths_mm, v, atol=1e-6))]
        if missing:
            raise ConfigError(
                f"measurements.lab: {view.environment} d={view.distance_m:g} m theta={view.angle_deg:g} deg "
                f"lacks the lengths {', '.join(f'{v:g}' for v in missing)} mm of [lengths]"
            )
        reference.series[view.key] = measured
        reference.charts[view.key] = charts[view.key]
    return reference


def reference_from_twin(state: RunState) -> Reference:
    """Synthetic measurements: the simulator renders each viewpoint with the hidden materials of
    ``[synthetic_reference]`` and perturbs the images as a camera would."""
    from grasspixel.calibrate.twin import describe_perturbation, make_twin_reference
    from grasspixel.scene import Viewpoint

    spec = state.config.synthetic_reference
    perturbation = camera_perturbation(spec)
    reference = Reference(settings={
        "kind": "rgb",
        "hidden_yellow": list(spec.yellow),
        "hidden_green": list(spec.green),
        "perturbation": describe_perturbation(perturbation),
        "seed": spec.seed,
    })
    for view in state.views:
        state.progress.describe(f"reference  {view.label}")
        series, charts = make_twin_reference(
            state.environments[view.environment],
            [Viewpoint(view.distance_m, view.angle_deg, height_m=state.simulator.height_m)], spec.yellow, spec.green,
            state.lengths_mm, perturbation, seed=spec.seed, environment_name=view.environment,
            **state.simulator.twin_options())
        reference.series[view.key], reference.charts[view.key] = series[0], charts[0]
        state.progress.advance(len(state.lengths_mm) + REFERENCE_CHART_PATCHES)
    return reference


def reference_from_spectral_photographs(state: RunState) -> Reference:
    """Synthetic measurements that differ from the twin as real photographs do: spectral transport,
    LED and chart spectra, a camera's sensitivities, noise and raw development
    (:mod:`grasspixel.reference`), measured like real photos. The photographs and their session
    file go to the results directory's ``reference/``."""
    import tempfile

    from grasspixel.reference.photograph import experiment_reference

    state.progress.describe(f"reference  spectral photographs of {len(state.views)} viewpoints")
    # Written beside the run, copied into its staged results directory with the other files.
    scratch = Path(tempfile.mkdtemp(prefix="grasspixel-reference-"))
    series, charts, info = experiment_reference(state.config, state.views, state.environments, state.design,
                                                state.cache, scratch, state.progress.advance)
    return Reference({v.key: series[v.key] for v in state.views}, {v.key: charts[v.key] for v in state.views},
                     settings=info, files=scratch / "reference")


#: Reference methods a run on a cluster runs in the client, before the viewpoints' tasks: reading
#: tables costs nothing, and the spectral photographs are one cached set with one session file.
CLIENT_REFERENCE_METHODS = ("measurements", "spectral")

#: Reference methods by name (colour-science style: one function per method, one dispatcher,
#: :meth:`ExperimentChain.reference`).
REFERENCE_METHODS: dict[str, Callable[[RunState], Reference]] = {
    "measurements": reference_from_measurements,
    "rgb": reference_from_twin,
    "spectral": reference_from_spectral_photographs,
}


def reference_method(config: ExperimentConfig) -> str | None:
    """The name in :data:`REFERENCE_METHODS` an experiment asks for; None in prediction mode."""
    if config.measurements_lab is not None:
        return "measurements"
    if config.synthetic_reference is not None:
        return getattr(config.synthetic_reference, "kind", "rgb")
    return None


# --------------------------------------------------------------------------------------------------
# The chain


Step = Callable[..., Any]


class ExperimentChain:
    """The paper's Section 5 as a chain of named, swappable steps (pvlib's ``ModelChain`` style).

    Parameters
    ----------
    config
        A validated experiment (:func:`grasspixel.experiment.load_experiment`).
    reference, calibrate, sweep, compare, map, closeups, report
        Replacements of the steps of the same name: callables with the signature of the method
        (without ``self``). None keeps the method.

    Examples
    --------
    A reference of one's own instead of the experiment's (here: the measured tables read some other
    way) is one argument::

        chain = ExperimentChain(config, reference=lambda state: my_reference(state))
        summary = chain.run(out_dir="results/mine")
    """

    STEPS = ("reference", "calibrate", "sweep", "compare", "map", "closeups", "report")

    def __init__(self, config: ExperimentConfig, *, reference: Step | None = None, calibrate: Step | None = None,
                 sweep: Step | None = None, compare: Step | None = None, map: Step | None = None,
                 closeups: Step | None = None, report: Step | None = None) -> None:
        self.config = config
        replacements = dict(reference=reference, calibrate=calibrate, sweep=sweep, compare=compare, map=map,
                            closeups=closeups, report=report)
        for name, step in replacements.items():
            if step is not None:
                if not callable(step):
                    raise ConfigError(f"{name}: a step must be callable, got {type(step).__name__}")
                setattr(self, name, step)

    # ---------------------------------------------------------------------------------------- steps

    def reference(self, state: RunState) -> Reference:
        """Step 1: the reference measurements, by the method of :data:`REFERENCE_METHODS` the
        experiment asks for (an empty :class:`Reference` in prediction mode)."""
        name = reference_method(state.config)
        if name is None:
            return Reference()
        if name not in REFERENCE_METHODS:
            raise ConfigError(f"synthetic_reference.kind: {name!r} is not available; allowed: "
                              f"{', '.join(k for k in REFERENCE_METHODS if k != 'measurements')}")
        return REFERENCE_METHODS[name](state)

    def calibrate(self, state: RunState, evaluators: dict[Key, Any]) -> Calibration:
        """Step 2: fit M_Y, M_G (Section 4.3) with the experiment's method.

        Per viewpoint, ``evaluators`` holds one viewpoint; jointly, all of them: one pair is fitted
        by :func:`~grasspixel.calibrate.joint.calibrate_joint` on the viewpoints not held out, and
        each held-out viewpoint is predicted (:func:`~grasspixel.calibrate.joint.holdout_prediction`).
        """
        from grasspixel.calibrate import calibrate
        from grasspixel.calibrate.joint import calibrate_joint, holdout_prediction

        config = state.config
        outcome = Calibration()
        if config.calibration_mode == "per-viewpoint":
            for key, evaluator in evaluators.items():
                state.progress.describe(f"calibrate  {View(*key).label}")
                result = calibrate(evaluator, method=config.calibration_method)
                outcome.results[key] = result
                outcome.records.append(result.to_dict())
                state.progress.advance(CALIBRATION_PROGRESS_UNITS)
            return outcome
        fitted = [e for (_, d, a), e in evaluators.items() if (d, a) not in config.holdout]
        state.progress.describe(f"calibrate  joint over {len(fitted)} viewpoints")
        result = calibrate_joint(fitted, method=config.calibration_method)
        outcome.records.append(result.to_dict())
        for (environment, d, a), evaluator in evaluators.items():
            outcome.results[(environment, d, a)] = result
            if (d, a) in config.holdout:
                prediction = holdout_prediction(fitted + [evaluator], evaluator, method=config.calibration_method,
                                                levels=config.levels, tolerance=config.tolerance)
                outcome.holdouts.append(prediction.to_dict())
        state.progress.advance(CALIBRATION_PROGRESS_UNITS * len(evaluators))
        return outcome

    def sweep(self, state: RunState, view: View, evaluator: Any, calibration: Any | None) -> SweepOutcome:
        """Step 3: render and measure every length of one viewpoint with the calibrated materials
        (the default materials without a calibration), corrected to the reference chart, through the
        one measurement (:class:`grasspixel.measure.measurement.ViewpointMeasurement`, as
        ``grasspixel sweep`` runs it at these settings); then release its loaded scenes."""
        from grasspixel.scene import GrassMaterials
        from grasspixel.tables import ChartMeasurement, LabSeries

        state.progress.describe(f"sweep      {view.label}")
        simulator = evaluator.simulator
        default = GrassMaterials()
        yellow = calibration.yellow if calibration is not None else default.yellow_scattering_color
        green = calibration.green if calibration is not None else default.green_scattering_color
        result = simulator.measurement.sweep(state.lengths_mm, materials=simulator.materials_with(yellow, green),
                                             target_chart_rgb=evaluator.reference_chart_rgb, chart_image_spp=0,
                                             on_length=lambda length, image: state.progress.advance(1))
        series = LabSeries(view.environment, view.distance_m, view.angle_deg, np.asarray(state.lengths_mm, float),
                           result.series.labs)
        chart = ChartMeasurement(view.environment, view.distance_m, view.angle_deg,
                                 tuple(evaluator.target.chart.patch_ids), result.chart.rgb)
        residual = np.asarray(evaluator.correction.residual_delta_e, float)  # fitted before the scenes go
        simulator.release()
        return SweepOutcome(view, series, chart, residual, dict(zip(state.lengths_mm, result.windows)),
                            list(result.noise_de00))

    def compare(self, state: RunState, reference: Reference, sweeps: Sequence[SweepOutcome]) -> Comparison:
        """Step 4: Table 3 (dE00 of CG against the reference per length, Section 5.2) and the chart
        check (Section 5.1.2) of every viewpoint with a reference."""
        from grasspixel.mapping import compare_series
        from grasspixel.tables import ChartCheck

        outcome = Comparison()
        for sweep in sweeps:
            key = sweep.view.key
            if key not in reference.series:
                continue
            cg = sweep.series
            outcome.series[key] = compare_series(cg.labs, reference_labs_at(reference.series[key], cg.lengths_mm),
                                                 cg.lengths_mm)
            residual = sweep.chart_residual_delta_e
            outcome.chart_checks.append(ChartCheck(*key, float(residual.mean()), float(residual.max()),
                                                   CHART_CHECK_LIMIT_DELTA_E))
        return outcome

    def map(self, state: RunState, reference: Reference, sweeps: Sequence[SweepOutcome],
            comparison: Comparison) -> Mapping:
        """Step 5: the colour-scale mapping of the CG and reference series (Section 5.3.1, Eq. 4) and,
        per viewpoint with a reference, whether the CG choices fall in the real lists (5.3.2)."""
        from grasspixel.mapping import color_scale_mapping, compare_mappings
        from grasspixel.tables import ViewpointComparison, ViewpointMapping

        config = state.config
        outcome = Mapping()
        for sweep in sweeps:
            key, lengths = sweep.view.key, sweep.series.lengths_mm
            cg = color_scale_mapping(lengths, sweep.series.labs, config.levels, config.tolerance)
            outcome.mappings.append(ViewpointMapping("cg", *key, cg))
            if key not in reference.series:
                continue
            real_labs = reference_labs_at(reference.series[key], lengths)
            real = color_scale_mapping(lengths, real_labs, config.levels, config.tolerance)
            outcome.mappings.append(ViewpointMapping("real", *key, real))
            outcome.comparisons.append(ViewpointComparison(*key, comparison.series[key], cg, real,
                                                           compare_mappings(cg, real)))
        return outcome

    def closeups(self, state: RunState, calibration: Calibration) -> dict[float, np.ndarray]:
        """Optional step (``[report] closeups``, ``run --closeups``): close oblique pictures of the
        pixel (:func:`grasspixel.scene.camera.closeup_view`, as ``grasspixel render --closeup``) at
        ``closeup_lengths_mm``, ``closeup_width_px`` wide at ``closeup_spp``, in the run's first
        environment, across the slits (theta 0) from :data:`~grasspixel.scene.camera.CLOSEUP_ELEVATION_DEG`
        above the pixel's horizon, with the first viewpoint's calibrated materials (the default
        ones in prediction mode). Rendered through the render cache and the one engine; returns the
        linear ACEScg image of each length."""
        import dataclasses

        from grasspixel.render.service import RenderService
        from grasspixel.scene import build_scene
        from grasspixel.scene.camera import CLOSEUP_ELEVATION_DEG, closeup_view

        config, first = state.config, state.views[0]
        viewpoint, camera = closeup_view(0.0, CLOSEUP_ELEVATION_DEG, config.pixel_top_height_m,
                                         config.closeup_width_px)
        materials = state.simulator.materials
        fitted = calibration.results.get(first.key)
        if fitted is not None:
            materials = dataclasses.replace(materials, yellow_scattering_color=tuple(fitted.yellow),
                                            green_scattering_color=tuple(fitted.green))
        sampling = state.simulator.sampling
        service = RenderService(sampling.engine, state.cache, max_scenes=1)  # one close-up scene loaded at a time
        images: dict[float, np.ndarray] = {}
        for length in config.closeup_lengths_mm:
            state.progress.describe(f"close-up   {length:g} mm")
            scene = build_scene(state.design, float(length), viewpoint, state.environments[first.environment],
                                materials, chart=None, camera=camera, pixel_top_height_m=config.pixel_top_height_m)
            images[float(length)] = service.render_window(scene, None, config.closeup_spp, config.seed,
                                                          sampling.depth_for(scene))
            state.progress.advance(1)
        service.clear()
        return images

    def report(self, state: RunState) -> Path | None:
        """Step 6: figures and ``report.html`` from the results directory."""
        from grasspixel.report import build_report

        return build_report(state.out_dir)

    # ------------------------------------------------------------------------------------ the chain

    def evaluator(self, state: RunState, view: View, reference: Reference) -> Any:
        """The evaluator of one viewpoint: its simulator measured against its reference, or, in
        prediction mode, against the datasheet chart (:func:`prediction_target`)."""
        from grasspixel.calibrate import make_evaluator_factory
        from grasspixel.calibrate.objective import CalibrationTarget

        factory = make_evaluator_factory(environment=state.environments[view.environment],
                                         **state.simulator.evaluator_options())
        if view.key in reference.series:
            target = CalibrationTarget(reference.series[view.key], reference.charts[view.key],
                                       state.config.calibration_lengths_mm)
        else:
            target = prediction_target(view, state.lengths_mm, state.config.chart)
        return factory(target)

    def calibrate_and_sweep(self, state: RunState, reference: Reference) -> tuple[Calibration, list[SweepOutcome]]:
        """Steps 2 and 3 in the order that keeps memory bounded: per viewpoint, one viewpoint after
        the other; jointly, every evaluator first, one fit, then the sweeps."""
        calibration, sweeps = Calibration(), []
        if not reference or state.config.calibration_mode == "per-viewpoint":
            for view in state.views:
                evaluator = self.evaluator(state, view, reference)
                if reference:
                    calibration.extend(self.calibrate(state, {view.key: evaluator}))
                sweeps.append(self.sweep(state, view, evaluator, calibration.results.get(view.key)))
            return calibration, sweeps
        evaluators = {view.key: self.evaluator(state, view, reference) for view in state.views}
        calibration.extend(self.calibrate(state, evaluators))
        for view in state.views:
            sweeps.append(self.sweep(state, view, evaluators[view.key], calibration.results.get(view.key)))
        return calibration, sweeps

    def prepare(self, out_dir: str | Path | None, cache_dir: str | Path | None, progress: Any) -> RunState:
        """The run's state: results directory, render cache, design, environments and viewpoints."""
        from grasspixel.render.cache import RenderCache

        config = self.config
        out = Path(out_dir) if out_dir is not None else config.output
        if out.exists() and not out.is_dir():
            raise ConfigError(f"output: {str(out)!r} exists and is not a directory")
        cache = RenderCache(cache_dir)
        design = _design(config)
        environments = {spec.name: _environment(spec, config.pixel_top_height_m) for spec in config.environments}
        views = [View(name, d, a) for name in environments for d, a in config.viewpoints]
        return RunState(config=config, out_dir=out, cache=cache, design=design, environments=environments,
                        views=views, simulator=SimulatorSettings.from_config(config, design, cache),
                        progress=progress)

    def run_on_cluster(self, state: RunState, cluster: Any, console: Any) -> tuple[Reference, Calibration,
                                                                                   list[SweepOutcome]]:
        """Steps 1-3 on a Dask cluster (:mod:`grasspixel.experiment.distributed`, ``docs/cluster.md``).

        One task per viewpoint: its reference, calibration and sweep on one worker
        (:func:`run_view_task`), its scenes loaded there once and released at the end. A joint
        calibration needs every viewpoint's evaluator at once, so in ``joint`` mode the tasks make
        the references and the client calibrates and sweeps. Results are merged in viewpoint
        order, so the tables are those of a serial run.
        """
        from grasspixel.experiment.distributed import map_tasks

        joint = bool(self.config.has_reference and self.config.calibration_mode == "joint")
        given = None
        if reference_method(self.config) in CLIENT_REFERENCE_METHODS:
            given = self.reference(state)  # read here (tables) or made here once for all viewpoints
        tasks = [ViewTask(self, view, str(state.out_dir), str(state.cache.directory), reference_only=joint,
                          reference=None if given is None else given.subset([view.key]))
                 for view in state.views]
        state.progress.describe(f"cluster    0 of {len(tasks)} viewpoints")
        done = [0]

        def on_done(index: int, result: "ViewResult", cost: Any) -> None:
            done[0] += 1
            state.progress.describe(f"cluster    {done[0]} of {len(tasks)} viewpoints")
            state.progress.advance(1)

        outcomes = map_tasks(run_view_task, tasks, cluster, names=[v.label for v in state.views], console=console,
                             on_done=on_done)
        reference, calibration, sweeps = given or Reference(), Calibration(), []
        for task, (result, cost) in zip(tasks, outcomes):
            reference.series.update(result.reference.series)
            reference.charts.update(result.reference.charts)
            reference.settings = reference.settings or result.reference.settings
            calibration.extend(result.calibration)
            sweeps.extend(result.sweeps)
            for name, value in result.cache_stats.items():
                setattr(state.cache.stats, name, getattr(state.cache.stats, name) + value)
        state.cluster = {
            "scheduler": cluster.scheduler,
            "workers": cluster.workers,
            "tasks": [dict(view=task.view.label, **cost.to_dict()) for task, (_, cost) in zip(tasks, outcomes)],
        }
        if joint:
            calibration, sweeps = self.calibrate_and_sweep(state, reference)
        return reference, calibration, sweeps

    def run(self, out_dir: str | Path | None = None, cache_dir: str | Path | None = None, console: Any = None,
            progress: bool = True, report: bool = True, command_hint: str = "grasspixel run",
            cluster: Any = None) -> RunSummary:
        """Run every step and write the results directory (see ``docs/experiment.md``); with a
        ``cluster`` (:class:`grasspixel.experiment.distributed.ClusterSettings`) steps 1-3 run on
        Dask workers (:meth:`run_on_cluster`)."""
        from rich.console import Console

        from grasspixel.experiment.distributed import apply_drjit_threads

        config = self.config
        console = console or Console(stderr=True)
        apply_drjit_threads()  # GRASSPIXEL_DRJIT_THREADS, when the user set it (workers get it from a plugin)
        started_wall = time.perf_counter()
        started = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
        display = _Progress(0, console, progress)
        state = self.prepare(out_dir, cache_dir, display)
        for line in clean_up_interrupted(state.out_dir):  # a killed run's staging folders
            console.print(f"[yellow]{line}[/]")
        plan = make_plan(config, state.cache)
        console.print(plan.describe(), soft_wrap=True)
        lengths = len(state.lengths_mm)
        per_view = (lengths + (lengths + REFERENCE_CHART_PATCHES if config.synthetic_reference is not None else 0)
                    + (CALIBRATION_PROGRESS_UNITS if config.has_reference else 0))
        display.total = len(state.views) * per_view + (len(config.closeup_lengths_mm) if config.closeups else 0)
        if cluster is not None and cluster.distributed:  # one unit per viewpoint task (and a joint fit here)
            joint = config.has_reference and config.calibration_mode == "joint"
            display.total = len(state.views) * (1 + (lengths + CALIBRATION_PROGRESS_UNITS if joint else 0))
            if reference_method(config) == "spectral":  # photographed in the client
                display.total += len(state.views) * (lengths + REFERENCE_CHART_PATCHES)
            display.total += len(config.closeup_lengths_mm) if config.closeups else 0
        with _interrupt_message(console, command_hint), display:
            if cluster is not None and cluster.distributed:
                reference, calibration, sweeps = self.run_on_cluster(state, cluster, console)
            else:
                reference = self.reference(state)
                calibration, sweeps = self.calibrate_and_sweep(state, reference)
            closeups = self.closeups(state, calibration) if config.closeups else {}
        comparison = self.compare(state, reference, sweeps)
        mapping = self.map(state, reference, sweeps, comparison)
        corrupt = state.cache.stats.corrupt
        if corrupt:
            console.print(f"[yellow]{corrupt} corrupt render cache entr{'y was' if corrupt == 1 else 'ies were'} "
                          "found and rendered again.[/]")
        run_id = new_run_id()
        finished = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
        record = manifest(state, reference, started, finished, time.perf_counter() - started_wall)
        record.update(run_id=run_id, cache_corrupt=corrupt, plan=plan.as_dict())
        # every file of the run is written into a staging folder swapped in whole (store.py), so a
        # results directory always holds exactly one run
        with staged_results(state.out_dir, run_id) as stage:
            write_results(state, reference, calibration, sweeps, comparison, mapping, directory=stage,
                          closeups=closeups)
            write_json(stage / "manifest.json", record)
        if reference.files is not None and Path(reference.files).parent.name.startswith("grasspixel-reference-"):
            import shutil

            shutil.rmtree(Path(reference.files).parent, ignore_errors=True)  # copied into the results
        record_run(config, state.cache, time.perf_counter() - started_wall)
        report_path = self.report(state) if report else None
        return RunSummary(out_dir=state.out_dir, report=report_path, renders=state.cache.stats.misses,
                          cache_hits=state.cache.stats.hits, wall_s=time.perf_counter() - started_wall,
                          synthetic_reference=config.synthetic_reference is not None,
                          table3=comparison.table3(), cache_corrupt=corrupt,
                          reference_kind=getattr(config.synthetic_reference, "kind", None))


def run_experiment(
    config: ExperimentConfig,
    out_dir: str | Path | None = None,
    cache_dir: str | Path | None = None,
    console: Any = None,
    progress: bool = True,
    report: bool = True,
    command_hint: str = "grasspixel run",
    cluster: Any = None,
) -> RunSummary:
    """Run an experiment and write its results directory (see ``docs/experiment.md``).

    ``ExperimentChain(config).run(...)``: the default steps; build an :class:`ExperimentChain` to
    replace one.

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
    command_hint
        The command that resumes the run, for the message after Ctrl-C.
    cluster
        :class:`grasspixel.experiment.distributed.ClusterSettings`: run the viewpoints on a Dask
        cluster (``docs/cluster.md``); None runs them here.

    Returns
    -------
    RunSummary
    """
    return ExperimentChain(config).run(out_dir=out_dir, cache_dir=cache_dir, console=console, progress=progress,
                                       report=report, command_hint=command_hint, cluster=cluster)


# --------------------------------------------------------------------------------------------------
# One viewpoint as a task of its own (a Dask worker runs it: grasspixel.experiment.distributed)


@dataclass(frozen=True)
class ViewTask:
    """One viewpoint's steps 1-3 (or step 1 only), as a worker runs them.

    ``chain`` is the experiment's chain (its replaced steps travel with it: Dask pickles them);
    ``cache_dir`` the render cache, which the worker writes as each render finishes.
    """

    chain: "ExperimentChain"
    view: View
    out_dir: str
    cache_dir: str
    reference_only: bool = False
    reference: "Reference | None" = None  # made by the client (CLIENT_REFERENCE_METHODS)


@dataclass
class ViewResult:
    """What a :class:`ViewTask` returns to the client."""

    reference: Reference
    calibration: Calibration
    sweeps: list[SweepOutcome]
    cache_stats: dict[str, int]


class _Silent:
    """The progress display of a worker: it has no console; the client shows one bar of tasks."""

    total = 0

    def describe(self, text: str) -> None:
        pass

    def advance(self, steps: float = 1.0) -> None:
        pass


def run_view_task(task: ViewTask) -> ViewResult:
    """Run one viewpoint's reference, calibration and sweep (or only its reference) in this
    process, with the same steps and seeds as a serial run, so its results are the same."""
    chain = task.chain
    state = chain.prepare(task.out_dir, task.cache_dir, _Silent())
    state.views = [task.view]
    reference = task.reference if task.reference is not None else chain.reference(state)
    calibration, sweeps = Calibration(), []
    if not task.reference_only:
        calibration, sweeps = chain.calibrate_and_sweep(state, reference)
    stats = state.cache.stats
    return ViewResult(reference, calibration, sweeps, {"hits": stats.hits, "misses": stats.misses,
                                                       "corrupt": stats.corrupt, "writes": stats.writes})


# --------------------------------------------------------------------------------------------------
# Helpers of the steps


def prediction_target(view: View, lengths: Sequence[float], chart_name: str) -> Any:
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


def reference_labs_at(series: Any, lengths: Sequence[float]) -> np.ndarray:
    """The reference Lab at each of ``lengths`` (the nearest measured length; the reference step has
    checked that every length of the run is measured).

    Examples
    --------
    >>> from grasspixel.tables import LabSeries
    >>> s = LabSeries("room", 3.0, 0.0, [0.0, 7.5, 15.0], [[60, 0, 45], [52, -8, 40], [40, -20, 30]])
    >>> reference_labs_at(s, [15.0, 0.0])[:, 0].tolist()
    [40.0, 60.0]
    """
    return np.array([series.labs[int(np.argmin(np.abs(series.lengths_mm - length)))] for length in lengths])


def _environment(spec: Any, pixel_top_height_m: float) -> Any:
    from grasspixel.scene import environment_from_name, hdri

    if spec.preset is not None:  # the booth's lamps hang above the pixel top, wherever it stands
        return environment_from_name(spec.preset, pixel_top_height_m)
    return hdri(spec.hdri, rotation_deg=spec.rotation_deg, scale=spec.scale)


def _design(config: ExperimentConfig) -> Any:
    from grasspixel.pixel import GrassPixelDesign

    try:
        return GrassPixelDesign(**config.design_overrides)
    except TypeError as error:
        raise ConfigError(f"design: {error}") from None


def write_results(state: RunState, reference: Reference, calibration: Calibration, sweeps: Sequence[SweepOutcome],
                  comparison: Comparison, mapping: Mapping, directory: Path | None = None,
                  closeups: dict[float, np.ndarray] | None = None) -> None:
    """The results directory's tables and images (``docs/experiment.md``), each through its one
    writer in :mod:`grasspixel.tables` or :mod:`grasspixel.render.output`, atomically, into
    ``directory`` (default the run's results directory); ``closeups`` (length -> image) go to
    ``closeups/closeup_<L>mm.exr`` and ``.png``, which the report shows."""
    from grasspixel.render.output import write_exr, write_png_preview
    from grasspixel.tables import (
        LengthNoise,
        chart_check_document,
        comparison_document,
        mapping_document,
        write_chart_check_table,
        write_chart_table,
        write_comparison_table,
        write_lab_table,
        write_mapping_table,
        write_noise_table,
    )

    config = state.config
    out = state.out_dir if directory is None else Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    write_lab_table(out / "lab.csv", [s.series for s in sweeps])
    write_chart_table(out / "chart.csv", [s.chart for s in sweeps])
    estimator = state.simulator.sampling.estimator
    noise = [LengthNoise.from_measurement(s.view.key, estimator, n) for s in sweeps for n in s.noise_de00]
    if noise:  # a replaced sweep step may measure no noise
        write_noise_table(out / "noise.csv", noise)
    lab_tables = {"cg": "lab.csv"}
    if reference:
        keys = [s.view.key for s in sweeps if s.view.key in reference.series]
        write_lab_table(out / "lab_real.csv", [reference.series[k] for k in keys])
        write_chart_table(out / "chart_real.csv", [reference.charts[k] for k in keys])
        lab_tables["real"] = "lab_real.csv"
        write_json(out / "comparison.json", _jsonable(comparison_document(
            mapping.comparisons, config.levels, config.tolerance, "lab.csv", "lab_real.csv", __version__)))
        write_comparison_table(out / "comparison.csv", mapping.comparisons)
        write_json(out / "chart_check.json", _jsonable(chart_check_document(comparison.chart_checks)))
        write_chart_check_table(out / "chart_check.csv", comparison.chart_checks)
        write_json(out / "calibration.json", _jsonable({"calibrations": calibration.records,
                                                         "holdouts": calibration.holdouts}))
    write_json(out / "mapping.json", _jsonable(mapping_document(mapping.mappings, config.levels, config.tolerance,
                                                                lab_tables, __version__)))
    write_mapping_table(out / "mapping.csv", mapping.mappings)
    if reference.files is not None and Path(reference.files).is_dir():  # the reference's photographs
        import shutil

        shutil.copytree(reference.files, out / "reference", dirs_exist_ok=True)
    images = out / "images"
    for sweep in sweeps:
        for length, image in sweep.windows.items():
            stem = image_stem(*sweep.view.key, length)
            write_exr(images / f"{stem}.exr", image)
            write_png_preview(images / f"{stem}.png", np.clip(image, 0.0, None))
    for length, image in (closeups or {}).items():
        # the windows' exposure (the scene's: a white diffuser on the pixel top = 1), the same for
        # every length, so the pictures compare as the window images do
        write_exr(out / "closeups" / f"closeup_{length:g}mm.exr", image)
        write_png_preview(out / "closeups" / f"closeup_{length:g}mm.png", np.clip(image, 0.0, None))


def manifest(state: RunState, reference: Reference, started: str, finished: str, wall_s: float) -> dict[str, Any]:
    """``manifest.json``: the experiment as read, versions, seeds, times and render counts."""
    config = state.config
    synthetic = config.synthetic_reference is not None
    return {
        "experiment": _jsonable(config.source),
        "name": config.name,
        "mode": config.mode,
        "synthetic_reference": synthetic,
        "notice": f"{SYNTHETIC_NOTICE} ({config.synthetic_reference.kind})" if synthetic else None,
        "synthetic_reference_settings": reference.settings if synthetic else None,
        "versions": _versions(state.cluster),
        "seeds": {"render": config.seed, "reference": config.synthetic_reference.seed if synthetic else None},
        "quality": {"preset": config.quality_preset, "spp": config.spp, "material_model": config.material_model},
        "measurement": _jsonable(state.simulator.sampling.as_dict()),
        "geometry": {"camera_height_m": config.camera_height_m, "pixel_top_height_m": config.pixel_top_height_m},
        "started": started,
        "finished": finished,
        "wall_s": round(wall_s, 3),
        "renders": state.cache.stats.misses,
        "cache_hits": state.cache.stats.hits,
        "cache_dir": str(state.cache.directory),
        "viewpoints": [{"environment": v.environment, "distance_m": v.distance_m, "angle_deg": v.angle_deg}
                       for v in state.views],
        "lengths_mm": state.lengths_mm,
        "levels": config.levels,
        "tolerance": config.tolerance,
        "cluster": state.cluster,
    }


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


def _versions(cluster: dict[str, Any] | None = None) -> dict[str, str]:
    versions = {"grasspixel": __version__, "python": platform.python_version()}
    for name in ("mitsuba", "drjit", "numpy", "colour"):
        with contextlib.suppress(Exception):
            versions[name] = __import__(name).__version__
    with contextlib.suppress(Exception):
        from grasspixel.render import active_variant

        versions["variant"] = active_variant() or ""
    if cluster is not None:  # the client renders nothing: the workers' variants
        versions["variant"] = ",".join(sorted({str(t.get("variant")) for t in cluster["tasks"]}))
    return versions


class _Progress:
    """A rich progress display over the named steps (a no-op when disabled)."""

    def __init__(self, total: int, console: Any, enabled: bool) -> None:
        self.total = total
        self.console = console
        self.enabled = enabled
        self._progress = None
        self._task = None

    def __enter__(self) -> "_Progress":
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
        """Show what the run is doing now."""
        if self._progress is not None:
            self._progress.update(self._task, description=text)

    def advance(self, steps: float = 1.0) -> None:
        """Count finished work."""
        if self._progress is not None:
            self._progress.advance(self._task, steps)


@contextlib.contextmanager
def _interrupt_message(console: Any, command_hint: str) -> Iterator[None]:
    try:
        yield
    except KeyboardInterrupt:
        console.print(f"[yellow]interrupted.[/] Finished renders are cached; run `{command_hint}` again to "
                      "resume where it stopped.")
        raise
