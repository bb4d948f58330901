"""The paper's crop: a centred square wholly inside the grass pixel as it is seen (Section 3.3).

The paper crops "a square region about the center of the grass pixel" (Section 4.2; "the central
region", Section 3.3) in each photo and render and averages it. Four readings are offered
(:data:`CROP_METHODS`, one function each, :func:`pixel_crop` dispatches):

- ``pixel`` (default): the largest axis-aligned square of whole pixels centred in the pixel *as it is
  seen*: the convex outline of its foundation top and the grass volume above it up to the longest
  green length (:func:`pixel_outline_px`). The green that stands above the yellow tips, whose growth
  is the colour scale, is inside it, and so is what a camera sees over the far yellow tips: the
  frame's top plate behind the pixel (traced: 1 - 13 % of the rays at theta = 0 - 60 deg, up to 26 % at
  theta = 90 deg from 3 m, where the view runs along the slits); never the plate beside it. This is
  the crop on which the twin reproduces the real pixel's Table 4 (docs/rendering.md, "The crop").
- ``top``: the largest centred square wholly inside the projected foundation top (the pixel's footprint
  without its grass); every ray through it hits the pixel (traced at the 12 viewpoints). Seen from
  25 deg the 10 mm yellow blades of the front band fill most of it and the green above the yellow tips
  leaves it from the top, so it sees the first millimetres of the green and not the last: it changes
  colour too early and by too little (measured in docs/rendering.md).
- ``bbox``: the bounding box of the projected foundation top (the twin's first window); at theta = 30
  and 60 deg about half of it is the aluminium plate.
- ``seen``: the bounding box of the pixel as seen (the outline's box); it includes the plate at oblique
  views.

A square is centred on the outline's centre (for a four-cornered outline the intersection of its
diagonals, the projected centre of a planar quadrilateral; otherwise its area centroid) and every
pixel's footprint, all four of its corners, lies inside the outline; ``size`` shrinks it to a fraction
of its side. Renders and photos use the same definitions: renders from the scene's projection, photos
from corners marked in the photo (``pixel_outline`` or ``pixel_corners`` of a session file,
:mod:`.session`).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = ["CROPS", "CROP_METHODS", "DEFAULT_CROP", "MIN_CROP_SIZE", "check_crop_size", "points_in_polygon",
           "centred_square", "convex_outline", "foundation_top_quad_px", "pixel_outline_px",
           "seen_pixel_window_px", "pixel_crop", "trace_window"]


#: Smallest crop size, a fraction of the largest centred square's side. The paper's square is
#: 25 x 25 px at its farthest, most oblique view (booth, 3 m, 60 deg), so a tenth of it is 2 x 2 px,
#: the least a window mean and its noise estimate work with (1e-9 made 1 x 1 px windows that failed
#: after the first renders, issue 25); below it the window sees a few blades, not the pixel's mixed
#: colour. Range of sensible values: 0.1 to 1.
MIN_CROP_SIZE = 0.1


def check_crop_size(size: float, name: str = "crop_size") -> float:
    """A crop size: a fraction in [MIN_CROP_SIZE, 1] of the largest inscribed square's side.

    Examples
    --------
    >>> check_crop_size(0.5)
    0.5
    >>> check_crop_size(1e-9)
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: crop_size: 1e-09 must be a fraction in [0.1, 1] of the largest centred square
    """
    value = float(size)
    if not (math.isfinite(value) and MIN_CROP_SIZE <= value <= 1.0):
        raise InputError(f"{name}: {size!r} must be a fraction in [{MIN_CROP_SIZE:g}, 1] of the largest centred "
                         "square")
    return value


def _convex_polygon(polygon_px: ArrayLike, name: str) -> NDArray[np.float64]:
    polygon = np.asarray(polygon_px, dtype=np.float64)
    if polygon.ndim != 2 or polygon.shape[1] != 2 or len(polygon) < 3 or not np.all(np.isfinite(polygon)):
        raise InputError(f"{name}: expected three or more corners [[x, y], ...], got {np.asarray(polygon_px).tolist()!r}")
    edges = np.roll(polygon, -1, axis=0) - polygon
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    if not (np.all(turns > 0) or np.all(turns < 0)):
        raise InputError(f"{name}: the corners {polygon.tolist()} do not form a convex polygon in order")
    return polygon


def convex_outline(points_px: ArrayLike) -> NDArray[np.float64]:
    """The convex hull of points (n, 2), its corners in order around it (scipy's Qhull).

    Examples
    --------
    >>> convex_outline([[0, 0], [2, 0], [1, 1], [2, 2], [0, 2]]).tolist()
    [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]
    """
    from scipy.spatial import ConvexHull

    points = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    hull = ConvexHull(points)
    corners = points[hull.vertices]  # counter-clockwise in a y-up frame
    start = int(np.lexsort((corners[:, 0], corners[:, 1]))[0])  # the lowest y, then lowest x first
    return np.roll(corners, -start, axis=0)


def points_in_polygon(points_px: ArrayLike, polygon_px: ArrayLike) -> NDArray[np.bool_]:
    """Whether each point (n, 2) lies inside (or on) the convex polygon ``polygon_px`` (m, 2), in order.

    Examples
    --------
    >>> points_in_polygon([[1, 1], [3, 1]], [[0, 0], [2, 0], [2, 2], [0, 2]]).tolist()
    [True, False]
    """
    quad = np.asarray(polygon_px, dtype=np.float64)
    points = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    edges = np.roll(quad, -1, axis=0) - quad
    rel = points[:, None, :] - quad[None, :, :]
    cross = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]
    orientation = np.sign(edges[0, 0] * edges[1, 1] - edges[0, 1] * edges[1, 0])
    return np.all(cross * orientation >= -1e-9, axis=1)


def _outline_centre(polygon: NDArray[np.float64]) -> NDArray[np.float64]:
    """A quadrilateral's diagonals' intersection (the projection of a planar quadrilateral's centre);
    another polygon's area centroid."""
    if len(polygon) != 4:
        x, y = polygon[:, 0], polygon[:, 1]
        cross = x * np.roll(y, -1) - np.roll(x, -1) * y
        area = cross.sum() / 2.0
        if abs(area) < 1e-12:
            return polygon.mean(axis=0)
        return np.array([((x + np.roll(x, -1)) * cross).sum(), ((y + np.roll(y, -1)) * cross).sum()]) / (6.0 * area)
    quad = polygon
    p, r = quad[0], quad[2] - quad[0]
    q, s = quad[1], quad[3] - quad[1]
    denominator = r[0] * s[1] - r[1] * s[0]
    if abs(denominator) < 1e-12:
        return quad.mean(axis=0)
    t = ((q[0] - p[0]) * s[1] - (q[1] - p[1]) * s[0]) / denominator
    return p + t * r


def centred_square(quad_px: ArrayLike, size: float = 1.0, name: str = "pixel corners") -> tuple[int, int, int, int]:
    """The largest axis-aligned square of whole pixels centred in a convex polygon, wholly inside it.

    Parameters
    ----------
    quad_px
        The corners (three or more, in order around it) of the outline: the projected foundation
        top (four corners) or the pixel as seen (:func:`pixel_outline_px`), (n, 2) px, x right and
        y down; pixel ``(i, j)`` covers ``[i, i + 1] x [j, j + 1]``.
    size
        Fraction in (0, 1] of the largest such square's side (rounded down, at least 1 px).
    name
        Name of the input in error messages.

    Returns
    -------
    tuple of int
        The half-open window ``(x0, y0, x1, y1)``, square, centred on the outline's centre (a
        quadrilateral's diagonals' intersection, else the area centroid) to within half a pixel.

    Examples
    --------
    >>> centred_square([[0, 0], [10, 0], [10, 10], [0, 10]])
    (0, 0, 10, 10)
    >>> centred_square([[5, 0], [10, 5], [5, 10], [0, 5]])  # a diamond: whole pixels, (8, 8) is outside
    (3, 3, 7, 7)
    >>> centred_square([[0, 0], [10, 0], [10, 10], [0, 10]], size=0.5)
    (3, 3, 8, 8)
    """
    quad = _convex_polygon(quad_px, name)
    fraction = check_crop_size(size)
    centre = _outline_centre(quad)
    extent = quad.max(axis=0) - quad.min(axis=0)

    def window(side: int) -> tuple[int, int, int, int]:
        x0 = int(math.floor(centre[0] - side / 2.0 + 0.5))
        y0 = int(math.floor(centre[1] - side / 2.0 + 0.5))
        return (x0, y0, x0 + side, y0 + side)

    def fits(side: int) -> bool:
        x0, y0, x1, y1 = window(side)
        return bool(np.all(points_in_polygon([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], quad)))

    largest = 0
    for side in range(int(math.floor(float(extent.min()))), 0, -1):
        if fits(side):
            largest = side
            break
    if largest == 0:
        raise InputError(f"{name}: the outline {quad.round(2).tolist()} holds no whole pixel at its centre")
    return window(max(1, int(math.floor(fraction * largest + 1e-9))))


def foundation_top_quad_px(scene: Any) -> NDArray[np.float64]:
    """The projected corners (4, 2) of a pixel scene's foundation top, full-frame px, in order."""
    if getattr(scene, "design", None) is None:
        raise InputError("scene: has no grass pixel (a chart-only scene has no foundation top)")
    return scene.camera.project(scene.foundation_top_corners_m(), scene.viewpoint, scene.target_m)


def _pixel_volume_corners(scene: Any, height_mm: float | None) -> NDArray[np.float64]:
    """The eight world corners (m) of the foundation top and the grass volume above it."""
    height = scene.design.max_green_length_mm if height_mm is None else float(height_mm)
    top = scene.foundation_top_corners_m()
    return np.concatenate([top, top + [0.0, 0.0, height * 1e-3]])


def pixel_outline_px(scene: Any, height_mm: float | None = None) -> NDArray[np.float64]:
    """The convex outline (m, 2) of the pixel as it is seen, full-frame px, corners in order: the
    projection of its foundation top and the grass volume above it up to ``height_mm`` (default:
    the design's longest green length), i.e. the yellow grass and the green grass at any length.

    The volume is convex, so a camera ray through the outline's inside passes through it.
    """
    if getattr(scene, "design", None) is None:
        raise InputError("scene: has no grass pixel (a chart-only scene has no outline)")
    corners = _pixel_volume_corners(scene, height_mm)
    return convex_outline(scene.camera.project(corners, scene.viewpoint, scene.target_m))


def seen_pixel_window_px(scene: Any, height_mm: float | None = None) -> tuple[int, int, int, int]:
    """The full-frame box around the pixel as it is seen (:func:`pixel_outline_px`'s bounding box).

    The foundation top's box bounds the projected top only; seen from 25 deg (3 m) the 10 mm yellow
    blades of the front band fill three quarters of it and the green that stands above the yellow
    tips leaves it from the top, so the last millimetres of green change nothing there
    (docs/pixel.md, "What the camera sees").
    """
    from grasspixel.scene.camera import bounding_window

    return bounding_window(pixel_outline_px(scene, height_mm), scene.camera, "pixel as seen")


def crop_pixel(scene: Any, size: float = 1.0) -> tuple[int, int, int, int]:
    """The largest centred square inside the pixel as it is seen (:func:`pixel_outline_px`)."""
    return centred_square(pixel_outline_px(scene), size, name="pixel as seen")


def crop_top(scene: Any, size: float = 1.0) -> tuple[int, int, int, int]:
    """The largest centred square inside the projected foundation top."""
    return centred_square(foundation_top_quad_px(scene), size, name="foundation top")


def crop_bbox(scene: Any, size: float = 1.0) -> tuple[int, int, int, int]:
    """The bounding box of the projected foundation top (``size`` is not used: a box, not a square)."""
    return tuple(int(v) for v in scene.pixel_window_px)  # type: ignore[return-value]


def crop_seen(scene: Any, size: float = 1.0) -> tuple[int, int, int, int]:
    """The bounding box of the pixel as it is seen (``size`` is not used)."""
    return seen_pixel_window_px(scene)


#: The crop definitions by name (the module's docstring says what each is and why ``pixel`` is the default).
CROP_METHODS: dict[str, Callable[[Any, float], tuple[int, int, int, int]]] = {
    "pixel": crop_pixel, "top": crop_top, "bbox": crop_bbox, "seen": crop_seen,
}
#: Their names, the default first.
CROPS = tuple(CROP_METHODS)
#: The default crop: the paper's "square region about the center of the grass pixel".
DEFAULT_CROP = "pixel"


def pixel_crop(scene: Any, crop: str = DEFAULT_CROP, size: float = 1.0) -> tuple[int, int, int, int]:
    """The measured window of a pixel scene (full-frame px, half-open ``(x0, y0, x1, y1)``).

    Parameters
    ----------
    scene
        A pixel scene (:class:`grasspixel.scene.SceneDescription`).
    crop
        A name of :data:`CROP_METHODS`.
    size
        Fraction in (0, 1] of the largest centred square's side (``pixel`` and ``top``).

    Returns
    -------
    tuple of int
        The window.

    References
    ----------
    The paper, Sections 3.3 and 4.2 (the crop of photos and renders).
    """
    if crop not in CROP_METHODS:
        raise InputError(f"crop: {crop!r}; allowed: {', '.join(CROPS)}")
    return CROP_METHODS[crop](scene, check_crop_size(size))


def trace_window(scene: Any, window_px: Sequence[int], rays_per_pixel: int = 4) -> tuple[float, float]:
    """Where the camera rays through a window (``rays_per_pixel`` uniform positions in each pixel)
    go, traced by Mitsuba in the scene itself (not by the crop's projected geometry): the check of
    a crop, and the figures of docs/rendering.md (``bench/crop.py``). Returns the fraction that
    looks into the grass pixel: the first hit is the pixel itself (the yellow part, i.e. its
    foundation and yellow grass, the green grass or a pin; not the aluminium frame and its top
    plate), or lies beyond the foundation top's plane which the ray crossed inside the top (a ray
    down an open slit, which runs through the foundation, to the frame and floor under the pixel);
    and the fraction that hits the frame's top plate *behind* the pixel (outside the foundation's
    footprint, farther from the camera than its centre), seen over the far yellow tips. The rest
    hit something beside or before the pixel.

    Parameters
    ----------
    scene
        A pixel scene (:class:`grasspixel.scene.SceneDescription`).
    window_px
        The full-frame window ``(x0, y0, x1, y1)`` whose rays are traced.
    rays_per_pixel
        Rays per pixel, at uniform random positions in it (a fixed seed: the same figures each call).

    Returns
    -------
    (float, float)
        The fractions of rays into the pixel and onto the plate behind it.

    Examples
    --------
    >>> from grasspixel.pixel import GrassPixelDesign
    >>> from grasspixel.scene import Viewpoint, build_scene, environment_from_name
    >>> scene = build_scene(GrassPixelDesign(), 0.0, Viewpoint(3.0, 0.0), environment_from_name("iso3664"))
    >>> into, behind = trace_window(scene, pixel_crop(scene, "top"), 1)
    >>> into
    1.0
    """
    from grasspixel.render import ensure_mitsuba
    from grasspixel.render.service import RenderService
    from grasspixel.scene import PIXEL_SHAPE_IDS

    mi = ensure_mitsuba()
    mi_scene, sensor, (x0, y0, x1, y1) = RenderService().prepared_mitsuba_scene(scene, window_px)
    width, height = x1 - x0, y1 - y0
    rng = np.random.default_rng(7)
    count = width * height * rays_per_pixel
    columns = np.repeat(np.arange(width * height) % width, rays_per_pixel) + rng.random(count)
    rows = np.repeat(np.arange(width * height) // width, rays_per_pixel) + rng.random(count)
    position = mi.Vector2f(mi.Float((columns / width).astype(np.float32)), mi.Float((rows / height).astype(np.float32)))
    ray, _ = sensor.sample_ray(time=0.0, sample1=0.0, sample2=position, sample3=mi.Point2f(0.5, 0.5))
    hit = mi_scene.ray_intersect(ray)
    on_pixel, on_frame = np.zeros(count, dtype=bool), np.zeros(count, dtype=bool)
    for shape in mi_scene.shapes():
        if shape.id() in (PIXEL_SHAPE_IDS["yellow"], PIXEL_SHAPE_IDS["green"], PIXEL_SHAPE_IDS["pin"]):
            on_pixel |= np.asarray(hit.shape == mi.ShapePtr(shape))
        if shape.id() == PIXEL_SHAPE_IDS["frame"]:
            on_frame |= np.asarray(hit.shape == mi.ShapePtr(shape))
    # Mitsuba's frame: millimetres, origin at the foundation-top centre (scene.assemble.SceneFrame)
    design = scene.design
    half = np.array([design.foundation_width_mm / 2, design.foundation_depth_mm / 2])
    origin = np.stack([np.asarray(ray.o.x), np.asarray(ray.o.y), np.asarray(ray.o.z)], axis=1)
    direction = np.stack([np.asarray(ray.d.x), np.asarray(ray.d.y), np.asarray(ray.d.z)], axis=1)
    to_top = -origin[:, 2] / np.where(direction[:, 2] < 0, direction[:, 2], -1e-30)
    crossing = origin + to_top[:, None] * direction
    through_top = ((direction[:, 2] < 0) & np.all(np.abs(crossing[:, :2]) <= half, axis=1)
                   & (np.asarray(hit.t) > to_top))
    into = np.asarray(hit.is_valid()) & (on_pixel | through_top)
    point = np.stack([np.asarray(hit.p.x), np.asarray(hit.p.y)], axis=1)
    away = -origin[0, :2] / np.linalg.norm(origin[0, :2])  # horizontal, from the camera to the pixel
    behind = on_frame & ~into & np.any(np.abs(point) > half, axis=1) & (point @ away > 0)
    return float(np.mean(into)), float(np.mean(behind))
