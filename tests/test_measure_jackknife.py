"""The jackknife estimator (issue 11): the tiff measurement without its 1 / spp drift, from the same samples.

Heavy-tailed pixels are simulated sample by sample (tests/helpers.py: a rare sample sees a lamp at tens of
clip levels), so the converged measurement ``mean f(clip(mu))`` is known exactly. What holds, and what
these tests pin: the jackknife removes a drift that falls as 1 / spp exactly; at low spp, where a lamp
sample is always cut, it is closer to the converged value than the tiff measurement of the same renders;
where the drift falls *faster* than 1 / spp (one lamp level, between a lamp sample being cut and not)
it over-corrects, and there its reported remaining bias bounds the real one. On the renderer its bias is
checked against a converged render (the common-random-number pool of ``bench/measurement.py``), not only
its noise against another seed."""

import numpy as np
import pytest

from grasspixel.color import acescg_to_lab, delta_e00
from grasspixel.measure.jackknife import (JACKKNIFE_PARTS, jackknife_bias_de00, jackknife_noise_de00,
                                          jackknife_pixel_values, tiff_pixel_values)
from helpers import converged_lamp_pixels, lamp_pixels, nonlinear_camera_correction, render_lamp_pixels


def _draws(rng, scene, correction, spp, count):
    """(tiff, jackknife, reported bias) of ``count`` independent measurements at ``spp``."""
    tiff, jackknife, reported = [], [], []
    for _ in range(count):
        parts = [render_lamp_pixels(rng, scene, spp // JACKKNIFE_PARTS) for _ in range(JACKKNIFE_PARTS)]
        tiff.append(tiff_pixel_values(np.mean(parts, axis=0), correction, 1.0).mean(axis=0))
        jackknife.append(jackknife_pixel_values(parts, correction, 1.0)[0].mean(axis=0))
        reported.append(jackknife_bias_de00(parts, correction, 1.0)["bias_de00"])
    return np.array(tiff), np.array(jackknife), float(np.mean(reported))


@pytest.mark.parametrize("glints", [(60.0, 60.0), (3.0, 300.0)], ids=["one-lamp-level", "log-uniform-glints"])
def test_jackknife_against_the_converged_measurement_of_heavy_tailed_pixels(glints):
    rng = np.random.default_rng(11)
    scene = lamp_pixels(rng, glint_range=glints)
    correction = nonlinear_camera_correction()
    converged = acescg_to_lab(converged_lamp_pixels(scene, correction))
    for spp in (8, 32, 128, 512, 2048):
        tiff, jackknife, reported = _draws(rng, scene, correction, spp, 120)
        bias_tiff = float(delta_e00(acescg_to_lab(tiff.mean(axis=0)), converged))
        bias_jackknife = float(delta_e00(acescg_to_lab(jackknife.mean(axis=0)), converged))
        print(glints, spp, "bias tiff", round(bias_tiff, 3), "jackknife", round(bias_jackknife, 3),
              "reported", round(reported, 3))
        if spp <= 32:  # a lamp sample is cut at any of these spp: the jackknife removes part of the drift
            assert bias_jackknife <= 0.9 * bias_tiff
        else:  # the drift falls with spp (faster than 1 / spp at one lamp level): the report bounds the bias
            assert bias_jackknife <= reported


def test_jackknife_removes_a_drift_that_falls_as_one_over_spp():
    """A pixel value whose tiff measurement drifts as B / spp (a cubic of a noisy but light-tailed
    pixel): the jackknife is unbiased within its standard error, the tiff measurement is not."""
    rng = np.random.default_rng(3)
    correction = nonlinear_camera_correction()
    mu = rng.uniform(0.2, 0.7, size=(800, 3))
    converged = correction.apply(mu).mean(axis=0)
    spp = 16
    tiff, jackknife = [], []
    for _ in range(400):
        parts = [(mu + rng.normal(0.0, 0.4, mu.shape) / np.sqrt(spp / 4))[:, None, :] for _ in range(4)]
        tiff.append(tiff_pixel_values(np.mean(parts, axis=0), correction, None).mean(axis=0))
        jackknife.append(jackknife_pixel_values(parts, correction, None)[0].mean(axis=0))
    tiff, jackknife = np.array(tiff), np.array(jackknife)
    standard_error = jackknife.std(axis=0, ddof=1) / np.sqrt(len(jackknife))
    assert np.all(np.abs(jackknife.mean(axis=0) - converged) <= 4 * standard_error)
    assert np.max(np.abs(tiff.mean(axis=0) - converged) / standard_error) > 6  # the test can fail


def test_jackknife_is_exact_on_noiseless_parts_and_needs_halves():
    from grasspixel.errors import InputError
    from grasspixel.measure.jackknife import jackknife_window_lab

    correction = nonlinear_camera_correction()
    image = np.random.default_rng(1).uniform(0.0, 1.4, size=(5, 6, 3))
    expected = acescg_to_lab(correction.apply(np.clip(image, 0.0, 1.0)).reshape(-1, 3).mean(axis=0))
    np.testing.assert_allclose(jackknife_window_lab([image] * 4, correction, 1.0), expected, atol=1e-10)
    np.testing.assert_allclose(jackknife_window_lab([image] * 2, correction, 1.0), expected, atol=1e-10)
    assert jackknife_bias_de00([image] * 4, correction, 1.0) == {"bias_de00": 0.0, "removed_de00": 0.0}
    with pytest.raises(InputError, match="jackknife estimator needs 2 or 4"):
        jackknife_window_lab([image] * 3, correction, 1.0)


def test_jackknife_noise_matches_the_spread_between_seeds():
    """The noise it reports from one measurement's four parts is the mean dE00 between two
    measurements with other seeds, within 25 % (light-tailed pixels, 300 measurements)."""
    rng = np.random.default_rng(5)
    correction = nonlinear_camera_correction()
    mu = rng.uniform(0.1, 0.6, size=(300, 3))

    def parts():
        return [(mu + rng.normal(0.0, 0.3, mu.shape))[:, None, :] for _ in range(4)]

    labs, reported = [], []
    for _ in range(300):
        p = parts()
        labs.append(acescg_to_lab(jackknife_pixel_values(p, correction, 1.0)[0].mean(axis=0)))
        reported.append(jackknife_noise_de00(p, correction, [], 1.0)[0])
    between = np.mean([float(delta_e00(labs[i], labs[i + 1])) for i in range(0, len(labs), 2)])
    assert abs(np.mean(reported) / between - 1.0) < 0.25, (np.mean(reported), between)


def test_jackknife_on_the_renderer_is_nearer_a_converged_render_than_tiff(mitsuba):
    """Thin model, ISO booth, (3 m, 60 deg), 0 mm: 32 measurements at 16 spp against
    the converged render's measurement (the tiff rule on their 512 spp pooled with one 4096 spp render,
    where its own drift is about 0.01 dE00, bench/measurement.py). The tiff mean drifts by several tenths;
    the jackknife's, from the same renders, by clearly less; the measurement reports the jackknife's
    noise and bias per length."""
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.measure.parts import split_seeds
    from grasspixel.scene import GrassMaterials, Viewpoint

    settings = MeasurementSettings(spp=16, seed=0, estimator="jackknife")
    measurement = ViewpointMeasurement("iso3664", Viewpoint(3.0, 60.0), settings, materials=GrassMaterials(model="thin"))
    correction, _ = measurement.corrections()
    scene = measurement.scene(0.0)
    window = measurement.measured_window(scene)
    measurements = [[measurement.render(scene, window, 4, s) for s in split_seeds(seed, 4)] for seed in range(1, 33)]
    deep = measurement.render(scene, window, 4096, 2**29 + 5)
    pooled = (np.sum([np.sum(parts, axis=0) for parts in measurements], axis=0) * 4 + deep * 4096) / (512 + 4096)
    converged = acescg_to_lab(tiff_pixel_values(pooled, correction, 1.0).mean(axis=0))
    tiff = [tiff_pixel_values(np.mean(parts, axis=0), correction, 1.0).mean(axis=0) for parts in measurements]
    jackknife = [jackknife_pixel_values(parts, correction, 1.0)[0].mean(axis=0) for parts in measurements]
    bias_tiff = float(delta_e00(acescg_to_lab(np.mean(tiff, axis=0)), converged))
    bias_jackknife = float(delta_e00(acescg_to_lab(np.mean(jackknife, axis=0)), converged))
    print("bias at 16 spp: tiff", round(bias_tiff, 3), "jackknife", round(bias_jackknife, 3))
    assert bias_tiff > 0.4  # the drift is there to remove (the test can fail)
    assert bias_jackknife < 0.75 * bias_tiff
    one = measurement.measure_length(0.0)  # the one measurement's jackknife: seed 0, four parts of 4 spp
    assert one.spp == 16 and all(np.isfinite(one.noise[k]) for k in ("window", "chart", "bias_de00", "removed_de00"))


def test_a_length_whose_bias_is_above_its_share_is_rendered_again_with_as_many_samples(mitsuba):
    """The bias top-up of a quality preset (``BIAS_SHARE``): at a target the measured noise meets but
    a quarter of which the reported remaining bias exceeds, the length is rendered once more with as
    many samples (16 -> 32 spp); at a target whose share the bias meets, it is left as it is."""
    from grasspixel.measure.measurement import BIAS_SHARE, MeasurementSettings, ViewpointMeasurement
    from grasspixel.render.quality import Quality
    from grasspixel.scene import GrassMaterials, Viewpoint

    def measure(quality=None):
        extra = {} if quality is None else {"quality": quality}
        settings = MeasurementSettings(spp=16, seed=0, estimator="jackknife", **extra)
        measurement = ViewpointMeasurement("iso3664", Viewpoint(3.0, 60.0), settings,
                                           materials=GrassMaterials(model="thin"))
        return measurement.measure_length(0.0, top_up=quality is not None)

    plain = measure()
    bias, noise = plain.noise["bias_de00"], plain.noise["total"]
    # targets between "the noise meets it" (no noise top-up above 1.25 x) and "the bias's share does not"
    low, high = noise / 1.25, bias / BIAS_SHARE
    print(f"16 spp: noise {noise:.3f}, reported bias {bias:.3f}: bias top-up for targets in ({low:.3f}, {high:.3f})")
    assert low < high  # such targets exist: at 16 spp in the booth the reported bias is above a fifth of the noise
    topped = measure(Quality("t", float(np.sqrt(low * high)), min_spp=1, pilot_spp=4))
    kept = measure(Quality("t", 1.1 * max(low, high), min_spp=1, pilot_spp=4))
    print("topped up:", topped.spp, topped.noise["bias_de00"], "kept:", kept.spp, kept.noise["bias_de00"])
    assert topped.spp == 32 and kept.spp == 16
    assert kept.noise["bias_de00"] == pytest.approx(bias)
    assert topped.noise["window"] < plain.noise["window"]
