"""The runner as a chain of named, swappable steps (docs/experiment.md, "The steps in Python").

The whole chain runs here without Mitsuba: the evaluators are built on the closed-form
:class:`~grasspixel.calibrate.AnalyticSimulator` (a subclass replaces the evaluator and the sweep,
which measures each length with the evaluator as the calibrator does, since the default sweep
step goes through the Mitsuba measurement) and the reference step is replaced by twin
measurements of that simulator with hidden materials. Everything else is the default chain:
calibration, Table 3, chart check, mappings, the result files. The default sweep step is checked
against ``grasspixel sweep`` in ``tests/test_measure_one_path.py`` and end to end by the demo.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from grasspixel.calibrate import AnalyticSimulator, Evaluator
from grasspixel.calibrate.objective import CalibrationTarget
from grasspixel.calibrate.twin import make_twin_target
from grasspixel.color import delta_e00
from grasspixel.errors import ConfigError
from grasspixel.experiment import parse_experiment
from grasspixel.experiment.records import Calibration, Reference, SweepOutcome
from grasspixel.experiment.references import REFERENCE_METHODS, prediction_target
from grasspixel.experiment.runner import ExperimentChain
from grasspixel.tables import COMPARISON_COLUMNS, MAPPING_COLUMNS, read_lab_table

HIDDEN_YELLOW, HIDDEN_GREEN = (1.2, 0.8, 0.3), (0.3, 1.3, 0.2)


def _config(tmp_path, **calibration):
    data = {
        "experiment": {"name": "chain"},
        "environments": [{"preset": "iso3664"}],
        "viewpoints": {"distances_m": [1.0, 2.0], "angles_deg": [0.0]},
        "lengths": {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 3.75},
        "synthetic_reference": {"yellow": list(HIDDEN_YELLOW), "green": list(HIDDEN_GREEN)},
        "calibration": {"method": "fast", **calibration},
        "mapping": {"levels": 3, "tolerance": 3.0},
    }
    return parse_experiment(data, tmp_path)


def _simulator(view):
    return AnalyticSimulator(environment=view.room, distance_m=view.distance_m, angle_deg=view.angle_deg,
                             illuminant_rgb=(0.95, 1.0, 0.85 + 0.05 * view.distance_m))


class AnalyticChain(ExperimentChain):
    """The default chain on the closed-form simulator."""

    def evaluator(self, state, view, reference):
        if view.key in reference.series:
            target = CalibrationTarget(reference.series[view.key], reference.charts[view.key],
                                       state.config.calibration_lengths_mm)
        else:
            target = prediction_target(view, state.lengths_mm, state.config.chart)
        return Evaluator(_simulator(view), target)

    def plan(self, state):
        from grasspixel.experiment.plan import RunPlan

        # nothing here renders through the render service: the plan is empty (and times nothing)
        return RunPlan(len(state.views), len(state.lengths_mm), 0, 0, 0.0, False)

    def sweep(self, state, view, evaluator, calibration):
        from grasspixel.measure.window import patch_means
        from grasspixel.tables import ChartMeasurement, LabSeries

        images = {length: evaluator.image(calibration.yellow if calibration else (1.0, 1.0, 0.0),
                                          calibration.green if calibration else (0.5, 1.0, 0.5), length)
                  for length in state.lengths_mm}
        labs = np.array([evaluator.measure(image) for image in images.values()])
        chart_image, boxes = evaluator.simulator.chart_image()
        chart = ChartMeasurement(*view.key, tuple(evaluator.target.chart.patch_ids),
                                 patch_means(evaluator.develop(chart_image), boxes, inset=evaluator.patch_inset))
        return SweepOutcome(view, LabSeries(*view.key, state.lengths_mm, labs), chart,
                            np.asarray(evaluator.correction.residual_delta_e), images)


def analytic_reference(state):
    reference = Reference(settings={"hidden_yellow": list(HIDDEN_YELLOW), "hidden_green": list(HIDDEN_GREEN)})
    for view in state.views:
        target = make_twin_target(_simulator(view), HIDDEN_YELLOW, HIDDEN_GREEN, state.lengths_mm)
        reference.series[view.key], reference.charts[view.key] = target.series, target.chart
    return reference


def test_the_default_chain_on_a_replaced_reference_writes_the_one_schema(tmp_path):
    config = _config(tmp_path)
    out = tmp_path / "out"
    summary = AnalyticChain(config, reference=analytic_reference).run(out_dir=out, cache_dir=tmp_path / "cache",
                                                                      progress=False, report=False)
    assert summary.synthetic_reference and len(summary.table3) == 2
    cg = {s.key: s for s in read_lab_table(out / "lab.csv")}
    real = {s.key: s for s in read_lab_table(out / "lab_real.csv")}
    comparison = json.loads((out / "comparison.json").read_text())
    for row, entry in zip(summary.table3, comparison["comparisons"]):
        key = (row["environment"], row["distance_m"], row["angle_deg"])
        expected = delta_e00(cg[key].labs, real[key].labs)
        assert row["mean_delta_e"] == entry["mean_delta_e"] == pytest.approx(float(expected.mean()), abs=1e-12)
        assert row["mean_delta_e"] < 1.0  # calibrated to the criterion at D, the closed form is smooth between
    calibrations = json.loads((out / "calibration.json").read_text())["calibrations"]
    assert len(calibrations) == 2 and all(c["max_delta_e"] < 1.0 for c in calibrations)
    with open(out / "mapping.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == MAPPING_COLUMNS and len(rows) == 2 * 2 * 3
    assert [r["source"] for r in rows[:6]] == ["cg"] * 3 + ["real"] * 3
    with open(out / "comparison.csv", newline="") as handle:
        assert tuple(next(csv.reader(handle))) == COMPARISON_COLUMNS
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["synthetic_reference_settings"]["hidden_yellow"] == list(HIDDEN_YELLOW)
    assert len(list((out / "images").glob("*.exr"))) == 2 * 5


def test_joint_calibration_goes_through_calibrate_joint_and_predicts_the_holdout(tmp_path, monkeypatch):
    import grasspixel.calibrate.joint as joint

    calls = []
    original = joint.calibrate_joint

    def spy(evaluators, method="fast", **options):
        calls.append(len(evaluators))
        return original(evaluators, method=method, **options)

    monkeypatch.setattr(joint, "calibrate_joint", spy)
    config = _config(tmp_path, mode="joint", holdout=[[2.0, 0.0]])
    out = tmp_path / "out"
    AnalyticChain(config, reference=analytic_reference).run(out_dir=out, cache_dir=tmp_path / "cache",
                                                            progress=False, report=False)
    assert calls == [1, 1]  # the run's fit on the viewpoint not held out, then holdout_prediction's own
    data = json.loads((out / "calibration.json").read_text())
    assert len(data["calibrations"]) == 1 and data["calibrations"][0]["settings"]["joint"] is True
    assert len(data["holdouts"]) == 1


def test_each_step_can_be_replaced(tmp_path):
    config = _config(tmp_path)
    seen = []

    def calibrate(state, evaluators):
        seen.append(("calibrate", tuple(evaluators)))
        outcome = Calibration()
        for key in evaluators:
            outcome.results[key] = None  # the default materials
        return outcome

    def sweep(state, view, evaluator, calibration):
        seen.append(("sweep", view.key))
        outcome = AnalyticChain.sweep(chain, state, view, evaluator, calibration)
        assert isinstance(outcome, SweepOutcome)
        return outcome

    chain = AnalyticChain(config, reference=analytic_reference, calibrate=calibrate, sweep=sweep)
    summary = chain.run(out_dir=tmp_path / "out", cache_dir=tmp_path / "cache", progress=False, report=False)
    assert [s[0] for s in seen] == ["calibrate", "sweep", "calibrate", "sweep"]  # one viewpoint after the other
    assert all(row["mean_delta_e"] > 1.0 for row in summary.table3)  # uncalibrated: far from the hidden ones
    with pytest.raises(ConfigError, match="map: a step must be callable"):
        ExperimentChain(config, map="nonsense")


def test_reference_methods_are_dispatched_by_name():
    assert set(REFERENCE_METHODS) >= {"measurements", "rgb"}
