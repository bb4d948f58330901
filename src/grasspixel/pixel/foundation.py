"""The printed yellow part: the foundation with its through slits and the yellow blades on it.

Section 3.2: "The yellow grass is implemented by a three-dimensional (3D) printer and consists of a
foundation and a yellow grass part." We build it as ONE closed, consistently wound surface (a solid
of genus = number of slits), so that a renderer sees one dielectric body with one interior medium:

* The foundation top (z = 0) and bottom (z = -thickness) are tiled by a rectilinear grid whose
  lines include every slit edge. Cells inside a slit are openings; each slit's four walls run from
  top to bottom through the grid's vertices, so every edge is shared by exactly two faces.
* Every solid cell of the top holds one yellow blade. The blade's base section is a hole in the
  cell, triangulated by a Delaunay triangulation of the cell's corners and the ellipse's vertices
  less the triangles inside the ellipse; the blade's side wall starts on the same vertices (no base cap), so
  blade and foundation are one surface without internal faces.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import Delaunay

from grasspixel.pixel.blades import YellowBlades, place_yellow_blades, yellow_section_mm
from grasspixel.pixel.design import GrassPixelDesign
from grasspixel.pixel.mesh import TriangleMesh

__all__ = ["foundation_grid_mm", "build_yellow_part"]


def foundation_grid_mm(design: GrassPixelDesign) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Grid lines of the foundation top and which cells are slit openings.

    Returns
    -------
    xs, ys
        Grid lines along x (bands split into ``yellow_rows_per_band``, slits into
        ``yellow_columns_per_slit`` columns) and along y (end rims split into
        ``yellow_cells_per_end``, the slit length into ``yellow_cells_along_slit``).
    is_open
        (len(xs) - 1, len(ys) - 1) bool: the cell is part of a slit opening.
    slit_column
        (len(xs) - 1,) bool: the column lies across a slit.
    """
    xs: list[float] = []
    slit_column: list[bool] = []
    bands = design.band_bounds_x_mm
    slits = design.slit_bounds_x_mm
    for i, (x0, x1) in enumerate(bands):
        edges = np.linspace(x0, x1, design.yellow_rows_per_band + 1)
        xs.extend(edges[:-1])
        slit_column.extend([False] * design.yellow_rows_per_band)
        if i < len(slits):
            s0, s1 = slits[i]
            edges = np.linspace(s0, s1, design.yellow_columns_per_slit + 1)
            xs.extend(edges[:-1])
            slit_column.extend([True] * design.yellow_columns_per_slit)
    xs.append(bands[-1][1])
    half_d, half_l = 0.5 * design.foundation_depth_mm, 0.5 * design.slit_length_mm
    rim = design.yellow_cells_per_end
    ys = np.concatenate([
        np.linspace(-half_d, -half_l, rim + 1)[:-1],
        np.linspace(-half_l, half_l, design.yellow_cells_along_slit + 1)[:-1],
        np.linspace(half_l, half_d, rim + 1),
    ])
    inner_row = np.zeros(len(ys) - 1, dtype=bool)
    inner_row[rim : rim + design.yellow_cells_along_slit] = True
    slit_column_arr = np.array(slit_column, dtype=bool)
    is_open = slit_column_arr[:, None] & inner_row[None, :]
    return np.array(xs), ys, is_open, slit_column_arr


def _signed_area(p, q, r) -> float:
    return 0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))


def _zip_annulus(outer_xy, outer_ids, inner_xy, inner_ids):
    """Triangulate the region between a convex outer polygon and a convex inner one (both CCW).

    The Delaunay triangulation of both vertex sets contains every edge of the finely sampled
    inner ellipse (each edge's diametral circle is empty: neighbours lie on the convex ellipse and
    the cell corners are far); the triangles made only of inner vertices fill the hole and are
    dropped, the rest are turned counter-clockwise.
    """
    points = np.concatenate([outer_xy, inner_xy])
    ids = np.concatenate([np.asarray(outer_ids), np.asarray(inner_ids)])
    n_out = len(outer_ids)
    simplices = Delaunay(points).simplices
    keep = simplices[np.any(simplices < n_out, axis=1)]
    p, q, r = points[keep[:, 0]], points[keep[:, 1]], points[keep[:, 2]]
    area = (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])
    keep = np.where((area < 0.0)[:, None], keep[:, [0, 2, 1]], keep)
    expected = n_out + len(inner_ids)  # triangles of a polygon with one hole: n_out + n_in
    if len(keep) != expected:
        raise RuntimeError("yellow blade base: the cell triangulation misses an edge of the ellipse")
    return [tuple(row) for row in ids[keep]]


def build_yellow_part(design: GrassPixelDesign) -> tuple[TriangleMesh, YellowBlades]:
    """The yellow printed part (foundation with slits + yellow blades) as one closed mesh.

    Returns
    -------
    mesh
        Closed, outward-wound mesh in the pixel frame (origin at the centre of the foundation top).
    blades
        The yellow blade parameters used.

    Examples
    --------
    >>> mesh, blades = build_yellow_part(GrassPixelDesign())
    >>> mesh.is_watertight(), len(blades.center_mm)
    (True, 608)
    >>> [round(float(v), 3) for v in mesh.bounds()[1]]
    [18.785, 19.032, 10.0]
    """
    xs, ys, is_open, _ = foundation_grid_mm(design)
    nx, ny = len(xs) - 1, len(ys) - 1
    thickness = design.foundation_thickness_mm
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    grid_top = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    grid_bottom = grid_top - np.array([0.0, 0.0, thickness])
    top_id = lambda i, j: i * (ny + 1) + j  # noqa: E731
    bottom_id = lambda i, j: (nx + 1) * (ny + 1) + i * (ny + 1) + j  # noqa: E731

    solid = np.argwhere(~is_open)
    cell_lo = np.column_stack([xs[solid[:, 0]], ys[solid[:, 1]]])
    cell_hi = np.column_stack([xs[solid[:, 0] + 1], ys[solid[:, 1] + 1]])
    blades = place_yellow_blades(design, solid, cell_lo, cell_hi)
    sections = yellow_section_mm(design, blades)  # (n, S + 1, m, 3)
    n_blades, n_sections, m, _ = sections.shape

    base_offset = 2 * (nx + 1) * (ny + 1)
    per_blade = n_sections * m + 1  # sections + tip centre
    blade_vertices = np.concatenate(
        [sections.reshape(n_blades, n_sections * m, 3),
         np.concatenate([blades.center_mm + blades.lean_mm,
                         np.full((n_blades, 1), design.yellow_height_mm)], -1)[:, None, :]],
        axis=1,
    ).reshape(-1, 3)
    faces: list = []

    # Top cells with a blade hole, bottom cells and the blade shells.
    j_ring = np.arange(m)
    for b, (i, j) in enumerate(solid):
        corners = [top_id(i, j), top_id(i + 1, j), top_id(i + 1, j + 1), top_id(i, j + 1)]
        first = base_offset + b * per_blade
        base_ids = first + j_ring
        faces.extend(_zip_annulus(grid_top[corners, :2], corners, sections[b, 0, :, :2], base_ids))
        a, bb, c, d = (bottom_id(i, j), bottom_id(i + 1, j), bottom_id(i + 1, j + 1), bottom_id(i, j + 1))
        faces.extend([(a, c, bb), (a, d, c)])
    k = np.arange(n_sections - 1)[:, None]
    lo = k * m + j_ring[None, :]
    lo_next = k * m + (j_ring[None, :] + 1) % m
    shell = np.concatenate(
        [np.stack([lo, lo_next, lo_next + m], -1), np.stack([lo, lo_next + m, lo + m], -1)], 1
    ).reshape(-1, 3)
    top_ring = (n_sections - 1) * m
    cap = np.column_stack([np.full(m, n_sections * m), top_ring + j_ring, top_ring + (j_ring + 1) % m])
    one_blade = np.concatenate([shell, cap])
    blade_faces = (one_blade[None] + base_offset + per_blade * np.arange(n_blades)[:, None, None]).reshape(-1, 3)

    faces.extend(_wall_faces(solid, is_open, top_id, bottom_id))

    vertices = np.concatenate([grid_top, grid_bottom, blade_vertices])
    all_faces = np.concatenate([np.array(faces, dtype=np.int64), blade_faces])
    return _compact(vertices, all_faces), blades


def _wall_faces(solid: NDArray, is_open: NDArray, top_id, bottom_id) -> list[tuple[int, int, int]]:
    """Walls wherever a solid cell meets an opening or the outside (outward = right of the
    counter-clockwise cell boundary)."""
    nx, ny = is_open.shape

    def is_solid(i, j):
        return 0 <= i < nx and 0 <= j < ny and not is_open[i, j]

    faces = []
    for i, j in solid:
        sides = [((i, j), (i + 1, j), (i, j - 1)), ((i + 1, j), (i + 1, j + 1), (i + 1, j)),
                 ((i + 1, j + 1), (i, j + 1), (i, j + 1)), ((i, j + 1), (i, j), (i - 1, j))]
        for (p, q, neighbour) in sides:
            if not is_solid(*neighbour):
                e0, e1 = top_id(*p), top_id(*q)
                E0, E1 = bottom_id(*p), bottom_id(*q)
                faces.extend([(E0, E1, e1), (E0, e1, e0)])
    return faces


def _compact(vertices: NDArray, faces: NDArray) -> TriangleMesh:
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.ravel()] = True
    remap = np.cumsum(used) - 1
    return TriangleMesh(vertices[used], remap[faces])
