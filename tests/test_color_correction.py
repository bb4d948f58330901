"""Colour correction: the PlantCV method against its documented formulas, and the other methods."""

import numpy as np
import pytest

from grasspixel.color import CORRECTION_METHODS, fit_correction, get_chart
from grasspixel.errors import InputError

CHART = get_chart("spydercheckr24")


def plantcv_documented(source, target):
    """PlantCV 3.14's get_matrix_m + calc_transformation_matrix, written from its documentation:
    matrix_a = [R, G, B, R^2, G^2, B^2, R^3, G^3, B^3] (n x 9) of the source, matrix_m =
    (A^T A)^-1 A^T, and each target channel's coefficients = matrix_m @ target channel."""
    r, g, b = source.T
    matrix_a = np.stack([r, g, b, r**2, g**2, b**2, r**3, g**3, b**3], axis=1)
    matrix_m = np.linalg.solve(matrix_a.T @ matrix_a, matrix_a.T)
    return np.stack([matrix_m @ target[:, k] for k in range(3)], axis=1)


def apply_documented(coefficients, image):
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    terms = [r, g, b, r**2, g**2, b**2, r**3, g**3, b**3]
    return np.stack([sum(t * coefficients[i, k] for i, t in enumerate(terms)) for k in range(3)], axis=-1)


def distortion(rgb):
    """An exact 9-term polynomial distortion (no constant), mixing channels."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return np.stack(
        [
            0.9 * r + 0.05 * g + 0.1 * r**2 - 0.05 * b**3,
            0.1 * r + 0.8 * g + 0.02 * b + 0.08 * g**2 + 0.03 * r**3,
            0.05 * g + 1.1 * b - 0.1 * b**2 + 0.04 * g**3,
        ],
        axis=-1,
    )


def test_plantcv_matches_documented_formulas():
    rng = np.random.default_rng(3)
    source = CHART.reflectance_acescg * 0.8 + rng.normal(0, 0.01, (24, 3))
    target = CHART.reflectance_acescg
    correction = fit_correction(source, target, method="plantcv")
    np.testing.assert_allclose(correction.coefficients, plantcv_documented(source, target), atol=1e-8)
    image = rng.uniform(0, 1, (5, 7, 3))
    np.testing.assert_allclose(correction.apply(image), apply_documented(correction.coefficients, image), atol=1e-12)


def test_plantcv_recovers_exact_polynomial_distortion_inverse_direction():
    # Target = distortion(source) is in the span of the 9 terms: recovered to 1e-9 anywhere.
    source = CHART.reflectance_acescg
    correction = fit_correction(source, distortion(source), method="plantcv")
    rng = np.random.default_rng(4)
    image = rng.uniform(0.0, 1.0, (16, 16, 3))
    np.testing.assert_allclose(correction.apply(image), distortion(image), atol=1e-9)
    assert correction.residual_rgb.max() < 1e-9


def test_identity_stays_identity_on_float_hdr_values():
    source = CHART.reflectance_acescg
    correction = fit_correction(source, source)
    hdr = np.array([[[2.5, 0.1, 7.0], [1e-4, 3.0, 0.5]]])  # 16-bit/float range, beyond 8-bit
    np.testing.assert_allclose(correction.apply(hdr), hdr, atol=1e-9)
    np.testing.assert_allclose(correction.residual_delta_e, 0.0, atol=1e-6)


def test_plantcv_clip_option_mimics_8_bit_behaviour():
    source = CHART.reflectance_acescg
    correction = fit_correction(source, source, clip=True)
    np.testing.assert_allclose(correction.apply([[2.0, -0.5, 0.5]]), [[1.0, 0.0, 0.5]], atol=1e-9)


@pytest.mark.parametrize("method", sorted(CORRECTION_METHODS))
def test_every_method_undoes_exposure_and_white_balance(method):
    target = CHART.reflectance_acescg
    source = target * np.array([0.6, 0.5, 0.35])  # exposure and white balance gains
    correction = fit_correction(source, target, method=method)
    assert correction.residual_delta_e.max() < 0.05, method


def test_linear_and_affine_recover_their_models():
    target = CHART.reflectance_acescg
    matrix = np.array([[0.8, 0.1, 0.05], [0.05, 0.9, 0.0], [0.02, 0.1, 0.7]])
    source = target @ matrix.T + np.array([0.01, 0.02, 0.0])
    affine = fit_correction(source, target, method="affine")
    np.testing.assert_allclose(affine.corrected_source, target, atol=1e-12)
    linear = fit_correction(target @ matrix.T, target, method="linear")
    np.testing.assert_allclose(linear.corrected_source, target, atol=1e-12)


def test_exclude_leaves_patches_out_of_the_fit_but_reports_them():
    target = CHART.reflectance_acescg
    source = target.copy()
    source[0] = [0.9, 0.2, 0.1]  # a glare-spoiled patch
    fitted = fit_correction(source, target, exclude=[0])
    assert not fitted.used[0] and fitted.used[1:].all()
    assert fitted.residual_delta_e[1:].max() < 1e-6
    assert fitted.residual_delta_e[0] > 10


def test_errors_name_input_and_allowed_values():
    target = CHART.reflectance_acescg
    with pytest.raises(InputError, match="unknown correction method 'cubic'; allowed: 'plantcv'"):
        fit_correction(target, target, method="cubic")
    with pytest.raises(InputError, match="expected two"):
        fit_correction(target[:, :2], target[:, :2])
    with pytest.raises(InputError, match="NaN"):
        fit_correction(np.full((24, 3), np.nan), target)
    with pytest.raises(InputError, match="at least 9 are needed"):
        fit_correction(target, target, exclude=list(range(20)))
