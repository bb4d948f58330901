"""The experiment runner on a LocalCluster of two single-threaded workers (issue: scale out).

The cluster must give the tables of a serial run (each viewpoint's steps have fixed seeds and are
run whole on one worker), survive a worker killed with SIGKILL mid-task without losing its
finished renders, and turn a lost or absent scheduler into one line with exit 2.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

GRASSPIXEL = [sys.executable, "-m", "grasspixel"]

#: A small experiment: two viewpoints of the booth, three lengths, the thin model at 4 spp.
EXPERIMENT = """
[experiment]
name = "cluster-test"
[[environments]]
preset = "iso3664"
[viewpoints]
distances_m = [1.0, 3.0]
angles_deg = [0.0]
[lengths]
start_mm = 0.0
stop_mm = 15.0
step_mm = {step_mm}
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

SYNTHETIC = """
[synthetic_reference]
yellow = [1.12, 0.92, 0.18]
green = [0.38, 0.86, 0.33]
exposure = 0.85
white_balance = [1.06, 1.0, 0.9]
noise = 0.01
seed = 12345
[calibration]
method = "fast"
mode = "per-viewpoint"
"""


def _experiment(tmp_path: Path, step_mm: float, synthetic: bool) -> Path:
    path = tmp_path / "experiment.toml"
    path.write_text(EXPERIMENT.format(step_mm=step_mm) + (SYNTHETIC if synthetic else ""))
    return path


def _run(experiment: Path, out: Path, cache: Path, *extra: str, check: bool = True,
         threads: int | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, **({} if threads is None else {"GRASSPIXEL_DRJIT_THREADS": str(threads)}))
    return subprocess.run(GRASSPIXEL + ["run", str(experiment), "--out", str(out), "--cache", str(cache),
                                        "--no-progress", *extra],
                          check=check, capture_output=True, text=True, timeout=1800, env=env)


def _serial_like_two_workers(experiment: Path, tmp_path: Path) -> None:
    """The serial run with the Dr.Jit thread count of each of two local workers: Dr.Jit adds a
    pixel's samples in an order that depends on its thread count, and a calibration carries that to
    about 1e-4 in L*a*b* (measured: serial on 2 threads against 2 single-threaded workers), so only
    runs with the same count can be compared to the last digit."""
    from grasspixel.experiment.distributed import drjit_threads_per_worker

    _run(experiment, tmp_path / "serial", tmp_path / "cache-serial", threads=drjit_threads_per_worker(2))


def _lab(path: Path) -> np.ndarray:
    with path.open() as handle:
        return np.array([[float(row[c]) for c in ("length_mm", "L", "a", "b")] for row in csv.DictReader(handle)])


def _assert_same_tables(serial: Path, cluster: Path) -> None:
    from grasspixel.color import delta_e

    a, b = _lab(serial / "lab.csv"), _lab(cluster / "lab.csv")
    assert a.shape == b.shape
    assert np.array_equal(a[:, 0], b[:, 0])
    assert float(np.max(delta_e(a[:, 1:], b[:, 1:]))) == 0.0  # the same thread count: the same numbers
    for table in ("mapping.csv", "comparison.csv"):
        if (serial / table).exists():
            _assert_same_cells(serial / table, cluster / table)


def _assert_same_cells(a: Path, b: Path) -> None:
    """Same rows and columns; text cells (levels, lists of lengths, flags) identical, numbers equal to
    the digits written (the runs have the same Dr.Jit thread count)."""
    with a.open() as fa, b.open() as fb:
        rows_a, rows_b = list(csv.reader(fa)), list(csv.reader(fb))
    assert len(rows_a) == len(rows_b) and rows_a[0] == rows_b[0]
    for row_a, row_b in zip(rows_a, rows_b):
        assert len(row_a) == len(row_b)
        for x, y in zip(row_a, row_b):
            try:
                fx, fy = float(x), float(y)
            except ValueError:
                assert x == y
                continue
            assert fx == fy, (a.name, row_a, row_b)


def _entries(cache: Path) -> set[str]:
    return {p.name for p in cache.rglob("*.npz") if not p.name.startswith(".")}


def test_two_workers_give_the_serial_tables(tmp_path):
    """Prediction mode (no reference: default materials, datasheet chart), so that it is quick."""
    experiment = _experiment(tmp_path, 7.5, synthetic=False)
    _serial_like_two_workers(experiment, tmp_path)
    _run(experiment, tmp_path / "cluster", tmp_path / "cache-cluster", "--workers", "2")
    _assert_same_tables(tmp_path / "serial", tmp_path / "cluster")
    manifest = json.loads((tmp_path / "cluster" / "manifest.json").read_text())
    assert manifest["cluster"]["workers"] == 2
    assert [t["view"] for t in manifest["cluster"]["tasks"]] == ["iso3664 d=1 theta=0", "iso3664 d=3 theta=0"]
    assert all(t["drjit_threads"] >= 1 and t["peak_rss_mib"] > 0 for t in manifest["cluster"]["tasks"])
    # The workers render with the variant of a serial run (a worker that imported Dr.Jit before
    # the render stage found LLVM once fell back to scalar_rgb and gave other images).
    serial = json.loads((tmp_path / "serial" / "manifest.json").read_text())
    assert {t["variant"] for t in manifest["cluster"]["tasks"]} == {serial["versions"]["variant"]}
    assert manifest["versions"]["variant"] == serial["versions"]["variant"]
    assert manifest["renders"] == serial["renders"]  # the workers' renders are counted
    assert _entries(tmp_path / "cache-serial") == _entries(tmp_path / "cache-cluster")


def test_no_scheduler_is_one_line_and_exit_2(tmp_path):
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    experiment = _experiment(tmp_path, 7.5, synthetic=False)
    result = _run(experiment, tmp_path / "out", tmp_path / "cache", "--scheduler", f"tcp://127.0.0.1:{port}",
                  check=False)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert any(f"no Dask scheduler answered at tcp://127.0.0.1:{port}" in line for line in lines)
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("flags, message", [(["--workers", "0"], "--workers: 0 is not allowed"),
                                            (["--workers", "2", "--scheduler", "tcp://h:1"], "give one of them"),
                                            (["--scheduler", "h:1"], "is not a scheduler address")])
def test_bad_cluster_flags_are_one_line_before_anything_runs(tmp_path, flags, message):
    experiment = _experiment(tmp_path, 7.5, synthetic=False)
    result = _run(experiment, tmp_path / "out", tmp_path / "cache", *flags, check=False)
    assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "cache").exists()


@pytest.mark.slow
def test_calibrated_run_on_two_workers_equals_serial(tmp_path):
    experiment = _experiment(tmp_path, 7.5, synthetic=True)
    _serial_like_two_workers(experiment, tmp_path)
    _run(experiment, tmp_path / "cluster", tmp_path / "cache-cluster", "--workers", "2")
    _assert_same_tables(tmp_path / "serial", tmp_path / "cluster")


def _worker_pids(parent: int) -> list[int]:
    import psutil

    try:
        children = psutil.Process(parent).children(recursive=True)
    except psutil.NoSuchProcess:
        return []
    # Dask's nanny spawns each worker as a multiprocessing child; the nanny itself runs in the
    # client's process for a LocalCluster, so a worker is a child whose command line is the spawn
    # stub (multiprocessing's resource tracker is a child too, without it).
    return [c.pid for c in children if any("spawn_main" in part for part in c.cmdline())]


@pytest.mark.slow
def test_a_worker_killed_mid_run_is_replaced_and_no_finished_render_is_lost(tmp_path):
    experiment = _experiment(tmp_path, 7.5, synthetic=True)
    _serial_like_two_workers(experiment, tmp_path)
    cache = tmp_path / "cache"
    process = subprocess.Popen(GRASSPIXEL + ["run", str(experiment), "--out", str(tmp_path / "cluster"),
                                             "--cache", str(cache), "--no-progress", "--workers", "2"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 900
    while time.time() < deadline and len(_entries(cache)) < 40:
        assert process.poll() is None, "the run ended before a worker could be killed"
        time.sleep(0.2)
    workers = _worker_pids(process.pid)
    assert len(workers) == 2
    before = _entries(cache)
    os.kill(workers[0], signal.SIGKILL)
    _, stderr = process.communicate(timeout=1800)
    assert process.returncode == 0, stderr
    assert before <= _entries(cache)  # every render finished before the kill is still there
    _assert_same_tables(tmp_path / "serial", tmp_path / "cluster")
    # The task run again found the killed worker's finished renders in the cache.
    assert json.loads((tmp_path / "cluster" / "manifest.json").read_text())["cache_hits"] > 0


@pytest.mark.slow
def test_a_lost_scheduler_is_one_line_and_the_next_run_resumes(tmp_path):
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                               "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    experiment = _experiment(tmp_path, 7.5, synthetic=True)
    cache = tmp_path / "cache"
    try:
        process = subprocess.Popen(GRASSPIXEL + ["run", str(experiment), "--out", str(tmp_path / "out"),
                                                 "--cache", str(cache), "--no-progress", "--scheduler", address],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 900
        while time.time() < deadline and len(_entries(cache)) < 20:
            assert process.poll() is None, "the run ended before the scheduler could be stopped"
            time.sleep(0.2)
        scheduler.kill()
        _, stderr = process.communicate(timeout=600)
    finally:
        for p in (worker, scheduler):
            p.kill()
            p.wait()
    assert process.returncode == 2
    assert "the Dask scheduler was lost" in stderr and "Traceback" not in stderr
    finished = _entries(cache)
    assert len(finished) >= 20
    resumed = _run(experiment, tmp_path / "out", cache)
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["cache_hits"] >= len(finished) - 2, resumed.stderr  # at most the renders in flight redone
