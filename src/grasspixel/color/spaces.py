"""Colour spaces of the paper: linear ACEScg -> CIE XYZ -> Bradford to D50 -> CIE 1976 L*a*b*.

Section 3.3 of the paper converts the mean ACEScg colour of a crop to L*a*b* in three steps, which
this module implements exactly as printed:

1. Eq. (1): ACEScg (AP1 primaries, ACES white) to CIE 1931 XYZ, :data:`MATRIX_ACESCG_TO_XYZ`.
2. Eq. (2): the Bradford chromatic adaptation from the ACES white (the paper calls it "approximately
   CIE daylight 6000 K") to CIE D50, :data:`MATRIX_BRADFORD_ACES_TO_D50`.
3. CIE 1976 L*a*b* relative to the ICC D50 white :data:`ICC_D50_WHITE_XYZ` = (0.9642, 1, 0.8249).

The printed matrices are used, not re-derived ones, so that numbers compare with the paper's to the
digit; ``tests/test_color_spaces.py`` checks that colour-science's AP1 matrix and a Bradford
transform reproduce them to their printed digits. Inverses are the exact matrix inverses.

References
----------
:cite:`ACES` Academy of Motion Picture Arts and Sciences, S-2014-004, ACEScg (2014).
:cite:`Lam85` K. M. Lam, Metamerism and colour constancy, PhD thesis, University of Bradford (1985).
"""

from __future__ import annotations

import colour
import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = [
    "MATRIX_ACESCG_TO_XYZ",
    "MATRIX_BRADFORD_ACES_TO_D50",
    "ICC_D50_WHITE_XYZ",
    "COLOR_BASIS",
    "acescg_to_xyz",
    "xyz_to_acescg",
    "xyz_to_lab",
    "lab_to_xyz",
    "acescg_to_lab",
    "lab_to_acescg",
    "srgb_linear_to_acescg",
    "acescg_to_srgb_linear",
]

#: Eq. (1) of the paper: linear ACEScg RGB to CIE XYZ (the AP1 normalised primary matrix).
MATRIX_ACESCG_TO_XYZ = np.array(
    [
        [0.662454, 0.134004, 0.156188],
        [0.272229, 0.674082, 0.053690],
        [-0.00557465, 0.00406073, 1.01034],
    ]
)

#: Eq. (2) of the paper: Bradford adaptation of XYZ from the ACES white to CIE D50.
MATRIX_BRADFORD_ACES_TO_D50 = np.array(
    [
        [1.03417, 0.0168115, -0.0374782],
        [0.0216255, 0.992232, -0.0127228],
        [-0.00693874, 0.0113271, 0.813008],
    ]
)

#: The ICC profile connection space white, CIE D50, relative to Y = 1.
ICC_D50_WHITE_XYZ = np.array([0.9642, 1.0, 0.8249])

#: What every colour number of grasspixel is relative to, as the results directory's manifest
#: records it: renders in linear ACEScg, L*a*b* relative to D50 after the paper's Bradford
#: adaptation, the CIE 1931 2 degree observer (of the AP1 matrix and the spectral reference's
#: colour matching functions), colour differences in CIEDE2000.
COLOR_BASIS = {
    "rgb": "ACEScg (AP1 primaries, ACES white), linear",
    "rgb_to_xyz": "Eq. (1) of the paper (AP1 normalised primary matrix)",
    "adaptation": "Bradford, ACES white to D50 (Eq. (2) of the paper)",
    "lab": "CIE 1976 L*a*b*",
    "lab_white": "D50",
    "lab_white_xyz": [float(v) for v in ICC_D50_WHITE_XYZ],
    "observer": "CIE 1931 2 deg",
    "delta_e": "CIEDE2000 (kL = kC = kH = 1)",
}

_MATRIX_ACESCG_TO_XYZ_D50 = MATRIX_BRADFORD_ACES_TO_D50 @ MATRIX_ACESCG_TO_XYZ
_MATRIX_XYZ_D50_TO_ACESCG = np.linalg.inv(_MATRIX_ACESCG_TO_XYZ_D50)
_MATRIX_XYZ_TO_ACESCG = np.linalg.inv(MATRIX_ACESCG_TO_XYZ)

# Linear Rec. 709 / sRGB primaries (D65 white) to ACEScg with CAT02, the adaptation ACES uses; only
# for bringing Rec. 709 inputs (most HDRIs, phone JPEGs) into the working space.
_MATRIX_SRGB_TO_ACESCG = colour.matrix_RGB_to_RGB(
    colour.RGB_COLOURSPACES["sRGB"], colour.RGB_COLOURSPACES["ACEScg"], "CAT02"
)
_MATRIX_ACESCG_TO_SRGB = np.linalg.inv(_MATRIX_SRGB_TO_ACESCG)

# CIE 1976 constants, exact rational forms.
_EPSILON = 216.0 / 24389.0
_KAPPA = 24389.0 / 27.0


def _as_triplets(values: ArrayLike, name: str) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise InputError(
            f"{name}: expected an array of shape (..., 3), got shape {array.shape}"
        )
    return array


def _apply(matrix: NDArray[np.float64], values: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.einsum("ij,...j->...i", matrix, values)


def acescg_to_xyz(rgb: ArrayLike, adapt_to_d50: bool = True) -> NDArray[np.float64]:
    """Convert linear ACEScg to CIE XYZ with Eq. (1), then (by default) Eq. (2) to D50.

    Parameters
    ----------
    rgb
        Linear ACEScg values, shape (..., 3).
    adapt_to_d50
        Apply the Bradford adaptation of Eq. (2), giving XYZ relative to D50 (the input of
        :func:`xyz_to_lab`). With False, XYZ stays relative to the ACES white.

    Returns
    -------
    numpy.ndarray
        CIE XYZ, shape (..., 3), Y = 1 for the white.

    References
    ----------
    Paper, Section 3.3, Eq. (1) and Eq. (2).

    Examples
    --------
    >>> acescg_to_xyz([1.0, 1.0, 1.0]).round(4).tolist()
    [0.9642, 1.0, 0.8249]
    """
    values = _as_triplets(rgb, "rgb")
    matrix = _MATRIX_ACESCG_TO_XYZ_D50 if adapt_to_d50 else MATRIX_ACESCG_TO_XYZ
    return _apply(matrix, values)


def xyz_to_acescg(xyz: ArrayLike, adapted_to_d50: bool = True) -> NDArray[np.float64]:
    """Inverse of :func:`acescg_to_xyz` (exact matrix inverse of Eq. (2) then Eq. (1)).

    Examples
    --------
    >>> xyz_to_acescg([0.9642, 1.0, 0.8249]).round(3).tolist()
    [1.0, 1.0, 1.0]
    """
    values = _as_triplets(xyz, "xyz")
    matrix = _MATRIX_XYZ_D50_TO_ACESCG if adapted_to_d50 else _MATRIX_XYZ_TO_ACESCG
    return _apply(matrix, values)


def xyz_to_lab(xyz: ArrayLike, white_xyz: ArrayLike = ICC_D50_WHITE_XYZ) -> NDArray[np.float64]:
    """CIE 1976 L*a*b* of XYZ relative to ``white_xyz`` (default the ICC D50 white).

    Parameters
    ----------
    xyz
        CIE XYZ relative to the white, shape (..., 3).
    white_xyz
        Reference white, default (0.9642, 1.0, 0.8249).

    Returns
    -------
    numpy.ndarray
        L*, a*, b*, shape (..., 3).

    References
    ----------
    CIE 015:2018, Colorimetry, Section 8.2.1.

    Examples
    --------
    >>> xyz_to_lab([0.9642, 1.0, 0.8249]).round(6).tolist()
    [100.0, 0.0, 0.0]
    """
    values = _as_triplets(xyz, "xyz")
    ratios = values / np.asarray(white_xyz, dtype=np.float64)
    f = np.where(ratios > _EPSILON, np.cbrt(ratios), (_KAPPA * ratios + 16.0) / 116.0)
    lightness = 116.0 * f[..., 1] - 16.0
    a = 500.0 * (f[..., 0] - f[..., 1])
    b = 200.0 * (f[..., 1] - f[..., 2])
    return np.stack([lightness, a, b], axis=-1)


def lab_to_xyz(lab: ArrayLike, white_xyz: ArrayLike = ICC_D50_WHITE_XYZ) -> NDArray[np.float64]:
    """Inverse of :func:`xyz_to_lab`.

    Examples
    --------
    >>> lab_to_xyz([100.0, 0.0, 0.0]).round(4).tolist()
    [0.9642, 1.0, 0.8249]
    """
    values = _as_triplets(lab, "lab")
    fy = (values[..., 0] + 16.0) / 116.0
    fx = fy + values[..., 1] / 500.0
    fz = fy - values[..., 2] / 200.0
    f = np.stack([fx, fy, fz], axis=-1)
    cubes = f**3
    ratios = np.where(cubes > _EPSILON, cubes, (116.0 * f - 16.0) / _KAPPA)
    # L* below 8 uses the linear segment for Y as well (CIE 015 inverse).
    y_linear = values[..., 0] / _KAPPA
    ratios[..., 1] = np.where(values[..., 0] > _KAPPA * _EPSILON, cubes[..., 1], y_linear)
    return ratios * np.asarray(white_xyz, dtype=np.float64)


def acescg_to_lab(rgb: ArrayLike) -> NDArray[np.float64]:
    """L*a*b* (D50) of linear ACEScg: Eq. (1), Eq. (2), then CIE 1976 L*a*b*.

    This is the conversion the paper applies to the mean colour of a crop (Section 3.3); the same
    function serves real photographs and renders.

    Parameters
    ----------
    rgb
        Linear ACEScg, shape (..., 3), with the chart white near 1.

    Returns
    -------
    numpy.ndarray
        L*a*b*, shape (..., 3).

    Examples
    --------
    >>> acescg_to_lab([0.18, 0.18, 0.18]).round(2).tolist()
    [49.5, 0.0, -0.0]
    """
    return xyz_to_lab(acescg_to_xyz(rgb))


def lab_to_acescg(lab: ArrayLike) -> NDArray[np.float64]:
    """Linear ACEScg of L*a*b* (D50): the exact inverse of :func:`acescg_to_lab`.

    Used to turn a chart datasheet's Lab into the reflectance a renderer needs.

    Examples
    --------
    >>> lab_to_acescg([100.0, 0.0, 0.0]).round(4).tolist()
    [1.0, 1.0, 1.0]
    """
    return xyz_to_acescg(lab_to_xyz(lab))


def srgb_linear_to_acescg(rgb: ArrayLike) -> NDArray[np.float64]:
    """Linear Rec. 709 / sRGB primaries (D65) to linear ACEScg (CAT02-adapted, as in ACES).

    Examples
    --------
    >>> srgb_linear_to_acescg([1.0, 1.0, 1.0]).round(3).tolist()
    [1.0, 1.0, 1.0]
    """
    return _apply(_MATRIX_SRGB_TO_ACESCG, _as_triplets(rgb, "rgb"))


def acescg_to_srgb_linear(rgb: ArrayLike) -> NDArray[np.float64]:
    """Linear ACEScg to linear Rec. 709 / sRGB primaries: inverse of :func:`srgb_linear_to_acescg`."""
    return _apply(_MATRIX_ACESCG_TO_SRGB, _as_triplets(rgb, "rgb"))
