"""The length sweep of one viewpoint: chart once, the pixel window per length, Lab per length.

This is Section 4.2 of the paper as a function: render the chart and the pixel in linear ACEScg,
correct the render with the chart's 24 patches to the reference chart, crop the window around the
pixel, average (spatial additive colour mixing) and convert to L*a*b* (Eq. 1, Eq. 2).

Where the time goes (DESIGN.md, "Where speed comes from"):

- the chart depends neither on the green length nor on the grass materials, so it is rendered
  **once** per sweep (its window only, in a scene without the grass pixel) and its correction
  serves every length;
- only the pixel window (by default the projected foundation top, ``scene.pixel_window_px``) is
  rendered for each length, with spp from the quality's noise target (:mod:`.quality`);
- every length uses the **same seed** (common random numbers): the noise of neighbouring lengths
  is correlated, so the Lab curve over length is smooth and differences between lengths are more
  precise than the absolute values.

The correction target is the datasheet chart (``Chart.reflectance_acescg``) unless reference chart
means are given (``target_chart_rgb``; the ``--chart`` table of ``grasspixel sweep``), as the paper
corrects renders to the real chart photographed at that viewpoint.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError
from grasspixel.render.engine import DEFAULT_MAX_DEPTH, Renderer, default_renderer
from grasspixel.render.quality import Quality, chart_spp, get_quality

__all__ = [
    "DEFAULT_LENGTHS_MM",
    "DEFAULT_YELLOW",
    "DEFAULT_GREEN",
    "parse_lengths",
    "parse_rgb",
    "SweepResult",
    "measure_chart",
    "reference_chart_rgb",
    "sweep",
]

#: The paper's lengths: 0 to 15 mm every 0.75 mm (Section 5.1.1), 21 values.
DEFAULT_LENGTHS_MM: tuple[float, ...] = tuple(round(0.75 * i, 10) for i in range(21))
#: Centres of the paper's GA search ranges (Section 5.1.2): yellow (1, 1, 0), green (0.5, 1, 0.5).
DEFAULT_YELLOW = (1.0, 1.0, 0.0)
DEFAULT_GREEN = (0.5, 1.0, 0.5)

_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"


def parse_lengths(text: str, max_length_mm: float | None = None) -> tuple[float, ...]:
    """Parse ``START:STOP:STEP`` (inclusive of STOP) or a comma list of lengths in mm.

    Parameters
    ----------
    text
        ``"0:15:0.75"`` (21 lengths) or ``"0,7.5,15"``.
    max_length_mm
        Largest allowed length (the design's maximum), or None for no upper check.

    Returns
    -------
    tuple of float
        Sorted, unique lengths.

    Examples
    --------
    >>> len(parse_lengths("0:15:0.75")), parse_lengths("0:15:0.75")[-1]
    (21, 15.0)
    >>> parse_lengths("15, 0, 7.5")
    (0.0, 7.5, 15.0)
    """
    raw = str(text).strip()
    range_match = re.fullmatch(rf"\s*({_NUMBER})\s*:\s*({_NUMBER})\s*:\s*({_NUMBER})\s*", raw)
    if range_match:
        start, stop, step = (float(v) for v in range_match.groups())
        if not step > 0 or stop < start:
            raise InputError(
                f"--lengths: {text!r} needs START <= STOP and STEP > 0 (for example 0:15:0.75)"
            )
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        if count > 10000:
            raise InputError(f"--lengths: {text!r} gives {count} lengths; at most 10000 allowed")
        values = [round(start + i * step, 10) for i in range(count)]
    elif re.fullmatch(rf"\s*{_NUMBER}(?:\s*,\s*{_NUMBER})*\s*", raw):
        values = [float(v) for v in raw.split(",")]
    else:
        raise InputError(
            f"--lengths: {text!r} is not START:STOP:STEP (for example 0:15:0.75) or a comma list of mm"
        )
    lengths = tuple(sorted(set(values)))
    if lengths[0] < 0 or (max_length_mm is not None and lengths[-1] > max_length_mm + 1e-9):
        upper = "" if max_length_mm is None else f", {max_length_mm:g}"
        raise InputError(f"--lengths: {text!r} has a length outside [0{upper}] mm")
    return lengths


def parse_rgb(text: str | Sequence[float], name: str = "color", low: float = 0.0, high: float = 2.0) -> tuple[float, float, float]:
    """Parse ``R,G,B`` and check each channel lies in ``[low, high]`` (the paper's [0, 2]).

    Examples
    --------
    >>> parse_rgb("1,1,0", "--yellow")
    (1.0, 1.0, 0.0)
    """
    if isinstance(text, str):
        parts = [p.strip() for p in text.split(",")]
        if len(parts) != 3 or not all(re.fullmatch(_NUMBER, p) for p in parts):
            raise InputError(f"{name}: {text!r} is not three numbers R,G,B (for example 1,1,0)")
        values = tuple(float(p) for p in parts)
    else:
        values = tuple(float(v) for v in text)
        if len(values) != 3:
            raise InputError(f"{name}: expected three channels, got {text!r}")
    if not all(math.isfinite(v) and low <= v <= high for v in values):
        raise InputError(f"{name}: {text!r} has a channel outside [{low:g}, {high:g}]")
    return values  # type: ignore[return-value]


@dataclass
class SweepResult:
    """What :func:`sweep` returns.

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
        The rendered chart window and its full-frame box.
    spp, chart_spp, seed, max_depth
        Sampling used.
    seconds
        Wall time: ``chart``, ``lengths`` (list), ``total``.
    """

    series: Any
    chart: Any
    correction: Any
    windows: list[NDArray[np.float32]]
    window_px: list[tuple[int, int, int, int]]
    chart_image: NDArray[np.float32]
    chart_window_px: tuple[int, int, int, int]
    spp: int
    chart_spp: int
    seed: int
    max_depth: int
    seconds: dict[str, Any] = field(default_factory=dict)


def measure_chart(chart_image: ArrayLike, chart_window_px: Sequence[int], patch_boxes_px: ArrayLike,
                  inset: float = 0.25) -> NDArray[np.float64]:
    """Patch means (n, 3) of a rendered chart window, its full-frame patch boxes shifted into it."""
    from grasspixel.measure.window import patch_means

    boxes = np.asarray(patch_boxes_px, dtype=float).reshape(-1, 4).copy()
    boxes[:, [0, 2]] -= chart_window_px[0]
    boxes[:, [1, 3]] -= chart_window_px[1]
    return patch_means(np.asarray(chart_image), boxes, inset=inset)


def reference_chart_rgb(path: Any, environment_name: str, distance_m: float, angle_deg: float,
                        chart: str = "spydercheckr24") -> NDArray[np.float64]:
    """The reference chart means of one viewpoint from a chart table, in the chart's patch order.

    Raises
    ------
    InputError
        When the table has no entry for this environment and viewpoint.
    DataFileError
        When the file is unreadable or its patches are not the chart's (from the table reader).
    """
    from grasspixel.color import get_chart
    from grasspixel.tables import read_chart_table

    patch_ids = tuple(get_chart(chart).patch_ids)
    entries = read_chart_table(path, patch_ids=patch_ids)
    for entry in entries:
        if (entry.environment == environment_name and math.isclose(entry.distance_m, distance_m)
                and math.isclose(entry.angle_deg, angle_deg, abs_tol=1e-9)):
            order = [entry.patch_ids.index(p) for p in patch_ids]
            return np.asarray(entry.rgb, dtype=float)[order]
    available = ", ".join(f"({e.environment}, {e.distance_m:g} m, {e.angle_deg:g} deg)" for e in entries)
    raise InputError(
        f"--chart {path}: no reference chart for ({environment_name}, {distance_m:g} m, "
        f"{angle_deg:g} deg); the table has {available or 'no entries'}"
    )


def _progress(enabled: bool):
    from contextlib import nullcontext

    if not enabled:
        return nullcontext(None)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), transient=False)


def sweep(
    environment: Any,
    viewpoint: Any,
    lengths_mm: Sequence[float] = DEFAULT_LENGTHS_MM,
    materials: Any = None,
    design: Any = None,
    spp: int | None = None,
    quality: str | Quality = "default",
    seed: int = 0,
    max_depth: int | None = None,
    chart: str = "spydercheckr24",
    target_chart_rgb: ArrayLike | None = None,
    correction_method: str = "plantcv",
    renderer: Renderer | None = None,
    progress: bool = False,
    on_length: Callable[[float, NDArray[np.float32]], None] | None = None,
    **scene_options: Any,
) -> SweepResult:
    """Render and measure one viewpoint over the green lengths (Section 4.2).

    Parameters
    ----------
    environment
        An ``Environment`` or a name/path for ``environment_from_name`` ("iso3664", "classroom",
        "park", an HDRI path).
    viewpoint
        A :class:`grasspixel.scene.Viewpoint`.
    lengths_mm
        Green lengths (default 0 to 15 mm every 0.75 mm).
    materials
        :class:`grasspixel.scene.GrassMaterials` (default: the centres of the GA ranges).
    design
        :class:`grasspixel.pixel.GrassPixelDesign` (default: the paper's).
    spp
        Samples per pixel of the pixel windows; None: from ``quality`` and the window size.
    quality
        Preset name or :class:`Quality` (used when ``spp`` is None, and for the path depth).
    seed
        Sampler seed, the same for every length (common random numbers).
    max_depth
        Path depth (default: the quality's, else the materials' ``default_max_depth``).
    chart
        Chart name (``spydercheckr24`` or ``colorchecker-classic``).
    target_chart_rgb
        (n, 3) linear ACEScg target of the correction; None: the datasheet ``reflectance_acescg``.
    correction_method
        A :data:`grasspixel.color.CORRECTION_METHODS` name (``plantcv``, the paper's).
    renderer
        Renderer whose scene cache to use (default: the process-wide one).
    progress
        Show a rich progress bar.
    on_length
        Called as ``on_length(length_mm, window_image)`` after each window render.
    **scene_options
        Passed to ``build_scene`` (``camera``, ``pixel_top_height_m``).

    Returns
    -------
    SweepResult
    """
    from grasspixel.color import fit_correction, get_chart
    from grasspixel.measure.window import image_to_lab
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import GrassMaterials, build_chart_scene, build_scene, environment_from_name
    from grasspixel.tables import ChartMeasurement, LabSeries

    renderer = renderer or default_renderer()
    quality = get_quality(quality)
    design = GrassPixelDesign() if design is None else design
    materials = GrassMaterials() if materials is None else materials
    if max_depth is not None:
        depth = int(max_depth)
    else:
        depth = int(quality.max_depth if quality.max_depth is not None else materials.default_max_depth)
    if isinstance(environment, str):
        environment = environment_from_name(environment)
    lengths = tuple(float(v) for v in lengths_mm)
    if not lengths:
        raise InputError("lengths_mm: at least one length is needed")
    for length in lengths:
        if not (0.0 <= length <= design.max_green_length_mm):
            raise InputError(
                f"lengths_mm: {length!r} is outside [0, {design.max_green_length_mm:g}] mm"
            )
    chart_data = get_chart(chart)
    if target_chart_rgb is None:
        target = np.asarray(chart_data.reflectance_acescg, dtype=float)
    else:
        target = np.asarray(target_chart_rgb, dtype=float)
        if target.shape != (len(chart_data.patch_ids), 3):
            raise InputError(
                f"target_chart_rgb: expected shape ({len(chart_data.patch_ids)}, 3), got {target.shape}"
            )

    # All scenes are built before anything is rendered, so bad input fails before the work.
    started = time.perf_counter()
    chart_scene = build_chart_scene(viewpoint=viewpoint, environment=environment, chart=chart, **scene_options)
    scenes = [
        build_scene(design, length, viewpoint, environment, materials, chart=chart, **scene_options)
        for length in lengths
    ]
    window0 = tuple(int(v) for v in scenes[0].pixel_window_px)
    window_spp = int(spp) if spp is not None else quality.spp_for(window0)
    chart_window = tuple(int(v) for v in chart_scene.chart_window_px)
    patch_boxes = np.asarray(chart_scene.chart_patch_boxes_px, dtype=float)
    c_spp = chart_spp(window_spp, window0, patch_boxes)
    seconds: dict[str, Any] = {"build_scenes": time.perf_counter() - started, "lengths": []}

    windows: list[NDArray[np.float32]] = []
    boxes: list[tuple[int, int, int, int]] = []
    labs = np.zeros((len(lengths), 3))
    with _progress(progress) as bar:
        task = bar.add_task(f"{environment.name} d={viewpoint.distance_m:g} m "
                            f"theta={viewpoint.angle_deg:g} deg", total=len(lengths) + 1) if bar else None
        t0 = time.perf_counter()
        chart_image = renderer.render_window(chart_scene, chart_window, c_spp, seed, depth)
        chart_rgb = measure_chart(chart_image, chart_window, patch_boxes)
        correction = fit_correction(chart_rgb, target, method=correction_method)
        seconds["chart"] = time.perf_counter() - t0
        if bar:
            bar.advance(task)
        for i, (length, scene) in enumerate(zip(lengths, scenes)):
            t0 = time.perf_counter()
            window = tuple(int(v) for v in scene.pixel_window_px)
            image = renderer.render_window(scene, window, window_spp, seed, depth)
            labs[i] = image_to_lab(image, correction)
            windows.append(image)
            boxes.append(window)
            seconds["lengths"].append(time.perf_counter() - t0)
            if on_length is not None:
                on_length(length, image)
            if bar:
                bar.advance(task)
    seconds["total"] = time.perf_counter() - started
    series = LabSeries(environment.name, float(viewpoint.distance_m), float(viewpoint.angle_deg),
                       np.asarray(lengths), labs)
    chart_measurement = ChartMeasurement(environment.name, float(viewpoint.distance_m),
                                         float(viewpoint.angle_deg), tuple(chart_data.patch_ids), chart_rgb)
    return SweepResult(series=series, chart=chart_measurement, correction=correction, windows=windows,
                       window_px=boxes, chart_image=chart_image, chart_window_px=chart_window,
                       spp=window_spp, chart_spp=c_spp, seed=int(seed), max_depth=depth, seconds=seconds)
