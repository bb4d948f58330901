"""The fast calibrator on the analytic stand-in: global, verified, cheap, and honest when it fails.

The stand-in (:class:`AnalyticSimulator`) has the structure of a render (per-pixel coverage of
the two grasses, a non-linear albedo response, channel independence, fixed per-pixel noise), so
these tests exercise the algorithm in seconds; the real-renderer twin tests live in
test_calibrate_twin.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.calibrate import calibrate, calibrate_ga
from grasspixel.calibrate.fast import ChannelSurrogate, FastSettings, _design, _Problem, calibrate_fast
from grasspixel.calibrate.objective import AnalyticSimulator, Evaluator, paper_search_box
from grasspixel.calibrate.twin import TYPICAL_CAMERA, make_twin_target
from grasspixel.color import acescg_to_lab, delta_e00
from grasspixel.errors import CalibrationError

LENGTHS = np.round(np.arange(21) * 0.75, 2)
BOX = paper_search_box()


def _evaluator(hidden_unit, camera=TYPICAL_CAMERA, angle_deg=0.0):
    hidden = BOX.from_unit(hidden_unit)
    target = make_twin_target(AnalyticSimulator(angle_deg=angle_deg), hidden[:3], hidden[3:], LENGTHS, camera)
    return Evaluator(AnalyticSimulator(angle_deg=angle_deg), target), hidden


def test_moment_path_equals_the_per_pixel_pipeline():
    """The surrogate's moment shortcut gives exactly correct-per-pixel -> mean -> Lab."""
    ev, _ = _evaluator([0.3, 0.7, 0.5, 0.2, 0.8, 0.6])
    problem = _Problem([ev], BOX, 1e-9)
    for u in _design("center+corners"):
        problem.render(BOX.from_unit(u))
    units = np.random.default_rng(3).uniform(0, 1, (20, 6))
    fast = problem.predict_delta_e(units)
    for j, (term_ev, _length, surrogate, lab) in enumerate(problem.terms):
        pixels = term_ev.correction.apply(surrogate.predict(units, unit=True))
        slow = delta_e00(np.broadcast_to(lab, (20, 3)), acescg_to_lab(pixels.mean(axis=1)))
        np.testing.assert_allclose(fast[:, j], slow, atol=1e-9)


def test_surrogate_is_exact_at_its_data():
    sim = AnalyticSimulator()
    surrogate = ChannelSurrogate(BOX)
    xs = [BOX.from_unit(u) for u in _design("center+corners")]
    images = [sim.window_image(x[:3], x[3:], 15.0) for x in xs]
    for x, image in zip(xs, images):
        surrogate.add(x, image)
    np.testing.assert_allclose(surrogate.predict(np.array(xs)), np.array(images).reshape(5, -1, 3), atol=1e-6)


# Hidden materials across the box, corners included (a local method started at the centre would
# have to travel the whole range), and several optimiser seeds.
HIDDEN = [
    [0.5, 0.5, 0.5, 0.5, 0.5, 0.5],
    [0.05, 0.95, 0.1, 0.9, 0.05, 0.9],
    [0.95, 0.05, 0.9, 0.1, 0.95, 0.05],
    [0.8, 0.3, 0.2, 0.1, 0.9, 0.7],
]


@pytest.mark.parametrize("hidden_unit", HIDDEN)
@pytest.mark.parametrize("optimizer_seed", [0, 7])
def test_reaches_the_criterion_from_the_paper_ranges_with_few_renders(hidden_unit, optimizer_seed):
    ev, hidden = _evaluator(hidden_unit, angle_deg=30.0 * optimizer_seed / 7)
    result = calibrate_fast([ev], settings=FastSettings(optimizer_seed=optimizer_seed))
    assert result.criterion_met and result.max_delta_e < 1.0
    assert result.renders <= 30  # 5 design renders and a few verifications, per length
    # The reported dE00 are verified: an independent evaluator at the answer gives the same.
    fresh = Evaluator(AnalyticSimulator(angle_deg=ev.simulator.angle_deg), ev.target)
    again = fresh.delta_e(result.yellow, result.green)
    label = next(iter(result.delta_e))
    np.testing.assert_allclose(again, [result.delta_e[label]["0.00"], result.delta_e[label]["15.00"]], atol=1e-6)
    # The last history entry is a render, and the reported maximum is its verified value.
    assert result.history[-1]["step"] in ("verify", "design")
    # The 19 lengths it never saw are predicted too.
    assert len(result.delta_e[label]) == 21 and max(result.delta_e[label].values()) < 1.5


def test_out_of_range_target_ends_in_a_clear_message():
    """Yellow grass bluer than any scattering color in range: no answer, a message."""
    hidden_yellow, hidden_green = (0.3, 0.4, 1.6), (0.5, 1.0, 0.5)
    target = make_twin_target(AnalyticSimulator(), hidden_yellow, hidden_green, LENGTHS, TYPICAL_CAMERA)
    ev = Evaluator(AnalyticSimulator(), target)
    with pytest.raises(CalibrationError, match="out of reach") as info:
        calibrate_fast([ev])
    message = str(info.value)
    assert "bound" in message and "mm" in message and "\n" not in message
    assert ev.renders <= 40


def test_joint_calibration_over_viewpoints_reports_each():
    evs = []
    hidden = BOX.from_unit([0.4, 0.6, 0.3, 0.5, 0.5, 0.4])
    for angle in (0.0, 30.0, 60.0):
        target = make_twin_target(AnalyticSimulator(angle_deg=angle), hidden[:3], hidden[3:], LENGTHS, TYPICAL_CAMERA)
        evs.append(Evaluator(AnalyticSimulator(angle_deg=angle), target))
    result = calibrate(evs, require_criterion=False)
    assert len(result.delta_e) == 3 and len(result.viewpoints) == 3
    assert result.criterion_met and result.max_delta_e < 1.0
    np.testing.assert_allclose(result.yellow + result.green, hidden, atol=0.1)


@pytest.mark.slow
def test_fast_uses_at_least_50_times_fewer_renders_than_the_ga():
    ev_ga, _ = _evaluator([0.3, 0.7, 0.5, 0.2, 0.8, 0.6])
    ev_fast, _ = _evaluator([0.3, 0.7, 0.5, 0.2, 0.8, 0.6])
    ga = calibrate_ga([ev_ga])
    fast = calibrate_fast([ev_fast])
    assert ga.renders / fast.renders >= 50
    assert fast.max_delta_e <= max(ga.max_delta_e, 1.0)
