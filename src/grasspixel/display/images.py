"""The images a display shows: gray codes read from files, and the control level of each pixel.

An image is a grid of gray codes, one per display pixel: row 0 is the image's top row and column 0
its left column (where they stand on the display: :mod:`grasspixel.scene.display`). Its size must be
the display's (columns x rows), and it must be gray: one channel, or three equal colour channels (an
alpha channel must be opaque everywhere). Files are read with Pillow (through imageio, as the photo
loader reads PNG and JPEG) as stored, without any decoding of light: a gray code is a control value,
not a colour. 8-bit (codes 0 - 255), 16-bit (0 - 65535) and 1-bit (0 - 1) images are read.

Gray code to level: a table of ``L = 2**bits`` levels maps code ``g`` of an image whose largest code
is ``G`` (255 for 8 bits) to level ``floor(g * (L - 1) / G + 1/2)``: an 8-bit image and an 8-bit
table map gray ``g`` to level ``g`` exactly; a 16-bit image to an 8-bit table rounds ``g / 257``; a
4-bit table takes every 17th code (:func:`gray_levels`).

An animation is a folder of images: every file with a suffix of :data:`GRAY_SUFFIXES`, in the order
of their names, one frame each.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import DataFileError, InputError

__all__ = ["GRAY_SUFFIXES", "GrayImage", "read_gray_image", "read_gray_images", "gray_levels"]

#: The image files a display reads (lower case).
GRAY_SUFFIXES = (".png", ".tif", ".tiff", ".pgm", ".bmp")


@dataclass(frozen=True)
class GrayImage:
    """One image's gray codes ``(rows, cols)``, the largest code its format holds, and its file."""

    path: Path
    codes: NDArray[np.int64]
    max_code: int

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.codes.shape[0]), int(self.codes.shape[1]))


def _gray_codes(array: NDArray, path: Path) -> NDArray:
    """The one gray channel of a decoded image, or a DataFileError saying why it is not gray."""
    if array.ndim == 2:
        return array
    if array.ndim != 3 or array.shape[2] not in (2, 3, 4):
        raise DataFileError(f"{path}: not a grayscale image (shape {array.shape}); allowed: one gray channel")
    channels = array.shape[2]
    if channels in (2, 4):
        alpha = array[..., -1]
        full = True if alpha.dtype == bool else np.iinfo(alpha.dtype).max
        if not np.all(alpha == full):
            raise DataFileError(f"{path}: has transparent pixels; allowed: an opaque gray image")
    color = array[..., :1] if channels == 2 else array[..., :3]
    if not np.all(color == color[..., :1]):
        raise DataFileError(f"{path}: not a grayscale image (its colour channels differ); allowed: one gray "
                            "channel, or R = G = B in every pixel")
    return color[..., 0]


def read_gray_image(path: str | os.PathLike, shape: tuple[int, int] | None = None) -> GrayImage:
    """Read one gray image; ``shape`` ``(rows, cols)`` is the display's (None: any size).

    Raises :class:`~grasspixel.errors.DataFileError` (one line naming the file) for a file that cannot
    be read, is not gray, has another sample type than 1, 8 or 16 bits, or has another size.
    """
    import imageio.v3 as iio

    source = Path(path)
    if source.suffix.lower() not in GRAY_SUFFIXES:
        raise DataFileError(f"{source}: suffix {source.suffix!r} is not an image the display reads; allowed: "
                            f"{', '.join(GRAY_SUFFIXES)}")
    try:
        array = np.asarray(iio.imread(source, plugin="pillow"))
    except Exception as error:  # Pillow: "cannot identify image file", truncated files, missing files
        text = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise DataFileError(f"{source}: cannot read image ({text})") from None
    codes = _gray_codes(array, source)
    maxima = {np.dtype(bool): 1, np.dtype(np.uint8): 255, np.dtype(np.uint16): 65535}
    if codes.dtype not in maxima:
        raise DataFileError(f"{source}: sample type {codes.dtype} is not supported; allowed: 1-, 8- or 16-bit gray")
    if codes.size == 0:
        raise DataFileError(f"{source}: the image has no pixels")
    if shape is not None and tuple(codes.shape) != tuple(shape):
        rows, cols = shape
        raise DataFileError(f"{source}: the image is {codes.shape[1]} x {codes.shape[0]} px (columns x rows); "
                            f"the display is {cols} x {rows} pixels, allowed: an image of that size")
    result = np.ascontiguousarray(codes.astype(np.int64))
    result.setflags(write=False)
    return GrayImage(source, result, maxima[codes.dtype])


def read_gray_images(path: str | os.PathLike, shape: tuple[int, int] | None = None) -> list[GrayImage]:
    """The image at ``path``, or every image of the folder ``path`` in the order of their names (an
    animation); all are read and checked before the first is used."""
    source = Path(path)
    if source.is_dir():
        files = sorted(p for p in source.iterdir() if p.is_file() and p.suffix.lower() in GRAY_SUFFIXES)
        if not files:
            raise DataFileError(f"{source}: the folder holds no image; allowed: files ending in "
                                f"{', '.join(GRAY_SUFFIXES)}")
        return [read_gray_image(p, shape) for p in files]
    if not source.exists():
        raise DataFileError(f"{source}: no such file or folder")
    return [read_gray_image(source, shape)]


def gray_levels(codes: ArrayLike, max_code: int, levels: int) -> NDArray[np.int64]:
    """The control level of each gray code (see the module docstring).

    Examples
    --------
    >>> gray_levels([0, 1, 128, 255], 255, 256).tolist()
    [0, 1, 128, 255]
    >>> gray_levels([0, 257, 65535], 65535, 256).tolist()
    [0, 1, 255]
    >>> gray_levels([0, 8, 9, 255], 255, 16).tolist()
    [0, 0, 1, 15]
    """
    array = np.asarray(codes, dtype=np.int64)
    if int(max_code) < 1 or int(levels) < 2:
        raise InputError(f"gray_levels: max_code {max_code!r} must be >= 1 and levels {levels!r} >= 2")
    if array.size and (array.min() < 0 or array.max() > max_code):
        raise InputError(f"codes: must lie in [0, {max_code}]")
    # exact integer arithmetic: floor((2 g (L - 1) + G) / (2 G))
    return (2 * array * (int(levels) - 1) + int(max_code)) // (2 * int(max_code))
