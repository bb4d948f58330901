"""The data an experiment's steps pass on: the viewpoints, the run's state, and each step's result.

Every step of :class:`grasspixel.experiment.runner.ExperimentChain` takes and returns these typed
records (as pvlib's ``ModelChain`` keeps its results on documented objects): the viewpoints
(:class:`grasspixel.scene.camera.Viewpoint`, with their room, keyed by
:attr:`~grasspixel.scene.camera.Viewpoint.key`), the :class:`RunState` of a run, the
:class:`Reference` it compares with, the :class:`Calibration`, one :class:`SweepOutcome` per
viewpoint, the :class:`Comparison` (Table 3, the chart check), the :class:`Mapping` (Section 5.3)
and the :class:`RunSummary` a run ends with.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from grasspixel.experiment.config import ExperimentConfig
from grasspixel.scene.camera import Viewpoint
from grasspixel.tables import CHART_CHECK_LIMIT_DELTA_E as _CHART_CHECK_LIMIT_DELTA_E
from grasspixel.tables import image_stem  # the results directory's image names (re-exported)

__all__ = [
    "SYNTHETIC_NOTICE",
    "CALIBRATION_PROGRESS_UNITS",
    "REFERENCE_CHART_PATCHES",
    "CHART_CHECK_LIMIT_DELTA_E",
    "Key",
    "image_stem",
    "SimulatorSettings",
    "RunState",
    "Reference",
    "Calibration",
    "SweepOutcome",
    "Comparison",
    "Mapping",
    "RunSummary",
]

#: Said plainly in the manifest, the console and the report whenever the reference is simulated.
SYNTHETIC_NOTICE = "synthetic reference, not real measurements"

#: Progress units of one calibration (its verification renders, as the bar counts them).
CALIBRATION_PROGRESS_UNITS = 12
#: Patches of the chart a synthetic reference measures per viewpoint (progress units).
REFERENCE_CHART_PATCHES = 24
#: The chart check passes when the mean dE00 of the patches is below this (Section 5.1.2); defined
#: once, in :mod:`grasspixel.tables`, beside the record that applies it.
CHART_CHECK_LIMIT_DELTA_E = _CHART_CHECK_LIMIT_DELTA_E

#: A viewpoint in the results: ``(room, distance_m, angle_deg)``, :attr:`Viewpoint.key`.
Key = tuple[str, float, float]


# --------------------------------------------------------------------------------------------------
# The data the steps pass on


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
                                                crop_size=config.crop_size, engine=config.engine,
                                                subsurface_reading=config.subsurface_reading),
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
    views: list[Viewpoint]  # every viewpoint of the run, with its room, at the run's camera height
    simulator: SimulatorSettings
    progress: Any
    cluster: dict[str, Any] | None = None  # manifest record of a run on a Dask cluster
    plan: Any = None  # the plan printed before the run (grasspixel.experiment.plan.make_plan)
    started: str = ""  # UTC start time, ISO 8601
    started_wall_s: float = 0.0  # time.perf_counter() at the start
    reference_record: dict[str, Any] | None = None  # the plan journal's spectral reference (plan.reference_record)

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

    view: Viewpoint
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
    bands: list[Any] = field(default_factory=list)  # grasspixel.tables.BandRow: a study's, for mapping.csv
    next_measurements: list[Any] | None = None  # grasspixel.tables.NextMeasurement; None: no study's

    def viewpoint_summaries(self, comparison: Comparison) -> list[dict[str, Any]]:
        """Per viewpoint, in the run's order, what the run ends by saying about it: the CG series'
        end lengths and dE00 between them, whether its mapping is feasible and the length chosen
        for each level (None: an empty level); with a reference, whether the reference's mapping
        is feasible, Table 3's mean and max dE00 and the chart check's verdict."""
        real = {(m.environment, m.distance_m, m.angle_deg): m.mapping for m in self.mappings if m.source == "real"}
        checks = {c.key: c for c in comparison.chart_checks}
        rows = []
        for entry in (m for m in self.mappings if m.source == "cg"):
            key, m = (entry.environment, entry.distance_m, entry.angle_deg), entry.mapping
            row: dict[str, Any] = {
                "environment": key[0], "distance_m": float(key[1]), "angle_deg": float(key[2]),
                "shortest_mm": float(m.lengths_mm[0]), "longest_mm": float(m.lengths_mm[-1]),
                "delta_e_ends": float(m.delta_e_ends), "levels": int(m.levels), "tolerance": float(m.tolerance),
                "feasible": bool(m.feasible),
                "chosen_lengths_mm": [None if v is None else float(v) for v in m.best_lengths],
            }
            if key in real:
                row["reference_feasible"] = bool(real[key].feasible)
            if key in comparison.series:
                row["mean_delta_e"] = float(comparison.series[key].mean_delta_e)
                row["max_delta_e"] = float(comparison.series[key].max_delta_e)
            if key in checks:
                row["chart_check_passed"] = bool(checks[key].passed)
            rows.append(row)
        return rows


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
    viewpoints: list[dict[str, Any]] = field(default_factory=list)  # Mapping.viewpoint_summaries
