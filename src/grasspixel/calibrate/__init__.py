"""Calibration of the grass scattering colors M_Y, M_G (Section 4.3 of the paper, and beyond).

- :mod:`~grasspixel.calibrate.objective`: Eq. 3, the measured targets, the evaluators (render ->
  correct to the real chart -> mean -> Lab) and the search box of Section 5.1.2.
- :func:`calibrate` dispatches to a method of :data:`CALIBRATION_METHODS`:
  ``"fast"`` (default, :func:`~grasspixel.calibrate.fast.calibrate_fast`: a per-channel image
  surrogate verified by renders) or ``"ga"`` (the paper's PyGAD genetic algorithm,
  :func:`~grasspixel.calibrate.ga.calibrate_ga`).
- :mod:`~grasspixel.calibrate.joint`: one material for several viewpoints; held-out prediction.
- :mod:`~grasspixel.calibrate.twin`: synthetic twin measurements with a camera's perturbations.
"""

from __future__ import annotations

import sys
import types
from typing import Any, Callable, Sequence

from grasspixel.calibrate.fast import FastSettings, calibrate_fast
from grasspixel.calibrate.ga import PAPER_GA_SETTINGS, calibrate_ga
from grasspixel.calibrate.objective import (
    DEFAULT_LENGTHS_MM,
    DELTA_E_STOP,
    EPSILON,
    AnalyticSimulator,
    CalibrationTarget,
    Evaluator,
    MitsubaSimulator,
    SearchBox,
    fitness_eq3,
    make_evaluator_factory,
    paper_search_box,
)
from grasspixel.calibrate.result import CalibrationResult, viewpoint_label
from grasspixel.errors import InputError

__all__ = [
    "CALIBRATION_METHODS",
    "calibrate",
    "calibrate_fast",
    "calibrate_ga",
    "FastSettings",
    "PAPER_GA_SETTINGS",
    "DEFAULT_LENGTHS_MM",
    "DELTA_E_STOP",
    "EPSILON",
    "AnalyticSimulator",
    "MitsubaSimulator",
    "CalibrationTarget",
    "Evaluator",
    "SearchBox",
    "fitness_eq3",
    "make_evaluator_factory",
    "paper_search_box",
    "CalibrationResult",
    "viewpoint_label",
]

#: Calibration methods by name.
CALIBRATION_METHODS: dict[str, Callable[..., CalibrationResult]] = {
    "fast": calibrate_fast,
    "ga": calibrate_ga,
}


def calibrate(
    target: Evaluator | Sequence[Evaluator] | CalibrationTarget | Sequence[CalibrationTarget],
    method: str = "fast",
    evaluator_factory: Callable[[CalibrationTarget], Evaluator] | None = None,
    **options: Any,
) -> CalibrationResult:
    """Find M_Y, M_G for one viewpoint, or one pair for several (joint), with ``method``.

    Parameters
    ----------
    target
        Evaluator(s), or calibration target(s) turned into evaluators by ``evaluator_factory``
        (default: :func:`make_evaluator_factory` with its defaults: the Mitsuba renderer).
    method
        ``"fast"`` (default) or ``"ga"``.
    **options
        Passed to the method (``box``, ``delta_e_stop``, ``progress``, ``settings`` for fast,
        GA overrides such as ``num_generations`` for ga).

    Returns
    -------
    CalibrationResult

    Examples
    --------
    >>> from grasspixel.calibrate.twin import make_twin_target
    >>> target = make_twin_target(AnalyticSimulator(), (1.2, 0.8, 0.3), (0.3, 1.3, 0.2), [0.0, 7.5, 15.0])
    >>> result = calibrate(Evaluator(AnalyticSimulator(), target))
    >>> result.method, result.criterion_met, result.max_delta_e < 1.0, result.renders <= 30
    ('fast', True, True, True)
    """
    if method not in CALIBRATION_METHODS:
        raise InputError(f"method: unknown calibration method {method!r}; allowed: {', '.join(CALIBRATION_METHODS)}")
    items = [target] if isinstance(target, (Evaluator, CalibrationTarget)) else list(target)
    if not items:
        raise InputError("target: give at least one viewpoint to calibrate")
    evaluators = []
    for item in items:
        if isinstance(item, Evaluator):
            evaluators.append(item)
        elif isinstance(item, CalibrationTarget):
            factory = evaluator_factory or make_evaluator_factory()
            evaluators.append(factory(item))
        else:
            raise InputError(f"target: expected an Evaluator or a CalibrationTarget, got {type(item).__name__}")
    return CALIBRATION_METHODS[method](evaluators, **options)


class _CallablePackage(types.ModuleType):
    """This package, callable: ``grasspixel.calibrate(...)`` is :func:`calibrate` (the public API)."""

    def __call__(self, *args: Any, **kwargs: Any) -> CalibrationResult:
        return calibrate(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
