"""The HTML report: one self-contained file that a person who did not run the experiment can read.

:func:`build_report` reads a results directory (:func:`~grasspixel.report.load.load_results`),
draws every figure in memory (:func:`~grasspixel.report.figures.build_figures`), composes
``report.html`` (:func:`render_html`) and only then writes ``figures/*.png``, ``figures/*.svg``
and ``report.html``, each atomically, so that a directory that cannot be reported on is left
untouched.

The page has no scripts, no external style sheets, fonts or images: figures are embedded as base64
PNG (their SVG versions are written beside it, in ``figures/``), the CSS is inline, and every string
that comes from the files (environment names, settings, problems) is HTML-escaped.

Sections, in order: the run (mode, synthetic-reference notice), Table 3 (CG vs reference dE00 per
viewpoint), Fig. 8 (L*a*b* series), the colour-scale mapping (Table 4 per viewpoint, Fig. 10a,
Fig. 10b/c), the viewpoint map, the calibration summary, the chart check and the settings.

References
----------
Section 5 of the paper (Tanaka et al., ``docs/index.md``) (Tables 3 and 4, Figs. 8 and 10).
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
from pathlib import Path
from typing import Any, Callable, Iterable
from urllib.parse import quote

import numpy as np

from grasspixel.color import delta_e00
from grasspixel.fileio import write_text
from grasspixel.report.figures import (
    MAX_LEVELS,
    PAPER_LEVELS,
    FigureSet,
    RenderedFigure,
    safe_name,
    slug,
    build_figures,
    table4_drawn,
    write_figure,
)
from grasspixel.report.load import Key, Results, experiment_name, load_results, viewpoint_label
from grasspixel.tables import CHART_CHECK_LIMIT_DELTA_E
from grasspixel.tables import level_band

__all__ = ["build_report", "render_html", "table4_rows", "CHART_CHECK_LIMIT", "SYNTHETIC_NOTICE"]

#: The chart check's pass mark (Section 5.1.2): mean dE00 of the 24 patches below 3.0, the one
#: defined in :mod:`grasspixel.tables`.
CHART_CHECK_LIMIT = CHART_CHECK_LIMIT_DELTA_E
#: What every output of a run on a synthetic reference says (docs/experiment.md).
SYNTHETIC_NOTICE = "synthetic reference, not real measurements"

_CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 0 auto; max-width: 1180px;
       padding: 0 1.2em 3em; color: #1b1b1b; line-height: 1.45; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 2px solid #ccc; padding-bottom: 0.15em; margin-top: 2em; }
h3 { margin-bottom: 0.3em; }
p.explain { color: #333; max-width: 62em; }
.notice { border: 3px solid #b00020; background: #fde7ea; color: #7a0015; font-size: 1.3em; font-weight: bold;
          padding: 0.6em 1em; margin: 1em 0; }
.note { background: #f3f3f3; border-left: 4px solid #999; padding: 0.4em 0.8em; margin: 0.6em 0; }
table { border-collapse: collapse; margin: 0.6em 0 1.2em; font-size: 0.92em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; vertical-align: top; }
th { background: #eef1f6; } td.text, th.text { text-align: left; }
td.bad { background: #fbd5d5; font-weight: bold; } td.good { background: #e2f5e2; }
span.choice { color: #c00000; font-weight: bold; } span.inreal { text-decoration: underline; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; max-width: 62em; }
pre { background: #f7f7f7; border: 1px solid #ddd; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
nav ul { columns: 2; } .small { font-size: 0.85em; color: #555; }
"""


def _e(value: Any) -> str:
    """HTML-escape any value shown on the page."""
    return html.escape(str(value), quote=True)


def _fmt(value: float | None, digits: int = 2) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}f}"


def _lengths(values: Iterable[float], choice: float | None = None, underline: Iterable[float] = ()) -> str:
    """A list of lengths, the choice in red and those in ``underline`` underlined (as Table 4)."""
    underline = [float(u) for u in underline]
    parts = []
    for value in values:
        text = _e(f"{float(value):.2f}")
        if any(abs(float(value) - u) <= 1e-6 for u in underline):
            text = f'<span class="inreal">{text}</span>'
        if choice is not None and abs(float(value) - float(choice)) <= 1e-6:
            text = f'<span class="choice">{text}</span>'
        parts.append(text)
    return ", ".join(parts) if parts else "<em>none</em>"


def _notes(results: Results, figures: FigureSet | None, section: str) -> str:
    texts = list(results.notes.get(section, []))
    if figures is not None:
        texts += figures.notes.get(section, [])
    return "".join(f'<p class="note">{_e(t)}</p>' for t in texts)


def _figure_html(figure: RenderedFigure) -> str:
    """A figure: the PNG embedded, the caption, and a link to its SVG beside the report (relative,
    so it works wherever the results directory is moved)."""
    data = base64.b64encode(figure.png).decode("ascii")
    svg = f"figures/{quote(figure.name)}.svg"
    return (
        f'<figure id="{_e(figure.name)}"><img alt="{_e(figure.title)}" src="data:image/png;base64,{data}">'
        f"<figcaption><b>{_e(figure.title)}.</b> {_e(figure.caption)} "
        f'<span class="small">(Vector version: <a href="{_e(svg)}">{_e(svg)}</a>.)</span></figcaption></figure>'
    )


def _grid(keys: Iterable[Key], environment: str) -> tuple[list[float], list[float]]:
    keys = [k for k in keys if k[0] == environment]
    return sorted({k[1] for k in keys}), sorted({k[2] for k in keys})


# --------------------------------------------------------------------------------------------------
# Sections


def _section_header(results: Results) -> str:
    manifest = results.manifest
    title = "grasspixel report"
    name = experiment_name(manifest)
    parts = [f"<h1>{_e(title)}{': ' + _e(name) if name else ''}</h1>"]
    if results.synthetic_reference:
        notice = manifest.get("notice") or SYNTHETIC_NOTICE
        text = str(notice) if SYNTHETIC_NOTICE in str(notice).lower() else f"{SYNTHETIC_NOTICE}: {notice}"
        how = ("simulated photographs (spectral light transport, LED and chart spectra, a camera's sensitivities, "
               "sensor noise and raw development; see reference/session.toml)"
               if _reference_record(manifest).get("kind") == "spectral"
               else "the simulator's own renders (hidden materials, camera perturbations and noise)")
        parts.append(
            f'<div class="notice">&#9888; {_e(text[0].upper() + text[1:])}. The "reference" series in this report '
            f"were made by {_e(how)}; they show how the method behaves, not how a real grass pixel looks.</div>"
        )
    mode = results.mode
    mode_text = {
        "calibrated": "Calibrated: the materials of the digital twin were fitted to reference measurements, "
                      "and the CG results are compared with those measurements.",
        "prediction": "Prediction: no reference measurements were given; renders were corrected to the "
                      "chart's datasheet values and the CG colour-scale mapping is the result.",
    }.get(mode, "")
    rows = [
        ("Mode", f"<b>{_e(mode)}</b>. {_e(mode_text)}"),
        ("Reference", _e(_reference_description(results))),
        # the folder's name only: the page is the same whatever path named the directory
        ("Results directory", _e(Path(results.directory).resolve().name)),
        ("Environments", _e(", ".join(results.environments) or "none")),
        ("Viewpoints", _e(len(results.keys))),
        ("Colour scale", _e(f"{results.levels} levels, tolerance dE00 {results.tolerance:g}")),
        ("Started / finished", _e(f"{manifest.get('started', '-')} / {manifest.get('finished', '-')}")),
        ("Renders / cache hits", _e(f"{manifest.get('renders', '-')} / {manifest.get('cache_hits', '-')}")),
    ]
    parts.append("<table>" + "".join(f'<tr><th class="text">{k}</th><td class="text">{v}</td></tr>' for k, v in rows)
                 + "</table>")
    parts.append(
        '<p class="explain">This report was rebuilt from the files of the results directory. It follows Section 5 '
        "of the paper: how close the rendered (CG) grass pixel is to the reference one (Table 3, Fig. 8), which "
        "green-grass lengths show each level of a perceptually even colour scale (Table 4, Fig. 10), and where "
        "from a viewer can see how many levels (viewpoint map). Colour differences are CIEDE2000 (dE00); "
        "3.0 is the CGATS tolerance for commercial print that the paper uses.</p>"
    )
    return "\n".join(parts)


def _nav(results: Results, figures: FigureSet, audience: bool = False) -> str:
    """The table of contents: the sections, then per environment and per viewpoint a link to each
    of its tables and figures that the page has."""
    items = [("table3", "Table 3: CG vs reference"), ("fig8", "Fig. 8: L*a*b* series"),
             ("mapping", "Colour-scale mapping (Table 4, Fig. 10)"), ("viewpoints", "Viewpoint map"),
             ("shape", "Colour change over length"), ("calibration", "Calibration"), ("chart", "Chart check"),
             ("noise", "Noise and bias"), ("settings", "Settings")]
    if audience:  # only a run with [display] has the section
        items.insert(4, ("audience", "One setting for an audience"))
    if results.bands or results.next_measurements is not None:  # only a run given a study's bands has it
        items.insert(3, ("next", "What to photograph next"))
    if results.display is not None:  # only a results directory with a display rendered into it
        items.insert(items.index(("shape", "Colour change over length")), ("display", "The display"))
    sections = "<nav><ul>" + "".join(f'<li><a href="#{a}">{_e(t)}</a></li>' for a, t in items) + "</ul></nav>"
    # the anchors the page has: every figure, each Table 4 heading and each chart check row
    anchors = {f.name for f in figures.all()}
    anchors |= {f"table4_{slug(k)}" for k in results.keys if table4_rows(results, k)}
    anchors |= {f"chart_{slug(k)}" for k in results.chart_check}

    def links(candidates: Iterable[tuple[str, str]]) -> str:
        found = [f'<a href="#{_e(anchor)}">{_e(text)}</a>' for anchor, text in candidates if anchor in anchors]
        return ", ".join(found) or "-"

    rows = []
    for environment in results.environments:
        room = safe_name(environment)
        rows.append(f'<tr><th class="text" colspan="2">{_e(environment)}: '
                    + links(((f"fig8_{room}", "Fig. 8"), (f"viewpoint_map_{room}", "viewpoint map"),
                             (f"shape_{room}", "colour change over length"))) + "</th></tr>")
        for key in (k for k in results.keys if k[0] == environment):
            stem = slug(key)
            found = [(f"table4_{stem}", "Table 4"), (f"fig10a_{stem}", "Fig. 10a"),
                     (f"fig10bc_{stem}", "Fig. 10b/c"), (f"chart_{stem}", "chart check")]
            rows.append(f'<tr><td class="text">d = {_e(f"{key[1]:g}")} m, theta = {_e(f"{key[2]:g}")} deg</td>'
                        f'<td class="text">{links(found)}</td></tr>')
    if not rows:
        return sections
    return sections + ('<details open><summary>Per viewpoint</summary><table class="toc">' + "".join(rows)
                       + "</table></details>")


#: The paper's Table 3 (real photographs vs its Redshift twin): {(environment, d_m, theta_deg): (mean, max)} dE00.
PAPER_TABLE3: dict[tuple[str, float, float], tuple[float, float]] = {
    (env, d, a): values
    for env, rows in (
        ("iso3664", {0.0: ((0.93, 1.26), (1.33, 2.01), (1.07, 1.67)), 30.0: ((0.74, 1.23), (0.96, 1.40), (1.39, 1.94)),
                     60.0: ((1.40, 1.73), (1.18, 1.95), (1.26, 2.11)), 90.0: ((2.06, 2.46), (1.95, 2.41), (1.59, 2.26))}),
        ("classroom", {0.0: ((1.22, 1.57), (1.44, 2.88), (1.34, 2.22)), 30.0: ((1.28, 2.03), (0.97, 1.81), (1.75, 2.66)),
                       60.0: ((1.32, 1.93), (1.17, 2.42), (1.24, 2.68)), 90.0: ((2.11, 2.35), (1.07, 1.59), (1.11, 1.57))}),
    )
    for a, cells in rows.items()
    for d, values in zip((1.0, 2.0, 3.0), cells)
}


def _paper_table3_html() -> str:
    """The paper's Table 3 in the layout of ours, for side-by-side reading."""
    distances, angles = (1.0, 2.0, 3.0), (0.0, 30.0, 60.0, 90.0)
    environments = ("iso3664", "classroom")
    head1 = '<tr><th class="text" colspan="2"></th>' + "".join(
        f'<th colspan="3">{_e(e)}</th>' for e in environments) + "</tr>"
    head2 = '<tr><th class="text">angle [deg]</th><th class="text"></th>' + "".join(
        f"<th>{d:g} m</th>" for _ in environments for d in distances) + "</tr>"
    body = []
    for angle in angles:
        for i, label in enumerate(("ave.", "max.")):
            cells = "".join(f"<td>{_fmt(PAPER_TABLE3[(e, d, angle)][i])}</td>" for e in environments for d in distances)
            first = f'<th class="text" rowspan="2">{angle:g}</th>' if i == 0 else ""
            body.append(f'<tr>{first}<th class="text">{label}</th>{cells}</tr>')
    return ('<h3>The paper\'s Table 3 (real photographs against its twin), beside ours</h3>'
            f"<table>{head1}{head2}{''.join(body)}</table>")


def _section_table3(results: Results) -> str:
    parts = ['<h2 id="table3">Table 3: colour difference between CG and reference</h2>',
             '<p class="explain">For each camera position, the dE00 between the CG and the reference L*a*b* of '
             "the grass pixel at every green-grass length, summarised by its mean (ave.) and maximum (max.). "
             "Rows: camera angle theta; columns: distance d, grouped by environment, as in the paper's Table 3. "
             f"Cells at or above {results.tolerance:g} (the run's colour tolerance) are marked red. The paper reports means "
             "0.74 to 2.11 and maxima up to 2.88.</p>"]
    parts.append(_notes(results, None, "table3"))
    if not results.table3:
        parts.append('<p class="note">No comparison with reference measurements in this run '
                     f"({_e(results.mode)} mode, no comparison.json or lab_real.csv): there is no Table 3.</p>")
        return "\n".join(parts)
    environments = [e for e in results.environments if any(k[0] == e for k in results.table3)]
    environments += [e for e in dict.fromkeys(k[0] for k in results.table3) if e not in environments]
    grids = {e: _grid(results.table3, e) for e in environments}
    angles = sorted({a for e in environments for a in grids[e][1]})
    head1 = '<tr><th class="text" colspan="2"></th>' + "".join(
        f'<th colspan="{len(grids[e][0])}">{_e(e)}</th>' for e in environments) + "</tr>"
    head2 = '<tr><th class="text">angle [deg]</th><th class="text"></th>' + "".join(
        f"<th>{_e(f'{d:g}')} m</th>" for e in environments for d in grids[e][0]) + "</tr>"
    body = []
    for angle in angles:
        for i, (label, attr) in enumerate((("ave.", "mean_delta_e"), ("max.", "max_delta_e"))):
            cells = []
            for e in environments:
                for d in grids[e][0]:
                    row = results.table3.get((e, d, angle))
                    value = None if row is None else getattr(row, attr)
                    bad = value is not None and value >= results.tolerance
                    cls = ' class="bad"' if bad else ""
                    cells.append(f"<td{cls}>{_fmt(value)}</td>")
            first = f'<th class="text" rowspan="2">{_e(f"{angle:g}")}</th>' if i == 0 else ""
            body.append(f'<tr>{first}<th class="text">{label}</th>{"".join(cells)}</tr>')
    parts.append(f"<table>{head1}{head2}{''.join(body)}</table>")
    worst = max(results.table3.values(), key=lambda r: r.max_delta_e)
    parts.append(f'<p class="explain">Largest maximum: {_fmt(worst.max_delta_e)} at {_e(viewpoint_label(worst.key))}. '
                 f"{'All maxima are below the tolerance.' if worst.max_delta_e < results.tolerance else f'Some maxima reach the tolerance: there the twin does not reproduce the reference within {results.tolerance:g}.'}</p>")
    compared = [(k, r) for k, r in results.table3.items() if (k[0], k[1], k[2]) in PAPER_TABLE3]
    if compared:
        line = "; ".join(f"{_e(viewpoint_label(k))}: ours {_fmt(r.mean_delta_e)} / {_fmt(r.max_delta_e)}, paper "
                         f"{_fmt(PAPER_TABLE3[k][0])} / {_fmt(PAPER_TABLE3[k][1])}" for k, r in compared)
        parts.append(f'<p class="explain">Mean / max dE00 beside the paper\'s at the same viewpoints: {line}.</p>')
    parts.append(_paper_table3_html())
    return "\n".join(parts)


def _section_fig8(results: Results, figures: FigureSet) -> str:
    if results.real:
        drawn = ("CG in red, reference in blue (the paper's Fig. 8). Similar shapes mean the twin reproduces "
                 "the transition of colours, not just its ends.")
    else:
        drawn = "the CG series in red (the paper's Fig. 8 without its real curve: this run has no reference)."
    parts = ['<h2 id="fig8">Fig. 8: L*a*b* of the grass pixel per green-grass length</h2>',
             '<p class="explain">How the colour of the pixel moves through L*a*b* as the green grass rises, '
             f"seen from each camera position: {_e(drawn)}</p>"]
    parts.append(_notes(results, figures, "series"))
    parts += [_figure_html(f) for f in figures.lab_3d] or ['<p class="note">No Lab series to plot.</p>']
    return "\n".join(parts)


def table4_rows(results: Results, key: Key) -> list[dict]:
    """Table 4-style rows of one viewpoint: per level, the CG and reference lists and the checks.

    Each row: ``level``, ``cg_lengths_mm``, ``real_lengths_mm`` (None without a reference mapping),
    ``cg_choice_mm``, ``in_real_list`` (None when unknown) and ``real_delta_e_at_cg`` (dE00 of the
    reference Lab at the CG choice to the reference Gn; None when unknown).
    """
    cg = results.mappings["cg"].get(key)
    real = results.mappings["real"].get(key)
    if cg is None and real is None:
        return []
    cg_details = sorted(cg["levels_detail"], key=lambda d: int(d["level"])) if cg else []
    real_details = sorted(real["levels_detail"], key=lambda d: int(d["level"])) if real else []
    real_series = results.real.get(key)
    rows = []
    for n in range(max(len(cg_details), len(real_details))):
        cg_d = cg_details[n] if n < len(cg_details) else None
        real_d = real_details[n] if n < len(real_details) else None
        choice = None if cg_d is None or cg_d.get("best_length_mm") is None else float(cg_d["best_length_mm"])
        in_real = delta = None
        if choice is not None and real_d is not None:
            in_real = any(abs(float(v) - choice) <= 1e-6 for v in real_d.get("lengths_mm", []))
            if real_series is not None:
                match = np.flatnonzero(np.abs(real_series.lengths_mm - choice) <= 1e-6)
                if match.size:
                    delta = float(delta_e00(real_series.labs[match[0]], np.asarray(real_d["reference_lab"], float)))
        rows.append({
            "level": n,
            "cg_lengths_mm": [float(v) for v in cg_d.get("lengths_mm", [])] if cg_d else [],
            "real_lengths_mm": None if real_d is None else [float(v) for v in real_d.get("lengths_mm", [])],
            "cg_choice_mm": choice,
            "in_real_list": in_real,
            "real_delta_e_at_cg": delta,
        })
    return rows


def _mapping_status(entry: dict | None, label: str) -> str:
    if entry is None:
        return ""
    if entry.get("feasible"):
        text = f"{label} mapping: feasible"
    else:
        problems = entry.get("problems") or []
        text = f"{label} mapping: impossible" + (": " + "; ".join(str(p) for p in problems) if problems else "")
    ends = entry.get("delta_e_ends")
    if isinstance(ends, (int, float)):
        text += f" (dE00 between G0 and G{int(entry.get('levels', 0)) - 1}: {ends:.2f})"
    return f"<li>{_e(text)}.</li>"


def _section_mapping(results: Results, figures: FigureSet) -> str:
    tol = results.tolerance
    parts = ['<h2 id="mapping">Colour-scale mapping (Table 4, Fig. 10)</h2>',
             f'<p class="explain">The colour-scale mapping (Section 5.3) puts {results.levels} reference colours '
             f"G0 ... G{results.levels - 1} on the straight L*a*b* segment from the colour at the shortest length to "
             "the colour at the longest, evenly spaced in dE00 (Eq. 4), and lists for each level the green-grass "
             f"lengths whose colour is within dE00 {tol:g} of it. The chosen length of a level is the listed one "
             "closest to its reference. A mapping is impossible when one reference lies within the tolerance of "
             "another or a level lists no length.</p>"
             '<p class="explain">In the tables, the length the CG mapping chose is <span class="choice">red</span>; '
             'a CG choice that also appears in the reference list is <span class="inreal">underlined</span> '
             "(as in the paper's Table 4). The column \"dE00 reference at CG choice to Gn\" gives the dE00 between "
             "the reference colour at the CG "
             f"choice and the reference Gn: at most {tol:g} means the CG choice shows the right level on the "
             "reference pixel.</p>"]
    if results.bands:
        parts.append('<p class="explain">The column "CG choice and its band over the plausible designs": the 5 - 95 % '
                     "range of the chosen length over the plausible values of what the paper did not give (a "
                     f"sensitivity study, {_e(results.bands_file.name)}; What to photograph next). A band wider than "
                     "two steps of the sweep is flagged (a red cell): that length hangs on a guess.</p>")
    parts.append(_notes(results, figures, "mapping"))
    figures_by_name = {f.name: f for f in figures.mapping + figures.strips}
    any_table = False
    for key in results.keys:
        rows = table4_rows(results, key)
        if not rows:
            continue
        any_table = True
        parts.append(f'<h3 id="table4_{_e(slug(key))}">{_e(viewpoint_label(key))}</h3>')
        status = _mapping_status(results.mappings["cg"].get(key), "CG") + \
            _mapping_status(results.mappings["real"].get(key), "Reference")
        parts.append(f"<ul>{status}</ul>")
        has_real = any(r["real_lengths_mm"] is not None for r in rows)
        bands = _band_cells(results, key, rows)
        head = ("<tr><th>level n</th><th class=\"text\">lengths in CG space [mm]</th>"
                + ("<th class=\"text\">lengths in reference space [mm]</th><th>CG choice in reference list</th>"
                   "<th>dE00 reference at CG choice to Gn</th>" if has_real else "")
                + ('<th class="text">CG choice and its band over the plausible designs</th>' if bands else "")
                + "</tr>")
        body = []
        for r, band in zip(rows, bands or [None] * len(rows)):
            cells = [f"<td>{r['level']}</td>", f'<td class="text">{_lengths(r["cg_lengths_mm"], r["cg_choice_mm"])}</td>']
            if has_real:
                real_text = "-" if r["real_lengths_mm"] is None else _lengths(r["real_lengths_mm"], None,
                                                                              [r["cg_choice_mm"]] if r["in_real_list"] else [])
                yes_no = {True: "yes", False: "no", None: "-"}[r["in_real_list"]]
                cls = {True: "good", False: "bad", None: ""}[r["in_real_list"]]
                delta = r["real_delta_e_at_cg"]
                dcls = "" if delta is None else ("good" if delta <= tol else "bad")
                cells += [f'<td class="text">{real_text}</td>', f'<td class="{cls}">{yes_no}</td>',
                          f'<td class="{dcls}">{_fmt(delta)}</td>']
            cells += [band] if band is not None else []
            body.append(f"<tr>{''.join(cells)}</tr>")
        if results.bands and key not in results.bands:
            parts.append(f'<p class="note">No band for this viewpoint: {_e(results.bands_file.name)} has none '
                         "(the sensitivity study did not visit it).</p>")
        parts.append(f"<table>{head}{''.join(body)}</table>")
        for name in (f"fig10a_{slug(key)}", f"fig10bc_{slug(key)}"):
            if name in figures_by_name:
                parts.append(_figure_html(figures_by_name[name]))
    if not any_table:
        parts.append('<p class="note">No colour-scale mapping in this directory (no mapping.json and no Lab series).</p>')
    parts.append(_notes(results, figures, "strips"))
    if results.mappings["cg"] and not figures.strips:
        parts.append('<p class="note">No rendered images at the chosen lengths were found in images/, '
                     "so there are no image strips (Fig. 10b/c).</p>")
    return "\n".join(parts)


def level_bands(results: Results, key: Key) -> list[Any] | None:
    """The band of each level's CG choice at ``key`` (:class:`grasspixel.tables.LevelBand`, matched
    by :func:`grasspixel.tables.level_band`); None without a CG mapping or a band there."""
    entry = results.mappings["cg"].get(key)
    if entry is None or key not in results.bands:
        return None
    levels, lengths = int(entry["levels"]), [float(v) for v in entry["lengths_mm"]]
    return [level_band(n, levels, lengths, results.bands[key]) for n in range(levels)]


def _band_cells(results: Results, key: Key, rows: list[dict]) -> list[str] | None:
    """The band column of one viewpoint's mapping table: "9.75 mm, 9.00 - 10.50 over the plausible
    designs", flagged when wider than two steps."""
    bands = level_bands(results, key)
    if bands is None:
        return None
    cells = []
    for r, band in zip(rows, bands):
        choice = "-" if r["cg_choice_mm"] is None else f"{r['cg_choice_mm']:.2f} mm, "
        text = f"{choice}{band.low_mm:.2f} - {band.high_mm:.2f}"
        if band.wider_than_two_steps:
            cells.append(f'<td class="text bad">{_e(text)}: wider than two steps</td>')
        else:
            cells.append(f'<td class="text">{_e(text)}</td>')
    return cells


def _section_next(results: Results) -> str:
    """What to photograph next (issue 24): the parameters that dominate the bands and the photograph
    or measurement of a real pixel that would narrow each; empty without a sensitivity study."""
    if not results.bands and results.next_measurements is None:
        return ""
    parts = ['<section id="next"><h2>What to photograph next</h2>',
             '<p class="explain">The values the paper did not give that move the chosen lengths most (Morris mu*: '
             "the mean change of a level's chosen length when the value moves across its plausible range; Sobol "
             "ST: its share of the length's variance with its interactions), and the photograph or measurement of "
             "a real pixel that would narrow each (docs/uncertainty.md).</p>"]
    wide = [f"{viewpoint_label(key)}, level {n} ({band.low_mm:.2f} - {band.high_mm:.2f} mm)"
            for key in results.keys for n, band in enumerate(level_bands(results, key) or []) if band.wider_than_two_steps]
    if results.bands:
        parts.append(f"<p>Bands wider than two steps: {_e('; '.join(wide)) if wide else 'none'}.</p>")
    parts.append(_notes(results, None, "next"))
    if results.next_measurements == []:
        parts.append("<p>No value of the study moved a chosen length.</p>")
    if results.next_measurements:
        head = ('<tr><th>rank</th><th class="text">parameter</th><th class="text">what</th>'
                '<th>largest mu* on a level [mm]</th><th class="text">where</th><th>largest ST</th>'
                '<th class="text">what would narrow it</th></tr>')
        body = [f'<tr><td>{m.rank}</td><td class="text"><code>{_e(m.parameter)}</code></td>'
                f'<td class="text">{_e(m.what)}</td><td>{_fmt(m.largest_mu_star_mm)}</td>'
                f'<td class="text">{_e(viewpoint_label((m.environment, m.distance_m, m.angle_deg)))}, '
                f'{_e(m.output.replace("_mm", "").replace("_", " "))}</td><td>{_fmt(m.largest_total_index)}</td>'
                f'<td class="text">{_e(m.narrowed_by)}</td></tr>' for m in results.next_measurements]
        parts.append(f"<table>{head}{''.join(body)}</table>")
    return "\n".join(parts) + "</section>"


def _section_viewpoints(results: Results, figures: FigureSet) -> str:
    tol = results.tolerance
    parts = ['<h2 id="viewpoints">Viewpoint map</h2>',
             '<p class="explain">Where a viewer can stand. For every camera position: the dE00 between the colour at '
             "the shortest and at the longest green-grass length (the range the pixel spans; with "
             f"{results.levels} levels at tolerance {tol:g} the paper needs at least "
             f"{(results.levels - 1) * tol:g}), and the largest number of levels N (2 to {MAX_LEVELS}) for which "
             "the colour-scale mapping is feasible. 1 means even two levels cannot be told apart.</p>"]
    rows_by_source = figures.viewpoint_rows
    if not any(rows_by_source.values()):
        parts.append('<p class="note">No Lab series: no viewpoint map.</p>')
        return "\n".join(parts)
    sources = [s for s, rows in rows_by_source.items() if rows]
    head = ("<tr><th class=\"text\">environment</th><th>d [m]</th><th>theta [deg]</th>"
            + "".join(f"<th>{_e(s)}: dE00 ends</th><th>{_e(s)}: levels</th>" for s in sources) + "</tr>")
    lookup = {s: {(r["environment"], r["distance_m"], r["angle_deg"]): r for r in rows_by_source[s]} for s in sources}
    body = []
    for key in results.keys:
        cells = [f'<td class="text">{_e(key[0])}</td>', f"<td>{_e(f'{key[1]:g}')}</td>", f"<td>{_e(f'{key[2]:g}')}</td>"]
        for s in sources:
            r = lookup[s].get(key)
            cells += [f"<td>{_fmt(None if r is None else r['delta_e_ends'])}</td>",
                      f"<td>{'-' if r is None or r['levels_achievable'] is None else r['levels_achievable']}</td>"]
        body.append(f"<tr>{''.join(cells)}</tr>")
    parts.append(f"<table>{head}{''.join(body)}</table>")
    parts += [_figure_html(f) for f in figures.viewpoint_map]
    return "\n".join(parts)


def _calibration_viewpoints(calibration: dict) -> list[tuple[str, dict]]:
    """(label, {length: dE00}) per viewpoint of a calibration object (its ``delta_e``, docs/calibration.md)."""
    delta = calibration.get("delta_e")
    viewpoints = calibration.get("viewpoints") or []

    def label(v: Any) -> str:
        if isinstance(v, dict) and {"distance_m", "angle_deg"} <= set(v):
            env = v.get("environment")
            return (f"{env}, " if env else "") + f"d = {float(v['distance_m']):g} m, theta = {float(v['angle_deg']):g} deg"
        if isinstance(v, (list, tuple)):
            return ", ".join(str(x) for x in v)
        return str(v)

    out: list[tuple[str, dict]] = []
    if isinstance(delta, dict):
        values = list(delta.values())
        if values and all(not isinstance(v, dict) for v in values):
            out.append((label(viewpoints[0]) if len(viewpoints) == 1 else "", delta))
        else:
            for name, per_length in delta.items():
                out.append((str(name), per_length if isinstance(per_length, dict) else {}))
    elif isinstance(delta, list):
        for i, per_length in enumerate(delta):
            name = label(viewpoints[i]) if i < len(viewpoints) else str(i)
            if isinstance(per_length, dict) and "delta_e" in per_length:
                name = label(per_length) if "distance_m" in per_length else name
                per_length = per_length["delta_e"]
            out.append((name, per_length if isinstance(per_length, dict) else {}))
    return out


def _section_calibration(results: Results) -> str:
    parts = ['<h2 id="calibration">Calibration</h2>',
             '<p class="explain">The scattering colours M_Y (yellow grass) and M_G (green grass) fitted so that the '
             "renders, colour-corrected to the reference chart and measured like the photos, match the reference "
             "L*a*b* at the calibration lengths (Eq. 3; the paper's stopping rule is dE00 below 1.0 at 0 and 15 mm). "
             "The dE00 per length is that of a verification render at the answer.</p>"]
    if not results.calibrations:
        parts.append(f'<p class="note">No calibration.json: no calibration in this run ({_e(results.mode)} mode).</p>')
        return "\n".join(parts)
    head = ("<tr><th class=\"text\">viewpoint(s)</th><th class=\"text\">method</th><th class=\"text\">M_Y (r, g, b)</th>"
            "<th class=\"text\">M_G (r, g, b)</th><th class=\"text\">verified dE00 per length [mm: dE00]</th>"
            "<th>max dE00 (calibration lengths)</th><th>renders</th><th>wall [s]</th></tr>")
    body = []
    for cal in results.calibrations:
        def triple(v: Any) -> str:
            try:
                return ", ".join(f"{float(x):.3f}" for x in v)
            except (TypeError, ValueError):
                return str(v)

        per_viewpoint = _calibration_viewpoints(cal)
        lines = []
        for name, per_length in per_viewpoint:
            try:
                items = sorted(((float(k), float(v)) for k, v in per_length.items()))
            except (TypeError, ValueError):
                items = []
            values = ", ".join(f"{k:.2f}: {v:.2f}" for k, v in items)
            lines.append(_e(f"{name}: {values}" if name else values))
        names = [n for n, _ in per_viewpoint if n] or [str(v) for v in cal.get("viewpoints", [])]
        max_de = cal.get("max_delta_e")
        max_de = max_de if isinstance(max_de, (int, float)) else None
        cls = "" if max_de is None else ("good" if max_de < 1.0 else "bad")
        body.append(
            f'<tr><td class="text">{_e("; ".join(names) or "-")}</td><td class="text">{_e(cal.get("method", "-"))}</td>'
            f'<td class="text">{_e(triple(cal.get("yellow", "-")))}</td><td class="text">{_e(triple(cal.get("green", "-")))}</td>'
            f'<td class="text">{"<br>".join(lines) or "-"}</td><td class="{cls}">{_fmt(max_de)}</td>'
            f'<td>{_e(cal.get("renders", "-"))}</td><td>{_e(_fmt(cal.get("wall_s")) if isinstance(cal.get("wall_s"), (int, float)) else "-")}</td></tr>'
        )
    parts.append(f"<table>{head}{''.join(body)}</table>")
    return "\n".join(parts)


def _section_chart(results: Results) -> str:
    """The chart check: each row coloured by the run's own verdict (``chart_check.json``'s
    ``passed``), so the colours, the check column and the count always agree."""
    limits = sorted({row.limit_delta_e for row in results.chart_check.values()}) or [CHART_CHECK_LIMIT]
    limit = " / ".join(f"{v:g}" for v in limits)
    parts = ['<h2 id="chart">Chart check</h2>',
             '<p class="explain">Before comparing grass, the colour checker itself: the dE00 between the reference '
             "and the CG L*a*b* of its 24 patches, per camera position (Section 5.1.2). The check is the paper's: "
             f"the mean must be below {_e(limit)}. A failed check is marked red: there the lighting or the camera "
             "of the twin does not match the reference. The largest patch difference is shown for information; "
             "it is not part of the check.</p>"]
    if not results.chart_check:
        parts.append('<p class="note">No chart_check.json: no chart check in this run (it needs a reference chart).</p>')
        return "\n".join(parts)
    body = []
    for key in sorted(results.chart_check, key=lambda k: (results.environments.index(k[0])
                                                          if k[0] in results.environments else 99, k[2], k[1])):
        row = results.chart_check[key]
        verdict = "pass" if row.passed else f"FLAGGED: mean dE00 >= {row.limit_delta_e:g}"
        body.append(
            f'<tr id="chart_{_e(slug(key))}"><td class="text">{_e(key[0])}</td><td>{_e(f"{key[1]:g}")}</td>'
            f'<td>{_e(f"{key[2]:g}")}</td><td class="{"good" if row.passed else "bad"}">{_fmt(row.mean_delta_e)}</td>'
            f'<td>{_fmt(row.max_delta_e)}</td><td class="text {"good" if row.passed else "bad"}">{_e(verdict)}</td></tr>'
        )
    flagged = sum(not row.passed for row in results.chart_check.values())
    parts.append('<table><tr><th class="text">environment</th><th>d [m]</th><th>theta [deg]</th><th>mean dE00</th>'
                 f'<th>max dE00</th><th class="text">check</th></tr>{"".join(body)}</table>')
    parts.append(f'<p class="explain">{flagged} of {len(results.chart_check)} camera positions fail the check.</p>')
    return "\n".join(parts)


def _section_noise(results: Results) -> str:
    """Per viewpoint, the measured noise and the estimated bias of its lengths (``noise.csv``)."""
    parts = ['<h2 id="noise">Noise and bias of the measurement</h2>',
             '<p class="explain">How far each CG L*a*b* may be from what a converged render would measure: the '
             "seed-to-seed noise measured from independent renders (window and chart together) and, with the "
             "jackknife estimator (the default), the estimate of its remaining bias: how far its Lab still moves "
             "from half the samples to all of them (with the adaptive estimator: its clipped bright pixels). "
             "Per camera position, the largest over its lengths; every length is in noise.csv.</p>"]
    parts.append(_notes(results, None, "noise"))
    if not results.noise:
        return "\n".join(parts)
    body = []
    for key in sorted(results.noise, key=lambda k: (results.environments.index(k[0])
                                                    if k[0] in results.environments else 99, k[2], k[1])):
        rows = results.noise[key]
        spp = sorted({r.spp for r in rows})
        biases = [r.bias_de00 for r in rows if r.bias_de00 is not None]
        bounds = [r.bias_bound_de00 for r in rows if r.bias_bound_de00 is not None]
        bias = _fmt(max(biases), 3) if biases else "not estimated"
        body.append(
            f'<tr><td class="text">{_e(key[0])}</td><td>{_e(f"{key[1]:g}")}</td><td>{_e(f"{key[2]:g}")}</td>'
            f'<td class="text">{_e(rows[0].estimator)}</td>'
            f'<td>{_e(str(spp[0]) if len(spp) == 1 else f"{spp[0]}-{spp[-1]}")}</td>'
            f"<td>{_fmt(max(r.window_noise_de00 for r in rows), 3)}</td>"
            f"<td>{_fmt(max(r.chart_noise_de00 for r in rows), 3)}</td>"
            f"<td>{_fmt(max(r.total_noise_de00 for r in rows), 3)}</td>"
            f'<td class="text">{_e(bias)}</td><td>{_fmt(max(bounds), 3) if bounds else ""}</td></tr>')
    parts.append('<table><tr><th class="text">environment</th><th>d [m]</th><th>theta [deg]</th>'
                 '<th class="text">estimator</th><th>spp</th><th>max window noise dE00</th>'
                 '<th>max chart noise dE00</th><th>max total noise dE00</th><th class="text">max bias dE00</th>'
                 f'<th>max bias bound dE00</th></tr>{"".join(body)}</table>')
    return "\n".join(parts)


def _flatten(value: Any, prefix: str = "") -> list[tuple[str, str]]:
    if isinstance(value, dict):
        out = []
        for k, v in value.items():
            out += _flatten(v, f"{prefix}.{k}" if prefix else str(k))
        return out
    if isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value):
        out = []
        for i, v in enumerate(value):
            out += _flatten(v, f"{prefix}[{i}]")
        return out
    text = json.dumps(value, ensure_ascii=False) if not isinstance(value, str) else value
    return [(prefix, text)]


def _reference_record(manifest: dict) -> dict:
    """The manifest's ``reference`` (what the run compared with); for a manifest written before it
    had one, what its synthetic-reference keys say."""
    record = manifest.get("reference")
    if isinstance(record, dict):
        return record
    settings = manifest.get("synthetic_reference_settings")
    if manifest.get("synthetic_reference") and isinstance(settings, dict):
        return {"kind": settings.get("kind", "rgb"), "settings": settings}
    return {"kind": None, "settings": None}


def _reference_description(results: Results) -> str:
    record = _reference_record(results.manifest)
    if isinstance(record.get("description"), str):
        return record["description"]
    kind = record.get("kind")
    if kind is None:
        return "measured (lab_real.csv)" if results.real else "none"
    return f"synthetic, {kind}"


def _reference_settings(manifest: dict) -> str:
    """The settings of the reference the run used, of its kind only, and the experiment keys its
    kind ignores (``[synthetic_reference]`` holds the keys of both kinds)."""
    record = _reference_record(manifest)
    kind = record.get("kind")
    title = f"<h3>Reference ({_e(kind or 'none')})</h3>"
    settings = record.get("settings")
    if not isinstance(settings, dict) or not settings:
        why = ("nothing was compared with a reference" if kind is None
               else "the manifest records no settings of this reference")
        return f'{title}<p class="note">No reference settings: {why}.</p>'
    rows = "".join(f'<tr><th class="text">{_e(k)}</th><td class="text">{_e(v)}</td></tr>' for k, v in _flatten(settings))
    ignored = record.get("keys_ignored") or []
    note = (f'<p class="note">Keys of the experiment that the {_e(kind)} reference does not read (they are listed '
            f"under Experiment as written, marked &quot;not used&quot;): {_e(', '.join(ignored))}.</p>" if ignored else "")
    return f"{title}<table>{rows}</table>{note}"


def _section_settings(results: Results) -> str:
    manifest = results.manifest
    parts = ['<h2 id="settings">Settings of the run</h2>',
             '<p class="explain">Everything needed to repeat the run: the experiment as it was parsed, the versions of '
             "grasspixel and of the renderer, the seeds, the times and how many renders were made or taken from the "
             "cache.</p>"]
    experiment = manifest.get("experiment")
    record = _reference_record(manifest)
    ignored = set(record.get("keys_ignored") or [])
    unused = f' <span class="small">(not used by the {_e(record.get("kind"))} reference)</span>'
    if isinstance(experiment, dict) and experiment:
        rows = "".join(f'<tr><th class="text">{_e(k)}</th><td class="text">{_e(v)}{unused if k in ignored else ""}'
                       "</td></tr>" for k, v in _flatten(experiment))
        parts.append(f"<h3>Experiment</h3><table>{rows}</table>")
    else:
        parts.append('<p class="note">The manifest has no experiment settings.</p>')
    parts.append(_reference_settings(manifest))
    run_rows = []
    for name in ("versions", "seeds"):
        if name in manifest:
            run_rows += [(f"{name}.{k}" if k else name, v) for k, v in _flatten(manifest[name])]
    for name in ("started", "finished", "renders", "cache_hits", "mode", "synthetic_reference", "notice"):
        if name in manifest:
            run_rows.append((name, manifest[name] if isinstance(manifest[name], str) else json.dumps(manifest[name])))
    if run_rows:
        parts.append("<h3>Run</h3><table>" + "".join(
            f'<tr><th class="text">{_e(k)}</th><td class="text">{_e(v)}</td></tr>' for k, v in run_rows) + "</table>")
    parts.append("<h3>manifest.json</h3><pre>" + _e(json.dumps(manifest, indent=2, ensure_ascii=False, default=str))
                 + "</pre>")
    return "\n".join(parts)


def _section_audience(results: Results, figures: FigureSet) -> str:
    """``[display]``: per seat its own control table and the shared one (``audience.csv``), the seat map."""
    summary = results.audience_summary
    if summary is None:
        return ""
    levels, tolerance = summary.get("levels"), summary.get("tolerance")
    parts = ['<h2 id="audience">One setting for an audience</h2>',
             f'<p class="explain">Every seat of the seating area ([display]) gets its own {_e(levels)}-level linear '
             "control table (Eq. 4 per gray level, from its own G0 to its own Gmax), and the audience shares one: "
             "per level the length whose worst seat is closest to its own target, in non-decreasing order "
             "(shared_lut.csv; docs/display.md). R^2 is the linearity of dE00(G0, level) against the level; "
             f"largest error the largest dE00 of a level to the seat's target (a viewer tells {_e(tolerance)} "
             "apart).</p>"]
    parts.append(_notes(results, figures, "audience"))
    for entry in summary.get("environments", []):
        shared = entry.get("shared") if isinstance(entry, dict) else None
        if shared:
            parts.append(f'<p>{_e(entry.get("environment"))}: {_e(shared.get("seats"))} seats; with the shared table '
                         f'the worst seat is {_fmt(shared.get("max_delta_e"))} dE00 from its target (level '
                         f'{_e(shared.get("max_delta_e_level"))}).</p>')
    body = "".join(
        f'<tr><td class="text">{_e(r.environment)}</td><td>{_e(f"{r.distance_m:g}")}</td>'
        f'<td>{_e(f"{r.angle_deg:g}")}</td><td>{_e(f"{r.eye_height_m:g}")}</td><td>{_fmt(r.own_r_squared, 4)}</td>'
        f"<td>{_fmt(r.own_max_delta_e)}</td><td>{_fmt(r.shared_r_squared, 4)}</td>"
        f"<td>{_fmt(r.shared_max_delta_e)}</td></tr>" for r in results.audience)
    if body:
        parts.append('<table><tr><th class="text">environment</th><th>d [m]</th><th>theta [deg]</th>'
                     "<th>eye height [m]</th><th>own R^2</th><th>own largest dE00</th><th>shared R^2</th>"
                     f"<th>shared largest dE00</th></tr>{body}</table>")
    parts += [_figure_html(f) for f in figures.audience]
    return "\n".join(parts)


def _section_shape(results: Results, figures: FigureSet) -> str:
    """The colour curve over length at every viewpoint, against Table 4 where its viewpoint was
    run, and the close-ups."""
    from grasspixel.mapping.shape import TABLE4_VIEW

    shape = getattr(figures, "shape", [])
    if not shape:
        return ""
    table4 = any(table4_drawn(k, TABLE4_VIEW, results.levels) for k in results.keys)
    where = (f"The only real data on it is Table 4 of the paper ({TABLE4_VIEW[0]}, {TABLE4_VIEW[1]:g} m, "
             f"{TABLE4_VIEW[2]:g} deg), drawn on that panel." if table4 else
             f"The only real data on it, Table 4 of the paper ({TABLE4_VIEW[0]}, {TABLE4_VIEW[1]:g} m, "
             f"{TABLE4_VIEW[2]:g} deg, 5 levels), is not drawn: this run "
             + ("has no such viewpoint." if results.levels == PAPER_LEVELS else f"has {results.levels} levels."))
    return (
        '<section id="shape"><h2>Colour change over length</h2>'
        "<p>How much of the colour change from the shortest to the longest length each length shows, "
        f"dE00(0, L) / dE00(0, longest), at each viewpoint: its shape sets the lengths of the levels. {_e(where)}</p>"
        + "".join(_figure_html(f) for f in shape) + "</section>"
    )


def _png_html(data: bytes | None, alt: str) -> str:
    if data is None:
        return "<em>missing</em>"
    return f'<img alt="{_e(alt)}" src="data:image/png;base64,{base64.b64encode(data).decode("ascii")}">'


def _section_display(results: Results) -> str:
    """A display rendered into ``display/`` (``grasspixel display``): per frame the target picture (each
    pixel's target colour from the control table) beside the rendered preview and the dE00 map."""
    display = results.display
    if display is None:
        return ""
    where = (f"{display.get('rows')} x {display.get('cols')} pixels, seen from d = {_fmt(display.get('distance_m'))} m, "
             f"theta = {_fmt(display.get('angle_deg'))} deg, {_e(display.get('engine'))}")
    parts = ['<section id="display"><h2>The display</h2>',
             f'<p class="explain">The display of <code>display/</code> ({where}; docs/display.md): for each image, '
             "the target (every pixel in the colour its gray level should show, the control table's target), "
             "the rendered preview (a picture for looking, at its own low spp) and each pixel's dE00 between "
             "the colour measured in the render and its target.</p>", _notes(results, None, "display"),
             '<table><tr><th class="text">image</th><th>target</th><th>preview</th><th>dE00 to target</th>'
             "<th>mean / largest dE00</th></tr>"]
    for frame in display["frames"]:
        parts.append(f'<tr><td class="text">{_e(frame.image)}</td><td>{_png_html(frame.target_png, "target")}</td>'
                     f'<td>{_png_html(frame.picture_png, "rendered preview")}</td>'
                     f'<td>{_png_html(frame.delta_e_png, "dE00 map")}</td>'
                     f"<td>{_fmt(frame.mean_delta_e00)} / {_fmt(frame.max_delta_e00)}</td></tr>")
    return "\n".join(parts) + "</table></section>"


def render_html(results: Results, figures: FigureSet) -> str:
    """Compose ``report.html`` (a string) from the results and their rendered figures."""
    title = "grasspixel report" + (f" ({SYNTHETIC_NOTICE})" if results.synthetic_reference else "")
    audience = _section_audience(results, figures)
    body = "\n".join([
        _section_header(results), _nav(results, figures, bool(audience)), _section_table3(results),
        _section_fig8(results, figures), _section_mapping(results, figures), _section_next(results),
        _section_viewpoints(results, figures), *([audience] if audience else []), _section_display(results),
        _section_shape(results, figures),
        _section_calibration(results),
        _section_chart(results), _section_noise(results), _section_settings(results),
    ])
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        f"<title>{_e(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n{body}\n"
        '<p class="small">Made by grasspixel from the files of this directory; no network, no scripts.</p>\n'
        "</body>\n</html>\n"
    )


def build_report(directory: str | os.PathLike, max_levels: int = MAX_LEVELS,
                 progress: Callable[[int, int, str], None] | None = None,
                 bands_file: str | os.PathLike | None = None) -> Path:
    """Rebuild ``figures/`` and ``report.html`` of a results directory; return the report's path.

    Everything is read and drawn before anything is written, so a folder that is not a results
    directory, or one with an unreadable file, is left unchanged (the error is raised first).

    Parameters
    ----------
    directory
        The results directory.
    max_levels
        Largest N the viewpoint map tries.
    progress
        Called as ``progress(done, total, what)`` while the figures are drawn.
    bands_file
        A sensitivity study's ``bands.csv`` to show beside the chosen lengths (default: the
        directory's own, if any; :func:`~grasspixel.report.load.load_results`).

    Raises
    ------
    DataFileError
        See :func:`~grasspixel.report.load.load_results`.
    """
    results = load_results(directory, bands_file=bands_file)
    figures = build_figures(results, max_levels=max_levels, progress=progress)
    page = render_html(results, figures)
    folder = Path(directory) / "figures"
    for figure in figures.all():
        write_figure(figure, folder)
    return write_text(Path(directory) / "report.html", page)
