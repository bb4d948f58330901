"""``grasspixel sensitivity``: its plan, its one-line refusals (exit 2) and its light import (issue 24)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from grasspixel.cli import main

BASE = """
[[environments]]
preset = "iso3664"

[viewpoints]
distances_m = [1.0]
angles_deg = [0]

[materials]
model = "thin"

[lengths]
step_mm = 7.5

[mapping]
levels = 3

[quality]
spp = 2
"""


def _experiment(tmp_path, uncertainty: str = "") -> str:
    path = tmp_path / "exp.toml"
    path.write_text(BASE + ("\n[uncertainty]\n" + uncertainty if uncertainty else ""))
    return str(path)


@pytest.mark.parametrize("uncertainty, message", [
    ('ranges = { crop_size = [0.5, 1.5] }', "uncertainty.ranges.crop_size (high): 1.5 is not allowed; expected a number > 0"),
    ('ranges = { yellow_tip_scale = [0.9, 0.8] }', "low 0.9 is above high 0.8"),
    ('ranges = { crop = ["pixel", "middle"] }', "level 'middle' is not allowed; allowed: 'pixel', 'top'"),
    ('parameters = ["crop"]\nranges = { crop_size = [0.5, 0.9] }', "a range of a parameter listed in uncertainty.parameters"),
    ('sobol_base_samples = 48', "uncertainty.sobol_base_samples: 48 is not allowed; expected a power of 2"),
    ('parameters = ["reference_camera"]', "uncertainty.calibrate: reference_camera acts on the spectral reference "
     'photographs; a calibrating study photographs the spectral reference and calibrates the twin to it, which needs '
     '[synthetic_reference] kind = "spectral" (this experiment\'s reference: none)'),
    ('calibrate = true', 'needs [synthetic_reference] kind = "spectral" (this experiment\'s reference: none)'),
    ('calibrate = "yes"', "uncertainty.calibrate: 'yes' is not allowed"),
    ('parameters = ["reference_white_balance"]\ncalibrate = false', "uncertainty.calibrate: false, but "
     "reference_white_balance acts on the spectral reference photographs, which only a calibrating study makes"),
    ('ranges = { yellow_rows_per_band = [4, 8] }', "yellow_rows_per_band: 8 cannot be applied"),
])
def test_a_bad_range_is_one_line_and_exit_2_before_anything_is_written(tmp_path, capsys, uncertainty, message):
    out = tmp_path / "out"
    assert main(["sensitivity", _experiment(tmp_path, uncertainty), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("grasspixel sensitivity: error: ") and message in lines[0], lines
    assert not (out / "sensitivity.csv").exists() and not (out / "cache").exists()


def test_the_dry_run_prints_the_plan_and_renders_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    experiment = _experiment(tmp_path, 'parameters = ["crop", "crop_size", "lamp_size_m"]\nmorris_trajectories = 2\n'
                                       'sobol_base_samples = 4\nsobol_parameters = 2')
    assert main(["sensitivity", experiment, "--out", str(out), "--dry-run", "--seconds-per-sweep", "30"]) == 0
    from grasspixel.measure.measurement import MeasurementSettings
    from grasspixel.measure.parts import CHART_PARTS

    text = capsys.readouterr().out
    # 1 nominal + 2 (3 + 1) Morris + 4 (2 + 2) Sobol sweeps; per sweep, 3 lengths in the default
    # estimator's parts and the 24 chart patches in theirs
    per_sweep = 3 * MeasurementSettings().part_count + 24 * CHART_PARTS
    assert f"plan: 25 sweeps at most (25 per viewpoint), {25 * per_sweep} renders at most ({per_sweep} per sweep" in text
    assert "about 12.5 min at 30.0 s per sweep" in text
    assert not (out / "cache").exists()


SPECTRAL = '\n[synthetic_reference]\nkind = "spectral"\nspp = 2\n'


def test_a_study_of_the_reference_plans_its_calibrations_and_photographs(tmp_path, capsys):
    out = tmp_path / "out"
    path = tmp_path / "exp.toml"
    path.write_text(BASE + SPECTRAL + '\n[uncertainty]\nparameters = ["reference_camera", "reference_white_balance", '
                    '"crop"]\nmorris_trajectories = 2\nsobol_parameters = 0\n')
    assert main(["sensitivity", str(path), "--out", str(out), "--dry-run"]) == 0
    from grasspixel.calibrate import FastSettings
    from grasspixel.measure.measurement import MeasurementSettings
    from grasspixel.measure.parts import CHART_PARTS

    text = capsys.readouterr().out
    parts = MeasurementSettings().part_count
    # 1 nominal + 2 (3 + 1) Morris sweeps; each sweep 3 lengths and the chart, after a calibration of at
    # most 17 points at the 2 calibration lengths; 4 references (2 cameras x 2 white balances), each
    # photographed at the 2 calibration lengths and its chart once
    calibration = FastSettings().points_at_most * 2 * parts
    per_sweep = 3 * parts + 24 * CHART_PARTS + calibration
    assert f"plan: 9 sweeps at most (9 per viewpoint), {9 * per_sweep + 12} renders at most ({per_sweep} per sweep" in text
    assert f"of its {per_sweep} renders at most, {calibration} are the calibration's; 12 spectral renders" in text


def test_a_twin_only_study_stays_uncalibrated_unless_asked(tmp_path):
    from grasspixel.commands.sensitivity import make_simulator
    from grasspixel.experiment.config import load_experiment
    from grasspixel.uncertainty.simulators import CalibratingSimulator

    path = tmp_path / "exp.toml"
    for extra, calibrating in (('parameters = ["crop"]', False), ('parameters = ["crop"]\ncalibrate = true', True),
                               ("", False), ('ranges = { reference_camera = ["Nikon 5100 (NPL)"] }', True)):
        path.write_text(BASE + SPECTRAL + "\n[uncertainty]\n" + extra + "\n")
        simulator = make_simulator(load_experiment(path))
        assert isinstance(simulator, CalibratingSimulator) == calibrating, extra


def test_the_command_module_imports_nothing_heavy():
    code = ("import sys, grasspixel.commands.sensitivity; "
            "print(sorted(m for m in ('scipy', 'matplotlib', 'colour', 'mitsuba', 'SALib') if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


@pytest.mark.slow
def test_a_tiny_study_renders_and_writes_its_files(tmp_path, monkeypatch):
    """Two parameters of the thin model at 2 spp, three lengths, the booth at 1 m: 13 sweeps."""
    from grasspixel.tables import read_band_table, read_sensitivity_table

    monkeypatch.setenv("GRASSPIXEL_DRJIT_THREADS", "1")
    out = tmp_path / "out"
    experiment = _experiment(tmp_path, 'parameters = ["crop", "lamp_size_m"]\nmorris_trajectories = 2\n'
                                       'sobol_base_samples = 4\nsobol_parameters = 1')
    assert main(["sensitivity", experiment, "--out", str(out)]) == 0
    rows = read_sensitivity_table(out / "sensitivity.csv")
    assert {r.parameter for r in rows} == {"crop", "lamp_size_m"}
    (band,) = read_band_table(out / "bands.csv")[:1]
    assert band.low <= band.nominal <= band.high
    assert (out / "figures" / "tornado_iso3664_d01.00_t00.00.png").is_file()
    study = json.loads((out / "study.json").read_text())
    assert study["sweeps"] <= study["plan"]["sweeps_at_most"] + 1
    from grasspixel.tables import read_next_measurements_table

    ranked = read_next_measurements_table(out / "next_measurements.csv")
    assert {m.parameter for m in ranked} <= {"crop", "lamp_size_m"}
    assert [m.parameter for m in ranked] == [n["parameter"] for n in study["next_measurements"]]


@pytest.mark.slow
def test_a_tiny_study_of_the_reference_camera_photographs_calibrates_and_sweeps(tmp_path, monkeypatch):
    """The spectral reference's camera, the thin model at 4 spp (twin and photographs), three lengths,
    the booth at 1 m: two references photographed, two calibrations, two sweeps."""
    from grasspixel.tables import read_band_table, read_sensitivity_table

    monkeypatch.setenv("GRASSPIXEL_DRJIT_THREADS", "1")
    out = tmp_path / "out"
    path = tmp_path / "exp.toml"
    path.write_text(BASE.replace("spp = 2", "spp = 4") + SPECTRAL.replace("spp = 2", "spp = 4")
                    + '\n[uncertainty]\nparameters = ["reference_camera"]\nmorris_trajectories = 2\n'
                      'sobol_parameters = 0\n')
    assert main(["sensitivity", str(path), "--out", str(out)]) == 0
    study = json.loads((out / "study.json").read_text())
    assert study["calibrating"] and study["references"] == 2
    assert len(study["calibrations"]) == 2 and all(c["max_delta_e"] < 1.0 for c in study["calibrations"])
    first, second = study["calibrations"]  # two references, two calibrated twins
    assert (first["yellow"], first["green"]) != (second["yellow"], second["green"])
    rows = read_sensitivity_table(out / "sensitivity.csv")
    assert {r.parameter for r in rows} == {"reference_camera"}
    for band in read_band_table(out / "bands.csv"):
        assert band.low <= band.nominal <= band.high
