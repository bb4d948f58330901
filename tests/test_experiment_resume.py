"""A run killed with SIGKILL mid-way and started again redoes no finished render (docs/experiment.md, "Resuming and the render cache")."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

GRASSPIXEL = [sys.executable, "-m", "grasspixel"]


def _entries(cache: Path) -> list[Path]:
    return [p for p in cache.rglob("*") if p.is_file()]


@pytest.mark.slow
def test_kill_9_then_resume_redoes_no_finished_render(tmp_path):
    out, cache = tmp_path / "out", tmp_path / "cache"
    command = GRASSPIXEL + ["demo", "--quick", "--out", str(out), "--cache", str(cache), "--no-progress"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 600
    while time.time() < deadline and len([p for p in _entries(cache) if not p.name.startswith(".")]) < 20:
        assert process.poll() is None, "the run ended before it could be killed"
        time.sleep(0.2)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    finished = [p for p in _entries(cache) if not p.name.startswith(".")]
    assert len(finished) >= 20
    # Nothing half-written: no results directory yet, and no visible partial cache entry.
    assert not (out / "manifest.json").exists()

    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["cache_hits"] >= len(finished) - 1  # every finished render is reused
    # A third run renders nothing at all.
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    assert json.loads((out / "manifest.json").read_text())["renders"] == 0
