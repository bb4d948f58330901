"""Camera geometry: the numpy projection agrees with Mitsuba's perspective sensor."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasspixel.errors import InputError
from grasspixel.scene.camera import PAPER_VIEWPOINTS, Camera, Viewpoint


def test_paper_viewpoints_follow_the_frame_convention():
    assert len(PAPER_VIEWPOINTS) == 12
    on_x = Viewpoint(3.0, 0.0).position_m()
    on_y = Viewpoint(3.0, 90.0).position_m()
    np.testing.assert_allclose(on_x, [3.0, 0.0, 1.7], atol=1e-12)
    np.testing.assert_allclose(on_y, [0.0, 3.0, 1.7], atol=1e-12)
    diagonal = Viewpoint(2.0, 30.0).position_m()
    assert math.hypot(diagonal[0], diagonal[1]) == pytest.approx(2.0)
    assert math.degrees(math.atan2(diagonal[1], diagonal[0])) == pytest.approx(30.0)


def test_field_of_view_from_sensor_width_and_focal_length():
    camera = Camera()
    assert camera.fov_x_deg == pytest.approx(math.degrees(2 * math.atan(23.6 / 70.0)))
    # The target lands exactly on the image centre.
    target = (0.0, 0.0, 0.3)
    for viewpoint in PAPER_VIEWPOINTS:
        centre = camera.project([target], viewpoint, target)[0]
        np.testing.assert_allclose(centre, [1235.0, 818.0], atol=1e-9)


def test_project_orientation_world_up_is_image_up_and_left_right():
    camera = Camera()
    viewpoint = Viewpoint(1.0, 0.0)  # on +x, looking toward -x: world +y is on the image's right
    target = (0.0, 0.0, 0.3)
    points = camera.project([(0, 0, 0.35), (0, 0.05, 0.3)], viewpoint, target)
    assert points[0, 1] < 818.0  # higher in the world is higher (smaller y) in the image
    assert points[1, 0] > 1235.0


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_viewpoint_rejects_bad_distance(value):
    with pytest.raises(InputError, match="distance_m"):
        Viewpoint(value, 0.0)


def test_window_validation_names_the_bad_value():
    camera = Camera()
    with pytest.raises(InputError, match="window_px"):
        camera.check_window((10, 10, 5, 20))
    with pytest.raises(InputError, match="window_px"):
        camera.check_window((0, 0, 2471, 10))
    assert camera.check_window(None) == (0, 0, 2470, 1636)


def test_projection_matches_mitsuba_sensor_within_half_a_pixel(mitsuba):
    """Render a small emitting sphere at known 3D points; its image centroid must match project()."""
    mi = mitsuba
    camera = Camera()
    target = np.array([0.0, 0.0, 0.3])
    cases = [
        (Viewpoint(1.0, 0.0), (0.0, 0.0, 0.3)),
        (Viewpoint(1.0, 30.0), (0.12, -0.25, 0.42)),
        (Viewpoint(3.0, 60.0), (-0.4, 0.5, 0.1)),
        (Viewpoint(2.0, 90.0), (0.3, 0.2, 0.05)),
    ]
    radius_m = 0.002
    worst = 0.0
    for viewpoint, point in cases:
        predicted = camera.project([point], viewpoint, target)[0]
        half = 16
        x0, y0 = int(round(predicted[0])) - half, int(round(predicted[1])) - half
        window = (x0, y0, x0 + 2 * half, y0 + 2 * half)
        scene = mi.load_dict(
            {
                "type": "scene",
                "integrator": {"type": "path", "max_depth": 2},
                "sensor": camera.to_mitsuba(viewpoint, target, window_px=window, spp=64, seed=1),
                "ball": {
                    "type": "sphere",
                    "center": list(point),
                    "radius": radius_m * np.linalg.norm(viewpoint.position_m() - point) / 1.0,
                    "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 1.0}},
                },
            }
        )
        image = np.array(mi.render(scene))[..., 1]
        assert image.shape == (2 * half, 2 * half)
        weights = image / image.sum()
        ys, xs = np.mgrid[0 : 2 * half, 0 : 2 * half]
        centroid = np.array([(weights * (xs + 0.5)).sum() + x0, (weights * (ys + 0.5)).sum() + y0])
        worst = max(worst, float(np.abs(centroid - predicted).max()))
    print(f"worst projection error {worst:.4f} px")
    assert worst < 0.5, f"projection differs from Mitsuba by {worst:.3f} px"
