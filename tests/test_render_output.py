"""Render outputs: EXR and 16-bit TIFF round trips, PNG previews, atomic writes."""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.color import acescg_to_srgb_linear, srgb_linear_to_acescg
from grasspixel.errors import InputError
from grasspixel.render.output import (
    preview_srgb8,
    read_exr,
    read_tiff16,
    srgb_encode,
    write_exr,
    write_png_preview,
    write_tiff16,
)


@pytest.fixture
def image():
    rng = np.random.default_rng(7)
    return rng.uniform(0.0, 1.5, size=(9, 13, 3)).astype(np.float32)


def test_exr_float32_is_exact_and_half_within_half_precision(tmp_path, image):
    write_exr(tmp_path / "a.exr", image)
    assert np.array_equal(read_exr(tmp_path / "a.exr"), image)
    write_exr(tmp_path / "h.exr", image, half=True)
    back = read_exr(tmp_path / "h.exr")
    assert back.shape == image.shape
    assert np.max(np.abs(back - image) / np.maximum(image, 1e-3)) <= 2.0 ** -11


def test_tiff16_scale_and_quantisation(tmp_path, image):
    import tifffile

    write_tiff16(tmp_path / "a.tif", image, scale=2.0)
    codes = tifffile.imread(tmp_path / "a.tif")
    assert codes.dtype == np.uint16 and codes.shape == image.shape
    assert np.array_equal(codes, np.round(image.astype(np.float64) / 2.0 * 65535).astype(np.uint16))
    back = read_tiff16(tmp_path / "a.tif")
    assert np.max(np.abs(back - image)) <= 2.0 / 65535 / 2 + 1e-7
    # a given scale of 1.0 clips values above 1 to 65535
    write_tiff16(tmp_path / "b.tif", image, scale=1.0)
    assert tifffile.imread(tmp_path / "b.tif").max() == 65535
    assert np.all(read_tiff16(tmp_path / "b.tif") <= 1.0)
    # the default scale (a power of two above the peak) clips nothing, even in absolute units
    bright = image * 400.0
    write_tiff16(tmp_path / "c.tif", bright)
    assert np.max(np.abs(read_tiff16(tmp_path / "c.tif") - bright)) <= 1024.0 / 65535 / 2 + 1e-4


def test_png_preview_encodes_srgb(tmp_path):
    import imageio.v3 as iio

    srgb_linear = np.array([[[0.18, 0.18, 0.18], [1.0, 0.0, 0.0], [0.5, 0.25, 0.05]]])
    image = srgb_linear_to_acescg(srgb_linear).astype(np.float32)
    assert np.allclose(acescg_to_srgb_linear(image), srgb_linear, atol=1e-5)
    write_png_preview(tmp_path / "p.png", image)
    pixels = iio.imread(tmp_path / "p.png")
    assert pixels.dtype == np.uint8 and pixels.shape == (1, 3, 3)
    assert np.all(np.abs(pixels.astype(int) - np.round(srgb_encode(srgb_linear) * 255)) <= 1)
    # one stop up doubles linear light; auto exposure puts the mean luminance at 18 %
    assert np.all(np.abs(preview_srgb8(image[:, :1], 1.0).astype(int) - round(float(srgb_encode(0.36)) * 255)) <= 1)
    auto = preview_srgb8(image[:, :1] * 7.0, None)
    assert np.all(np.abs(auto.astype(int) - round(float(srgb_encode(0.18)) * 255)) <= 1)


@pytest.mark.parametrize("bad", [np.zeros((4, 4)), np.zeros((4, 4, 4)), np.full((2, 2, 3), np.nan)])
def test_bad_images_write_nothing(tmp_path, bad):
    for writer, name in ((write_exr, "a.exr"), (write_tiff16, "a.tif"), (write_png_preview, "a.png")):
        with pytest.raises(InputError):
            writer(tmp_path / name, bad)
    assert list(tmp_path.iterdir()) == []
