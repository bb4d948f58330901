"""The files in examples/ (issue 25): each loads and validates with the reader a user would run it
with; the demo's is the demo's experiment, written back by ``demo --write-experiment``; the quick
one runs end to end (slow: about a minute on two cores)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from grasspixel.cli import main
from grasspixel.commands.demo import demo_experiment
from grasspixel.experiment import load_experiment, parse_experiment
from grasspixel.fileio import read_toml

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
EXPERIMENTS = ("demo.toml", "quick.toml")


def test_every_example_is_tested_here():
    assert sorted(p.name for p in EXAMPLES.glob("*.toml")) == sorted([*EXPERIMENTS, "photo_session.toml",
                                                                     "display_audience.toml"])


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_the_example_experiments_load_and_validate(name):
    config = load_experiment(EXAMPLES / name)
    assert config.environments and config.viewpoints and config.lengths_mm
    assert config.has_reference  # both calibrate against a synthetic reference
    assert config.output == EXAMPLES / "results" / config.name


def test_the_audience_example_loads_and_plans_one_sweep_per_new_seat(tmp_path, capsys):
    config = load_experiment(EXAMPLES / "display_audience.toml")
    assert config.mode == "prediction" and config.output == EXAMPLES / "results" / config.name
    spec = config.display
    assert len(spec.seats) == 18 and spec.environments == ("classroom",) and spec.bits == 8
    assert main(["run", str(EXAMPLES / "display_audience.toml"), "--plan-only", "--cache", str(tmp_path / "c")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("plan: 1 viewpoint(s) and 17 seat(s) of the audience x 11 lengths")
    assert not (tmp_path / "c").exists() and not config.output.exists()


def test_the_demo_example_is_the_demo_experiment():
    with open(EXAMPLES / "demo.toml", "rb") as file:
        assert tomllib.load(file) == demo_experiment()


def test_the_photo_session_template_loads_and_validates():
    from grasspixel.photos.session import parse_session

    session = parse_session(read_toml(EXAMPLES / "photo_session.toml", "photo session file"), EXAMPLES,
                            check_files=False)
    assert [(v.viewpoint.distance_m, v.viewpoint.angle_deg) for v in session.viewpoints] == [(1.0, 0.0), (2.0, 30.0)]
    assert session.photo_count == 21 + 3


@pytest.mark.parametrize("flags, quick, reference", [
    ([], False, "spectral"), (["--quick"], True, "spectral"), (["--quick", "--reference", "rgb"], True, "rgb"),
])
def test_write_experiment_round_trips(tmp_path, capsys, flags, quick, reference):
    path = tmp_path / "sub" / "demo.toml"
    assert main(["demo", "--write-experiment", str(path), *flags]) == 0
    assert f"wrote {path}" in capsys.readouterr().out
    data = demo_experiment(quick=quick, reference=reference)
    assert load_experiment(path) == parse_experiment(data, path.parent, default_name=data["experiment"]["name"])
    assert path.read_text(encoding="utf-8").startswith(f"# The experiment of `grasspixel demo{' '.join([''] + flags)}`")


def test_write_experiment_refuses_a_folder_and_writes_nothing(tmp_path, capsys):
    (tmp_path / "d.toml").mkdir()
    assert main(["demo", "--write-experiment", str(tmp_path / "d.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--write-experiment" in err[0]
    assert [p.name for p in tmp_path.iterdir()] == ["d.toml"] and not any((tmp_path / "d.toml").iterdir())


@pytest.mark.slow
def test_the_quick_example_runs_at_draft(tmp_path, monkeypatch):
    monkeypatch.setenv("GRASSPIXEL_DRJIT_THREADS", "1")
    out = tmp_path / "quick"
    assert main(["run", str(EXAMPLES / "quick.toml"), "--out", str(out), "--cache", str(tmp_path / "cache"),
                 "--no-progress"]) == 0
    for name in ("manifest.json", "mapping.csv", "comparison.csv", "report.html"):
        assert (out / name).is_file(), name
