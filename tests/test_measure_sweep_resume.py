"""`grasspixel sweep` goes through the render cache: killed with SIGKILL and started again, it redoes
no finished render, and sweep.json counts renders and cache hits (issue 11)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

GRASSPIXEL = [sys.executable, "-m", "grasspixel"]


def _entries(cache: Path) -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for p in cache.rglob("*.npz") if not p.name.startswith(".")}


@pytest.mark.slow  # three CLI runs (about 20 s alone, a minute on the shared machine), like the run's kill -9 test
def test_sweep_killed_then_started_again_redoes_no_finished_render(tmp_path):
    out, cache = tmp_path / "out", tmp_path / "cache"
    command = GRASSPIXEL + ["sweep", "--environment", "iso3664", "--distance-m", "3", "--angle-deg", "60",
                            "--model", "thin", "--lengths-mm", "0,15", "--spp", "2", "--seed", "1", "--no-progress",
                            "--cache", str(cache), "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 600
    while time.time() < deadline and len(_entries(cache)) < 30:
        assert process.poll() is None, "the sweep ended before it could be killed"
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    finished = _entries(cache)
    assert len(finished) >= 30 and not (out / "sweep.json").exists()

    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    record = json.loads((out / "sweep.json").read_text())
    lab = (out / "lab.csv").read_text()
    assert record["cache_hits"] >= len(finished)  # every finished render was found, not redone
    again = _entries(cache)
    assert all(again[path] == stamp for path, stamp in finished.items())  # and not written again
    assert record["renders"] == len(again) - len(finished)
    # a third run traces nothing
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    third = json.loads((out / "sweep.json").read_text())
    assert third["renders"] == 0 and third["cache_hits"] == record["renders"] + record["cache_hits"]
    assert (out / "lab.csv").read_text() == lab  # the resumed sweep measured what a clean one does
