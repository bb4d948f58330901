"""How far to trust a mapping: the values the paper never gave, and what they do to the level lengths.

- :mod:`.parameters`: the registry (:data:`PARAMETERS`) of every value the project chose or fitted
  where the paper is silent, with its nominal value (read from the code that uses it), plausible
  range, reason and how to apply a value to a :class:`Configuration`; :func:`parameter_range`
  validates a study's range; :func:`uncertainty_markdown` writes ``docs/uncertainty.md``.
- :mod:`.study`: the global sensitivity study (SALib: Morris screening, then Sobol indices on the
  few parameters that matter) of the level lengths and dE00(0, 15 mm), and the bands.
- :mod:`.simulators`: the simulator interface, the render simulator (the public sweep of the
  uncalibrated twin, with its render cache), the calibrating one (the spectral reference
  photographed, the twin calibrated to it, then swept: what the spectral reference's parameters
  need) and the closed-form stand-in whose indices are known analytically (the tests').

Nothing here is imported at ``import grasspixel.uncertainty`` beyond this list of names: the stage
is loaded by the ``sensitivity`` command only when it runs.
"""

from __future__ import annotations

__all__ = [
    "PARAMETERS",
    "Parameter",
    "ParameterRange",
    "Configuration",
    "get_parameter",
    "parameter_range",
    "default_ranges",
    "uncertainty_markdown",
    "StudySettings",
    "ViewpointStudy",
    "run_study",
    "study_plan",
]

_WHERE = {
    "PARAMETERS": "parameters", "Parameter": "parameters", "ParameterRange": "parameters",
    "Configuration": "parameters", "get_parameter": "parameters", "parameter_range": "parameters",
    "default_ranges": "parameters", "uncertainty_markdown": "parameters",
    "StudySettings": "study", "ViewpointStudy": "study", "run_study": "study", "study_plan": "study",
}


def __getattr__(name: str):
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(f"grasspixel.uncertainty.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'grasspixel.uncertainty' has no attribute {name!r}")
