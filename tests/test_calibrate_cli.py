"""``grasspixel calibrate``: one-line errors for bad inputs, and an end-to-end run on twin files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from grasspixel.calibrate.twin import TYPICAL_CAMERA, make_twin_reference
from grasspixel.cli import main
from grasspixel.color import get_chart
from grasspixel.render.cache import RenderCache
from grasspixel.tables import ChartMeasurement, LabSeries, write_chart_table, write_lab_table

SPP = 2
TWIN_SPP = 16
CHART_SPP = 16  # the patches average hundreds of pixels: plenty for the correction
LENGTHS = tuple(np.round(np.arange(21) * 0.75, 2))


def _files(tmp_path, labs=None, patches=24, viewpoint=(1.0, 0.0)):
    chart = get_chart("spydercheckr24")
    lengths = np.array([0.0, 7.5, 15.0])
    labs = np.array([[60, 2, 45], [55, -8, 40], [50, -18, 35]], float) if labs is None else np.asarray(labs, float)
    series = LabSeries("iso3664", viewpoint[0], viewpoint[1], lengths, labs)
    rgb = np.asarray(chart.reflectance_acescg)[:patches]
    charts = ChartMeasurement("iso3664", viewpoint[0], viewpoint[1], tuple(chart.patch_ids[:patches]), rgb)
    write_lab_table(tmp_path / "lab.csv", [series])
    write_chart_table(tmp_path / "chart.csv", [charts])
    return str(tmp_path / "lab.csv"), str(tmp_path / "chart.csv")


def _run(tmp_path, lab, chart, *extra):
    return main(["calibrate", "--measurements", lab, "--chart", chart, "--environment", "iso3664",
                 "--out", str(tmp_path / "out"), "--no-progress", *extra])


def test_chart_without_all_patches_is_one_line(tmp_path, capsys):
    lab, chart = _files(tmp_path, patches=23)
    assert _run(tmp_path, lab, chart) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "D6" in err and "24" in err
    assert not (tmp_path / "out").exists()


def test_viewpoint_absent_from_the_files_is_one_line(tmp_path, capsys):
    lab, chart = _files(tmp_path)
    assert _run(tmp_path, lab, chart, "--viewpoint", "2,30") == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "2,30" in err and "1,0" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("lab", [[105, 0, 0], [50, 120, 90]])
def test_implausible_lab_is_one_line(tmp_path, capsys, lab):
    labs = [[60, 2, 45], lab, [50, -18, 35]]
    lab_path, chart = _files(tmp_path, labs=labs)
    assert _run(tmp_path, lab_path, chart) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "7.5 mm" in err and "plausible" in err


def test_unmeasured_calibration_length_is_one_line(tmp_path, capsys):
    lab, chart = _files(tmp_path)
    assert _run(tmp_path, lab, chart, "--lengths-mm", "0,12") == 2
    assert "12 mm is not measured" in capsys.readouterr().err


def test_end_to_end_on_twin_files(tmp_path, tmp_path_factory, capsys, mitsuba):
    cache_dir = tmp_path_factory.getbasetemp() / "calibrate-render-cache"
    from grasspixel.scene import GrassMaterials

    # The twin of test_calibrate_twin.py (same settings, same cache folder: its renders are hits).
    series, charts = make_twin_reference("iso3664", [(1.0, 0.0)], (1.15, 0.85, 0.20), (0.35, 1.20, 0.30), LENGTHS,
                                         TYPICAL_CAMERA, spp=TWIN_SPP, cache=RenderCache(cache_dir),
                                         materials=GrassMaterials(model="thin"), chart_spp=CHART_SPP)
    write_lab_table(tmp_path / "lab.csv", series)
    write_chart_table(tmp_path / "chart.csv", charts)
    code = _run(tmp_path, str(tmp_path / "lab.csv"), str(tmp_path / "chart.csv"), "--spp", str(SPP),
                "--model", "thin", "--cache", str(cache_dir))
    assert code == 0
    data = json.loads((tmp_path / "out" / "calibration.json").read_text())
    for key in ("method", "settings", "viewpoints", "yellow", "green", "delta_e", "max_delta_e", "renders",
                "wall_s", "history"):
        assert key in data
    assert data["method"] == "fast" and len(data["yellow"]) == 3 and len(data["green"]) == 3
    [table] = data["delta_e"].values()
    assert set(table) == {f"{v:.2f}" for v in LENGTHS}
    assert data["max_delta_e"] == pytest.approx(max(table["0.00"], table["15.00"]), abs=1e-6)
    assert data["max_delta_e"] < 1.0
    out = capsys.readouterr().out
    assert "method fast" in out and "calibration.json" in out
