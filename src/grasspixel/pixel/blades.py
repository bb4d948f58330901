"""Blade placement and blade meshes: oval yellow PLA blades and flat green polypropylene strips.

Placement is random but reproducible: the yellow and the green grass draw from two independent
streams of :class:`numpy.random.SeedSequence` ``(design.seed, 1)`` and ``(design.seed, 2)``, so
that changing one grass's parameters never moves the other's blades.

Yellow blades (Section 3.2: "composed of an oval shape") are tapered elliptic prisms, one per cell
of the foundation top's grid (see :mod:`grasspixel.pixel.foundation`), with a random centre jitter,
orientation and lean; the lean shears each section sideways by ``(z / H)^2`` times the tip offset,
so the tip cap stays exactly at the blade height ``H``.

Green blades (Section 3.2: "a generally flat shape") are rectangular strips of width ``w`` and
thickness ``t`` planted on the pin top in a stratified grid inside each slit (one blade per cell, so
that the straight parts in the slit never intersect each other or the slit walls). Each blade bends
through its thickness in the vertical plane along its face normal ``n``; ``n`` points across the
slit (``green_bend_azimuth_deg`` = 0; 90 is along it), away from the slit's centre (a tuft fans
out of its slit), turned by a random angle of standard deviation ``green_orientation_jitter_deg``. Lean (uniform in [0, ``green_lean_max_deg``])
and natural curvature (uniform in +-``green_curvature_max_per_mm``) are drawn per blade and solved
by :mod:`grasspixel.pixel.elastica`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from grasspixel.pixel.design import GrassPixelDesign

__all__ = [
    "YellowBlades",
    "GreenBlades",
    "place_yellow_blades",
    "place_green_blades",
    "green_ring_material_mm",
    "green_blade_faces",
    "green_blade_vertices",
]


def _rng(design: GrassPixelDesign, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([design.seed, stream]))


# ---------------------------------------------------------------------------------------- yellow
@dataclass(frozen=True)
class YellowBlades:
    """Yellow blade parameters, one row per blade (mm, radians).

    Attributes
    ----------
    center_mm
        (n, 2) base centre on the foundation top.
    orientation_rad
        (n,) angle of the major axis from +x.
    lean_mm
        (n, 2) horizontal offset of the tip centre from the base centre.
    cell_index
        (n, 2) (column, row) of the foundation-top cell the blade stands in.
    """

    center_mm: NDArray[np.float64]
    orientation_rad: NDArray[np.float64]
    lean_mm: NDArray[np.float64]
    cell_index: NDArray[np.int64]


def place_yellow_blades(
    design: GrassPixelDesign, cells: NDArray[np.int64], cell_lo: NDArray[np.float64],
    cell_hi: NDArray[np.float64],
) -> YellowBlades:
    """One yellow blade in each cell ``cells`` (m, 2) with bounds ``cell_lo``/``cell_hi`` (m, 2).

    The jitter keeps the whole base ellipse at least ``yellow_clearance_mm`` inside its cell.
    """
    rng = _rng(design, 1)
    cells = np.asarray(cells, dtype=np.int64)
    n = len(cells)
    middle = 0.5 * (cell_lo + cell_hi)
    jitter = rng.uniform(-design.yellow_jitter_mm, design.yellow_jitter_mm, size=(n, 2))
    orientation = rng.uniform(0.0, np.pi, size=n)
    # Lean along the slits (y) only, one size per grid column: blades of one column stay parallel
    # and columns never move across x, so no blade can reach its neighbour or a slit (the green
    # blades' travel), while each column's rows shift by its own amount with height, which closes
    # the straight lanes a regular grid leaves for a view across the slits (theta = 0).
    columns, column_of = np.unique(cells[:, 0], return_inverse=True)
    column_lean = rng.uniform(0.0, design.yellow_lean_mm, size=len(columns))
    in_slit = np.zeros(n, dtype=bool)
    for x0, x1 in design.slit_bounds_x_mm:
        in_slit |= (middle[:, 0] > x0) & (middle[:, 0] < x1)
    lean_y = column_lean[column_of]
    # The end-rim blades beyond a slit lean away from it (outwards) by the full yellow_lean_mm,
    # so that the band blades beside them, which lean by less, never catch up with them.
    lean_y = np.where(in_slit, np.where(middle[:, 1] < 0.0, -1.0, 1.0) * design.yellow_lean_mm, lean_y)
    # The blades on a slit's edge lean over it by yellow_slit_overhang_mm at their tips, narrowing
    # the opening a low camera sees into (the green is planted clear of their reach).
    lean_x = np.zeros(n)
    y0, y1 = design.slit_bounds_y_mm
    beside = (middle[:, 1] > y0) & (middle[:, 1] < y1) & ~in_slit
    tol = 1e-9
    for x0, x1 in design.slit_bounds_x_mm:
        lean_x[beside & (np.abs(cell_hi[:, 0] - x0) < tol)] = design.yellow_slit_overhang_mm
        lean_x[beside & (np.abs(cell_lo[:, 0] - x1) < tol)] = -design.yellow_slit_overhang_mm
    # The blades of the two outer bands lean outwards, over the foundation's edge, by
    # yellow_outer_lean_mm (all but their slit-edge column, which leans over the slit): the
    # front band no longer stands as a wall before the rest of the pixel for a low camera.
    outer = np.zeros(n)
    (first_x0, first_x1), (last_x0, last_x1) = design.band_bounds_x_mm[0], design.band_bounds_x_mm[-1]
    outer[(middle[:, 0] > first_x0) & (middle[:, 0] < first_x1)] = -1.0
    outer[(middle[:, 0] > last_x0) & (middle[:, 0] < last_x1)] = 1.0
    lean_x = np.where((lean_x == 0.0) & ~in_slit, outer * design.yellow_outer_lean_mm, lean_x)
    lean = np.column_stack([lean_x, lean_y])
    return YellowBlades(middle + jitter, orientation, lean, cells)


def yellow_section_mm(design: GrassPixelDesign, blades: YellowBlades) -> NDArray[np.float64]:
    """Vertex positions of every yellow blade's sections, shape (n, segments + 1, m, 3).

    Section 0 is the base (z = 0), the last is the tip (z = yellow_height_mm); ``m`` vertices per
    section, counter-clockwise seen from above.
    """
    m, segments, height = design.yellow_section_vertices, design.yellow_segments, design.yellow_height_mm
    t = 2.0 * np.pi * np.arange(m) / m
    fraction = np.arange(segments + 1) / segments
    scale = 1.0 + (design.yellow_tip_scale - 1.0) * fraction
    local = np.stack([design.yellow_semi_major_mm * np.cos(t), design.yellow_semi_minor_mm * np.sin(t)], -1)
    c, s = np.cos(blades.orientation_rad), np.sin(blades.orientation_rad)
    rotation = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (n, 2, 2)
    rotated = np.einsum("nij,mj->nmi", rotation, local)  # (n, m, 2)
    xy = (
        blades.center_mm[:, None, None, :]
        + scale[None, :, None, None] * rotated[:, None, :, :]
        + (fraction**2)[None, :, None, None] * blades.lean_mm[:, None, None, :]
    )
    z = np.broadcast_to((height * fraction)[None, :, None, None], xy.shape[:-1] + (1,))
    return np.concatenate([xy, z], axis=-1)


# ----------------------------------------------------------------------------------------- green
@dataclass(frozen=True)
class GreenBlades:
    """Green blade parameters, one row per blade (mm, radians).

    Attributes
    ----------
    root_mm
        (n, 2) x, y of the blade's centre line in the slit (the blade is vertical below the exit).
    bend_direction
        (n, 2) unit horizontal face normal ``n``: the direction the free part leans and bends to.
    lean_rad
        (n,) natural lean ``phi`` reached over ``green_lean_length_mm`` above the slit exit.
    curvature_per_mm
        (n,) natural curvature ``kappa`` (positive: curling further in ``bend_direction``).
    slit_index
        (n,) which slit (0 at -x).
    """

    root_mm: NDArray[np.float64]
    bend_direction: NDArray[np.float64]
    lean_rad: NDArray[np.float64]
    curvature_per_mm: NDArray[np.float64]
    slit_index: NDArray[np.int64]


def place_green_blades(design: GrassPixelDesign) -> GreenBlades:
    """Stratified random placement of the green blades on the pin top, inside the slits.

    Each slit's usable area (the slit over the pin, less ``green_clearance_mm``) is divided into
    ``green_columns_per_slit`` x ``green_rows_per_slit`` cells; each blade's rotated rectangle
    (width along its width direction, thickness along ``n``) is jittered within its cell with
    ``green_clearance_mm`` to spare on every side.

    Examples
    --------
    >>> blades = place_green_blades(GrassPixelDesign())
    >>> blades.root_mm.shape, int(blades.slit_index.max())
    ((144, 2), 2)
    """
    rng = _rng(design, 2)
    cols, rows = design.green_columns_per_slit, design.green_rows_per_slit
    w, t, c = design.green_blade_width_mm, design.green_blade_thickness_mm, design.green_clearance_mm
    y0, y1 = design.green_y_range_mm
    roots, directions, slits = [], [], []
    for index, ((x0, x1), center) in enumerate(zip(design.green_x_ranges_mm, design.slit_centers_x_mm)):
        cx = np.linspace(x0, x1, cols + 1)
        cy = np.linspace(y0, y1, rows + 1)
        lo = np.stack(np.meshgrid(cx[:-1], cy[:-1], indexing="ij"), -1).reshape(-1, 2)
        hi = np.stack(np.meshgrid(cx[1:], cy[1:], indexing="ij"), -1).reshape(-1, 2)
        n_cells = len(lo)
        middle = 0.5 * (lo + hi)
        jitter_deg = rng.normal(0.0, design.green_orientation_jitter_deg, size=n_cells)
        jitter_deg = np.clip(jitter_deg, -90.0, 90.0)
        base = np.deg2rad(design.green_bend_azimuth_deg)
        angle = base + np.deg2rad(jitter_deg)
        # The face normal n points away from the slit's centre (a tuft fans out of its slit).
        along_base = (middle[:, 0] - center) * np.cos(base) + middle[:, 1] * np.sin(base)
        side = np.where(along_base >= 0.0, 1.0, -1.0)
        n = side[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
        # Half extents of the rotated w x t rectangle (thickness along n, width across it).
        half_x = 0.5 * t * np.abs(n[:, 0]) + 0.5 * w * np.abs(n[:, 1])
        half_y = 0.5 * t * np.abs(n[:, 1]) + 0.5 * w * np.abs(n[:, 0])
        # A blade turned so far that it does not fit its cell is turned back to bend across the
        # slit (width along y), the orientation the design's validation guarantees to fit.
        misfit = ((0.5 * (hi[:, 0] - lo[:, 0]) - half_x - c < 0.0)
                  | (0.5 * (hi[:, 1] - lo[:, 1]) - half_y - c < 0.0))
        if np.any(misfit):
            across = np.where(middle[misfit, 0] >= center, 1.0, -1.0)
            n[misfit] = across[:, None] * np.array([1.0, 0.0])
            half_x[misfit], half_y[misfit] = 0.5 * t, 0.5 * w
        room_x = np.maximum(0.5 * (hi[:, 0] - lo[:, 0]) - half_x - c, 0.0)
        room_y = np.maximum(0.5 * (hi[:, 1] - lo[:, 1]) - half_y - c, 0.0)
        offset = rng.uniform(-1.0, 1.0, size=(n_cells, 2)) * np.column_stack([room_x, room_y])
        roots.append(middle + offset)
        directions.append(n)
        slits.append(np.full(n_cells, index))
    count = design.green_blade_count
    lean = np.deg2rad(rng.uniform(0.0, design.green_lean_max_deg, size=count))
    curvature = rng.uniform(-design.green_curvature_max_per_mm, design.green_curvature_max_per_mm, size=count)
    return GreenBlades(
        np.concatenate(roots), np.concatenate(directions), lean, curvature, np.concatenate(slits)
    )


def green_fine_length_mm(design: GrassPixelDesign) -> float:
    """Length at the blade's top resolved with ``green_ring_spacing_mm`` rings.

    It bounds the free length a green length up to the maximum can need (a blade leaning at 50
    degrees on average still reaches the maximum), capped by the travel of the pin.
    """
    travel = design.green_blade_length_mm - design.foundation_thickness_mm
    return float(min(travel, 1.5 * design.max_green_length_mm + 5.0))


def green_ring_material_mm(design: GrassPixelDesign) -> NDArray[np.float64]:
    """Material coordinates (mm from the pin top) of the green blade mesh's cross-sections.

    One section at the root, then sections every ``green_ring_spacing_mm`` (or a little less)
    along the top :func:`green_fine_length_mm` of the blade: the part that can ever leave the slit.
    The same for every green length, so the mesh topology never changes (a renderer can update
    vertex positions only).
    """
    length = design.green_blade_length_mm
    fine = green_fine_length_mm(design)
    segments = max(1, int(np.ceil(fine / design.green_ring_spacing_mm - 1e-9)))
    top = np.linspace(length - fine, length, segments + 1)
    return top if top[0] <= 0.0 else np.concatenate([[0.0], top])


def green_blade_faces(blade_count: int, ring_count: int) -> NDArray[np.int64]:
    """Faces of ``blade_count`` strips of ``ring_count`` rectangular sections (4 vertices each).

    Vertex ``4 * (b * ring_count + k) + j`` is corner ``j`` of section ``k`` of blade ``b``; the
    corners go counter-clockwise about the tangent, so faces point outwards; both ends are capped.
    """
    k = np.arange(ring_count - 1)
    j = np.arange(4)
    lo = 4 * k[:, None] + j[None, :]
    lo_next = 4 * k[:, None] + (j[None, :] + 1) % 4
    hi, hi_next = lo + 4, lo_next + 4
    sides = np.concatenate(
        [np.stack([lo, lo_next, hi_next], -1), np.stack([lo, hi_next, hi], -1)], axis=1
    ).reshape(-1, 3)
    last = 4 * (ring_count - 1)
    caps = np.array([[0, 2, 1], [0, 3, 2], [last, last + 1, last + 2], [last, last + 2, last + 3]])
    one = np.concatenate([sides, caps], axis=0)
    per_blade = 4 * ring_count
    return (one[None, :, :] + per_blade * np.arange(blade_count)[:, None, None]).reshape(-1, 3)


def green_blade_vertices(
    design: GrassPixelDesign,
    blades: GreenBlades,
    center_offset_mm: NDArray[np.float64],
    center_z_mm: NDArray[np.float64],
    theta_rad: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Vertices of all green blades from their centre lines.

    Parameters
    ----------
    center_offset_mm, center_z_mm, theta_rad
        Per blade and section (n, K): horizontal offset of the centre line from the root along
        ``bend_direction``, its height (0 at the foundation top) and the tangent angle from the
        vertical.

    Returns
    -------
    numpy.ndarray
        (n * K * 4, 3) vertices in the order :func:`green_blade_faces` expects.
    """
    n = blades.bend_direction[:, None, :]  # (B, 1, 2)
    width_dir = np.concatenate([-n[..., 1:2], n[..., 0:1], np.zeros_like(n[..., :1])], -1)
    sin_t, cos_t = np.sin(theta_rad)[..., None], np.cos(theta_rad)[..., None]
    thick_dir = np.concatenate([cos_t * n, -sin_t], -1)  # (B, K, 3)
    center = np.concatenate(
        [blades.root_mm[:, None, :] + center_offset_mm[..., None] * n, center_z_mm[..., None]], -1
    )
    hw, ht = 0.5 * design.green_blade_width_mm, 0.5 * design.green_blade_thickness_mm
    # Corners counter-clockwise about the tangent: (thickness, width) = (+,+), (-,+), (-,-), (+,-).
    signs = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    corners = (
        center[:, :, None, :]
        + signs[None, None, :, 0:1] * ht * thick_dir[:, :, None, :]
        + signs[None, None, :, 1:2] * hw * width_dir[:, :, None, :]
    )
    return corners.reshape(-1, 3)
