"""Render tests on the real scene stage: cached material updates, chart round trip."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import assert_same_as_a_fresh_load
from grasspixel.color import delta_e00, get_chart
from grasspixel.render.engine import Renderer
from grasspixel.measure.parts import measure_chart


@pytest.fixture(scope="module")
def booth(mitsuba):
    from grasspixel.scene import environment_from_name

    return environment_from_name("iso3664")


def test_material_update_of_a_real_scene_equals_a_fresh_load(mitsuba, booth):
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import GrassMaterials, Viewpoint, build_scene

    design, viewpoint = GrassPixelDesign(), Viewpoint(2.0, 30.0)
    first = build_scene(design, 15.0, viewpoint, booth, GrassMaterials())
    other = GrassMaterials(yellow_scattering_color=(1.3, 0.8, 0.2), green_scattering_color=(0.2, 1.5, 0.9))
    second = build_scene(design, 15.0, viewpoint, booth, other, geometry=first.geometry)
    x0, y0, x1, y1 = first.pixel_window_px
    window = (x0, y0, x0 + 24, y0 + 16)  # a corner of the window is enough: 1 spp, depth 64
    renderer = Renderer()
    renderer.render_window(first, window, 1, 7, 64)
    updated = renderer.render_window(second, window, 1, 7, 64)
    assert renderer.stats.loads == 1 and renderer.stats.parameter_updates == 1
    assert_same_as_a_fresh_load(updated, lambda: Renderer().render_window(second, window, 1, 7, 64))
    # a change other than the scattering colors (the scattering radius) loads again
    radius = build_scene(design, 15.0, viewpoint, booth,
                         GrassMaterials(scattering_radius_mm=0.2), geometry=first.geometry)
    renderer.render_window(radius, window, 1, 7, 64)
    assert renderer.stats.loads == 2


def test_chart_round_trip_under_uniform_white(mitsuba):
    """The chart alone under a uniform ACES-white environment, measured without correction."""
    from grasspixel.color import acescg_to_lab
    from grasspixel.scene import Viewpoint, build_chart_scene, uniform

    chart = get_chart("spydercheckr24")
    scene = build_chart_scene(Viewpoint(1.0, 0.0), uniform((1.0, 1.0, 1.0)))
    window = tuple(int(v) for v in scene.chart_window_px)
    boxes = np.asarray(scene.chart_patch_boxes_px, dtype=float)
    image = Renderer().render_window(scene, window, 4, 1, 4)
    means = measure_chart(image, window, boxes)
    labs = acescg_to_lab(means)
    errors = delta_e00(labs, chart.lab)
    assert errors.max() <= 0.5, errors.round(3).tolist()
    # the render is not trivially exact: it carries Monte Carlo noise
    assert float(np.std(image)) > 0


def test_sensor_only_cache_hits_give_the_same_image(mitsuba, booth):
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import GrassMaterials, Viewpoint, build_scene

    scene = build_scene(GrassPixelDesign(), 7.5, Viewpoint(3.0, 60.0), booth, GrassMaterials())
    x0, y0, _, _ = scene.pixel_window_px
    window = (x0, y0, x0 + 16, y0 + 8)
    renderer = Renderer()
    images = [renderer.render_window(scene, window, 1, 5, 32) for _ in range(3)]  # load, check, fast
    assert renderer._cache[next(iter(renderer._cache))].fast is True
    assert np.array_equal(images[0], images[1]) and np.array_equal(images[1], images[2])
