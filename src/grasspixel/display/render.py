"""Rendering a display of M x N grass pixels showing an image, and measuring every pixel in it (issue 26).

:func:`render_display` turns each image into lengths with a control table
(:class:`grasspixel.tables.LutTable`: gray code -> level, :mod:`grasspixel.display.images`; level ->
length), builds the display with its meshes instanced (:mod:`grasspixel.scene.display`), renders the
window of the display as the measurement renders a pixel's window (its estimator's independent parts,
at the measurement's spp, through its render service and cache) and measures each pixel in it with the
measurement's own crop, chart correction and estimator: the check that the table works on the display.

Everything the measurement fixes comes from one :class:`grasspixel.measure.measurement.ViewpointMeasurement` of
the viewpoint (the one a sweep of the table's Lab series used, when it is given the same settings):

- the spp of a pixel's window (its pilot rule, or the explicit spp): each display pixel's crop gets
  the samples per pixel that the sweep's window got, so its Lab has the sweep's noise;
- the chart and its colour correction: rendered in the viewpoint's chart-only scene, which is the
  display's too (the camera aims at the display's centre, where a single pixel stands);
- the crop (``settings.crop``): each pixel's window is the crop of that pixel as the scene camera
  projects it, exactly as a single pixel's (:func:`grasspixel.measure.crop.pixel_crop` on a view of
  the pixel at its place);
- the estimator and its noise: the Lab of a pixel is the estimator's Lab of its crop in the parts, its
  noise the estimator's measured noise.

Pixel-to-pixel variation (:class:`DisplaySpec`): ``blade_seed_per_pixel`` gives pixel ``k``
(row-major) the design's blade seed plus ``k`` (another random placement of both grasses);
``length_sigma_mm`` adds a Gaussian error to each pixel's length, drawn from
``numpy.random.default_rng([variation_seed, frame])`` and clipped to ``[0, max_green_length_mm]``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import InputError

__all__ = ["PICTURE_SPP", "DisplaySpec", "DisplayFrame", "PixelView", "parse_grid", "select_lut", "display_window_px",
           "pixel_windows_px", "check_layout", "frame_lengths_mm", "render_display"]


def parse_grid(text: str, option: str) -> tuple[int, int]:
    """``"CxR"`` (columns x rows, as image sizes are written) as ``(columns, rows)``.

    Examples
    --------
    >>> parse_grid("4x1", "--modules"), parse_grid(" 2 X 8 ", "--module-pixels")
    ((4, 1), (2, 8))
    >>> parse_grid("4", "--modules")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: --modules: '4' is not COLUMNSxROWS; allowed: two whole numbers >= 1 such as 4x1
    """
    parts = str(text).strip().lower().split("x")
    try:
        values = tuple(int(p.strip()) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 2 or min(values) < 1:
        raise InputError(f"{option}: {text!r} is not COLUMNSxROWS; allowed: two whole numbers >= 1 such as 4x1")
    return values  # type: ignore[return-value]


@dataclass(frozen=True)
class DisplaySpec:
    """The display: its modules, pitch and pixel-to-pixel variation.

    Parameters
    ----------
    modules, module_pixels
        ``(columns, rows)`` of modules, and of pixels in one module (ProgrammableGrass: 4 x 1 modules
        of 2 x 8 pixels, an 8 x 8 display).
    pitch_mm
        Centre-to-centre spacing of the pixels (default: the paper's frame width, 110 mm: the paper's
        pixels side by side; see :func:`grasspixel.scene.display.display_design` for a smaller one).
    blade_seed_per_pixel
        Each pixel its own blade seed (design seed + its row-major index); else every pixel the design's.
    length_sigma_mm
        Standard deviation of a Gaussian error of each pixel's length (0: none).
    variation_seed
        Seed of the length errors.
    """

    modules: tuple[int, int] = (4, 1)
    module_pixels: tuple[int, int] = (2, 8)
    pitch_mm: float = 110.0
    blade_seed_per_pixel: bool = False
    length_sigma_mm: float = 0.0
    variation_seed: int = 0

    def __post_init__(self) -> None:
        for name in ("modules", "module_pixels"):
            value = tuple(getattr(self, name))
            if len(value) != 2 or any(int(v) != v or v < 1 for v in value):
                raise InputError(f"{name}: {value!r} must be (columns, rows), whole numbers >= 1")
            object.__setattr__(self, name, (int(value[0]), int(value[1])))
        if not (math.isfinite(self.pitch_mm) and self.pitch_mm > 0):
            raise InputError(f"pitch_mm: {self.pitch_mm!r} must be a finite number > 0 (mm)")
        if not (math.isfinite(self.length_sigma_mm) and self.length_sigma_mm >= 0):
            raise InputError(f"length_sigma_mm: {self.length_sigma_mm!r} must be a finite number >= 0 (mm)")
        if int(self.variation_seed) != self.variation_seed or self.variation_seed < 0:
            raise InputError(f"variation_seed: {self.variation_seed!r} must be a whole number >= 0")

    @property
    def cols(self) -> int:
        return self.modules[0] * self.module_pixels[0]

    @property
    def rows(self) -> int:
        return self.modules[1] * self.module_pixels[1]

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the display, the shape of its images."""
        return (self.rows, self.cols)


@dataclass(frozen=True)
class PixelView:
    """One display pixel as the crop functions see a pixel scene: its design, the scene's camera and
    viewpoint, the camera's aim (the display's centre) and its own foundation top."""

    design: Any
    camera: Any
    viewpoint: Any
    target_m: NDArray[np.float64]
    corners_m: NDArray[np.float64]

    def foundation_top_corners_m(self) -> NDArray[np.float64]:
        return self.corners_m

    @property
    def pixel_window_px(self) -> tuple[int, int, int, int]:
        from grasspixel.scene.camera import bounding_window

        return bounding_window(self.camera.project(self.corners_m, self.viewpoint, self.target_m), self.camera,
                               "pixel top")


def select_lut(tables: Sequence[Any], environment: str, distance_m: float, angle_deg: float, path: Any) -> Any:
    """The table of the viewpoint ``(environment, distance_m, angle_deg)`` (numbers by value)."""
    for table in tables:
        if table.key == (environment, float(distance_m), float(angle_deg)):
            return table
    have = "; ".join(f"{t.environment} {t.distance_m:g} m {t.angle_deg:g} deg" for t in tables)
    raise InputError(f"{path}: has no table for environment {environment!r} at {float(distance_m):g} m, "
                     f"{float(angle_deg):g} deg; it has: {have}")


def display_window_px(scene: Any) -> tuple[int, int, int, int]:
    """The full-frame window of the display: the box over its plate up to its tallest grass, projected."""
    from grasspixel.scene.camera import bounding_window

    corners = scene.instances.extent_corners_m(scene.pixel_top_height_m)
    return bounding_window(scene.camera.project(corners, scene.viewpoint, scene.target_m), scene.camera, "display")


def pixel_windows_px(scene: Any, crop: str, crop_size: float) -> list[tuple[int, int, int, int]]:
    """Each pixel's measured window (row-major): the measurement's crop of that pixel as it is seen."""
    instances = scene.instances
    offsets = [p.offset_m for p in instances.placements]
    return _crops(instances.design, scene.camera, scene.viewpoint, scene.pixel_top_height_m, offsets, (crop, crop_size))


def _crops(design: Any, camera: Any, viewpoint: Any, top_height_m: float, offsets: Sequence[Any],
           crop: tuple[str, float]) -> list[tuple[int, int, int, int]]:
    from grasspixel.measure.crop import pixel_crop
    from grasspixel.scene.display import top_corners_m

    target = np.array([0.0, 0.0, float(top_height_m)])
    return [pixel_crop(PixelView(design, camera, viewpoint, target, top_corners_m(design, offset, top_height_m)),
                       *crop) for offset in offsets]


def check_layout(spec: DisplaySpec, measurement: Any) -> None:
    """Refuse, before anything is built or rendered, a display that leaves the environment's room or
    has a pixel whose measured crop is not wholly inside the camera's frame."""
    from grasspixel.scene.camera import Camera
    from grasspixel.scene.display import check_display_room, display_design, extent_corners_m, pixel_offsets_m

    cell = display_design(measurement.design, spec.pitch_mm)
    top = float(measurement.scene_options.get("pixel_top_height_m", 0.30))
    camera = measurement.scene_options.get("camera") or Camera()
    check_display_room(extent_corners_m(cell, spec.rows, spec.cols, spec.pitch_mm, top), measurement.environment)
    offsets = pixel_offsets_m(spec.rows, spec.cols, spec.pitch_mm).reshape(-1, 2)
    settings = measurement.settings
    for index, (x0, y0, x1, y1) in enumerate(_crops(cell, camera, measurement.viewpoint, top, offsets,
                                                       (settings.crop, settings.crop_size))):
        if not (0 <= x0 < x1 <= camera.width_px and 0 <= y0 < y1 <= camera.height_px):
            row, col = divmod(index, spec.cols)
            raise InputError(f"display: pixel (row {row}, col {col}) is outside the camera's frame from "
                             f"{measurement.viewpoint.distance_m:g} m, {measurement.viewpoint.angle_deg:g} deg; "
                             "allowed: a display the camera sees whole (a farther --distance-m, fewer pixels or "
                             "a smaller --pitch-mm)")


def frame_lengths_mm(levels: NDArray[np.int64], lut: Any, spec: DisplaySpec, max_length_mm: float,
                     frame: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(commanded lengths from the table, rendered lengths with the spec's length error) of a frame."""
    commanded = np.asarray(lut.lengths_mm, dtype=np.float64)[levels]
    if spec.length_sigma_mm == 0:
        return commanded, commanded
    rng = np.random.default_rng([int(spec.variation_seed), int(frame)])
    noisy = commanded + rng.normal(0.0, spec.length_sigma_mm, size=commanded.shape)
    return commanded, np.clip(noisy, 0.0, float(max_length_mm))


@dataclass
class DisplayFrame:
    """One rendered and measured frame of a display (arrays are ``(rows, cols, ...)``, row 0 on top).

    Attributes
    ----------
    image
        The gray image shown (:class:`grasspixel.display.images.GrayImage`).
    levels, commanded_mm, length_mm, seeds
        Each pixel's control level, the table's length for it, the length rendered (with the
        length error) and its blade seed.
    picture, window_px, picture_spp
        The display's picture: its window rendered at ``picture_spp`` for looking (linear ACEScg float32;
        None when ``picture_spp`` is 0), and where it lies in the camera's frame.
    pixel_windows_px
        Each pixel's measured crop, full-frame ``(x0, y0, x1, y1)``, row-major.
    measured_lab, target_lab, predicted_lab, delta_e00, noise_de00
        Each pixel's Lab measured in the render, the table's target and predicted Lab of its level,
        dE00 from measured to target, and the measured noise of its Lab (window and chart together).
    spp, seconds
        Samples per pixel of each pixel's crop (all parts together) and the frame's time.
    vertices, triangles
        What the engine holds of the pixels: the distinct part meshes' vertices and triangles.
    """

    image: Any
    levels: NDArray[np.int64]
    commanded_mm: NDArray[np.float64]
    length_mm: NDArray[np.float64]
    seeds: NDArray[np.int64]
    picture: NDArray[np.float32] | None
    window_px: tuple[int, int, int, int]
    pixel_windows_px: list[tuple[int, int, int, int]]
    measured_lab: NDArray[np.float64]
    target_lab: NDArray[np.float64]
    predicted_lab: NDArray[np.float64]
    delta_e00: NDArray[np.float64]
    noise_de00: NDArray[np.float64]
    spp: int
    picture_spp: int = 0
    seconds: float = 0.0
    vertices: int = 0
    triangles: int = 0
    scene_description: dict = field(default_factory=dict, repr=False)


#: spp of the display's picture (for looking: each pixel's Lab comes from renders of its own crop, as
#: the sweep's chart picture is drawn at ``grasspixel.commands.sweep.CHART_PREVIEW_SPP`` beside the
#: renders of its patches). The whole display window at the measurement's spp would cost its area over
#: the crops', 8.2 times the 64 crops of an 8 x 8 display at 3 m (480,630 px against 58,632 px).
PICTURE_SPP = 4


def _measure_pixels(measurement: Any, scene: Any, crops: list,
                    on_part: Callable[[], None] | None) -> tuple[NDArray, NDArray, int]:
    """(Lab (n, 3), noise (n,), spp) of each pixel: its crop of ``scene`` rendered in the estimator's
    parts at the measurement's spp, measured by its estimator through its chart correction."""
    from grasspixel.measure.parts import split_seeds

    settings = measurement.settings
    estimator, clip = settings.estimator_object, settings.clip_level
    correction, part_corrections = measurement.corrections()
    spp, _ = measurement.window_spp()
    count = settings.part_count
    labs, noise = [], []
    for crop in crops:
        parts = []
        for seed in split_seeds(settings.seed, count):
            parts.append(measurement.render(scene, crop, spp // count, seed))
            if on_part is not None:
                on_part()
        labs.append(estimator.measure(parts, None, correction, clip))
        noise.append(math.hypot(*estimator.noise(parts, None, correction, part_corrections, clip)))
    return np.array(labs), np.array(noise), int(spp)


def _frame(measurement: Any, lut: Any, spec: DisplaySpec, image: Any, index: int,
           on_part: Callable[[], None] | None, picture_spp: int) -> DisplayFrame:
    from grasspixel.color import delta_e00
    from grasspixel.display.images import gray_levels
    from grasspixel.scene.display import build_display_scene, display_instances

    start = time.perf_counter()
    design = measurement.design
    levels = gray_levels(image.codes, image.max_code, int(lut.lengths_mm.size))
    commanded, lengths = frame_lengths_mm(levels, lut, spec, design.max_green_length_mm, index)
    offsets = np.arange(spec.rows * spec.cols).reshape(spec.shape) if spec.blade_seed_per_pixel else 0
    seeds = design.seed + np.zeros(spec.shape, dtype=np.int64) + offsets
    instances = display_instances(design, lengths, seeds, spec.pitch_mm)
    scene = build_display_scene(instances, measurement.viewpoint, measurement.environment, measurement.materials,
                                **measurement.scene_options)
    crops = pixel_windows_px(scene, measurement.settings.crop, measurement.settings.crop_size)
    labs, noise, spp = _measure_pixels(measurement, scene, crops, on_part)
    window = display_window_px(scene)
    picture = None
    if picture_spp > 0:
        picture = measurement.render(scene, window, int(picture_spp), measurement.settings.seed)
        if on_part is not None:
            on_part()
    shape3 = spec.shape + (3,)
    target = np.asarray(lut.target_labs)[levels]
    return DisplayFrame(image=image, levels=levels, commanded_mm=commanded, length_mm=lengths, seeds=seeds,
                        picture=picture, window_px=window, pixel_windows_px=crops, measured_lab=labs.reshape(shape3),
                        target_lab=target, predicted_lab=np.asarray(lut.predicted_labs)[levels],
                        delta_e00=np.asarray(delta_e00(labs.reshape(shape3), target)),
                        noise_de00=noise.reshape(spec.shape), spp=spp, picture_spp=int(picture_spp),
                        seconds=time.perf_counter() - start, vertices=instances.vertex_count(),
                        triangles=instances.triangle_count(), scene_description=scene.describe())


def render_display(images: Sequence[Any], lut: Any, spec: DisplaySpec, measurement: Any,
                   on_part: Callable[[], None] | None = None, start_frame: int = 0,
                   picture_spp: int = PICTURE_SPP) -> list[DisplayFrame]:
    """Render and measure the display showing each image (one frame per image).

    Parameters
    ----------
    images
        :class:`grasspixel.display.images.GrayImage` of the display's shape (``spec.shape``).
    lut
        The viewpoint's control table (:class:`grasspixel.tables.LutTable`).
    spec
        The display (:class:`DisplaySpec`).
    measurement
        The :class:`grasspixel.measure.measurement.ViewpointMeasurement` of the viewpoint: environment, viewpoint,
        settings, pixel design, materials, render service and cache, scene options (``camera``).
    on_part
        Called after each rendered part (progress).
    start_frame
        The animation frame number of the first image (it seeds the frame's length errors).
    picture_spp
        spp of the display's picture (:data:`PICTURE_SPP`; 0: no picture).

    Returns
    -------
    list of DisplayFrame
    """
    if not images:
        raise InputError("images: at least one image is needed")
    if measurement.settings.estimator_object.extra_renders.__func__ is not _base_extra_renders():
        raise InputError(f"estimator: {measurement.settings.estimator!r} needs renders of its own beyond the "
                         "window's parts; a display is measured with tiff, jackknife, unbiased or per-pixel")
    for image in images:
        if image.shape != spec.shape:
            raise InputError(f"{image.path}: the image is {image.shape[1]} x {image.shape[0]} px; the display is "
                             f"{spec.cols} x {spec.rows} pixels")
    check_layout(spec, measurement)
    if int(picture_spp) != picture_spp or picture_spp < 0:
        raise InputError(f"picture_spp: {picture_spp!r} must be a whole number >= 0 (0: no picture)")
    return [_frame(measurement, lut, spec, image, start_frame + index, on_part, int(picture_spp))
            for index, image in enumerate(images)]


def _base_extra_renders() -> Any:
    from grasspixel.measure.estimators import Estimator

    return Estimator.extra_renders
