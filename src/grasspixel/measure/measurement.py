"""One measurement of a rendered viewpoint: its chart, its correction and the Lab of its window.

Every command that turns renders into Lab goes through :class:`ViewpointMeasurement`:
``grasspixel sweep`` and the sweep step of ``grasspixel run`` (:meth:`ViewpointMeasurement.sweep`),
the calibrator's evaluator (:class:`grasspixel.calibrate.objective.MitsubaSimulator`, which
measures candidate materials with :meth:`ViewpointMeasurement.measure_length`) and the synthetic
reference (:mod:`grasspixel.calibrate.twin`, which renders through :meth:`ViewpointMeasurement.render`).
So the same settings give the same Lab to the last digit whichever command asks.

What is fixed here, once:

- the settings (:class:`MeasurementSettings`): quality or spp, seed, path depth, estimator, clip
  level, correction method;
- the path-depth rule (:meth:`MeasurementSettings.depth_for`): an explicit depth, else the quality's,
  else the scene's own (``default_max_depth``: deep for the sub-surface model);
- the clip level (:data:`TIFF_CLIP`, the 16-bit TIFF range of the paper's renders and photos);
- the default lengths (:data:`DEFAULT_LENGTHS_MM`, the paper's 21);
- the spp rule: an explicit spp, else pilot renders at the design's shortest and longest length
  with the model's reference colours (:data:`PILOT_YELLOW`, :data:`PILOT_GREEN`), so every
  candidate of a calibration and the sweep of its result share one spp per viewpoint and model
  (common random numbers), whatever lengths or colours are measured;
- every render goes through the content-hash render cache (:class:`grasspixel.render.cache.RenderCache`)
  and one :class:`grasspixel.render.service.RenderService`, so a command killed at any moment and started again
  redoes no finished render.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError
from grasspixel.measure.crop import DEFAULT_CROP
from grasspixel.measure.estimators import CLIPPED, ESTIMATORS, TIFF_CLIP, validate_estimator
from grasspixel.measure.parts import (CHART_NOISE_FACTOR, CHART_PARTS, CHART_SHARE, bias_top_up_seeds,
                                      chart_patch_crops, extra_spp, pooled_parts, render_chart_patch_image,
                                      split_seeds, top_up_seeds)
from grasspixel.render.quality import Quality, get_quality
from grasspixel.render.service import DEFAULT_ENGINE, RenderService, path_depth, validate_engine

__all__ = [
    "DEFAULT_LENGTHS_MM",
    "TIFF_CLIP",
    "ESTIMATORS",
    "PILOT_YELLOW",
    "PILOT_GREEN",
    "MeasurementSettings",
    "SweepResult",
    "sweep_progress",
    "setting_default",
    "LengthMeasurement",
    "ChartState",
    "ViewpointMeasurement",
    "split_settings",
]

#: The paper's lengths: 0 to 15 mm every 0.75 mm (Section 5.1.1), 21 values.
DEFAULT_LENGTHS_MM: tuple[float, ...] = tuple(round(0.75 * i, 10) for i in range(21))
#: Colours of the pilot renders that choose spp: the centres of the paper's GA ranges (Section
#: 5.1.2), so spp depends on the viewpoint and the model, never on the colours being measured.
PILOT_YELLOW = (1.0, 1.0, 0.0)
PILOT_GREEN = (0.5, 1.0, 0.5)
#: Seeds of the pilot renders, kept apart from the seeds of real renders.
PILOT_SEEDS = (1_000_001, 1_000_002)
PILOT_CHART_SEED = 1_000_003
#: Fewest chart samples (all parts together). The correction is a least-squares fit *from* the
#: rendered patch means, so their noise biases it (errors in the regressors attenuate the fit), and a
#: low-spp window (the draft preset, a small crop at 3 m) would give the patches a few samples each;
#: the inner patch areas are about 4 % of the card's bounding box, so the floor costs little.
MIN_CHART_SPP = 1024
#: With top-up, a jackknife measurement whose estimated remaining bias is above this share of the
#: noise target is rendered once more with as many samples again. The estimate is the change of the
#: jackknife over one halving of the samples, the remaining bias if the drift fell as 1 / spp; at a
#: few spp the renderer's drift falls about as spp^-1/2 (``bench/measurement.py``: tiff drift 0.94,
#: 0.45 dE00 at 16, 64 spp in the booth at 1 m), and then the remaining bias is 1 / (sqrt(2) - 1) = 2.4 times
#: the estimate (the benchmark: reported 0.18 - 0.24 against 0.48 - 0.66 at 16 - 28 spp). A quarter of
#: the target keeps such a bias near 0.6 of it; the top-up costs at most twice the noise's samples.
BIAS_SHARE = 0.25


@dataclass(frozen=True)
class MeasurementSettings:
    """How a viewpoint is rendered and measured (one object for every command).

    Parameters
    ----------
    quality
        Preset name (``draft``, ``default``, ``final``) or :class:`grasspixel.render.quality.Quality`:
        the noise target when ``spp`` is None, and a path depth if the preset has one.
    spp
        Samples per pixel of a pixel window (all its parts together); None: chosen by pilot renders
        for the quality's noise target.
    seed
        Measurement seed; the independent parts of a render use :func:`split_seeds` of it.
    max_depth
        Path depth; None: :meth:`depth_for`'s rule.
    estimator
        One of :data:`ESTIMATORS`.
    clip_level
        Pixels are clipped to [0, clip_level] before the correction (the 16-bit TIFF range); None:
        not clipped.
    correction_method
        A :data:`grasspixel.color.CORRECTION_METHODS` name (``plantcv``: the paper's).
    chart
        Chart name.
    top_up
        Render a length again when its measured noise is above the target (None: only when the
        spp is the quality's to choose). Never used by the calibrator (its Lab must be a smooth
        function of the colours).
    crop, crop_size
        The measured window, a name of :data:`grasspixel.measure.crop.CROP_METHODS`: ``"pixel"``
        (default, the paper's "square region about the center of the grass pixel": the largest
        centred square wholly inside the pixel as it is seen with its grass, shrunk to ``crop_size``
        of its side), ``"top"`` (the same inside the projected foundation top), ``"bbox"`` or
        ``"seen"`` (bounding boxes of the top and of the pixel as seen).
    engine
        The render engine, a name of :data:`grasspixel.render.service.ENGINES` (``mitsuba``, the
        default, or ``cycles``).
    subsurface_reading
        The Cycles engine's reading of the paper's scattering colour in the sub-surface model, a
        key of :data:`grasspixel.render.cycles.SUBSURFACE_READINGS`; None: the engine's default
        (the Mitsuba engine has no readings and ignores it).
    """

    quality: str | Quality = "default"
    spp: int | None = None
    seed: int = 0
    max_depth: int | None = None
    estimator: str = "jackknife"
    clip_level: float | None = TIFF_CLIP
    correction_method: str = "plantcv"
    chart: str = "spydercheckr24"
    top_up: bool | None = None
    crop: str = DEFAULT_CROP
    crop_size: float = 1.0
    engine: str = DEFAULT_ENGINE
    subsurface_reading: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "quality", get_quality(self.quality))
        object.__setattr__(self, "engine", validate_engine(self.engine))
        if self.spp is not None and (int(self.spp) != self.spp or self.spp < 1):
            raise InputError(f"spp: {self.spp!r} must be an integer >= 1 (or None: from the quality)")
        if int(self.seed) != self.seed or not 0 <= self.seed < 2**30:
            raise InputError(f"seed: {self.seed!r} must be an integer in [0, 2**30)")
        if self.max_depth is not None and not (self.max_depth == -1 or self.max_depth >= 1):
            raise InputError(f"max_depth: {self.max_depth!r} must be >= 1 (or -1 for unlimited)")
        validate_estimator(self.estimator)
        if self.clip_level is not None and not (math.isfinite(self.clip_level) and self.clip_level > 0):
            raise InputError(f"clip_level: {self.clip_level!r} must be > 0 (or None: no clip)")
        from grasspixel.measure.crop import CROPS, check_crop_size

        if self.crop not in CROPS:
            raise InputError(f"crop: {self.crop!r}; allowed: {', '.join(CROPS)}")
        object.__setattr__(self, "crop_size", check_crop_size(self.crop_size))
        if self.subsurface_reading is not None:
            from grasspixel.render.cycles import validate_subsurface_reading

            validate_subsurface_reading(self.subsurface_reading, "subsurface_reading")

    def depth_for(self, scene: Any) -> int:
        """The path depth of ``scene``: explicit, else the quality's, else the scene's own
        (:func:`grasspixel.render.service.path_depth`, the one rule)."""
        return path_depth(scene, self.max_depth, self.quality.max_depth, self.engine)

    @property
    def estimator_object(self) -> Any:
        """The :class:`grasspixel.measure.estimators.Estimator` of :attr:`estimator`."""
        return ESTIMATORS[self.estimator]

    @property
    def part_count(self) -> int:
        """Independent renders per window, the estimator's: three for ``unbiased``'s products, four
        (two halves of two) for ``jackknife``, six (two triples, whose difference is the noise) for
        ``adaptive``, else two."""
        return self.estimator_object.parts

    def with_seed(self, seed: int) -> "MeasurementSettings":
        return dataclasses.replace(self, seed=int(seed))

    def as_dict(self) -> dict[str, Any]:
        data = dataclasses.asdict(self)
        data["quality"] = self.quality.name
        return data


def setting_default(name: str) -> Any:
    """The default of one :class:`MeasurementSettings` field, for inputs that restate it (an
    experiment's ``[measurement]``, the spectral photographs' crop) without a second copy.

    Examples
    --------
    >>> setting_default("crop_size"), setting_default("estimator") in ESTIMATORS
    (1.0, True)
    """
    defaults = {f.name: f.default for f in dataclasses.fields(MeasurementSettings)}
    if name not in defaults:
        raise InputError(f"setting: {name!r} is not a MeasurementSettings field; allowed: {', '.join(defaults)}")
    return defaults[name]


@dataclass
class SweepResult:
    """What :func:`grasspixel.measure.sweep.sweep` and :meth:`ViewpointMeasurement.sweep` return.

    Attributes
    ----------
    series
        :class:`grasspixel.tables.LabSeries`: the corrected Lab per length.
    chart
        :class:`grasspixel.tables.ChartMeasurement`: the rendered chart's patch means (ACEScg).
    correction
        The :class:`grasspixel.color.ColorCorrection` fitted from ``chart`` to the target.
    windows
        Rendered pixel windows (float32 ACEScg), one per length, in the order of the lengths.
    window_px
        Full-frame window of each length, as the scene reports it (the projected foundation top,
        which does not move with the pin; kept per length for the record).
    chart_image, chart_window_px
        The rendered chart window (None with ``chart_image_spp=0``) and its full-frame box.
    spp, chart_spp, seed, max_depth
        Sampling used.
    noise_constant
        K of the window measured by the pilot renders (None when ``spp`` was given); the spp is
        chosen for ``K * CHART_NOISE_FACTOR`` (room for the chart's noise).
    seconds
        Wall time: ``chart``, ``lengths`` (list), ``total``.
    noise_de00
        The noise each length's Lab was *measured* to have, from its own renders (see
        :func:`grasspixel.measure.sweep.sweep`): one dict per length with ``window``, ``chart`` and ``total`` (the expected
        dE00 between the Lab of two sweeps with other seeds) and ``spp`` (after any top-up).
    renders, cache_hits
        Renders traced and renders found in the render cache by this sweep.
    settings
        The :class:`grasspixel.measure.measurement.MeasurementSettings` used.
    """

    series: Any
    chart: Any
    correction: Any
    windows: list[NDArray[np.float32]]
    window_px: list[tuple[int, int, int, int]]
    chart_image: NDArray[np.float32] | None
    chart_window_px: tuple[int, int, int, int]
    spp: int
    chart_spp: int
    seed: int
    max_depth: int
    noise_constant: float | None = None
    seconds: dict[str, Any] = field(default_factory=dict)
    noise_de00: list[dict[str, float]] = field(default_factory=list)
    renders: int = 0
    cache_hits: int = 0
    settings: Any = None

    @property
    def max_noise_de00(self) -> float:
        """Largest measured total noise over the lengths (NaN when none was measured)."""
        values = [row["total"] for row in self.noise_de00 if math.isfinite(row.get("total", math.nan))]
        return max(values) if values else math.nan


def sweep_progress(enabled: bool):
    """A rich progress bar of a sweep's lengths (a null context when not ``enabled``)."""
    from contextlib import nullcontext

    if not enabled:
        return nullcontext(None)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), transient=False)


@dataclass
class ChartState:
    """The rendered chart of a viewpoint: its parts, their mean and the spp they used."""

    parts: list[NDArray[np.float64]]
    spp: int
    seconds: float = 0.0

    @property
    def rgb(self) -> NDArray[np.float64]:
        return np.mean(self.parts, axis=0)


@dataclass
class LengthMeasurement:
    """The measurement of one length: its Lab, mean image, noise and sampling."""

    length_mm: float
    lab: NDArray[np.float64]
    image: NDArray[np.float32]
    window_px: tuple[int, int, int, int]
    spp: int
    noise: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0


class ViewpointMeasurement:
    """Renders and measures one environment and viewpoint (see the module docstring).

    Parameters
    ----------
    environment
        An ``Environment`` or a name/path for ``environment_from_name``.
    viewpoint
        A :class:`grasspixel.scene.Viewpoint`.
    settings
        :class:`MeasurementSettings` (default: the defaults).
    design, materials
        The pixel and the template materials (default: the paper's design, the default model).
    target_chart_rgb
        (n, 3) linear ACEScg target of the correction; None: the datasheet ``reflectance_acescg``.
    renderer
        An engine instance to share (default: a new engine of ``settings.engine`` keeping 4 loaded
        scenes); the measurement renders through its :class:`grasspixel.render.service.RenderService`.
    cache
        A :class:`grasspixel.render.cache.RenderCache` (default: memory only, nothing on disk).
    **scene_options
        Passed to ``build_scene`` (``camera``, ``pixel_top_height_m``).
    """

    def __init__(self, environment: Any, viewpoint: Any, settings: MeasurementSettings | None = None, *,
                 design: Any = None, materials: Any = None, target_chart_rgb: ArrayLike | None = None,
                 renderer: Any = None, cache: Any = None, **scene_options: Any) -> None:
        from grasspixel.color import get_chart
        from grasspixel.pixel import GrassPixelDesign
        from grasspixel.scene import GrassMaterials, environment_from_name

        self.settings = settings if settings is not None else MeasurementSettings()
        self.environment = environment_from_name(environment) if isinstance(environment, str) else environment
        self.viewpoint = viewpoint
        self.design = GrassPixelDesign() if design is None else design
        self.materials = GrassMaterials() if materials is None else materials
        self.service = RenderService(renderer if renderer is not None else self.settings.engine, cache, max_scenes=4,
                                     subsurface_reading=self.settings.subsurface_reading)
        self.scene_options = dict(scene_options)
        self.chart_data = get_chart(self.settings.chart)
        self.target_chart_rgb = self._check_target(target_chart_rgb)
        self._scenes: dict[float, Any] = {}
        self._chart_scene: Any = None
        self._chart: ChartState | None = None
        self._spp: tuple[int, float | None] | None = None
        self._corrections: dict[bytes, tuple[Any, list[Any]]] = {}

    @property
    def renderer(self) -> Any:
        """The render engine (shared by measurements of other seeds of this viewpoint)."""
        return self.service.engine

    @property
    def cache(self) -> Any:
        """The render cache of :attr:`service`."""
        return self.service.cache

    @property
    def render_seconds(self) -> float:
        """Seconds spent rendering (cache misses) by this measurement."""
        return self.service.render_seconds

    # --- inputs --------------------------------------------------------------------------------
    def _check_target(self, target: ArrayLike | None) -> NDArray[np.float64]:
        if target is None:
            return np.asarray(self.chart_data.reflectance_acescg, dtype=float)
        array = np.asarray(target, dtype=float)
        if array.shape != (len(self.chart_data.patch_ids), 3):
            raise InputError(
                f"target_chart_rgb: expected shape ({len(self.chart_data.patch_ids)}, 3), got {array.shape}"
            )
        return array

    def check_lengths(self, lengths_mm: Sequence[float]) -> tuple[float, ...]:
        """The lengths as floats, each checked against the design's range."""
        lengths = tuple(float(v) for v in lengths_mm)
        if not lengths:
            raise InputError("lengths_mm: at least one length is needed")
        for length in lengths:
            if not (0.0 <= length <= self.design.max_green_length_mm):
                raise InputError(f"lengths_mm: {length!r} is outside [0, {self.design.max_green_length_mm:g}] mm")
        return lengths

    def scene(self, length_mm: float, materials: Any = None) -> Any:
        """The pixel scene at ``length_mm`` (geometry built once per length) with ``materials``."""
        from grasspixel.scene import build_scene

        key = round(float(length_mm), 6)
        base = self._scenes.get(key)
        if base is None:
            base = build_scene(self.design, float(length_mm), self.viewpoint, self.environment, self.materials,
                               chart=self.settings.chart, **self.scene_options)
            self._scenes[key] = base
        return base if materials is None else base.with_materials(materials)

    @property
    def chart_scene(self) -> Any:
        from grasspixel.scene import build_chart_scene

        if self._chart_scene is None:
            self._chart_scene = build_chart_scene(viewpoint=self.viewpoint, environment=self.environment,
                                                  chart=self.settings.chart, **self.scene_options)
        return self._chart_scene

    def window_px(self) -> tuple[int, int, int, int]:
        """The measured window (full-frame px; the same for every length and material)."""
        return self.measured_window(self.scene(0.0))

    def measured_window(self, scene: Any) -> tuple[int, int, int, int]:
        """The window measured in ``scene``: the settings' crop of its projected foundation top."""
        from grasspixel.measure.crop import pixel_crop

        return pixel_crop(scene, self.settings.crop, self.settings.crop_size)

    def release(self) -> None:
        """Drop the built scenes and the loaded Mitsuba scenes (the chart and spp are kept)."""
        self._scenes.clear()
        self._chart_scene = None
        self.service.clear()

    # --- rendering -----------------------------------------------------------------------------
    def render(self, scene: Any, window_px: Sequence[int], spp: int, seed: int, max_depth: int | None = None) -> NDArray[np.float32]:
        """One window of ``scene`` through the render service (the only render call of the measurement)."""
        depth = self.settings.depth_for(scene) if max_depth is None else int(max_depth)
        return self.service.render_window(scene, window_px, int(spp), int(seed), depth)

    def render_bright(self, scene: Any, window_px: Sequence[int], pixels_xy: ArrayLike, spp: int,
                      seed: int) -> NDArray[np.float32]:
        """Per-pixel means (n, 3) of listed pixels at ``spp`` (the adaptive estimator's), through the service."""
        return self.service.render_pixels(scene, window_px, pixels_xy, int(spp), int(seed), self.settings.depth_for(scene))

    def render_chart_patches(self, spp: int, seed: int) -> NDArray[np.float64]:
        """Patch means (n, 3) of the chart, rendering only the sampled inner part of each patch."""
        scene = self.chart_scene
        depth = self.settings.depth_for(scene)
        means = []
        for crop, (x0, y0, x1, y1) in chart_patch_crops(scene):
            image = self.render(scene, crop, spp, seed, depth)
            means.append(image[y0 - crop[1]:y1 - crop[1], x0 - crop[0]:x1 - crop[0]]
                         .reshape(-1, 3).astype(np.float64).mean(axis=0))
        return np.array(means)

    def chart_image(self, spp: int, seed: int | None = None, patches_only: bool = False) -> NDArray[np.float32]:
        """A render of the whole chart window (for looking, and for the synthetic reference's photo);
        with ``patches_only`` only the patches' measured inner parts are rendered, zero elsewhere
        (:func:`grasspixel.measure.parts.render_chart_patch_image`: at a patch's spp the whole
        window can exceed Mitsuba's 2^32 samples per render)."""
        scene = self.chart_scene
        seed = self.settings.seed if seed is None else seed
        if patches_only:
            return render_chart_patch_image(scene, lambda crop: self.render(scene, crop, spp, seed))
        return self.render(scene, scene.chart_window_px, spp, seed)

    # --- sampling ------------------------------------------------------------------------------
    def window_spp(self) -> tuple[int, float | None]:
        """(spp of a window, all parts together; the measured noise constant K or None).

        An explicit spp is used as it is (rounded up to a multiple of the parts); else the rule of
        the module docstring: pilot renders at the shortest and longest length with the model's
        pilot colours, measured through a correction fitted to a pilot chart.
        """
        from grasspixel.color import fit_correction
        from grasspixel.render.quality import chart_spp, pilot_spp

        if self._spp is None:
            settings = self.settings
            parts = settings.part_count
            if settings.spp is not None:
                spp, constant = int(settings.spp), None
            else:
                quality = settings.quality
                window = self.window_px()
                chart = self.chart_scene
                pilot_chart = self.render_chart_patches(
                    chart_spp(quality.pilot_spp, window, chart.chart_patch_boxes_px), PILOT_CHART_SEED)
                correction = fit_correction(pilot_chart, self.target_chart_rgb, method=settings.correction_method)
                pilot_materials = dataclasses.replace(self.materials, yellow_scattering_color=PILOT_YELLOW,
                                                      green_scattering_color=PILOT_GREEN)
                lengths = (0.0, float(self.design.max_green_length_mm))
                scenes = [self.scene(length, pilot_materials) for length in lengths]
                _, constant = pilot_spp(scenes, window, quality, quality.pilot_spp, correction=correction,
                                        max_depth=settings.depth_for(scenes[0]), render=self.render,
                                        seeds=PILOT_SEEDS,
                                        # adaptive: its dim pixels' noise (the bright ones are re-sampled)
                                        clip=settings.clip_level if settings.estimator in CLIPPED else None)
                # the chart's noise reaches the Lab through the correction: half the variance budget
                spp = quality.spp_for(window, constant * CHART_NOISE_FACTOR)
            self._spp = (parts * max(1, math.ceil(spp / parts)), constant)
        return self._spp

    def chart(self) -> ChartState:
        """The chart, rendered once per viewpoint (its patches' inner parts, in parts)."""
        from grasspixel.render.quality import chart_spp

        if self._chart is None:
            start = time.perf_counter()
            spp, _ = self.window_spp()
            scene = self.chart_scene
            total = max(MIN_CHART_SPP, chart_spp(spp, self.window_px(), scene.chart_patch_boxes_px))
            total = CHART_PARTS * math.ceil(total / CHART_PARTS)
            each = total // CHART_PARTS
            parts = [self.render_chart_patches(each, s) for s in split_seeds(self.settings.seed, CHART_PARTS)]
            self._chart = ChartState(parts=parts, spp=total, seconds=time.perf_counter() - start)
        return self._chart

    def corrections(self, target_chart_rgb: ArrayLike | None = None) -> tuple[Any, list[Any]]:
        """(correction of the chart to the target, the correction of each chart part)."""
        from grasspixel.color import fit_correction

        target = self.target_chart_rgb if target_chart_rgb is None else self._check_target(target_chart_rgb)
        chart = self.chart()
        key = target.tobytes() + np.asarray(chart.rgb).tobytes()
        if key not in self._corrections:
            method = self.settings.correction_method
            self._corrections[key] = (fit_correction(chart.rgb, target, method=method),
                                      [fit_correction(p, target, method=method) for p in chart.parts])
        return self._corrections[key]

    # --- measuring -----------------------------------------------------------------------------
    def window_parts(self, length_mm: float, materials: Any = None, seed: int | None = None) -> list[NDArray[np.float32]]:
        """The independent renders of a length's window at the measurement's spp (no top-up)."""
        spp, _ = self.window_spp()
        count = self.settings.part_count
        scene = self.scene(length_mm, materials)
        window = self.measured_window(scene)
        base = self.settings.seed if seed is None else int(seed)
        return [self.render(scene, window, spp // count, s) for s in split_seeds(base, count)]

    def measure_length(self, length_mm: float, materials: Any = None, target_chart_rgb: ArrayLike | None = None,
                       top_up: bool = False) -> LengthMeasurement:
        """Lab of one length: render its parts, correct, average, convert; noise measured from the parts.

        With ``top_up`` a length whose measured noise is above 1.25 x the quality's target is
        rendered once more (:func:`grasspixel.measure.parts.top_up_seeds`) with the samples its
        measurement says it lacks, the chart once when its share is above ``CHART_SHARE``, and a
        jackknife measurement whose remaining bias is above :data:`BIAS_SHARE` of the target once
        more with as many samples again (:meth:`_top_up`).
        """
        start = time.perf_counter()
        settings = self.settings
        target = self.target_chart_rgb if target_chart_rgb is None else self._check_target(target_chart_rgb)
        spp, _ = self.window_spp()
        scene = self.scene(length_mm, materials)
        window = self.measured_window(scene)
        parts = self.window_parts(length_mm, materials)
        correction, part_corrections = self.corrections(target)
        bright = settings.estimator_object.extra_renders(self, scene, window, spp)
        window_noise, chart_noise = self._noise(parts, bright, correction, part_corrections)
        length_spp = spp
        if top_up:
            parts, length_spp, (correction, part_corrections), (window_noise, chart_noise) = self._top_up(
                scene, window, parts, spp, target, bright, (window_noise, chart_noise))
        noise = {"length_mm": float(length_mm), "spp": int(length_spp), "window": window_noise,
                 "chart": chart_noise, "total": math.hypot(window_noise, chart_noise)}
        lab = self._lab(parts, bright, correction, noise)
        return LengthMeasurement(float(length_mm), lab, np.mean(parts, axis=0).astype(np.float32), window,
                                 int(length_spp), noise, time.perf_counter() - start)

    def _top_up(self, scene: Any, window: Sequence[int], parts: list[Any], spp: int, target: Any, bright: Any,
                noise: tuple[float, float]) -> tuple[list[Any], int, tuple[Any, list[Any]], tuple[float, float]]:
        """The top-ups of :meth:`measure_length`: the chart once when its share of the noise is above
        ``CHART_SHARE``, the window when its noise is above 1.25 x the target, and (jackknife) the
        window once more when its remaining bias is above :data:`BIAS_SHARE` of the target.

        Returns (parts, their spp, (correction, part corrections), (window noise, chart noise)).
        """
        from grasspixel.render.quality import CHART_MAX_SPP

        settings, quality = self.settings, self.settings.quality
        goal, count = quality.noise_target_de00, settings.part_count
        window_noise, chart_noise = noise
        correction, part_corrections = self.corrections(target)
        if chart_noise > CHART_SHARE * goal:
            # One chart serves every length: bring its share down once, rather than every window.
            chart = self.chart()
            each = chart.spp // CHART_PARTS
            extra = min(extra_spp(each, chart_noise, CHART_SHARE * goal), CHART_MAX_SPP)
            more = [self.render_chart_patches(extra, s) for s in top_up_seeds(settings.seed, CHART_PARTS)]
            chart.parts = pooled_parts(chart.parts, each, more, extra)
            chart.spp = CHART_PARTS * (each + extra)
            self._corrections.clear()
            correction, part_corrections = self.corrections(target)
            window_noise, chart_noise = self._noise(parts, bright, correction, part_corrections)
        length_spp = spp
        if math.hypot(window_noise, chart_noise) > 1.25 * goal and spp < quality.max_spp:
            budget = math.sqrt(max(goal ** 2 - chart_noise ** 2, (0.5 * goal) ** 2))
            extra = min(extra_spp(spp // count, window_noise, budget), quality.max_spp)
            if extra >= 1:
                more = [self.render(scene, window, extra, s) for s in top_up_seeds(settings.seed, count)]
                parts = pooled_parts(parts, spp // count, more, extra)
                length_spp = count * (spp // count + extra)
                window_noise, chart_noise = self._noise(parts, bright, correction, part_corrections)
        estimator = settings.estimator_object
        if estimator.tops_up_bias and length_spp < quality.max_spp:
            if estimator.bias(parts, bright, correction, settings.clip_level)["bias_de00"] > BIAS_SHARE * goal:
                # as many samples again: the drift falls at least by half, and the length costs at most
                # twice what its noise needed (issue 11's budget for removing the bias)
                each = length_spp // count
                more = [self.render(scene, window, each, s) for s in bias_top_up_seeds(settings.seed, count)]
                parts, length_spp = pooled_parts(parts, each, more, each), 2 * length_spp
                window_noise, chart_noise = self._noise(parts, bright, correction, part_corrections)
        return parts, length_spp, (correction, part_corrections), (window_noise, chart_noise)

    def _noise(self, parts: Sequence[Any], extra: Any, correction: Any,
               part_corrections: Sequence[Any]) -> tuple[float, float]:
        """(window, chart) noise of the settings' estimator from a length's parts."""
        return self.settings.estimator_object.noise(parts, extra, correction, part_corrections,
                                                    self.settings.clip_level)

    def _lab(self, parts: Sequence[Any], extra: Any, correction: Any, noise: dict[str, Any]) -> NDArray[np.float64]:
        """The Lab of a length's parts by the settings' estimator; its bias estimates go into ``noise``."""
        estimator, clip = self.settings.estimator_object, self.settings.clip_level
        noise.update(estimator.bias(parts, extra, correction, clip))
        return estimator.measure(parts, extra, correction, clip)

    def sweep(self, lengths_mm: Sequence[float] = DEFAULT_LENGTHS_MM, materials: Any = None,
              target_chart_rgb: ArrayLike | None = None, progress: bool = False,
              on_length: Callable[[float, NDArray[np.float32]], None] | None = None,
              chart_image_spp: int | None = None) -> Any:
        """Every length of one viewpoint (Section 4.2); see :func:`grasspixel.measure.sweep.sweep`."""
        from grasspixel.tables import ChartMeasurement, LabSeries

        started = time.perf_counter()
        lengths = self.check_lengths(lengths_mm)
        materials = self.materials if materials is None else materials
        for length in lengths:  # bad input fails before any render
            self.scene(length, materials)
        settings = self.settings
        hits, misses = self.cache.stats.hits, self.cache.stats.misses
        spp, constant = self.window_spp()
        top_up = settings.top_up if settings.top_up is not None else settings.spp is None
        seconds: dict[str, Any] = {"build_scenes_and_pilot": time.perf_counter() - started, "lengths": []}
        results: list[LengthMeasurement] = []
        with sweep_progress(progress) as bar:
            task = bar.add_task(f"{self.environment.name} d={self.viewpoint.distance_m:g} m "
                                f"theta={self.viewpoint.angle_deg:g} deg", total=len(lengths) + 1) if bar else None
            t0 = time.perf_counter()
            self.chart()
            chart_image = None
            image_spp = spp if chart_image_spp is None else int(chart_image_spp)
            if image_spp > 0:
                chart_image = self.chart_image(image_spp)
            seconds["chart"] = time.perf_counter() - t0
            if bar:
                bar.advance(task)
            for length in lengths:
                result = self.measure_length(length, materials, target_chart_rgb, top_up=top_up)
                results.append(result)
                seconds["lengths"].append(result.seconds)
                if on_length is not None:
                    on_length(length, result.image)
                if bar:
                    bar.advance(task)
        seconds["total"] = time.perf_counter() - started
        correction, _ = self.corrections(target_chart_rgb)
        chart = self.chart()
        env, d, a = self.environment.name, float(self.viewpoint.distance_m), float(self.viewpoint.angle_deg)
        series = LabSeries(env, d, a, np.asarray(lengths), np.array([r.lab for r in results]))
        chart_measurement = ChartMeasurement(env, d, a, tuple(self.chart_data.patch_ids), chart.rgb)
        return SweepResult(series=series, chart=chart_measurement, correction=correction,
                           windows=[r.image for r in results], window_px=[r.window_px for r in results],
                           chart_image=chart_image, chart_window_px=tuple(int(v) for v in self.chart_scene.chart_window_px),
                           spp=spp, chart_spp=chart.spp, seed=settings.seed,
                           max_depth=settings.depth_for(self.scene(lengths[0])), noise_constant=constant,
                           seconds=seconds, noise_de00=[r.noise for r in results],
                           renders=self.cache.stats.misses - misses, cache_hits=self.cache.stats.hits - hits,
                           settings=settings)


def split_settings(settings: MeasurementSettings | None,
                   options: dict[str, Any]) -> tuple[MeasurementSettings, dict[str, Any]]:
    """Split keyword options into :class:`MeasurementSettings` and the other options.

    Used by :func:`grasspixel.measure.sweep.sweep` and :class:`grasspixel.calibrate.MitsubaSimulator`,
    whose callers may give either a settings object or its fields as keywords.

    The options named as :class:`MeasurementSettings` fields build the settings; the others are
    returned for :class:`ViewpointMeasurement`. Fields given next to a ``settings`` object are an
    error (they used to be ignored silently).

    Examples
    --------
    >>> settings, rest = split_settings(None, {"spp": 8, "seed": 2, "camera": "pinhole"})
    >>> settings.spp, settings.seed, rest
    (8, 2, {'camera': 'pinhole'})
    >>> split_settings(MeasurementSettings(), {"spp": 8})
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: settings: give a MeasurementSettings or its fields (spp), not both
    """
    names = {f.name for f in dataclasses.fields(MeasurementSettings)}
    fields = {key: value for key, value in options.items() if key in names}
    rest = {key: value for key, value in options.items() if key not in names}
    if settings is None:
        return MeasurementSettings(**fields), rest
    if fields:
        raise InputError(f"settings: give a MeasurementSettings or its fields ({', '.join(sorted(fields))}), not both")
    return settings, rest
