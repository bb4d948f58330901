"""The yellow grass as printed: plan cover, side opacity, and no blade in another or in the green's way."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from grasspixel.errors import InputError
from grasspixel.pixel import GrassPixelDesign, build_pixel
from grasspixel.pixel.coverage import (
    inside_yellow_blades,
    slit_hidden_share,
    yellow_blade_sections,
    yellow_plan_cover,
    yellow_ray_hits,
    yellow_side_opacity,
)

DESIGN = GrassPixelDesign()
# The yellow field before issue 10: 164 blades tapering to 45 % (its lean, then in any direction,
# now goes along the slits as the design's does).
SPARSE = dataclasses.replace(
    DESIGN, yellow_rows_per_band=2, yellow_cells_along_slit=12, yellow_cells_per_end=2,
    yellow_columns_per_slit=3, yellow_jitter_mm=0.3, yellow_lean_mm=1.0, yellow_clearance_mm=0.1,
    yellow_slit_overhang_mm=0.0, yellow_outer_lean_mm=0.0, yellow_tip_scale=0.45,
)


def _solid_area_mm2(d: GrassPixelDesign) -> float:
    return d.foundation_width_mm * d.foundation_depth_mm - d.slit_count * d.slit_width_mm * d.slit_length_mm


def _polygon_area_mm2(d: GrassPixelDesign) -> float:
    m = d.yellow_section_vertices
    return 0.5 * m * math.sin(2 * math.pi / m) * d.yellow_semi_major_mm * d.yellow_semi_minor_mm


def test_plan_cover_of_upright_blades_is_their_base_area():
    # Without lean a tapering blade's plan view is its base polygon: cover = N A / solid area.
    upright = dataclasses.replace(DESIGN, yellow_lean_mm=0.0, yellow_slit_overhang_mm=0.0, yellow_outer_lean_mm=0.0)
    expected = upright.yellow_blade_count * _polygon_area_mm2(upright) / _solid_area_mm2(upright)
    # raster of 0.05 mm: the error is the boundary's share, about perimeter x 0.05 / 4 per blade
    assert yellow_plan_cover(upright, resolution_mm=0.05, height_samples=3) == pytest.approx(expected, rel=0.03)
    assert expected == pytest.approx(0.339, abs=0.001)  # 608 blades x 0.397 mm^2 / 712 mm^2


def test_plan_cover_of_the_design():
    # Leaning blades sweep their sections sideways: the design covers two thirds of the
    # solid top from above (the sparse field of 164 blades covered 13 %), more than its bases.
    cover = yellow_plan_cover(DESIGN, resolution_mm=0.1, height_samples=11)
    upright = DESIGN.yellow_blade_count * _polygon_area_mm2(DESIGN) / _solid_area_mm2(DESIGN)
    assert upright < cover < 0.7
    assert cover == pytest.approx(0.66, abs=0.03)
    assert yellow_plan_cover(SPARSE, resolution_mm=0.1, height_samples=11) < 0.15


def test_ray_caster_against_a_row_of_round_posts():
    # Upright round posts (32-gons, no taper) in a band: a ray along the band (theta = 90) hits
    # exactly when it passes within a post radius of a post column (its path is longer than a row
    # pitch), so the share of hits is the covered share of the x range the rays start in.
    d = dataclasses.replace(DESIGN, yellow_semi_minor_mm=0.45, yellow_tip_scale=1.0, yellow_lean_mm=0.0,
                            yellow_slit_overhang_mm=0.0, yellow_section_vertices=32)
    rng = np.random.default_rng(1)
    x0, x1 = d.band_bounds_x_mm[1]
    columns = x0 + (np.arange(d.yellow_rows_per_band) + 0.5) * (x1 - x0) / d.yellow_rows_per_band
    start_x = rng.uniform(x0 + 0.3, x1 - 0.3, 4000)
    start = np.column_stack([start_x, np.full(4000, -6.0), np.full(4000, 5.0)])
    hits = yellow_ray_hits(d, start, np.array([0.0, 1.0, 0.0]), 3.0)
    r = 0.45 * math.cos(math.pi / 32)  # the inradius bounds it; the 32-gon is within 0.5 % of round
    expected = np.any(np.abs(start_x[:, None] - columns[None, :]) <= r, axis=1)
    assert np.mean(hits != expected) < 0.01


def test_side_opacity_of_the_design():
    # A line of sight at 25 deg (the camera at 3 m) across 5 mm of the field meets a blade in 93 of
    # 100 cases across the slits (theta = 0; the columns' different leans close the grid's lanes)
    # and in 3 of 4 along them; the sparse field of 164 blades let 60 % through.
    n = 1500
    sigma = math.sqrt(0.25 / n)
    across = yellow_side_opacity(DESIGN, 25.0, 0.0, 5.0, n)
    along = yellow_side_opacity(DESIGN, 25.0, 90.0, 5.0, n)
    assert across == pytest.approx(0.935, abs=4 * sigma)
    assert along == pytest.approx(0.76, abs=4 * sigma)
    assert yellow_side_opacity(SPARSE, 25.0, 0.0, 5.0, n) < 0.45


def test_slits_are_hidden_until_the_green_nears_the_tips():
    # What the Table 4 curve needs: from 25 deg a green tip low in a slit is hidden (the yellow
    # wall between the camera and the slit), one near the tips is in view.
    # (0.05 mm steps: a fifth of the thinnest tip)
    hidden = [slit_hidden_share(DESIGN, h, 25.0, 0.0, 300, step_mm=0.05) for h in (0.0, 5.0, 9.0)]
    assert hidden[0] > 0.9 and hidden[1] > 0.9 and hidden[2] < 0.5
    assert slit_hidden_share(SPARSE, 0.0, 25.0, 0.0, 300, step_mm=0.05) < 0.6


def _surface_points(d: GrassPixelDesign, heights: int = 41):
    """Points on every yellow blade's side: its sections' vertices and edge midpoints at many heights."""
    sections, blades = yellow_blade_sections(d)
    n, s1, m, _ = sections.shape
    f = np.linspace(0.0, 1.0, heights) * (s1 - 1)
    k = np.minimum(np.floor(f).astype(int), s1 - 2)
    t = (f - k)[None, :, None, None]
    rings = sections[:, k] * (1 - t) + sections[:, k + 1] * t  # (n, heights, m, 3)
    mid = 0.5 * (rings + np.roll(rings, -1, axis=2))
    points = np.concatenate([rings, mid], axis=2)
    return points.reshape(n, -1, 3)


def test_no_yellow_blade_enters_another():
    d = DESIGN
    points = _surface_points(d)
    sections, _ = yellow_blade_sections(d)
    lo = sections[..., :2].reshape(len(sections), -1, 2).min(axis=1)
    hi = sections[..., :2].reshape(len(sections), -1, 2).max(axis=1)
    for a in range(len(points)):
        near = np.flatnonzero(np.all(lo <= hi[a], axis=1) & np.all(hi >= lo[a], axis=1))
        near = near[near != a]
        if len(near) == 0:
            continue
        # shrink each point a hair towards its own blade's axis so that touching is not counted
        p = points[a]
        pi = np.repeat(np.arange(len(p)), len(near))
        bi = np.tile(near, len(p))
        inside = inside_yellow_blades(d, p[pi], bi)
        assert not inside.any(), f"yellow blade {a} enters blade {bi[inside][0]}"


def test_the_yellow_blades_stay_out_of_the_green_blades_travel():
    d = DESIGN
    assert d.yellow_slit_reach_mm > 0.3  # the edge blades do lean over the slits
    points = _surface_points(d).reshape(-1, 3)
    green_ranges = d.green_x_ranges_mm
    y0, y1 = d.green_y_range_mm
    for x0, x1 in green_ranges:
        inside = (points[:, 0] > x0) & (points[:, 0] < x1) & (points[:, 1] > y0) & (points[:, 1] < y1)
        assert not inside.any()
    # The yellow reaches over each slit by at most the design's bound, and some blade by that much.
    reach = []
    for (s0, s1) in d.slit_bounds_x_mm:
        over = (points[:, 0] > s0) & (points[:, 0] < s1) & (points[:, 1] > y0) & (points[:, 1] < y1)
        depth = np.minimum(points[over, 0] - s0, s1 - points[over, 0])
        reach.append(depth.max())
    assert max(reach) <= d.yellow_slit_reach_mm + 1e-9
    assert max(reach) > 0.9 * d.yellow_slit_reach_mm
    # Every green blade, at every length: below the yellow tips it stays in its slit's core (the
    # green x range, which no yellow blade enters); above them it is above every yellow blade.
    for length in np.arange(0.0, 15.0 + 1e-9, 0.75):
        mesh = build_pixel(d, float(length)).parts["green"]
        v = mesh.vertices
        edges = mesh.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        samples = np.concatenate([v, 0.5 * (v[edges[:, 0]] + v[edges[:, 1]])])
        low = samples[samples[:, 2] < d.yellow_height_mm]
        in_core = np.zeros(len(low), dtype=bool)
        for x0, x1 in green_ranges:
            in_core |= (low[:, 0] >= x0 - 1e-9) & (low[:, 0] <= x1 + 1e-9)
        assert in_core.all(), length


def test_coverage_inputs_are_checked():
    with pytest.raises(InputError, match="elevation_deg"):
        yellow_side_opacity(DESIGN, 95.0)
    with pytest.raises(InputError, match="path_mm"):
        yellow_side_opacity(DESIGN, 60.0, path_mm=10.0)
    with pytest.raises(InputError, match="height_mm"):
        slit_hidden_share(DESIGN, 12.0)
