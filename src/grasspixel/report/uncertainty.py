"""Figures of the sensitivity study (issue 24): a tornado chart and a band chart per viewpoint.

Both are drawn from the study's tables (:class:`grasspixel.tables.SensitivityRow`,
:class:`grasspixel.tables.BandRow`), so the report stage needs nothing of the uncertainty stage and
the figures can be redrawn from ``sensitivity.csv`` and ``bands.csv`` alone; they are rendered like
every report figure (:func:`grasspixel.report.figures.render_figure`: deterministic PNG and SVG).

- :func:`figure_tornado`: the Morris ``mu*`` of every parameter on each level's length (mm over the
  parameter's whole range), the largest at the top.
- :func:`figure_bands`: each level's chosen length at the nominal values and its band (the 5 - 95 %
  range over the study's simulations), with Table 4's real lists where the viewpoint is Table 4's.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from grasspixel.report.figures import RenderedFigure, figure_label, level_color, new_figure, slug, render_figure
from grasspixel.tables import BandRow, SensitivityRow

__all__ = ["figure_tornado", "figure_bands", "TORNADO_MAX_PARAMETERS"]

#: The tornado shows at most this many parameters (the largest effects).
TORNADO_MAX_PARAMETERS = 16


def _level_outputs(names: Sequence[str]) -> list[str]:
    return sorted({n for n in names if n.startswith("level_")}, key=lambda n: int(n.split("_")[1]))


def figure_tornado(key: tuple[str, float, float], rows: Sequence[SensitivityRow]) -> RenderedFigure:
    """The tornado chart of one viewpoint from its ``sensitivity.csv`` rows."""
    mine = [r for r in rows if r.key == key and r.method == "morris" and r.statistic == "mu_star"
            and r.value is not None]
    outputs = _level_outputs([r.output for r in mine])
    parameters = list(dict.fromkeys(r.parameter for r in mine))
    effect = np.zeros((len(parameters), len(outputs)))
    for r in mine:
        if r.output in outputs:
            effect[parameters.index(r.parameter), outputs.index(r.output)] = r.value
    order = np.argsort(-effect.max(axis=1, initial=0.0), kind="stable")[:TORNADO_MAX_PARAMETERS][::-1]
    fig = new_figure(6.2, 1.3 + 0.28 * max(len(order), 1))
    ax = fig.add_subplot()
    height = 0.8 / max(len(outputs), 1)
    for j, output in enumerate(outputs):
        level = int(output.split("_")[1])
        ax.barh(np.arange(len(order)) + (j - (len(outputs) - 1) / 2) * height, effect[order, j], height=height,
                color=level_color(level, len(outputs) + 2), label=f"level {level}")
    ax.set_yticks(np.arange(len(order)), [parameters[i] for i in order])
    ax.set_xlabel("Morris mu* (mm over the parameter's range)")
    ax.set_title(f"What moves the level lengths\n{figure_label(key)}")
    if outputs:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    png, svg = render_figure(fig)
    return RenderedFigure(f"tornado_{slug(key)}", f"Tornado, {figure_label(key)}",
                          "Mean absolute change of each level's chosen length when a parameter moves across its "
                          "plausible range (Morris mu*).", png, svg)


def figure_bands(key: tuple[str, float, float], rows: Sequence[BandRow],
                 real_lists_mm: dict[int, Sequence[float]] | None = None) -> RenderedFigure:
    """The band chart of one viewpoint from its ``bands.csv`` rows; ``real_lists_mm`` (level -> the
    real lengths, e.g. Table 4's) are drawn beside the bands when given."""
    mine = {r.output: r for r in rows if r.key == key}
    outputs = _level_outputs(mine)
    fig = new_figure(6.2, 1.5 + 0.55 * max(len(outputs), 1))
    ax = fig.add_subplot()
    for j, output in enumerate(outputs):
        r, level = mine[output], int(output.split("_")[1])
        color = level_color(level, len(outputs) + 2)
        ax.plot([r.low, r.high], [j, j], color=color, linewidth=6, solid_capstyle="butt", alpha=0.6)
        ax.plot([r.nominal], [j], "o", color="black", markersize=4)
        ax.annotate(f"{r.nominal:g} mm, {r.low:g} - {r.high:g}", (0.5 * (r.low + r.high), j), xytext=(0, 7),
                    textcoords="offset points", ha="center")
        if real_lists_mm and level in real_lists_mm:
            ax.plot(real_lists_mm[level], [j - 0.22] * len(real_lists_mm[level]), "|", color="#1f4fbf",
                    markersize=8, label="real lists" if j == 0 else None)
    ax.set_yticks(np.arange(len(outputs)), [f"level {o.split('_')[1]}" for o in outputs])
    ax.set_xlim(0.0, 15.0)
    ax.set_ylim(-0.7, len(outputs) - 0.3)
    ax.set_xlabel("green-grass length (mm)")
    ax.grid(axis="x", alpha=0.3)
    delta = mine.get("delta_e_ends")
    extra = f"; dE00(0, 15 mm) {delta.nominal:.1f} ({delta.low:.1f} - {delta.high:.1f})" if delta else ""
    percent = next(iter(mine.values()), None)
    span = f"{percent.percentile_low:g} - {percent.percentile_high:g} %" if percent else ""
    ax.set_title(f"Level lengths and their {span} bands\n{figure_label(key)}{extra}")
    if real_lists_mm:
        ax.legend(loc="lower left")
    png, svg = render_figure(fig)
    return RenderedFigure(f"bands_{slug(key)}", f"Bands, {figure_label(key)}",
                          "Each level's chosen length at the nominal values (dot) and its band over the plausible "
                          "designs and rooms.", png, svg)
