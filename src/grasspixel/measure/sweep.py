"""The length sweep of one viewpoint: chart once, the pixel window per length, Lab per length.

It renders (the render stage) and measures the renders as photos are measured (this stage), so it
lives in the measure stage, downstream of both ``render`` and ``measure.window``.

This is Section 4.2 of the paper as a function: render the chart and the pixel in linear ACEScg,
correct the render with the chart's 24 patches to the reference chart, crop the window around the
pixel, average (spatial additive colour mixing) and convert to L*a*b* (Eq. 1, Eq. 2).

Where the time goes (docs/architecture.md, "Where speed comes from"):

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
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import InputError
from grasspixel.measure.measurement import (DEFAULT_LENGTHS_MM, MeasurementSettings, SweepResult,
                                            ViewpointMeasurement, split_settings)
from grasspixel.render.service import RenderService

__all__ = [
    "DEFAULT_YELLOW",
    "DEFAULT_GREEN",
    "parse_rgb",
    "reference_chart_rgb",
    "measure_noise_de00",
    "SweepResult",
    "sweep",
]

#: Centres of the paper's GA search ranges (Section 5.1.2): yellow (1, 1, 0), green (0.5, 1, 0.5).
DEFAULT_YELLOW = (1.0, 1.0, 0.0)
DEFAULT_GREEN = (0.5, 1.0, 0.5)

_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"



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






def measure_noise_de00(
    scene: Any,
    window_px: Sequence[int],
    spp: int,
    seeds: tuple[int, int] = (1, 2),
    correction: Any = None,
    max_depth: int = 64,
    service: Any = None,
) -> float:
    """Render ``window_px`` of ``scene`` with two seeds; dE00 between the two window Lab values.

    Parameters
    ----------
    scene
        A scene (:class:`grasspixel.scene.SceneDescription`).
    window_px
        Full-frame window.
    spp
        Samples per pixel of both renders.
    seeds
        The two seeds.
    correction
        A colour correction applied before measuring (None: the uncorrected render).
    service
        The :class:`grasspixel.render.service.RenderService` that renders (None: a new one).
    """
    from grasspixel.color import delta_e00
    from grasspixel.measure.window import image_to_lab

    service = service if service is not None else RenderService()
    labs = [image_to_lab(service.render_window(scene, window_px, spp, seed, max_depth), correction) for seed in seeds]
    return float(delta_e00(labs[0], labs[1]))


def sweep(
    environment: Any,
    viewpoint: Any,
    lengths_mm: Sequence[float] = DEFAULT_LENGTHS_MM,
    materials: Any = None,
    design: Any = None,
    settings: MeasurementSettings | None = None,
    *,
    chart_image_spp: int | None = None,
    progress: bool = False,
    on_length: Callable[[float, NDArray[np.float32]], None] | None = None,
    **options: Any,
) -> SweepResult:
    """Render and measure one viewpoint over the green lengths (Section 4.2).

    A wrapper of :meth:`grasspixel.measure.measurement.ViewpointMeasurement.sweep`, the one
    measurement that ``grasspixel run`` and the calibrator use too.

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
    settings
        :class:`~grasspixel.measure.measurement.MeasurementSettings`; None: built from the
        settings' fields among ``options`` (``spp``, ``quality``, ``seed``, ``max_depth``, ``chart``,
        ``correction_method``, ``estimator``, ``top_up``, ...), whose defaults are the paper's
        measurement: spp chosen by pilot renders for the quality's noise target, the ``plantcv``
        correction and the ``"tiff"`` estimator (clipped to the 16-bit TIFF range as the paper's
        renders were, then corrected per pixel). Giving both is an error.
    chart_image_spp
        spp of the image of the whole chart window in the result (for looking; the patch means come
        from renders of the patches' inner parts): None uses the window spp, 0 renders no image.
    progress
        Show a rich progress bar.
    on_length
        Called as ``on_length(length_mm, window_image)`` after each length.
    **options
        The settings' fields (see ``settings``), else keyword arguments of
        :class:`~grasspixel.measure.measurement.ViewpointMeasurement`: ``target_chart_rgb`` ((n, 3)
        linear ACEScg target of the correction; None: the datasheet ``reflectance_acescg``),
        ``renderer`` (an engine instance whose loaded scenes to share; default: a new engine of
        the settings' ``engine``), ``cache`` (a
        :class:`grasspixel.render.cache.RenderCache` every render goes through; default: memory
        only) and the ``build_scene`` options (``camera``, ``pixel_top_height_m``).

    Every length's noise is measured, not only predicted: each window is rendered as two (three
    for ``"unbiased"``) independent renders whose average is measured and whose per-pixel
    differences give the window's noise (:func:`window_noise_de00`), and the chart patches as
    :data:`CHART_PARTS` parts whose corrections give the chart's share (:func:`chart_noise_de00`);
    ``SweepResult.noise_de00`` holds both and their quadrature sum.

    Returns
    -------
    SweepResult
    """
    settings, measurement_options = split_settings(settings, options)
    measurement = ViewpointMeasurement(environment, viewpoint, settings, design=design, materials=materials,
                                       **measurement_options)
    return measurement.sweep(lengths_mm, progress=progress, on_length=on_length, chart_image_spp=chart_image_spp)

