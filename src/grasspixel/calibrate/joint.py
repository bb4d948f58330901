"""Beyond the paper: one material for several viewpoints, and prediction of a held-out viewpoint.

The paper fits (M_Y, M_G) to each viewpoint on its own (Section 5.1.2), yet a physical material
does not depend on where the camera stands. :func:`calibrate_joint` fits one pair to several
viewpoints (optionally of both rooms) by minimising the sum of squared dE00 over every viewpoint
and every length of D, and reports each viewpoint's verified dE00.

The paper's Section 6 names the limitation that every camera position needs real photographs.
:func:`holdout_prediction` tests how far a calibration carries: calibrate jointly on all
viewpoints but one, render the held-out viewpoint's full length series with that material
(corrected to its real chart, as always) and compare it with its measurements, with the Table 3
figures (mean and max dE00, :func:`grasspixel.mapping.compare_series`) and the colour-scale
mapping check of Section 5.3.2 (:func:`grasspixel.mapping.compare_mappings`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from grasspixel.calibrate.objective import CalibrationTarget, Evaluator
from grasspixel.calibrate.result import CalibrationResult, viewpoint_label
from grasspixel.errors import InputError

__all__ = ["calibrate_joint", "HoldoutPrediction", "holdout_prediction"]


def calibrate_joint(evaluators: Sequence[Evaluator], method: str = "fast", **options: Any) -> CalibrationResult:
    """One (M_Y, M_G) for every viewpoint of ``evaluators``; per-viewpoint dE00 in the result.

    A joint fit need not reach dE00 < 1.0 at every viewpoint (a single material cannot absorb
    each viewpoint's own noise and model error), so the fast method returns its best verified
    answer with ``criterion_met`` telling whether it did, instead of raising.
    """
    from grasspixel.calibrate import calibrate

    if len(evaluators) < 1:
        raise InputError("evaluators: a joint calibration needs at least one viewpoint")
    if method == "fast":
        options.setdefault("require_criterion", False)
    result = calibrate(list(evaluators), method=method, **options)
    result.settings["joint"] = True
    return result


@dataclass
class HoldoutPrediction:
    """A held-out viewpoint predicted from a calibration on the others."""

    calibration: CalibrationResult
    viewpoint: dict[str, Any]
    lengths_mm: list[float]
    predicted_labs: list[list[float]]
    measured_labs: list[list[float]]
    comparison: dict[str, Any]
    mapping: dict[str, Any]
    renders: int
    wall_s: float

    @property
    def mean_delta_e(self) -> float:
        return float(self.comparison["mean_delta_e"])

    @property
    def max_delta_e(self) -> float:
        return float(self.comparison["max_delta_e"])

    def to_dict(self) -> dict[str, Any]:
        return {
            "viewpoint": self.viewpoint,
            "label": viewpoint_label(self.viewpoint["environment"], self.viewpoint["distance_m"],
                                     self.viewpoint["angle_deg"]),
            "calibrated_on": self.calibration.viewpoints,
            "yellow": self.calibration.yellow,
            "green": self.calibration.green,
            "lengths_mm": self.lengths_mm,
            "predicted_labs": self.predicted_labs,
            "measured_labs": self.measured_labs,
            "comparison": self.comparison,
            "mapping": self.mapping,
            "renders": self.renders,
            "wall_s": self.wall_s,
        }


def holdout_prediction(
    evaluators: Sequence[Evaluator],
    holdout: Evaluator | int,
    method: str = "fast",
    levels: int = 5,
    tolerance: float = 3.0,
    progress: Callable[[dict], None] | None = None,
    **options: Any,
) -> HoldoutPrediction:
    """Calibrate on every evaluator but ``holdout``, then predict the held-out full series.

    Parameters
    ----------
    evaluators
        All viewpoints (the held-out one may be among them: it is left out of the fit).
    holdout
        The held-out evaluator, or its index in ``evaluators``.
    method
        Calibration method for the others.
    levels, tolerance
        Colour-scale mapping settings (5 levels, dE00 3.0: Section 5.3.1).

    Returns
    -------
    HoldoutPrediction
    """
    from grasspixel.mapping import color_scale_mapping, compare_mappings, compare_series

    held = evaluators[holdout] if isinstance(holdout, int) else holdout
    others = [ev for ev in evaluators if ev is not held]
    if not others:
        raise InputError("holdout: at least one other viewpoint is needed to calibrate on")
    calibration = calibrate_joint(others, method=method, progress=progress, **options)
    start = time.perf_counter()
    target: CalibrationTarget = held.target
    lengths = [float(v) for v in target.series.lengths_mm]
    before = held.renders
    predicted = held.labs(calibration.yellow, calibration.green, lengths)
    renders = held.renders - before
    measured = np.asarray(target.series.labs, dtype=np.float64)
    comparison = compare_series(predicted, measured, lengths)
    mapping_info: dict[str, Any]
    if len(lengths) >= 3:
        cg_mapping = color_scale_mapping(lengths, predicted, levels=levels, tolerance=tolerance)
        real_mapping = color_scale_mapping(lengths, measured, levels=levels, tolerance=tolerance)
        check = compare_mappings(cg_mapping, real_mapping)
        mapping_info = {
            "agrees": bool(check.all_in_real_lists),
            "cg_feasible": bool(cg_mapping.feasible),
            "real_feasible": bool(real_mapping.feasible),
            "cg_best_lengths": list(cg_mapping.best_lengths),
            "real_best_lengths": list(real_mapping.best_lengths),
            "comparison": check.to_dict(),
        }
    else:
        mapping_info = {"agrees": None, "reason": "fewer than 3 lengths measured"}
    return HoldoutPrediction(
        calibration=calibration,
        viewpoint={"environment": target.environment, "distance_m": target.distance_m,
                   "angle_deg": target.angle_deg},
        lengths_mm=lengths,
        predicted_labs=predicted.tolist(),
        measured_labs=measured.tolist(),
        comparison=comparison.to_dict(),
        mapping=mapping_info,
        renders=int(renders),
        wall_s=time.perf_counter() - start,
    )
