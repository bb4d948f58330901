"""Chart patches: homography, sampling under perspective, flags, exposure, and the real photograph."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from grasspixel.color import CORRECTION_METHODS, acescg_to_lab, delta_e00, fit_correction, get_chart
from grasspixel.errors import InputError
from grasspixel.photos.chart import (
    apply_homography,
    chart_homography,
    chart_patches,
    check_corners,
    correction_figures,
    exposure_check,
    grid_corners_mm,
    homography_from_points,
    middle_gray_index,
)
from grasspixel.photos.images import load_image

PHOTO = Path(__file__).parent / "data" / "colorchecker-classic-daylight.jpg"
# Outer corners of the four corner patches in the 1024 x 768 photo, annotated by hand from zoomed
# crops and edge profiles (the patch edges are sharp to about a pixel): top-left (dark skin),
# top-right (bluish green), bottom-right (black), bottom-left (white).
PHOTO_CORNERS = [(237.5, 281.0), (531.0, 281.5), (536.5, 465.5), (237.0, 475.0)]

GUTTER = np.array([0.04, 0.04, 0.04])


def synthetic_chart_image(chart_name, corners_px, shape=(480, 640), colors=None, supersample=1):
    """Draw a chart seen through the homography that puts its grid corners on ``corners_px``."""
    chart = get_chart(chart_name)
    colors = chart.reflectance_acescg if colors is None else np.asarray(colors)
    h = chart_homography(chart, corners_px)
    h_inv = np.linalg.inv(h)
    height, width = shape
    image = np.zeros((height, width, 3))
    offsets = (np.arange(supersample) + 0.5) / supersample
    for oy in offsets:
        for ox in offsets:
            cols, rows = np.meshgrid(np.arange(width) + ox, np.arange(height) + oy)
            mm = apply_homography(h_inv, np.stack([cols, rows], axis=-1))
            layer = np.broadcast_to(GUTTER, (height, width, 3)).copy()
            for i in range(chart.patch_count):
                x0, y0, x1, y1 = chart.patch_rect_mm(i)
                inside = (mm[..., 0] >= x0) & (mm[..., 0] < x1) & (mm[..., 1] >= y0) & (mm[..., 1] < y1)
                layer[inside] = colors[i]
            image += layer
    return (image / supersample**2).astype(np.float32)


# a chart seen from the side and above: strong perspective, slight rotation
TILTED = [(120.0, 90.0), (560.0, 130.0), (540.0, 400.0), (100.0, 380.0)]


def test_homography_recovers_a_known_projective_map():
    truth = np.array([[1.3, 0.2, 40.0], [-0.1, 0.9, 25.0], [4e-4, -2e-4, 1.0]])
    source = np.array([(0, 0), (200, 0), (200, 130), (0, 130)], dtype=float)
    target = apply_homography(truth, source)
    h = homography_from_points(source, target)
    np.testing.assert_allclose(h, truth, rtol=1e-9, atol=1e-12)
    inner = np.random.default_rng(0).uniform(0, 130, (50, 2))
    np.testing.assert_allclose(apply_homography(h, inner), apply_homography(truth, inner), atol=1e-8)


def test_degenerate_points_rejected():
    with pytest.raises(InputError, match="degenerate"):
        homography_from_points([(0, 0), (1, 1), (2, 2), (3, 3)], [(0, 0), (1, 0), (1, 1), (0, 1)])


@pytest.mark.parametrize("chart_name", ["spydercheckr24", "colorchecker-classic"])
def test_perspective_chart_patches_read_back_exactly(chart_name):
    chart = get_chart(chart_name)
    image = synthetic_chart_image(chart_name, TILTED)
    patches = chart_patches(image, TILTED, chart=chart_name)
    np.testing.assert_allclose(patches.means, chart.reflectance_acescg, atol=1e-6)
    np.testing.assert_allclose(patches.spread, 0.0, atol=1e-6)
    assert patches.flags == ((),) * 24
    assert patches.sample_counts.min() > 100
    # the drawn polygons: sample inside the patch outline, outline corners on the given corners
    np.testing.assert_allclose(patches.patch_polygons_px[0][0], TILTED[0], atol=1e-9)
    np.testing.assert_allclose(patches.patch_polygons_px[23][2], TILTED[2], atol=1e-9)
    assert patches.patch_ids == chart.patch_ids


def test_small_corner_errors_barely_move_the_means():
    """A 2 px annotation error on each corner stays inside the 25 % inset: means unchanged."""
    image = synthetic_chart_image("spydercheckr24", TILTED)
    rng = np.random.default_rng(4)
    jittered = np.asarray(TILTED) + rng.uniform(-2, 2, (4, 2))
    patches = chart_patches(image, jittered, chart="spydercheckr24")
    np.testing.assert_allclose(patches.means, get_chart("spydercheckr24").reflectance_acescg, atol=1e-6)


def test_flags_clipped_dark_nonuniform():
    chart = get_chart("spydercheckr24")
    colors = np.array(chart.reflectance_acescg)
    colors[0] = (1.0, 1.0, 1.0)  # card white overexposed to full scale
    colors[5] = (0.001, 0.001, 0.001)  # card black far too dark
    image = synthetic_chart_image("spydercheckr24", TILTED, colors=colors)
    plain = chart_patches(image, TILTED)
    # a shadow over the left third of patch B3 (index 8): half the light
    h_inv = np.linalg.inv(plain.homography)
    cols, rows = np.meshgrid(np.arange(640) + 0.5, np.arange(480) + 0.5)
    mm = apply_homography(h_inv, np.stack([cols, rows], axis=-1))
    x0, y0, x1, y1 = chart.patch_rect_mm(8)
    shadow = (mm[..., 0] >= x0) & (mm[..., 0] < x0 + (x1 - x0) * 0.45) & (mm[..., 1] >= y0) & (mm[..., 1] < y1)
    image[shadow] *= 0.5
    patches = chart_patches(image, TILTED)
    assert patches.flags[0] == ("clipped",)
    assert patches.flags[5] == ("dark",)
    assert patches.flags[8] == ("nonuniform",)
    assert patches.flagged_ids() == {"A1": ("clipped",), "A6": ("dark",), "B3": ("nonuniform",)}
    assert int(patches.flagged.sum()) == 3
    # a float render without a ceiling can switch the clip test off
    assert chart_patches(image, TILTED, clip_level=np.inf).flags[0] == ()


def test_noise_alone_does_not_flag_nonuniform():
    # half a stop down, so that the noise does not push the card white into clipping
    image = synthetic_chart_image("spydercheckr24", TILTED) * 0.7
    rng = np.random.default_rng(5)
    noisy = image * (1 + rng.normal(0, 0.05, image.shape)).astype(np.float32)  # 5 % per pixel
    assert chart_patches(noisy, TILTED).flagged_ids() == {}


@pytest.mark.parametrize(
    "corners, message",
    [
        ([(100, 380), (540, 400), (560, 130), (120, 90)], "anticlockwise"),
        ([(120, 90), (560, 130), (100, 380), (540, 400)], "do not form a convex quadrilateral"),
        ([(540, 400), (100, 380), (120, 90), (560, 130)], "first row .* below or beside its last row"),
        ([(120, 90), (560, 130), (540, 500), (100, 380)], "bottom-right outside the image of 640 x 480 px"),
        ([(-5, 90), (560, 130), (540, 400), (100, 380)], "top-left outside the image"),
        ([(120, 90), (560, 130), (540, 400)], "expected four finite"),
        ([(120, 90), (120, 90), (540, 400), (100, 380)], "degenerate"),
    ],
)
def test_bad_corners_one_clear_line(corners, message):
    image = np.zeros((480, 640, 3), dtype=np.float32)
    with pytest.raises(InputError, match=message) as error:
        chart_patches(image, corners)
    assert "\n" not in str(error.value) and str(error.value).startswith("corners:")


def test_check_corners_accepts_a_rotated_chart():
    # 20 degrees of roll is a normal hand-held shot
    angle = np.radians(20)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    square = np.array([(-100, -70), (100, -70), (100, 70), (-100, 70)]) @ rot.T + (300, 240)
    assert check_corners(square, (480, 640)).shape == (4, 2)


def test_exposure_check_levels():
    chart = get_chart("spydercheckr24")
    gray = middle_gray_index(chart)
    assert chart.patch_names[gray] == "60% Gray"
    for scale, status in [(1.0, "ok"), (0.5, "ok"), (0.25, "under-exposed"), (1.6, "over-exposed")]:
        image = synthetic_chart_image("spydercheckr24", TILTED, colors=chart.reflectance_acescg * scale)
        report = exposure_check(chart_patches(image, TILTED, clip_level=np.inf))
        assert report.exposure_ev == pytest.approx(np.log2(scale), abs=1e-5)
        assert report.status == status
        assert report.patch_id == chart.patch_ids[gray]
    # the mid-range level of the 18 % patch is 0.18 (L* 50)
    assert report.target_level == pytest.approx(0.18, abs=0.005)


def test_correction_figures_exact_for_a_model_in_the_family():
    target = get_chart("spydercheckr24").reflectance_acescg
    mixing = np.array([[0.8, 0.1, 0.05], [0.05, 0.7, 0.1], [0.02, 0.1, 0.6]])
    source = target @ mixing.T
    figures = correction_figures(source, target)
    assert set(figures) == set(CORRECTION_METHODS)
    assert figures["linear"].in_sample_max < 1e-6
    assert figures["linear"].leave_one_out_max < 1e-6
    with pytest.raises(InputError, match="does not match the reference's number of patches"):
        correction_figures(source[:18], target)


@pytest.fixture(scope="module")
def photo_patches():
    image = load_image(PHOTO, to_acescg=True)
    return chart_patches(image, PHOTO_CORNERS, chart="colorchecker-classic")


def test_real_photo_all_patches_extracted(photo_patches):
    chart = get_chart("colorchecker-classic")
    assert photo_patches.means.shape == (24, 3) and photo_patches.spread.shape == (24, 3)
    assert np.all(np.isfinite(photo_patches.means))
    # a 40 mm patch is about 43 px across; the inner half holds about 20 x 20 px
    assert photo_patches.sample_counts.min() > 300
    # the neutral row is ordered white to black and nearly neutral in ACEScg
    neutrals = photo_patches.means[18:24]
    assert np.all(np.diff(neutrals.mean(axis=1)) < 0)
    # every measured patch is nearer its own datasheet colour than most other patches are
    # (the extraction found the right patches in the right order)
    lab = acescg_to_lab(photo_patches.means / photo_patches.means[19].mean() * chart.reflectance_acescg[19].mean())
    distances = delta_e00(lab[:, None, :], chart.lab[None, :, :])
    ranks = np.array([np.sum(distances[i] < distances[i, i]) for i in range(24)])
    assert np.median(ranks) == 0 and ranks.max() <= 3, ranks


def test_real_photo_shadowed_patch_flagged(photo_patches):
    flagged = photo_patches.flagged_ids()
    assert flagged.get("A1") == ("nonuniform",)  # the hand's shadow lies across dark skin
    # light skin (A2) has the shadow's edge over its top-left corner; every other patch is clean
    assert set(flagged) <= {"A1", "A2"}
    assert photo_patches.nonuniformity[0] > 1.0


def test_real_photo_exposure(photo_patches):
    report = exposure_check(photo_patches)
    assert report.patch_name == "neutral 5 (.70 D)"
    assert -1.5 < report.exposure_ev < 0.0  # a phone's JPEG placed the gray a little under mid-range
    print("\n" + report.message)


def test_real_photo_correction_to_reference(photo_patches):
    """PlantCV to the ColorChecker's reference values: in-sample mean dE00 < 3.5 over the patches;
    leave-one-patch-out figures for every method."""
    chart = get_chart("colorchecker-classic")
    target = chart.reflectance_acescg
    plantcv = fit_correction(photo_patches.means, target, method="plantcv")
    in_sample = float(plantcv.residual_delta_e.mean())
    assert in_sample < 3.5
    print(f"\nPlantCV, all 24 patches, in-sample mean dE00 {in_sample:.2f}")
    for exclude, label in [(None, "all 24 patches"), (photo_patches.flagged, "flagged patches left out")]:
        figures = correction_figures(photo_patches.means, target, exclude=exclude)
        print(f"real photo, {label}:")
        for method, figure in figures.items():
            print("  " + figure.summary())
            used = figure.used
            assert np.all(np.isfinite(figure.in_sample_delta_e[used]))
            assert np.all(np.isfinite(figure.leave_one_out_delta_e[used]))
            # predicting an unseen patch is never better on average than fitting it
            assert figure.leave_one_out_mean >= figure.in_sample_mean
            assert 0.0 < figure.in_sample_mean < 6.0 and figure.leave_one_out_mean < 8.0
        assert figures["plantcv"].in_sample_mean < 3.5
    assert figures["plantcv"].in_sample_mean == pytest.approx(
        float(fit_correction(photo_patches.means, target, exclude=photo_patches.flagged).residual_delta_e[~photo_patches.flagged].mean())
    )


def test_grid_corners_match_chart_geometry():
    chart = get_chart("colorchecker-classic")
    corners = grid_corners_mm(chart)
    assert corners[1, 0] - corners[0, 0] == pytest.approx(chart.grid_width_mm)
    assert corners[3, 1] - corners[0, 1] == pytest.approx(chart.grid_height_mm)
