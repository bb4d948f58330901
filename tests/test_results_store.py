"""A results directory holds exactly one run; what a killed run leaves is cleaned up (issue 12).

Also the plan printed before a run and the count of corrupt cache entries in the manifest.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from grasspixel.experiment.store import COMPLETE_MARK, clean_up_interrupted, staged_results

GRASSPIXEL = [sys.executable, "-m", "grasspixel"]

TINY = """
[experiment]
name = "tiny"
output = "out"
[[environments]]
preset = "iso3664"
[viewpoints]
distances_m = [3.0]
angles_deg = [0]
[lengths]
start_mm = 0.0
stop_mm = 15.0
step_mm = 7.5
[materials]
model = "thin"
[quality]
preset = "draft"
spp = 1
seed = SEED
[mapping]
levels = 3
"""


def _dead_pid() -> int:
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return process.pid


def test_a_failed_write_part_way_leaves_the_previous_run_whole(tmp_path):
    out = tmp_path / "results"
    with staged_results(out, "first") as stage:
        (stage / "lab.csv").write_text("first run")
        (stage / "manifest.json").write_text('{"run_id": "first"}')
    with pytest.raises(OSError):
        with staged_results(out, "second") as stage:
            (stage / "lab.csv").write_text("second run")
            raise OSError("disk full")
    assert sorted(p.name for p in out.iterdir()) == ["lab.csv", "manifest.json"]
    assert (out / "lab.csv").read_text() == "first run"
    assert [p.name for p in tmp_path.iterdir()] == ["results"]  # no staging folder left


def test_what_a_killed_run_left_is_cleaned_up_or_its_swap_finished(tmp_path):
    out = tmp_path / "results"
    out.mkdir()
    (out / "manifest.json").write_text("old")
    (out / ".lab.csv.abcd1234.csv").write_text("half a table")  # an atomic write cut by kill -9
    (out / ".hidden.csv").write_text("a user's file, not ours")
    dead = _dead_pid()
    unfinished = tmp_path / f".results.staging-{dead}-run2"
    unfinished.mkdir()
    (unfinished / "lab.csv").write_text("part of run 2")
    done = clean_up_interrupted(out)
    assert not unfinished.exists() and not (out / ".lab.csv.abcd1234.csv").exists()
    assert (out / ".hidden.csv").exists() and (out / "manifest.json").read_text() == "old"
    assert len(done) == 2
    # killed between the two renames of a swap: the old run aside, the new one complete
    aside = tmp_path / f".results.old-{dead}-run3"
    os.replace(out, aside)
    complete = tmp_path / f".results.staging-{dead}-run3"
    complete.mkdir()
    (complete / "manifest.json").write_text("new")
    (complete / COMPLETE_MARK).write_text("run3\n")
    clean_up_interrupted(out)
    assert (out / "manifest.json").read_text() == "new" and not (out / COMPLETE_MARK).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_a_staging_folder_of_a_running_process_is_left_alone(tmp_path):
    out = tmp_path / "results"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        busy = tmp_path / f".results.staging-{sleeper.pid}-other"
        busy.mkdir()
        assert clean_up_interrupted(out) == [] and busy.exists()
    finally:
        sleeper.kill()
        sleeper.wait()


def _experiment(folder: Path, seed: int = 0) -> Path:
    path = folder / "tiny.toml"
    path.write_text(TINY.replace("SEED", str(seed)))
    return path


@pytest.mark.slow
def test_kill_9_of_run_leaves_the_previous_results_and_the_next_run_cleans_up(tmp_path):
    """Run A finishes; run B (another seed) is killed mid-way: the directory is still run A, whole."""
    cache = tmp_path / "cache"
    command = GRASSPIXEL + ["run", str(_experiment(tmp_path, 0)), "--cache", str(cache), "--no-progress"]
    first = subprocess.run(command, check=True, capture_output=True, text=True)
    assert "plan: 1 viewpoint(s) x 3 lengths" in first.stderr
    out = tmp_path / "out"
    manifest = json.loads((out / "manifest.json").read_text())
    tables = {p.name: p.read_bytes() for p in out.glob("*.csv")}

    command_b = GRASSPIXEL + ["run", str(_experiment(tmp_path, 1)), "--cache", str(cache), "--no-progress"]
    process = subprocess.Popen(command_b, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    entries = len(list(cache.rglob("*.npz")))
    deadline = time.time() + 300
    while time.time() < deadline and len(list(cache.rglob("*.npz"))) < entries + 2:
        assert process.poll() is None, "run B ended before it could be killed"
        time.sleep(0.1)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert json.loads((out / "manifest.json").read_text())["run_id"] == manifest["run_id"]
    assert {p.name: p.read_bytes() for p in out.glob("*.csv")} == tables
    # leftovers of a kill in the middle of a write are removed by the next run, which says so
    (out / ".lab.csv.zz99yy88.csv").write_text("half")
    again = subprocess.run(command_b, check=True, capture_output=True, text=True)
    assert "temporary file(s) of an interrupted write" in again.stderr
    assert not list(out.glob(".*")) and not list(tmp_path.glob(".out.*"))
    assert json.loads((out / "manifest.json").read_text())["run_id"] != manifest["run_id"]


@pytest.mark.slow
def test_kill_9_of_sweep_leaves_no_files_and_a_rerun_writes_them(tmp_path):
    out = tmp_path / "sweep"
    command = GRASSPIXEL + ["sweep", "--lengths-mm", "0,7.5,15", "--spp", "1", "--model", "thin", "--max-depth", "8",
                            "--distance-m", "3", "--out", str(out), "--no-progress"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(4.0)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    # nothing or only whole files: never a temporary file under its final name
    leftovers = [p for p in out.rglob("*") if p.is_file()] if out.exists() else []
    assert all(not p.name.startswith(".") or p.name.count(".") >= 3 for p in leftovers)
    subprocess.run(command, check=True, capture_output=True)
    assert (out / "lab.csv").is_file() and (out / "sweep.json").is_file()


@pytest.mark.slow
def test_corrupt_cache_entries_are_counted_in_the_manifest_and_said(tmp_path):
    cache = tmp_path / "cache"
    command = GRASSPIXEL + ["run", str(_experiment(tmp_path)), "--cache", str(cache), "--no-progress"]
    subprocess.run(command, check=True, capture_output=True)
    damaged = sorted(cache.rglob("*.npz"))[:2]
    for path in damaged:
        path.write_bytes(b"damaged")
    second = subprocess.run(command, check=True, capture_output=True, text=True)
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["cache_corrupt"] == 2 and manifest["renders"] == 2
    assert "2 corrupt render cache entries were found and rendered again" in second.stderr
    assert "2 corrupt cache entries rendered again" in second.stderr
    assert manifest["plan"]["from_journal"] and manifest["plan"]["cached"] == manifest["plan"]["renders"]
