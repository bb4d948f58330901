"""Viewpoints calibrated and swept at once, each in a process of its own (issue 23).

``grasspixel run`` with ``GRASSPIXEL_VIEWPOINT_PROCESSES=2`` must write the tables of the same run
with one viewpoint after the other (``=1``) to the byte: every render has its own seed and each
process keeps Dr.Jit's thread count; and its journal must list the same render-cache keys (the
next run's plan counts them).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

#: Two viewpoints of the booth, three lengths, the thin model at 4 spp, prediction mode (no
#: reference, no calibration): the cheapest run with two viewpoints.
EXPERIMENT = """
[experiment]
name = "processes-test"
[[environments]]
preset = "iso3664"
[viewpoints]
distances_m = [1.0, 3.0]
angles_deg = [0.0]
[lengths]
start_mm = 0.0
stop_mm = 15.0
step_mm = 7.5
[materials]
model = "thin"
[quality]
preset = "draft"
spp = 4
seed = 0
[mapping]
levels = 3
tolerance = 3.0
"""


def _run(experiment: Path, out: Path, cache: Path, processes: int) -> None:
    env = dict(os.environ, GRASSPIXEL_VIEWPOINT_PROCESSES=str(processes))
    subprocess.run([sys.executable, "-m", "grasspixel", "run", str(experiment), "--out", str(out), "--cache",
                    str(cache), "--no-progress"], check=True, capture_output=True, text=True, env=env)


def test_two_viewpoints_at_once_write_the_tables_of_one_after_the_other(tmp_path):
    experiment = tmp_path / "experiment.toml"
    experiment.write_text(EXPERIMENT)
    for processes in (1, 2):
        _run(experiment, tmp_path / f"out{processes}", tmp_path / f"cache{processes}", processes)
    tables = sorted(p.name for p in (tmp_path / "out1").glob("*.csv"))
    assert "lab.csv" in tables and tables == sorted(p.name for p in (tmp_path / "out2").glob("*.csv"))
    for name in tables:
        assert (tmp_path / "out1" / name).read_bytes() == (tmp_path / "out2" / name).read_bytes(), name
    one, two = (json.loads((tmp_path / f"out{n}" / "manifest.json").read_text()) for n in (1, 2))
    assert (one["renders"], one["cache_hits"]) == (two["renders"], two["cache_hits"]) and one["renders"] > 0
    journals = [json.loads(next((tmp_path / f"cache{n}" / "plans").glob("[0-9a-f]*.json")).read_text())
                for n in (1, 2)]
    assert journals[0]["keys"] == journals[1]["keys"]  # in viewpoint order, as one after the other


def test_a_process_count_that_is_not_a_number_is_one_line(tmp_path):
    experiment = tmp_path / "experiment.toml"
    experiment.write_text(EXPERIMENT)
    env = dict(os.environ, GRASSPIXEL_VIEWPOINT_PROCESSES="two")
    done = subprocess.run([sys.executable, "-m", "grasspixel", "run", str(experiment), "--out", str(tmp_path / "o"),
                           "--cache", str(tmp_path / "c"), "--no-progress"], capture_output=True, text=True, env=env)
    assert done.returncode != 0
    assert "GRASSPIXEL_VIEWPOINT_PROCESSES: 'two' is not allowed; allowed: an integer >= 1" in done.stderr
    assert "Traceback" not in done.stderr
