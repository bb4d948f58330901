"""Loading photographs: every format decodes to the linear values that were stored, broken files fail
with one line naming the file."""

from __future__ import annotations

from pathlib import Path

import colour
import imageio.v3 as iio
import numpy as np
import OpenEXR
import pytest
import tifffile

from grasspixel.color import srgb_linear_to_acescg
from grasspixel.errors import DataFileError, InputError
from grasspixel.photos.images import (
    MATRIX_AP0_TO_AP1,
    develop_raw,
    image_color_space,
    load_image,
    srgb_image_to_acescg,
)

PHOTO = Path(__file__).parent / "data" / "colorchecker-classic-daylight.jpg"


def _one_line_naming(error: pytest.ExceptionInfo, path: Path) -> None:
    message = str(error.value)
    assert "\n" not in message
    assert str(path) in message


def test_tiff16_scales_to_unit_range(tmp_path):
    rng = np.random.default_rng(0)
    codes = rng.integers(0, 65536, (7, 9, 3), dtype=np.uint16)
    codes[0, 0] = (0, 65535, 32768)
    path = tmp_path / "linear.tif"
    tifffile.imwrite(path, codes)
    image = load_image(path)
    assert image.dtype == np.float32 and image.shape == (7, 9, 3)
    assert image[0, 0].tolist() == [0.0, 1.0, pytest.approx(32768 / 65535, abs=1e-7)]
    np.testing.assert_allclose(image, codes / 65535.0, atol=1e-7)


def test_float_tiff_as_stored_and_planar_and_alpha(tmp_path):
    rng = np.random.default_rng(1)
    values = rng.uniform(-0.01, 3.0, (5, 6, 3)).astype(np.float32)  # HDR and slightly negative
    tifffile.imwrite(tmp_path / "float.tif", values, photometric="rgb")
    np.testing.assert_array_equal(load_image(tmp_path / "float.tif"), values)
    codes = rng.integers(0, 65536, (5, 6, 4), dtype=np.uint16)
    tifffile.imwrite(tmp_path / "rgba.tiff", codes)
    np.testing.assert_allclose(load_image(tmp_path / "rgba.tiff"), codes[..., :3] / 65535.0, atol=1e-7)
    tifffile.imwrite(
        tmp_path / "planar.tif", np.moveaxis(codes[..., :3], 2, 0), photometric="rgb", planarconfig="separate"
    )
    np.testing.assert_allclose(load_image(tmp_path / "planar.tif"), codes[..., :3] / 65535.0, atol=1e-7)


def test_8bit_tiff_is_refused(tmp_path):
    path = tmp_path / "gamma.tif"
    tifffile.imwrite(path, np.zeros((4, 4, 3), dtype=np.uint8))
    with pytest.raises(DataFileError, match="8-bit TIFFs are not linear") as error:
        load_image(path)
    _one_line_naming(error, path)


def test_exr_as_stored_and_ap0_converted(tmp_path):
    rng = np.random.default_rng(2)
    rgb = rng.uniform(0, 4, (6, 8, 3)).astype(np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": rgb}) as exr:
        exr.write(str(tmp_path / "acescg.exr"))
    np.testing.assert_array_equal(load_image(tmp_path / "acescg.exr"), rgb)
    header["chromaticities"] = (0.7347, 0.2653, 0.0, 1.0, 0.0001, -0.077, 0.32168, 0.33767)
    with OpenEXR.File(header, {"RGB": rgb}) as exr:
        exr.write(str(tmp_path / "aces2065.exr"))
    np.testing.assert_allclose(load_image(tmp_path / "aces2065.exr"), rgb @ MATRIX_AP0_TO_AP1.T, rtol=1e-5)


def test_ap0_to_ap1_matches_colour_science():
    rgb = np.array([[0.2, 0.4, 0.6], [1.0, 1.0, 1.0]])
    expected = colour.RGB_to_RGB(
        rgb, colour.RGB_COLOURSPACES["ACES2065-1"], colour.RGB_COLOURSPACES["ACEScg"]
    )
    np.testing.assert_allclose(rgb @ MATRIX_AP0_TO_AP1.T, expected, atol=1e-12)
    np.testing.assert_allclose(MATRIX_AP0_TO_AP1 @ np.ones(3), np.ones(3), atol=1e-6)  # same white


def test_png_8_and_16_bit_decoded_with_srgb_eotf(tmp_path):
    codes8 = np.arange(256, dtype=np.uint8).repeat(3).reshape(16, 16, 3)
    iio.imwrite(tmp_path / "ramp.png", codes8)
    image = load_image(tmp_path / "ramp.png")
    np.testing.assert_allclose(image, colour.models.eotf_sRGB(codes8 / 255.0), atol=1e-7)
    # the sRGB EOTF by its definition (IEC 61966-2-1): linear toe, 2.4 power above 0.04045
    v = codes8[..., 0] / 255.0
    expected = np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)
    np.testing.assert_allclose(image[..., 0], expected, atol=1e-6)
    gray16 = (np.arange(64, dtype=np.uint16) * 1000).reshape(8, 8)
    iio.imwrite(tmp_path / "gray16.png", gray16)
    image = load_image(tmp_path / "gray16.png")
    np.testing.assert_allclose(image[..., 1], colour.models.eotf_sRGB(gray16 / 65535.0), atol=1e-7)


def _write_png16_rgb(path: Path, codes: np.ndarray) -> None:
    """A 16-bit RGB PNG written by hand (Pillow cannot write one)."""
    import struct
    import zlib

    height, width, _ = codes.shape
    raw = b"".join(b"\x00" + codes[r].astype(">u2").tobytes() for r in range(height))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 16, 2, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    )


def test_16bit_color_png_refused_not_truncated(tmp_path):
    path = tmp_path / "deep.png"
    _write_png16_rgb(path, (np.arange(64 * 3, dtype=np.uint16) * 300).reshape(8, 8, 3))
    with pytest.raises(DataFileError, match="16-bit colour PNG is not supported") as error:
        load_image(path)
    _one_line_naming(error, path)


def test_jpeg_photo_linear_srgb_and_acescg():
    linear = load_image(PHOTO)
    assert linear.shape == (768, 1024, 3) and linear.dtype == np.float32
    assert 0.0 <= float(linear.min()) and float(linear.max()) <= 1.0
    assert image_color_space(PHOTO) == "srgb-linear"
    acescg = load_image(PHOTO, to_acescg=True)
    np.testing.assert_allclose(acescg, srgb_linear_to_acescg(linear.astype(np.float64)), atol=1e-6)
    np.testing.assert_array_equal(acescg, srgb_image_to_acescg(linear))


def test_to_acescg_leaves_acescg_formats_alone(tmp_path):
    codes = np.full((2, 2, 3), 1000, dtype=np.uint16)
    tifffile.imwrite(tmp_path / "a.tif", codes)
    np.testing.assert_array_equal(load_image(tmp_path / "a.tif", to_acescg=True), load_image(tmp_path / "a.tif"))
    assert image_color_space(tmp_path / "a.tif") == image_color_space("b.NEF") == "acescg"


@pytest.mark.parametrize("name", ["broken.tif", "broken.exr", "broken.jpg", "broken.png", "broken.nef", "broken.dng"])
def test_corrupted_file_one_line(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(np.random.default_rng(3).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    with pytest.raises(DataFileError, match="cannot read image") as error:
        load_image(path)
    _one_line_naming(error, path)


def test_truncated_jpeg_and_tiff_one_line(tmp_path):
    data = PHOTO.read_bytes()
    jpeg = tmp_path / "half.jpg"
    jpeg.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataFileError) as error:
        load_image(jpeg)
    _one_line_naming(error, jpeg)
    full = tmp_path / "full.tif"
    tifffile.imwrite(full, np.ones((200, 300, 3), dtype=np.uint16))
    tiff = tmp_path / "half.tif"
    tiff.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    with pytest.raises(DataFileError) as error:
        load_image(tiff)
    _one_line_naming(error, tiff)


def test_unknown_suffix_and_missing_file(tmp_path):
    path = tmp_path / "photo.bmp"
    path.write_bytes(b"BM")
    with pytest.raises(DataFileError, match="unknown image type '.bmp'; allowed: .tif") as error:
        load_image(path)
    _one_line_naming(error, path)
    with pytest.raises(DataFileError, match="image file not found"):
        load_image(tmp_path / "nothing.tif")


def test_raw_white_balance_values_checked(tmp_path):
    path = tmp_path / "x.nef"
    path.write_bytes(b"\0" * 10)
    with pytest.raises(InputError, match="white_balance: 'auto' is not allowed"):
        develop_raw(path, white_balance="auto")
    with pytest.raises(InputError, match="four positive multipliers"):
        develop_raw(path, white_balance=(1.0, 1.0, -1.0, 1.0))


def _write_dng(path: Path, cfa: np.ndarray, white_level: int = 65535) -> None:
    """A minimal linear-CFA DNG (RGGB, camera RGB = XYZ, neutral as shot) that LibRaw develops."""
    matrix = []
    for value in np.eye(3).ravel():
        matrix += [int(value * 10000), 10000]
    extratags = [
        (33421, "H", 2, (2, 2), True),  # CFARepeatPatternDim
        (33422, "B", 4, (0, 1, 1, 2), True),  # CFAPattern: R G / G B
        (50706, "B", 4, (1, 4, 0, 0), True),  # DNGVersion
        (50708, "s", 0, "grasspixel test camera", True),  # UniqueCameraModel
        (50714, "H", 1, 0, True),  # BlackLevel
        (50717, "H", 1, white_level, True),  # WhiteLevel
        (50721, "2i", 9, matrix, True),  # ColorMatrix1
        (50778, "H", 1, 21, True),  # CalibrationIlluminant1: D65
        (50728, "2I", 3, [1, 1, 1, 1, 1, 1], True),  # AsShotNeutral
    ]
    tifffile.imwrite(path, cfa, photometric=32803, extratags=extratags, subfiletype=0)


def test_raw_develops_linearly_without_brightening(tmp_path):
    """Doubling the light doubles the developed value; a neutral raw level L/white comes out as
    that fraction (no auto-brightening, gamma 1), neutral in ACEScg."""
    level = 8000
    _write_dng(tmp_path / "one.dng", np.full((32, 32), level, dtype=np.uint16))
    _write_dng(tmp_path / "two.dng", np.full((32, 32), 2 * level, dtype=np.uint16))
    one = load_image(tmp_path / "one.dng")
    two = load_image(tmp_path / "two.dng")
    assert one.shape == (32, 32, 3) and one.dtype == np.float32
    centre1, centre2 = one[8:24, 8:24].mean(axis=(0, 1)), two[8:24, 8:24].mean(axis=(0, 1))
    np.testing.assert_allclose(centre2 / centre1, 2.0, rtol=1e-3)
    np.testing.assert_allclose(centre1, level / 65535, rtol=2e-3)
    # a fixed user white balance scales red against the as-shot development
    boosted = load_image(tmp_path / "one.dng", white_balance=(2.0, 1.0, 1.0, 1.0))
    ratio = boosted[8:24, 8:24].mean(axis=(0, 1)) / centre1
    assert ratio[0] > 1.3 * ratio[1]


def test_grasspixel_tiff_scale_honoured(tmp_path):
    """TIFFs from grasspixel's render writer record a scale (code 65535 = scale) for renders above 1."""
    from grasspixel.photos.images import GRASSPIXEL_TIFF_PREFIX, image_full_scale

    codes = np.array([[[0, 32768, 65535]]], dtype=np.uint16)
    path = tmp_path / "bright.tif"
    tifffile.imwrite(path, codes, photometric="rgb", description=f"{GRASSPIXEL_TIFF_PREFIX}4.0", metadata=None)
    np.testing.assert_allclose(load_image(path)[0, 0], codes[0, 0] / 65535 * 4.0, rtol=1e-6)
    assert image_full_scale(path) == 4.0
    tifffile.imwrite(tmp_path / "plain.tif", codes, photometric="rgb")
    assert image_full_scale(tmp_path / "plain.tif") == 1.0
    tifffile.imwrite(tmp_path / "float.tif", codes.astype(np.float32), photometric="rgb")
    assert image_full_scale(tmp_path / "float.tif") == np.inf
    bad = tmp_path / "bad.tif"
    tifffile.imwrite(bad, codes, photometric="rgb", description=f"{GRASSPIXEL_TIFF_PREFIX}-1", metadata=None)
    with pytest.raises(DataFileError, match="recorded TIFF scale '-1'"):
        load_image(bad)
    output = pytest.importorskip("grasspixel.render.output")
    assert output.TIFF_DESCRIPTION_PREFIX == GRASSPIXEL_TIFF_PREFIX
    image = np.array([[[0.2, 1.7, 3.1]]], dtype=np.float32)  # a render brighter than 1.0
    output.write_tiff16(tmp_path / "render.tif", image)
    np.testing.assert_allclose(load_image(tmp_path / "render.tif"), image, rtol=1e-4)
