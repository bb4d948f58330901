"""Eq. 3, the search box and the evaluator's measurement path (analytic stand-in simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.calibrate.objective import (
    AnalyticSimulator,
    CalibrationTarget,
    Evaluator,
    fitness_eq3,
    paper_search_box,
)
from grasspixel.calibrate.twin import CameraPerturbation, make_twin_target
from grasspixel.color import acescg_to_lab, delta_e00
from grasspixel.errors import InputError

LENGTHS = np.round(np.arange(21) * 0.75, 2)


def test_eq3_is_the_inverse_sum_of_squares_plus_epsilon():
    assert fitness_eq3([3.0, 4.0]) == pytest.approx(1.0 / (25.0 + 1e-7), rel=1e-15)
    assert fitness_eq3([0.0, 0.0]) == pytest.approx(1e7)
    # Maximising G is minimising the sum of squares: ordering preserved.
    assert fitness_eq3([0.5, 0.9]) > fitness_eq3([0.9, 0.9]) > fitness_eq3([1.0, 0.9])


def test_paper_box_is_clipped_to_zero_two():
    box = paper_search_box((1.8, 1.0, 0.0), (0.5, 1.0, 0.5))
    assert box.high[0] == 2.0 and box.low[2] == 0.0
    np.testing.assert_allclose(box.to_unit(box.from_unit([0.25] * 6)), [0.25] * 6)


def test_channel_independence_of_the_stand_in():
    """Channel k of every pixel depends only on (y_k, g_k): the property the fast method uses."""
    sim = AnalyticSimulator()
    a = sim.window_image((1.0, 1.0, 0.2), (0.5, 1.0, 0.5), 15.0)
    b = sim.window_image((1.0, 1.4, 0.2), (0.5, 0.6, 0.5), 15.0)  # only the green channel changed
    assert np.array_equal(a[..., [0, 2]], b[..., [0, 2]])
    assert not np.allclose(a[..., 1], b[..., 1])


def test_evaluator_corrects_to_the_real_chart_before_measuring():
    """A camera's gains on the photo and its chart are undone by the chart correction.

    (Below saturation: a gain that pushed the chart's white patch past 1.0 would clip it, as a
    real camera would, and the correction could no longer undo it.)
    """
    hidden = ((1.1, 0.9, 0.2), (0.4, 1.1, 0.4))
    camera = CameraPerturbation(exposure_gain=0.8, white_balance_gains=(1.1, 1.0, 0.8))
    target = make_twin_target(AnalyticSimulator(), *hidden, LENGTHS, camera, seed=0)
    ev = Evaluator(AnalyticSimulator(), target)
    # Same seed and materials: only the gains differ, and the 9-term fit to the gained chart
    # reproduces them per pixel (to the fit's residual on 24 patches).
    assert np.max(ev.delta_e(*hidden)) < 0.05
    raw = ev.image(*hidden, 0.0)
    uncorrected = acescg_to_lab(raw.reshape(-1, 3).mean(axis=0))
    assert float(delta_e00(uncorrected, target.lab_at(0.0))) > 3.0
    assert ev.renders == 2 and ev.requests == 3  # the repeated 0 mm request is not a new render


def test_target_rejects_an_unmeasured_calibration_length():
    target = make_twin_target(AnalyticSimulator(), (1, 1, 0), (0.5, 1, 0.5), [0.0, 7.5, 15.0], seed=0)
    with pytest.raises(InputError, match="12 mm is not measured"):
        CalibrationTarget(target.series, target.chart, (0.0, 12.0))
