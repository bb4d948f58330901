"""The Cycles engine (issue 22): its contract, and its radiometric equivalence with Mitsuba.

Every comparison renders the *same* ``SceneDescription`` with both engines. Tolerances come from the
noise measured between seeds (figures in the docstrings, measured on this machine with 1 thread).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("bpy")

from grasspixel.color import acescg_to_lab, delta_e00  # noqa: E402
from grasspixel.errors import InputError  # noqa: E402
from grasspixel.render.cycles import (  # noqa: E402
    DEFAULT_SUBSURFACE_READING,
    SUBSURFACE_READINGS,
    CyclesRenderer,
    grass_material_spec,
    thin_diffuse_factor,
)
from grasspixel.scene import (  # noqa: E402
    ChartPlacement,
    GrassMaterials,
    Viewpoint,
    build_chart_scene,
    build_scene,
    chart_board,
    classroom,
    iso3664_booth,
    uniform,
)


@pytest.fixture(scope="module")
def cycles():
    renderer = CyclesRenderer(threads=1)
    yield renderer
    renderer.clear()


@pytest.fixture(scope="module")
def mitsuba_renderer(mitsuba):
    from grasspixel.render.engine import Renderer

    return Renderer()


def _patch_means(image, window, boxes):
    x0, y0 = window[:2]
    return np.array([image[b - y0:d - y0, a - x0:c - x0].reshape(-1, 3).mean(0) for a, b, c, d in boxes])


def _card_scene(environment, lab, border, placement=None):
    """A chart scene whose 24 patches all have ``lab`` and whose border has reflectance ``border``."""
    from grasspixel.color import get_chart

    chart = dataclasses.replace(get_chart("spydercheckr24"), lab=np.tile(np.asarray(lab, float), (24, 1)))
    board = chart_board(chart, 0.30, placement=placement, border_reflectance=border)
    return build_chart_scene(Viewpoint(1.0, 0.0), environment, board)


# --- contract ---------------------------------------------------------------------------------------
def test_bad_options_are_input_errors():
    with pytest.raises(InputError, match="device"):
        CyclesRenderer(device="TPU")
    with pytest.raises(InputError, match="threads"):
        CyclesRenderer(threads=0)
    with pytest.raises(InputError, match="reading"):
        CyclesRenderer(reading="albedo")


def test_version_tag_names_blender_device_and_reading():
    import bpy

    tag = CyclesRenderer(reading="radius_color").version_tag()
    assert tag == f"cycles-{bpy.app.version_string}-CPU-radius_color"
    assert tag != CyclesRenderer().version_tag()


def test_an_experiment_chooses_the_reading_in_render_and_it_reaches_the_engine(tmp_path):
    """``[render] subsurface_reading``: a name of the registry, with the cycles engine only; it goes
    into the measurement's settings and from there into the engine (and so into the cache key)."""
    from grasspixel.errors import ConfigError
    from grasspixel.experiment import parse_experiment
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement

    base = {"environments": [{"preset": "iso3664"}], "viewpoints": {"distances_m": [1.0], "angles_deg": [0.0]}}
    assert parse_experiment({**base, "render": {"engine": "cycles"}}, tmp_path, default_name="e").subsurface_reading is None
    config = parse_experiment({**base, "render": {"engine": "cycles", "subsurface_reading": "radius_color"}},
                              tmp_path, default_name="e")
    assert config.subsurface_reading == "radius_color"
    with pytest.raises(ConfigError, match=r"render.subsurface_reading: 'albedo' .*subsurface_color"):
        parse_experiment({**base, "render": {"engine": "cycles", "subsurface_reading": "albedo"}}, tmp_path,
                         default_name="e")
    with pytest.raises(ConfigError, match="render.subsurface_reading.*cycles engine"):
        parse_experiment({**base, "render": {"subsurface_reading": "radius_color"}}, tmp_path, default_name="e")
    with pytest.raises(InputError, match="subsurface_reading: 'albedo'"):
        MeasurementSettings(engine="cycles", subsurface_reading="albedo")
    settings = MeasurementSettings(engine="cycles", subsurface_reading="radius_color")
    measurement = ViewpointMeasurement("iso3664", Viewpoint(1.0, 0.0), settings)
    assert measurement.renderer.reading == "radius_color"
    assert measurement.service.engine_tag().endswith("-radius_color")
    default = ViewpointMeasurement("iso3664", Viewpoint(1.0, 0.0), MeasurementSettings(engine="cycles"))
    assert default.renderer.reading == DEFAULT_SUBSURFACE_READING


def test_the_readings_put_the_colour_in_different_inputs():
    materials = GrassMaterials(yellow_scattering_color=(1.5, 1.0, 0.0))
    a = grass_material_spec(materials, "yellow", "subsurface_color")
    b = grass_material_spec(materials, "yellow", "radius_color")
    c = grass_material_spec(materials, "yellow", "both")
    assert a["base_color"] == [1.0, 1.0, 0.0] and a["radius"] == [1.0, 1.0, 1.0]  # clipped to 1
    assert b["radius"] == [1.5, 1.0, 0.0] and b["base_color"] == [0.8, 0.8, 0.8]
    assert c["base_color"] == [1.0, 1.0, 0.0] and c["radius"] == [1.5, 1.0, 0.0]
    assert a["scale_mm"] == b["scale_mm"] == c["scale_mm"] == 0.1
    assert a["ior"] == 1.49 and a["roughness"] == 0.0  # Table 2 as given
    assert set(SUBSURFACE_READINGS) == {"subsurface_color", "radius_color", "both"}
    for reading in SUBSURFACE_READINGS.values():
        assert reading.inputs.__doc__ and "invented" in reading.inputs.__doc__


def test_thin_diffuse_factor_is_mitsubas_roughplastic_albedo(mitsuba):
    """Mitsuba's linear rough plastic reflects k (1 - F(wi)) d with k a little under 1 (its tables)."""
    for ior, alpha in ((1.49, 1e-4), (1.518, 0.0429)):
        k = thin_diffuse_factor(ior, alpha)
        assert 0.95 < k < 1.0, (ior, alpha, k)


def test_window_shape_and_bad_window(cycles):
    scene = build_chart_scene(Viewpoint(1.0, 0.0), uniform())
    image = cycles.render_window(scene, (100, 200, 117, 205), 1, 0, 2)
    assert image.shape == (5, 17, 3) and image.dtype == np.float32
    with pytest.raises(InputError, match="window_px"):
        cycles.render_window(scene, (0, 0, 2471, 10), 1)


# --- radiometry -------------------------------------------------------------------------------------
def test_furnace_the_chart_under_a_uniform_sky_renders_its_reflectance(cycles):
    """A diffuse card under radiance 1 (exposure 1) leaves radiance = reflectance, in every channel,
    with no noise at all for a lone plane (every sample sees the sky): the chart's texture, its
    orientation and patch order, the raw colour path and the film read back, all at once."""
    scene = build_chart_scene(Viewpoint(1.0, 0.0), uniform())
    assert abs(scene.exposure - 1.0) < 1e-5
    image = cycles.render_window(scene, scene.chart_window_px, 4, 0, 8)
    means = _patch_means(image, scene.chart_window_px, scene.chart_patch_boxes_px)
    np.testing.assert_allclose(means, scene.chart.chart.reflectance_acescg * scene.exposure, rtol=2e-4, atol=2e-5)


def test_a_projected_point_lands_on_the_same_pixel_in_both_engines(cycles, mitsuba_renderer):
    """A black card under a white sky: the card's coverage of each pixel is ``1 - value``; the
    coverage's area and centroid must be those of the card's four 3-D corners projected by
    ``Camera.project`` (a plane's image is the polygon of its projected corners). Measured at 16 spp:
    centroid off by 0.002 px (Cycles) and 0.0002 px (Mitsuba), area by 4e-6 and 2e-5 relative; a
    quarter-pixel shift (the border's rounding gone wrong) would be 8 times the 0.03 px
    tolerance, a whole pixel 30 times."""
    scene = _card_scene(uniform(), (0.0, 0.0, 0.0), 0.0)
    corners = scene.camera.project(scene.chart.card_corners_m(), scene.viewpoint, scene.target_m)
    x, y = corners[:, 0], corners[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    cx = np.sum((x + np.roll(x, -1)) * (x * np.roll(y, -1) - np.roll(x, -1) * y)) / (6 * area)
    cy = np.sum((y + np.roll(y, -1)) * (x * np.roll(y, -1) - np.roll(x, -1) * y)) / (6 * area)
    x0, y0, x1, y1 = scene.chart_window_px
    window = (x0 - 3, y0 - 3, x1 + 3, y1 + 3)
    for renderer in (cycles, mitsuba_renderer):
        coverage = 1.0 - renderer.render_window(scene, window, 16, 1, 4)[..., 1].astype(np.float64)
        ys, xs = np.mgrid[window[1]:window[3], window[0]:window[2]] + 0.5
        total = coverage.sum()
        assert abs(total - abs(area)) < 2e-4 * abs(area), (renderer, total, area)
        error = ((coverage * xs).sum() / total - cx, (coverage * ys).sum() / total - cy)
        print(type(renderer).__name__, "area", total / abs(area) - 1.0, "centroid error px", error)
        assert max(abs(e) for e in error) < 0.03, (renderer, error)


def _top_card(environment, spp, renderer, seed=0):
    """Luminance of a 9 x 9 px window at the centre of a white card lying on the pixel top, over the
    card's reflectance luminance (the lamps' colour is the D50-like 5000 K daylight, not white)."""
    from grasspixel.scene import luminance

    placement = ChartPlacement(tilt_deg=0.0, distance_m=1e-6)
    scene = _card_scene(environment, (100.0, 0.0, 0.0), 1.0, placement)
    centre = scene.camera.project([scene.target_m], scene.viewpoint, scene.target_m)[0]
    x, y = int(centre[0]), int(centre[1])
    image = renderer.render_window(scene, (x - 4, y - 4, x + 5, y + 5), spp, seed, 16)
    return float(luminance(image.reshape(-1, 3).mean(0)) / luminance(scene.chart.chart.reflectance_acescg[0]))


def test_booth_white_card_on_the_pixel_top_renders_one(cycles, mitsuba_renderer):
    """Exposure convention: a white diffuser on the pixel top renders 1.0 under the booth's direct
    2000 lx (walls black here: direct light only). Noise at 16 spp: 0.1 % (both engines)."""
    booth = iso3664_booth(wall_reflectance=0.0)
    for renderer in (cycles, mitsuba_renderer):
        value = _top_card(booth, 16, renderer)
        np.testing.assert_allclose(value, 1.0, atol=0.006, err_msg=str(renderer))


def test_booth_with_its_walls_both_engines_agree_on_the_pixel_top(cycles, mitsuba_renderer):
    """With the gray walls the card gets interreflections too (0.1 %: 1.0011 with Mitsuba at 256 spp,
    1.0007 with Cycles); both engines see the same. Their depth steps agree as well (Mitsuba's
    depth 2 / 3 / 4 / 16: 0.9998 / 1.0002 / 1.0011 / 1.0011; Cycles: 0.9993 / 0.9996 / 1.0006 / 1.0007)."""
    booth = iso3664_booth()
    a = _top_card(booth, 64, cycles)
    b = _top_card(booth, 64, mitsuba_renderer)
    assert 0.99 < b < 1.02
    assert abs(a - b) < 0.01 * b


def test_hdri_white_card_on_the_pixel_top_renders_one(cycles, mitsuba_renderer):
    """The environment map's absolute scale: the classroom is scaled to its horizontal illuminance at
    the pixel top, so a white card lying there renders luminance 1 in both engines. Seed-to-seed
    standard deviation at 64 spp (6 seeds): 0.005 (Cycles), about 0.008 (Mitsuba); tolerance 0.03."""
    for renderer in (cycles, mitsuba_renderer):
        value = np.mean([_top_card(classroom(), 64, renderer, seed=seed) for seed in (0, 1)])
        assert abs(value - 1.0) < 0.03, (renderer, value)


@pytest.mark.parametrize("room", ["iso3664", "classroom"])
def test_chart_patches_agree_between_engines(cycles, mitsuba_renderer, room):
    """The 24 patches of the paper's chart, both engines, within 0.5 dE00 each (the HDRI's absolute
    scale and orientation included: the classroom is turned by 30 deg). Measured between two seeds
    of one engine, the largest patch difference: booth 0.02 (Cycles) / 0.07 (Mitsuba) at 16 spp,
    classroom 0.39 / 0.40 at 8 spp; here 4 spp in the booth (about 0.1) and 24 in the classroom
    (about 0.25). Measured between engines: booth 0.04 at 16 spp, classroom 0.28 at 2 x 8 spp."""
    booth = room == "iso3664"
    environment = iso3664_booth() if booth else classroom(rotation_deg=30.0)
    scene = build_chart_scene(Viewpoint(1.0, 0.0), environment)
    window, boxes = scene.chart_window_px, scene.chart_patch_boxes_px
    spp = 4 if booth else 24
    a = _patch_means(cycles.render_window(scene, window, spp, 0, 8), window, boxes)
    b = _patch_means(mitsuba_renderer.render_window(scene, window, spp, 0, 8), window, boxes)
    difference = delta_e00(acescg_to_lab(a), acescg_to_lab(b))
    assert np.max(difference) < 0.5, difference.round(3).tolist()
    white = np.argmax(scene.chart.chart.reflectance_acescg[:, 1])
    np.testing.assert_allclose(a[white], b[white], rtol=0.02)


# --- the pixel ---------------------------------------------------------------------------------------
def _window_lab(renderer, scene, spp, seeds=(0, 1)):
    window = scene.pixel_window_px
    depth = scene.default_max_depth
    means = [renderer.render_window(scene, window, spp, s, depth).reshape(-1, 3).mean(0) for s in seeds]
    return acescg_to_lab(np.mean(means, axis=0))


def _thin_scene(room, length_mm):
    from grasspixel.pixel import GrassPixelDesign

    environment = iso3664_booth() if room == "iso3664" else classroom()
    return build_scene(GrassPixelDesign(), length_mm, Viewpoint(1.0, 0.0), environment,
                       GrassMaterials(model="thin"), chart=None)


def test_thin_model_agrees_between_engines_at_7_5_mm_in_the_booth(cycles, mitsuba_renderer):
    """Window Lab of the thin model, both engines, within 1.0 dE00 (measured 0.2 - 0.7 at 0 / 7.5 /
    15 mm; seed-to-seed noise at 2 x 32 spp 0.15 (Cycles) - 0.5 (Mitsuba) dE00)."""
    scene = _thin_scene("iso3664", 7.5)
    difference = float(delta_e00(_window_lab(cycles, scene, 32), _window_lab(mitsuba_renderer, scene, 32)))
    assert difference < 1.0


_CLEAR_FRACTION_GAP = pytest.mark.xfail(strict=True, reason=(
    "measured 1.48 dE00 (Cycles 1.5 L* brighter; 6 seeds: median L* 59.6 vs 58.1); with "
    "thin_green_clear_fraction=0 the engines agree to 0.2 L*. Two flat cards (a black one of clear "
    "fraction 0.5 over a diffuse one, 256 spp) agree under a uniform sky (0.2289 / 0.2288) but not "
    "under the classroom's map (0.223 / 0.157, about 0.2 expected): Mitsuba's blendbsdf with a null "
    "component under an importance-sampled map, most likely (its MIS with a null lobe is a known "
    "Mitsuba bias, fixed upstream in mitsuba3 PR 1681); not resolved here"))


@pytest.mark.slow
@pytest.mark.parametrize("room, length_mm", [
    ("iso3664", 0.0), ("iso3664", 7.5), ("iso3664", 15.0),
    ("classroom", 0.0), ("classroom", 7.5), pytest.param("classroom", 15.0, marks=_CLEAR_FRACTION_GAP),
])
def test_thin_model_agrees_between_engines(cycles, mitsuba_renderer, room, length_mm):
    """Window Lab at 0 / 7.5 / 15 mm in both rooms, 2 x 64 spp, within 1.0 dE00. Measured: booth
    0.20 / 0.15 / 0.42, classroom 0.45 / 0.75 / 1.48 (see the xfail)."""
    scene = _thin_scene(room, length_mm)
    a, b = _window_lab(cycles, scene, 64), _window_lab(mitsuba_renderer, scene, 64)
    difference = float(delta_e00(a, b))
    print(f"thin {room} {length_mm} mm: Cycles {a.round(2)} Mitsuba {b.round(2)} dE00 {difference:.3f}")
    assert difference < 1.0


def test_material_changes_keep_the_scene_and_geometry_changes_rebuild_it(cycles):
    scene = _thin_scene("iso3664", 0.0)
    window = (1225, 805, 1245, 820)
    first = cycles.render_window(scene, window, 2, 0, 8)
    builds = cycles.builds
    darker = scene.with_materials(dataclasses.replace(scene.materials, yellow_scattering_color=(0.2, 0.2, 0.0)))
    second = cycles.render_window(darker, window, 2, 0, 8)
    again = cycles.render_window(scene, window, 2, 0, 8)
    assert cycles.builds == builds  # colours only: the Blender scene is kept
    assert second.mean() < 0.7 * first.mean()
    np.testing.assert_array_equal(first, again)  # same seed, same scene: the same image
    cycles.render_window(_thin_scene("iso3664", 15.0), window, 1, 0, 4)
    assert cycles.builds == builds + 1


def test_subsurface_model_renders_in_both_readings():
    """The random-walk model runs in both readings and the readings differ (2 spp, a 12 x 8 px window)."""
    from grasspixel.pixel import GrassPixelDesign

    scene = build_scene(GrassPixelDesign(), 7.5, Viewpoint(1.0, 0.0), iso3664_booth(), GrassMaterials(), chart=None)
    window = (1230, 810, 1242, 818)
    images = {}
    for reading in SUBSURFACE_READINGS:
        renderer = CyclesRenderer(threads=1, reading=reading)
        images[reading] = renderer.render_window(scene, window, 2, 0, 16)
        assert np.all(np.isfinite(images[reading])) and images[reading].mean() > 0.0
    assert not np.allclose(images["subsurface_color"].mean((0, 1)), images["radius_color"].mean((0, 1)), rtol=0.05)


def test_write_blend_saves_the_scene_with_its_settings(tmp_path, cycles):
    import bpy

    scene = build_chart_scene(Viewpoint(2.0, 30.0), iso3664_booth())
    path = tmp_path / "twin.blend"
    cycles.write_blend(scene, path, scene.chart_window_px, spp=48, seed=7, max_depth=20)
    assert path.is_file() and not list(tmp_path.glob(".twin*"))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    opened = bpy.context.scene
    assert opened.render.engine == "CYCLES" and opened.cycles.samples == 48 and opened.cycles.seed == 7
    assert opened.cycles.max_bounces == 18 and opened.render.use_border  # Mitsuba depth 20 = 18 bounces
    assert {"chart", "booth_lamp_0", "booth_lamp_1", "booth_floor"} <= set(bpy.data.objects.keys())
    assert bpy.data.images["chart_texture"].packed_file is not None
    # the renderer notices that its scene was replaced and rebuilds it
    image = cycles.render_window(scene, scene.chart_patch_boxes_px[0], 2, 0, 4)
    assert image.mean() > 0.0
