"""Measurement: image in, chart patch means and pixel L*a*b* out (Sections 3.3 and 4.2).

The same functions measure real photographs and renders; that is the point of the method.
"""

from grasspixel.measure.window import check_window, image_to_lab, inset_box, patch_means, window_mean

__all__ = ["check_window", "image_to_lab", "inset_box", "patch_means", "window_mean"]
