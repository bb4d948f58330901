"""Loading real photographs as linear images (Section 3.3 of the paper, "development").

The paper shoots raw images and develops them "as 16-bit TIFF images in ACEScG color space" with
RawTherapee (Section 5.1.1). Every measurement in grasspixel works on *linear* light, so
:func:`load_image` decodes each supported format to a linear float32 array of shape (h, w, 3):

==========================  ===========================================================  ==================
suffix                      decoding                                                     colour space
==========================  ===========================================================  ==================
``.tif``, ``.tiff``         16-bit integers scaled 0..65535 -> 0..1 (times the scale     linear ACEScg
                            grasspixel's render writer records); float as stored (the
                            paper's development)
``.exr``                    half/float as stored (OpenEXR); an AP0 ``chromaticities``    linear ACEScg
                            attribute (ACES2065-1 files) is converted to AP1
camera raw (``.nef``,       rawpy (LibRaw): fixed white balance (camera's as-shot or     linear ACEScg
``.cr2``, ``.dng``, ...)    given multipliers), no auto-brightening, gamma 1, 16 bit,
                            output to ACES (AP0), then AP0 -> AP1 with colour-science's
                            matrix
``.jpg``, ``.jpeg``,        8-bit sRGB decoded with the sRGB EOTF (IEC 61966-2-1)        linear sRGB
``.png``                    (16-bit gray PNG too; 16-bit colour PNG is refused: Pillow   (Rec. 709)
                            would truncate it to 8 bits)
==========================  ===========================================================  ==================

JPEG/PNG images (charts shot with phones) keep their Rec. 709 primaries unless ``to_acescg=True``
(or :func:`srgb_image_to_acescg`) converts them; a measurement that computes L*a*b* must work in
ACEScg, so the photo-session code always converts them. 8-bit TIFFs are refused: they are almost
never linear, and guessing their encoding would bias every measurement.

A file that cannot be decoded (corrupted, truncated, wrong content for its suffix) raises
:class:`~grasspixel.errors.DataFileError` with one line naming the file.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Sequence

import colour
import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color.spaces import srgb_linear_to_acescg
from grasspixel.errors import DataFileError, InputError

__all__ = [
    "load_image",
    "image_color_space",
    "srgb_image_to_acescg",
    "develop_raw",
    "IMAGE_SUFFIXES",
    "RAW_SUFFIXES",
    "MATRIX_AP0_TO_AP1",
    "GRASSPIXEL_TIFF_PREFIX",
    "image_full_scale",
]

#: ACES2065-1 (AP0) to ACEScg (AP1); both share the ACES white, so no adaptation is involved.
MATRIX_AP0_TO_AP1 = colour.matrix_RGB_to_RGB(
    colour.RGB_COLOURSPACES["ACES2065-1"], colour.RGB_COLOURSPACES["ACEScg"], None
)

#: Camera raw suffixes handed to rawpy (LibRaw reads many more; these are the common ones).
RAW_SUFFIXES = (
    ".nef", ".nrw", ".cr2", ".cr3", ".crw", ".arw", ".srf", ".sr2", ".dng", ".raf", ".orf",
    ".rw2", ".pef", ".srw", ".x3f", ".3fr", ".iiq", ".erf", ".kdc", ".mrw", ".raw", ".rwl",
)  # fmt: skip

#: ImageDescription of grasspixel's own 16-bit TIFF writer (:func:`grasspixel.render.output.write_tiff16`):
#: ``value = code / 65535 * scale``, so that renders brighter than 1.0 survive 16 bits.
GRASSPIXEL_TIFF_PREFIX = "grasspixel: linear ACEScg, value = code / 65535 * scale, scale="

_AP0_CHROMATICITIES = (0.7347, 0.2653, 0.0, 1.0, 0.0001, -0.077, 0.32168, 0.33767)


def _fail(path: Path, reason: object) -> DataFileError:
    text = str(reason).strip().splitlines()[0] if str(reason).strip() else type(reason).__name__
    return DataFileError(f"{path}: cannot read image ({text})")


def _as_rgb(array: NDArray, path: Path) -> NDArray:
    """Bring a decoded array to (h, w, 3): drop alpha, replicate gray, undo planar layout."""
    if array.ndim == 2:
        return np.repeat(array[:, :, None], 3, axis=2)
    if array.ndim == 3 and array.shape[2] not in (1, 3, 4) and array.shape[0] in (3, 4):
        array = np.moveaxis(array, 0, 2)  # planar TIFF (samples, h, w)
    if array.ndim != 3 or array.shape[2] not in (1, 3, 4):
        raise DataFileError(
            f"{path}: expected an RGB image of shape (height, width, 3), got an array of shape "
            f"{array.shape}"
        )
    if array.shape[2] == 1:
        return np.repeat(array, 3, axis=2)
    return array[:, :, :3]


def _finite(image: NDArray[np.float32], path: Path) -> NDArray[np.float32]:
    bad = int(np.count_nonzero(~np.isfinite(image)))
    if bad:
        raise DataFileError(
            f"{path}: {bad} NaN or infinite values; allowed: finite linear values only"
        )
    return image


def _tiff_scale(description: str, path: Path) -> float:
    if not description.startswith(GRASSPIXEL_TIFF_PREFIX):
        return 1.0
    text = description[len(GRASSPIXEL_TIFF_PREFIX):].strip()
    try:
        scale = float(text)
    except ValueError:
        scale = float("nan")
    if not (np.isfinite(scale) and scale > 0):
        raise DataFileError(f"{path}: the recorded TIFF scale {text!r} is not a positive number")
    return scale


def _read_tiff(path: Path) -> tuple[NDArray, str]:
    import tifffile

    try:
        with tifffile.TiffFile(path) as tif:
            array = tif.asarray()
            description = tif.pages[0].description or ""
    except Exception as error:  # tifffile raises many types for broken files
        raise _fail(path, error) from None
    return np.asarray(array), description


def _load_tiff(path: Path) -> NDArray[np.float32]:
    array, description = _read_tiff(path)
    array = _as_rgb(array, path)
    if array.dtype == np.uint16:
        scale = _tiff_scale(description, path)
        return (array.astype(np.float64) * (scale / 65535.0)).astype(np.float32)
    if array.dtype.kind == "f":
        return _finite(array.astype(np.float32), path)
    if array.dtype == np.uint32:
        return (array.astype(np.float64) / 4294967295.0).astype(np.float32)
    raise DataFileError(
        f"{path}: TIFF sample type {array.dtype} is not supported; allowed: 16-bit integer or "
        "float TIFF developed in linear ACEScg (8-bit TIFFs are not linear: save those as PNG/JPEG)"
    )


def _load_exr(path: Path) -> NDArray[np.float32]:
    import OpenEXR

    try:
        with OpenEXR.File(str(path)) as exr:
            part = exr.parts[0]
            header = part.header
            channels = part.channels
            if "RGB" in channels:
                rgb = np.asarray(channels["RGB"].pixels)
            elif "RGBA" in channels:
                rgb = np.asarray(channels["RGBA"].pixels)[..., :3]
            elif all(c in channels for c in "RGB"):
                rgb = np.stack([np.asarray(channels[c].pixels) for c in "RGB"], axis=-1)
            elif "Y" in channels:
                rgb = np.asarray(channels["Y"].pixels)
            else:
                raise DataFileError(
                    f"{path}: no R, G, B channels in the EXR (found {', '.join(channels)})"
                )
            chromaticities = header.get("chromaticities")
    except DataFileError:
        raise
    except Exception as error:
        raise _fail(path, error) from None
    image = _as_rgb(np.asarray(rgb), path).astype(np.float32)
    if chromaticities is not None:
        values = np.asarray(
            [getattr(chromaticities, name) for name in ("red", "green", "blue", "white")]
            if hasattr(chromaticities, "red")
            else chromaticities,
            dtype=np.float64,
        ).ravel()
        if values.size == 8 and np.allclose(values, _AP0_CHROMATICITIES, atol=1e-3):
            image = (image @ MATRIX_AP0_TO_AP1.T.astype(np.float32)).astype(np.float32)
    return _finite(image, path)


def develop_raw(
    path: str | os.PathLike, white_balance: str | Sequence[float] = "camera"
) -> NDArray[np.float32]:
    """Develop a camera raw file linearly to ACEScg, as the paper's RawTherapee development does.

    LibRaw (through rawpy) demosaics with AHD, applies a *fixed* white balance, no automatic
    brightening, gamma (1, 1) (linear), 16-bit output in ACES (AP0) primaries; the result is scaled
    to 0..1 and converted to ACEScg with :data:`MATRIX_AP0_TO_AP1`.

    Parameters
    ----------
    path
        Raw file.
    white_balance
        ``"camera"`` (as shot), ``"daylight"`` (LibRaw's daylight multipliers) or four
        multipliers ``(R, G, B, G2)``. Automatic white balance is deliberately not offered: it
        would change with the green-grass length and undo the drift correction's reference.

    Returns
    -------
    numpy.ndarray
        float32 (h, w, 3) linear ACEScg.
    """
    try:
        import rawpy
    except ImportError:  # the `photos` extra: not every user has raw photos
        raise DataFileError(f"{path}: camera raw photos need rawpy, which is not installed; "
                            "install it with pip install 'grasspixel[photos]'") from None

    source = Path(path)
    options: dict = {
        "output_color": rawpy.ColorSpace.ACES,
        "output_bps": 16,
        "gamma": (1.0, 1.0),
        "no_auto_bright": True,
        "use_auto_wb": False,
        "use_camera_wb": False,
    }
    if isinstance(white_balance, str):
        if white_balance == "camera":
            options["use_camera_wb"] = True
        elif white_balance != "daylight":
            raise InputError(
                f"white_balance: {white_balance!r} is not allowed; allowed: 'camera', "
                "'daylight' or four multipliers (R, G, B, G2)"
            )
    else:
        multipliers = [float(v) for v in white_balance]
        if len(multipliers) != 4 or not all(np.isfinite(multipliers)) or min(multipliers) <= 0:
            raise InputError(
                f"white_balance: {tuple(white_balance)!r} is not allowed; allowed: four positive "
                "multipliers (R, G, B, G2)"
            )
        options["user_wb"] = multipliers
    try:
        with rawpy.imread(str(source)) as raw:
            developed = raw.postprocess(**options)
    except Exception as error:  # LibRawFileUnsupportedError, LibRawIOError, ...
        raise _fail(source, error) from None
    aces = _as_rgb(np.asarray(developed), source).astype(np.float32) / np.float32(65535.0)
    return (aces @ MATRIX_AP0_TO_AP1.T.astype(np.float32)).astype(np.float32)


def _png_is_16bit_color(path: Path) -> bool:
    with open(path, "rb") as handle:
        head = handle.read(26)
    # signature (8) + IHDR length and type (8) + width, height (8) + bit depth, colour type (2)
    return len(head) == 26 and head[:8] == b"\x89PNG\r\n\x1a\n" and head[24] == 16 and head[25] in (2, 6)


def _load_srgb(path: Path) -> NDArray[np.float32]:
    import imageio.v3 as iio

    if path.suffix.lower() == ".png" and _png_is_16bit_color(path):
        # Pillow silently reduces 16-bit colour PNGs to 8 bits; refuse rather than lose precision.
        raise DataFileError(
            f"{path}: 16-bit colour PNG is not supported (it would be read as 8-bit); allowed: "
            "8-bit PNG/JPEG, or save the image as a 16-bit TIFF"
        )
    try:
        array = np.asarray(iio.imread(path, plugin="pillow"))
    except Exception as error:  # Pillow: "image file is truncated", "cannot identify image file"
        raise _fail(path, error) from None
    array = _as_rgb(array, path)
    if array.dtype == np.uint8:
        encoded = array.astype(np.float64) / 255.0
    elif array.dtype == np.uint16:
        encoded = array.astype(np.float64) / 65535.0
    else:
        raise DataFileError(
            f"{path}: sample type {array.dtype} is not supported; allowed: 8- or 16-bit sRGB"
        )
    return np.asarray(colour.models.eotf_sRGB(encoded), dtype=np.float32)


_LOADERS: dict[str, Callable[[Path], NDArray[np.float32]]] = {
    ".tif": _load_tiff,
    ".tiff": _load_tiff,
    ".exr": _load_exr,
    ".jpg": _load_srgb,
    ".jpeg": _load_srgb,
    ".png": _load_srgb,
}
_LOADERS.update({suffix: lambda p: develop_raw(p) for suffix in RAW_SUFFIXES})

#: Every suffix :func:`load_image` reads (lower case).
IMAGE_SUFFIXES = tuple(_LOADERS)


def image_color_space(path: str | os.PathLike) -> str:
    """The colour space :func:`load_image` returns for ``path``: ``"acescg"`` or ``"srgb-linear"``.

    Examples
    --------
    >>> image_color_space("chart.jpg"), image_color_space("frame_0000.tif")
    ('srgb-linear', 'acescg')
    """
    suffix = Path(path).suffix.lower()
    if suffix not in _LOADERS:
        raise _unknown_suffix(Path(path))
    return "srgb-linear" if _LOADERS[suffix] is _load_srgb else "acescg"


def image_full_scale(path: str | os.PathLike) -> float:
    """The linear value that the top code of ``path``'s encoding decodes to (inf for float files).

    1.0 for 16-bit TIFF, JPEG/PNG and raw; the recorded scale for TIFFs from grasspixel's own
    writer; infinity for float TIFF and OpenEXR, which have no ceiling. A measurement flags chart
    patches as clipped relative to this (see :func:`grasspixel.photos.chart.chart_patches`).

    Examples
    --------
    >>> image_full_scale("photo.jpg"), image_full_scale("render.exr")
    (1.0, inf)
    """
    source = Path(path)
    suffix = source.suffix.lower()
    if suffix not in _LOADERS:
        raise _unknown_suffix(source)
    if suffix == ".exr":
        return float("inf")
    if suffix in (".tif", ".tiff"):
        import tifffile

        try:
            with tifffile.TiffFile(source) as tif:
                page = tif.pages[0]
                dtype, description = np.dtype(page.dtype), page.description or ""
        except Exception as error:
            raise _fail(source, error) from None
        if dtype.kind == "f":
            return float("inf")
        return _tiff_scale(description, source) if dtype == np.uint16 else 1.0
    return 1.0


def _unknown_suffix(path: Path) -> DataFileError:
    return DataFileError(
        f"{path}: unknown image type {path.suffix or '(no suffix)'!r}; allowed: .tif/.tiff "
        "(16-bit or float linear ACEScg), .exr, .jpg/.jpeg/.png (sRGB) or camera raw ("
        + ", ".join(RAW_SUFFIXES)
        + ")"
    )


def srgb_image_to_acescg(image: ArrayLike) -> NDArray[np.float32]:
    """Convert a linear sRGB (Rec. 709 primaries, D65) image to linear ACEScg (CAT02 adaptation).

    Examples
    --------
    >>> img = np.full((1, 1, 3), 0.18, dtype=np.float32)
    >>> [round(float(v), 4) for v in srgb_image_to_acescg(img)[0, 0]]
    [0.18, 0.18, 0.18]
    """
    array = np.asarray(image)
    return np.asarray(srgb_linear_to_acescg(array), dtype=np.float32)


def load_image(
    path: str | os.PathLike,
    to_acescg: bool = False,
    white_balance: str | Sequence[float] = "camera",
) -> NDArray[np.float32]:
    """Load a photograph or render as a linear float32 (h, w, 3) image.

    TIFF (16-bit, scaled 0..65535 -> 0..1 and by the scale grasspixel's render writer records in
    the ImageDescription, or float), OpenEXR and camera raw are returned in
    **linear ACEScg**, the paper's development (Section 5.1.1: "16-bit TIFF images in ACEScG color
    space"). 8-bit sRGB JPEG/PNG are decoded with the sRGB EOTF to **linear sRGB
    primaries** (Rec. 709, D65 white); pass ``to_acescg=True`` to bring them to ACEScg.

    Parameters
    ----------
    path
        Image file; the suffix (case-insensitive) selects the decoder, see :data:`IMAGE_SUFFIXES`.
    to_acescg
        Convert linear sRGB (JPEG/PNG) to ACEScg with :func:`srgb_image_to_acescg`; no effect on
        formats that are already ACEScg.
    white_balance
        Raw files only: ``"camera"`` (as shot, default), ``"daylight"`` or four multipliers
        ``(R, G, B, G2)``; see :func:`develop_raw`.

    Returns
    -------
    numpy.ndarray
        float32, shape (h, w, 3), linear.

    Raises
    ------
    DataFileError
        Missing, corrupted or truncated file, unknown suffix, unsupported sample type.

    References
    ----------
    Paper, Section 3.3 and Section 5.1.1; IEC 61966-2-1 (sRGB); ACES S-2014-004 (ACEScg).

    Examples
    --------
    >>> import tempfile, pathlib, tifffile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "gray.tif"
    >>> tifffile.imwrite(path, np.full((2, 2, 3), 65535 // 2, dtype=np.uint16))
    >>> image = load_image(path)
    >>> image.shape, image.dtype.name, round(float(image[0, 0, 0]), 4)
    ((2, 2, 3), 'float32', 0.5)
    """
    source = Path(path)
    suffix = source.suffix.lower()
    if suffix not in _LOADERS:
        raise _unknown_suffix(source)
    if not source.is_file():
        raise DataFileError(f"{source}: image file not found")
    if suffix in RAW_SUFFIXES:
        image = develop_raw(source, white_balance)
    else:
        image = _LOADERS[suffix](source)
    if to_acescg and _LOADERS[suffix] is _load_srgb:
        image = srgb_image_to_acescg(image)
    return np.ascontiguousarray(image, dtype=np.float32)
