"""The HTML report and `grasspixel report` on small results directories built here.

The directories are written the way the experiment stage writes them (docs/experiment.md, "The results
directory"): the Lab tables through grasspixel.tables, mapping.json through the mapping stage's
color_scale_mapping, comparison.json through compare_series, plus hand-written calibration and chart
check files and a few tiny PNG images. The tests read the report's contents back.
"""

from __future__ import annotations

import base64
import contextlib
import io
import json
import re
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from grasspixel.cli import main
from grasspixel.commands.map import mapping_record
from grasspixel.color import delta_e00
from grasspixel.mapping import color_scale_mapping, compare_series
from grasspixel.report import build_report, load_results, table4_rows
from grasspixel.report.load import image_path
from grasspixel.tables import LabSeries, write_lab_table

LENGTHS = np.arange(21) * 0.75
EXPERIMENT_NAME = 'Booth <script>alert("x")</script> & friends'


def grass_series(offset: float, bend: float) -> np.ndarray:
    """A yellow-to-green Lab path (21 lengths), bent a little so it is not a straight segment."""
    t = np.linspace(0.0, 1.0, LENGTHS.size) ** 1.3
    yellow, green = np.array([70.0, 2.0, 58.0]), np.array([44.0, -26.0, 26.0])
    labs = yellow + t[:, None] * (green - yellow)
    labs[:, 1] += bend * np.sin(np.pi * t)
    labs[:, 0] += offset
    return labs


VIEWPOINTS = [("iso3664", 1.0, 0.0), ("iso3664", 2.0, 0.0), ("iso3664", 1.0, 30.0), ("classroom", 3.0, 0.0)]


def build_results_dir(root: Path, synthetic: bool = True, real: bool = True, images: bool = True,
                      comparison: bool = True, viewpoints=VIEWPOINTS) -> dict:
    """Write a results directory; return what was put in (for the assertions)."""
    root.mkdir(parents=True, exist_ok=True)
    cg, ref = [], []
    for i, (env, d, t) in enumerate(viewpoints):
        cg_labs = grass_series(offset=0.3 * i, bend=2.0 + i)
        real_labs = cg_labs + np.array([0.8 + 0.2 * i, -0.5, 0.6]) * np.sin(LENGTHS / 4.0 + i)[:, None]
        cg.append(LabSeries(env, d, t, LENGTHS, cg_labs))
        ref.append(LabSeries(env, d, t, LENGTHS, real_labs))
    write_lab_table(root / "lab.csv", cg)
    if real:
        write_lab_table(root / "lab_real.csv", ref)
    mappings, table3 = [], {}
    for source, series_list in (("cg", cg), ("real", ref if real else [])):
        for s in series_list:
            mapping = color_scale_mapping(s.lengths_mm, s.labs, levels=5, tolerance=3.0)
            mappings.append({**mapping_record(s, mapping), "source": source})
    (root / "mapping.json").write_text(json.dumps({"mappings": mappings}))
    if real:
        # comparison.json exactly as `grasspixel compare` writes it
        if comparison:
            with contextlib.redirect_stdout(io.StringIO()):
                assert main(["compare", str(root / "lab.csv"), str(root / "lab_real.csv"), "--out", str(root)]) == 0
            for entry in json.loads((root / "comparison.json").read_text())["comparisons"]:
                key = (entry["environment"], entry["distance_m"], entry["angle_deg"])
                table3[key] = (entry["mean_delta_e"], entry["max_delta_e"])
        else:
            for c, r in zip(cg, ref):
                series = compare_series(c.labs, r.labs, c.lengths_mm)
                table3[c.key] = (series.mean_delta_e, series.max_delta_e)
        (root / "calibration.json").write_text(json.dumps({"calibrations": [{
            "method": "fast", "settings": {"spp": 16},
            "viewpoints": [{"environment": "iso3664", "distance_m": 1.0, "angle_deg": 0.0}],
            "yellow": [1.01, 0.93, 0.02], "green": [0.41, 0.87, 0.37],
            "delta_e": {"iso3664_d1.00_t0.00": {"0.00": 0.412, "7.50": 0.977, "15.00": 0.634}},
            "max_delta_e": 0.634, "renders": 23, "wall_s": 41.5, "history": [],
        }]}))
        (root / "chart_check.json").write_text(json.dumps({"viewpoints": [
            {"environment": "iso3664", "distance_m": 1.0, "angle_deg": 0.0, "mean_delta_e": 1.234, "max_delta_e": 2.987},
            {"environment": "classroom", "distance_m": 3.0, "angle_deg": 0.0, "mean_delta_e": 3.456, "max_delta_e": 5.012},
        ]}))
    manifest = {
        "experiment": {"name": EXPERIMENT_NAME, "mapping": {"levels": 5, "tolerance": 3.0},
                       "viewpoints": {"distances_m": [1, 2, 3], "angles_deg": [0, 30]}},
        "versions": {"grasspixel": "0.1.0", "mitsuba": "3.9.1", "drjit": "1.5", "variant": "llvm_ad_rgb"},
        "seeds": {"render": 7}, "started": "2026-12-14T06:00:00Z", "finished": "2026-12-14T06:10:00Z",
        "renders": 321, "cache_hits": 54, "mode": "calibrated" if real else "prediction",
        "synthetic_reference": synthetic,
    }
    if synthetic:
        manifest["notice"] = "synthetic reference, not real measurements"
    (root / "manifest.json").write_text(json.dumps(manifest))
    chosen = {}
    for entry in mappings:
        if entry["source"] == "cg":
            chosen[(entry["environment"], entry["distance_m"], entry["angle_deg"])] = [
                d["best_length_mm"] for d in entry["levels_detail"]]
    if images:  # only the first viewpoint has images: the others must be reported missing
        env, d, t = viewpoints[0]
        for level, length in enumerate(chosen[viewpoints[0]]):
            image = np.zeros((6, 8, 3), np.uint8)
            image[..., 1] = 40 * level + 30
            path = image_path(root, env, d, t, length)
            path.parent.mkdir(exist_ok=True)
            iio.imwrite(path, image)
    return {"table3": table3, "chosen": chosen, "cg": cg, "real": ref}


@pytest.fixture(scope="module")
def synthetic_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("run") / "results"
    info = build_results_dir(root)
    report = build_report(root, max_levels=8)
    return root, info, report.read_text(encoding="utf-8")


def test_table3_numbers_in_report(synthetic_run):
    root, info, page = synthetic_run
    section = page[page.index('id="table3"'):page.index('id="fig8"')]
    for mean, peak in info["table3"].values():
        assert f"<td>{mean:.2f}</td>" in section or f'<td class="bad">{mean:.2f}</td>' in section
        assert f"{peak:.2f}</td>" in section
    # the two environments are column groups, the three angles present in iso3664 are rows
    assert ">iso3664</th>" in section and ">classroom</th>" in section
    ours = section[:section.index("<h3>")]
    assert ours.count(">ave.</th>") == 2  # angles 0 and 30
    # the paper's Table 3 follows, all 12 viewpoints of both environments
    paper = section[section.index("<h3>"):]
    assert paper.count(">ave.</th>") == 4 and "<td>0.74</td>" in paper and "<td>2.88</td>" in paper


def test_table3_recomputed_without_comparison(tmp_path):
    info = build_results_dir(tmp_path / "r", comparison=False, images=False)
    results = load_results(tmp_path / "r")
    for key, (mean, peak) in info["table3"].items():
        row = results.table3[key]
        assert row.mean_delta_e == pytest.approx(mean, abs=1e-12)
        assert row.max_delta_e == pytest.approx(peak, abs=1e-12)
    assert any("recomputed" in n for n in results.notes["table3"])


def test_synthetic_notice_and_escaping(synthetic_run):
    root, info, page = synthetic_run
    assert 'class="notice"' in page
    assert "synthetic reference, not real measurements" in page.lower()
    assert "<script>" not in page and "alert(&quot;x&quot;)" in page
    assert "Booth &lt;script&gt;" in page and "&amp; friends" in page


def test_no_notice_without_synthetic_flag(tmp_path):
    build_results_dir(tmp_path / "r", synthetic=False, images=False, viewpoints=VIEWPOINTS[:1])
    page = build_report(tmp_path / "r", max_levels=6).read_text(encoding="utf-8")
    assert 'class="notice"' not in page
    assert "synthetic reference" not in page.lower()


def test_self_contained(synthetic_run):
    root, info, page = synthetic_run
    images = re.findall(r'<img[^>]*src="([^"]+)"', page)
    assert images and all(src.startswith("data:image/png;base64,") for src in images)
    for src in images:  # each is a real PNG
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    links = re.findall(r'(?:src|href)="([^"]*)"', page)
    # nothing outside the page but the SVG versions beside it, each a file that is there
    outside = [link for link in links if not link.startswith(("data:", "#"))]
    assert outside and all(link.startswith("figures/") and link.endswith(".svg") for link in outside), outside
    assert all((root / link).is_file() for link in outside)
    assert "<script" not in page.lower() and "http://" not in page and "https://" not in page
    figures = sorted(p.name for p in (root / "figures").iterdir())
    assert "fig8_iso3664.png" in figures and "fig8_iso3664.svg" in figures
    assert any(name.startswith("fig10a_") for name in figures)
    assert any(name.startswith("viewpoint_map_") for name in figures)


def test_image_strip_only_where_images_exist(synthetic_run):
    root, info, page = synthetic_run
    strips = sorted(p.name for p in (root / "figures").glob("fig10bc_*.png"))
    assert strips == ["fig10bc_iso3664_d01.00_t00.00.png"]
    # the viewpoints without images are named in a note instead of failing
    assert "not in images/" in page


def test_table4_against_mappings(synthetic_run):
    root, info, page = synthetic_run
    results = load_results(root)
    key = ("iso3664", 2.0, 0.0)
    rows = table4_rows(results, key)
    real = next(s for s in info["real"] if s.key == key)
    real_map = color_scale_mapping(real.lengths_mm, real.labs, levels=5, tolerance=3.0)
    assert [r["cg_choice_mm"] for r in rows] == info["chosen"][key]
    for n, row in enumerate(rows):
        choice = row["cg_choice_mm"]
        assert row["in_real_list"] == (choice in real_map.candidates[n])
        index = int(np.flatnonzero(real.lengths_mm == choice)[0])
        assert row["real_delta_e_at_cg"] == pytest.approx(float(delta_e00(real.labs[index], real_map.references[n])))
    # the chosen length is shown in red in the CG list of the table
    section = page[page.index(">iso3664, d = 2 m, theta = 0 deg</h3>"):]
    assert f'<span class="choice">{rows[1]["cg_choice_mm"]:.2f}</span>' in section[:4000]


def test_table4_agrees_with_grasspixel_compare(synthetic_run):
    root, info, page = synthetic_run
    results = load_results(root)
    for entry in json.loads((root / "comparison.json").read_text())["comparisons"]:
        key = (entry["environment"], entry["distance_m"], entry["angle_deg"])
        rows = table4_rows(results, key)
        assert len(rows) == len(entry["levels_detail"]) == 5
        for row, level in zip(rows, entry["levels_detail"]):
            assert row["cg_choice_mm"] == level["cg_best_length_mm"]
            assert row["in_real_list"] == level["cg_in_real_list"]
            assert row["real_delta_e_at_cg"] == pytest.approx(level["real_delta_e_at_cg"], abs=1e-12)
            assert row["real_lengths_mm"] == level["real_lengths_mm"]


def test_calibration_and_chart_check(synthetic_run):
    root, info, page = synthetic_run
    calibration = page[page.index('id="calibration"'):page.index('id="chart"')]
    assert "fast" in calibration and "1.010, 0.930, 0.020" in calibration and "0.41" in calibration
    assert "7.50: 0.98" in calibration and ">23<" in calibration and "41.50" in calibration
    chart = page[page.index('id="chart"'):page.index('id="settings"')]
    assert '<td class="good">1.23</td>' in chart
    assert '<td class="bad">3.46</td>' in chart and "FLAGGED" in chart
    assert "1 of 2 camera positions fail" in chart


def test_settings_section(synthetic_run):
    root, info, page = synthetic_run
    settings = page[page.index('id="settings"'):]
    for text in ("llvm_ad_rgb", "3.9.1", "2026-12-14T06:00:00Z", ">321<", ">54<", "mapping.tolerance"):
        assert text in settings


def test_prediction_mode_sections_say_so(tmp_path):
    build_results_dir(tmp_path / "r", synthetic=False, real=False, images=False, viewpoints=VIEWPOINTS[:2])
    page = build_report(tmp_path / "r", max_levels=6).read_text(encoding="utf-8")
    assert "<b>prediction</b>" in page
    assert "there is no Table 3" in page
    assert "No calibration.json" in page and "No chart_check.json" in page
    assert "No rendered images" in page
    assert "fig10a_" in page  # the CG mapping is still drawn


def test_report_is_deterministic(tmp_path):
    build_results_dir(tmp_path / "r", images=True, viewpoints=VIEWPOINTS[:1])
    first = build_report(tmp_path / "r", max_levels=6).read_bytes()
    svg = (tmp_path / "r" / "figures" / "fig8_iso3664.svg").read_bytes()
    second = build_report(tmp_path / "r", max_levels=6).read_bytes()
    assert first == second
    assert svg == (tmp_path / "r" / "figures" / "fig8_iso3664.svg").read_bytes()


def test_cli_rejects_non_results_dir(tmp_path, capsys):
    (tmp_path / "lab.csv").write_text("environment,distance_m,angle_deg,length_mm,L,a,b\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["report", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "manifest.json" in lines[0] and "not a results directory" in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written


def test_cli_builds_report(tmp_path, capsys):
    build_results_dir(tmp_path / "r", images=False, real=False, synthetic=False, viewpoints=VIEWPOINTS[:1])
    assert main(["report", str(tmp_path / "r"), "--max-levels", "4"]) == 0
    out = capsys.readouterr().out
    assert str(tmp_path / "r" / "report.html") in out
    assert (tmp_path / "r" / "report.html").is_file()


def test_corrupt_optional_file_is_one_error_and_writes_nothing(tmp_path, capsys):
    build_results_dir(tmp_path / "r", images=False, viewpoints=VIEWPOINTS[:1])
    (tmp_path / "r" / "chart_check.json").write_text("{not json")
    assert main(["report", str(tmp_path / "r")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "chart_check.json" in lines[0] and "not valid JSON" in lines[0]
    assert not (tmp_path / "r" / "report.html").exists() and not (tmp_path / "r" / "figures").exists()


def test_missing_directory_is_one_error(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nowhere")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "no such folder" in lines[0]
    assert not (tmp_path / "nowhere").exists()


def test_environment_names_are_escaped(tmp_path):
    odd = 'Hall "A" <east> & co'
    build_results_dir(tmp_path / "r", real=False, synthetic=False, viewpoints=[(odd, 2.0, 0.0)])
    page = build_report(tmp_path / "r", max_levels=4).read_text(encoding="utf-8")
    assert odd not in page and "<east>" not in page
    assert "Hall &quot;A&quot; &lt;east&gt; &amp; co" in page
    # the figure files get a safe name, and the strip found the images despite the odd name
    names = sorted(p.name for p in (tmp_path / "r" / "figures").glob("*.png"))
    assert len([n for n in names if n.startswith("fig8_Hall--A---east----co-")]) == 1
    assert all(re.fullmatch(r"[A-Za-z0-9_.-]+", n) for n in names)
    assert any(n.startswith("fig10bc_") for n in names)


def test_manifest_only_directory_reports_what_is_missing(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"mode": "prediction", "synthetic_reference": False}))
    page = build_report(tmp_path).read_text(encoding="utf-8")
    assert "lab.csv is missing" in page and "No colour-scale mapping" in page and "No Lab series" in page
    assert "there is no Table 3" in page and "No calibration.json" in page
    assert "<img" not in page


def test_noise_and_bias_per_length_are_read_from_noise_csv_and_shown(tmp_path):
    from grasspixel.tables import LengthNoise, write_noise_table

    root = tmp_path / "r"
    build_results_dir(root, images=False, viewpoints=VIEWPOINTS[:2])
    rows = [LengthNoise("iso3664", 1.0, 0.0, float(length), "adaptive", 96, 0.05 + 0.01 * i, 0.02, 0.0, 0.004 * i,
                        0.001) for i, length in enumerate(LENGTHS[:3])]
    rows = [LengthNoise(**{**r.__dict__, "total_noise_de00": float(np.hypot(r.window_noise_de00, 0.02))}) for r in rows]
    rows += [LengthNoise("iso3664", 2.0, 0.0, 0.0, "tiff", 64, 0.2, 0.1, 0.2236, None, None),
             LengthNoise("iso3664", 2.0, 0.0, 15.0, "tiff", 128, 0.1, 0.1, 0.1414, None, None)]
    write_noise_table(root / "noise.csv", rows)
    results = load_results(root)
    assert results.noise[("iso3664", 1.0, 0.0)] == rows[:3] and results.noise[("iso3664", 2.0, 0.0)] == rows[3:]
    page = build_report(root, max_levels=6).read_text(encoding="utf-8")
    noise = page[page.index('id="noise"'):page.index('id="settings"')]
    first, second = noise.split("<tr>")[2:4]
    # the largest over the viewpoint's lengths: window 0.07, total hypot(0.07, 0.02), bias 0.008
    assert ">adaptive<" in first and ">96<" in first and ">0.070<" in first and ">0.073<" in first
    assert ">0.008<" in first and ">0.001<" in first
    assert ">tiff<" in second and ">64-128<" in second and ">0.224<" in second and "not estimated" in second


def test_a_run_without_noise_csv_says_so_and_a_bad_one_is_one_error(tmp_path, capsys):
    root = tmp_path / "r"
    build_results_dir(root, images=False, viewpoints=VIEWPOINTS[:1])
    page = build_report(root, max_levels=6).read_text(encoding="utf-8")
    assert "noise.csv is missing" in page[page.index('id="noise"'):]
    (root / "noise.csv").write_text("environment,distance_m,angle_deg,length_mm,estimator,spp,window_noise_de00,"
                                    "chart_noise_de00,total_noise_de00,bias_de00,bias_bound_de00\n"
                                    "iso3664,1,0,0,tiff,64,-0.1,0.1,0.1,,\n")
    before = (root / "report.html").read_text(encoding="utf-8")
    assert main(["report", str(root)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "noise.csv: row 2, column window_noise_de00" in err[0]
    assert (root / "report.html").read_text(encoding="utf-8") == before


def test_a_display_in_the_results_directory_is_shown_beside_its_target(tmp_path):
    """Issue 26: the report shows the display's preview next to its target picture (and the dE00 map)."""
    from grasspixel.color import acescg_to_lab
    from grasspixel.display import write_target_picture

    root = tmp_path / "r"
    build_results_dir(root, images=False)
    assert 'id="display"' not in build_report(root).read_text(encoding="utf-8")  # no display: no section
    folder = root / "display"
    folder.mkdir()
    target_lab = np.array([[[60.0, -30.0, 50.0], [75.0, -10.0, 70.0]]])  # a 2 x 1 display (1 row, 2 cols)
    write_target_picture(folder / "target.png", target_lab, block_px=3)
    iio.imwrite(folder / "frame.png", np.full((4, 6, 3), 90, np.uint8))
    iio.imwrite(folder / "delta_e.png", np.full((4, 6, 3), 20, np.uint8))
    (folder / "display.json").write_text(json.dumps({
        "rows": 1, "cols": 2, "distance_m": 3.0, "angle_deg": 0.0, "engine": "mitsuba",
        "frames": [{"name": "frame", "image": "/somewhere/gray.png", "mean_delta_e00": 0.61, "max_delta_e00": 1.3}]}))
    page = build_report(root).read_text(encoding="utf-8")
    section = page[page.index('<section id="display">'):]
    section = section[:section.index("</section>")]
    images = re.findall(r'<img alt="([^"]+)" src="data:image/png;base64,([^"]+)"', section)
    assert [alt for alt, _ in images] == ["target", "rendered preview", "dE00 map"]
    assert "gray.png" in section and "0.61 / 1.30" in section and '<a href="#display">' in page
    # the target picture holds each pixel's target colour: decoded back to Lab within 8-bit rounding
    target = iio.imread(io.BytesIO(base64.b64decode(images[0][1])))
    assert target.shape == (3, 6, 3)
    from grasspixel.color import srgb_linear_to_acescg

    decoded = target[1, [1, 4]].astype(np.float64) / 255.0
    linear = np.where(decoded <= 0.04045, decoded / 12.92, ((decoded + 0.055) / 1.055) ** 2.4)
    lab = acescg_to_lab(srgb_linear_to_acescg(linear))
    assert np.all(delta_e00(lab, target_lab[0]) < 1.0)
