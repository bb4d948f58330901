"""The spectral reference (grasspixel.reference): light, chart and grass spectra, the camera, the photos.

Spectral renders run in a child process (Mitsuba's variant is process-wide and the rest of the suite
renders RGB), exactly as :func:`grasspixel.reference.spectral_reference` does.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from grasspixel.color import get_chart
from grasspixel.color.difference import delta_e00
from grasspixel.reference import camera, spectra


def test_booth_led_is_5000_k_with_ra_above_95():
    check = spectra.light_check(spectra.booth_led_spd())
    assert abs(check["cct_k"] - 5000.0) < 1.0
    assert abs(check["duv"]) < 1e-4
    assert check["ra"] > 95.0


def test_spydercheckr_spectra_give_back_the_datasheet_lab_under_d50():
    chart = get_chart("spydercheckr24")
    reflectances = spectra.chart_reflectances("spydercheckr24")
    assert reflectances.shape == (24, spectra.WAVELENGTHS_NM.size)
    assert reflectances.min() >= 0.0 and reflectances.max() <= 1.0
    errors = delta_e00(spectra.reflectance_lab(reflectances), chart.lab)
    assert errors.max() < 0.01


def test_colorchecker_published_spectra_are_near_the_datasheet():
    # BabelColor's average of 30 charts against X-Rite's post-2014 datasheet: another batch.
    errors = delta_e00(spectra.reflectance_lab(spectra.chart_reflectances("colorchecker-classic")),
                       get_chart("colorchecker-classic").lab)
    assert errors.mean() < 1.5 and errors.max() < 3.0


@pytest.mark.parametrize("part", ["yellow", "green"])
def test_grass_spectra_have_the_demo_hidden_colours_and_are_smooth(part):
    from grasspixel.color.spaces import xyz_to_acescg
    from grasspixel.commands.demo import demo_experiment
    from grasspixel.scene.materials import scattering_color_to_albedo

    albedo = spectra.grass_albedo(part)
    assert albedo.min() > 0.0 and albedo.max() < 1.0
    acescg = xyz_to_acescg(spectra.spectrum_xyz(albedo), adapted_to_d50=True)
    hidden = scattering_color_to_albedo(demo_experiment(reference="rgb")["synthetic_reference"][part])
    if part == "yellow":
        # near the demo's hidden yellow (measured: within 0.067, in the blue, which is 0 there)
        np.testing.assert_allclose(acescg, hidden, atol=0.07)
    else:
        # near the hidden green's hue (no smooth spectrum has its zero red): green and blue over red
        assert acescg[1] > 4 * acescg[0] and acescg[2] > 4 * acescg[0] and hidden[0] == 0.0
    # smooth: no edge sharper than a 13 nm logistic (at most 0.08 per 5 nm sample)
    assert np.abs(np.diff(albedo)).max() < 0.08


def test_white_balance_of_the_illuminant_itself_is_neutral_and_tint_moves_green():
    development = camera.Development(5000.0, 1.0)
    raw_white = camera.camera_response(spectra.illuminant_spd(5000.0))
    developed = camera.develop((raw_white / raw_white[1])[None, None], development)[0, 0]
    np.testing.assert_allclose(developed, 1.0, atol=1e-6)
    greener = camera.develop((raw_white / raw_white[1])[None, None], camera.Development(5000.0, 1.1))[0, 0]
    assert greener[1] / greener[[0, 2]].mean() > 1.05  # a higher tint: a greener picture (RawTherapee's)


def _camera_chart_errors(camera_name):
    """dE00 of the SpyderCheckr developed by ``camera_name`` under 5000 K daylight against colour-science's
    own integration (``sd_to_XYZ``) of the same patches, compared at one white: the camera's ACEScg
    (ACES white) adapted with CAT02 to the light's white, as the IDT adapts its training data."""
    import colour

    from grasspixel.color.spaces import acescg_to_xyz

    light = spectra.illuminant_spd(5000.0)
    reflectances = spectra.chart_reflectances("spydercheckr24")
    raw = camera.camera_response(reflectances * light, camera_name)
    white = camera.camera_response(light, camera_name)
    acescg = camera.develop((raw / white[1])[None], camera.Development(5000.0, 1.0), camera_name)[0]
    white_light = spectra.spectrum_xyz(np.ones_like(light), light)
    white_light = white_light / white_light[1]
    xyz_camera = colour.adaptation.chromatic_adaptation_VonKries(
        acescg_to_xyz(acescg, adapt_to_d50=False), acescg_to_xyz(np.ones(3), adapt_to_d50=False), white_light,
        transform="CAT02")
    xyz_colour = spectra.spectrum_xyz(reflectances, light) / spectra.spectrum_xyz(np.ones_like(light), light)[1]
    xy = colour.XYZ_to_xy(white_light)
    return delta_e00(colour.XYZ_to_Lab(xyz_camera, xy), colour.XYZ_to_Lab(xyz_colour, xy))


def test_camera_matches_colour_science_integration_of_the_chart_within_its_metameric_error():
    """The camera (sensitivities, white balance, IDT) against colour-science's XYZ of the patches.

    A camera that is not colorimetric (the Nikon's sensitivities are no linear mix of the CIE
    functions) sees the chart with an error of a dE00 or two, none on perfectly flat grays; the
    colorimetric camera (the CIE observer as sensitivities, its exact matrix) none at all.
    """
    errors = _camera_chart_errors(camera.CAMERA_SENSITIVITIES)
    # flat (perfectly neutral) reflectances: no metamerism, the camera must be exact
    light = spectra.illuminant_spd(5000.0)
    white = camera.camera_response(light)
    flat = np.linspace(0.03, 0.9, 5)[:, None] * np.ones_like(light)
    raw_flat = camera.camera_response(flat * light)
    acescg_flat = camera.develop((raw_flat / white[1])[None], camera.Development(5000.0, 1.0))[0]
    np.testing.assert_allclose(acescg_flat, np.repeat(flat[:, :1], 3, axis=1), rtol=1e-5)
    # a 3x3-matrix DSLR on a 24-patch chart: mean about 1 to 3 dE00, max 2 to 6 (measured: 1.03, 2.60);
    # a swapped channel or a wrong matrix gives tens
    assert 0.5 < errors.mean() < 3.0 and errors.max() < 6.0
    assert _camera_chart_errors(camera.COLORIMETRIC_CAMERA).max() < 1e-3


def test_reference_settings_name_the_camera_and_white_balance():
    from grasspixel.errors import InputError
    from grasspixel.reference import ReferenceSettings
    from grasspixel.reference.photograph import view_development

    with pytest.raises(InputError, match="camera: 'Canon'"):
        ReferenceSettings(camera="Canon")
    with pytest.raises(InputError, match="white_balance: 'auto'"):
        ReferenceSettings(white_balance="auto")
    led = spectra.booth_led_spd()
    for name in camera.CAMERAS:
        raw_white = camera.camera_response(led, name)
        spot = view_development("iso3664", raw_white, ReferenceSettings(camera=name, white_balance="spot"))
        developed = camera.develop(raw_white[None, None], spot, name)[0, 0]
        np.testing.assert_allclose(developed / developed[1], 1.0, atol=1e-6)  # a spot white balance: neutral
        paper = view_development("iso3664", raw_white, ReferenceSettings(camera=name))
        assert (paper.temperature_k, paper.tint) == (4611.0, 0.907) and spot.temperature_k == 4611.0


def test_expose_raw_noise_is_shot_plus_read_noise():
    sensor = camera.SensorSettings()
    rng = np.random.default_rng(3)
    level = 0.2
    raw = camera.expose_raw(np.full((200, 200, 3), level), 1.0, sensor, rng)
    electrons = level * sensor.full_well_electrons
    expected = np.sqrt(electrons + sensor.read_noise_electrons**2) / sensor.full_well_electrons
    quantisation = 1.0 / (2**sensor.adc_bits - 1) / np.sqrt(12.0)
    expected = np.sqrt(expected**2 + quantisation**2)
    assert abs(raw.mean() - level) < 4 * expected / 200
    assert abs(raw.std() / expected - 1.0) < 0.03  # 120 000 samples: the std is known to 0.2 %


_FURNACE = textwrap.dedent("""
    import json, sys
    import numpy as np
    from grasspixel.render.backend import ensure_mitsuba, select_variant
    variant = select_variant(spectral=True)
    ensure_mitsuba(variant)
    from grasspixel.render.engine import Renderer
    from grasspixel.reference import default_spectra, spectra
    from grasspixel.reference.spectral import SceneSpectra, SpectralScene
    from grasspixel.scene import Viewpoint, build_chart_scene, uniform
    from grasspixel.measure.window import patch_means
    base = default_spectra("spydercheckr24")
    out = {"variant": variant}
    for name, reflectances in (("chart", base.chart_reflectances), ("white", np.ones_like(base.chart_reflectances))):
        scene_spectra = SceneSpectra(base.light_spd, base.yellow_albedo, base.green_albedo, reflectances)
        description = build_chart_scene(Viewpoint(1.0, 0.0), uniform((0.5, 0.5, 0.5)), "spydercheckr24",
                                        exposure=1.0)
        scene = SpectralScene(description, scene_spectra)
        window = tuple(int(v) for v in description.chart_window_px)
        image = Renderer(variant=variant).render_window(scene, window, 16, 7, 8)
        boxes = np.asarray(description.chart_patch_boxes_px, float) - np.array(window[:2] * 2)
        out[name] = patch_means(image, boxes, inset=0.25).tolist()
        out[name + "_std"] = [float(np.std(image[int(b[1]):int(b[3]), int(b[0]):int(b[2])], axis=(0, 1)).max()
                              / np.sqrt((b[2] - b[0]) * (b[3] - b[1]) / 4)) for b in boxes]
    # white diffusers under a one-colour HDRI named "classroom": its light is the classroom's lamps
    from grasspixel.scene.lighting import HdriEnvironment
    warm = np.tile(np.array([0.62, 0.5, 0.33], np.float32), (16, 32, 1))  # ACEScg, warm, luminance ~0.5
    room = HdriEnvironment(name="classroom", path="", rotation_deg=0.0, scale=1.0, radiance_acescg=warm, sha256="")
    room_spectra = default_spectra("spydercheckr24", "classroom")
    room_spectra = SceneSpectra(room_spectra.light_spd, base.yellow_albedo, base.green_albedo,
                                np.ones_like(base.chart_reflectances), hdri_light_spd=room_spectra.hdri_light_spd)
    description = build_chart_scene(Viewpoint(1.0, 0.0), room, "spydercheckr24", exposure=1.0)
    scene = SpectralScene(description, room_spectra)
    image = Renderer(variant=variant).render_window(scene, window, 16, 7, 8)
    out["room_white"] = patch_means(image, boxes, inset=0.25).tolist()
    out["room_white_std"] = float(np.std(image, axis=(0, 1)).max() / np.sqrt(image.shape[0] * image.shape[1]))
    print(json.dumps(out))
""")


@pytest.fixture(scope="module")
def furnace():
    """A chart (and a chart of perfect white diffusers) under a uniform LED sky, rendered spectrally."""
    done = subprocess.run([sys.executable, "-c", _FURNACE], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_white_diffuser_under_the_led_is_rendered_as_the_camera_integral_and_develops_neutral(furnace):
    """Furnace: under a uniform sky of radiance L a white diffuser reflects L, so its raw is
    ``integral L S_c``; developed with the white balance taken on it (a spot white balance), it is
    neutral; developed at the paper's booth setting (4611 K, tint 0.907) it is not, by exactly what
    the camera model predicts."""
    assert furnace["variant"].endswith("_spectral")
    white = np.asarray(furnace["white"])  # 24 white patches, raw
    sigma = 4 * np.max(furnace["white_std"])
    led = spectra.booth_led_spd()
    expected = camera.camera_response(0.5 * led / _luminance(led))
    np.testing.assert_allclose(white.mean(axis=0), expected, rtol=max(sigma / expected.min(), 2e-3))
    spot = camera.Development.spot(expected)
    developed = camera.develop(white[None], spot)[0].mean(axis=0)
    np.testing.assert_allclose(developed / developed[1], 1.0, atol=5e-3)
    paper = camera.develop(white[None], camera.BOOTH_DEVELOPMENT)[0].mean(axis=0)
    predicted = camera.develop(expected[None, None], camera.BOOTH_DEVELOPMENT)[0, 0]
    np.testing.assert_allclose(paper / paper[1], predicted / predicted[1], atol=5e-3)
    assert np.abs(predicted / predicted[1] - 1.0).max() > 0.02  # the paper's setting is not this camera's spot


def test_white_diffuser_under_the_classroom_hdri_is_lit_by_its_lamps(furnace):
    """Furnace with a one-colour HDRI named "classroom": white-balanced, every texel is neutral at the
    map's luminance Y, so a white diffuser's raw is ``Y * integral lamp S_c`` with the lamp (CIE F3)
    at luminance 1, whatever the map's (warm) colour: the band factor ``F3 / D65`` on the film gives the
    lamp's spectrum exactly, not Mitsuba's D65."""
    from grasspixel.color.spaces import acescg_to_srgb_linear
    from grasspixel.reference.spectral import _SRGB_LUMINANCE

    white = np.asarray(furnace["room_white"])
    y = float(acescg_to_srgb_linear(np.array([0.62, 0.5, 0.33])) @ _SRGB_LUMINANCE)
    lamp = spectra.classroom_lamp_spd()
    expected = y * camera.camera_response(lamp / _luminance(lamp))
    sigma = 4 * furnace["room_white_std"] / expected.min()
    np.testing.assert_allclose(white.mean(axis=0), expected, rtol=max(sigma, 5e-3))
    # the same white under Mitsuba's D65 would have another colour: R/B is what tells F3 from D65
    d65 = camera.camera_response(spectra.cie_illuminant_spd("D65"))
    measured = white.mean(axis=0)
    assert abs(measured[0] / measured[2] / (expected[0] / expected[2]) - 1) < 0.01
    assert abs(d65[0] / d65[2] / (expected[0] / expected[2]) - 1) > 0.3


def test_classroom_lamp_is_cie_f3_near_the_paper_3503_k():
    """CIE 15:2004 lists F3 at 3450 K, Ra 57; colour-science measures the same on our 5 nm grid."""
    check = spectra.light_check(spectra.classroom_lamp_spd())
    assert abs(check["cct_k"] - 3450.0) < 10.0 and abs(check["cct_k"] - 3503.0) < 100.0
    assert round(check["ra"]) == 57
    assert abs(check["duv"]) < 2e-3
    assert spectra.hdri_light_spd("classroom") is not None and spectra.hdri_light_spd("park") is None


def test_hdri_light_white_balances_the_map_and_keeps_its_illuminance():
    from grasspixel.color.spaces import srgb_linear_to_acescg
    from grasspixel.reference.photograph import default_spectra
    from grasspixel.reference.spectral import _SRGB_LUMINANCE, _d65_unit, _luminance_of_spectrum, \
        _mean_sky_srgb, hdri_band_factor, hdri_srgb
    from grasspixel.scene import environment_from_name

    radiance = np.asarray(environment_from_name("classroom").radiance_acescg, dtype=np.float64)
    lit = default_spectra("spydercheckr24", "classroom")
    plain = default_spectra("spydercheckr24", "park")
    before = _mean_sky_srgb(radiance)
    after = _mean_sky_srgb(srgb_linear_to_acescg(hdri_srgb(radiance, lit).astype(np.float64)))
    np.testing.assert_allclose(after / after[1], 1.0, atol=1e-3)  # the mean sky is neutral
    assert abs(after @ _SRGB_LUMINANCE / (before @ _SRGB_LUMINANCE) - 1.0) < 1e-3  # same illuminance
    assert before[2] / before[0] < 0.7  # the map itself is warm (~4900 K)
    # without a light of its own (the park) the map is handed over as it is
    from grasspixel.color.spaces import acescg_to_srgb_linear
    np.testing.assert_allclose(hdri_srgb(radiance, plain)[::64, ::64],
                               np.clip(acescg_to_srgb_linear(radiance[::64, ::64]), 0, None), rtol=1e-5, atol=1e-7)
    factor = hdri_band_factor(lit)
    assert hdri_band_factor(plain) is None
    assert abs(_luminance_of_spectrum(factor * _d65_unit()) - 1.0) < 1e-9  # the rendered white keeps Y


def test_rendered_chart_matches_colour_science_camera_integration(furnace):
    """Each patch under the uniform LED sky: rendered raw / white raw against colour-science's own
    integration of reflectance x light x sensitivities (``training_data_sds_to_RGB``)."""
    import colour

    shape = spectra._shape()
    led = spectra.booth_led_spd()
    illuminant = colour.SpectralDistribution(dict(zip(spectra.WAVELENGTHS_NM, led)))
    reflectances = spectra.chart_reflectances("spydercheckr24")
    with_white = np.vstack([reflectances, np.ones_like(led)])
    training = colour.MultiSpectralDistributions(dict(zip(spectra.WAVELENGTHS_NM, with_white.T)))
    sensitivities = colour.MSDS_CAMERA_SENSITIVITIES[camera.CAMERA_SENSITIVITIES].copy().align(shape)
    rgb_colour, _ = colour.characterisation.training_data_sds_to_RGB(training, sensitivities, illuminant)
    expected = np.asarray(rgb_colour)[:-1] / np.asarray(rgb_colour)[-1]  # relative to the white, per channel
    rendered = np.asarray(furnace["chart"]) / np.asarray(furnace["white"]).mean(axis=0)
    sigma = 4 * np.asarray(furnace["chart_std"]) / np.asarray(furnace["white"]).mean(axis=0).min()
    assert np.all(np.abs(rendered - expected) < np.maximum(sigma[:, None], 3e-3))


def _luminance(values):
    from grasspixel.reference.spectral import _luminance_of_spectrum

    return _luminance_of_spectrum(np.asarray(values, float))


@pytest.fixture(scope="module")
def photographed(tmp_path_factory):
    """One small viewpoint photographed (a child process), then measured like real photos."""
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.reference import ReferenceSettings, spectral_reference
    from grasspixel.reference.camera import SensorSettings
    from grasspixel.reference.photograph import copy_photographs
    from grasspixel.scene import GrassMaterials, Viewpoint

    cache = tmp_path_factory.mktemp("cache")
    views = [Viewpoint(3.0, 0.0, room="iso3664")]  # the booth built from its room record
    arguments = (views, [0.0, 15.0], GrassPixelDesign(), GrassMaterials(model="thin"))
    # Sensor noise off: the photos of a viewpoint share one chart render, so without it the drift
    # correction of each photo to the 0 mm one is the identity in both measurements, and what is
    # compared is the files' path (codes, session corners and crop) alone. With it, the 9-term
    # plantcv fit to 24 patches ~10 px wide follows each sampling's own noise (measured: 0.53 dE00
    # apart at 15 mm).
    settings = ReferenceSettings(pixel_spp=4, chart_spp=32, sensor=SensorSettings(noise=False))
    first = spectral_reference(*arguments, settings=settings, cache_dir=cache)
    copy_photographs(first[2], tmp_path_factory.mktemp("run") / "reference")
    ticks = []
    second = spectral_reference(*arguments, settings=settings, cache_dir=cache, progress=ticks.append)
    return first, second, ticks


def test_photos_through_measure_give_the_lab_the_simulator_computed(photographed):
    (series, charts, info), _, _ = photographed
    direct = info["direct"]["viewpoints"][0]
    assert info["kind"] == "spectral" and not info["cached"]
    # measure's chart corners + homography against the simulator's own patch boxes, 16-bit codes
    # against floats: the same Lab to a few hundredths.
    errors = delta_e00(series[0].labs, np.asarray(direct["lab"]))
    assert errors.max() < 0.15, errors
    # patches 3 m away are ~10 px wide: the two samplings cover different pixels, each mean has
    # 1-2 % of render noise (chart at 32 spp, 4 wavelengths a sample)
    np.testing.assert_allclose(charts[0].rgb, np.asarray(direct["chart_rgb"]), rtol=0.05, atol=1e-3)
    assert np.all(np.diff(series[0].labs[:, 1]) < 0)  # the longer green grass is greener (a* falls)


def test_photos_are_16_bit_acescg_tiffs_with_their_session(photographed):
    import tifffile

    from grasspixel.photos.session import load_session

    (_, _, info), _, _ = photographed
    from pathlib import Path

    session = load_session(Path(info["folder"]) / "session.toml")
    assert len(session.viewpoints) == 1 and session.photo_count == 2
    with tifffile.TiffFile(str(session.viewpoints[0].photos[0].path)) as tif:
        page = tif.pages[0]
        assert page.dtype == np.uint16 and page.shape[-1] == 3


def test_the_spectral_reference_is_rendered_once_and_then_found(photographed):
    (series, _, info), (series_again, _, info_again), ticks = photographed
    assert info_again["cached"] and info_again["key"] == info["key"]
    assert ticks == []  # nothing rendered the second time
    np.testing.assert_array_equal(series[0].labs, series_again[0].labs)


def test_each_viewpoint_measured_alone_is_the_whole_session_measured(photographed):
    # The first call measures each viewpoint as the photographing process finishes it (the runner's
    # pipeline); the second, cached, measures the whole session file: the same numbers, to the bit.
    (series, charts, info), (series_again, charts_again, info_again), _ = photographed
    np.testing.assert_array_equal(charts[0].rgb, charts_again[0].rgb)
    assert info["warnings"] == info_again["warnings"]
    assert not list(Path(info["folder"]).glob(".measuring-*"))  # the one-viewpoint session files are gone
