"""The report stage: figures and the self-contained HTML report of a results directory.

The most downstream stage: it reads a results directory (:mod:`grasspixel.report.load`), draws the
paper's Section 5 figures (:mod:`grasspixel.report.figures`) and writes ``report.html``
(:mod:`grasspixel.report.html`). Nothing in the package imports it.

- :func:`build_report`: rebuild ``figures/`` and ``report.html``; used by ``grasspixel report DIR``.
- :func:`load_results`: the files of a results directory as one :class:`Results`.
- :func:`tolerance_section`: the section of a dE00 tolerance surface with a plane, as computed.
- :func:`levels_achievable`: the largest feasible number of colour-scale levels of a series.
"""

from grasspixel.report.figures import (
    AB_PLANE,
    MAX_LEVELS,
    FigureSet,
    RenderedFigure,
    build_figures,
    levels_achievable,
    segment_plane_basis,
    tolerance_section,
    viewpoint_map_rows,
)
from grasspixel.report.html import SYNTHETIC_NOTICE, build_report, render_html, table4_rows
from grasspixel.report.load import Results, image_path, load_results

__all__ = [
    "AB_PLANE",
    "MAX_LEVELS",
    "FigureSet",
    "RenderedFigure",
    "Results",
    "SYNTHETIC_NOTICE",
    "build_figures",
    "build_report",
    "image_path",
    "levels_achievable",
    "load_results",
    "render_html",
    "segment_plane_basis",
    "table4_rows",
    "tolerance_section",
    "viewpoint_map_rows",
]
