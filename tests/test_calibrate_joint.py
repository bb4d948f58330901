"""Joint calibration over viewpoints and prediction of a held-out viewpoint (beyond the paper)."""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.calibrate.joint import calibrate_joint, holdout_prediction
from grasspixel.calibrate.objective import AnalyticSimulator, Evaluator
from grasspixel.calibrate.twin import TYPICAL_CAMERA, make_twin_target
from grasspixel.color import delta_e00

LENGTHS = np.round(np.arange(21) * 0.75, 2)
HIDDEN = ((1.1, 0.9, 0.25), (0.4, 1.2, 0.35))


def _evaluators(angles):
    evs = []
    for angle in angles:
        target = make_twin_target(AnalyticSimulator(angle_deg=angle), *HIDDEN, LENGTHS, TYPICAL_CAMERA)
        evs.append(Evaluator(AnalyticSimulator(angle_deg=angle), target))
    return evs


def test_holdout_prediction_reports_table3_figures_and_mapping():
    evs = _evaluators((0.0, 30.0, 60.0))
    prediction = holdout_prediction(evs, 1)
    data = prediction.to_dict()
    assert data["label"] == "analytic_d1.00_t30.00"
    assert [v["angle_deg"] for v in data["calibrated_on"]] == [0.0, 60.0]
    assert len(data["predicted_labs"]) == 21 and prediction.renders == 21
    # Table 3 figures agree with a direct computation from the returned Lab.
    direct = delta_e00(np.array(data["predicted_labs"]), np.array(data["measured_labs"]))
    assert prediction.mean_delta_e == pytest.approx(float(direct.mean()))
    assert prediction.max_delta_e == pytest.approx(float(direct.max()))
    # One material is right for the held-out view of the same pixel: the prediction is close.
    assert prediction.max_delta_e < 1.5
    assert data["mapping"]["agrees"] in (True, False) and "comparison" in data["mapping"]


def test_joint_fit_of_inconsistent_viewpoints_returns_best_with_flag():
    """Two viewpoints of *different* materials cannot both be fitted within 1.0: no exception,
    the best verified compromise with ``criterion_met`` False and each viewpoint's dE00."""
    a = _evaluators((0.0,))[0]
    other = make_twin_target(AnalyticSimulator(angle_deg=30.0), (0.7, 1.3, 0.05), (0.8, 0.7, 0.8), LENGTHS,
                             TYPICAL_CAMERA)
    b = Evaluator(AnalyticSimulator(angle_deg=30.0), other)
    result = calibrate_joint([a, b])
    assert not result.criterion_met and result.settings["joint"] is True
    assert set(result.delta_e) == {"analytic_d1.00_t0.00", "analytic_d1.00_t30.00"}
    assert result.max_delta_e >= 1.0
