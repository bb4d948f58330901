"""The one quick end-to-end smoke test: `grasspixel demo --quick`, checking what the outputs say."""

import json
import os

import numpy as np
import pytest

from grasspixel.cli import main
from grasspixel.color import delta_e00
from grasspixel.tables import COMPARISON_COLUMNS, MAPPING_COLUMNS, read_chart_table, read_lab_table


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("demo")
    out, cache = root / "out", root / "cache"
    # as a user runs it: the machine's default of viewpoints at once (the suite's conftest sets 1)
    before = os.environ.pop("GRASSPIXEL_VIEWPOINT_PROCESSES", None)
    try:
        assert main(["demo", "--quick", "--out", str(out), "--cache", str(cache), "--no-progress"]) == 0
    finally:
        if before is not None:
            os.environ["GRASSPIXEL_VIEWPOINT_PROCESSES"] = before
    return out, cache


def test_quick_demo_results_are_consistent(demo_run):
    out, _ = demo_run
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["synthetic_reference"] is True
    assert manifest["notice"] == "synthetic reference, not real measurements (spectral)"
    assert manifest["synthetic_reference_settings"]["kind"] == "spectral"
    # the simulated photographs and their session file, measurable with `grasspixel measure`
    assert len(list((out / "reference").glob("*/*.tif"))) == 22 and (out / "reference" / "session.toml").is_file()
    assert manifest["mode"] == "calibrated" and manifest["renders"] > 0
    assert manifest["versions"]["grasspixel"] and manifest["versions"]["mitsuba"]

    cg = {s.key: s for s in read_lab_table(out / "lab.csv")}
    real = {s.key: s for s in read_lab_table(out / "lab_real.csv")}
    assert set(cg) == set(real) == {("iso3664", 1.0, 0.0), ("iso3664", 3.0, 0.0)}
    for key in cg:
        assert len(cg[key].lengths_mm) == 11
        # The grass turns from yellow toward green with length in both series, the pixel mappable
        # (dE00(0, 15) >= 12, as the paper's real pixel was at (d, 0 deg), Section 5.3.2).
        for series in (cg[key], real[key]):
            hue = np.degrees(np.arctan2(series.labs[:, 2], series.labs[:, 1]))
            assert hue[-1] > hue[0] + 5, (key, hue.round(1).tolist())
            assert float(delta_e00(series.labs[0], series.labs[-1])) >= 12.0, key
    assert len(read_chart_table(out / "chart.csv")) == 2

    # Table 3 in comparison.json is the dE00 between the two Lab tables.
    comparison = json.loads((out / "comparison.json").read_text())
    for entry in comparison["comparisons"]:
        key = (entry["environment"], entry["distance_m"], entry["angle_deg"])
        expected = delta_e00(cg[key].labs, real[key].labs)
        assert entry["mean_delta_e"] == pytest.approx(float(expected.mean()), abs=1e-9)
        assert entry["max_delta_e"] == pytest.approx(float(expected.max()), abs=1e-9)
    # mapping.csv and comparison.csv have the one schema that `map` and `compare` write too.
    assert (out / "mapping.csv").read_text().splitlines()[0] == ",".join(MAPPING_COLUMNS)
    assert (out / "comparison.csv").read_text().splitlines()[0] == ",".join(COMPARISON_COLUMNS)
    assert len((out / "mapping.csv").read_text().splitlines()) == 1 + 4 * 5  # cg and real, 2 viewpoints, 5 levels

    # Each calibration reached the paper's stopping criterion, verified by a render.
    calibrations = json.loads((out / "calibration.json").read_text())["calibrations"]
    assert len(calibrations) == 2
    for calibration in calibrations:
        assert calibration["max_delta_e"] < 1.0
        assert all(0.0 <= v <= 2.0 for v in calibration["yellow"] + calibration["green"])

    checks = json.loads((out / "chart_check.json").read_text())["viewpoints"]
    assert all(c["mean_delta_e"] < 3.0 for c in checks)
    mappings = json.loads((out / "mapping.json").read_text())["mappings"]
    assert {m["source"] for m in mappings} == {"cg", "real"} and len(mappings) == 4
    assert len(list((out / "images").glob("*.exr"))) == 22

    html = (out / "report.html").read_text()
    assert "synthetic reference, not real measurements (spectral)" in html.lower()
    assert "paper&#x27;s table 3" in html.lower() or "paper's table 3" in html.lower()
    assert "data:image/png;base64," in html and "http://" not in html and "https://" not in html
    assert f"{comparison['comparisons'][0]['mean_delta_e']:.2f}" in html


def test_rerun_resumes_from_the_cache(demo_run, tmp_path):
    out, cache = demo_run
    assert main(["demo", "--quick", "--out", str(tmp_path / "again"), "--cache", str(cache), "--no-progress"]) == 0
    manifest = json.loads((tmp_path / "again" / "manifest.json").read_text())
    assert manifest["renders"] == 0 and manifest["cache_hits"] > 0
    assert (tmp_path / "again" / "lab.csv").read_text() == (out / "lab.csv").read_text()
