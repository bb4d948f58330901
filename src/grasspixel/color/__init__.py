"""Colour science of the paper: colour spaces (Eq. 1, Eq. 2, L*a*b*), CIEDE2000, charts and
colour correction. Pure functions on arrays of shape (..., 3)."""

from typing import TYPE_CHECKING

from grasspixel._lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (grasspixel._lazy): the CLI builds its parsers cheaply
    from grasspixel.color.charts import CHART_NAMES, Chart, get_chart
    from grasspixel.color.correction import CORRECTION_METHODS, ColorCorrection, fit_correction
    from grasspixel.color.difference import DELTA_E_METHODS, delta_e, delta_e00, delta_e76
    from grasspixel.color.spaces import (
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

__all__ = [
    "CHART_NAMES",
    "Chart",
    "get_chart",
    "CORRECTION_METHODS",
    "ColorCorrection",
    "fit_correction",
    "DELTA_E_METHODS",
    "delta_e",
    "delta_e00",
    "delta_e76",
    "ICC_D50_WHITE_XYZ",
    "MATRIX_ACESCG_TO_XYZ",
    "MATRIX_BRADFORD_ACES_TO_D50",
    "acescg_to_lab",
    "acescg_to_srgb_linear",
    "acescg_to_xyz",
    "lab_to_acescg",
    "lab_to_xyz",
    "srgb_linear_to_acescg",
    "xyz_to_acescg",
    "xyz_to_lab",
]

__getattr__, __dir__ = lazy_exports(__name__, __file__)
