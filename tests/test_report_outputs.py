"""What the report says about its own pages and files (issue 25, "Report and outputs").

Captions made from the data drawn, the chart check's colours agreeing with its verdict, the table
of contents per viewpoint, the SVG links, Fig. 8's labels apart, and reports rebuilt byte for byte
whatever path names the directory. The results directories are those of tests/test_report_html.py.
"""

from __future__ import annotations

import itertools
import json
import os
import re
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from grasspixel.cli import main
from grasspixel.report import FigureSet, build_report, load_results, render_html
from grasspixel.report.figures import figure_lab_3d, lab_3d_size_in
from grasspixel.tables import CHART_CHECK_LIMIT_DELTA_E, ChartCheck, LabSeries
from test_report_html import LENGTHS, VIEWPOINTS, build_results_dir

BOOTH_ONLY = [v for v in VIEWPOINTS if v[0] == "iso3664"][:2]


def _page_without_figures(root: Path) -> str:
    """The page of a results directory with no figure drawn (the tables and texts only: fast)."""
    return render_html(load_results(root), FigureSet([], [], [], [], {"CG": []}, {}))


def _section(page: str, start: str, stop: str) -> str:
    return page[page.index(start):page.index(stop)]


def _captions(page: str) -> list[str]:
    return re.findall(r"<figcaption>(.*?)</figcaption>", page, flags=re.S)


def test_a_booth_only_run_has_no_classroom_caption(tmp_path):
    build_results_dir(tmp_path / "r", images=False, viewpoints=BOOTH_ONLY[:1])
    page = build_report(tmp_path / "r", max_levels=2).read_text(encoding="utf-8")
    assert "classroom" not in "".join(_captions(page))
    shape = page[page.index('id="shape"'):]
    assert "is not drawn: this run has no such viewpoint" in shape[:1500]
    # with the classroom's 3 m, 0 deg in the run, its panel has the bars and the caption says so
    build_results_dir(tmp_path / "both", images=False, viewpoints=[BOOTH_ONLY[0], ("classroom", 3.0, 0.0)])
    page = build_report(tmp_path / "both", max_levels=2).read_text(encoding="utf-8")
    shape_captions = [c for c in _captions(page) if "Colour change over length" in c]
    assert ["Green bars (classroom, 3 m, 0 deg)" in c for c in shape_captions] == [False, True]


def test_a_run_without_a_reference_draws_and_says_no_blue_curve(tmp_path):
    build_results_dir(tmp_path / "r", real=False, synthetic=False, images=False, viewpoints=BOOTH_ONLY)
    page = build_report(tmp_path / "r", max_levels=2).read_text(encoding="utf-8")
    fig8 = [c for c in _captions(page) if "L*a*b* series" in c]
    assert fig8 and all("blue" not in c and "no reference measurements" in c for c in fig8)
    assert "0.00 mm" in fig8[0] and "15.00 mm" in fig8[0]  # the end lengths the markers stand for
    assert "reference in blue" not in _section(page, 'id="fig8"', 'id="mapping"')
    maps = [c for c in _captions(page) if "Viewpoint map" in c]
    assert maps and all("(CG)" in c and "reference" not in c for c in maps)


def test_chart_check_colours_follow_its_verdict(tmp_path):
    root = tmp_path / "r"
    build_results_dir(root, images=False, viewpoints=VIEWPOINTS)
    checks = [ChartCheck("iso3664", 1.0, 0.0, 0.87, 3.15),  # passes: a large max is not a failure
              ChartCheck("iso3664", 2.0, 0.0, 3.2, 6.0),  # fails
              ChartCheck("iso3664", 1.0, 30.0, 2.5, 2.9, limit_delta_e=2.0)]  # fails at its recorded limit
    (root / "chart_check.json").write_text(json.dumps({"viewpoints": [c.to_dict() for c in checks]}))
    legacy = {**checks[0].to_dict(), "environment": "classroom", "distance_m": 3.0}
    del legacy["passed"], legacy["limit_delta_e"]  # a file of an older run: the verdict is recomputed
    document = json.loads((root / "chart_check.json").read_text())
    document["viewpoints"].append(legacy)
    (root / "chart_check.json").write_text(json.dumps(document))
    page = _page_without_figures(root)
    rows = dict(re.findall(r'<tr id="chart_([^"]+)">(.*?)</tr>', _section(page, 'id="chart"', 'id="noise"')))
    expected = {"iso3664_d01.00_t00.00": True, "iso3664_d02.00_t00.00": False, "iso3664_d01.00_t30.00": False,
                "classroom_d03.00_t00.00": True}
    assert set(rows) == set(expected)
    for stem, passed in expected.items():
        row = rows[stem]
        assert ('class="bad"' in row) == (not passed) and ("FLAGGED" in row) == (not passed), row
        assert ('good' in row) == passed
    assert "2 of 4 camera positions fail" in page
    assert CHART_CHECK_LIMIT_DELTA_E == ChartCheck("a", 1, 0, 0, 0).limit_delta_e


def test_toc_links_each_viewpoint_to_anchors_the_page_has(tmp_path):
    root = tmp_path / "r"
    viewpoints = [VIEWPOINTS[0], VIEWPOINTS[3]]  # the two with a chart check; images at the first only
    build_results_dir(root, images=True, viewpoints=viewpoints)
    page = build_report(root, max_levels=2).read_text(encoding="utf-8")
    toc = page[page.index("<nav>"):page.index('id="table3"')]
    targets = re.findall(r'href="#([^"]+)"', toc)
    ids = set(re.findall(r'id="([^"]+)"', page))
    assert targets and all(t in ids for t in targets), [t for t in targets if t not in ids]
    for env, d, t in viewpoints:  # every viewpoint: its Table 4, Fig. 10a and chart row
        stem = f"{env}_d{d:05.2f}_t{t:05.2f}"
        assert f"table4_{stem}" in targets and f"fig10a_{stem}" in targets
    assert sum(t.startswith("chart_") for t in targets) == 2 and sum(t.startswith("fig10bc_") for t in targets) == 1
    svg = re.findall(r'<a href="(figures/[^"]+\.svg)">', page)
    assert svg and all((root / link).is_file() for link in svg)


def _text_collisions(fig) -> tuple[int, list[tuple[str, str]]]:
    """(texts drawn, pairs of texts whose boxes overlap) of a figure as drawn; 3-D axes keep tick
    labels they do not show far outside the canvas, so only texts inside it count."""
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    renderer, canvas = fig.canvas.get_renderer(), fig.bbox
    boxes = []
    for text in fig.findobj(matplotlib.text.Text):
        if text.get_visible() and text.get_text().strip():
            box = text.get_window_extent(renderer)
            if box.width > 0 and canvas.contains(box.x0, box.y0) and canvas.contains(box.x1, box.y1):
                boxes.append((text.get_text(), box))
    return len(boxes), [(a, b) for (a, box_a), (b, box_b) in itertools.combinations(boxes, 2) if box_a.overlaps(box_b)]


def _demo_like_series(i: int) -> np.ndarray:
    """A yellow-to-green path spanning what the demo's do (a* -12 to 10, b* 15 to 65): on these
    ranges matplotlib's default ticks ran into each other on the 3 x 4 grid of the demo (29 pairs)."""
    t = np.linspace(0.0, 1.0, LENGTHS.size) ** 1.3
    yellow, green = np.array([56.0, 10.0 - i, 65.0]), np.array([44.0, -12.0 + i, 15.0 + i])
    return yellow + t[:, None] * (green - yellow)


@pytest.mark.parametrize("distances, angles", [((1.0, 2.0, 3.0), (0.0, 30.0, 60.0, 90.0)), ((1.0, 3.0), (0.0,))])
def test_fig8_labels_do_not_collide(distances, angles):
    cg, real = {}, {}
    for i, (d, a) in enumerate(itertools.product(distances, angles)):
        labs = _demo_like_series(i)
        cg[("iso3664", d, a)] = LabSeries("iso3664", d, a, LENGTHS, labs)
        noisy = labs + np.random.default_rng(i).normal(0.0, 0.7, labs.shape)
        real[("iso3664", d, a)] = LabSeries("iso3664", d, a, LENGTHS, noisy)
    fig = figure_lab_3d("iso3664", cg, real)
    assert tuple(fig.get_size_inches()) == pytest.approx(lab_3d_size_in(len(distances), len(angles)))
    count, collisions = _text_collisions(fig)
    assert count >= 12 * len(cg) and not collisions, collisions  # per panel: ticks, axis labels, title


def test_reports_are_byte_identical_whatever_path_names_the_directory(tmp_path, monkeypatch, capsys):
    base = tmp_path / "work"
    build_results_dir(base / "r", images=True, viewpoints=VIEWPOINTS[:1])
    (tmp_path / "alias").symlink_to(base, target_is_directory=True)  # a path through a symbolic link
    (base / "r-link").symlink_to(base / "r", target_is_directory=True)  # the directory itself through one
    monkeypatch.chdir(base)
    built = []
    for spelling in ("r", "./r/", str(tmp_path / "alias" / "r"), "r-link"):
        assert main(["report", spelling, "--max-levels", "2", "--no-progress"]) == 0, capsys.readouterr().err
        files = sorted(p for p in (base / "r" / "figures").iterdir())
        built.append(((base / "r" / "report.html").read_bytes(), [(p.name, p.read_bytes()) for p in files]))
    assert all(b == built[0] for b in built[1:])
    page = built[0][0].decode("utf-8")
    for path in {str(tmp_path), str(tmp_path.resolve()), os.getcwd()}:  # no path the user typed or stands in
        assert path not in page
    assert "<td class=\"text\">r</td>" in page  # the directory by its name


def _with_manifest(root: Path, **changes) -> None:
    manifest = json.loads((root / "manifest.json").read_text())
    manifest.update(changes)
    (root / "manifest.json").write_text(json.dumps(manifest))


def test_settings_show_the_reference_kind_that_was_used(tmp_path):
    from grasspixel.experiment.references import reference_record
    from grasspixel.experiment.records import Reference
    from grasspixel.experiment import parse_experiment

    root = tmp_path / "r"
    build_results_dir(root, images=False, viewpoints=VIEWPOINTS[:1])
    table = {"kind": "spectral", "yellow": [1.0, 0.7, 0.0], "exposure": 0.85, "spp": 32, "seed": 5}
    config = parse_experiment({"experiment": {"name": "x"}, "environments": [{"preset": "iso3664"}],
                               "viewpoints": {"distances_m": [1.0], "angles_deg": [0.0]},
                               "lengths": {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 3.75},
                               "synthetic_reference": table}, tmp_path)
    record = reference_record(config, Reference(settings={"kind": "spectral", "settings": {"pixel_spp": 32}}))
    experiment = json.loads((root / "manifest.json").read_text())["experiment"]
    _with_manifest(root, reference=record, experiment={**experiment, "synthetic_reference": table})
    page = _page_without_figures(root)
    settings = page[page.index('id="settings"'):]
    assert "<h3>Reference (spectral)</h3>" in settings and "settings.pixel_spp" in settings
    rows = dict(re.findall(r'<tr><th class="text">(synthetic_reference\.[a-z_]+)</th><td class="text">(.*?)</td></tr>',
                           settings))
    assert set(rows) == {f"synthetic_reference.{k}" for k in table}
    for key, cell in rows.items():  # yellow and exposure are the rgb reference's: marked; spp and seed are read
        assert ("not used by the spectral reference" in cell) == (key.split(".")[1] in ("yellow", "exposure")), key
    assert "synthetic, spectral: simulated photographs" in page[:page.index("<nav>")]
    # a manifest written before it named its reference: the kind from its synthetic-reference record
    _with_manifest(root, reference=None, synthetic_reference_settings={"kind": "rgb", "hidden_yellow": [1, 1, 0]})
    manifest = json.loads((root / "manifest.json").read_text())
    del manifest["reference"]
    (root / "manifest.json").write_text(json.dumps(manifest))
    page = _page_without_figures(root)
    assert "<h3>Reference (rgb)</h3>" in page and "hidden_yellow" in page and "not used by" not in page


def test_images_of_a_run_before_the_padded_names_are_still_found(tmp_path):
    root = tmp_path / "r"
    build_results_dir(root, images=True, viewpoints=VIEWPOINTS[:1])
    for path in (root / "images").iterdir():  # rename to the old names: iso3664_d1.00_t0.00_L7.50.png
        env, d, t, length = re.fullmatch(r"(.+)_d([\d.]+)_t([\d.]+)_L([\d.]+)", path.stem).groups()
        path.rename(path.with_name(f"{env}_d{float(d):.2f}_t{float(t):.2f}_L{float(length):.2f}.png"))
    assert not any(re.search(r"_d0\d|_L0\d", p.name) for p in (root / "images").iterdir())
    page = build_report(root, max_levels=2).read_text(encoding="utf-8")
    assert "not in images/" not in page and (root / "figures" / "fig10bc_iso3664_d01.00_t00.00.png").is_file()
