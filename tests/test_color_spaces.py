"""Eq. 1, Eq. 2 and CIE L*a*b*: the paper's matrices, their provenance and exact round trips."""

import colour
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from grasspixel.color import (
    ICC_D50_WHITE_XYZ,
    MATRIX_ACESCG_TO_XYZ,
    MATRIX_BRADFORD_ACES_TO_D50,
    acescg_to_lab,
    acescg_to_srgb_linear,
    acescg_to_xyz,
    lab_to_acescg,
    lab_to_xyz,
    srgb_linear_to_acescg,
    xyz_to_acescg,
    xyz_to_lab,
)
from grasspixel.errors import InputError


# The matrices exactly as printed in the paper, as text: the number of decimals printed sets the
# precision each entry is checked to (one unit in the last printed digit).
EQ1_PRINTED = [
    ["0.662454", "0.134004", "0.156188"],
    ["0.272229", "0.674082", "0.053690"],
    ["-0.00557465", "0.00406073", "1.01034"],
]
EQ2_PRINTED = [
    ["1.03417", "0.0168115", "-0.0374782"],
    ["0.0216255", "0.992232", "-0.0127228"],
    ["-0.00693874", "0.0113271", "0.813008"],
]


def _agree_to_printed_digits(derived, printed, units=1.0):
    for d, text in zip(np.ravel(derived), np.ravel(printed)):
        unit = 10.0 ** -len(text.split(".")[1])
        assert abs(float(d) - float(text)) <= units * unit, (float(d), text)


def test_module_matrices_are_the_printed_ones():
    np.testing.assert_array_equal(MATRIX_ACESCG_TO_XYZ, np.array(EQ1_PRINTED, dtype=float))
    np.testing.assert_array_equal(MATRIX_BRADFORD_ACES_TO_D50, np.array(EQ2_PRINTED, dtype=float))


def test_eq1_is_colour_science_ap1_matrix():
    _agree_to_printed_digits(colour.RGB_COLOURSPACES["ACEScg"].matrix_RGB_to_XYZ, EQ1_PRINTED)


def test_eq2_is_bradford_from_aces_white_to_icc_d50():
    aces_white = colour.xy_to_XYZ(colour.RGB_COLOURSPACES["ACEScg"].whitepoint)
    bradford = colour.adaptation.matrix_chromatic_adaptation_VonKries(
        aces_white, ICC_D50_WHITE_XYZ, transform="Bradford"
    )
    # Eq. 2 is printed with 6 significant digits, but its last digit does not always follow from
    # colour-science's AP1 white (the paper's tool used a slightly different white or Bradford
    # rounding): every entry agrees within 1.5e-6 absolute, i.e. to 5 decimals, and the effect on
    # L*a*b* is far below anything measurable (checked next).
    np.testing.assert_allclose(bradford, np.array(EQ2_PRINTED, dtype=float), rtol=0, atol=1.5e-6)
    _agree_to_printed_digits(bradford[0], EQ2_PRINTED[0], units=2.0)
    rgb = np.random.default_rng(0).uniform(0, 1, (200, 3))
    from grasspixel.color import delta_e00

    derived_lab = xyz_to_lab(np.einsum("ij,nj->ni", bradford @ MATRIX_ACESCG_TO_XYZ, rgb))
    assert float(delta_e00(derived_lab, acescg_to_lab(rgb)).max()) < 1e-3


def test_aces_white_maps_onto_d50_and_lab_white():
    np.testing.assert_allclose(acescg_to_xyz([1, 1, 1]), ICC_D50_WHITE_XYZ, atol=2e-6)
    np.testing.assert_allclose(acescg_to_lab([1, 1, 1]), [100, 0, 0], atol=5e-4)


def test_lab_matches_colour_science_with_icc_white():
    rng = np.random.default_rng(1)
    xyz = rng.uniform(0.0, 1.0, (100, 3))
    expected = colour.XYZ_to_Lab(xyz, colour.XYZ_to_xy(ICC_D50_WHITE_XYZ))
    np.testing.assert_allclose(xyz_to_lab(xyz), expected, atol=1e-9)


def test_unadapted_xyz_round_trip():
    rgb = np.array([0.2, 0.5, 0.9])
    np.testing.assert_allclose(xyz_to_acescg(acescg_to_xyz(rgb, False), False), rgb, atol=1e-12)


finite = st.floats(min_value=0.0, max_value=4.0, allow_nan=False, width=64)


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, (5, 3), elements=finite))
def test_acescg_lab_round_trip(rgb):
    back = lab_to_acescg(acescg_to_lab(rgb))
    np.testing.assert_allclose(back, rgb, atol=1e-9, rtol=1e-9)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(0.0, 100.0), st.floats(-120.0, 120.0), st.floats(-120.0, 120.0)
)
def test_lab_xyz_round_trip_including_dark_segment(L, a, b):
    lab = np.array([L, a, b])
    np.testing.assert_allclose(xyz_to_lab(lab_to_xyz(lab)), lab, atol=1e-8)


def test_srgb_round_trip_and_gray_stays_gray():
    rgb = np.array([[0.1, 0.4, 0.8], [0.3, 0.3, 0.3]])
    np.testing.assert_allclose(acescg_to_srgb_linear(srgb_linear_to_acescg(rgb)), rgb, atol=1e-12)
    gray = srgb_linear_to_acescg([0.3, 0.3, 0.3])
    assert np.ptp(gray) < 1e-3 * 0.3


def test_shape_errors_name_the_input():
    with pytest.raises(InputError, match=r"rgb: expected an array of shape \(\.\.\., 3\)"):
        acescg_to_lab([1.0, 2.0])
