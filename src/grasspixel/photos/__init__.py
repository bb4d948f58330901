"""Photo intake: real photographs of the pixel and its chart to the Lab and chart tables (Section 3.3).

- :mod:`~grasspixel.photos.images`: loading photos (TIFF, EXR, raw, JPEG/PNG) as linear float.
- :mod:`~grasspixel.photos.chart`: chart patches from four corners, flags, exposure check.
- :mod:`~grasspixel.photos.session`: photo sessions (TOML) to the Lab and chart tables.
- :mod:`~grasspixel.photos.contact_sheet`: the session's photos with their windows, for looking.

A photo is measured by the measure stage's own code (:mod:`grasspixel.measure.window`, the ``tiff``
estimator's correct-average-convert): this stage only brings the image to it.
"""

from typing import TYPE_CHECKING

from grasspixel._lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (grasspixel._lazy): the CLI builds its parsers cheaply
    from grasspixel.photos.chart import (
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
    from grasspixel.photos.images import (
        IMAGE_SUFFIXES,
        develop_raw,
        image_color_space,
        image_full_scale,
        load_image,
        srgb_image_to_acescg,
    )
    from grasspixel.photos.session import (
        PhotoSession,
        SessionMeasurement,
        load_session,
        measure_photo,
        measure_session,
        parse_session,
    )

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
]

__getattr__, __dir__ = lazy_exports(__name__, __file__)
