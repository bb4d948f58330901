"""The Dask layer: same results as serial, a killed worker, a lost or absent scheduler, threads.

The tasks here are small functions of ours (``tests/distributed_tasks.py``), so the mechanism is
tested in seconds; ``tests/test_experiment_distributed_run.py`` runs the real experiment runner on
a cluster.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from grasspixel.errors import GrassPixelError, InputError  # noqa: E402
from grasspixel.experiment.distributed import (ClusterError, ClusterSettings, drjit_threads_per_worker,  # noqa: E402
                                               map_tasks)

import distributed_tasks  # noqa: E402  (tests/ is on sys.path: pytest's rootdir insertion)

TESTS = str(Path(__file__).parent)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_serial_and_two_workers_give_the_same_results_in_task_order():
    tasks = [(value, 0.05 * (5 - value)) for value in range(6)]  # later tasks finish first
    serial = [result for result, _ in map_tasks(distributed_tasks.square_after, tasks, ClusterSettings())]
    done = []
    on_cluster = map_tasks(distributed_tasks.square_after, tasks, ClusterSettings(workers=2),
                           on_done=lambda index, result, cost: done.append(index))
    assert serial == [v * v for v, _ in tasks]
    assert [result for result, _ in on_cluster] == serial
    assert sorted(done) == list(range(6))
    workers = {cost.worker for _, cost in on_cluster}
    assert len(workers) == 2  # both workers took tasks
    assert all(cost.peak_rss_mib > 10 for _, cost in on_cluster)


def test_a_worker_killed_mid_task_is_replaced_and_its_task_run_again(tmp_path):
    marker = str(tmp_path / "killed-once")
    tasks = [(marker, 1), (str(tmp_path / "x"), 2)]
    (tmp_path / "x").touch()  # only the first task kills its worker
    results = map_tasks(distributed_tasks.kill_own_worker_once, tasks, ClusterSettings(workers=2))
    assert [r for r, _ in results] == [10, 20]
    assert Path(marker).exists()


def test_each_local_worker_runs_drjit_on_its_share_of_the_cores():
    threads = drjit_threads_per_worker(2)
    results = map_tasks(distributed_tasks.drjit_thread_count, [0, 1], ClusterSettings(workers=2))
    assert [r for r, _ in results] == [threads, threads]
    assert all(cost.drjit_threads == threads for _, cost in results)


def test_no_scheduler_at_the_address_is_one_clear_error():
    port = _free_port()
    with pytest.raises(ClusterError, match=rf"no Dask scheduler answered at tcp://127.0.0.1:{port}"):
        map_tasks(abs, [1], ClusterSettings(scheduler=f"tcp://127.0.0.1:{port}", connect_timeout_s=2))


def test_a_lost_scheduler_is_one_clear_error():
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([TESTS, os.environ.get("PYTHONPATH", "")]))
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    scheduler = subprocess.Popen(dask + ["--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                                 env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}",
                               "--nthreads", "1", "--no-dashboard"],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        def kill_scheduler_after_the_first_task(index, result, cost):
            if scheduler.poll() is None:
                scheduler.kill()  # the cluster demonstrably worked, and now it is gone

        with pytest.raises(ClusterError, match="the Dask scheduler was lost .* run the same command again"):
            map_tasks(distributed_tasks.square_after, [(v, 1.0) for v in range(30)],
                      ClusterSettings(scheduler=f"tcp://127.0.0.1:{port}", connect_timeout_s=60),
                      on_done=kill_scheduler_after_the_first_task)
    finally:
        for process in (worker, scheduler):
            process.kill()
            process.wait()


@pytest.mark.parametrize("kwargs, message", [
    (dict(workers=2, scheduler="tcp://h:1"), "give one of them"),
    (dict(workers=0), "--workers: 0 is not allowed"),
    (dict(workers=True), "--workers: True is not allowed"),
    (dict(scheduler="localhost:8786"), "is not a scheduler address"),
    (dict(drjit_threads=0), "drjit_threads: 0"),
])
def test_bad_cluster_settings_name_the_value(kwargs, message):
    with pytest.raises(InputError, match=message):
        ClusterSettings(**kwargs)
    assert issubclass(ClusterError, GrassPixelError)
