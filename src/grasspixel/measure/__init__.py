"""Measurement: image in, chart patch means and pixel L*a*b* out (Sections 3.3 and 4.2).

The same functions measure real photographs (brought in by :mod:`grasspixel.photos`) and renders;
that is the point of the method.

- :mod:`~grasspixel.measure.window`: window means, patch means, correct-average-convert.
- :mod:`~grasspixel.measure.crop`: the measured window (the paper's square about the pixel's centre).
- :mod:`~grasspixel.measure.estimators`: how a window's independent renders become one Lab (registry).
- :mod:`~grasspixel.measure.parts`: the independent renders of one measurement, their seeds.
- :mod:`~grasspixel.measure.measurement`: the one measurement of a viewpoint (render service, chart,
  correction, crop, estimator).
- :mod:`~grasspixel.measure.sweep`: the length sweep of one viewpoint (imported on its own:
  ``from grasspixel.measure.sweep import sweep``, as it loads the render stage).
"""

from typing import TYPE_CHECKING

from grasspixel._lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (grasspixel._lazy): the CLI builds its parsers cheaply
    from grasspixel.measure.estimators import ESTIMATORS, corrected_window_lab, validate_estimator
    from grasspixel.measure.window import check_window, image_to_lab, inset_box, patch_means, window_mean

__all__ = [
    "ESTIMATORS",
    "corrected_window_lab",
    "validate_estimator",
    "check_window",
    "image_to_lab",
    "inset_box",
    "patch_means",
    "window_mean",
]

__getattr__, __dir__ = lazy_exports(__name__, __file__)
