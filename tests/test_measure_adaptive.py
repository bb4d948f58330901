"""The adaptive estimator (issue 11): its window Lab estimates the converged render's, at any spp.

Pixels whose samples are heavy-tailed as the booth's are (a rare sample sees a lamp at about 60 clip
levels) are simulated sample by sample, so the converged measurement ``mean f(clip(mu))`` is known
exactly; the estimator's mean over many seeds must hit it within its own standard error, where the
``tiff`` estimator (clip the pixel means, correct, average) misses by many standard errors. The
renderer test compares with a converged render of a real scene (slow)."""

import numpy as np
import pytest

from grasspixel.measure.adaptive import (BRIGHT_FRACTION, adaptive_corrected_mean, bright_pixels,
                                         bright_spp, classify_spp)
from helpers import converged_lamp_pixels, lamp_pixels, nonlinear_camera_correction, render_lamp_pixels

def test_adaptive_estimator_hits_the_converged_measurement_where_tiff_misses():
    rng = np.random.default_rng(7)
    scene = lamp_pixels(rng)
    correction = nonlinear_camera_correction()
    converged = converged_lamp_pixels(scene, correction)
    spp = 8
    adaptive, tiff = [], []
    for _ in range(300):
        parts = [render_lamp_pixels(rng, scene, spp) for _ in range(3)]
        classification = render_lamp_pixels(rng, scene, classify_spp(3 * spp))
        mask = classification.max(axis=-1) > BRIGHT_FRACTION
        bright_scene = (scene[0][mask[:, 0]], scene[1][mask[:, 0]], scene[2])
        bright = render_lamp_pixels(rng, bright_scene, bright_spp(3 * spp))[:, 0]
        adaptive.append(adaptive_corrected_mean(parts, mask, bright, correction, 1.0))
        tiff.append(correction.apply(np.clip(np.mean(parts, axis=0)[:, 0], 0.0, 1.0)).mean(axis=0))
    for name, values in (("adaptive", np.array(adaptive)), ("tiff", np.array(tiff))):
        error = values.mean(axis=0) - converged
        standard_error = values.std(axis=0, ddof=1) / np.sqrt(len(values))
        print(name, "bias", error.round(5), "standard error", standard_error.round(5))
        if name == "adaptive":
            # unbiased up to the pixels the classification misses (rare at a lamp of 60 clip levels)
            assert np.all(np.abs(error) <= 4 * standard_error + 2e-3)
        else:
            assert np.max(np.abs(error) / standard_error) > 10  # the test can fail: tiff is biased


def test_bright_pixels_and_their_spp():
    image = np.zeros((3, 4, 3))
    image[0, 1, 2] = BRIGHT_FRACTION + 0.01
    image[2, 3, 0] = BRIGHT_FRACTION - 0.01
    assert bright_pixels(image, (100, 200, 104, 203), 1.0).tolist() == [[101, 200]]
    assert bright_spp(3) == bright_spp(4000) and bright_spp(10**5) == 10**5


def test_adaptive_estimator_is_exact_on_noiseless_pixels():
    correction = nonlinear_camera_correction()
    image = np.random.default_rng(1).uniform(0.0, 0.9, size=(5, 6, 3))
    mask = np.zeros((5, 6), bool)
    mask[1, 2] = mask[3, 4] = True
    values = np.array([[2.0, 0.5, 0.3], [0.7, 0.8, 1.5]])
    developed = image.copy()
    developed[mask] = np.clip(values, 0.0, 1.0)
    expected = correction.apply(developed.reshape(-1, 3)).mean(axis=0)
    got = adaptive_corrected_mean([image] * 3, mask, values, correction, 1.0)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_adaptive_sweep_agrees_with_a_converged_render(mitsuba):
    """Thin model, booth, (3 m, 60 deg), a quarter-size crop: the adaptive Lab at 16 spp (four seeds)
    is within its noise of the converged render's measurement (an 8192 spp adaptive measurement);
    the tiff estimator at 16 spp is not."""
    from grasspixel.color import delta_e00
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.scene import GrassMaterials, Viewpoint

    def lab(estimator, spp, seed):
        settings = MeasurementSettings(spp=spp, seed=seed, estimator=estimator, crop_size=0.5)
        return ViewpointMeasurement("iso3664", Viewpoint(3.0, 60.0), settings,
                                    materials=GrassMaterials(model="thin")).measure_length(0.0)

    converged = lab("adaptive", 8192, 99).lab
    for estimator in ("adaptive", "tiff"):
        runs = [lab(estimator, 16, seed) for seed in (1, 2, 3, 4)]
        mean = np.mean([r.lab for r in runs], axis=0)
        noise = np.mean([r.noise["total"] for r in runs]) / 2.0  # of the mean of four
        bias = float(delta_e00(mean, converged))
        print(estimator, "bias", round(bias, 3), "noise of the mean", round(noise, 3))
        if estimator == "adaptive":
            assert bias <= 3 * noise + 0.05


def test_adaptive_measurement_on_the_renderer_reports_noise_and_bias_and_is_cached(mitsuba):
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.render.cache import RenderCache
    from grasspixel.scene import GrassMaterials, Viewpoint

    cache = RenderCache(enabled=False, memory_entries=256)
    settings = MeasurementSettings(spp=6, seed=2, estimator="adaptive", crop_size=0.5)

    def measure():
        measurement = ViewpointMeasurement("iso3664", Viewpoint(3.0, 60.0), settings,
                                           materials=GrassMaterials(model="thin"), cache=cache)
        return measurement.measure_length(0.0)

    first = measure()
    misses = cache.stats.misses
    again = measure()
    assert cache.stats.misses == misses and np.array_equal(first.lab, again.lab)
    row = first.noise
    assert row["bright_spp"] >= 4096 and row["bright_pixels"] >= 0 and row["spp"] == 6
    for key in ("window", "chart", "total", "bias_de00", "suspect_de00"):
        assert np.isfinite(row[key]) and row[key] >= 0, (key, row)
