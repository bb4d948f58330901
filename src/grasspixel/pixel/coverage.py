"""How much the yellow grass hides: plan-view cover and side-view opacity, by ray casting.

The colour of the pixel at a green length is set by what a camera sees of the green grass in the
slits past the yellow blades. These functions measure the yellow blade field itself, with the
blades exactly as :func:`grasspixel.pixel.blades.yellow_section_mm` makes them (the mesh's
``yellow_segments + 1`` polygonal sections of ``yellow_section_vertices`` vertices, interpolated
linearly in height between sections), in pure numpy:

* :func:`yellow_plan_cover`: the share of the foundation top's solid area (outside the slits) that
  a vertical ray from above meets a blade on (the blades' union seen from straight above).
* :func:`yellow_side_opacity`: the share of rays at a given elevation and azimuth that hit a blade
  while they cross ``path_mm`` of the blade field horizontally (the issue's "5 mm band").
* :func:`slit_hidden_share`: the share of the lines of sight from a camera direction to points
  inside a slit at a given height that a yellow blade blocks before they leave the yellow layer:
  how much of a green blade at that height the camera can see, which is what the pixel's colour
  curve over length follows below the yellow tips.

References
----------
Paper, Section 3.2 (yellow grass 10 mm, slits 5.70 mm); Table 4 (the real pixel's colour hardly
changes until the green nears the yellow tips).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import InputError
from grasspixel.pixel.blades import YellowBlades, yellow_section_mm
from grasspixel.pixel.design import GrassPixelDesign

__all__ = [
    "yellow_blade_sections",
    "inside_yellow_blades",
    "yellow_ray_hits",
    "yellow_plan_cover",
    "yellow_side_opacity",
    "slit_hidden_share",
]


def yellow_blade_sections(design: GrassPixelDesign) -> tuple[NDArray[np.float64], YellowBlades]:
    """The yellow blades' sections (n, segments + 1, m, 3) in mm, and the blade parameters."""
    from grasspixel.pixel.build import yellow_part_cached  # cached with the mesh

    _, blades = yellow_part_cached(design)
    return yellow_section_mm(design, blades), blades


def _section_frames(design: GrassPixelDesign, blades: YellowBlades):
    """Per blade and section: centre (n, S+1, 2) and scale (S+1,) of the polygonal section."""
    segments = design.yellow_segments
    fraction = np.arange(segments + 1) / segments
    scale = 1.0 + (design.yellow_tip_scale - 1.0) * fraction
    centre = blades.center_mm[:, None, :] + (fraction**2)[None, :, None] * blades.lean_mm[:, None, :]
    return centre, scale


def inside_yellow_blades(design: GrassPixelDesign, points_mm: NDArray[np.float64],
                         blade_index: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
    """Whether each point (k, 3) lies inside a yellow blade (``blade_index`` (k,): that blade only).

    Between two mesh sections the centre and the size of the section go linearly with height (as
    the mesh's side faces do, up to the split of each quad into two triangles); a section is the
    regular ``yellow_section_vertices``-gon inscribed in the blade's ellipse.
    """
    from grasspixel.pixel.build import yellow_part_cached  # cached with the mesh

    _, blades = yellow_part_cached(design)
    points = np.asarray(points_mm, dtype=float).reshape(-1, 3)
    centre, scale = _section_frames(design, blades)
    height, segments = design.yellow_height_mm, design.yellow_segments
    m = design.yellow_section_vertices
    z = points[:, 2]
    valid = (z >= 0.0) & (z <= height)
    f = np.clip(z / height, 0.0, 1.0) * segments
    k = np.minimum(np.floor(f).astype(int), segments - 1)
    t = f - k
    if blade_index is None:
        candidates = np.arange(len(blades.center_mm))[None, :]
        b = np.broadcast_to(candidates, (len(points), candidates.shape[1]))
    else:
        b = np.asarray(blade_index, dtype=int).reshape(-1, 1)
    kk, tt = k[:, None], t[:, None]
    c = centre[b, kk] * (1 - tt)[..., None] + centre[b, kk + 1] * tt[..., None]
    s = scale[kk] * (1 - tt) + scale[kk + 1] * tt
    d = points[:, None, :2] - c
    cos_o, sin_o = np.cos(blades.orientation_rad[b]), np.sin(blades.orientation_rad[b])
    u = (cos_o * d[..., 0] + sin_o * d[..., 1]) / (s * design.yellow_semi_major_mm)
    v = (-sin_o * d[..., 0] + cos_o * d[..., 1]) / (s * design.yellow_semi_minor_mm)
    # The regular m-gon with vertices at angles 2 pi j / m has edge normals at (2 j + 1) pi / m
    # and inradius cos(pi / m) (the section of yellow_section_mm, in the ellipse's own units).
    normals = (2 * np.arange(m) + 1) * np.pi / m
    reach = u[..., None] * np.cos(normals) + v[..., None] * np.sin(normals)
    inside = reach.max(axis=-1) <= math.cos(math.pi / m)
    return inside.any(axis=1) & valid


def _blade_boxes(design: GrassPixelDesign) -> tuple[NDArray, NDArray]:
    """Plan bounding boxes (n, 2) lo and hi of every yellow blade over its whole height."""
    sections, _ = yellow_blade_sections(design)
    xy = sections[..., :2].reshape(len(sections), -1, 2)
    return xy.min(axis=1), xy.max(axis=1)


_HASH_CELL_MM = 0.5


@lru_cache(maxsize=8)
def _blade_hash(design: GrassPixelDesign) -> tuple[NDArray, NDArray, NDArray]:
    """A uniform plan grid of ``_HASH_CELL_MM`` cells listing the blades whose box meets each cell.

    Returns the grid origin (2,), its shape (2,) and a (cells, K) table of blade indices padded
    with -1.
    """
    lo, hi = _blade_boxes(design)
    origin = lo.min(axis=0) - _HASH_CELL_MM
    shape = np.ceil((hi.max(axis=0) + _HASH_CELL_MM - origin) / _HASH_CELL_MM).astype(int)
    i0 = np.floor((lo - origin) / _HASH_CELL_MM).astype(int)
    i1 = np.floor((hi - origin) / _HASH_CELL_MM).astype(int)
    lists: list[list[int]] = [[] for _ in range(int(shape[0] * shape[1]))]
    for b in range(len(lo)):
        for i in range(i0[b, 0], i1[b, 0] + 1):
            for j in range(i0[b, 1], i1[b, 1] + 1):
                lists[i * shape[1] + j].append(b)
    width = max(1, max(len(item) for item in lists))
    table = np.full((len(lists), width), -1, dtype=np.int64)
    for c, item in enumerate(lists):
        table[c, : len(item)] = item
    return origin, shape, table


def yellow_ray_hits(design: GrassPixelDesign, origins_mm: NDArray[np.float64],
                    directions: NDArray[np.float64], lengths_mm: NDArray[np.float64],
                    step_mm: float = 0.02) -> NDArray[np.bool_]:
    """Whether each ray segment meets a yellow blade.

    Parameters
    ----------
    origins_mm, directions, lengths_mm
        (k, 3) start points, (k, 3) or (3,) unit directions and (k,) or scalar lengths (mm).
    step_mm
        Spacing of the points tested along each segment; 0.02 mm is a tenth of the thinnest blade
        tip (0.27 mm at the defaults), so a grazing miss is counted as a hit within that margin.

    Returns
    -------
    numpy.ndarray
        (k,) bool.
    """
    origins = np.asarray(origins_mm, dtype=float).reshape(-1, 3)
    directions = np.broadcast_to(np.asarray(directions, dtype=float), origins.shape)
    lengths = np.broadcast_to(np.asarray(lengths_mm, dtype=float), (len(origins),))
    origin, shape, table = _blade_hash(design)
    hits = np.zeros(len(origins), dtype=bool)
    n = max(2, int(math.ceil(lengths.max() / step_mm)) + 1)
    batch = max(1, 200_000 // n)
    for first in range(0, len(origins), batch):
        rows = slice(first, first + batch)
        t = np.linspace(0.0, 1.0, n)[None, :] * lengths[rows, None]
        points = origins[rows, None, :] + t[..., None] * directions[rows, None, :]
        ray = np.broadcast_to(np.arange(points.shape[0])[:, None], points.shape[:2])
        points, ray = points.reshape(-1, 3), ray.reshape(-1)
        cell = np.floor((points[:, :2] - origin) / _HASH_CELL_MM).astype(int)
        keep = ((points[:, 2] >= 0.0) & (points[:, 2] <= design.yellow_height_mm)
                & np.all(cell >= 0, axis=1) & np.all(cell < shape, axis=1))
        points, ray, cell = points[keep], ray[keep], cell[keep]
        candidates = table[cell[:, 0] * shape[1] + cell[:, 1]]  # (p, K)
        pi, ki = np.nonzero(candidates >= 0)
        if len(pi) == 0:
            continue
        inside = inside_yellow_blades(design, points[pi], candidates[pi, ki])
        hit_rays = np.unique(ray[pi[inside]])
        hits[first + hit_rays] = True
    return hits


def _direction(elevation_deg: float, azimuth_deg: float) -> NDArray[np.float64]:
    """Unit direction of a line of sight from a camera at (elevation, azimuth) towards the pixel."""
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return -np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def _check_angle(name: str, value: float, low: float, high: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and low < value < high):
        raise InputError(f"{name} = {value!r}: must lie in ({low:g}, {high:g}) degrees")
    return value


def yellow_plan_cover(design: GrassPixelDesign, resolution_mm: float = 0.05,
                      height_samples: int = 21) -> float:
    """Share of the solid foundation top (outside the slits) covered by blades seen from above.

    A raster of ``resolution_mm`` over the top; a raster point is covered when any of
    ``height_samples`` heights from 0 to the blade height puts it inside a blade.

    Examples
    --------
    >>> round(yellow_plan_cover(GrassPixelDesign(), resolution_mm=0.1, height_samples=11), 1)
    0.7
    """
    half_w, half_d = 0.5 * design.foundation_width_mm, 0.5 * design.foundation_depth_mm
    xs = np.arange(-half_w + 0.5 * resolution_mm, half_w, resolution_mm)
    ys = np.arange(-half_d + 0.5 * resolution_mm, half_d, resolution_mm)
    solid_x = np.ones(len(xs), dtype=bool)
    for x0, x1 in design.slit_bounds_x_mm:
        solid_x &= ~((xs > x0) & (xs < x1))
    y0, y1 = design.slit_bounds_y_mm
    in_slit_y = (ys > y0) & (ys < y1)
    solid = solid_x[:, None] | ~in_slit_y[None, :]
    covered = np.zeros((len(xs), len(ys)), dtype=bool)
    lo, hi = _blade_boxes(design)
    heights = np.linspace(0.0, design.yellow_height_mm, height_samples)
    for b in range(len(lo)):
        i0, i1 = np.searchsorted(xs, [lo[b, 0], hi[b, 0]])
        j0, j1 = np.searchsorted(ys, [lo[b, 1], hi[b, 1]])
        if i1 <= i0 or j1 <= j0:
            continue
        gx, gy = np.meshgrid(xs[i0:i1], ys[j0:j1], indexing="ij")
        flat = np.column_stack([gx.ravel(), gy.ravel()])
        points = np.concatenate([np.column_stack([flat, np.full(len(flat), z)]) for z in heights])
        hit = inside_yellow_blades(design, points, np.full(len(points), b)).reshape(len(heights), -1)
        covered[i0:i1, j0:j1] |= hit.any(axis=0).reshape(gx.shape)
    return float(np.count_nonzero(covered & solid) / np.count_nonzero(solid))


def yellow_side_opacity(design: GrassPixelDesign, elevation_deg: float = 25.0, azimuth_deg: float = 90.0,
                        path_mm: float = 5.0, ray_count: int = 1500, seed: int = 0) -> float:
    """Share of rays crossing ``path_mm`` of the blade field (horizontally) that hit a blade.

    Rays descend at ``elevation_deg`` along ``azimuth_deg`` (0: across the slits, 90: along them);
    each starts at a random point above a band of blades between two slits (x uniform over the
    band's middle, y over the slit length), at a height from which it stays inside the blade layer
    for its whole ``path_mm``. Along the bands (90, the default) a 5 mm path lies over blades only;
    across them (0) a path longer than a band also crosses slit, and counts it.

    Examples
    --------
    >>> round(yellow_side_opacity(GrassPixelDesign(), azimuth_deg=0.0, ray_count=1500), 2)
    0.94
    """
    elevation = _check_angle("elevation_deg", elevation_deg, 0.0, 90.0)
    if not (math.isfinite(path_mm) and path_mm > 0):
        raise InputError(f"path_mm = {path_mm!r}: must be > 0")
    rng = np.random.default_rng(seed)
    direction = _direction(elevation, azimuth_deg)
    horizontal = math.cos(math.radians(elevation))
    length = path_mm / horizontal
    drop = length * math.sin(math.radians(elevation))
    if drop >= design.yellow_height_mm:
        raise InputError(f"path_mm = {path_mm!r}: at {elevation:g} deg the ray drops {drop:g} mm, more "
                         f"than the blade height {design.yellow_height_mm:g} mm")
    bands = design.band_bounds_x_mm[1:-1] or design.band_bounds_x_mm
    band = rng.integers(0, len(bands), ray_count)
    x0 = np.array([b[0] for b in bands])[band]
    x1 = np.array([b[1] for b in bands])[band]
    middle, half = 0.5 * (x0 + x1), 0.25 * (x1 - x0)
    start_x = middle + rng.uniform(-half, half)
    y0, y1 = design.slit_bounds_y_mm
    start_y = rng.uniform(y0 + 0.5 * path_mm, y1 - 0.5 * path_mm, ray_count)
    # centre the path on the start point horizontally
    start = np.column_stack([start_x, start_y, rng.uniform(drop, design.yellow_height_mm, ray_count)])
    start[:, :2] -= 0.5 * path_mm * direction[:2] / horizontal
    return float(yellow_ray_hits(design, start, np.broadcast_to(direction, start.shape), length).mean())


def slit_hidden_share(design: GrassPixelDesign, height_mm: float, elevation_deg: float = 25.0,
                      azimuth_deg: float = 0.0, ray_count: int = 1000, seed: int = 0,
                      step_mm: float = 0.02) -> float:
    """Share of lines of sight to points in a slit at ``height_mm`` that a yellow blade blocks.

    Target points are uniform over the slits' openings (x across the slit, y along its middle
    three quarters) at ``height_mm``; each line of sight runs from the point towards the camera
    direction (``elevation_deg``, ``azimuth_deg``) until it leaves the yellow layer. A line that
    would first meet the foundation (below z = 0, outside the slit) is counted as blocked.
    1.0: a green tip at that height is hidden from that direction; 0.0: fully in view.
    """
    elevation = _check_angle("elevation_deg", elevation_deg, 0.0, 90.0)
    h = float(height_mm)
    if not (math.isfinite(h) and 0.0 <= h <= design.yellow_height_mm):
        raise InputError(f"height_mm = {height_mm!r}: must lie in [0, {design.yellow_height_mm:g}]")
    rng = np.random.default_rng(seed)
    towards = -_direction(elevation, azimuth_deg)  # from the pixel towards the camera (up)
    slits = design.slit_bounds_x_mm
    slit = rng.integers(0, len(slits), ray_count)
    x = rng.uniform(np.array([s[0] for s in slits])[slit], np.array([s[1] for s in slits])[slit])
    y0, y1 = design.slit_bounds_y_mm
    y = rng.uniform(0.75 * y0, 0.75 * y1, ray_count)
    start = np.column_stack([x, y, np.full(ray_count, h)])
    length = (design.yellow_height_mm - h) / towards[2] + 1e-9
    # the slit's walls: a line of sight leaving the slit below the top is blocked by the foundation
    # only below z = 0, which a rising line from h >= 0 never reaches
    return float(yellow_ray_hits(design, start, towards, length, step_mm).mean())
