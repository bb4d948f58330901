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
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError
from grasspixel.render.service import RenderService
from grasspixel.measure.measurement import (DEFAULT_LENGTHS_MM, ESTIMATORS, TIFF_CLIP, MeasurementSettings,
                                            ViewpointMeasurement, split_settings)
from grasspixel.render.quality import Quality

__all__ = [
    "DEFAULT_LENGTHS_MM",
    "DEFAULT_YELLOW",
    "DEFAULT_GREEN",
    "ESTIMATORS",
    "TIFF_CLIP",
    "corrected_window_lab",
    "split_seeds",
    "top_up_seeds",
    "measure_noise_de00",
    "window_noise_de00",
    "chart_noise_de00",
    "CHART_PARTS",
    "CHART_SHARE",
    "parse_lengths",
    "parse_rgb",
    "SweepResult",
    "measure_chart",
    "patch_windows",
    "chart_patch_crops",
    "MeasurementSettings",
    "ViewpointMeasurement",
    "render_chart_patch_image",
    "reference_chart_rgb",
    "sweep",
]

#: Centres of the paper's GA search ranges (Section 5.1.2): yellow (1, 1, 0), green (0.5, 1, 0.5).
DEFAULT_YELLOW = (1.0, 1.0, 0.0)
DEFAULT_GREEN = (0.5, 1.0, 0.5)

_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"


def parse_lengths(text: str, max_length_mm: float | None = None) -> tuple[float, ...]:
    """Parse ``START:STOP:STEP`` (inclusive of STOP) or a comma list of lengths in mm.

    STEP must divide STOP - START (:func:`grasspixel.validation.lengths_from_range`: ``0:15:0.7``
    is an error, it would stop at 14.7), and every length must obey the length rule
    (:data:`grasspixel.validation.RULES`, bounded above by ``max_length_mm`` when given).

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
    from grasspixel.validation import check_quantity, lengths_from_range

    raw = str(text).strip()
    range_match = re.fullmatch(rf"\s*({_NUMBER})\s*:\s*({_NUMBER})\s*:\s*({_NUMBER})\s*", raw)
    if range_match:
        start, stop, step = (float(v) for v in range_match.groups())
        values = list(lengths_from_range(start, stop, step, "--lengths"))
    elif re.fullmatch(rf"\s*{_NUMBER}(?:\s*,\s*{_NUMBER})*\s*", raw):
        values = [float(v) for v in raw.split(",")]
    else:
        raise InputError(
            f"--lengths: {text!r} is not START:STOP:STEP (for example 0:15:0.75) or a comma list of mm"
        )
    lengths = tuple(sorted(set(values)))
    for length in lengths:
        check_quantity("length_mm", "--lengths", length, high=max_length_mm)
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
        :func:`sweep`): one dict per length with ``window``, ``chart`` and ``total`` (the expected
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


def measure_chart(chart_image: ArrayLike, chart_window_px: Sequence[int], patch_boxes_px: ArrayLike,
                  inset: float = 0.25) -> NDArray[np.float64]:
    """Patch means (n, 3) of a rendered chart window, its full-frame patch boxes shifted into it."""
    from grasspixel.measure.window import patch_means

    boxes = np.asarray(patch_boxes_px, dtype=float).reshape(-1, 4).copy()
    boxes[:, [0, 2]] -= chart_window_px[0]
    boxes[:, [1, 3]] -= chart_window_px[1]
    return patch_means(np.asarray(chart_image), boxes, inset=inset)


def patch_windows(patch_boxes_px: ArrayLike, inset: float = 0.25) -> list[tuple[int, int, int, int]]:
    """Integer full-frame windows of the sampled inner part of each patch box.

    The same pixels :func:`grasspixel.measure.window.patch_means` averages: the box shrunk by
    ``inset`` of its size on every side, rounded inward (a patch of a few pixels falls back to
    its centre pixel).

    Examples
    --------
    >>> patch_windows([[0, 0, 10, 20]])
    [(3, 5, 7, 15)]
    """
    from grasspixel.measure.window import inset_box

    windows = []
    for box in np.asarray(patch_boxes_px, dtype=float).reshape(-1, 4):
        x0, y0, x1, y1 = inset_box(box, inset)
        inner = (int(np.ceil(x0)), int(np.ceil(y0)), int(np.floor(x1)), int(np.floor(y1)))
        if inner[2] <= inner[0] or inner[3] <= inner[1]:
            cx, cy = int((x0 + x1) / 2), int((y0 + y1) / 2)
            inner = (cx, cy, cx + 1, cy + 1)
        windows.append(inner)
    return windows


def chart_patch_crops(chart_scene: Any, inset: float = 0.25) -> list[tuple[tuple[int, int, int, int], tuple[int, int, int, int]]]:
    """(render crop, sampled patch window) of every patch: what the chart measurement renders.

    Only the sampled inner part of each patch is rendered (about 4 % of the card's bounding box at
    1 m). Dr.Jit compiles a kernel per film crop size (the size enters the kernel as a constant), so
    every patch is rendered in a crop of the same size, the largest inner patch, placed over the
    patch and clamped into the frame; only the patch's own pixels are averaged.
    """
    windows = patch_windows(chart_scene.chart_patch_boxes_px, inset)
    width = max(w[2] - w[0] for w in windows)
    height = max(w[3] - w[1] for w in windows)
    _, _, frame_w, frame_h = RenderService.frame_window(chart_scene)
    crops = []
    for x0, y0, x1, y1 in windows:
        cx0 = min(max(0, x0), frame_w - width)
        cy0 = min(max(0, y0), frame_h - height)
        crops.append(((cx0, cy0, cx0 + width, cy0 + height), (x0, y0, x1, y1)))
    return crops


def render_chart_patch_image(chart_scene: Any, render: Callable[[tuple[int, int, int, int]], NDArray[np.float32]],
                             inset: float = 0.25) -> NDArray[np.float32]:
    """The chart window with only the sampled inner part of each patch rendered (zero elsewhere).

    :func:`grasspixel.render.quality.chart_spp` gives a patch mean the window's noise *for the
    pixels that are averaged*, which is often tens of thousands of spp; rendering the whole chart
    window at that spp, as the calibration's chart image did, asked Mitsuba for 2,437,864,008
    samples at (2 m, 30 deg) with the default quality (29,867 spp x 358 x 228 px), 8.5 times the
    samples of the patches' inner parts, and crashed it. The image is for measuring with
    :func:`grasspixel.measure.window.patch_means` at an inset of at least ``inset`` (its pixels
    are exactly those). The crops are those of :func:`chart_patch_crops`; ``render(window_px)``
    renders one full-frame window at the caller's spp and seed (through its cache).
    """
    window = tuple(int(v) for v in chart_scene.chart_window_px)
    image = np.zeros((window[3] - window[1], window[2] - window[0], 3), dtype=np.float32)
    for crop, (x0, y0, x1, y1) in chart_patch_crops(chart_scene, inset):
        tile = render(crop)
        # the patch's own pixels, clipped to the chart window
        px0, py0, px1, py1 = max(x0, window[0]), max(y0, window[1]), min(x1, window[2]), min(y1, window[3])
        if px1 > px0 and py1 > py0:
            image[py0 - window[1]:py1 - window[1], px0 - window[0]:px1 - window[0]] = \
                tile[py0 - crop[1]:py1 - crop[1], px0 - crop[0]:px1 - crop[0]]
    return image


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


#: Factor on the window's noise constant for the chart's share of the measurement noise (see sweep).
CHART_NOISE_FACTOR = math.sqrt(2.0)


def corrected_window_lab(images: Sequence[ArrayLike], correction: Any = None,
                         estimator: str = "tiff", clip: float | None = TIFF_CLIP) -> NDArray[np.float64]:
    """Lab of the colour-corrected mean of a window from independent renders of it.

    The paper corrects every pixel, then averages (Section 4.2; :func:`image_to_lab`). Its PlantCV
    correction is a cubic polynomial per channel, and a Monte Carlo pixel is the true value plus
    noise, so correcting noisy pixels is biased, ``E[x^3] = mu^3 + 3 mu sigma^2 + ...``.
    ``"unbiased"`` estimates the per-pixel correction of the *converged* image without that bias
    from three independent renders ``a, b, c`` of the window (different seeds): ``mu`` by
    ``(a + b + c) / 3``, ``mu^2`` by ``(ab + bc + ca) / 3`` and ``mu^3`` by ``abc`` (products of
    independent estimates are unbiased for the products of their means), per pixel and channel,
    then averaged and multiplied by the correction's coefficients. For the ``linear`` and
    ``affine`` corrections this is the corrected mean of the images. ``"per-pixel"`` is
    :func:`image_to_lab` of the average image (the paper's order; right for converged renders and
    real photos).

    ``"tiff"`` is what the paper measured: its renders were 16-bit TIFFs (Section 5.1.2), so every
    pixel is clipped to [0, :data:`TIFF_CLIP`] (the scene's exposure puts a white diffuser on the
    pixel top at 1.0, as the paper's gray-card exposure did for its camera), corrected per pixel and
    averaged (:func:`image_to_lab`); on a noisy render it drifts with spp (a lamp sample is cut at low
    spp). ``"jackknife"``, the default of :func:`sweep`, removes that drift's 1 / spp term from the
    same samples (:mod:`grasspixel.measure.jackknife`; ``docs/rendering.md``).

    Parameters
    ----------
    images
        One or more (h, w, 3) renders of the same window with different seeds; ``"unbiased"`` with
        the ``plantcv`` correction needs three.
    correction
        A :class:`grasspixel.color.ColorCorrection`, or None for the uncorrected mean.
    estimator
        ``"tiff"`` (default), ``"jackknife"`` (:func:`grasspixel.measure.jackknife.jackknife_window_lab`:
        two or four images, halves of equal spp), ``"unbiased"`` or ``"per-pixel"``.

    Returns
    -------
    numpy.ndarray
        L*a*b* (D50), shape (3,).

    Examples
    --------
    >>> flat = [np.full((2, 2, 3), 0.18)] * 3
    >>> corrected_window_lab(flat).round(2).tolist()
    [49.5, 0.0, -0.0]
    """
    from grasspixel.color import acescg_to_lab
    from grasspixel.measure.jackknife import jackknife_window_lab
    from grasspixel.measure.window import image_to_lab

    if estimator not in ESTIMATORS:
        raise InputError(f"estimator: {estimator!r}; allowed: {', '.join(ESTIMATORS)}")
    if estimator == "jackknife":
        return jackknife_window_lab(images, correction, clip)
    stack = np.stack([np.asarray(img, dtype=np.float64) for img in images])
    mean_image = stack.mean(axis=0)
    if correction is None:
        if estimator == "tiff" and clip is not None:
            mean_image = np.clip(mean_image, 0.0, clip)
        return acescg_to_lab(mean_image.reshape(-1, 3).mean(axis=0))
    if estimator == "per-pixel":
        return image_to_lab(mean_image, correction)
    if estimator == "tiff":
        return image_to_lab(mean_image if clip is None else np.clip(mean_image, 0.0, clip), correction)
    method = getattr(correction, "method", None)
    if method in ("linear", "affine"):
        return acescg_to_lab(correction.apply(mean_image.reshape(-1, 3).mean(axis=0)))
    if method != "plantcv" or getattr(correction, "clip", False):
        raise InputError(
            f"estimator: 'unbiased' supports the plantcv, linear and affine corrections without "
            f"clipping, not {method!r}; use estimator='per-pixel'"
        )
    if len(stack) != 3:
        raise InputError(f"images: the unbiased plantcv estimate needs 3 independent renders, got {len(stack)}")
    a, b, c = (img.reshape(-1, 3) for img in stack)
    terms = np.concatenate([
        (a + b + c) / 3.0,
        (a * b + b * c + c * a) / 3.0,
        a * b * c,
    ], axis=-1).mean(axis=0)
    return acescg_to_lab(terms @ np.asarray(correction.coefficients, dtype=np.float64))


def top_up_seeds(seed: int, count: int = 2) -> tuple[int, ...]:
    """Seeds of the extra renders of a length whose measured noise was above the target.

    Kept apart from every :func:`split_seeds` of seeds below 2**30 (they are offset by 2**31), so a
    top-up never repeats the samples of another measurement.

    Examples
    --------
    >>> top_up_seeds(0)
    (2147483648, 2147483649)
    """
    return tuple((value + 2**31) % 2**32 for value in split_seeds(seed, count))


def window_noise_de00(parts: Sequence[ArrayLike], correction: Any, estimator: str,
                      clip_level: float | None = TIFF_CLIP) -> float:
    """Measured noise of a window Lab from the independent renders it was averaged from.

    :func:`.quality.estimate_noise_de00` of the first two renders (the expected dE00 between the
    Lab of two such renders, from their per-pixel differences), scaled by ``1 / sqrt(len(parts))``:
    the measurement averages all of them, and the noise of an average of ``P`` independent renders
    between two seeds is that of one render over ``sqrt(P)``. NaN for a single render.
    """
    from grasspixel.render.quality import estimate_noise_de00

    if len(parts) < 2:
        return math.nan
    clip = clip_level if estimator == "tiff" else None
    pair = estimate_noise_de00(parts[0], parts[1], correction, clip=clip)
    return float(pair / math.sqrt(len(parts)))


#: The chart patches are rendered as this many independent parts (their mean is the chart).
CHART_PARTS = 4
#: With top-up, the chart is rendered again when its measured share of a length's noise is above this
#: fraction of the target (its variance share is then at most 1/9).
CHART_SHARE = 1.0 / 3.0


def chart_noise_de00(image: ArrayLike, corrections: Sequence[Any], estimator: str,
                     clip_level: float | None = TIFF_CLIP) -> float:
    """Measured share of the chart's noise in a window Lab.

    ``corrections`` are fitted to ``P`` independent parts of the chart render (:data:`CHART_PARTS`):
    the window measured through any two differs only by the chart's noise, ``sqrt(2)`` times that
    of one part, and the sweep's chart (all parts together) has ``1 / P`` of one part's variance, so
    the expected dE00 between two sweeps with other seeds is the mean pairwise dE00 over
    ``sqrt(P)``. A rough figure (``P (P - 1) / 2`` correlated pairs).
    """
    from itertools import combinations

    from grasspixel.color import delta_e00

    # one image: the unbiased products and the jackknife need parts; their chart share is the tiff's
    single = {"unbiased": "per-pixel", "jackknife": "tiff"}.get(estimator, estimator)
    labs = [corrected_window_lab([image], c, single, clip_level) for c in corrections]
    pairs = [float(delta_e00(a, b)) for a, b in combinations(labs, 2)]
    return float(np.mean(pairs)) / math.sqrt(len(labs))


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


def _extra_spp(spp: int, noise: float, goal: float) -> int:
    """Samples per render to add so that noise falling as 1 / sqrt(spp) reaches ``goal``."""
    return math.ceil(spp * ((noise / goal) ** 2 - 1.0))


def _pooled(parts: Sequence[NDArray], spp: int, more: Sequence[NDArray], extra: int) -> list[NDArray]:
    """Renders of ``spp`` samples each pooled with independent renders of ``extra`` samples each."""
    weight = extra / (spp + extra)
    return [(1.0 - weight) * a + weight * b for a, b in zip(parts, more)]


def split_seeds(seed: int, count: int = 3) -> tuple[int, ...]:
    """The ``count`` sampler seeds of the independent renders made for one measurement seed.

    Examples
    --------
    >>> split_seeds(0), split_seeds(5)
    ((0, 1, 2), (15, 16, 17))
    """
    return tuple((count * int(seed) + i) % 2**32 for i in range(count))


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

