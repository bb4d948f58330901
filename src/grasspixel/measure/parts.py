"""The independent renders of one measurement: their seeds, their pooling, the chart's patch crops.

A window is measured from several independent renders of it (its *parts*, one seed each): their
differences give the measured noise, and an estimator (:mod:`grasspixel.measure.estimators`) turns
them into one Lab. The chart is rendered once per viewpoint, as :data:`CHART_PARTS` parts of the
patches' sampled inner parts only (:func:`chart_patch_crops`). Every seed of every part comes from
here, kept apart from each other (:func:`split_seeds`, :func:`top_up_seeds`, :func:`bias_top_up_seeds`),
so a top-up never repeats the samples of another measurement.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.render.service import RenderService

__all__ = [
    "CHART_NOISE_FACTOR",
    "CHART_PARTS",
    "CHART_SHARE",
    "split_seeds",
    "top_up_seeds",
    "bias_top_up_seeds",
    "extra_spp",
    "pooled_parts",
    "patch_windows",
    "chart_patch_crops",
    "render_chart_patch_image",
    "measure_chart",
]

#: Factor on the window's noise constant for the chart's share of the measurement noise (see sweep).
CHART_NOISE_FACTOR = math.sqrt(2.0)
#: The chart patches are rendered as this many independent parts (their mean is the chart).
CHART_PARTS = 4
#: With top-up, the chart is rendered again when its measured share of a length's noise is above this
#: fraction of the target (its variance share is then at most 1/9).
CHART_SHARE = 1.0 / 3.0


def split_seeds(seed: int, count: int = 3) -> tuple[int, ...]:
    """The ``count`` sampler seeds of the independent renders made for one measurement seed.

    Examples
    --------
    >>> split_seeds(0), split_seeds(5)
    ((0, 1, 2), (15, 16, 17))
    """
    return tuple((count * int(seed) + i) % 2**32 for i in range(count))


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


def bias_top_up_seeds(seed: int, count: int) -> tuple[int, ...]:
    """Seeds of the renders a jackknife measurement adds for its bias: its :func:`split_seeds`
    offset by 3 * 2**30, apart from the measurement's own and from the noise's
    :func:`top_up_seeds` (offset by 2**31).

    Examples
    --------
    >>> bias_top_up_seeds(0, 4)
    (3221225472, 3221225473, 3221225474, 3221225475)
    """
    return tuple((value + 3 * 2**30) % 2**32 for value in split_seeds(seed, count))


def extra_spp(spp: int, noise: float, goal: float) -> int:
    """Samples per render to add so that noise falling as 1 / sqrt(spp) reaches ``goal``."""
    return math.ceil(spp * ((noise / goal) ** 2 - 1.0))


def pooled_parts(parts: Sequence[NDArray], spp: int, more: Sequence[NDArray], extra: int) -> list[NDArray]:
    """Renders of ``spp`` samples each pooled with independent renders of ``extra`` samples each."""
    weight = extra / (spp + extra)
    return [(1.0 - weight) * a + weight * b for a, b in zip(parts, more)]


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


def measure_chart(chart_image: ArrayLike, chart_window_px: Sequence[int], patch_boxes_px: ArrayLike,
                  inset: float = 0.25) -> NDArray[np.float64]:
    """Patch means (n, 3) of a rendered chart window, its full-frame patch boxes shifted into it."""
    from grasspixel.measure.window import patch_means

    boxes = np.asarray(patch_boxes_px, dtype=float).reshape(-1, 4).copy()
    boxes[:, [0, 2]] -= chart_window_px[0]
    boxes[:, [1, 3]] -= chart_window_px[1]
    return patch_means(np.asarray(chart_image), boxes, inset=inset)
