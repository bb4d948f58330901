"""The display stage: M x N grass pixels showing an image, rendered as a viewer sees it (issue 26).

Public API:

* :func:`render_display` (:mod:`grasspixel.display.render`): each image's pixels at the lengths a
  control table gives, the display rendered with its meshes instanced and every pixel measured with
  the viewpoint's measurement (crop, chart correction, estimator) -> :class:`DisplayFrame`;
  :class:`DisplaySpec` (modules, pitch, pixel-to-pixel variation);
* :func:`read_gray_image`, :func:`read_gray_images`, :func:`gray_levels`
  (:mod:`grasspixel.display.images`): the images, and the level of each gray code;
* :func:`write_frame` (:mod:`grasspixel.display.output`): a frame's EXR, PNG, ``lengths.csv``,
  ``pixels.csv`` and dE00 map.

See ``docs/display.md``, "Rendering a display".
"""

from typing import TYPE_CHECKING

from grasspixel._lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (grasspixel._lazy)
    from grasspixel.display.images import GRAY_SUFFIXES, GrayImage, gray_levels, read_gray_image, read_gray_images
    from grasspixel.display.output import frame_names, write_delta_e_map, write_frame, write_target_picture
    from grasspixel.display.render import (
        DisplayFrame,
        DisplaySpec,
        PixelView,
        check_layout,
        display_window_px,
        parse_grid,
        pixel_windows_px,
        render_display,
        select_lut,
    )

__all__ = [
    "GRAY_SUFFIXES",
    "GrayImage",
    "gray_levels",
    "read_gray_image",
    "read_gray_images",
    "frame_names",
    "write_delta_e_map",
    "write_frame",
    "write_target_picture",
    "DisplayFrame",
    "DisplaySpec",
    "PixelView",
    "check_layout",
    "display_window_px",
    "parse_grid",
    "pixel_windows_px",
    "render_display",
    "select_lut",
]

__getattr__, __dir__ = lazy_exports(__name__, __file__)
