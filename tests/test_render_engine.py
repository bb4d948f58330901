"""Window renders: furnace, seeds, window == crop of the full frame, cached material updates."""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.color import acescg_to_lab, delta_e00
from grasspixel.errors import InputError
from helpers import assert_same_as_a_fresh_load
from grasspixel.render.engine import Renderer, validate_window
from grasspixel.scene import GrassMaterials

CENTRE = (1203, 802, 1267, 834)  # 64 x 32 px inside the furnace sphere


@pytest.mark.parametrize("rho", [(0.2, 0.5, 0.8), (0.9, 0.05, 0.35), (0.0, 1.0, 0.6)])
def test_furnace_renders_albedo_per_channel(mitsuba, furnace_scene, rho):
    image = Renderer().render_window(furnace_scene(rho=rho), CENTRE, spp=16, seed=11)
    pixels = image.reshape(-1, 3).astype(np.float64)
    sigma_of_mean = pixels.std(axis=0, ddof=1) / np.sqrt(len(pixels))  # pixels are independent
    error = pixels.mean(axis=0) - np.asarray(rho)
    # 4 sigma, plus float32 rounding for the channels without noise (rho = 0 or 1)
    assert np.all(np.abs(error) <= 4 * sigma_of_mean + 1e-6), (error, sigma_of_mean)


def test_same_seed_same_image_whatever_was_rendered_before(mitsuba):
    """A reused sensor must not carry the seed of the render that created it."""
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import Viewpoint, build_scene, uniform

    scene = build_scene(GrassPixelDesign(), 7.5, Viewpoint(3.0, 90.0), uniform(), GrassMaterials(model="thin"))
    window = tuple(int(v) for v in scene.pixel_window_px)
    used = Renderer()
    used.render_window(scene, window, spp=2, seed=9, max_depth=8)
    after_other_seed = used.render_window(scene, window, spp=2, seed=2, max_depth=8)
    assert_same_as_a_fresh_load(after_other_seed,
                                lambda: Renderer().render_window(scene, window, spp=2, seed=2, max_depth=8))
    # and another seed does give another image
    assert not np.array_equal(after_other_seed, used.render_window(scene, window, spp=2, seed=3, max_depth=8))


def test_same_seed_same_image_other_seed_within_noise(mitsuba, furnace_scene):
    renderer = Renderer()
    scene = furnace_scene(rho=(0.2, 0.5, 0.8))
    first = renderer.render_window(scene, CENTRE, spp=32, seed=5)
    again = renderer.render_window(scene, CENTRE, spp=32, seed=5)
    other = renderer.render_window(scene, CENTRE, spp=32, seed=6)
    assert np.array_equal(first, again)
    assert not np.array_equal(first, other)
    pixels = first.reshape(-1, 3).astype(np.float64)
    sigma = pixels.std(axis=0, ddof=1) / np.sqrt(len(pixels))
    means = [img.reshape(-1, 3).mean(axis=0) for img in (first, other)]
    # the difference of two independent means has sigma * sqrt(2) per channel
    assert np.all(np.abs(means[0] - means[1]) <= 4 * np.sqrt(2) * sigma)
    # and in Lab, the measured value: the noise propagated through Lab at 4 sigma
    lab = acescg_to_lab(np.array(means))
    shifted = acescg_to_lab(means[0] + 4 * np.sqrt(2) * sigma)
    bound = float(delta_e00(lab[0], shifted))
    assert float(delta_e00(lab[0], lab[1])) <= bound


def test_window_equals_crop_of_full_frame(mitsuba, furnace_scene):
    # fov 40 deg: the silhouette of a black sphere (radius ~574 px) crosses the window. Pixels
    # inside (0) and outside (1) are exact; only the edge pixels carry noise (their coverage is
    # sampled), so a shifted or scaled crop would show as edge pixels that disagree.
    scene = furnace_scene(rho=(0.0, 0.0, 0.0), fov_deg=40.0)
    renderer = Renderer()
    window = (1760, 698, 1860, 938)  # 240 rows: about 240 edge pixels carry the noise
    x0, y0, x1, y1 = window
    frame = renderer.render_window(scene, None, spp=4, seed=1)
    assert frame.shape == (1636, 2470, 3)
    crop = frame[y0:y1, x0:x1]
    win_a = renderer.render_window(scene, window, spp=4, seed=1)
    win_b = renderer.render_window(scene, window, spp=4, seed=2)
    edge = (crop[..., 0] > 0.0) & (crop[..., 0] < 1.0)
    assert edge.sum() > 20 and (crop[..., 0] == 0).sum() > 1000 and (crop[..., 0] == 1).sum() > 1000
    # the crop behaves as a render of the window with just another seed
    msd_crop = np.mean((win_a - crop) ** 2)
    msd_seed = np.mean((win_a - win_b) ** 2)
    n = crop[..., 0].size
    # only the edge pixels are noisy, so the relative error of either msd is sqrt(2 / edges)
    assert msd_crop <= msd_seed * (1 + 5 * np.sqrt(2 / edge.sum()))
    # a one-pixel shift would be far outside that: check the test can tell
    shifted = frame[y0:y1, x0 + 1:x1 + 1]
    assert np.mean((win_a - shifted) ** 2) > 3 * msd_seed
    # same mean coverage: sigma of a mean of the edge pixels from their spread
    spread = np.concatenate([crop[edge][:, 0], win_a[edge][:, 0]]).std()
    assert abs(crop[..., 0].mean() - win_a[..., 0].mean()) <= 6 * spread * np.sqrt(2 * edge.sum()) / n


def test_material_change_updates_in_place_and_matches_a_fresh_load(mitsuba, furnace_scene):
    renderer = Renderer()
    renderer.render_window(furnace_scene(rho=(0.2, 0.5, 0.8)), CENTRE, spp=8, seed=3)
    updated = renderer.render_window(furnace_scene(rho=(0.7, 0.1, 0.4)), CENTRE, spp=8, seed=3)
    assert renderer.stats.loads == 1 and renderer.stats.parameter_updates == 1
    assert renderer.stats.reloads_for_unmappable_change == 0
    fresh = Renderer().render_window(furnace_scene(rho=(0.7, 0.1, 0.4)), CENTRE, spp=8, seed=3)
    assert np.array_equal(updated, fresh)
    # geometry changes (here the environment) load another scene
    renderer.render_window(furnace_scene(rho=(0.7, 0.1, 0.4), radiance=2.0), CENTRE, spp=8, seed=3)
    assert renderer.stats.loads == 2


@pytest.mark.parametrize(
    "window", [(0, 0, 0, 10), (10, 10, 5, 20), (0, 0, 2471, 10), (-1, 0, 5, 5), (0.5, 0, 5, 5), (1, 2, 3)]
)
def test_bad_windows_are_input_errors(window):
    with pytest.raises(InputError, match="window_px"):
        validate_window(window)


@pytest.mark.parametrize("kwargs", [{"spp": 0}, {"spp": 2.5}, {"seed": -1}, {"max_depth": 0}])
def test_bad_sampling_arguments(mitsuba, furnace_scene, kwargs):
    args = {"spp": 4, "seed": 0, "max_depth": 8} | kwargs
    with pytest.raises(InputError):
        Renderer().render_window(furnace_scene(), CENTRE, **args)


def test_moved_sensor_renders_exactly_like_a_fresh_one(mitsuba, furnace_scene):
    # windows of one size at other positions reuse the sensor by moving its principal point
    scene = furnace_scene(rho=(0.0, 0.0, 0.0), fov_deg=40.0)
    reused, fresh = Renderer(), Renderer(reuse_sensors=False)
    for window in [(1790, 800, 1830, 824), (640, 800, 680, 824), (1215, 230, 1255, 254)]:
        a = reused.render_window(scene, window, 4, 9)
        b = fresh.render_window(scene, window, 4, 9)
        assert 0 < a[..., 0].mean() < 1  # each window crosses the sphere's silhouette
        assert np.allclose(a, b, atol=1e-5)
    assert len(reused._sensors) == 1
