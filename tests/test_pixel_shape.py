"""The twin's colour curve over length has the real pixel's shape (Table 4, classroom, 3 m, 0 deg).

Rendered with the calibrated materials of the demo (its hidden materials, which its calibration
recovers), at low spp with one seed, and measured as every sweep measures: the one measurement's
default crop (the largest centred square inside the pixel as it is seen with its grass,
:mod:`grasspixel.measure.crop`), renderer, chart correction and estimator. The lengths are 0 and every 0.75 mm
from 6 to 15 mm: below 6 mm the curve has reached less than a twentieth of dE00(0, 15) (measured:
0.03 at 6 mm), so no shorter length can be the nearest to the level-1 reference at a quarter.
"""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.mapping import color_scale_mapping
from grasspixel.pixel import GrassPixelDesign
from grasspixel.calibrate.shape import measure_shape
from grasspixel.mapping.shape import TABLE4_REAL_LISTS_MM, TABLE4_VIEW, share_curve

LENGTHS_MM = (0.0,) + tuple(np.round(np.arange(6.0, 15.0 + 1e-9, 0.75), 2))
STEP_MM = 0.75


def _materials(model: str):
    from grasspixel.commands.demo import demo_experiment
    from grasspixel.scene import GrassMaterials

    hidden = demo_experiment()["synthetic_reference"]
    return GrassMaterials(yellow_scattering_color=tuple(hidden["yellow"]),
                          green_scattering_color=tuple(hidden["green"]), model=model)


def _check_shape(model: str, spp: int) -> None:
    room, distance, angle = TABLE4_VIEW
    shape = measure_shape(GrassPixelDesign(), _materials(model), room, distance, angle,
                          lengths_mm=LENGTHS_MM, spp=spp)
    # the pixel is mappable there: the real one was (Section 5.3.2)
    assert shape.delta_e_ends >= 12.0
    share = dict(zip(shape.lengths_mm.tolist(), share_curve(shape.labs)))
    # Nothing much happens while the yellow blades hide the slits' content.
    assert share[7.5] < 0.3, share
    mapping = color_scale_mapping(shape.lengths_mm, shape.labs, levels=5, tolerance=3.0)
    for level in (1, 2, 3):
        chosen = mapping.best_lengths[level]
        real = TABLE4_REAL_LISTS_MM[level]
        assert min(real) - STEP_MM - 1e-9 <= chosen <= max(real) + STEP_MM + 1e-9, (level, chosen, real, share)


def test_thin_model_curve_has_table4_shape(mitsuba):
    _check_shape("thin", spp=16)


@pytest.mark.slow
def test_default_model_curve_has_table4_shape(mitsuba):
    _check_shape("subsurface", spp=16)


def test_share_curve_and_level_crossings_by_hand():
    from grasspixel.color import delta_e00
    from grasspixel.mapping.shape import level_crossings_mm

    labs = np.array([[70.0, -5.0, 80.0], [69.0, -8.0, 74.0], [66.0, -15.0, 60.0], [62.0, -25.0, 45.0]])
    share = share_curve(labs)
    assert share[0] == 0.0 and share[-1] == 1.0
    assert share[1] == pytest.approx(float(delta_e00(labs[0], labs[1]) / delta_e00(labs[0], labs[3])))
    # crossings by linear interpolation: a curve through (0, 0), (10, 0.5), (20, 1) crosses at 5, 10, 15
    np.testing.assert_allclose(level_crossings_mm([0, 10, 20], [0.0, 0.5, 1.0]), [5.0, 10.0, 15.0])
    assert np.isnan(level_crossings_mm([0, 10], [0.0, 0.6])[2])


def test_share_curve_figure_draws_every_viewpoint_and_table4():
    from grasspixel.report.figures import figure_share_curves, render_figure
    from grasspixel.tables import LabSeries

    lengths = np.arange(0.0, 15.01, 0.75)
    t = (lengths / 15.0) ** 2
    labs = np.column_stack([70 - 8 * t, -5 - 20 * t, 80 - 40 * t])
    series = {("classroom", d, a): LabSeries("classroom", d, a, lengths, labs) for d in (1.0, 3.0) for a in (0.0, 90.0)}
    fig = figure_share_curves("classroom", {"CG": series, "reference": {}}, TABLE4_REAL_LISTS_MM)
    axes = fig.get_axes()
    assert len(axes) == 4
    panel = [ax for ax in axes if ax.get_title() == "d=3 m, 0 deg"][0]
    # three dashed level lines, the CG curve, and a bar and a row of ticks per Table 4 level
    assert len(panel.get_lines()) == 3 + 1 + 2 * 3
    other = [ax for ax in axes if ax.get_title() == "d=1 m, 0 deg"][0]
    assert len(other.get_lines()) == 3 + 1
    png, svg = render_figure(fig)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and b"<svg" in svg


def test_closeup_view_frames_the_pixel_closely():
    import math

    from grasspixel.errors import InputError
    from grasspixel.scene.camera import CLOSEUP_DISTANCE_M, Camera, closeup_view

    view, camera = closeup_view(30.0, 35.0)
    offset = view.position_m() - np.array([0.0, 0.0, 0.30])
    assert np.linalg.norm(offset) == pytest.approx(CLOSEUP_DISTANCE_M)
    assert math.degrees(math.asin(offset[2] / CLOSEUP_DISTANCE_M)) == pytest.approx(35.0)
    # the 33.5 mm foundation top fills most of the frame's width
    hx = 0.01675
    corners = np.array([[-hx, -hx, 0.3], [hx, -hx, 0.3], [hx, hx, 0.3], [-hx, hx, 0.3]])
    x = camera.project(corners, view, (0.0, 0.0, 0.3))[:, 0]
    assert 0.5 * camera.width_px < x.max() - x.min() < Camera().width_px
    with pytest.raises(InputError, match="elevation_deg: 95.0 must lie in"):
        closeup_view(0.0, 95.0)
    with pytest.raises(InputError, match="--closeup-elevation-deg: 95.0"):
        closeup_view(0.0, 95.0, name="--closeup-elevation-deg")
    # a smaller picture of the same view: the same field of view, the frame's aspect ratio
    small = closeup_view(30.0, 35.0, width_px=618)[1]
    assert small.fov_x_deg == pytest.approx(camera.fov_x_deg) and (small.width_px, small.height_px) == (618, 409)
