"""Twin tests on the real renderer (issue 4): hidden materials, a camera, and the fast calibrator.

A target is rendered with hidden materials at the twin's own seed, perturbed as a camera would
(exposure, white balance on image and chart, sensor noise) and measured like real photos. From
the paper's ranges the fast calibrator must reach dE00 < 1.0 at 0 and 15 mm and stay within 1.5 at
the 19 lengths it never saw; a target made outside the ranges must end in a clear message.
The default run uses the renderer's cheaper "thin" material model (the twin at 16 spp, like a
photo whose noise is not render noise; the calibrator at 2 spp) with one shared render cache, so
the module costs a few dozen window renders; the slow test repeats it with the full sub-surface
model.
"""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.calibrate import calibrate_fast
from grasspixel.calibrate.objective import Evaluator, MitsubaSimulator
from grasspixel.calibrate.twin import TYPICAL_CAMERA, make_twin_reference, make_twin_target
from grasspixel.errors import CalibrationError
from grasspixel.render.cache import RenderCache
from helpers import assert_same_as_a_fresh_load

SPP = 2
TWIN_SPP = 16
CHART_SPP = 16  # the patches average hundreds of pixels: plenty for the correction
MODEL = "thin"
HIDDEN_YELLOW = (1.15, 0.85, 0.20)
HIDDEN_GREEN = (0.35, 1.20, 0.30)
LENGTHS = tuple(np.round(np.arange(21) * 0.75, 2))


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    # One folder per test session, shared with test_calibrate_cli.py: identical renders are hits.
    return RenderCache(tmp_path_factory.getbasetemp() / "calibrate-render-cache")


@pytest.fixture(scope="module")
def twin(cache, mitsuba):
    return _twin(cache, MODEL, (1.0, 0.0))


def _materials(model):
    from grasspixel.scene import GrassMaterials

    return GrassMaterials(model=model)


def _twin(cache, model, viewpoint):
    series, charts = make_twin_reference("iso3664", [viewpoint], HIDDEN_YELLOW, HIDDEN_GREEN, LENGTHS,
                                         TYPICAL_CAMERA, spp=TWIN_SPP, cache=cache, materials=_materials(model),
                                         chart_spp=CHART_SPP)
    return series[0], charts[0]


def _evaluator(twin, cache, model=MODEL, spp=SPP):
    from grasspixel.calibrate.objective import CalibrationTarget

    series, chart = twin
    simulator = MitsubaSimulator("iso3664", series.distance_m, series.angle_deg, spp=spp, seed=0, cache=cache,
                                 materials=_materials(model), chart_spp=CHART_SPP)
    return Evaluator(simulator, CalibrationTarget(series, chart))


@pytest.fixture(scope="module")
def fast_result(twin, cache):
    return calibrate_fast([_evaluator(twin, cache)])


def test_twin_tables_look_like_real_measurements(twin):
    series, chart = twin
    assert series.lengths_mm.tolist() == list(LENGTHS) and series.labs.shape == (21, 3)
    assert chart.patch_ids[0] == "A1" and chart.rgb.shape == (24, 3) and np.all(chart.rgb > 0)
    # The pixel turns from yellow toward green with length (hue angle rises, Section 5.2).
    hue = np.degrees(np.arctan2(series.labs[:, 2], series.labs[:, 1]))
    assert hue[-1] > hue[0]


def test_fast_reaches_the_criterion_and_predicts_unseen_lengths(fast_result):
    result = fast_result
    assert result.criterion_met and result.max_delta_e < 1.0
    table = next(iter(result.delta_e.values()))
    assert table["0.00"] < 1.0 and table["15.00"] < 1.0
    unseen = [v for k, v in table.items() if k not in ("0.00", "15.00")]
    assert len(unseen) == 19 and max(unseen) <= 1.5
    assert result.renders <= 30
    # The reported maximum is a verified render's, not the surrogate's prediction.
    verified = [h for h in result.history if h["verified_max_delta_e"] == pytest.approx(result.max_delta_e, abs=1e-9)]
    assert verified


def test_reported_delta_e_is_reproduced_from_the_cache(twin, cache, fast_result):
    ev = _evaluator(twin, cache)
    misses = cache.stats.misses
    again = ev.delta_e(fast_result.yellow, fast_result.green)
    assert cache.stats.misses == misses  # both renders were cache hits (same content hash)
    table = next(iter(fast_result.delta_e.values()))
    np.testing.assert_allclose(again, [table["0.00"], table["15.00"]], atol=1e-6)


def test_target_outside_the_ranges_ends_in_a_clear_message(cache, mitsuba):
    # Yellow grass with much blue and little green: no scattering color in the paper's range
    # (yellow (1, 1, 0) +- 0.5) produces its 0 mm Lab.
    twin_sim = MitsubaSimulator("iso3664", 1.0, 0.0, spp=TWIN_SPP, seed=1000, cache=cache, materials=_materials(MODEL),
                                chart_spp=CHART_SPP)
    target = make_twin_target(twin_sim, (0.3, 0.3, 1.6), (0.5, 1.0, 0.5), (0.0, 7.5, 15.0), TYPICAL_CAMERA)
    ev = Evaluator(MitsubaSimulator("iso3664", 1.0, 0.0, spp=SPP, seed=0, cache=cache, materials=_materials(MODEL),
                                    chart_spp=CHART_SPP), target)
    with pytest.raises(CalibrationError, match="out of reach") as info:
        calibrate_fast([ev])
    assert "bound" in str(info.value) and "\n" not in str(info.value)


def test_in_place_colour_update_renders_what_a_fresh_load_renders(cache, mitsuba):
    """The simulator's fast path (colours written into a loaded scene) equals the render stage."""
    fast = MitsubaSimulator("iso3664", 2.0, 30.0, spp=1, seed=5, cache=RenderCache(enabled=False, memory_entries=0),
                            materials=_materials(MODEL))

    def slow(yellow, green):
        # a new simulator: a new Renderer, so a fresh load of the scene with these colours
        simulator = MitsubaSimulator("iso3664", 2.0, 30.0, spp=1, seed=5,
                                     cache=RenderCache(enabled=False, memory_entries=0),
                                     materials=_materials(MODEL))
        return simulator.window_image(yellow, green, 15.0)

    for yellow, green in [((1.0, 1.0, 0.0), (0.5, 1.0, 0.5)), ((1.3, 0.7, 0.4), (0.2, 1.4, 0.1))]:
        assert_same_as_a_fresh_load(fast.window_image(yellow, green, 15.0), lambda: slow(yellow, green))


@pytest.mark.slow
@pytest.mark.parametrize("viewpoint", [(1.0, 0.0), (2.0, 30.0)])
def test_subsurface_model_twin(cache, mitsuba, viewpoint):
    """The same twin test with the full sub-surface model (the renderer's default)."""
    twin = _twin(cache, "subsurface", viewpoint)
    result = calibrate_fast([_evaluator(twin, cache, model="subsurface", spp=4)])
    table = next(iter(result.delta_e.values()))
    assert result.max_delta_e < 1.0
    assert max(v for k, v in table.items() if k not in ("0.00", "15.00")) <= 1.5


@pytest.mark.slow
def test_joint_and_holdout_on_the_renderer(cache, mitsuba):
    """One material for two viewpoints predicts a third, held-out one (Table 3 figures)."""
    from grasspixel.calibrate.joint import holdout_prediction

    evaluators = [_evaluator(_twin(cache, MODEL, vp), cache) for vp in [(1.0, 0.0), (2.0, 30.0), (3.0, 60.0)]]
    prediction = holdout_prediction(evaluators, 1)
    assert prediction.calibration.max_delta_e < 1.5
    assert prediction.max_delta_e < 3.0 and prediction.mean_delta_e < 2.0
