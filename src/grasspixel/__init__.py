"""grasspixel: a physically rendered, calibrated digital twin of an artificial grass pixel.

The package follows the data flow of the paper (see ``docs/architecture.md``): ``color`` ->
``pixel`` -> ``scene`` -> ``render`` -> ``measure`` -> ``calibrate`` / ``mapping`` ->
``experiment`` -> ``report``. Each stage imports only the stages upstream of it.

The public API (``docs/api.md``) is reachable from the root, one name per stage, and imported only
when first used, so that ``import grasspixel`` stays cheap (no numpy, no Mitsuba):

- :func:`delta_e`: CIEDE2000 (and CIE 1976) colour differences (:mod:`grasspixel.color`);
- :class:`LabSeries`, :class:`ChartMeasurement` and the table readers and writers
  (:mod:`grasspixel.tables`);
- :func:`sweep`: render and measure one viewpoint over the green lengths (Section 4.2);
- :func:`calibrate`: fit the scattering colours M_Y, M_G (Section 4.3; ``grasspixel.calibrate`` is
  the calibration package, and calling it calls its :func:`~grasspixel.calibrate.calibrate`);
- :func:`color_scale_mapping`, :func:`compare_series`, :func:`compare_mappings`: Eq. 4, Table 3 and
  Section 5.3.2; :func:`linear_control_lut`: the N-bit linear control table of a display (issue 26);
- :func:`render_display`: a display of M x N pixels showing images, rendered and measured pixel by
  pixel (:mod:`grasspixel.display`, issue 26);
- :func:`run_experiment`: the whole Section 5 for an experiment (:mod:`grasspixel.experiment`).

Examples
--------
>>> import grasspixel
>>> float(grasspixel.delta_e([50.0, 0.0, 0.0], [55.0, 0.0, 0.0])) > 4.0
True
"""

from __future__ import annotations

import importlib
from typing import Any

from grasspixel.errors import GrassPixelError

__version__ = "0.1.0"

#: Public name -> (module, attribute). ``calibrate`` is the (callable) calibration package itself.
_PUBLIC: dict[str, tuple[str, str | None]] = {
    # color
    "delta_e": ("grasspixel.color.difference", "delta_e"),
    "delta_e00": ("grasspixel.color.difference", "delta_e00"),
    # tables
    "LabSeries": ("grasspixel.tables", "LabSeries"),
    "ChartMeasurement": ("grasspixel.tables", "ChartMeasurement"),
    "read_lab_table": ("grasspixel.tables", "read_lab_table"),
    "write_lab_table": ("grasspixel.tables", "write_lab_table"),
    "read_chart_table": ("grasspixel.tables", "read_chart_table"),
    "write_chart_table": ("grasspixel.tables", "write_chart_table"),
    # pixel, scene
    "GrassPixelDesign": ("grasspixel.pixel.design", "GrassPixelDesign"),
    "GrassMaterials": ("grasspixel.scene.materials", "GrassMaterials"),
    "Viewpoint": ("grasspixel.scene.camera", "Viewpoint"),
    # measure
    "sweep": ("grasspixel.measure.sweep", "sweep"),
    "SweepResult": ("grasspixel.measure.sweep", "SweepResult"),
    # calibrate
    "calibrate": ("grasspixel.calibrate", None),
    "calibrate_joint": ("grasspixel.calibrate.joint", "calibrate_joint"),
    "CalibrationTarget": ("grasspixel.calibrate.objective", "CalibrationTarget"),
    "Evaluator": ("grasspixel.calibrate.objective", "Evaluator"),
    "CalibrationResult": ("grasspixel.calibrate.result", "CalibrationResult"),
    # mapping
    "color_scale_mapping": ("grasspixel.mapping.scale", "color_scale_mapping"),
    "ColorScaleMapping": ("grasspixel.mapping.scale", "ColorScaleMapping"),
    "linear_control_lut": ("grasspixel.mapping.lut", "linear_control_lut"),
    "LinearControlLut": ("grasspixel.mapping.lut", "LinearControlLut"),
    "compare_series": ("grasspixel.mapping.compare", "compare_series"),
    "compare_mappings": ("grasspixel.mapping.compare", "compare_mappings"),
    "SeriesComparison": ("grasspixel.mapping.compare", "SeriesComparison"),
    "MappingComparison": ("grasspixel.mapping.compare", "MappingComparison"),
    # display
    "render_display": ("grasspixel.display.render", "render_display"),
    "DisplaySpec": ("grasspixel.display.render", "DisplaySpec"),
    # experiment
    "run_experiment": ("grasspixel.experiment.runner", "run_experiment"),
    "RunSummary": ("grasspixel.experiment.records", "RunSummary"),
    "ExperimentConfig": ("grasspixel.experiment.config", "ExperimentConfig"),
    "load_experiment": ("grasspixel.experiment.config", "load_experiment"),
    "parse_experiment": ("grasspixel.experiment.config", "parse_experiment"),
}

__all__ = ["GrassPixelError", "__version__", *_PUBLIC]


def __getattr__(name: str) -> Any:
    """Import a public name on first use (PEP 562)."""
    try:
        module_name, attribute = _PUBLIC[name]
    except KeyError:
        raise AttributeError(f"module 'grasspixel' has no attribute {name!r}") from None
    module = importlib.import_module(module_name)
    value = module if attribute is None else getattr(module, attribute)
    if attribute is not None:
        globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC))
