"""Build the grass pixel at a green-grass length: the orchestrator of the pixel stage.

:func:`build_pixel` chains named steps, each a pure function of the design:

1. ``yellow``: the printed foundation with slits and yellow blades (static, cached per design).
2. ``green`` blades: placement (cached), then for the requested green length the free length of
   the blades above the foundation is found by root finding so that the HIGHEST point of the
   green grass mesh stands exactly ``green_length_mm`` above the foundation top (docs/architecture.md: the
   green length is the height of the green tips above the base of the yellow grass); every blade's
   free part is an elastica bent by its own weight (:mod:`grasspixel.pixel.elastica`).
3. ``pin``: the 24 x 24 x 65 mm pin whose top carries the blades' roots, so its top is at
   ``free length - green_blade_length_mm``.
4. ``frame``: the aluminium frame (static, cached).

The pixel frame is in mm with its origin at the centre of the foundation top and z up; the slits
run along y.

References
----------
Paper, Section 3.2 (dimensions; green length 0 at the base of the yellow grass, at most 15 mm) and
Section 4.1 (CG models; physical simulation of the green grass).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from grasspixel.errors import InputError
from grasspixel.pixel.blades import (
    GreenBlades,
    YellowBlades,
    green_blade_faces,
    green_blade_vertices,
    green_fine_length_mm,
    green_ring_material_mm,
    place_green_blades,
)
from grasspixel.pixel.design import GrassPixelDesign
from grasspixel.pixel.elastica import solve_elastica
from grasspixel.pixel.foundation import build_yellow_part
from grasspixel.pixel.mesh import TriangleMesh, box_mesh

__all__ = [
    "PART_NAMES",
    "PART_DISPLAY_COLORS",
    "PixelGeometry",
    "GreenGrassShape",
    "build_pixel",
    "build_frame",
    "solve_green_grass",
    "clear_caches",
]

#: Part names of :attr:`PixelGeometry.parts`, in this order.
PART_NAMES = ("yellow", "green", "pin", "frame")

#: Display colours (8-bit sRGB, for mesh viewers only; the renderer has its own materials).
PART_DISPLAY_COLORS = {
    "yellow": (235, 200, 40),
    "green": (70, 150, 50),
    "pin": (25, 25, 25),
    "frame": (185, 188, 192),
}

# Root finding stops within this many mm of the requested height: a hundredth of the 0.01 mm to
# which the paper gives its lengths (0.00 to 15.00 mm).
_HEIGHT_TOLERANCE_MM = 1e-4


@dataclass(frozen=True)
class GreenGrassShape:
    """The solved green grass at one pin position.

    Attributes
    ----------
    free_length_mm
        Length of every blade above the foundation top (the pin's travel above its lowest point).
    pin_top_z_mm
        Height of the pin top (the blades' roots): ``free_length_mm - green_blade_length_mm``.
    highest_point_mm
        Highest z of the green mesh: the green length.
    center_offset_mm, center_z_mm, theta_rad
        Per blade and cross-section (n, K): centre-line offset along the bend direction, height
        and tangent angle from the vertical.
    tip_deflection_mm
        Per blade (n,): distance between the loaded tip and the tip of the same blade's natural
        (unloaded) shape: what self-weight does.
    """

    free_length_mm: float
    pin_top_z_mm: float
    highest_point_mm: float
    center_offset_mm: NDArray[np.float64]
    center_z_mm: NDArray[np.float64]
    theta_rad: NDArray[np.float64]
    tip_deflection_mm: NDArray[np.float64]


@dataclass(frozen=True)
class PixelGeometry:
    """The grass pixel's meshes at one green length (pixel frame, mm).

    Attributes
    ----------
    design
        The design it was built from.
    green_length_mm
        Requested green-grass length (height of the highest green point above the foundation top).
    parts
        Meshes by part: "yellow" (foundation + yellow blades, yellow PLA), "green" (polypropylene
        blades), "pin" (black PLA), "frame" (aluminium).
    green
        The solved green grass (free length, pin position, blade centre lines).
    yellow_blades, green_blades
        Blade parameters.
    """

    design: GrassPixelDesign
    green_length_mm: float
    parts: dict[str, TriangleMesh]
    green: GreenGrassShape
    yellow_blades: YellowBlades
    green_blades: GreenBlades = field(repr=False)

    @property
    def free_length_mm(self) -> float:
        """Length of the green blades above the foundation top."""
        return self.green.free_length_mm

    @property
    def pin_top_z_mm(self) -> float:
        """Height of the pin top in the pixel frame."""
        return self.green.pin_top_z_mm

    def merged(self) -> TriangleMesh:
        """All parts as one mesh (in :data:`PART_NAMES` order)."""
        return TriangleMesh.merge(self.parts[name] for name in PART_NAMES)


# ------------------------------------------------------------------------------- static parts
@lru_cache(maxsize=16)
def yellow_part_cached(design: GrassPixelDesign) -> tuple[TriangleMesh, YellowBlades]:
    """The yellow part's mesh (read-only) and blades of ``design``, built once per design."""
    mesh, blades = build_yellow_part(design)
    return mesh.read_only(), blades


@lru_cache(maxsize=16)
def _green_static(design: GrassPixelDesign):
    blades = place_green_blades(design)
    rings = green_ring_material_mm(design)
    faces = green_blade_faces(len(blades.root_mm), len(rings))
    faces.flags.writeable = False
    return blades, rings, faces


def build_frame(design: GrassPixelDesign) -> TriangleMesh:
    """The aluminium frame: four posts, top and bottom rails and a top plate around the foundation.

    Square posts of ``frame_profile_mm`` stand in the corners of the ``frame_width_mm`` x
    ``frame_depth_mm`` footprint from the floor (z = -``frame_height_mm``) to the foundation top
    (z = 0). Rails of the same profile join them at the top and the bottom. A plate
    ``frame_plate_thickness_mm`` thick fills the top between the rails, flush with the foundation
    top, with an opening ``frame_clearance_mm`` larger than the foundation on every side. Each piece
    is a closed box (16 boxes, 192 triangles).

    Examples
    --------
    >>> frame = build_frame(GrassPixelDesign())
    >>> frame.face_count, [round(float(v), 1) for v in frame.bounds()[0]]
    (192, [-55.0, -55.0, -300.0])
    """
    hx, hy, h = 0.5 * design.frame_width_mm, 0.5 * design.frame_depth_mm, design.frame_height_mm
    p, tp, c = design.frame_profile_mm, design.frame_plate_thickness_mm, design.frame_clearance_mm
    boxes = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            x0, x1 = sorted((sx * hx, sx * (hx - p)))
            y0, y1 = sorted((sy * hy, sy * (hy - p)))
            boxes.append(((x0, y0, -h), (x1, y1, 0.0)))
    for z0, z1 in ((-p, 0.0), (-h, -h + p)):
        for s in (-1, 1):
            y0, y1 = sorted((s * hy, s * (hy - p)))
            boxes.append(((-hx + p, y0, z0), (hx - p, y1, z1)))
            x0, x1 = sorted((s * hx, s * (hx - p)))
            boxes.append(((x0, -hy + p, z0), (x1, hy - p, z1)))
    ox, oy = 0.5 * design.foundation_width_mm + c, 0.5 * design.foundation_depth_mm + c
    ix, iy = hx - p, hy - p
    boxes += [
        ((-ix, -iy, -tp), (ix, -oy, 0.0)),
        ((-ix, oy, -tp), (ix, iy, 0.0)),
        ((-ix, -oy, -tp), (-ox, oy, 0.0)),
        ((ox, -oy, -tp), (ix, oy, 0.0)),
    ]
    return TriangleMesh.merge(box_mesh(lo, hi) for lo, hi in boxes)


@lru_cache(maxsize=16)
def _frame(design: GrassPixelDesign) -> TriangleMesh:
    return build_frame(design).read_only()


# ------------------------------------------------------------------------------ green grass
def _clamp_height_mm(design: GrassPixelDesign, free_length: float) -> float:
    """Height of the elastica's clamp: the blade stands upright in its slit up to
    ``green_confined_height_mm`` (the yellow blades beside the slit hold it), or its tip if lower."""
    return float(min(free_length, design.green_confined_height_mm))


def _free_grid(rings: NDArray[np.float64], blade_length: float, free_length: float,
               clamp_height_mm: float = 0.0):
    """Arc lengths of the elastica nodes: the clamp, then every section above it.

    The clamp is ``clamp_height_mm`` above the slit exit; returns the grid and how many sections
    lie at or below the clamp (upright, in the slit or held by the yellow blades).
    """
    clamp_u = blade_length - free_length + clamp_height_mm
    above = rings[rings > clamp_u + 1e-9] - clamp_u
    return np.concatenate([[0.0], above]), int(np.count_nonzero(rings <= clamp_u + 1e-9))


def _solve_free(design: GrassPixelDesign, blades: GreenBlades, rings, free_length: float,
                weight: float | None = None):
    """Elastica of every blade at ``free_length``; returns (s, solution, first free section).

    The solution's heights are above the clamp (:func:`_clamp_height_mm`), not the slit exit.
    """
    s, n_below = _free_grid(rings, design.green_blade_length_mm, free_length,
                            _clamp_height_mm(design, free_length))
    if len(s) < 2:
        return s, None, n_below
    solution = solve_elastica(
        s,
        design.green_bending_stiffness_n_mm2,
        design.green_weight_n_per_mm if weight is None else weight,
        clamp_angle_rad=0.0,
        lean_rad=blades.lean_rad,
        lean_length_mm=design.green_lean_length_mm,
        curvature_per_mm=blades.curvature_per_mm,
    )
    return s, solution, n_below


def _highest(design: GrassPixelDesign, solution, clamp_height_mm: float = 0.0) -> float:
    """Highest z of the green mesh: centre line plus half the thickness turned by the tangent."""
    if solution is None:
        return float(clamp_height_mm)
    top = solution.z_mm[:, 1:] + 0.5 * design.green_blade_thickness_mm * np.abs(np.sin(solution.theta_rad[:, 1:]))
    return float(max(0.0, clamp_height_mm + top.max()))


def solve_green_grass(design: GrassPixelDesign, green_length_mm: float) -> GreenGrassShape:
    """Find the pin position whose bent green grass reaches exactly ``green_length_mm``.

    The highest point ``h(F)`` of the green grass grows with the free length ``F`` (every blade's
    tangent stays within 90 degrees of the vertical), ``h(F) <= F + t / 2`` and ``h(0) = 0``, so
    Brent's method on ``[max(0, g - t/2), F_hi]`` finds ``h(F) = g`` to 1e-4 mm.

    Raises
    ------
    InputError
        When the length is outside [0, ``max_green_length_mm``] or no pin position within the pin's
        travel reaches it.

    Examples
    --------
    >>> shape = solve_green_grass(GrassPixelDesign(), 7.5)
    >>> round(shape.highest_point_mm, 3), round(shape.free_length_mm, 2), round(shape.pin_top_z_mm, 2)
    (7.5, 7.5, -42.5)
    """
    g = _check_length(design, green_length_mm)
    return _solve_green_cached(design, g)


def _check_length(design: GrassPixelDesign, green_length_mm: float) -> float:
    try:
        g = float(green_length_mm)
    except (TypeError, ValueError):
        raise InputError(f"green_length_mm = {green_length_mm!r}: must be a number") from None
    if not math.isfinite(g) or g < 0.0 or g > design.max_green_length_mm:
        raise InputError(
            f"green_length_mm = {green_length_mm!r}: must lie in [0, {design.max_green_length_mm:g}] "
            "mm (max_green_length_mm of the design)"
        )
    return g


@lru_cache(maxsize=64)
def _solve_green_cached(design: GrassPixelDesign, g: float) -> GreenGrassShape:
    blades, rings, _ = _green_static(design)
    t = design.green_blade_thickness_mm
    fine = green_fine_length_mm(design)
    if g == 0.0:
        free = 0.0
    else:
        def excess(free_length: float) -> float:
            return _highest(design, _solve_free(design, blades, rings, free_length)[1],
                            _clamp_height_mm(design, free_length)) - g

        lo = max(0.0, g - 0.5 * t)
        hi = min(fine, g * 1.1 + 0.2)
        while excess(hi) < 0.0:
            if hi >= fine:
                raise InputError(
                    f"green_length_mm = {g:g}: no pin position reaches it; the blades would need more "
                    f"than {fine:g} mm above the foundation (lean or curvature too large)"
                )
            hi = min(fine, 1.25 * hi + 0.5)
        free = lo if excess(lo) >= 0.0 else brentq(excess, lo, hi, xtol=_HEIGHT_TOLERANCE_MM, rtol=1e-12)
    s, solution, n_below = _solve_free(design, blades, rings, free)
    n_blades, n_rings = len(blades.root_mm), len(rings)
    offset = np.zeros((n_blades, n_rings))
    z = np.broadcast_to(rings - (design.green_blade_length_mm - free), (n_blades, n_rings)).copy()
    theta = np.zeros((n_blades, n_rings))
    deflection = np.zeros(n_blades)
    clamp = _clamp_height_mm(design, free)
    if solution is not None:
        offset[:, n_below:] = solution.x_mm[:, 1:]
        z[:, n_below:] = clamp + solution.z_mm[:, 1:]
        theta[:, n_below:] = solution.theta_rad[:, 1:]
        unloaded = _solve_free(design, blades, rings, free, weight=0.0)[1]
        deflection = np.hypot(solution.x_mm[:, -1] - unloaded.x_mm[:, -1],
                              solution.z_mm[:, -1] - unloaded.z_mm[:, -1])
    for array in (offset, z, theta, deflection):
        array.flags.writeable = False
    return GreenGrassShape(
        free_length_mm=float(free),
        pin_top_z_mm=float(free - design.green_blade_length_mm),
        highest_point_mm=_highest(design, solution, clamp),
        center_offset_mm=offset,
        center_z_mm=z,
        theta_rad=theta,
        tip_deflection_mm=deflection,
    )


def clear_caches() -> None:
    """Forget the cached static parts and green solutions (they are rebuilt on demand)."""
    for cached in (yellow_part_cached, _green_static, _frame, _solve_green_cached):
        cached.cache_clear()


# ------------------------------------------------------------------------------ orchestrator
def build_pixel(design: GrassPixelDesign, green_length_mm: float) -> PixelGeometry:
    """Meshes of the grass pixel with its green grass at ``green_length_mm``.

    Parameters
    ----------
    design
        The pixel's design (dimensions, materials' mechanics, seed).
    green_length_mm
        Height of the highest point of the green grass above the foundation top, in
        [0, ``design.max_green_length_mm``] (0 = flush: tips at the foundation top, in the slits).

    Returns
    -------
    PixelGeometry
        ``parts`` with keys "yellow", "green", "pin", "frame". Deterministic for the same design
        (including its seed) and length; the static parts and the per-length green solution are
        cached, and every mesh array is read-only. The green mesh has the same faces at every
        length, only its vertices move.

    Raises
    ------
    InputError
        For a length outside [0, max_green_length_mm].

    References
    ----------
    Paper, Section 3.2 and Section 4.1.

    Examples
    --------
    >>> pixel = build_pixel(GrassPixelDesign(), 15.0)
    >>> list(pixel.parts)
    ['yellow', 'green', 'pin', 'frame']
    >>> round(float(pixel.parts["green"].bounds()[1][2]), 3)
    15.0
    """
    g = _check_length(design, green_length_mm)
    yellow, yellow_blades = yellow_part_cached(design)
    green_blades, rings, faces = _green_static(design)
    shape = _solve_green_cached(design, g)
    vertices = green_blade_vertices(design, green_blades, shape.center_offset_mm, shape.center_z_mm,
                                    shape.theta_rad)
    green = TriangleMesh(vertices, faces).read_only()
    hx, hy = 0.5 * design.pin_width_mm, 0.5 * design.pin_depth_mm
    top = shape.pin_top_z_mm
    pin = box_mesh((-hx, -hy, top - design.pin_height_mm), (hx, hy, top)).read_only()
    parts = {"yellow": yellow, "green": green, "pin": pin, "frame": _frame(design)}
    return PixelGeometry(design, g, parts, shape, yellow_blades, green_blades)
