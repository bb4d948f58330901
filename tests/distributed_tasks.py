"""Tasks for the Dask tests (a helper module, not a test module: workers import it by name).

Workers are separate processes; they find this module because the tests put ``tests/`` on their
``PYTHONPATH`` (local workers inherit ``sys.path`` from the process that spawns them).
"""

from __future__ import annotations

import os
import time


def square_after(arg: tuple[int, float]) -> int:
    """``value ** 2`` after sleeping ``delay_s`` (a task that takes a known time)."""
    value, delay_s = arg
    time.sleep(delay_s)
    return value * value


def kill_own_worker_once(arg: tuple[str, int]) -> int:
    """Kill the worker process (SIGKILL) the first time, return ``10 * value`` when run again."""
    marker, value = arg
    if not os.path.exists(marker):
        with open(marker, "w"):
            pass
        os.kill(os.getpid(), 9)
    return 10 * value


def drjit_thread_count(_: object) -> int:
    """The Dr.Jit thread count in force on the worker running this task."""
    import drjit

    return int(drjit.thread_count())
