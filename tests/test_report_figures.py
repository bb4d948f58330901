"""The computations behind the report's figures: tolerance sections and levels achievable."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.figure import Figure
from scipy.optimize import brentq

from grasspixel.color import delta_e00
from grasspixel.errors import InputError
from grasspixel.mapping import color_scale_mapping
from grasspixel.report.figures import (
    AB_PLANE,
    levels_achievable,
    render_figure,
    segment_plane_basis,
    tolerance_section,
)

# Grass-like colours: the yellow bed, a mid green, the green turf, and a near-neutral gray.
CENTERS = [[70.0, 2.0, 58.0], [55.0, -14.0, 40.0], [44.0, -26.0, 26.0], [50.0, 0.5, -0.3]]


@pytest.mark.parametrize("center", CENTERS)
@pytest.mark.parametrize("plane", ["ab", "segment"])
def test_section_vertices_are_at_the_tolerance(center, plane):
    basis = AB_PLANE if plane == "ab" else segment_plane_basis([70.0, 2.0, 58.0], [44.0, -26.0, 26.0])
    curve = tolerance_section(center, 3.0, basis, n_angles=72)
    assert curve.shape == (72, 3)
    np.testing.assert_allclose(delta_e00(center, curve), 3.0, rtol=0, atol=1e-6)
    # every vertex lies in the plane through the centre
    normal = np.cross(basis[0], basis[1])
    np.testing.assert_allclose((curve - center) @ normal, 0.0, atol=1e-9)
    # the first crossing going outwards: just inside each vertex the colour is still within tolerance
    inside = np.asarray(center) + 0.999 * (curve - center)
    assert np.all(delta_e00(center, inside) < 3.0)


def test_section_is_not_a_circle():
    # At chroma C = 42.4, S_C = 1 + 0.045 C = 2.9 scales chroma differences down much more than
    # S_H = 1 + 0.015 C T does hue differences: the a*b* section is an elongated oval, its longest
    # radius along the chroma direction.
    center = np.array([55.0, -14.0, 40.0])
    curve = tolerance_section(center, 3.0, AB_PLANE, n_angles=180)
    radii = np.linalg.norm(curve - center, axis=1)
    assert radii.max() / radii.min() > 1.5
    chroma_direction = np.array([0.0, -14.0, 40.0]) / math.hypot(14.0, 40.0)
    longest = (curve[np.argmax(radii)] - center) / radii.max()
    assert abs(longest @ chroma_direction) > 0.95  # longest radius along the chroma direction
    # the largest radius is S_C * tolerance along chroma to first order: dE00 = dC / S_C
    chroma = math.hypot(14.0, 40.0)
    assert radii.max() == pytest.approx(3.0 * (1 + 0.045 * chroma), rel=0.15)


def test_section_gray_axis_in_a_vertical_plane_has_the_lightness_radius():
    # On the gray axis, along L* dE00 = |dL| / S_L(L_mean): find that radius independently.
    center = np.array([60.0, 0.0, 0.0])
    basis = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # L* and a*
    curve = tolerance_section(center, 2.0, basis, n_angles=4)  # angles 0, 90, 180, 270 deg

    def s_l(mean_l):
        return 1 + 0.015 * (mean_l - 50) ** 2 / math.sqrt(20 + (mean_l - 50) ** 2)

    up = brentq(lambda r: r / s_l(60 + r / 2) - 2.0, 0.1, 10)
    down = brentq(lambda r: r / s_l(60 - r / 2) - 2.0, 0.1, 10)
    assert curve[0, 0] - 60 == pytest.approx(up, abs=1e-9)
    assert 60 - curve[2, 0] == pytest.approx(down, abs=1e-9)


def test_section_rejects_bad_input():
    with pytest.raises(InputError, match="tolerance"):
        tolerance_section([50, 0, 0], 0.0)
    with pytest.raises(InputError, match="basis"):
        tolerance_section([50, 0, 0], 3.0, basis=np.eye(3))
    with pytest.raises(InputError, match="coincide"):
        segment_plane_basis([50, 1, 1], [50, 1, 1])


def _gray_delta_e(l1, l2):
    """CIEDE2000 of two grays, by hand: |dL| / S_L at the mean lightness (a* = b* = 0)."""
    mean = (l1 + l2) / 2
    return abs(l2 - l1) / (1 + 0.015 * (mean - 50) ** 2 / math.sqrt(20 + (mean - 50) ** 2))


def _derived_levels(l0, l_end, tolerance, max_levels):
    """Largest N whose references along the gray segment are pairwise more than ``tolerance`` apart."""
    span = _gray_delta_e(l0, l_end)
    best = 1
    for n_levels in range(2, max_levels + 1):
        refs = [l0]
        for n in range(1, n_levels - 1):
            target = span * n / (n_levels - 1)
            refs.append(brentq(lambda l: _gray_delta_e(l0, l) - target, l0, l_end, xtol=1e-13))
        refs.append(l_end)
        pairwise = [_gray_delta_e(a, b) for i, a in enumerate(refs) for b in refs[i + 1:]]
        if min(pairwise) > tolerance:
            best = n_levels
    return best


def test_levels_achievable_on_a_gray_line():
    # L* 40 -> 60 on the gray axis: S_L(50) = 1, so dE00 between the ends is exactly 20. A naive
    # count (20 / 3 steps) says 7 levels, but S_L grows away from L* = 50, so the steps near the
    # ends shrink below 3 at N = 7 (2.93, 2.88): the hand derivation gives 6. The series is dense
    # (0.05 L* apart), so no level is ever empty and only the overlap rule decides.
    lengths = np.linspace(0.0, 15.0, 401)
    labs = np.stack([np.linspace(40.0, 60.0, 401), np.zeros(401), np.zeros(401)], axis=1)
    assert float(delta_e00(labs[0], labs[-1])) == pytest.approx(20.0, abs=1e-12)
    derived = _derived_levels(40.0, 60.0, 3.0, 12)
    assert derived == 6 and derived < 20 // 3 + 1
    assert levels_achievable(lengths, labs, 3.0, max_levels=12) == derived
    assert levels_achievable(lengths, labs, 2.0, max_levels=12) == _derived_levels(40.0, 60.0, 2.0, 12)
    # consistent with the mapping itself: feasible at the answer, not at any larger N tried
    assert color_scale_mapping(lengths, labs, levels=derived, tolerance=3.0).feasible
    assert not any(color_scale_mapping(lengths, labs, levels=n, tolerance=3.0).feasible for n in range(7, 13))


def test_levels_achievable_small_span_and_limits():
    lengths = np.array([0.0, 7.5, 15.0])
    labs = np.array([[50.0, 0.0, 0.0], [51.0, 0.0, 0.0], [52.0, 0.0, 0.0]])  # span ~2 < 3
    assert levels_achievable(lengths, labs, 3.0) == 1
    # capped by max_levels
    dense = np.stack([np.linspace(30.0, 70.0, 201), np.zeros(201), np.zeros(201)], axis=1)
    assert levels_achievable(np.linspace(0, 15, 201), dense, 3.0, max_levels=3) == 3
    with pytest.raises(InputError):
        levels_achievable(lengths, labs, 3.0, max_levels=1)


def test_render_figure_is_deterministic_and_has_no_date():
    fig = Figure(figsize=(3, 2))
    ax = fig.add_subplot()
    ax.plot([0, 1, 2], [1, 0, 1], "o-")
    ax.set_title("x")
    png1, svg1 = render_figure(fig)
    png2, svg2 = render_figure(fig)
    assert png1 == png2 and svg1 == svg2
    assert png1.startswith(b"\x89PNG") and b"<svg" in svg1
    assert b"<dc:date>" not in svg1


def test_mapping_figure_of_a_series_without_colour_change_is_drawn():
    """A crop the green never reaches measures one colour at 0 and 15 mm: the mapping is infeasible
    and its figure is still drawn (it once failed the whole run's report)."""
    from grasspixel.report.figures import figure_mapping
    from grasspixel.tables import LabSeries

    lengths = np.array([0.0, 7.5, 15.0])
    labs = np.array([[60.0, 5.0, 50.0], [60.2, 5.0, 50.0], [60.0, 5.0, 50.0]])
    series = LabSeries("iso3664", 1.0, 60.0, lengths, labs)
    mapping = color_scale_mapping(lengths, labs, levels=3, tolerance=3.0)
    assert not mapping.feasible
    figure = figure_mapping("iso3664 1 m 60 deg", series, mapping.to_dict(), [None, None, None], 3.0)
    axes_titles = [ax.get_title() for ax in figure.axes]
    assert any("no colour change" in title for title in axes_titles), axes_titles
    png, _ = render_figure(figure)
    assert png.startswith(b"\x89PNG")
