"""The measurement math shared by real photographs and renders (Sections 3.3 and 4.2).

The paper measures a grass pixel by colour-correcting the image with the chart, cropping a square
region around the pixel centre and taking the mean RGB of the crop: spatial additive colour mixing,
the colour a distant viewer perceives (Section 3.3). The mean is then converted to L*a*b* with
Eq. (1), Eq. (2) and CIE 1976 L*a*b*. The order matters because the PlantCV correction is
non-linear: correct each pixel, then average, then convert (:func:`image_to_lab`).

A window is a pixel box ``(x0, y0, x1, y1)``: integers, half-open, x along columns and y along rows,
in the coordinates of the image it indexes.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color.correction import ColorCorrection
from grasspixel.color.spaces import acescg_to_lab
from grasspixel.errors import InputError

__all__ = ["Window", "check_window", "window_mean", "inset_box", "patch_means", "image_to_lab"]

Window = tuple[int, int, int, int]


def _check_image(image: ArrayLike) -> NDArray[np.float64]:
    array = np.asarray(image)
    if array.ndim != 3 or array.shape[2] != 3:
        raise InputError(f"image: expected an array of shape (height, width, 3), got {array.shape}")
    return array


def check_window(window: Sequence[float], shape: tuple[int, ...], name: str = "window") -> Window:
    """Validate a pixel box against an image shape and return it as ints.

    Examples
    --------
    >>> check_window((1, 2, 5, 6), (10, 10, 3))
    (1, 2, 5, 6)
    """
    if len(window) != 4:
        raise InputError(f"{name}: expected (x0, y0, x1, y1), got {tuple(window)!r}")
    x0, y0, x1, y1 = (int(round(float(v))) for v in window)
    height, width = shape[:2]
    if not (0 <= x0 < x1 <= width and 0 <= y0 < y1 <= height):
        raise InputError(
            f"{name}: box {(x0, y0, x1, y1)} is empty or outside the image of "
            f"{width} x {height} px; allowed 0 <= x0 < x1 <= {width}, 0 <= y0 < y1 <= {height}"
        )
    return (x0, y0, x1, y1)


def window_mean(image: ArrayLike, window: Sequence[float] | None = None) -> NDArray[np.float64]:
    """Mean colour of a rectangular window (spatial additive colour mixing, Section 3.3).

    Parameters
    ----------
    image
        (h, w, 3) linear image.
    window
        ``(x0, y0, x1, y1)`` half-open pixel box; None for the whole image.

    Returns
    -------
    numpy.ndarray
        Mean RGB, shape (3,), float64.

    Examples
    --------
    >>> img = np.zeros((4, 4, 3)); img[:2, :2] = 1.0
    >>> window_mean(img, (0, 0, 2, 4)).tolist()
    [0.5, 0.5, 0.5]
    """
    array = _check_image(image)
    if window is None:
        return array.reshape(-1, 3).mean(axis=0, dtype=np.float64)
    x0, y0, x1, y1 = check_window(window, array.shape)
    return array[y0:y1, x0:x1].reshape(-1, 3).mean(axis=0, dtype=np.float64)


def inset_box(box: Sequence[float], inset: float) -> tuple[float, float, float, float]:
    """Shrink a box by ``inset`` (a fraction of its width and height) on every side.

    Examples
    --------
    >>> inset_box((0, 0, 10, 20), 0.25)
    (2.5, 5.0, 7.5, 15.0)
    """
    if not 0.0 <= inset < 0.5:
        raise InputError(f"inset: {inset} is not a fraction in [0, 0.5)")
    x0, y0, x1, y1 = (float(v) for v in box)
    dx, dy = (x1 - x0) * inset, (y1 - y0) * inset
    return (x0 + dx, y0 + dy, x1 - dx, y1 - dy)


def patch_means(image: ArrayLike, boxes: ArrayLike, inset: float = 0.25) -> NDArray[np.float64]:
    """Mean colour of each chart patch, sampled inside an inset of its pixel box.

    The inset keeps the sample away from patch edges, where the neighbouring gutter, blur and
    small placement errors would mix in.

    Parameters
    ----------
    image
        (h, w, 3) image.
    boxes
        (n, 4) patch boxes ``(x0, y0, x1, y1)`` in the image's pixel coordinates.
    inset
        Fraction of the box size trimmed from each side.

    Returns
    -------
    numpy.ndarray
        (n, 3) patch means.

    Examples
    --------
    >>> img = np.zeros((10, 20, 3)); img[:, 10:] = 0.5
    >>> patch_means(img, [(0, 0, 10, 10), (10, 0, 20, 10)]).tolist()
    [[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]]
    """
    array = _check_image(image)
    box_array = np.asarray(boxes, dtype=np.float64)
    if box_array.ndim != 2 or box_array.shape[1] != 4:
        raise InputError(f"boxes: expected shape (n, 4), got {box_array.shape}")
    means = np.empty((len(box_array), 3))
    for i, box in enumerate(box_array):
        x0, y0, x1, y1 = inset_box(box, inset)
        inner = (int(np.ceil(x0)), int(np.ceil(y0)), int(np.floor(x1)), int(np.floor(y1)))
        if inner[2] <= inner[0] or inner[3] <= inner[1]:
            # A patch smaller than a few pixels: fall back to its nearest pixel.
            cx, cy = int((x0 + x1) / 2), int((y0 + y1) / 2)
            inner = (cx, cy, cx + 1, cy + 1)
        means[i] = window_mean(array, check_window(inner, array.shape, name=f"boxes[{i}]"))
    return means


def image_to_lab(
    image: ArrayLike,
    correction: ColorCorrection | None = None,
    window: Sequence[float] | None = None,
) -> NDArray[np.float64]:
    """L*a*b* of a window of an ACEScg image, in the paper's order: correct, average, convert.

    Parameters
    ----------
    image
        (h, w, 3) linear ACEScg image (a developed photo or a render).
    correction
        Colour correction applied to every pixel first (None: no correction).
    window
        ``(x0, y0, x1, y1)`` crop; None for the whole image.

    Returns
    -------
    numpy.ndarray
        L*a*b* (D50), shape (3,).

    References
    ----------
    Paper, Section 3.3 (real) and Section 4.2 (CG), Eq. (1) and Eq. (2).

    Examples
    --------
    >>> img = np.full((4, 4, 3), 0.18)
    >>> image_to_lab(img).round(2).tolist()
    [49.5, 0.0, -0.0]
    """
    array = _check_image(image)
    if window is not None:
        x0, y0, x1, y1 = check_window(window, array.shape)
        array = array[y0:y1, x0:x1]
    pixels = np.asarray(array, dtype=np.float64)
    if correction is not None:
        pixels = correction.apply(pixels)
    return acescg_to_lab(window_mean(pixels))
