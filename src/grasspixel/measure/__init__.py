"""Measurement: image in, chart patch means and pixel L*a*b* out (Sections 3.3 and 4.2).

The same functions measure real photographs and renders; that is the point of the method.

- :mod:`~grasspixel.measure.window`: window means, patch means, correct-average-convert.
- :mod:`~grasspixel.measure.images`: loading photos (TIFF, EXR, raw, JPEG/PNG) as linear float.
- :mod:`~grasspixel.measure.chart`: chart patches from four corners, flags, exposure check.
- :mod:`~grasspixel.measure.session`: photo sessions (TOML) to the Lab and chart tables.
- :mod:`~grasspixel.measure.sweep`: renders measured the same way: the chart once, the pixel window
  per green length, Lab per length, with each length's noise measured (imported on its own:
  ``from grasspixel.measure.sweep import sweep``, as it loads the render stage).
"""

from typing import TYPE_CHECKING

from grasspixel._lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (grasspixel._lazy): the CLI builds its parsers cheaply
    from grasspixel.measure.chart import (
        PATCH_FLAGS,
        ChartPatches,
        CorrectionFigures,
        ExposureReport,
        apply_homography,
        chart_patches,
        check_corners,
        correction_figures,
        exposure_check,
        gray_card_exposure,
        homography_from_points,
    )
    from grasspixel.measure.images import (
        IMAGE_SUFFIXES,
        develop_raw,
        image_color_space,
        image_full_scale,
        load_image,
        srgb_image_to_acescg,
    )
    from grasspixel.measure.session import (
        PhotoSession,
        SessionMeasurement,
        load_session,
        measure_photo,
        measure_session,
        parse_session,
    )
    from grasspixel.measure.window import check_window, image_to_lab, inset_box, patch_means, window_mean

__all__ = [
    "PATCH_FLAGS",
    "ChartPatches",
    "CorrectionFigures",
    "ExposureReport",
    "apply_homography",
    "chart_patches",
    "check_corners",
    "correction_figures",
    "exposure_check",
    "gray_card_exposure",
    "homography_from_points",
    "IMAGE_SUFFIXES",
    "develop_raw",
    "image_color_space",
    "image_full_scale",
    "load_image",
    "srgb_image_to_acescg",
    "PhotoSession",
    "SessionMeasurement",
    "load_session",
    "measure_photo",
    "measure_session",
    "parse_session",
    "check_window",
    "image_to_lab",
    "inset_box",
    "patch_means",
    "window_mean",
]

__getattr__, __dir__ = lazy_exports(__name__, __file__)
