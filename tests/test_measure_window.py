"""Measurement math: window means, patch sampling and the correct-average-convert order."""

import numpy as np
import pytest

from grasspixel.color import acescg_to_lab, fit_correction, get_chart
from grasspixel.errors import InputError
from grasspixel.measure import image_to_lab, patch_means, window_mean


def test_spatial_mixing_is_area_weighted_mean():
    image = np.zeros((10, 10, 3))
    image[:, :3] = [0.8, 0.7, 0.1]  # 30 % yellow, 70 % green
    image[:, 3:] = [0.1, 0.5, 0.1]
    np.testing.assert_allclose(window_mean(image), 0.3 * np.array([0.8, 0.7, 0.1]) + 0.7 * np.array([0.1, 0.5, 0.1]))


def test_patch_means_avoid_edges():
    image = np.zeros((40, 40, 3))
    image[10:30, 10:30] = 0.5
    image[10, 10:30] = 5.0  # a bright edge pixel
    np.testing.assert_allclose(patch_means(image, [(10, 10, 30, 30)], inset=0.25), [[0.5, 0.5, 0.5]])


def test_image_to_lab_corrects_before_averaging():
    # A non-linear correction: correcting then averaging differs from averaging then correcting.
    chart = get_chart()
    target = chart.reflectance_acescg
    source = target**1.5
    correction = fit_correction(source, target)
    image = np.zeros((2, 2, 3))
    image[0] = source[3]
    image[1] = source[18]
    expected = acescg_to_lab(correction.apply(image).reshape(-1, 3).mean(axis=0))
    np.testing.assert_allclose(image_to_lab(image, correction), expected, atol=1e-12)
    wrong = acescg_to_lab(correction.apply(image.reshape(-1, 3).mean(axis=0)))
    assert np.abs(wrong - expected).max() > 0.1


def test_window_errors():
    image = np.zeros((10, 20, 3))
    with pytest.raises(InputError, match="outside the image of 20 x 10 px"):
        window_mean(image, (0, 0, 21, 5))
    with pytest.raises(InputError, match="empty"):
        window_mean(image, (5, 5, 5, 6))
    with pytest.raises(InputError, match=r"shape \(height, width, 3\)"):
        window_mean(np.zeros((10, 10)))
