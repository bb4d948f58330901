"""build_pixel: part geometry against the design, slits, tip heights, bent green grass, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from grasspixel.errors import InputError
from grasspixel.pixel import GrassPixelDesign, build_pixel, clear_caches, solve_green_grass

PAPER_DESIGN = GrassPixelDesign()
SWEEP_MM = np.round(np.arange(0.0, 15.0 + 1e-9, 0.75), 2)


@pytest.fixture(scope="module")
def sweep():
    return {float(g): build_pixel(PAPER_DESIGN, float(g)) for g in SWEEP_MM}


def _in_slit_footprint(xy, design, margin=1e-9):
    y0, y1 = design.slit_bounds_y_mm
    inside_y = (xy[:, 1] >= y0 - margin) & (xy[:, 1] <= y1 + margin)
    inside_x = np.zeros(len(xy), dtype=bool)
    for x0, x1 in design.slit_bounds_x_mm:
        inside_x |= (xy[:, 0] >= x0 - margin) & (xy[:, 0] <= x1 + margin)
    return inside_x & inside_y


def test_parts_and_bounding_boxes(sweep):
    pixel = sweep[7.5]
    assert list(pixel.parts) == ["yellow", "green", "pin", "frame"]
    d = PAPER_DESIGN
    lo, hi = pixel.parts["yellow"].bounds()
    assert lo[2] == pytest.approx(-d.foundation_thickness_mm, abs=1e-12)
    assert hi[2] == pytest.approx(d.yellow_height_mm, abs=1e-12)
    half = 0.5 * d.foundation_width_mm
    # The foundation spans its footprint exactly; a leaning blade may overhang by its lean.
    assert -half - d.yellow_lean_mm <= lo[0] <= -half and half <= hi[0] <= half + d.yellow_lean_mm
    assert -half - d.yellow_lean_mm <= lo[1] <= -half and half <= hi[1] <= half + d.yellow_lean_mm

    lo, hi = pixel.parts["pin"].bounds()
    top = pixel.free_length_mm - d.green_blade_length_mm
    np.testing.assert_allclose(lo, [-12.0, -12.0, top - 65.0], atol=1e-12)
    np.testing.assert_allclose(hi, [12.0, 12.0, top], atol=1e-12)
    assert hi[2] < -d.foundation_thickness_mm  # the pin stays below the foundation

    lo, hi = pixel.parts["frame"].bounds()
    np.testing.assert_allclose(lo, [-55.0, -55.0, -300.0], atol=1e-12)
    np.testing.assert_allclose(hi, [55.0, 55.0, 0.0], atol=1e-12)

    lo, hi = pixel.parts["green"].bounds()
    assert lo[2] == pytest.approx(top, abs=1e-9)  # the roots stand on the pin top
    assert hi[2] == pytest.approx(7.5, abs=0.01)
    assert np.all(np.abs(lo[:2]) < half) and np.all(np.abs(hi[:2]) < half)


def test_slit_widths_and_lengths_measured_on_the_foundation_mesh(sweep):
    mesh = sweep[0.0].parts["yellow"]
    normals = mesh.face_normals()
    centroids = mesh.vertices[mesh.faces].mean(axis=1)
    below_top = centroids[:, 2] < 0.0
    half = 0.5 * PAPER_DESIGN.foundation_width_mm
    inner = below_top & (np.abs(centroids[:, 0]) < half - 1e-6) & (np.abs(centroids[:, 1]) < half - 1e-6)
    # Slit walls: vertical faces inside the footprint. The left wall of a slit faces +x.
    left = np.unique(np.round(centroids[inner & (normals[:, 0] > 0.999), 0], 9))
    right = np.unique(np.round(centroids[inner & (normals[:, 0] < -0.999), 0], 9))
    assert len(left) == len(right) == 3
    np.testing.assert_allclose(right - left, [5.70] * 3, atol=1e-9)
    np.testing.assert_allclose(0.5 * (left + right), PAPER_DESIGN.slit_centers_x_mm, atol=1e-9)
    ends = np.unique(np.round(centroids[inner & (np.abs(normals[:, 1]) > 0.999), 1], 9))
    np.testing.assert_allclose(ends, [-12.0, 12.0], atol=1e-9)
    # Real openings: no top or bottom face over a slit.
    flat = np.abs(normals[:, 2]) > 0.999
    assert not np.any(_in_slit_footprint(centroids[flat & (centroids[:, 2] <= 1e-9), :2], PAPER_DESIGN, margin=-1e-6))


def test_yellow_part_is_one_closed_solid_of_the_right_volume(sweep):
    mesh = sweep[0.0].parts["yellow"]
    d = PAPER_DESIGN
    assert mesh.is_watertight() and mesh.degenerate_face_count() == 0
    m = d.yellow_section_vertices
    section = 0.5 * m * np.sin(2 * np.pi / m) * d.yellow_semi_major_mm * d.yellow_semi_minor_mm
    k = d.yellow_tip_scale
    blade = section * d.yellow_height_mm * (1 + k + k * k) / 3
    foundation = (d.foundation_width_mm * d.foundation_depth_mm - d.slit_count * d.slit_width_mm * d.slit_length_mm) * d.foundation_thickness_mm
    assert mesh.volume() == pytest.approx(foundation + d.yellow_blade_count * blade, rel=1e-9)
    # Consistent outward winding everywhere: the top (with the blade sockets) faces up, the bottom down.
    v = mesh.vertices[mesh.faces]
    normals = mesh.face_normals()
    assert np.all(normals[np.all(np.abs(v[:, :, 2]) < 1e-12, axis=1), 2] > 0.999)
    assert np.all(normals[np.all(np.abs(v[:, :, 2] + d.foundation_thickness_mm) < 1e-12, axis=1), 2] < -0.999)
    # Euler characteristic of a closed surface of genus = number of slits: V - E + F = 2 - 2g.
    edges, _, _ = mesh.edge_use_counts()
    assert mesh.vertex_count - len(edges) + mesh.face_count == 2 - 2 * d.slit_count


def test_yellow_tips_are_at_10_mm(sweep):
    mesh = sweep[0.0].parts["yellow"]
    z = mesh.vertices[:, 2]
    at_tip = np.isclose(z, 10.0, atol=1e-12)
    assert z.max() == pytest.approx(10.0, abs=1e-12)
    # Every blade has its whole tip cap (section + centre) at 10.0 mm.
    assert at_tip.sum() == PAPER_DESIGN.yellow_blade_count * (PAPER_DESIGN.yellow_section_vertices + 1)
    # Blades stand on solid foundation only: every base vertex on z = 0 lies outside the slits.
    assert not np.any(_in_slit_footprint(mesh.vertices[np.abs(z) < 1e-12, :2], PAPER_DESIGN, margin=-1e-6))


def test_highest_green_point_equals_requested_length_over_the_sweep(sweep):
    for g, pixel in sweep.items():
        top = pixel.parts["green"].bounds()[1][2]
        assert abs(top - g) < 0.01, (g, top)
        assert pixel.green.highest_point_mm == pytest.approx(top, abs=1e-12)
    # Flush at 0: every tip at the foundation top, in the slits.
    flush = sweep[0.0]
    assert flush.free_length_mm == 0.0
    assert flush.parts["green"].bounds()[1][2] == pytest.approx(0.0, abs=1e-12)


def test_pin_rises_with_the_green_length(sweep):
    free = np.array([sweep[float(g)].free_length_mm for g in SWEEP_MM])
    assert np.all(np.diff(free) > 0.0)
    # Bending lowers every tip, so the free length is never below the green length less the
    # half-thickness a tilted section adds.
    assert np.all(free >= SWEEP_MM - 0.5 * PAPER_DESIGN.green_blade_thickness_mm - 1e-6)


def test_more_free_length_means_more_sag(sweep):
    deflection = np.array([sweep[float(g)].green.tip_deflection_mm for g in SWEEP_MM[1:]])
    curvature = sweep[0.0].green_blades.curvature_per_mm
    # Blades whose natural shape bends one way throughout (lean and curl alike) sag more and more.
    # (A blade that leans and then curls back past the vertical brings its weight over the clamp,
    # so its sag passes through zero at some length, as a real one's would.)
    one_way = curvature >= 0.0
    assert one_way.sum() > 40
    assert np.all(np.diff(deflection[:, one_way], axis=0) > 0.0)
    # The grass as a whole sags more the longer it is.
    assert np.all(np.diff(deflection.mean(axis=1)) > 0.0)


def test_straight_leaning_blades_sag_as_length_to_the_fourth():
    # Without natural curl a leaning blade is a cantilever under the load q sin(lean): in the
    # small-deflection regime its sag grows as L^4, so doubling the free length gives ~16x.
    design = dataclasses.replace(PAPER_DESIGN, green_curvature_max_per_mm=0.0, green_lean_length_mm=0.2)
    short, long = solve_green_grass(design, 7.0), solve_green_grass(design, 14.0)
    lean = build_pixel(design, 7.0).green_blades.lean_rad
    leaning = lean > np.deg2rad(3.0)
    ratio = long.tip_deflection_mm[leaning] / short.tip_deflection_mm[leaning]
    scale = (long.free_length_mm / short.free_length_mm) ** 4
    np.testing.assert_allclose(ratio, scale, rtol=0.05)
    # and its size is q sin(lean) L^4 / (8 EI) to first order.
    q, ei = design.green_weight_n_per_mm, design.green_bending_stiffness_n_mm2
    expected = q * np.sin(lean[leaning]) * long.free_length_mm**4 / (8 * ei)
    np.testing.assert_allclose(long.tip_deflection_mm[leaning], expected, rtol=0.05)


def test_blade_shape_changes_with_free_length(sweep):
    # The lean and the curl show more the longer the free part: the tip's horizontal reach grows.
    reach = np.array([np.abs(sweep[float(g)].green.center_offset_mm[:, -1]) for g in SWEEP_MM])
    assert np.all(np.diff(reach.mean(axis=1)) > 0.0)


def test_green_blades_are_straight_inside_the_slits(sweep):
    d = PAPER_DESIGN
    for g in (0.0, 7.5, 15.0):
        v = sweep[g].parts["green"].vertices
        inside = (v[:, 2] <= 0.0) & (v[:, 2] >= -d.foundation_thickness_mm)
        assert np.all(_in_slit_footprint(v[inside, :2], d))
        below = v[:, 2] < -d.foundation_thickness_mm
        assert np.all(np.abs(v[below, :2]) <= 12.0)  # over the pin
        # Nothing green enters the foundation from above.
        assert np.all((v[:, 2] >= 0.0) | _in_slit_footprint(v[:, :2], d))


def test_green_mesh_topology_is_fixed_and_sane(sweep):
    faces = sweep[0.0].parts["green"].faces
    d = PAPER_DESIGN
    for pixel in sweep.values():
        mesh = pixel.parts["green"]
        np.testing.assert_array_equal(mesh.faces, faces)
        assert mesh.is_watertight() and mesh.degenerate_face_count() == 0
    mesh = sweep[15.0].parts["green"]
    per_blade = mesh.face_count // d.green_blade_count
    blade_volumes = [
        mesh.__class__(mesh.vertices, mesh.faces[b * per_blade : (b + 1) * per_blade]).volume()
        for b in range(d.green_blade_count)
    ]
    expected = d.green_blade_width_mm * d.green_blade_thickness_mm * d.green_blade_length_mm
    np.testing.assert_allclose(blade_volumes, expected, rtol=0.01)  # every blade outward, inextensible


def test_every_part_is_closed_and_outward(sweep):
    for name, mesh in sweep[15.0].parts.items():
        assert mesh.is_watertight(), name
        assert mesh.degenerate_face_count() == 0, name
        assert mesh.volume() > 0.0, name
        assert not mesh.vertices.flags.writeable  # cached, shared: read-only


def test_same_seed_same_blades_other_seed_other_blades():
    first = build_pixel(PAPER_DESIGN, 9.0)
    clear_caches()
    again = build_pixel(GrassPixelDesign(), 9.0)
    for name in first.parts:
        assert first.parts[name] is not again.parts[name]
        np.testing.assert_array_equal(first.parts[name].vertices, again.parts[name].vertices)
        np.testing.assert_array_equal(first.parts[name].faces, again.parts[name].faces)
    other = build_pixel(dataclasses.replace(PAPER_DESIGN, seed=1), 9.0)
    assert other.parts["green"].faces.shape == first.parts["green"].faces.shape
    assert np.abs(other.parts["green"].vertices - first.parts["green"].vertices).max() > 0.1
    assert np.abs(other.yellow_blades.center_mm - first.yellow_blades.center_mm).max() > 0.05
    assert other.parts["green"].bounds()[1][2] == pytest.approx(9.0, abs=0.01)


def test_changed_dimensions_follow_through():
    d = dataclasses.replace(PAPER_DESIGN, slit_width_mm=4.0, slit_count=2, yellow_height_mm=8.0,
                            max_green_length_mm=20.0, green_rows_per_slit=8, yellow_columns_per_slit=2)
    pixel = build_pixel(d, 20.0)
    assert pixel.parts["yellow"].bounds()[1][2] == pytest.approx(8.0)
    assert pixel.parts["green"].bounds()[1][2] == pytest.approx(20.0, abs=0.01)
    assert pixel.parts["yellow"].is_watertight()
    assert pixel.green_blades.root_mm.shape == (2 * 4 * 8, 2)


def test_blades_can_bend_along_the_slits():
    design = dataclasses.replace(PAPER_DESIGN, green_bend_azimuth_deg=90.0, green_columns_per_slit=3,
                                 green_rows_per_slit=6, green_orientation_jitter_deg=10.0)
    pixel = build_pixel(design, 12.0)
    n = pixel.green_blades.bend_direction
    assert np.mean(np.abs(n[:, 1])) > 0.9
    assert pixel.parts["green"].bounds()[1][2] == pytest.approx(12.0, abs=0.01)
    v = pixel.parts["green"].vertices
    inside = (v[:, 2] <= 0.0) & (v[:, 2] >= -design.foundation_thickness_mm)
    assert np.all(_in_slit_footprint(v[inside, :2], design))


@pytest.mark.parametrize("bad", [-0.1, 15.01, float("nan"), float("inf"), "long"])
def test_green_length_outside_range_is_a_clear_error(bad):
    with pytest.raises(InputError) as info:
        build_pixel(PAPER_DESIGN, bad)
    message = str(info.value)
    assert message.startswith(f"green_length_mm = {bad!r}: must")
    assert "[0, 15]" in message or "must be a number" in message


def test_solve_green_grass_reports_the_pin_position():
    shape = solve_green_grass(PAPER_DESIGN, 12.0)
    assert shape.pin_top_z_mm == pytest.approx(shape.free_length_mm - PAPER_DESIGN.green_blade_length_mm)
    assert shape.highest_point_mm == pytest.approx(12.0, abs=1e-3)
