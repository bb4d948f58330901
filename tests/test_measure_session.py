"""Photo sessions: validation, measurement (drift correction, crop Lab) and ``grasspixel measure``."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import tifffile

from grasspixel.cli import main
from grasspixel.color import acescg_to_lab, delta_e00, get_chart
from grasspixel.errors import ConfigError, DataFileError
from grasspixel.photos.chart import apply_homography, chart_homography, chart_patches
from grasspixel.photos.images import load_image
from grasspixel.photos.session import load_session, measure_photo, measure_session, parse_session
from grasspixel.measure.window import image_to_lab
from grasspixel.tables import read_chart_table, read_lab_table

PHOTO = Path(__file__).parent / "data" / "colorchecker-classic-daylight.jpg"
PHOTO_CORNERS = [(237.5, 281.0), (531.0, 281.5), (536.5, 465.5), (237.0, 475.0)]

SHAPE = (300, 420)
CORNERS = [(30.0, 40.0), (250.0, 55.0), (245.0, 200.0), (25.0, 190.0)]
CROP = [300, 100, 360, 160]
YELLOW = np.array([0.55, 0.45, 0.04])
GREEN = np.array([0.08, 0.30, 0.06])


def synthetic_photo(length_mm: float, gains=(1.0, 1.0, 1.0), seed: int = 0) -> np.ndarray:
    """A linear ACEScg 'photo': a SpyderCheckr in perspective, a textured pixel whose green share
    grows with the length, everything lit with per-channel ``gains`` (the light's drift)."""
    chart = get_chart("spydercheckr24")
    height, width = SHAPE
    image = np.full((height, width, 3), 0.05)
    h_inv = np.linalg.inv(chart_homography(chart, CORNERS))
    cols, rows = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    mm = apply_homography(h_inv, np.stack([cols, rows], axis=-1))
    for i in range(24):
        x0, y0, x1, y1 = chart.patch_rect_mm(i)
        inside = (mm[..., 0] >= x0) & (mm[..., 0] < x1) & (mm[..., 1] >= y0) & (mm[..., 1] < y1)
        image[inside] = chart.reflectance_acescg[i]
    rng = np.random.default_rng(seed)
    share = length_mm / 15.0
    is_green = rng.random((CROP[3] - CROP[1], CROP[2] - CROP[0])) < share
    image[CROP[1]:CROP[3], CROP[0]:CROP[2]] = np.where(is_green[..., None], GREEN, YELLOW)
    return (image * np.asarray(gains)).astype(np.float32)


def write_tiff(path: Path, image: np.ndarray) -> None:
    """As the renderer writes (and the paper develops): linear ACEScg, 1.0 -> 65535, 16 bit."""
    tifffile.imwrite(path, np.round(np.clip(image, 0, 1) * 65535).astype(np.uint16), photometric="rgb")


SESSION = """
[session]
chart = "spydercheckr24"

[[viewpoint]]
environment = "booth"
distance_m = 1.0
angle_deg = 30
crop = {crop}
chart_corners = {corners}
{photos}
"""


def photo_tables(lengths, pattern="len_{:05.2f}.tif", extra=""):
    return "\n".join(
        f"[[viewpoint.photo]]\nlength_mm = {v}\nfile = \"{pattern.format(v)}\"\n{extra if i == 1 else ''}"
        for i, v in enumerate(lengths)
    )


def write_session(folder: Path, photos_block: str, name="session.toml", corners=None, crop=None) -> Path:
    text = SESSION.format(
        crop=crop or CROP, corners=[list(c) for c in (corners or CORNERS)], photos=photos_block
    )
    path = folder / name
    path.write_text(text)
    return path


@pytest.fixture()
def session_dir(tmp_path):
    """Three lengths, the light drifting between shots; 16-bit TIFFs."""
    folder = tmp_path / "photos"
    folder.mkdir()
    drift = {0.0: (1.0, 1.0, 1.0), 7.5: (0.92, 1.0, 1.07), 15.0: (1.05, 0.97, 0.9)}
    for length, gains in drift.items():
        write_tiff(folder / f"len_{length:05.2f}.tif", synthetic_photo(length, gains))
    write_session(folder, photo_tables(list(drift)))
    return folder


def test_tiff_measured_back_agrees_with_the_array(tmp_path):
    """A render written as 16-bit linear ACEScg TIFF and loaded back measures as the array does."""
    image = synthetic_photo(7.5)
    write_tiff(tmp_path / "render.tif", image)
    loaded = load_image(tmp_path / "render.tif")
    direct = image_to_lab(image, None, CROP)
    assert float(delta_e00(image_to_lab(loaded, None, CROP), direct)) < 0.01
    # corrected to a chart measured on the array, both paths
    reference = chart_patches(synthetic_photo(0.0), CORNERS)
    via_file = measure_photo(loaded, CORNERS, CROP, reference=reference)
    via_array = measure_photo(image, CORNERS, CROP, reference=reference)
    assert float(delta_e00(via_file.lab, via_array.lab)) < 0.01
    np.testing.assert_allclose(via_file.patches.means, via_array.patches.means, atol=2e-5)


def test_renderer_tiff_writer_round_trip(tmp_path):
    output = pytest.importorskip("grasspixel.render.output")
    image = synthetic_photo(15.0)
    output.write_tiff16(tmp_path / "render.tif", image)
    loaded = load_image(tmp_path / "render.tif")
    np.testing.assert_allclose(loaded, image, atol=0.5 / 65535 + 1e-7)
    assert float(delta_e00(image_to_lab(loaded, None, CROP), image_to_lab(image, None, CROP))) < 0.01
    # the renderer's float EXR (AP1 chromaticities) reads back exactly
    output.write_exr(tmp_path / "render.exr", image)
    np.testing.assert_array_equal(load_image(tmp_path / "render.exr"), image)


def test_drift_correction_restores_the_reference_light(session_dir):
    session = load_session(session_dir / "session.toml")
    measurement = measure_session(session)
    (viewpoint,) = measurement.viewpoints
    assert [p.length_mm for p in viewpoint.photos] == [0.0, 7.5, 15.0]
    assert viewpoint.photos[0].correction is None  # the reference photo itself
    for photo in viewpoint.photos:
        # the undrifted crop mean (the same pixel pattern at the reference light)
        truth = acescg_to_lab(synthetic_photo(photo.length_mm)[CROP[1]:CROP[3], CROP[0]:CROP[2]].reshape(-1, 3).mean(axis=0))
        assert float(delta_e00(photo.lab, truth)) < 0.05, photo.length_mm
        assert photo.drift_delta_e < 0.05
    # without the correction the drift would show
    uncorrected = image_to_lab(load_image(session_dir / "len_07.50.tif"), None, CROP)
    truth = acescg_to_lab(synthetic_photo(7.5)[CROP[1]:CROP[3], CROP[0]:CROP[2]].reshape(-1, 3).mean(axis=0))
    assert float(delta_e00(uncorrected, truth)) > 1.0
    chart = viewpoint.chart
    assert chart.patch_ids == get_chart("spydercheckr24").patch_ids
    np.testing.assert_allclose(chart.rgb, get_chart("spydercheckr24").reflectance_acescg, atol=1e-4)
    series = viewpoint.lab_series
    assert series.key == ("booth", 1.0, 30.0) and series.labs.shape == (3, 3)


def test_command_writes_tables_and_contact_sheet(session_dir, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["measure", str(session_dir / "session.toml"), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["chart.csv", "contact_sheet.png", "lab.csv"]
    (series,) = read_lab_table(out / "lab.csv")
    assert series.lengths_mm.tolist() == [0.0, 7.5, 15.0]
    # green share up, L* and b* of the mix move toward the green
    assert series.labs[2, 1] < series.labs[0, 1]
    (chart,) = read_chart_table(out / "chart.csv")
    assert len(chart.patch_ids) == 24
    image = load_image(out / "contact_sheet.png")
    assert image.shape[0] > 100 and image.shape[1] > 300


def test_pattern_and_range_of_lengths(tmp_path):
    for length in (0.0, 0.75, 1.5):
        write_tiff(tmp_path / f"len_{length:05.2f}.tif", synthetic_photo(length))
    block = 'photos = "len_{length_mm:05.2f}.tif"\nlengths_mm = { start = 0.0, stop = 1.5, step = 0.75 }'
    session = load_session(write_session(tmp_path, block))
    assert [p.length_mm for p in session.viewpoints[0].photos] == [0.0, 0.75, 1.5]
    assert session.viewpoints[0].photos[1].path == tmp_path / "len_00.75.tif"


@pytest.mark.parametrize("lengths, message", [
    ("{ start = 0.0, stop = 15.0, step = 0.7 }", "step 0.7 does not divide 15 - 0 = 15 mm"),
    ("[0.0, 99.0]", "99.0 is not allowed; expected a number >= 0 and <= 15 (mm)"),
    ("[0.0, 7.5, 7.5]", "7.5 mm given more than once"),
])
def test_a_sessions_lengths_follow_the_one_lengths_rule(tmp_path, lengths, message):
    """A photo session reads lengths as --lengths and [lengths] do (issue 23: it used to turn step 0.7
    into 22 lengths ending at 14.7 mm and accept 99 mm)."""
    block = f'photos = "len_{{length_mm:05.2f}}.tif"\nlengths_mm = {lengths}'
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_session(write_session(tmp_path, block))


def test_real_photo_session_jpeg(tmp_path):
    """The real ColorChecker photo as a session (same photo at two lengths), JPEG brought to ACEScg."""
    shutil.copy(PHOTO, tmp_path / "a.jpg")
    shutil.copy(PHOTO, tmp_path / "b.jpg")
    text = f"""
[session]
chart = "colorchecker-classic"
[[viewpoint]]
environment = "daylight"
distance_m = 0.6
angle_deg = 0
crop = [560, 620, 700, 700]
chart_corners = {[list(c) for c in PHOTO_CORNERS]}
[[viewpoint.photo]]
length_mm = 0
file = "a.jpg"
[[viewpoint.photo]]
length_mm = 15
file = "b.jpg"
"""
    (tmp_path / "s.toml").write_text(text)
    measurement = measure_session(load_session(tmp_path / "s.toml"))
    (viewpoint,) = measurement.viewpoints
    assert float(delta_e00(viewpoint.photos[0].lab, viewpoint.photos[1].lab)) < 0.05
    assert any("A1 nonuniform" in w for w in measurement.warnings)  # the shadowed reference patch
    assert viewpoint.photos[1].excluded[0]  # ... and left out of the drift fit
    out = tmp_path / "out"
    assert main(["measure", str(tmp_path / "s.toml"), "--out", str(out)]) == 0
    assert (out / "contact_sheet.png").is_file()


# --------------------------------------------------------------------------- errors


def run_failing(session: Path, tmp_path: Path, capsys) -> str:
    out = tmp_path / "out"
    assert main(["measure", str(session), "--out", str(out)]) == 2
    assert not out.exists() or not any(out.iterdir())  # nothing written
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("grasspixel measure: error: ")
    return err


def test_corrupted_photo(session_dir, tmp_path, capsys):
    data = (session_dir / "len_07.50.tif").read_bytes()
    (session_dir / "len_07.50.tif").write_bytes(data[: len(data) // 3])
    err = run_failing(session_dir / "session.toml", tmp_path, capsys)
    assert "len_07.50.tif" in err and "cannot read image" in err
    assert "viewpoint[0].photo[1] (booth, d = 1 m, angle = 30 deg, 7.5 mm)" in err


def test_missing_photo_for_a_length(session_dir, tmp_path, capsys):
    (session_dir / "len_15.00.tif").unlink()
    err = run_failing(session_dir / "session.toml", tmp_path, capsys)
    assert "viewpoint[0].photo[2]: the photo for 15 mm" in err and "is missing" in err
    assert "len_15.00.tif" in err


def test_corners_in_wrong_order(session_dir, tmp_path, capsys):
    swapped = [CORNERS[0], CORNERS[3], CORNERS[2], CORNERS[1]]
    write_session(session_dir, photo_tables([0.0, 7.5, 15.0]), corners=swapped)
    err = run_failing(session_dir / "session.toml", tmp_path, capsys)
    assert "viewpoint[0].chart_corners" in err and "anticlockwise" in err


def test_corners_outside_the_image(session_dir, tmp_path, capsys):
    extra = "chart_corners = [[30, 40], [250, 55], [245, 200], [25, 900]]"
    write_session(session_dir, photo_tables([0.0, 7.5, 15.0], extra=extra))
    err = run_failing(session_dir / "session.toml", tmp_path, capsys)
    assert "viewpoint[0].photo[1].chart_corners" in err
    assert "bottom-left outside the image of 420 x 300 px" in err


def test_chart_type_not_matching(session_dir, tmp_path, capsys):
    write_session(session_dir, photo_tables([0.0, 7.5, 15.0], extra='chart = "colorchecker-classic"'))
    err = run_failing(session_dir / "session.toml", tmp_path, capsys)
    assert "viewpoint[0].photo[1].chart: 'colorchecker-classic'" in err
    assert "does not match the viewpoint's chart 'spydercheckr24'" in err


def test_unknown_chart_lists_patch_counts(session_dir, tmp_path, capsys):
    text = (session_dir / "session.toml").read_text().replace('"spydercheckr24"', '"colorchecker-sg"')
    (session_dir / "session.toml").write_text(text)
    err = run_failing(session_dir / "session.toml", tmp_path, capsys)
    assert "session.chart: 'colorchecker-sg' is not allowed" in err and "(24 patches)" in err


def test_crop_outside_the_image(session_dir, tmp_path, capsys):
    write_session(session_dir, photo_tables([0.0, 7.5, 15.0]), crop=[300, 100, 500, 160])
    err = run_failing(session_dir / "session.toml", tmp_path, capsys)
    assert "viewpoint[0].crop" in err and "outside the image" in err


@pytest.mark.parametrize(
    "edit, message",
    [
        (("angle_deg = 30", "angle = 30"), "viewpoint[0].angle: unknown key; allowed keys in [viewpoint[0]]: environment"),
        (("distance_m = 1.0", "distance_m = -1.0"), "viewpoint[0].distance_m: -1.0 is not allowed; expected a number > 0"),
        # the rules of every input (grasspixel.validation.RULES): refused as an experiment's angles_deg = [400] is
        (("angle_deg = 30", "angle_deg = 400"), "viewpoint[0].angle_deg: 400 is not allowed; expected a number >= -360 "
                                                "and <= 360 (deg)"),
        (('environment = "booth"', 'environment = " "'), "viewpoint[0].environment: ' ' is not allowed; expected a "
                                                           "non-empty name (room)"),
        (('chart = "spydercheckr24"', 'chart = "spydercheckr24"\nexposure = 1'), "session.exposure: unknown key"),
        (('chart = "spydercheckr24"', 'correction = "magic"'), "session.correction: 'magic' is not allowed; expected one of 'plantcv'"),
        (("length_mm = 0.0", "length_mm = 7.5"), "length 7.5 mm has more than one photo"),
        (("length_mm = 0.0", "length_mm = 1.0"), "no photo at the reference length 0 mm"),
        (("crop = [300, 100, 360, 160]", "crop = [360, 100, 300, 160]"), "viewpoint[0].crop: [360, 100, 300, 160] is not allowed"),
        (("file = \"len_07.50.tif\"", "file = \"len_07.50.bmp\""), "viewpoint[0].photo[1].file: 'len_07.50.bmp' is not allowed; expected an image file"),
    ],
)
def test_bad_session_values_one_line(session_dir, tmp_path, capsys, edit, message):
    path = session_dir / "session.toml"
    text = path.read_text()
    assert edit[0] in text
    path.write_text(text.replace(edit[0], edit[1], 1))
    err = run_failing(path, tmp_path, capsys)
    assert message in err
    assert str(path) in err


def test_parse_errors_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="viewpoint: missing"):
        parse_session({"session": {}}, tmp_path)
    with pytest.raises(ConfigError, match="not valid TOML"):
        (tmp_path / "bad.toml").write_text("[session\n")
        load_session(tmp_path / "bad.toml")
    with pytest.raises(DataFileError, match="is missing"):
        parse_session(
            {"viewpoint": [{"environment": "e", "distance_m": 1, "angle_deg": 0, "crop": [0, 0, 1, 1],
                            "chart_corners": [[0, 0], [9, 0], [9, 6], [0, 6]],
                            "photo": [{"length_mm": 0, "file": "nothing.tif"}]}]},
            tmp_path,
        )


def test_pixel_corners_give_the_centred_square_and_exclude_crop(tmp_path):
    corners = [[300, 100], [362, 104], [360, 160], [298, 158]]
    table = {"viewpoint": [{"environment": "e", "distance_m": 1, "angle_deg": 0, "pixel_corners": corners,
                            "crop_size": 0.5, "chart_corners": [[0, 0], [9, 0], [9, 6], [0, 6]],
                            "photo": [{"length_mm": 0, "file": "a.tif"}]}]}
    from grasspixel.measure.crop import centred_square

    session = parse_session(table, tmp_path, check_files=False)
    assert session.viewpoints[0].crop == centred_square(corners, 0.5)
    table["viewpoint"][0]["crop"] = [0, 0, 5, 5]
    with pytest.raises(ConfigError, match="not crop and pixel_corners"):
        parse_session(table, tmp_path, check_files=False)
    del table["viewpoint"][0]["crop"], table["viewpoint"][0]["pixel_corners"]
    # the pixel as seen: any convex outline of three or more corners
    outline = [[300, 60], [362, 64], [363, 110], [360, 160], [298, 158], [297, 105]]
    table["viewpoint"][0]["pixel_outline"] = outline
    assert parse_session(table, tmp_path, check_files=False).viewpoints[0].crop == centred_square(outline, 0.5)
    table["viewpoint"][0]["pixel_outline"] = [[0, 0], [5, 5]]
    with pytest.raises(ConfigError, match="pixel_outline.*three or more"):
        parse_session(table, tmp_path, check_files=False)
    del table["viewpoint"][0]["pixel_outline"]
    with pytest.raises(ConfigError, match="crop: missing"):
        parse_session(table, tmp_path, check_files=False)


def test_worked_example_in_the_docs_is_a_valid_session():
    import re
    import tomllib

    text = (Path(__file__).parents[1] / "docs" / "photos.md").read_text()
    block = re.search(r"### Worked example.*?```toml\n(.*?)```", text, re.S).group(1)
    session = parse_session(tomllib.loads(block), "/photos", check_files=False)
    first, second = session.viewpoints
    assert len(first.photos) == 21 and first.photos[1].path == Path("/photos/iso/d1_t0/len_00.75.tif")
    assert second.photos[1].chart_corners is not None and second.crop_for(second.photos[0]) == second.crop


def test_gray_card_photo_exposure(session_dir, tmp_path, capsys):
    """The 18 % card step: a card photographed one and a half stops under mid-range warns."""
    card = np.full((120, 160, 3), 0.18 * 2**-2.0, dtype=np.float32)  # two stops under
    write_tiff(session_dir / "card.tif", card)
    path = session_dir / "session.toml"
    text = path.read_text().replace(
        "chart_corners =", 'gray_card = { file = "card.tif", window = [40, 30, 120, 90] }\nchart_corners =', 1
    )
    path.write_text(text)
    measurement = measure_session(load_session(path))
    report = measurement.viewpoints[0].gray_card
    assert report.exposure_ev == pytest.approx(-2.0, abs=1e-3)
    assert report.status == "under-exposed"
    assert any("18% gray card" in w and "under-exposed" in w for w in measurement.warnings)
    path.write_text(text.replace("[40, 30, 120, 90]", "[40, 30, 220, 90]"))
    err = run_failing(path, tmp_path, capsys)
    assert "viewpoint[0].gray_card" in err and "outside the image" in err
    path.write_text(text.replace('"card.tif"', '"nocard.tif"'))
    err = run_failing(path, tmp_path, capsys)
    assert "viewpoint[0].gray_card.file" in err and "is missing" in err


def test_rendered_photos_measure_as_the_renderer_measures(tmp_path):
    """Renders written with the renderer's own 16-bit TIFF writer and measured as photos give the
    renderer's Lab (its window, correction to its own chart = identity) and its chart means."""
    from grasspixel.render.backend import ensure_mitsuba
    from grasspixel.render.output import write_tiff16
    from grasspixel.measure.sweep import sweep
    from grasspixel.scene import GrassMaterials, Viewpoint, build_chart_scene, uniform

    ensure_mitsuba()  # picks the variant (LLVM when found) before anything else imports mitsuba
    viewpoint, environment = Viewpoint(1.0, 30.0), uniform((1.0, 1.0, 1.0))
    result = sweep(environment, viewpoint, lengths_mm=[0.0, 15.0], materials=GrassMaterials(model="thin"),
                   spp=16, seed=3)
    quads = build_chart_scene(viewpoint, environment).chart_patch_quads_px
    # The 'photo' is the part of the frame that holds both windows (full-frame px shifted by origin).
    from grasspixel.measure.crop import pixel_outline_px
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import build_scene

    quad = pixel_outline_px(build_scene(GrassPixelDesign(), 0.0, viewpoint, environment))
    boxes = np.array([result.chart_window_px, *result.window_px,
                      np.concatenate([np.floor(quad.min(axis=0)), np.ceil(quad.max(axis=0))]).astype(int)])
    origin = boxes[:, :2].min(axis=0) - 8
    size = boxes[:, 2:].max(axis=0) + 8 - origin
    corners = [quads[0][0] - origin, quads[5][1] - origin, quads[23][2] - origin, quads[18][3] - origin]
    cx0, cy0, cx1, cy1 = np.asarray(result.chart_window_px) - np.tile(origin, 2)
    for length, window, box in zip([0.0, 15.0], result.windows, result.window_px):
        x0, y0, x1, y1 = np.asarray(box) - np.tile(origin, 2)
        frame = np.zeros((size[1], size[0], 3), dtype=np.float32)
        frame[cy0:cy1, cx0:cx1] = result.chart_image
        frame[y0:y1, x0:x1] = window
        write_tiff16(tmp_path / f"len_{length:05.2f}.tif", frame)
    crop = [int(v) for v in np.asarray(result.window_px[0]) - np.tile(origin, 2)]
    path = write_session(tmp_path, photo_tables([0.0, 15.0]), corners=[[float(v) for v in c] for c in corners],
                         crop=crop)
    # the photo's crop by the renders' definition: the pixel's outline as seen, marked in the photo
    top = quad - origin
    path.write_text(path.read_text().replace(f"crop = {crop}", f"pixel_outline = {top.tolist()}"))
    session = load_session(path)
    assert list(session.viewpoints[0].crop) == crop  # the same square as the renders measured
    measured = measure_session(session).viewpoints[0]
    for photo, window in zip(measured.photos, result.windows):
        assert float(delta_e00(photo.lab, image_to_lab(window, None))) < 0.02
    # chart means: the homography's inner areas and the renderer's inset boxes sample the same patches
    differences = delta_e00(acescg_to_lab(measured.chart.rgb), acescg_to_lab(result.chart.rgb))
    print(f"\nrendered chart: homography vs inset-box patch means, dE00 mean {differences.mean():.3f} max {differences.max():.3f}")
    assert float(differences.max()) < 0.5, differences.round(2)
    assert measured.reference.patches.flagged_ids() == {}
