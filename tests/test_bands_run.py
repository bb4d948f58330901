"""A run given a sensitivity study's bands (issue 24): they reach mapping.csv, the results directory
and the report (the band next to every chosen length, the flag, What to photograph next); a
viewpoint without a band says so; a study of another number of levels is refused before any work."""

from __future__ import annotations

import pytest

from grasspixel.errors import ConfigError
from grasspixel.experiment import parse_experiment
from grasspixel.tables import (BandRow, SensitivityRow, read_mapping_table, read_next_measurements_table,
                               write_band_table, write_sensitivity_table)

from test_experiment_chain import HIDDEN_GREEN, HIDDEN_YELLOW, AnalyticChain, analytic_reference


def _data(bands: str) -> dict:
    return {
        "experiment": {"name": "bands"},
        "environments": [{"preset": "iso3664"}],
        "viewpoints": {"distances_m": [1.0, 2.0], "angles_deg": [0.0]},
        "lengths": {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 3.75},
        "synthetic_reference": {"yellow": list(HIDDEN_YELLOW), "green": list(HIDDEN_GREEN)},
        "calibration": {"method": "fast"},
        "mapping": {"levels": 3, "tolerance": 3.0},
        "uncertainty": {"bands": bands},
    }


def _study(folder, levels=(1,), low=3.75, high=11.25):
    """A study's files at (iso3664, 1 m, 0 deg) only: a band of 2 steps of 3.75 mm, a wider one."""
    folder.mkdir()
    write_band_table(folder / "bands.csv", [BandRow("iso3664", 1.0, 0.0, f"level_{n}_mm", 7.5, low, high, 5.0, 95.0,
                                                     20, "sobol") for n in levels])
    rows = [SensitivityRow("iso3664", 1.0, 0.0, name, None, None, ("a", "b"), "level_1_mm", "morris", "mu_star", mu)
            for name, mu in (("crop", 2.5), ("pixel_top_height_m", 0.5), ("clip_level", 0.0))]
    write_sensitivity_table(folder / "sensitivity.csv", rows)
    return folder / "bands.csv"


def test_a_run_with_a_study_s_bands_carries_them_to_mapping_csv_and_the_report(tmp_path):
    _study(tmp_path / "study", high=11.5)  # 7.75 mm: wider than two steps (7.5 mm)
    config = parse_experiment(_data("study/bands.csv"), tmp_path)
    out = tmp_path / "out"
    AnalyticChain(config, reference=analytic_reference).run(out_dir=out, cache_dir=tmp_path / "cache",
                                                            progress=False, report=True)
    rows = read_mapping_table(out / "mapping.csv")
    cg_1m = [r for r in rows if r.source == "cg" and r.distance_m == 1.0]
    assert [(r.band_low_mm, r.band_high_mm, r.band_wider_than_two_steps) for r in cg_1m] == \
        [(0.0, 0.0, False), (3.75, 11.5, True), (15.0, 15.0, False)]
    assert all(r.band_low_mm is None for r in rows if r.source == "real" or r.distance_m == 2.0)
    assert (out / "bands.csv").read_text() == (tmp_path / "study" / "bands.csv").read_text()
    ranked = read_next_measurements_table(out / "next_measurements.csv")
    assert [(m.rank, m.parameter, m.largest_mu_star_mm) for m in ranked] == [(1, "crop", 2.5),
                                                                            (2, "pixel_top_height_m", 0.5)]
    assert ranked[0].narrowed_by.startswith("the paper's authors' crop")  # the registry's own text
    page = (out / "report.html").read_text()
    assert "over the plausible designs" in page and "3.75 - 11.50: wider than two steps" in page
    assert page.count("No band for this viewpoint") == 1  # 2 m
    assert '<section id="next"><h2>What to photograph next</h2>' in page and "<code>crop</code>" in page


def test_a_study_of_another_number_of_levels_is_refused_when_the_experiment_is_read(tmp_path):
    _study(tmp_path / "study", levels=(1, 2, 3))
    with pytest.raises(ConfigError, match=r"uncertainty.bands: .*bands.csv: .*a mapping of 3 levels needs levels \[1\]"):
        parse_experiment(_data("study/bands.csv"), tmp_path)
    with pytest.raises(ConfigError, match="uncertainty.bands: .*no such file"):
        parse_experiment(_data("nowhere/bands.csv"), tmp_path)


def test_report_bands_shows_another_study_and_refuses_one_of_other_levels(tmp_path):
    from grasspixel.cli import main

    config = parse_experiment({k: v for k, v in _data("x").items() if k != "uncertainty"}, tmp_path)
    out = tmp_path / "out"
    AnalyticChain(config, reference=analytic_reference).run(out_dir=out, cache_dir=tmp_path / "cache",
                                                            progress=False, report=True)
    assert "What to photograph next" not in (out / "report.html").read_text()  # no study, no section
    assert main(["report", str(out), "--bands", str(_study(tmp_path / "study", high=9.0)), "--no-progress"]) == 0
    page = (out / "report.html").read_text()
    assert "7.50 mm, 3.75 - 9.00</td>" in page and "Bands wider than two steps: none." in page
    before = page
    wrong = _study(tmp_path / "study3", levels=(1, 2, 3))
    assert main(["report", str(out), "--bands", str(wrong), "--no-progress"]) == 2
    assert (out / "report.html").read_text() == before
