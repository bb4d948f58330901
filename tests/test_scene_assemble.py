"""Scene assembly: placement of the meshes, windows, the Mitsuba dictionary and describe()."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from grasspixel.errors import InputError
from grasspixel.pixel import GrassPixelDesign, build_pixel
from grasspixel.scene import (
    PIXEL_SHAPE_IDS,
    Camera,
    GrassMaterials,
    Viewpoint,
    build_chart_scene,
    build_scene,
    classroom,
    iso3664_booth,
    uniform,
)


PAPER_DESIGN = GrassPixelDesign()


def test_meshes_are_placed_in_metres_with_the_foundation_top_on_the_axis():
    scene = build_scene(PAPER_DESIGN, 15.0, Viewpoint(1.0, 0.0), iso3664_booth())
    parts = scene.pixel_parts_m()
    assert set(parts) == {"yellow", "green", "pin", "frame"}
    yellow = parts["yellow"][0]
    # Foundation 33.5 mm square centred on the z axis; its top (the yellow base) at 0.30 m. (The
    # blades above it lean outwards over its edges, so the foundation is measured below its top.)
    body = yellow[yellow[:, 2] <= 0.30 + 1e-9]
    np.testing.assert_allclose([body[:, 0].min(), body[:, 0].max()], [-0.01675, 0.01675], atol=2e-4)
    frame = parts["frame"][0]
    assert frame[:, 2].min() == pytest.approx(0.0, abs=1e-9)  # the 300 mm frame stands on the floor
    assert frame[:, 2].max() == pytest.approx(0.30, abs=1e-9)
    green_top = parts["green"][0][:, 2].max()
    assert green_top == pytest.approx(0.30 + 0.015, abs=1e-4)  # tips 15 mm above the foundation top


def test_pixel_window_is_the_projected_foundation_top():
    camera = Camera()
    viewpoint = Viewpoint(2.0, 30.0)
    scene = build_scene(PAPER_DESIGN, 0.0, viewpoint, iso3664_booth())
    h = PAPER_DESIGN.foundation_width_mm / 2e3
    corners = np.array([[-h, -h, 0.3], [h, -h, 0.3], [h, h, 0.3], [-h, h, 0.3]])
    projected = camera.project(corners, viewpoint, (0, 0, 0.3))
    x0, y0, x1, y1 = scene.pixel_window_px
    assert x0 <= projected[:, 0].min() < x0 + 1 and x1 - 1 < projected[:, 0].max() <= x1
    assert y0 <= projected[:, 1].min() < y0 + 1 and y1 - 1 < projected[:, 1].max() <= y1
    # The frame centre is inside the window; at 2 m the 33.5 mm top spans about 60 px.
    assert x0 < 1235 < x1 and y0 < 818 < y1
    assert 40 < x1 - x0 < 90


def test_to_mitsuba_loads_renders_and_updates_colours_through_traverse(mitsuba):
    mi = mitsuba
    scene = build_scene(PAPER_DESIGN, 15.0, Viewpoint(1.0, 0.0), iso3664_booth(), GrassMaterials(model="thin"))
    loaded = mi.load_dict(scene.to_mitsuba(window_px=scene.pixel_window_px, spp=4, seed=0))
    image = np.array(mi.render(loaded))
    x0, y0, x1, y1 = scene.pixel_window_px
    assert image.shape == (y1 - y0, x1 - x0, 3)
    assert np.all(np.isfinite(image)) and image.mean() > 0.02  # lit (exposure ~ gray card)
    params = mi.traverse(loaded)
    darker = GrassMaterials(model="thin", yellow_scattering_color=(0.2, 0.2, 0.0), green_scattering_color=(0.1, 0.2, 0.1))
    updates = scene.material_parameters(darker)
    assert updates and all(key in params for key in updates)
    for key, value in updates.items():
        params[key] = mi.Color3f(value) if "base_color" in key or "reflectance" in key else value
    params.update()
    image_dark = np.array(mi.render(loaded, seed=0))
    assert image_dark.mean() < 0.6 * image.mean()
    # The sub-surface model's keys exist too.
    full = build_scene(PAPER_DESIGN, 15.0, Viewpoint(1.0, 0.0), iso3664_booth())
    loaded_full = mi.load_dict(full.to_mitsuba(window_px=(0, 0, 4, 4), spp=1))
    keys = mi.traverse(loaded_full).keys()
    assert all(key in keys for key in full.material_parameters())
    assert full.to_mitsuba(window_px=(0, 0, 4, 4))["integrator"]["type"] == "volpath"
    with pytest.raises(InputError, match="model"):
        full.material_parameters(GrassMaterials(model="thin"))


def test_describe_is_json_and_changes_with_every_input():
    booth = iso3664_booth()
    base = build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 0.0), booth)
    others = [
        build_scene(PAPER_DESIGN, 8.25, Viewpoint(1.0, 0.0), booth),
        build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 30.0), booth),
        build_scene(PAPER_DESIGN, 7.5, Viewpoint(2.0, 0.0), booth),
        build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 0.0, 1.6), booth),
        build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 0.0), classroom()),
        build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 0.0), iso3664_booth(1900.0)),
        build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 0.0), booth, GrassMaterials(green_scattering_color=(0.5, 1.0, 0.6))),
        build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 0.0), booth, GrassMaterials(model="thin")),
        build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 0.0), booth, chart="colorchecker-classic"),
        build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 0.0), booth, camera=Camera(focal_length_mm=50.0)),
        build_scene(dataclasses.replace(PAPER_DESIGN, seed=PAPER_DESIGN.seed + 1), 7.5, Viewpoint(1.0, 0.0), booth),
        build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 0.0), booth, exposure=0.002),
    ]
    texts = [json.dumps(s.describe(), sort_keys=True) for s in [base, *others]]
    assert len(set(texts)) == len(texts)
    # Same inputs, same description.
    assert json.dumps(build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 0.0), booth).describe(), sort_keys=True) == texts[0]


def test_chart_scene_is_shared_by_lengths_and_materials():
    booth = iso3664_booth()
    a = build_scene(PAPER_DESIGN, 0.0, Viewpoint(2.0, 60.0), booth).chart_scene()
    b = build_scene(PAPER_DESIGN, 15.0, Viewpoint(2.0, 60.0), booth, GrassMaterials(model="thin")).chart_scene()
    assert not a.has_pixel and a.describe() == b.describe()
    c = build_chart_scene(Viewpoint(2.0, 60.0), booth, design=PAPER_DESIGN)
    assert c.describe() == a.describe()
    np.testing.assert_array_equal(c.chart_patch_boxes_px, a.chart_patch_boxes_px)
    assert a.to_mitsuba()["integrator"]["type"] == "path"


def test_default_exposure_renders_a_white_diffuser_on_the_pixel_top_at_1():
    booth = iso3664_booth()
    scene = build_chart_scene(Viewpoint(1.0, 0.0), booth)
    assert scene.exposure == pytest.approx(np.pi / 2000.0)
    assert build_chart_scene(Viewpoint(1.0, 0.0), uniform()).exposure == pytest.approx(1.0, rel=1e-5)


def test_inconsistent_inputs_are_rejected():
    with pytest.raises(InputError, match="pixel_top_height_m"):
        build_scene(PAPER_DESIGN, 0.0, Viewpoint(1.0, 0.0), iso3664_booth(pixel_top_height_m=0.3), pixel_top_height_m=0.5)
    with pytest.raises(InputError, match="outside the room"):
        build_scene(PAPER_DESIGN, 0.0, Viewpoint(5.0, 0.0), iso3664_booth())
    with pytest.raises(InputError, match="geometry"):
        build_scene(PAPER_DESIGN, 3.0, Viewpoint(1.0, 0.0), iso3664_booth(), geometry=build_pixel(PAPER_DESIGN, 0.0))
    with pytest.raises(InputError, match="exposure"):
        build_scene(PAPER_DESIGN, 0.0, Viewpoint(1.0, 0.0), iso3664_booth(), exposure=-1.0)


def test_mitsuba_scene_is_in_millimetres_around_the_pixel_top(mitsuba):
    """Mitsuba's ray offsets (~1e-4 scene units x (1 + |p|)) must stay far below a 0.1 mm blade."""
    scene = build_scene(PAPER_DESIGN, 7.5, Viewpoint(2.0, 30.0), iso3664_booth())
    frame = scene.frame
    assert frame.unit_m == 1e-3
    np.testing.assert_allclose(frame.points(scene.target_m), 0.0)
    sensor = scene.to_mitsuba(window_px=(0, 0, 4, 4))["sensor"]
    position = np.array(sensor["to_world"].matrix)[:3, 3]
    np.testing.assert_allclose(position, (Viewpoint(2.0, 30.0).position_m() - [0, 0, 0.3]) * 1e3, rtol=1e-6)
    medium = scene.materials.part_to_mitsuba("green", scene_unit_m=frame.unit_m)["interior"]
    assert medium["sigma_t"] == pytest.approx(10.0)  # per mm: 0.1 mm mean free path
    blades = frame.points(scene.pixel_parts_m()["green"][0])
    assert np.abs(blades).max() < 120.0  # |p| near the blades is tens of scene units


def test_scene_camera_sensor_alone_matches_the_scene_frame(mitsuba):
    """A renderer that reloads only the sensor (scene.camera.to_mitsuba) gets the same sensor."""
    scene = build_scene(PAPER_DESIGN, 7.5, Viewpoint(1.0, 60.0), iso3664_booth())
    full = np.array(scene.to_mitsuba(window_px=(0, 0, 4, 4))["sensor"]["to_world"].matrix)
    sensor = scene.camera.to_mitsuba(scene.viewpoint, scene.target_m, (0, 0, 4, 4), 4, 0)
    alone = np.array(sensor["to_world"].matrix)
    np.testing.assert_allclose(alone, full)
    assert scene.camera == Camera()  # the frame does not change the camera's identity
