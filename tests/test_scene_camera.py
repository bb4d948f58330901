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


def test_a_viewpoint_carries_its_room_outside_its_description():
    """The room names the viewpoint in the results (its key, as LabSeries.key) but is no part of the
    position's description: a scene's description, and so every render cache key, is the same with
    or without it (the scene describes its environment itself)."""
    from grasspixel.scene import build_scene, environment_from_name
    from grasspixel.pixel import GrassPixelDesign

    view = Viewpoint(3.0, 60.0, room="iso3664")
    assert (view.key, view.label) == (("iso3664", 3.0, 60.0), "iso3664 d=3 theta=60")
    assert Viewpoint.from_key(view.key) == view
    assert view.describe() == Viewpoint(3.0, 60.0).describe() == {"distance_m": 3.0, "angle_deg": 60.0,
                                                                   "height_m": 1.7}
    booth = environment_from_name("iso3664")
    assert (build_scene(GrassPixelDesign(), 7.5, view, booth, chart=None).describe()
            == build_scene(GrassPixelDesign(), 7.5, Viewpoint(3.0, 60.0), booth, chart=None).describe())


@pytest.mark.parametrize("fields, message", [
    ((0.0, 0.0), "distance_m: 0.0 is not allowed; expected a number > 0 and <= 100 (m)"),
    ((1.0, 400.0), "angle_deg: 400.0 is not allowed; expected a number >= -360 and <= 360 (deg)"),
    ((1.0, 0.0, -1.0), "height_m: -1.0 is not allowed; expected a number > 0 and <= 20 (m)"),
    ((1.0, 0.0, 1.7, " "), "room: ' ' is not allowed; expected a non-empty name (room)"),
])
def test_a_viewpoint_obeys_the_one_rule_of_each_field(fields, message):
    with pytest.raises(InputError) as error:
        Viewpoint(*fields)
    assert str(error.value) == message


def test_one_reader_reads_every_form_of_a_viewpoint():
    """Text (--viewpoint D,T; D:T), a list ([d, theta] or a seat's [d, theta, eye height]) and a table
    (options, a session's [[viewpoint]]) give the same Viewpoint, each part checked by its rule and
    named as the input names it."""
    from grasspixel.errors import ConfigError
    from grasspixel.scene.camera import read_viewpoint

    expected = Viewpoint(2.0, 30.0)
    assert read_viewpoint("2,30", "--viewpoint") == read_viewpoint(" 2 : 30 ", "--viewpoints") == expected
    assert read_viewpoint([2, 30], "calibration.holdout[0]") == expected
    assert read_viewpoint({"distance_m": 2, "angle_deg": 30, "room": "park"}, "v").key == ("park", 2.0, 30.0)
    assert read_viewpoint([2, 30, 1.2], "display.seats[0]", height_quantity="eye_height_m").height_m == 1.2
    cases = [
        (("2,x", "--viewpoint"), {}, "--viewpoint: '2,x' is not D,T (distance in m, angle in degrees), e.g. 1,30"),
        (("0,30", "--viewpoint"), {}, "--viewpoint distance: 0.0 is not allowed; expected a number > 0 and <= 100 (m)"),
        (([2, 30, 9.0], "display.seats[1]"), {"height_quantity": "eye_height_m"},
         "display.seats[1][2]: 9.0 is not allowed; expected a number >= 0.5 and <= 3 (m)"),
        (({"distance_m": 2, "angle_deg": 400}, "viewpoint[0]"), {},
         "viewpoint[0].angle_deg: 400 is not allowed; expected a number >= -360 and <= 360 (deg)"),
        (({"distance_m": 2, "angle_deg": 0, "room": ""}, "viewpoint[0]"), {"names": {"room": "viewpoint[0].environment"}},
         "viewpoint[0].environment: '' is not allowed; expected a non-empty name (room)"),
        (({"distance_m": -1, "angle_deg": 0}, "options"), {"names": {"distance_m": "--distance-m"}},
         "--distance-m: -1 is not allowed; expected a number > 0 and <= 100 (m)"),
        (({"angle_deg": 0}, "viewpoint[0]"), {}, "viewpoint[0].distance_m: missing; expected a number > 0 and <= 100 (m)"),
    ]
    for (value, name), options, message in cases:
        with pytest.raises(ConfigError) as error:
            read_viewpoint(value, name, ConfigError, **options)
        assert str(error.value) == message
