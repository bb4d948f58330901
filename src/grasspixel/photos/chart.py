"""Colour-checker patches in a photograph: rectification, sampling, flags and exposure (Section 3.3).

The paper places a colour checker beside the grass pixel and corrects every photograph with its 24
patches (Section 3.3, drift correction to the 0 mm photo) and every render to the real chart
(Section 4.2). Renders know their patch boxes; in a photograph the user gives the chart's position
as four points and this module does the rest:

1. **Corners.** ``corners`` are the *outer corners of the four corner patches* (not of the card):
   top-left, top-right, bottom-right, bottom-left, with the chart's first row at the top, as
   ``(x, y)`` image coordinates in pixels. Coordinates are continuous: pixel (column c, row r)
   covers ``[c, c + 1) x [r, r + 1)``, the same convention as the half-open windows of
   :mod:`grasspixel.measure.window`. :func:`check_corners` refuses corners outside the image, in
   the wrong order (anticlockwise, self-intersecting) or with the first row not on top.
2. **Homography.** :func:`homography_from_points` solves the direct linear transform (DLT) with
   Hartley normalisation from the chart's printed patch-grid corners (mm, :class:`Chart`
   geometry) to the four image points. Perspective is therefore exact: a chart seen at an angle
   is sampled where its patches really are.
3. **Sampling.** Every pixel whose centre maps (through the inverse homography) inside the inner
   part of a patch is sampled; ``inset`` (default 0.25, as :func:`~grasspixel.measure.window.patch_means`)
   is the fraction of the patch edge trimmed from each side, which keeps the sample away from the
   gutters, blur and small annotation errors. ``means`` and ``spread`` (standard deviation) per
   patch and channel follow.
4. **Flags** (per patch, a tuple of words; an empty tuple means usable):

   - ``"clipped"``: more than ``clipped_fraction`` (1 %) of the sampled pixels have a channel at or
     above ``clip_level`` (0.98 of full scale, the top of a 16-bit or 8-bit encoding). A clipped
     patch has lost its colour; float renders with no ceiling can pass ``clip_level=np.inf``.
   - ``"dark"``: the patch luminance (ACEScg Y, Eq. 1) is below ``dark_level`` (0.005 of full
     scale, about 5 stops under an 18 % gray card placed mid-range), where noise and black-level
     errors dominate.
   - ``"nonuniform"``: light varies across the patch (a shadow edge, glare, a fold). The sample is
     split into 3 x 3 cells in chart coordinates; the flag is raised when the range of the cell
     mean luminances exceeds ``nonuniform_threshold`` (12 %) of the patch luminance (the luminance
     in the denominator is floored at ``dark_level`` so noise in dark patches does not trip it).
     Photon and JPEG noise average out in cell means, so the test answers to light gradients, not
     to noise, which a plain relative standard deviation would also count. In the test photograph
     (daylight, a hand's shadow over the top-left corner of the card) the two shadowed patches
     score 1.8 and 0.18 and the 22 evenly lit ones at most 0.09.

   Flagged patches can be left out of a colour-correction fit (``exclude=patches.flagged``).
5. **Exposure** (:func:`exposure_check`): the paper sets the exposure so that an 18 % gray card
   sits in the middle of the luminance distribution. The chart's middle gray (the neutral patch
   whose datasheet L* is nearest 50: SpyderCheckr "60% Gray", ColorChecker "neutral 5") is compared
   with where that exposure puts it, its datasheet luminance (0.18 for an 18 % card, L* = 50, the
   middle of a gamma-encoded histogram). The offset in stops is reported; below
   ``under_ev`` (-1.5 EV) the photo is "under-exposed" (the dark patches sink into noise), above
   ``over_ev`` (+0.5 EV) "over-exposed" (the card white, five times the gray, clips).

:func:`correction_figures` gives in-sample and leave-one-patch-out colour differences of every
colour-correction method, the honest measure of how well a correction generalises from 24 patches.

References
----------
Paper, Sections 3.3 and 4.2. R. Hartley, A. Zisserman, *Multiple View Geometry in Computer Vision*,
2nd ed. (2004), Section 4.1 (DLT) and 4.4 (normalisation).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color import (
    CORRECTION_METHODS,
    MATRIX_ACESCG_TO_XYZ,
    Chart,
    acescg_to_lab,
    delta_e00,
    fit_correction,
    get_chart,
)
from grasspixel.errors import InputError

__all__ = [
    "ChartPatches",
    "ExposureReport",
    "CorrectionFigures",
    "PATCH_FLAGS",
    "chart_patches",
    "check_corners",
    "homography_from_points",
    "apply_homography",
    "chart_homography",
    "grid_corners_mm",
    "middle_gray_index",
    "exposure_check",
    "gray_card_exposure",
    "correction_figures",
]

#: Words a patch can be flagged with, and what they mean.
PATCH_FLAGS = {
    "clipped": "a channel at the top of the range in too many pixels",
    "dark": "luminance too low to measure reliably",
    "nonuniform": "light varies across the patch (shadow, glare)",
}

_LUMINANCE = MATRIX_ACESCG_TO_XYZ[1]
# Cells per side of the uniformity test: 3 x 3 catches a shadow across one corner of the sample,
# which 2 x 2 quadrants dilute; each cell still averages enough pixels to beat sensor/JPEG noise.
_CELLS = 3


def homography_from_points(source: ArrayLike, target: ArrayLike) -> NDArray[np.float64]:
    """The 3 x 3 homography ``H`` with ``target ~ H @ [source, 1]`` (normalised DLT).

    Parameters
    ----------
    source, target
        (n, 2) corresponding points, n >= 4, no three of the first four collinear.

    Returns
    -------
    numpy.ndarray
        (3, 3), scaled so that ``H[2, 2] == 1``.

    References
    ----------
    Hartley and Zisserman (2004), Algorithm 4.2.

    Examples
    --------
    >>> square = [(0, 0), (1, 0), (1, 1), (0, 1)]
    >>> H = homography_from_points(square, [(10, 20), (30, 20), (30, 60), (10, 60)])
    >>> apply_homography(H, [(0.5, 0.5)]).round(6).tolist()
    [[20.0, 40.0]]
    """
    src = np.asarray(source, dtype=np.float64)
    dst = np.asarray(target, dtype=np.float64)
    if src.ndim != 2 or src.shape[1] != 2 or src.shape != dst.shape or len(src) < 4:
        raise InputError(
            f"source, target: expected two (n, 2) point arrays of the same shape with n >= 4, got "
            f"{src.shape} and {dst.shape}"
        )

    def normaliser(points: NDArray[np.float64]) -> NDArray[np.float64]:
        # Centre on the centroid and scale to a mean distance of sqrt(2): conditions the DLT.
        centre = points.mean(axis=0)
        scale = np.sqrt(2.0) / max(np.mean(np.linalg.norm(points - centre, axis=1)), 1e-300)
        return np.array([[scale, 0, -scale * centre[0]], [0, scale, -scale * centre[1]], [0, 0, 1]])

    t_src, t_dst = normaliser(src), normaliser(dst)
    s = (np.c_[src, np.ones(len(src))] @ t_src.T)[:, :2]
    d = (np.c_[dst, np.ones(len(dst))] @ t_dst.T)[:, :2]
    rows = []
    for (x, y), (u, v) in zip(s, d):
        rows.append([-x, -y, -1, 0, 0, 0, u * x, u * y, u])
        rows.append([0, 0, 0, -x, -y, -1, v * x, v * y, v])
    _, singular, vt = np.linalg.svd(np.asarray(rows))
    if singular[-2] < 1e-10 * singular[0]:
        raise InputError("corners: the points are degenerate (three on a line); no homography exists")
    h_norm = vt[-1].reshape(3, 3)
    h = np.linalg.inv(t_dst) @ h_norm @ t_src
    return h / h[2, 2]


def apply_homography(h: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """Map points (..., 2) through the homography ``h`` (3, 3).

    Examples
    --------
    >>> apply_homography(np.eye(3), [[1.0, 2.0]]).tolist()
    [[1.0, 2.0]]
    """
    matrix = np.asarray(h, dtype=np.float64)
    pts = np.asarray(points, dtype=np.float64)
    mapped = pts @ matrix[:, :2].T + matrix[:, 2]
    return mapped[..., :2] / mapped[..., 2:3]


def grid_corners_mm(chart: Chart) -> NDArray[np.float64]:
    """Outer corners of the four corner patches in card mm: TL, TR, BR, BL, shape (4, 2).

    Examples
    --------
    >>> grid_corners_mm(get_chart("spydercheckr24")).tolist()
    [[8.0, 8.0], [189.0, 8.0], [189.0, 127.0], [8.0, 127.0]]
    """
    rects = np.array([chart.patch_rect_mm(i) for i in range(chart.patch_count)])
    x0, y0 = rects[:, 0].min(), rects[:, 1].min()
    x1, y1 = rects[:, 2].max(), rects[:, 3].max()
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def check_corners(corners: ArrayLike, image_shape: Sequence[int] | None = None) -> NDArray[np.float64]:
    """Validate four chart corners (TL, TR, BR, BL) in image pixels and return them as (4, 2).

    Raises :class:`~grasspixel.errors.InputError` when the corners are not four finite (x, y)
    points, lie outside the image, run anticlockwise, cross (self-intersecting order), make a
    concave or degenerate quadrilateral, or put the chart's first row below its last.

    Examples
    --------
    >>> check_corners([(10, 10), (90, 12), (88, 60), (12, 58)], (100, 100, 3)).shape
    (4, 2)
    >>> check_corners([(10, 10), (12, 58), (88, 60), (90, 12)])
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: corners: [(10, 10), (12, 58), (88, 60), (90, 12)] run anticlockwise on the image; give them as top-left, top-right, bottom-right, bottom-left (clockwise as seen in the photo)
    """
    try:
        points = np.asarray(corners, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(
            f"corners: {corners!r} is not four (x, y) points; expected [[x, y], [x, y], [x, y], "
            "[x, y]] for top-left, top-right, bottom-right, bottom-left"
        ) from None
    if points.shape != (4, 2) or not np.all(np.isfinite(points)):
        raise InputError(
            f"corners: expected four finite (x, y) points (top-left, top-right, bottom-right, "
            f"bottom-left), got an array of shape {points.shape}"
        )
    text = "[" + ", ".join(f"({_num(x)}, {_num(y)})" for x, y in points) + "]"
    if image_shape is not None:
        height, width = int(image_shape[0]), int(image_shape[1])
        outside = [
            i for i, (x, y) in enumerate(points) if not (0 <= x <= width and 0 <= y <= height)
        ]
        if outside:
            names = ", ".join(_CORNER_NAMES[i] for i in outside)
            raise InputError(
                f"corners: {text} has {names} outside the image of {width} x {height} px; "
                f"allowed 0 <= x <= {width}, 0 <= y <= {height}"
            )
    edges = np.roll(points, -1, axis=0) - points
    # z of the cross product of consecutive edges; with y pointing down, clockwise on screen is > 0.
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    area = 0.5 * np.sum(points[:, 0] * np.roll(points[:, 1], -1) - np.roll(points[:, 0], -1) * points[:, 1])
    if np.min(np.linalg.norm(edges, axis=1)) < 2.0 or abs(area) < 16.0:
        raise InputError(f"corners: {text} make a degenerate quadrilateral (a side under 2 px)")
    if np.all(turns < 0):
        raise InputError(
            f"corners: {text} run anticlockwise on the image; give them as top-left, top-right, "
            "bottom-right, bottom-left (clockwise as seen in the photo)"
        )
    if not np.all(turns > 0):
        raise InputError(
            f"corners: {text} do not form a convex quadrilateral in the order top-left, top-right, "
            "bottom-right, bottom-left (two sides cross or a corner is misplaced)"
        )
    up = (points[0] + points[1]) / 2 - (points[3] + points[2]) / 2
    if not up[1] < -abs(up[0]) * np.tan(np.radians(30.0)):
        raise InputError(
            f"corners: {text} put the chart's first row (top-left, top-right) below or beside its "
            "last row; give the corners with the first row at the top (rotate the photo if the "
            "chart is upside down or on its side)"
        )
    return points


_CORNER_NAMES = ("top-left", "top-right", "bottom-right", "bottom-left")


def _num(value: float) -> str:
    return f"{value:g}"


def chart_homography(chart: Chart, corners: ArrayLike) -> NDArray[np.float64]:
    """Homography from card mm (x right, y down, from the card's top-left) to image pixels."""
    return homography_from_points(grid_corners_mm(chart), np.asarray(corners, dtype=np.float64))


@dataclass(frozen=True, eq=False)
class ChartPatches:
    """The measured patches of one chart in one image.

    Attributes
    ----------
    chart
        The :class:`~grasspixel.color.Chart` (patch order, ids, datasheet values).
    corners_px
        The four corners used (TL, TR, BR, BL), (4, 2).
    homography
        (3, 3) map from card mm to image pixels.
    means
        (24, 3) mean colour of each patch's sample, in the image's units and colour space.
    spread
        (24, 3) standard deviation of the sampled pixels per channel.
    flags
        Per patch, a tuple of words from :data:`PATCH_FLAGS` (empty: usable).
    sample_polygons_px
        (24, 4, 2) the sampled (inset) area of each patch in image pixels, for drawing.
    patch_polygons_px
        (24, 4, 2) the full printed patch outline in image pixels.
    sample_counts
        (24,) number of pixels sampled per patch.
    luminance
        (24,) ACEScg luminance (Eq. 1 Y) of each patch mean.
    nonuniformity
        (24,) range of the 3 x 3 cell mean luminances over the patch luminance.
    clipped_fraction
        (24,) fraction of sampled pixels with a channel at or above the clip level.
    inset
        The inset used.
    """

    chart: Chart
    corners_px: NDArray[np.float64]
    homography: NDArray[np.float64]
    means: NDArray[np.float64]
    spread: NDArray[np.float64]
    flags: tuple[tuple[str, ...], ...]
    sample_polygons_px: NDArray[np.float64]
    patch_polygons_px: NDArray[np.float64]
    sample_counts: NDArray[np.int64]
    luminance: NDArray[np.float64]
    nonuniformity: NDArray[np.float64]
    clipped_fraction: NDArray[np.float64]
    inset: float

    @property
    def patch_ids(self) -> tuple[str, ...]:
        """Patch ids in the chart's order."""
        return self.chart.patch_ids

    @property
    def flagged(self) -> NDArray[np.bool_]:
        """Boolean mask of patches carrying any flag (pass as ``exclude`` to a correction fit)."""
        return np.array([bool(f) for f in self.flags])

    def flagged_ids(self) -> dict[str, tuple[str, ...]]:
        """``{patch_id: flags}`` for the flagged patches only.

        Examples
        --------
        >>> img = np.full((60, 90, 3), 0.2, dtype=np.float32)
        >>> chart_patches(img, [(5, 5), (85, 5), (85, 55), (5, 55)]).flagged_ids()
        {}
        """
        return {pid: f for pid, f in zip(self.chart.patch_ids, self.flags) if f}


def chart_patches(
    image: ArrayLike,
    corners: ArrayLike,
    chart: str | Chart = "spydercheckr24",
    inset: float = 0.25,
    clip_level: float = 0.98,
    clipped_fraction: float = 0.01,
    dark_level: float = 0.005,
    nonuniform_threshold: float = 0.12,
) -> ChartPatches:
    """Measure the patches of a colour checker given by its four corner points.

    Parameters
    ----------
    image
        (h, w, 3) linear image (ACEScg for the luminance-based flags to be exact).
    corners
        Outer corners of the four corner patches (not of the card) as (x, y) pixels: top-left,
        top-right, bottom-right, bottom-left, with the chart's first row at the top.
    chart
        ``"spydercheckr24"`` (the paper's), ``"colorchecker-classic"`` or a
        :class:`~grasspixel.color.Chart`.
    inset
        Fraction of each patch edge trimmed from every side before sampling, in [0, 0.5).
    clip_level, clipped_fraction
        A patch is ``"clipped"`` when more than ``clipped_fraction`` of its samples have a channel
        >= ``clip_level``.
    dark_level
        A patch is ``"dark"`` when its luminance is below this.
    nonuniform_threshold
        A patch is ``"nonuniform"`` when its 3 x 3 cell luminances span more than this fraction
        of its luminance.

    Returns
    -------
    ChartPatches

    References
    ----------
    Paper, Section 3.3 (the chart beside the pixel; correction to the 0 mm photo's chart).

    Examples
    --------
    A synthetic chart: every patch filled with its reference colour, seen straight on.

    >>> from grasspixel.color import get_chart
    >>> chart = get_chart("spydercheckr24")
    >>> image = np.zeros((135, 197, 3), dtype=np.float32)
    >>> for i in range(24):
    ...     x0, y0, x1, y1 = (int(v) for v in chart.patch_rect_mm(i))
    ...     image[y0:y1, x0:x1] = chart.reflectance_acescg[i]
    >>> patches = chart_patches(image, [(8, 8), (189, 8), (189, 127), (8, 127)])
    >>> float(np.abs(patches.means - chart.reflectance_acescg).max()) < 1e-6
    True
    >>> patches.flags[0], int(patches.sample_counts[0])
    ((), 169)
    """
    array = np.asarray(image)
    if array.ndim != 3 or array.shape[2] != 3:
        raise InputError(f"image: expected an array of shape (height, width, 3), got {array.shape}")
    the_chart = chart if isinstance(chart, Chart) else get_chart(chart)
    if not 0.0 <= float(inset) < 0.5:
        raise InputError(f"inset: {inset} is not a fraction in [0, 0.5)")
    points = check_corners(corners, array.shape)
    h = chart_homography(the_chart, points)
    measured = _measure_patches(array, the_chart, h, inset, clip_level, dark_level)
    flags = tuple(
        tuple(word for word, flagged in (("clipped", measured["clipped_fraction"][i] > clipped_fraction),
                                         ("dark", measured["luminance"][i] < dark_level),
                                         ("nonuniform", measured["nonuniformity"][i] > nonuniform_threshold))
              if flagged)
        for i in range(the_chart.patch_count))
    for array_out in measured.values():
        array_out.setflags(write=False)
    return ChartPatches(chart=the_chart, corners_px=points, homography=h, flags=flags, inset=float(inset), **measured)


def _measure_patches(array: NDArray, chart: Chart, h: NDArray, inset: float, clip_level: float,
                     dark_level: float) -> dict[str, NDArray]:
    """Every patch's samples and statistics, by the :class:`ChartPatches` field they fill."""
    h_inv = np.linalg.inv(h)
    n = chart.patch_count
    means, spread = np.empty((n, 3)), np.empty((n, 3))
    counts = np.empty(n, dtype=np.int64)
    luminance, nonuniformity, clipped = np.empty(n), np.empty(n), np.empty(n)
    samples_px, outlines_px = np.empty((n, 4, 2)), np.empty((n, 4, 2))
    for i in range(n):
        pixels, u_sel, v_sel, samples_px[i], outlines_px[i] = _patch_pixels(array, h, h_inv, chart.patch_rect_mm(i),
                                                                            inset)
        counts[i] = len(pixels)
        means[i] = pixels.mean(axis=0)
        spread[i] = pixels.std(axis=0)
        luminance[i] = float(means[i] @ _LUMINANCE)
        nonuniformity[i] = _cell_range(pixels, u_sel, v_sel) / max(abs(luminance[i]), dark_level)
        clipped[i] = float(np.mean(np.any(pixels >= clip_level, axis=1)))
    return {"means": means, "spread": spread, "sample_polygons_px": samples_px, "patch_polygons_px": outlines_px,
            "sample_counts": counts, "luminance": luminance, "nonuniformity": nonuniformity,
            "clipped_fraction": clipped}


def _patch_pixels(array: NDArray, h: NDArray, h_inv: NDArray, rect_mm: Sequence[float], inset: float) -> tuple:
    """The pixels of one patch's inset sample square (float64), their (u, v) in it, the sample
    polygon and the patch outline in pixels."""
    height, width = array.shape[:2]
    x0, y0, x1, y1 = rect_mm
    dx, dy = (x1 - x0) * inset, (y1 - y0) * inset
    sx0, sy0, sx1, sy1 = x0 + dx, y0 + dy, x1 - dx, y1 - dy
    outline = apply_homography(h, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
    polygon = apply_homography(h, [(sx0, sy0), (sx1, sy0), (sx1, sy1), (sx0, sy1)])
    c0 = max(int(np.floor(polygon[:, 0].min())), 0)
    c1 = min(int(np.ceil(polygon[:, 0].max())), width)
    r0 = max(int(np.floor(polygon[:, 1].min())), 0)
    r1 = min(int(np.ceil(polygon[:, 1].max())), height)
    cols, rows = np.meshgrid(np.arange(c0, c1), np.arange(r0, r1))
    centres_mm = apply_homography(h_inv, np.stack([cols + 0.5, rows + 0.5], axis=-1))
    u = (centres_mm[..., 0] - sx0) / (sx1 - sx0)
    v = (centres_mm[..., 1] - sy0) / (sy1 - sy0)
    inside = (u >= 0) & (u < 1) & (v >= 0) & (v < 1)
    if not inside.any():
        # A patch smaller than a pixel: sample the pixel under its centre.
        cx, cy = apply_homography(h, [((sx0 + sx1) / 2, (sy0 + sy1) / 2)])[0]
        rows_sel = np.array([min(int(cy), height - 1)])
        cols_sel = np.array([min(int(cx), width - 1)])
        u_sel = v_sel = np.array([0.25])
    else:
        rows_sel, cols_sel = rows[inside], cols[inside]
        u_sel, v_sel = u[inside], v[inside]
    return np.asarray(array[rows_sel, cols_sel], dtype=np.float64), u_sel, v_sel, polygon, outline


def _cell_range(pixels: NDArray, u: NDArray, v: NDArray) -> float:
    """The luminance range over a patch's filled 3 x 3 cells (``u``, ``v``: the pixels' places in it)."""
    pixel_y = pixels @ _LUMINANCE
    cell = np.minimum((u * _CELLS).astype(int), _CELLS - 1) * _CELLS + np.minimum(
        (v * _CELLS).astype(int), _CELLS - 1
    )
    cell_counts = np.bincount(cell, minlength=_CELLS * _CELLS)
    cell_y = np.bincount(cell, weights=pixel_y, minlength=_CELLS * _CELLS)
    filled = cell_counts > 0
    cell_y = cell_y[filled] / cell_counts[filled]
    return float(cell_y.max() - cell_y.min()) if len(cell_y) > 1 else 0.0


def middle_gray_index(chart: Chart) -> int:
    """Index of the chart's middle gray: the neutral patch (chroma < 5) with L* nearest 50.

    Examples
    --------
    >>> from grasspixel.color import get_chart
    >>> chart = get_chart("spydercheckr24")
    >>> chart.patch_names[middle_gray_index(chart)]
    '60% Gray'
    >>> chart = get_chart("colorchecker-classic")
    >>> chart.patch_names[middle_gray_index(chart)]
    'neutral 5 (.70 D)'
    """
    lab = np.asarray(chart.lab)
    chroma = np.hypot(lab[:, 1], lab[:, 2])
    candidates = np.flatnonzero(chroma < 5.0)
    if len(candidates) == 0:
        raise InputError(f"chart: {chart.name} has no neutral patch for an exposure check")
    return int(candidates[np.argmin(np.abs(lab[candidates, 0] - 50.0))])


@dataclass(frozen=True)
class ExposureReport:
    """Where a photo's middle gray lies relative to the exposure the paper asks for.

    Attributes
    ----------
    patch_id, patch_name
        The gray patch measured.
    level
        Its measured luminance (ACEScg Y, image units).
    target_level
        Its luminance when an 18 % card sits mid-range: the patch's datasheet Y (0.18 at L* = 50).
    exposure_ev
        ``log2(level / target_level)``: 0 is the paper's exposure, -1 one stop under.
    status
        ``"ok"``, ``"under-exposed"`` or ``"over-exposed"``.
    message
        One readable line.
    """

    patch_id: str
    patch_name: str
    level: float
    target_level: float
    exposure_ev: float
    status: str
    message: str


def exposure_check(
    patches: ChartPatches, under_ev: float = -1.5, over_ev: float = 0.5
) -> ExposureReport:
    """The 18 % gray-card step of Section 3.3, on the chart's middle gray.

    Parameters
    ----------
    patches
        Measured chart (linear image).
    under_ev, over_ev
        Warn when the gray patch is more than this many stops under / over its mid-range level.
        -1.5 EV leaves the black patch about 60 times under full scale; +0.5 EV puts the card
        white (about 5x the gray) over full scale.

    Returns
    -------
    ExposureReport

    Examples
    --------
    >>> from grasspixel.color import get_chart
    >>> chart = get_chart("spydercheckr24")
    >>> image = np.zeros((135, 197, 3), dtype=np.float32)
    >>> for i in range(24):
    ...     x0, y0, x1, y1 = (int(v) for v in chart.patch_rect_mm(i))
    ...     image[y0:y1, x0:x1] = chart.reflectance_acescg[i] / 4  # two stops under
    >>> report = exposure_check(chart_patches(image, [(8, 8), (189, 8), (189, 127), (8, 127)]))
    >>> report.patch_name, round(report.exposure_ev, 2), report.status
    ('60% Gray', -2.0, 'under-exposed')
    """
    chart = patches.chart
    index = middle_gray_index(chart)
    target = float(np.asarray(chart.reflectance_acescg)[index] @ _LUMINANCE)
    return _exposure_report(
        chart.patch_ids[index], chart.patch_names[index], float(patches.luminance[index]), target,
        under_ev, over_ev,
    )


def _exposure_report(
    patch_id: str, name: str, level: float, target: float, under_ev: float, over_ev: float
) -> ExposureReport:
    if not under_ev < 0.0 < over_ev:
        raise InputError(f"under_ev, over_ev: need under_ev < 0 < over_ev, got {under_ev}, {over_ev}")
    ev = float(np.log2(level / target)) if level > 0 else float("-inf")
    if ev < under_ev:
        status = "under-exposed"
    elif ev > over_ev:
        status = "over-exposed"
    else:
        status = "ok"
    label = f"gray patch {patch_id} ({name})" if patch_id else name
    message = (
        f"{label} at {level:.4f}, {ev:+.2f} EV from mid-range ({target:.4f}): {status}"
        + ("" if status == "ok" else f" (allowed {under_ev:+g} to {over_ev:+g} EV)")
    )
    return ExposureReport(
        patch_id=patch_id, patch_name=name, level=level, target_level=target, exposure_ev=ev,
        status=status, message=message,
    )


def gray_card_exposure(
    image: ArrayLike,
    window: Sequence[int],
    reflectance: float = 0.18,
    under_ev: float = -1.5,
    over_ev: float = 0.5,
) -> ExposureReport:
    """The exposure step of Section 3.3 on a photo of the gray card itself.

    The paper photographs an 18 % gray card from the camera position and sets the exposure so that
    the card sits in the middle of the luminance distribution: a linear level equal to its
    reflectance (0.18, L* = 50). This reports the card's offset from there in stops.

    Parameters
    ----------
    image
        (h, w, 3) linear ACEScg photo of the card.
    window
        ``(x0, y0, x1, y1)`` pixel box on the card.
    reflectance
        The card's reflectance (0.18 for an 18 % card).
    under_ev, over_ev
        Warning thresholds, as :func:`exposure_check`.

    Examples
    --------
    >>> report = gray_card_exposure(np.full((20, 20, 3), 0.09), (5, 5, 15, 15))
    >>> round(report.exposure_ev, 3), report.status
    (-1.0, 'ok')
    """
    from grasspixel.measure.window import window_mean

    if not (np.isfinite(reflectance) and 0.0 < reflectance < 1.0):
        raise InputError(f"reflectance: {reflectance!r} is not a reflectance in (0, 1)")
    level = float(window_mean(image, window) @ _LUMINANCE)
    return _exposure_report("", f"{reflectance:.0%} gray card", level, float(reflectance), under_ev, over_ev)


@dataclass(frozen=True, eq=False)
class CorrectionFigures:
    """In-sample and leave-one-patch-out colour differences of one correction method.

    Attributes
    ----------
    method
        Name in :data:`~grasspixel.color.CORRECTION_METHODS`.
    in_sample_delta_e
        (n,) dE00 of each patch after the fit on all used patches (NaN for excluded patches).
    leave_one_out_delta_e
        (n,) dE00 of each used patch predicted by a fit on the other used patches (NaN for
        excluded patches).
    used
        (n,) mask of the patches the fits used.
    """

    method: str
    in_sample_delta_e: NDArray[np.float64]
    leave_one_out_delta_e: NDArray[np.float64]
    used: NDArray[np.bool_]

    @property
    def in_sample_mean(self) -> float:
        """Mean in-sample dE00 over the used patches."""
        return float(np.nanmean(self.in_sample_delta_e))

    @property
    def in_sample_max(self) -> float:
        """Largest in-sample dE00."""
        return float(np.nanmax(self.in_sample_delta_e))

    @property
    def leave_one_out_mean(self) -> float:
        """Mean leave-one-out dE00 over the used patches."""
        return float(np.nanmean(self.leave_one_out_delta_e))

    @property
    def leave_one_out_max(self) -> float:
        """Largest leave-one-out dE00."""
        return float(np.nanmax(self.leave_one_out_delta_e))

    def summary(self) -> str:
        """One line: method, in-sample and leave-one-out mean and max dE00."""
        return (
            f"{self.method:>16}: in-sample dE00 mean {self.in_sample_mean:.2f} max "
            f"{self.in_sample_max:.2f}; leave-one-out mean {self.leave_one_out_mean:.2f} max "
            f"{self.leave_one_out_max:.2f} ({int(self.used.sum())} patches)"
        )


def correction_figures(
    source_rgb: ArrayLike,
    target_rgb: ArrayLike,
    methods: Iterable[str] | None = None,
    exclude: ArrayLike | None = None,
) -> dict[str, CorrectionFigures]:
    """In-sample and leave-one-patch-out dE00 of colour corrections from ``source`` to ``target``.

    For each method, the in-sample figure fits on every used patch and measures each; the
    leave-one-out figure fits on all used patches but one and predicts that one, for each used
    patch in turn (n fits). The second shows how the correction does on colours it was not fitted
    to, such as the grass; a 9-term fit on 24 patches can look much better in sample than it is.
    Colour differences are CIEDE2000 between target and corrected source, both read as linear
    ACEScg through Eq. (1), Eq. (2) and L*a*b*.

    Parameters
    ----------
    source_rgb, target_rgb
        (n, 3) measured and reference patch colours (linear ACEScg).
    methods
        Correction methods; default every method in :data:`~grasspixel.color.CORRECTION_METHODS`.
    exclude
        Patches left out of every fit (mask or indices), e.g. ``ChartPatches.flagged``.

    Returns
    -------
    dict
        ``{method: CorrectionFigures}``.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> target = rng.uniform(0.03, 0.9, (24, 3))
    >>> figures = correction_figures(target * 0.5, target, methods=["linear"])
    >>> round(figures["linear"].leave_one_out_mean, 6)
    0.0
    """
    source = np.asarray(source_rgb, dtype=np.float64)
    target = np.asarray(target_rgb, dtype=np.float64)
    if source.ndim != 2 or source.shape[1] != 3 or source.shape != target.shape:
        raise InputError(
            f"source_rgb, target_rgb: expected two (n, 3) arrays of the same shape, got "
            f"{source.shape} and {target.shape} (a chart type that does not match the reference's "
            "number of patches?)"
        )
    n = len(source)
    used = np.ones(n, dtype=bool)
    if exclude is not None:
        ex = np.asarray(exclude)
        if ex.dtype == bool:
            if ex.shape != (n,):
                raise InputError(f"exclude: mask of length {ex.size}, expected {n}")
            used &= ~ex
        else:
            used[ex.astype(int)] = False
    target_lab = acescg_to_lab(target)
    results = {}
    for method in CORRECTION_METHODS if methods is None else methods:
        full = fit_correction(source, target, method=method, exclude=~used)
        in_sample = np.full(n, np.nan)
        in_sample[used] = delta_e00(target_lab[used], acescg_to_lab(full.apply(source[used])))
        loo = np.full(n, np.nan)
        for i in np.flatnonzero(used):
            keep = used.copy()
            keep[i] = False
            fit = fit_correction(source, target, method=method, exclude=~keep)
            loo[i] = float(delta_e00(target_lab[i], acescg_to_lab(fit.apply(source[i]))))
        results[method] = CorrectionFigures(
            method=method, in_sample_delta_e=in_sample, leave_one_out_delta_e=loo, used=used
        )
    return results
