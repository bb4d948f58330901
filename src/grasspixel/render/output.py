"""Image files of renders: OpenEXR (float), 16-bit TIFF (the paper's format), PNG previews.

Renders are float32 arrays of linear ACEScg (h, w, 3). Three file formats:

- **OpenEXR** (:func:`write_exr`): the data itself, float32 (default) or half, linear ACEScg,
  with the ``chromaticities`` attribute set to the AP1 primaries and ACES white, so viewers that
  read it show the right colours.
- **16-bit TIFF** (:func:`write_tiff16`): the paper's format (Section 5.1.2: "16-bit TIFF", and its
  photos were developed to 16-bit ACEScg TIFFs). Linear ACEScg is stored as
  ``round(clip(value / scale, 0, 1) * 65535)``. ``scale`` is the ACEScg value stored as 65535:
  by default the smallest power of two not below the image's largest value (so nothing clips and
  the scale is exact in binary; renders are in absolute units, a white patch under the 2000 lx
  booth is several hundred), or a number given by the caller (1.0 for reflectance-like images).
  It is written into the TIFF's ImageDescription as
  ``grasspixel: linear ACEScg, value = code / 65535 * scale, scale=<scale>`` so that a reader
  (:func:`read_tiff16`) can undo it. Values above a given ``scale`` clip.
- **PNG preview** (:func:`write_png_preview`), for looking only, never for measuring: ACEScg ->
  linear sRGB (:func:`grasspixel.color.acescg_to_srgb_linear`, CAT02 from the ACES white to D65),
  times the exposure ``2 ** exposure_stops``, clipped to [0, 1], then the sRGB transfer function
  (IEC 61966-2-1) and 8 bits. ``exposure_stops=None`` picks the exposure that puts the mean
  luminance of the image at 0.18 (an 18 % gray, as the paper set its camera with a gray card).

Every file is written through :func:`grasspixel.fileio.atomic_path`: nothing half-written.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color import acescg_to_srgb_linear
from grasspixel.errors import InputError
from grasspixel.fileio import atomic_path

__all__ = [
    "ACES_AP1_CHROMATICITIES",
    "TIFF_DESCRIPTION_PREFIX",
    "check_image",
    "write_exr",
    "read_exr",
    "auto_tiff_scale",
    "write_tiff16",
    "read_tiff16",
    "srgb_encode",
    "preview_srgb8",
    "write_png_preview",
]

#: AP1 primaries and the ACES white (x, y): red, green, blue, white (S-2014-004).
ACES_AP1_CHROMATICITIES = (0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767)
#: Start of the ImageDescription of the TIFFs this module writes.
TIFF_DESCRIPTION_PREFIX = "grasspixel: linear ACEScg, value = code / 65535 * scale, scale="


def check_image(image: ArrayLike, name: str = "image") -> NDArray[np.float32]:
    """Validate a (h, w, 3) finite float image and return it as float32."""
    array = np.asarray(image, dtype=np.float32)
    if array.ndim != 3 or array.shape[2] != 3 or array.shape[0] == 0 or array.shape[1] == 0:
        raise InputError(f"{name}: expected an array of shape (height, width, 3), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name}: contains NaN or infinite values")
    return array


def write_exr(path: str | os.PathLike, image: ArrayLike, half: bool = False) -> Path:
    """Write linear ACEScg as an RGB OpenEXR file (float32, or half with ``half=True``).

    Parameters
    ----------
    path
        Destination (``.exr``).
    image
        Linear ACEScg, (h, w, 3).
    half
        Store 16-bit half floats (smaller; about 3 significant digits) instead of float32.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    import OpenEXR

    array = check_image(image)
    pixels = np.ascontiguousarray(array.astype(np.float16 if half else np.float32))
    header = {
        "compression": OpenEXR.ZIP_COMPRESSION,
        "type": OpenEXR.scanlineimage,
        "chromaticities": ACES_AP1_CHROMATICITIES,
    }
    with atomic_path(path) as tmp:
        with OpenEXR.File(header, {"RGB": pixels}) as exr:
            exr.write(str(tmp))
    return Path(path)


def read_exr(path: str | os.PathLike) -> NDArray[np.float32]:
    """Read an RGB OpenEXR written by :func:`write_exr` as float32 (h, w, 3)."""
    import OpenEXR

    with OpenEXR.File(str(path)) as exr:
        channels = exr.channels()
        if "RGB" in channels:
            return np.asarray(channels["RGB"].pixels, dtype=np.float32)
        return np.stack([np.asarray(channels[c].pixels, dtype=np.float32) for c in "RGB"], axis=-1)


def auto_tiff_scale(image: ArrayLike) -> float:
    """Smallest power of two not below the largest value of ``image`` (1.0 for a dark image).

    Examples
    --------
    >>> auto_tiff_scale(np.array([0.2, 0.7])), auto_tiff_scale(np.array([300.0]))
    (1.0, 512.0)
    """
    peak = float(np.max(image)) if np.size(image) else 0.0
    return float(2.0 ** math.ceil(math.log2(peak))) if peak > 1.0 else 1.0


def write_tiff16(path: str | os.PathLike, image: ArrayLike, scale: float | None = None) -> Path:
    """Write linear ACEScg as a 16-bit RGB TIFF: ``code = round(clip(value / scale, 0, 1) * 65535)``.

    Parameters
    ----------
    path
        Destination (``.tif`` / ``.tiff``).
    image
        Linear ACEScg, (h, w, 3).
    scale
        ACEScg value stored as 65535; None (default): :func:`auto_tiff_scale`. Recorded in the
        ImageDescription tag.

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.tif"
    >>> _ = write_tiff16(p, np.full((2, 2, 3), 0.5, np.float32))
    >>> round(float(read_tiff16(p)[0, 0, 0]), 4)
    0.5
    """
    import tifffile

    array = check_image(image).astype(np.float64)
    if scale is None:
        scale = auto_tiff_scale(array)
    if not (np.isfinite(scale) and scale > 0):
        raise InputError(f"scale: the ACEScg value stored as 65535 must be > 0, got {scale!r}")
    codes = np.round(np.clip(array / scale, 0.0, 1.0) * 65535.0).astype(np.uint16)
    with atomic_path(path) as tmp:
        tifffile.imwrite(
            tmp, codes, photometric="rgb", compression="zlib",
            description=f"{TIFF_DESCRIPTION_PREFIX}{float(scale)!r}", metadata=None,
        )
    return Path(path)


def read_tiff16(path: str | os.PathLike) -> NDArray[np.float32]:
    """Read a TIFF from :func:`write_tiff16` back to linear ACEScg (its recorded scale applied)."""
    import tifffile

    with tifffile.TiffFile(str(path)) as tif:
        codes = tif.pages[0].asarray()
        description = tif.pages[0].description or ""
    scale = 1.0
    if description.startswith(TIFF_DESCRIPTION_PREFIX):
        scale = float(description[len(TIFF_DESCRIPTION_PREFIX):])
    return (codes.astype(np.float64) / 65535.0 * scale).astype(np.float32)


def srgb_encode(linear: ArrayLike) -> NDArray[np.float64]:
    """The sRGB transfer function (IEC 61966-2-1) of linear values in [0, 1].

    Examples
    --------
    >>> [round(float(v), 4) for v in srgb_encode([0.0, 0.0031308, 0.18, 1.0])]
    [0.0, 0.0404, 0.4614, 1.0]
    """
    x = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def preview_srgb8(image: ArrayLike, exposure_stops: float | None = 0.0) -> NDArray[np.uint8]:
    """Display-referred 8-bit sRGB of a linear ACEScg image (for looking only).

    Parameters
    ----------
    image
        Linear ACEScg, (h, w, 3).
    exposure_stops
        Multiply by ``2 ** exposure_stops`` before display encoding; None: the exposure that maps
        the mean luminance (Rec. 709 weights of linear sRGB) to 0.18.

    Returns
    -------
    numpy.ndarray
        uint8 (h, w, 3).
    """
    linear = acescg_to_srgb_linear(check_image(image).astype(np.float64))
    if exposure_stops is None:
        luminance = float(np.mean(linear @ np.array([0.2126, 0.7152, 0.0722])))
        gain = 0.18 / luminance if luminance > 0 else 1.0
    else:
        gain = 2.0 ** float(exposure_stops)
    return np.round(srgb_encode(linear * gain) * 255.0).astype(np.uint8)


def write_png_preview(path: str | os.PathLike, image: ArrayLike, exposure_stops: float | None = 0.0) -> Path:
    """Write an 8-bit sRGB PNG preview of linear ACEScg (see :func:`preview_srgb8`)."""
    import imageio.v3 as iio

    pixels = preview_srgb8(image, exposure_stops)
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, pixels, extension=".png")
    return Path(path)
