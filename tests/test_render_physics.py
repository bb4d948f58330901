"""Physics sanity of the whole render + measure chain: at (1 m, 0 deg) in the ISO booth the
window Lab turns from yellow toward green as the green grass grows, and the change from 0 to 15 mm is
large enough for the paper's five-level mapping (dE00 >= 12, Section 5.3.1).

Measured with ``sweep`` (chart once, correction to the datasheet chart, the paper's 16-bit TIFF range).
The hue angle h = atan2(b*, a*) of yellow is near 90-100 deg and rises toward green (120-180 deg).
Common random numbers (one seed for every length) keep the noise of neighbouring lengths correlated,
so the monotonicity is tested on the trend, not on independent noisy points.

Materials: the demo's hidden ones, the colours the twin is calibrated to (``commands/demo.py``).
Since issue 10 the yellow grass is dense enough to hide the slits as the paper's does, and with the
centres of the GA's ranges, (1, 1, 0) and (0.5, 1, 0.5), the change at (1 m, 0 deg) measured 9.0
(thin, 24 spp, seed 3), short of the 12 the mapping needs; with the demo's materials 14.3 (thin)
and 24.9 (sub-surface, 5 lengths). Whether a pixel is mappable depends on its materials, which
calibration finds; the range centres were never a calibrated pair.
"""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.color import delta_e00


def _sweep(lengths, model, spp):
    from grasspixel.commands.demo import demo_experiment
    from grasspixel.measure.sweep import sweep
    from grasspixel.scene import GrassMaterials, Viewpoint

    hidden = demo_experiment()["synthetic_reference"]
    materials = GrassMaterials(model=model, yellow_scattering_color=tuple(hidden["yellow"]),
                               green_scattering_color=tuple(hidden["green"]))
    result = sweep("iso3664", Viewpoint(1.0, 0.0), lengths, materials=materials, spp=spp, seed=3,
                   chart_image_spp=0)
    labs = result.series.labs
    hue = np.degrees(np.arctan2(labs[:, 2], labs[:, 1])) % 360.0
    return labs, hue


def _check(labs, hue):
    assert np.all(np.diff(hue) > 0), hue.round(2).tolist()
    assert 80.0 <= hue[0] <= 110.0, hue[0]  # yellow at 0 mm
    assert float(delta_e00(labs[0], labs[-1])) >= 12.0, labs.round(2).tolist()


def test_hue_rises_and_the_mapping_is_possible_thin_model(mitsuba):
    """Quick variant: 3 lengths, the thin-translucent grass model (about 10 s)."""
    labs, hue = _sweep((0.0, 7.5, 15.0), "thin", 24)
    _check(labs, hue)


@pytest.mark.slow
def test_hue_rises_over_the_papers_21_lengths_thin_model(mitsuba):
    from grasspixel.measure.measurement import DEFAULT_LENGTHS_MM

    labs, hue = _sweep(DEFAULT_LENGTHS_MM, "thin", 48)
    _check(labs, hue)


def test_hue_rises_and_the_mapping_is_possible_default_materials(mitsuba):
    """The default sub-surface model (medium under a thin-dielectric coat), 5 lengths."""
    labs, hue = _sweep((0.0, 3.75, 7.5, 11.25, 15.0), "subsurface", 24)
    print("default materials: hue", hue.round(2).tolist(), "dE00(0, 15 mm)", round(float(delta_e00(labs[0], labs[-1])), 2))
    _check(labs, hue)
