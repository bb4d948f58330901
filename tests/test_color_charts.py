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
