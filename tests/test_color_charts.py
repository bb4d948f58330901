"""Chart data and geometry."""

import colour
import numpy as np
import pytest

from grasspixel.color import acescg_to_lab, delta_e00, get_chart
from grasspixel.errors import InputError


@pytest.mark.parametrize("name", ["spydercheckr24", "colorchecker-classic"])
def test_chart_is_complete_and_consistent(name):
    chart = get_chart(name)
    assert chart.patch_count == 24 == len(set(chart.patch_ids)) == len(chart.patch_names)
    assert chart.lab.shape == chart.reflectance_acescg.shape == (24, 3)
    assert sorted(map(tuple, chart.grid.tolist())) == [(r, c) for r in range(4) for c in range(6)]
    # Reflectances are physical (0, 1) and read back to the datasheet Lab exactly.
    assert np.all(chart.reflectance_acescg > 0) and np.all(chart.reflectance_acescg < 1)
    np.testing.assert_allclose(acescg_to_lab(chart.reflectance_acescg), chart.lab, atol=1e-9)
    # Patches lie inside the card and do not overlap.
    rects = np.array([chart.patch_rect_mm(i) for i in range(24)])
    assert rects[:, :2].min() >= 0 and rects[:, 2].max() <= chart.width_mm
    assert rects[:, 3].max() <= chart.height_mm
    centers = chart.patch_centers_mm()
    gaps = np.linalg.norm(centers[:, None] - centers[None], axis=-1) + np.eye(24) * 1e9
    assert gaps.min() == pytest.approx(chart.pitch_mm)


def test_spydercheckr_datasheet_layout():
    chart = get_chart("spydercheckr24")
    assert (chart.width_mm, chart.height_mm) == (197.0, 135.0)
    # Row 0 is the gray ramp from card white to card black.
    gray_l = chart.lab[:6, 0]
    assert np.all(np.diff(gray_l) < 0)
    assert np.abs(chart.lab[:6, 1:]).max() < 2.7
    assert chart.patch_rect_mm(23) == (8.0 + 5 * 31.0, 8.0 + 3 * 31.0, 8.0 + 5 * 31.0 + 26, 8.0 + 3 * 31.0 + 26)


def test_colorchecker_classic_matches_colour_science_reference():
    chart = get_chart("colorchecker-classic")
    data = colour.CCS_COLOURCHECKERS["ColorChecker24 - After November 2014"]
    assert chart.patch_names[0] == "dark skin" and chart.patch_names[18].startswith("white")
    xyz = colour.xyY_to_XYZ(np.array(list(data.data.values())))
    lab = colour.XYZ_to_Lab(xyz, data.illuminant)
    assert float(delta_e00(chart.lab, lab).max()) < 1e-9


def test_unknown_chart_names_allowed_ones():
    with pytest.raises(InputError, match="unknown chart 'macbeth'; allowed: 'spydercheckr24'"):
        get_chart("macbeth")
    with pytest.raises(InputError, match="patch 24 does not exist"):
        get_chart().patch_rect_mm(24)


# --- measured charts must be plausible (issue 12) -------------------------------------------------

def _datasheet():
    from grasspixel.color import get_chart

    chart = get_chart("spydercheckr24")
    return chart, chart.reflectance_acescg.copy()


@pytest.mark.parametrize("damage, patch, fragment", [
    (lambda rgb: rgb.__setitem__((0, 0), 1e6), "A1", "above 100"),
    (lambda rgb: rgb.__setitem__((8, 2), -0.01), "B3", "negative"),
    (lambda rgb: rgb.__setitem__(4, 0.0), "A5", "zero in every channel"),
    (lambda rgb: rgb.__setitem__((9, 1), np.inf), "B4", "not a finite number"),
    (lambda rgb: rgb.__setitem__((12, 0), 3.0 * rgb[0, 0]), "C1", "times the white patch A1"),
    (lambda rgb: rgb.__setitem__([2, 3], rgb[[3, 2]]), "A4", "gray ramp"),
])
def test_implausible_patches_are_named_one_per_line(damage, patch, fragment):
    from grasspixel.color.charts import chart_measurement_problems

    chart, rgb = _datasheet()
    damage(rgb)
    problems = chart_measurement_problems(rgb, chart.patch_ids)
    assert [chart.patch_ids[i] for i, _ in problems] == [patch]
    assert fragment in problems[0][1] and "\n" not in problems[0][1]


def test_a_plausible_chart_under_any_light_level_passes():
    from grasspixel.color.charts import chart_measurement_problems

    chart, rgb = _datasheet()
    for gain in (0.01, 1.0, 50.0):  # exposure scales every patch alike
        assert chart_measurement_problems(rgb * gain * np.array([1.1, 1.0, 0.8]), chart.patch_ids) == []


def test_chart_table_with_bad_patches_is_one_line_per_patch(tmp_path):
    from grasspixel.errors import DataFileError
    from grasspixel.tables import ChartMeasurement, read_chart_table, write_chart_table

    chart, rgb = _datasheet()
    rgb[0, 0], rgb[3] = 1e6, 0.0
    path = write_chart_table(tmp_path / "chart.csv", [ChartMeasurement("iso3664", 2.0, 30.0, chart.patch_ids, rgb)])
    with pytest.raises(DataFileError) as info:
        read_chart_table(path)
    lines = str(info.value).splitlines()
    assert "2 patch(es) are not a plausible chart measurement" in lines[0]
    assert lines[1].strip().startswith("row 2, patch A1:") and lines[2].strip().startswith("row 5, patch A4:")
