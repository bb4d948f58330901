"""The result of a calibration and its ``calibration.json`` form (keys in ``docs/calibration.md``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from grasspixel.calibrate.objective import DELTA_E_STOP, Evaluator, length_key

__all__ = ["CalibrationResult", "viewpoint_label", "verified_delta_e"]


def viewpoint_label(environment: str, distance_m: float, angle_deg: float) -> str:
    """The label of a viewpoint in calibration.json (the results directory's image naming).

    Examples
    --------
    >>> viewpoint_label("iso3664", 1, 30)
    'iso3664_d1.00_t30.00'
    """
    return f"{environment}_d{float(distance_m):.2f}_t{float(angle_deg):.2f}"


@dataclass
class CalibrationResult:
    """A calibrated pair of scattering colors and the evidence for it.

    Attributes
    ----------
    method
        ``"fast"`` or ``"ga"``.
    settings
        Every setting that determined the run (operators, seeds, spp, ranges, ...).
    viewpoints
        One ``{"environment", "distance_m", "angle_deg"}`` per calibrated viewpoint.
    yellow, green
        The scattering colors ``[r, g, b]`` (M_Y, M_G).
    delta_e
        Per viewpoint label, a map from length (``"0.00"``) to the *verified* dE00 (rendered at
        the answer), at D and at every other measured length that was evaluated.
    max_delta_e
        Largest verified dE00 over the lengths D of every viewpoint.
    renders
        Distinct window renders the search asked for (its cost with a cold cache); renders of the
        other lengths for the report are counted in ``settings["report_renders"]``.
    wall_s
        Wall-clock seconds of the search.
    history
        Best-so-far per generation (GA) or iteration (fast).
    criterion_met
        Whether dE00 < 1.0 at every length of D (of every viewpoint).
    """

    method: str
    settings: dict[str, Any]
    viewpoints: list[dict[str, Any]]
    yellow: list[float]
    green: list[float]
    delta_e: dict[str, dict[str, float]]
    max_delta_e: float
    renders: int
    wall_s: float
    history: list[dict[str, Any]] = field(default_factory=list)
    criterion_met: bool = True
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_search(cls, method: str, settings: dict[str, Any], evaluators: Sequence[Any], solution: Sequence[float],
                    **fields: Any) -> "CalibrationResult":
        """A result of a search over ``evaluators`` ending at ``solution`` (M_Y then M_G).

        Adds the settings every method records (lengths D, simulators, correction method) and the
        viewpoints; ``fields`` are the remaining attributes (delta_e, max_delta_e, renders, ...).
        """
        settings = dict(settings)
        settings.setdefault("lengths_mm", [list(ev.target.lengths_mm) for ev in evaluators])
        settings["simulators"] = [ev.simulator.describe() for ev in evaluators]
        settings["correction_method"] = evaluators[0].correction_method
        viewpoints = [{"environment": ev.target.environment, "distance_m": ev.target.distance_m,
                       "angle_deg": ev.target.angle_deg} for ev in evaluators]
        return cls(method=method, settings=settings, viewpoints=viewpoints,
                   yellow=[float(v) for v in solution[:3]], green=[float(v) for v in solution[3:6]], **fields)

    def to_dict(self) -> dict[str, Any]:
        """The calibration.json object (the keys of ``docs/calibration.md``, then ``criterion_met`` and extras)."""
        data = {
            "method": self.method,
            "settings": self.settings,
            "viewpoints": self.viewpoints,
            "yellow": [float(v) for v in self.yellow],
            "green": [float(v) for v in self.green],
            "delta_e": self.delta_e,
            "max_delta_e": float(self.max_delta_e),
            "renders": int(self.renders),
            "wall_s": float(self.wall_s),
            "history": self.history,
            "criterion_met": bool(self.criterion_met),
        }
        data.update(self.extra)
        return data

    def summary(self) -> str:
        """A few readable lines."""
        lines = [
            f"method {self.method}: yellow {_rgb(self.yellow)}, green {_rgb(self.green)}",
            f"  max dE00 over D {self.max_delta_e:.3f} ({'met' if self.criterion_met else 'NOT met'}: "
            f"< {self.settings.get('delta_e_stop', DELTA_E_STOP):g}), {self.renders} renders, {self.wall_s:.1f} s",
        ]
        for label, values in self.delta_e.items():
            worst = max(values.values()) if values else float("nan")
            lines.append(f"  {label}: " + ", ".join(f"{k} mm {v:.2f}" for k, v in list(values.items())[:4])
                         + (f", ... (max {worst:.2f} over {len(values)} lengths)" if len(values) > 4 else ""))
        return "\n".join(lines)


def _rgb(values: Sequence[float]) -> str:
    return "(" + ", ".join(f"{float(v):.4f}" for v in values) + ")"


def verified_delta_e(evaluators: Sequence[Evaluator], yellow: Sequence[float], green: Sequence[float],
                     all_lengths: bool = True) -> tuple[dict[str, dict[str, float]], float, int]:
    """Render at the answer and measure dE00 at D and (optionally) every other measured length.

    Returns
    -------
    (delta_e per viewpoint label, max dE00 over D, renders of lengths outside D)
    """
    table: dict[str, dict[str, float]] = {}
    worst = 0.0
    extra = 0
    for ev in evaluators:
        target = ev.target
        label = viewpoint_label(target.environment, target.distance_m, target.angle_deg)
        worst = max(worst, float(np.max(ev.delta_e(yellow, green, target.lengths_mm))))
        lengths = list(target.series.lengths_mm) if all_lengths else list(target.lengths_mm)
        before = ev.renders
        values = ev.delta_e(yellow, green, lengths)
        extra += ev.renders - before
        table[label] = {length_key(length): round(float(value), 6) for length, value in zip(lengths, values)}
    return table, worst, extra
