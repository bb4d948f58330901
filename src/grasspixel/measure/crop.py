"""The paper's crop: a centred square wholly inside the pixel's foundation top (Section 3.3).

The paper measures "the central region" of the grass pixel in each photo and render. A box that
bounds the projected foundation top is not that: seen from theta = 30 or 60 deg the top projects
to a slanted quadrilateral and its bounding box is only about half foundation (the rest is the
aluminium plate around it). The crop measured here is the largest axis-aligned *square* of whole
pixels centred on the projected centre of the top that lies wholly inside the projected top (every
pixel's footprint, all four of its corners, inside the quadrilateral), optionally shrunk to a
fraction ``size`` of its side. Renders and photos use the same definition: renders from the
scene's projected top (:func:`foundation_top_quad_px`), photos from the four corners of the
foundation top marked in the photo (``pixel_corners`` of a session file, :mod:`.session`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = ["CROPS", "check_crop_size", "points_in_quad", "centred_square", "foundation_top_quad_px",
           "seen_pixel_window_px", "pixel_crop"]

#: Crop definitions: ``square`` (default, the paper's central region read as the foundation top),
#: ``bbox`` (the bounding box of the projected top, the twin's earlier window; it includes the plate
#: at oblique views) or ``seen`` (the box around the pixel as it is seen with its grass:
#: :func:`seen_pixel_window_px`; the paper's "square region about the center of the grass pixel"
#: read as the pixel with its grass, on which the fitted geometry reproduces Table 4, docs/pixel.md).
CROPS = ("square", "bbox", "seen")


def check_crop_size(size: float, name: str = "crop_size") -> float:
    """A crop size: a fraction in (0, 1] of the largest inscribed square's side."""
    value = float(size)
    if not (math.isfinite(value) and 0.0 < value <= 1.0):
        raise InputError(f"{name}: {size!r} must be a fraction in (0, 1] of the largest centred square")
    return value


def _convex_quad(quad_px: ArrayLike, name: str) -> NDArray[np.float64]:
    quad = np.asarray(quad_px, dtype=np.float64)
    if quad.shape != (4, 2) or not np.all(np.isfinite(quad)):
        raise InputError(f"{name}: expected four corners [[x, y], ...], got {np.asarray(quad_px).tolist()!r}")
    edges = np.roll(quad, -1, axis=0) - quad
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    if not (np.all(turns > 0) or np.all(turns < 0)):
        raise InputError(f"{name}: the four corners {quad.tolist()} do not form a convex quadrilateral in order")
    return quad


def points_in_quad(points_px: ArrayLike, quad_px: ArrayLike) -> NDArray[np.bool_]:
    """Whether each point (n, 2) lies inside (or on) the convex quadrilateral ``quad_px`` (4, 2).

    Examples
    --------
    >>> points_in_quad([[1, 1], [3, 1]], [[0, 0], [2, 0], [2, 2], [0, 2]]).tolist()
    [True, False]
    """
    quad = np.asarray(quad_px, dtype=np.float64)
    points = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    edges = np.roll(quad, -1, axis=0) - quad
    rel = points[:, None, :] - quad[None, :, :]
    cross = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]
    orientation = np.sign(edges[0, 0] * edges[1, 1] - edges[0, 1] * edges[1, 0])
    return np.all(cross * orientation >= -1e-9, axis=1)


def _diagonal_centre(quad: NDArray[np.float64]) -> NDArray[np.float64]:
    """Intersection of the diagonals: the projection of a planar quadrilateral's centre."""
    p, r = quad[0], quad[2] - quad[0]
    q, s = quad[1], quad[3] - quad[1]
    denominator = r[0] * s[1] - r[1] * s[0]
    if abs(denominator) < 1e-12:
        return quad.mean(axis=0)
    t = ((q[0] - p[0]) * s[1] - (q[1] - p[1]) * s[0]) / denominator
    return p + t * r


def centred_square(quad_px: ArrayLike, size: float = 1.0, name: str = "pixel corners") -> tuple[int, int, int, int]:
    """The largest axis-aligned square of whole pixels centred in a convex quad, wholly inside it.

    Parameters
    ----------
    quad_px
        The four corners (in order around it) of the projected foundation top, (4, 2) px, x right
        and y down; pixel ``(i, j)`` covers ``[i, i + 1] x [j, j + 1]``.
    size
        Fraction in (0, 1] of the largest such square's side (rounded down, at least 1 px).
    name
        Name of the input in error messages.

    Returns
    -------
    tuple of int
        The half-open window ``(x0, y0, x1, y1)``, square, centred on the intersection of the
        quad's diagonals (the projected centre of the top) to within half a pixel.

    Examples
    --------
    >>> centred_square([[0, 0], [10, 0], [10, 10], [0, 10]])
    (0, 0, 10, 10)
    >>> centred_square([[5, 0], [10, 5], [5, 10], [0, 5]])  # a diamond: whole pixels, (8, 8) is outside
    (3, 3, 7, 7)
    >>> centred_square([[0, 0], [10, 0], [10, 10], [0, 10]], size=0.5)
    (3, 3, 8, 8)
    """
    quad = _convex_quad(quad_px, name)
    fraction = check_crop_size(size)
    centre = _diagonal_centre(quad)
    extent = quad.max(axis=0) - quad.min(axis=0)

    def window(side: int) -> tuple[int, int, int, int]:
        x0 = int(math.floor(centre[0] - side / 2.0 + 0.5))
        y0 = int(math.floor(centre[1] - side / 2.0 + 0.5))
        return (x0, y0, x0 + side, y0 + side)

    def fits(side: int) -> bool:
        x0, y0, x1, y1 = window(side)
        return bool(np.all(points_in_quad([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], quad)))

    largest = 0
    for side in range(int(math.floor(float(extent.min()))), 0, -1):
        if fits(side):
            largest = side
            break
    if largest == 0:
        raise InputError(f"{name}: the quadrilateral {quad.round(2).tolist()} holds no whole pixel at its centre")
    return window(max(1, int(math.floor(fraction * largest + 1e-9))))


def foundation_top_quad_px(scene: Any) -> NDArray[np.float64]:
    """The projected corners (4, 2) of a pixel scene's foundation top, full-frame px, in order."""
    design = getattr(scene, "design", None)
    if design is None:
        raise InputError("scene: has no grass pixel (a chart-only scene has no foundation top)")
    hx, hy = design.foundation_width_mm / 2e3, design.foundation_depth_mm / 2e3
    target = np.asarray(scene.target_m, dtype=float)
    top = np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]]) + target
    return scene.camera.project(top, scene.viewpoint, target)


def seen_pixel_window_px(scene: Any, height_mm: float | None = None) -> tuple[int, int, int, int]:
    """The full-frame box around the pixel as it is seen: its foundation top and everything above
    it up to ``height_mm`` (default: the longest green length), i.e. the yellow grass and the green
    grass at any length.

    The foundation top's box bounds the projected top only; seen from 25 deg (3 m) the 10 mm yellow
    blades of the front band fill three quarters of it and the green that stands above the yellow
    tips leaves it from the top, so the last millimetres of green change nothing there
    (docs/pixel.md, "What the camera sees").
    """
    from grasspixel.scene.camera import bounding_window

    design = scene.design
    height = design.max_green_length_mm if height_mm is None else float(height_mm)
    hx, hy = design.foundation_width_mm / 2e3, design.foundation_depth_mm / 2e3
    top = np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])
    corners = np.concatenate([top, top + [0.0, 0.0, height * 1e-3]]) + scene.target_m
    return bounding_window(scene.camera.project(corners, scene.viewpoint, scene.target_m), scene.camera,
                           "pixel as seen")


def pixel_crop(scene: Any, crop: str = "square", size: float = 1.0) -> tuple[int, int, int, int]:
    """The measured window of a pixel scene (full-frame px) for a crop definition of :data:`CROPS`."""
    if crop not in CROPS:
        raise InputError(f"crop: {crop!r}; allowed: {', '.join(CROPS)}")
    if crop == "bbox":
        return tuple(int(v) for v in scene.pixel_window_px)  # type: ignore[return-value]
    if crop == "seen":
        return seen_pixel_window_px(scene)
    return centred_square(foundation_top_quad_px(scene), size, name="foundation top")

