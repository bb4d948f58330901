"""The physical design of the grass pixel: every dimension of Section 3.2 as a validated field.

:class:`GrassPixelDesign` holds the paper's numbers as defaults (Section 3.2; docs/pixel.md) and the
choices the paper leaves open, each a field that can be changed:

* Foundation (the printed yellow part's base): 33.5 x 33.5 x 15.0 mm, three through slits 5.70 mm
  wide running along y. The paper gives no layout across x; by default the slits are evenly spaced,
  so that the four solid bands (two outer, two between slits) are equally wide,
  ``(33.5 - 3 * 5.70) / 4 = 4.10`` mm, with slit centres at x = -9.8, 0, +9.8 mm (set
  ``slit_pitch_mm`` for another centre-to-centre spacing). The slits are ``slit_length_mm`` = 24.0
  mm long (the pin's width, so the pin's grass fills them) and closed at both ends by a 4.75 mm rim,
  which keeps the printed part in one piece.
* Yellow grass: blades of oval (elliptic) section standing ``yellow_height_mm`` = 10.0 mm above the
  foundation top, one per cell of a grid over the solid top (``yellow_rows_per_band`` columns per
  band, ``yellow_cells_along_slit`` cells along the slits, ``yellow_cells_per_end`` cells in each end
  rim, ``yellow_columns_per_slit`` columns over each slit's end rims): by default 608 blades on a
  1.0 mm pitch, as dense as a printed part of 0.9 x 0.6 mm blades can be, because from the paper's
  25 to 54 deg views a 10 mm yellow field must hide the slits' content until the green nears the
  tips (Table 4). Randomly oriented, tapered (``yellow_tip_scale``), and leaning: each grid column
  along the slits by its own share of ``yellow_lean_mm`` (no two blades can meet), the blades on a
  slit's edge over it (``yellow_slit_overhang_mm``; the green is planted clear of their reach), the
  outer bands outwards (``yellow_outer_lean_mm``); the free values are fitted to Table 4 by
  ``bench/geometry_fit.py``. Their flat tips are all exactly at 10.0 mm.
* Green grass: flat polypropylene strips planted on the pin top in a stratified grid inside each
  slit (``green_columns_per_slit`` x ``green_rows_per_slit`` blades per slit), ``green_blade_length_mm``
  = 50 mm long (our reading of the paper's "with a length of 50 mm"), bent above the foundation by
  self-weight from a random lean and natural curvature (see :mod:`grasspixel.pixel.elastica`).
  Their flat faces are parallel to the slit walls, so they bend across the slits, fanning out from
  each slit's centre line (``green_bend_azimuth_deg`` = 0; 90 makes them bend along the slits).
  The yellow blades beside a slit hold its green blades upright up to ``green_confined_height_mm``
  (10 mm, the yellow tips); the elastica is clamped there.
* Pin: 24.0 x 24.0 x 65.0 mm (black PLA), below the foundation, moving along z.
* Frame: aluminium, 110 x 110 x 300 mm: four square posts, top and bottom rails of the same square
  profile and a top plate with a square opening holding the foundation, its top flush with the
  foundation top (so the pixel top stands at the frame height above the floor; docs/architecture.md,
  "Conventions").

Validation happens in ``__post_init__`` and raises :class:`grasspixel.errors.InputError` naming the
field, the value and what is allowed.

References
----------
Paper, Section 3.2 (shape of the grass pixel) and Section 4.1 (physical simulation of the green grass).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from grasspixel.errors import InputError

__all__ = ["GrassPixelDesign"]


def _fail(name: str, value: object, allowed: str) -> InputError:
    return InputError(f"GrassPixelDesign.{name} = {value!r}: {allowed}")


@dataclass(frozen=True)
class GrassPixelDesign:
    """Dimensions (mm), material constants and placement seed of one grass pixel.

    Every field has the paper's value (Section 3.2) or a documented choice as default; see the
    module docstring and ``docs/pixel.md``. Instances are hashable and immutable, so they can key
    caches; use :func:`dataclasses.replace` to vary a dimension.

    Examples
    --------
    >>> design = GrassPixelDesign()
    >>> design.foundation_width_mm, design.slit_width_mm, design.max_green_length_mm
    (33.5, 5.7, 15.0)
    >>> [round(x, 2) for x in design.slit_centers_x_mm]
    [-9.8, 0.0, 9.8]
    >>> design.green_blade_count, design.yellow_blade_count
    (144, 608)
    >>> GrassPixelDesign(slit_width_mm=40.0)
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: GrassPixelDesign.slit_width_mm = 40.0: must be smaller than foundation_width_mm = 33.5
    """

    # --- foundation (printed yellow part), Section 3.2
    foundation_width_mm: float = 33.5
    foundation_depth_mm: float = 33.5
    foundation_thickness_mm: float = 15.0
    slit_count: int = 3
    slit_width_mm: float = 5.70
    slit_length_mm: float = 24.0
    slit_pitch_mm: float | None = None

    # --- yellow grass (PLA, oval section), Section 3.2
    yellow_height_mm: float = 10.0
    yellow_semi_major_mm: float = 0.45
    yellow_semi_minor_mm: float = 0.30
    yellow_tip_scale: float = 0.84
    yellow_rows_per_band: int = 4
    yellow_cells_along_slit: int = 24
    yellow_cells_per_end: int = 4
    yellow_columns_per_slit: int = 4
    yellow_jitter_mm: float = 0.0
    yellow_lean_mm: float = 2.5
    yellow_clearance_mm: float = 0.05
    yellow_slit_overhang_mm: float = 0.5
    yellow_outer_lean_mm: float = 2.17
    yellow_section_vertices: int = 10
    yellow_segments: int = 4

    # --- green grass (polypropylene turf, flat blades), Sections 3.2 and 4.1
    green_columns_per_slit: int = 4
    green_rows_per_slit: int = 12
    green_blade_width_mm: float = 1.2
    green_blade_thickness_mm: float = 0.10
    green_blade_length_mm: float = 50.0
    green_lean_max_deg: float = 15.0
    green_lean_length_mm: float = 2.0
    green_curvature_max_per_mm: float = 0.02
    green_confined_height_mm: float = 10.0
    green_orientation_jitter_deg: float = 25.0
    green_bend_azimuth_deg: float = 0.0
    green_clearance_mm: float = 0.05
    green_ring_spacing_mm: float = 0.75
    green_youngs_modulus_pa: float = 1.5e9
    green_density_kg_m3: float = 905.0
    gravity_m_s2: float = 9.81
    max_green_length_mm: float = 15.0

    # --- pin (black PLA)
    pin_width_mm: float = 24.0
    pin_depth_mm: float = 24.0
    pin_height_mm: float = 65.0

    # --- aluminium frame
    frame_width_mm: float = 110.0
    frame_depth_mm: float = 110.0
    frame_height_mm: float = 300.0
    frame_profile_mm: float = 20.0
    frame_plate_thickness_mm: float = 3.0
    frame_clearance_mm: float = 0.2

    # --- random placement of both grasses
    seed: int = 0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "slit_pitch_mm" and value is None:
                continue
            if f.name in _INT_FIELDS:
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                    raise _fail(f.name, value, "must be an integer")
                object.__setattr__(self, f.name, int(value))
            else:
                if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                    raise _fail(f.name, value, "must be a number")
                if not math.isfinite(float(value)):
                    raise _fail(f.name, value, "must be finite")
                object.__setattr__(self, f.name, float(value))
        self._validate()

    # ------------------------------------------------------------------ validation
    def _validate(self) -> None:
        """Every rule of the design, in an order in which each step may use the layout the previous ones checked."""
        self._validate_ranges()
        self._validate_slits()
        self._validate_yellow()
        self._validate_green()
        self._validate_frame()

    def _validate_ranges(self) -> None:
        """Each value on its own: positive, non-negative, integer minimums."""
        positive = [
            "foundation_width_mm", "foundation_depth_mm", "foundation_thickness_mm", "slit_width_mm",
            "slit_length_mm", "yellow_height_mm", "yellow_semi_major_mm", "yellow_semi_minor_mm",
            "yellow_tip_scale", "green_blade_width_mm", "green_blade_thickness_mm",
            "green_blade_length_mm", "green_lean_length_mm", "green_ring_spacing_mm",
            "green_youngs_modulus_pa", "green_density_kg_m3", "pin_width_mm", "pin_depth_mm",
            "pin_height_mm", "frame_width_mm", "frame_depth_mm", "frame_height_mm",
            "frame_profile_mm", "frame_plate_thickness_mm",
        ]
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise _fail(name, getattr(self, name), "must be > 0")
        non_negative = [
            "yellow_jitter_mm", "yellow_lean_mm", "yellow_clearance_mm", "green_lean_max_deg",
            "green_curvature_max_per_mm", "green_orientation_jitter_deg", "green_clearance_mm",
            "gravity_m_s2", "max_green_length_mm", "frame_clearance_mm", "seed",
            "green_confined_height_mm", "yellow_slit_overhang_mm", "yellow_outer_lean_mm",
        ]
        for name in non_negative:
            if getattr(self, name) < 0:
                raise _fail(name, getattr(self, name), "must be >= 0")
        for name, minimum in [
            ("slit_count", 1), ("yellow_rows_per_band", 1), ("yellow_cells_along_slit", 1),
            ("yellow_cells_per_end", 1), ("yellow_columns_per_slit", 1),
            ("yellow_section_vertices", 3), ("yellow_segments", 1), ("green_columns_per_slit", 1),
            ("green_rows_per_slit", 1),
        ]:
            if getattr(self, name) < minimum:
                raise _fail(name, getattr(self, name), f"must be an integer >= {minimum}")

    def _validate_slits(self) -> None:
        """The slits across x fit the foundation."""
        W = self.foundation_width_mm
        if self.slit_width_mm >= W:
            raise _fail("slit_width_mm", self.slit_width_mm, f"must be smaller than foundation_width_mm = {W}")
        if self.slit_count * self.slit_width_mm >= W:
            raise _fail(
                "slit_count", self.slit_count,
                f"{self.slit_count} slits of {self.slit_width_mm} mm do not fit in foundation_width_mm = {W}",
            )
        if self.slit_pitch_mm is not None:
            if self.slit_pitch_mm <= self.slit_width_mm:
                raise _fail("slit_pitch_mm", self.slit_pitch_mm,
                            f"must exceed slit_width_mm = {self.slit_width_mm} (or be None for even spacing)")
            span = (self.slit_count - 1) * self.slit_pitch_mm + self.slit_width_mm
            if span >= W:
                raise _fail("slit_pitch_mm", self.slit_pitch_mm,
                            f"{self.slit_count} slits at this pitch span {span:g} mm, more than "
                            f"foundation_width_mm = {W}")
        if self.slit_length_mm >= self.foundation_depth_mm:
            raise _fail("slit_length_mm", self.slit_length_mm,
                        f"must be smaller than foundation_depth_mm = {self.foundation_depth_mm} "
                        "(closed slit ends keep the printed part in one piece)")

    def _validate_yellow(self) -> None:
        """The yellow blades fit their cells and leave the slits room."""
        if self.yellow_semi_minor_mm > self.yellow_semi_major_mm:
            raise _fail("yellow_semi_minor_mm", self.yellow_semi_minor_mm,
                        f"must not exceed yellow_semi_major_mm = {self.yellow_semi_major_mm}")
        if self.yellow_tip_scale > 1.0:
            raise _fail("yellow_tip_scale", self.yellow_tip_scale, "must lie in (0, 1]")
        half_cell = 0.5 * min(self.yellow_cell_sizes_mm)
        need = self.yellow_semi_major_mm + self.yellow_jitter_mm + self.yellow_clearance_mm
        if need > half_cell:
            raise _fail(
                "yellow_jitter_mm", self.yellow_jitter_mm,
                f"semi-major axis + jitter + clearance = {need:g} mm must not exceed half the smallest "
                f"yellow cell, {half_cell:g} mm (fewer cells or smaller blades)",
            )

        if self.green_confined_height_mm > self.yellow_height_mm:
            raise _fail("green_confined_height_mm", self.green_confined_height_mm,
                        f"must not exceed yellow_height_mm = {self.yellow_height_mm} (the yellow blades "
                        "beside the slits are what holds the green blades upright)")

        reach = self.yellow_slit_reach_mm
        if 2.0 * (reach + self.green_clearance_mm) >= self.slit_width_mm:
            raise _fail("yellow_slit_overhang_mm", self.yellow_slit_overhang_mm,
                        f"the slit-edge yellow blades reach {reach:g} mm over each side of a "
                        f"{self.slit_width_mm:g} mm slit and must leave the green blades room")

    def _validate_green(self) -> None:
        """The green blades sit on the pin inside the slits and stay below the foundation."""
        if self.green_blade_thickness_mm > self.green_blade_width_mm:
            raise _fail("green_blade_thickness_mm", self.green_blade_thickness_mm,
                        f"must not exceed green_blade_width_mm = {self.green_blade_width_mm}")
        if self.green_lean_max_deg >= 80.0:
            raise _fail("green_lean_max_deg", self.green_lean_max_deg, "must lie in [0, 80)")
        if not -90.0 <= self.green_bend_azimuth_deg <= 90.0:
            raise _fail("green_bend_azimuth_deg", self.green_bend_azimuth_deg,
                        "must lie in [-90, 90] (0: blades bend across the slits, 90: along them)")
        if self.green_orientation_jitter_deg > 90.0:
            raise _fail("green_orientation_jitter_deg", self.green_orientation_jitter_deg, "must lie in [0, 90]")
        for i, (x0, x1) in enumerate(self.green_x_ranges_mm):
            if x1 <= x0:
                raise _fail("pin_width_mm", self.pin_width_mm,
                            f"slit {i} (x from {self.slit_bounds_x_mm[i][0]:g} to {self.slit_bounds_x_mm[i][1]:g} mm) "
                            "does not lie over the pin, so no green blade can be planted in it")
        y0, y1 = self.green_y_range_mm
        if y1 <= y0:
            raise _fail("pin_depth_mm", self.pin_depth_mm, "the slits do not lie over the pin in y")
        cell_x = min(x1 - x0 for x0, x1 in self.green_x_ranges_mm) / self.green_columns_per_slit
        cell_y = (y1 - y0) / self.green_rows_per_slit
        t, w, c = self.green_blade_thickness_mm, self.green_blade_width_mm, self.green_clearance_mm
        if t + 2 * c > cell_x or w + 2 * c > cell_y:
            raise _fail(
                "green_rows_per_slit" if w + 2 * c > cell_y else "green_columns_per_slit",
                self.green_rows_per_slit if w + 2 * c > cell_y else self.green_columns_per_slit,
                f"each green blade needs a cell of at least {t + 2 * c:g} x {w + 2 * c:g} mm "
                f"(thickness, width + clearance); the grid gives {cell_x:g} x {cell_y:g} mm",
            )
        # The pin top must stay below the foundation at the longest green length.
        travel = self.green_blade_length_mm - self.foundation_thickness_mm
        if self.max_green_length_mm >= travel:
            raise _fail("max_green_length_mm", self.max_green_length_mm,
                        f"must be below green_blade_length_mm - foundation_thickness_mm = {travel:g}")

    def _validate_frame(self) -> None:
        """The frame around the foundation holds it and the lowest pin."""
        for name, size, outer in [("frame_width_mm", self.frame_width_mm, self.foundation_width_mm),
                                  ("frame_depth_mm", self.frame_depth_mm, self.foundation_depth_mm)]:
            inner = size - 2 * self.frame_profile_mm
            if inner <= outer + 2 * self.frame_clearance_mm:
                raise _fail(name, size, f"the inside between the posts ({inner:g} mm) must be wider than "
                                        f"the foundation ({outer:g} mm) plus twice frame_clearance_mm")
        lowest = self.green_blade_length_mm + self.pin_height_mm
        if self.frame_height_mm < max(lowest, self.foundation_thickness_mm) + self.frame_profile_mm:
            raise _fail("frame_height_mm", self.frame_height_mm,
                        f"must hold the lowest pin (bottom {lowest:g} mm below the top) above the bottom rails")
        if self.frame_plate_thickness_mm > min(self.frame_profile_mm, self.foundation_thickness_mm):
            raise _fail("frame_plate_thickness_mm", self.frame_plate_thickness_mm,
                        "must not exceed frame_profile_mm nor foundation_thickness_mm")

    # ------------------------------------------------------------------ derived layout
    @property
    def slit_pitch_used_mm(self) -> float:
        """Centre-to-centre slit spacing: ``slit_pitch_mm`` or the even spacing of the bands."""
        if self.slit_pitch_mm is not None:
            return self.slit_pitch_mm
        band = (self.foundation_width_mm - self.slit_count * self.slit_width_mm) / (self.slit_count + 1)
        return band + self.slit_width_mm

    @property
    def slit_centers_x_mm(self) -> tuple[float, ...]:
        """x of each slit's centre line (slits run along y), symmetric about x = 0."""
        p = self.slit_pitch_used_mm
        return tuple((i - 0.5 * (self.slit_count - 1)) * p for i in range(self.slit_count))

    @property
    def slit_bounds_x_mm(self) -> tuple[tuple[float, float], ...]:
        """(x0, x1) of each slit opening."""
        h = 0.5 * self.slit_width_mm
        return tuple((c - h, c + h) for c in self.slit_centers_x_mm)

    @property
    def slit_bounds_y_mm(self) -> tuple[float, float]:
        """(y0, y1) of the slit openings (all slits have the same length)."""
        return (-0.5 * self.slit_length_mm, 0.5 * self.slit_length_mm)

    @property
    def band_bounds_x_mm(self) -> tuple[tuple[float, float], ...]:
        """(x0, x1) of the solid bands between and beside the slits, from -x to +x."""
        edges = [-0.5 * self.foundation_width_mm]
        for x0, x1 in self.slit_bounds_x_mm:
            edges += [x0, x1]
        edges.append(0.5 * self.foundation_width_mm)
        return tuple((edges[2 * i], edges[2 * i + 1]) for i in range(self.slit_count + 1))

    @property
    def yellow_cell_sizes_mm(self) -> tuple[float, ...]:
        """Widths of the yellow-blade cells: band columns, slit-end columns, rows along and at the ends."""
        bands = [(x1 - x0) / self.yellow_rows_per_band for x0, x1 in self.band_bounds_x_mm]
        rim = 0.5 * (self.foundation_depth_mm - self.slit_length_mm) / self.yellow_cells_per_end
        return (
            min(bands),
            self.slit_width_mm / self.yellow_columns_per_slit,
            self.slit_length_mm / self.yellow_cells_along_slit,
            rim,
        )

    @property
    def yellow_slit_reach_mm(self) -> float:
        """How far the slit-edge yellow blades reach over a slit, at most (mm; 0: not at all).

        A section at height fraction f has its centre ``yellow_slit_overhang_mm * f^2`` towards the
        slit and a half-extent of at most ``yellow_semi_major_mm * (1 + (tip_scale - 1) f)``; the
        base centre stands half a band cell (less the jitter) from the edge. The reach is largest at
        the base or the tip (convex in f), and the base never reaches the slit.
        """
        half_cell = 0.5 * self.yellow_cell_sizes_mm[0] - self.yellow_jitter_mm
        tip = self.yellow_slit_overhang_mm - half_cell + self.yellow_semi_major_mm * self.yellow_tip_scale
        return float(max(0.0, tip))

    @property
    def green_x_ranges_mm(self) -> tuple[tuple[float, float], ...]:
        """Per slit, the x range where green blades stand: the slit over the pin, less clearance and
        less the yellow blades' reach over it (:attr:`yellow_slit_reach_mm`), so the green blades'
        travel never meets a yellow blade."""
        c, hp = self.green_clearance_mm + self.yellow_slit_reach_mm, 0.5 * self.pin_width_mm
        return tuple((max(x0, -hp) + c, min(x1, hp) - c) for x0, x1 in self.slit_bounds_x_mm)

    @property
    def green_y_range_mm(self) -> tuple[float, float]:
        """The y range where green blades stand: the slit length over the pin, less clearance."""
        c, hp = self.green_clearance_mm, 0.5 * self.pin_depth_mm
        y0, y1 = self.slit_bounds_y_mm
        return (max(y0, -hp) + c, min(y1, hp) - c)

    @property
    def green_blades_per_slit(self) -> int:
        """Green blades in each slit: ``green_columns_per_slit * green_rows_per_slit``."""
        return self.green_columns_per_slit * self.green_rows_per_slit

    @property
    def green_blade_count(self) -> int:
        """All green blades."""
        return self.slit_count * self.green_blades_per_slit

    @property
    def yellow_blade_count(self) -> int:
        """All yellow blades: one per band cell and one per slit-end cell."""
        along = self.yellow_cells_along_slit + 2 * self.yellow_cells_per_end
        bands = (self.slit_count + 1) * self.yellow_rows_per_band * along
        ends = self.slit_count * self.yellow_columns_per_slit * 2 * self.yellow_cells_per_end
        return bands + ends

    @property
    def green_second_moment_mm4(self) -> float:
        """Second moment of area of a green blade for bending through its thickness, w t^3 / 12."""
        return self.green_blade_width_mm * self.green_blade_thickness_mm**3 / 12.0

    @property
    def green_bending_stiffness_n_mm2(self) -> float:
        """Bending stiffness E I of a green blade in N mm^2 (E in N/mm^2 = 1e-6 Pa)."""
        return self.green_youngs_modulus_pa * 1e-6 * self.green_second_moment_mm4

    @property
    def green_weight_n_per_mm(self) -> float:
        """Self-weight per length q = rho g A of a green blade in N/mm."""
        area_m2 = self.green_blade_width_mm * self.green_blade_thickness_mm * 1e-6
        return self.green_density_kg_m3 * self.gravity_m_s2 * area_m2 * 1e-3


_INT_FIELDS = {
    "slit_count", "yellow_rows_per_band", "yellow_cells_along_slit", "yellow_cells_per_end",
    "yellow_columns_per_slit", "yellow_section_vertices", "yellow_segments",
    "green_columns_per_slit", "green_rows_per_slit", "seed",
}
