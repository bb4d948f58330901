"""Chart card: texture, placement and visibility from all 12 viewpoints of the paper."""

from __future__ import annotations


import numpy as np
import pytest

from grasspixel.color import get_chart
from grasspixel.pixel import GrassPixelDesign
from grasspixel.scene import (
    PAPER_VIEWPOINTS,
    Camera,
    GrassMaterials,
    Viewpoint,
    build_chart_scene,
    build_scene,
    chart_board,
    iso3664_booth,
    uniform,
)


def _inside_convex(points, polygon):
    """Whether every point lies inside the convex polygon (any orientation)."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    rel = points[:, None, :] - polygon[None, :, :]
    cross = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]
    return np.all(cross >= 0, axis=1) | np.all(cross <= 0, axis=1)


def test_texture_holds_the_datasheet_reflectances_on_a_neutral_border():
    board = chart_board("spydercheckr24")
    texture = board.texture()
    chart = board.chart
    k = board.texels_per_mm
    assert texture.shape == (round(chart.height_mm * k), round(chart.width_mm * k), 3)
    for i in range(24):
        x0, y0, x1, y1 = (int(round(v * k)) for v in chart.patch_rect_mm(i))
        assert np.ptp(texture[y0:y1, x0:x1].reshape(-1, 3), axis=0).max() == 0.0
        np.testing.assert_allclose(texture[(y0 + y1) // 2, (x0 + x1) // 2], chart.reflectance_acescg[i], rtol=1e-6)
    np.testing.assert_allclose(texture[0, 0], board.border_reflectance)


def test_card_is_tilted_toward_the_camera_arc_at_the_pixel_top_height():
    board = chart_board("spydercheckr24", pixel_top_height_m=0.3)
    assert board.center_m[2] == pytest.approx(0.3)
    assert board.normal[2] == pytest.approx(np.cos(np.radians(20.0)))
    assert np.dot(board.normal[:2], [1.0, 1.0]) > 0  # faces the cameras' quadrant
    assert np.dot(np.cross(board.right, board.down), board.normal) == pytest.approx(-1.0)
    corners = board.card_corners_m()
    # The card keeps clear of the 110 mm frame footprint.
    assert np.all(corners[:, 0] + corners[:, 1] > 0.11 + 0.04 * np.sqrt(2) - 1e-9)


@pytest.mark.parametrize("chart_name", ["spydercheckr24", "colorchecker-classic"])
def test_every_paper_viewpoint_sees_all_24_patches(mitsuba, chart_name):
    mi = mitsuba
    design = GrassPixelDesign()
    booth = iso3664_booth()
    camera = Camera()
    thin = GrassMaterials(model="thin")
    smallest = np.inf
    for viewpoint in PAPER_VIEWPOINTS:
        scene = build_scene(design, 15.0, viewpoint, booth, thin, chart=chart_name)
        boxes = scene.chart_patch_boxes_px
        assert boxes.shape == (24, 4)
        # Inside the frame.
        assert np.all(boxes[:, :2] >= 0) and np.all(boxes[:, 2] <= camera.width_px)
        assert np.all(boxes[:, 3] <= camera.height_px)
        # Not overlapping the pixel window.
        x0, y0, x1, y1 = scene.pixel_window_px
        overlap = (boxes[:, 0] < x1) & (boxes[:, 2] > x0) & (boxes[:, 1] < y1) & (boxes[:, 3] > y0)
        assert not overlap.any(), f"{viewpoint}: patches {np.flatnonzero(overlap)} overlap the pixel window"
        # Every box lies on its own patch (all its pixels), and covers a fair part of it.
        quads = scene.chart_patch_quads_px
        for box, quad in zip(boxes, quads):
            w, h = box[2] - box[0], box[3] - box[1]
            smallest = min(smallest, w, h)
            corners = np.array([[box[0], box[1]], [box[2], box[1]], [box[2], box[3]], [box[0], box[3]]], float)
            assert _inside_convex(corners, quad).all(), f"{viewpoint}: a patch box leaves its patch"
            edges = np.roll(quad, -1, axis=0) - quad
            quad_area = 0.5 * abs(np.sum(quad[:, 0] * np.roll(quad[:, 1], -1) - np.roll(quad[:, 0], -1) * quad[:, 1]))
            assert w * h > 0.25 * quad_area
        # Camera rays to points near every patch corner reach the card unobstructed.
        loaded = mi.load_dict(scene.to_mitsuba(window_px=(0, 0, 8, 8), spp=1))
        centers = scene.chart.patch_quads_m().mean(axis=1, keepdims=True)
        # Mitsuba's scene is in millimetres around the pixel top (SceneFrame).
        targets = scene.frame.points((centers + 0.9 * (scene.chart.patch_quads_m() - centers)).reshape(-1, 3))
        origin = scene.frame.points(viewpoint.position_m())
        direction = targets - origin
        distance = np.linalg.norm(direction, axis=1)
        direction /= distance[:, None]
        ray = mi.Ray3f(mi.Point3f(*[np.full(len(targets), c, np.float32) for c in origin]),
                       mi.Vector3f(*[np.ascontiguousarray(direction[:, i], np.float32) for i in range(3)]))
        hit = np.array(loaded.ray_intersect(ray).t)
        np.testing.assert_allclose(hit, distance, rtol=1e-4, err_msg=f"{viewpoint}: a patch is hidden")
        # And nothing (card, lamp) stands between the camera and the pixel: the ray to the
        # foundation-top centre meets its first surface among the blades, within 3 cm of the top
        # (or later: along the slits it can pass down a slit).
        ray_to_top = scene.frame.points(scene.target_m) - origin
        distance_top = np.linalg.norm(ray_to_top)
        hit_top = loaded.ray_intersect(
            mi.Ray3f(mi.Point3f(*origin.tolist()), mi.Vector3f(*(ray_to_top / distance_top).tolist()))
        )
        assert float(np.array(hit_top.t).reshape(-1)[0]) > distance_top - 30.0, viewpoint
    print(f"{chart_name}: smallest projected patch box {smallest} px")
    assert smallest >= 10


def test_rendered_chart_reads_back_its_reflectances_in_the_patch_boxes(mitsuba):
    """Chart alone under a uniform white sky: each patch box shows its own patch (orientation)."""
    mi = mitsuba
    scene = build_chart_scene(Viewpoint(1.0, 30.0), uniform((1.0, 1.0, 1.0)))
    assert scene.exposure == pytest.approx(1.0, rel=1e-5)
    window = scene.chart_window_px
    image = np.array(mi.render(mi.load_dict(scene.to_mitsuba(window_px=window, spp=16, seed=3))))
    reflectance = get_chart("spydercheckr24").reflectance_acescg
    means = []
    for box in scene.chart_patch_boxes_px:
        w, h = box[2] - box[0], box[3] - box[1]
        xs = slice(box[0] + w // 4 - window[0], box[2] - w // 4 - window[0])
        ys = slice(box[1] + h // 4 - window[1], box[3] - h // 4 - window[1])
        means.append(image[ys, xs].reshape(-1, 3).mean(axis=0))
    means = np.array(means)
    # A diffuse card under a uniform sky of radiance 1 has radiance = reflectance (the card also
    # hides part of the sky from itself: no, it is flat and one-sided, so nothing is hidden).
    np.testing.assert_allclose(means, reflectance, rtol=0.02, atol=0.002)
