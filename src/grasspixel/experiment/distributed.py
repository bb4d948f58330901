"""Experiments on a Dask cluster: the runner's tasks mapped over ``dask.distributed`` workers.

The runner cuts an experiment into independent tasks (one viewpoint's chain of reference,
calibration, sweep and chart, see :mod:`grasspixel.experiment.runner`); this module runs such
tasks either in this process, one after the other (the default, nothing changes), or on a Dask
cluster: a :class:`distributed.LocalCluster` of worker processes on this machine
(``grasspixel run --workers N``) or a running cluster (``--scheduler tcp://HOST:PORT``, started with
``dask scheduler`` / ``dask worker`` on several machines or with ``dask-jobqueue`` on SLURM; see
``docs/experiment.md``). Dask is an existing, tested engine for exactly this (scheduling, worker
restarts, a dashboard); nothing here re-implements a pool.

What this module guarantees:

- *Same numbers.* A task is a pure function of its inputs (every render has a fixed seed), so the
  results do not depend on which worker ran it or in which order; they come back to the client,
  which writes the results directory.
- *Threads.* A worker runs one task at a time (one Dask thread) and Dr.Jit on its share of the
  cores (:func:`drjit_threads_per_worker`), set by a worker plugin on every worker, including one
  that replaces a killed worker.
- *Faults.* A worker killed mid-task (``kill -9``) is restarted by its nanny and its task run again
  on a live worker; renders it had finished are in the render cache (workers write each render to
  the cache as soon as it is done), so only the render in flight is lost. A task that is killed
  :data:`ALLOWED_WORKER_DEATHS` times, a lost scheduler or a cluster that cannot be reached are one
  :class:`ClusterError` line; finished renders stay in the cache and the next run resumes.
- *Progress.* One bar of tasks done over the whole cluster; the dashboard address is printed.
- *Memory.* Each task reports the peak resident memory of its worker process
  (:class:`TaskCost`); a local worker gets ``memory_limit`` and is restarted by its nanny when it
  exceeds it (Dask's own guard).

References
----------
Dask Development Team, "Dask: Library for dynamic task scheduling", https://dask.org (the
``distributed`` scheduler, ``LocalCluster``, worker plugins, ``as_completed``).
"""

from __future__ import annotations

import contextlib
import os
import resource
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

from grasspixel.errors import GrassPixelError, InputError

__all__ = [
    "ClusterError",
    "ClusterSettings",
    "TaskCost",
    "ALLOWED_WORKER_DEATHS",
    "drjit_threads_per_worker",
    "available_cores",
    "check_scheduler_answers",
    "peak_rss_mib",
    "viewpoint_processes",
    "map_tasks",
]

#: How many times one task may lose its worker before the run gives up (Dask's
#: ``distributed.scheduler.allowed-failures``). Two deaths of the same task are a bad machine or a
#: task that kills its worker (out of memory); a third try would most likely die the same way.
ALLOWED_WORKER_DEATHS = 2


class ClusterError(GrassPixelError):
    """The Dask cluster cannot be used (unreachable, lost, or a task kept killing its workers)."""


@dataclass(frozen=True)
class ClusterSettings:
    """Where the runner's tasks run.

    Parameters
    ----------
    workers
        Start a ``LocalCluster`` of this many worker processes (``--workers N``).
    scheduler
        Address of a running Dask scheduler (``--scheduler tcp://HOST:PORT``); exclusive with
        ``workers``.
    drjit_threads
        Dr.Jit threads per worker; default :func:`drjit_threads_per_worker` (local) or each
        worker's own core count divided by the tasks it runs at once (a remote worker: 1 task).
    memory_limit
        Per local worker, in Dask's notation (``"auto"``: the machine's memory split evenly,
        ``"6GiB"``, or ``None`` for no limit).
    connect_timeout_s
        How long to wait for a remote scheduler before a :class:`ClusterError`.
    dashboard_address
        Where a local cluster serves its dashboard (``":0"``: a free port, printed).
    """

    workers: int | None = None
    scheduler: str | None = None
    drjit_threads: int | None = None
    memory_limit: str | int | None = "auto"
    connect_timeout_s: float = 20.0
    dashboard_address: str | None = "127.0.0.1:0"

    def __post_init__(self) -> None:
        if self.workers is not None and self.scheduler is not None:
            raise InputError("--workers and --scheduler: give one of them (a local cluster of N workers, "
                             "or the address of a running scheduler), not both")
        if self.workers is not None and (isinstance(self.workers, bool) or not isinstance(self.workers, int)
                                         or not 1 <= self.workers <= 1024):
            raise InputError(f"--workers: {self.workers!r} is not allowed; give an integer from 1 to 1024")
        if self.scheduler is not None and not str(self.scheduler).startswith(("tcp://", "tls://", "inproc://",
                                                                              "ucx://", "ws://", "wss://")):
            raise InputError(f"--scheduler: {self.scheduler!r} is not a scheduler address; give e.g. "
                             "tcp://HOST:8786 (as `dask scheduler` prints)")
        if self.drjit_threads is not None and (isinstance(self.drjit_threads, bool)
                                               or not isinstance(self.drjit_threads, int)
                                               or self.drjit_threads < 1):
            raise InputError(f"drjit_threads: {self.drjit_threads!r} is not allowed; give an integer >= 1")

    @property
    def distributed(self) -> bool:
        """True when tasks go to a cluster rather than run in this process."""
        return self.workers is not None or self.scheduler is not None


@dataclass(frozen=True)
class TaskCost:
    """What one task cost on its worker (returned with its result, recorded in the manifest)."""

    worker: str
    wall_s: float
    peak_rss_mib: float
    drjit_threads: int | None
    variant: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"worker": self.worker, "wall_s": round(self.wall_s, 3),
                "peak_rss_mib": round(self.peak_rss_mib, 1), "drjit_threads": self.drjit_threads,
                "variant": self.variant}


#: The port of a scheduler address that names none (Dask's own default).
DEFAULT_SCHEDULER_PORT = 8786


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _no_scheduler(settings: ClusterSettings, error: BaseException) -> ClusterError:
    return ClusterError(f"--scheduler: no Dask scheduler answered at {settings.scheduler} within "
                        f"{settings.connect_timeout_s:g} s ({type(error).__name__}); start one with "
                        "`dask scheduler` and workers with `dask worker ADDRESS`")


def check_scheduler_answers(settings: ClusterSettings) -> None:
    """Something listens at ``settings.scheduler`` (a TCP connection, before any work).

    The client connects only when the viewpoints' tasks start, after the reference is made in this
    process (minutes for a spectral one); a wrong address should cost no work. Only ``tcp://`` and
    ``tls://`` addresses are probed; the others are left to the client.
    """
    import socket
    from urllib.parse import urlsplit

    if settings.scheduler is None or not str(settings.scheduler).startswith(("tcp://", "tls://")):
        return
    try:
        parts = urlsplit(str(settings.scheduler))
        host, port = parts.hostname, parts.port
    except ValueError as error:
        raise InputError(f"--scheduler: {settings.scheduler!r} is not a scheduler address ({error}); give e.g. "
                         "tcp://HOST:8786") from None
    if not host:
        raise InputError(f"--scheduler: {settings.scheduler!r} names no host; give e.g. tcp://HOST:8786")
    try:
        socket.create_connection((host, port or DEFAULT_SCHEDULER_PORT), timeout=settings.connect_timeout_s).close()
    except OSError as error:
        raise _no_scheduler(settings, error) from None


def drjit_threads_per_worker(workers: int, cores: int | None = None) -> int:
    """Dr.Jit threads for each of ``workers`` local workers: an even share of the cores, at least 1.

    Dr.Jit starts one thread per core by default; N workers each doing so would run N x cores
    threads on the machine's cores and lose time to switching (and memory to N thread pools).

    Examples
    --------
    >>> drjit_threads_per_worker(2, cores=16)
    8
    >>> drjit_threads_per_worker(4, cores=2)
    1
    """
    cores = cores if cores is not None else (os.cpu_count() or 1)
    return max(1, cores // max(1, workers))


#: The environment variable that sets how many viewpoints a run here calibrates and sweeps at once.
VIEWPOINT_PROCESSES_VARIABLE = "GRASSPIXEL_VIEWPOINT_PROCESSES"


def viewpoint_processes(environ: Any = None, cores: int | None = None) -> int:
    """How many viewpoints ``grasspixel run`` and ``demo`` calibrate and sweep at once, each in a
    process of its own, without a cluster: ``GRASSPIXEL_VIEWPOINT_PROCESSES`` when set, else 2 on a
    machine of 2 cores or more (the twin's Python between renders uses one core; two viewpoints
    keep two busy, issue 23), else 1. Each process keeps Dr.Jit's thread count, so the numbers do
    not depend on it.

    Examples
    --------
    >>> viewpoint_processes({}, cores=2), viewpoint_processes({}, cores=1)
    (2, 1)
    >>> viewpoint_processes({"GRASSPIXEL_VIEWPOINT_PROCESSES": "1"}, cores=16)
    1
    >>> viewpoint_processes({"GRASSPIXEL_VIEWPOINT_PROCESSES": "two"})
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: GRASSPIXEL_VIEWPOINT_PROCESSES: 'two' is not allowed; allowed: an integer >= 1
    """
    environ = os.environ if environ is None else environ
    value = environ.get(VIEWPOINT_PROCESSES_VARIABLE, "")
    if not value:
        cores = available_cores() if cores is None else int(cores)
        return 2 if cores >= 2 else 1
    try:
        count = int(value)
    except ValueError:
        count = 0
    if count < 1:
        raise InputError(f"{VIEWPOINT_PROCESSES_VARIABLE}: {value!r} is not allowed; allowed: an integer >= 1")
    return count


def peak_rss_mib() -> float:
    """Peak resident memory of this process so far, in MiB (``getrusage``; kB on Linux, B on macOS)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024.0 * 1024.0) if sys.platform == "darwin" else peak / 1024.0


def _drjit_threads_plugin(threads: int | None) -> Any:
    """A Dask worker plugin that sets Dr.Jit's thread count on every worker, new ones included."""
    from distributed import WorkerPlugin

    class DrJitThreads(WorkerPlugin):
        name = "grasspixel-drjit-threads"

        def __init__(self, threads: int | None) -> None:
            self.threads = threads

        def setup(self, worker: Any) -> None:
            # Only the variable: importing Dr.Jit here, before the render stage has pointed it at
            # LLVM (DRJIT_LIBLLVM_PATH), would leave the worker with scalar_rgb only.
            threads = self.threads or max(1, (os.cpu_count() or 1) // max(1, worker.state.nthreads))
            os.environ["GRASSPIXEL_DRJIT_THREADS"] = str(threads)

    return DrJitThreads(threads)


def apply_drjit_threads() -> int | None:
    """Apply ``GRASSPIXEL_DRJIT_THREADS`` to Dr.Jit; returns the count in force (None: not set).

    A worker plugin sets it on every worker; a serial run applies it too when the user sets it. Dr.Jit
    adds a pixel's samples in an order that depends on its thread count, so runs with other counts
    differ in the last bits of a render, and a calibration can carry that to about 1e-4 in L*a*b*
    (measured: a serial run on 2 threads against 2 single-threaded workers); runs with the same
    count give the same numbers to the last digit (``tests/test_experiment_distributed_run.py``).

    Mitsuba is set up first (:func:`grasspixel.render.backend.ensure_mitsuba`), so that the worker
    selects its variant exactly as a serial run does (LLVM found, ``llvm_ad_rgb``).
    """
    value = os.environ.get("GRASSPIXEL_DRJIT_THREADS")
    if not value:
        return None
    from grasspixel.render.backend import ensure_mitsuba

    ensure_mitsuba()
    import drjit

    drjit.set_thread_count(int(value))
    return int(drjit.thread_count())


def _run_task(function: Callable[[Any], Any], task: Any) -> tuple[Any, TaskCost]:
    """Run one task on a worker and measure it (top-level, so Dask can pickle it by reference)."""
    threads = apply_drjit_threads()
    started = time.perf_counter()
    result = function(task)
    try:
        from distributed import get_worker

        name = str(get_worker().name)
    except (ImportError, ValueError):
        name = "local"
    from grasspixel.render.backend import active_variant

    return result, TaskCost(name, time.perf_counter() - started, peak_rss_mib(), threads, active_variant())


@contextlib.contextmanager
def _quiet_logger(name: str) -> Iterator[dict[str, bool]]:
    """Only CRITICAL records of logger ``name`` and of every logger below it (Dask configures some,
    e.g. ``distributed.client``, with levels of their own) while the block runs; the block can set
    ``state["keep"]`` to leave them quiet (a lost scheduler: the client's reconnection attempts
    still log while the process ends)."""
    import logging

    names = [name] + [n for n in logging.root.manager.loggerDict if n.startswith(name + ".")]
    levels = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL)
    state = {"keep": False}
    try:
        yield state
    finally:
        if not state["keep"]:
            for n, level in levels.items():
                logging.getLogger(n).setLevel(level)


@contextlib.contextmanager
def _client(settings: ClusterSettings, console: Any) -> Iterator[Any]:
    """``(client, quiet)``: a ``distributed.Client`` on a new local cluster or on the given
    scheduler, and the state of the quieted Dask loggers (:func:`_quiet_logger`)."""
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError as error:  # pragma: no cover - dask is the `cluster` extra
        raise ClusterError(f"--workers/--scheduler need dask.distributed, which cannot be imported ({error}); "
                           "install it with pip install 'grasspixel[cluster]'") from None

    with contextlib.ExitStack() as stack:
        # Dask logs every failed reconnection with its traceback; the run says what happened in
        # one line of its own (ClusterError), so only critical records get through.
        quiet = stack.enter_context(_quiet_logger("distributed"))
        stack.enter_context(dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_WORKER_DEATHS,
                                             "distributed.worker.daemon": False,
                                             "distributed.admin.system-monitor.gil.enabled": False}))
        if settings.workers is not None:
            threads = settings.drjit_threads or drjit_threads_per_worker(settings.workers)
            cluster = stack.enter_context(LocalCluster(
                n_workers=settings.workers, threads_per_worker=1, processes=True,
                memory_limit=settings.memory_limit, dashboard_address=settings.dashboard_address,
                silence_logs=40))
            client = stack.enter_context(Client(cluster))
            address = "a local cluster of {} workers x {} Dr.Jit threads".format(settings.workers, threads)
        else:
            threads = settings.drjit_threads
            try:
                client = stack.enter_context(Client(settings.scheduler, timeout=settings.connect_timeout_s))
            except (OSError, TimeoutError) as error:
                raise _no_scheduler(settings, error) from None
            address = f"the Dask scheduler at {settings.scheduler}"
        client.register_plugin(_drjit_threads_plugin(threads), name="grasspixel-drjit-threads")
        if console is not None:
            link = getattr(client, "dashboard_link", None)
            console.print(f"Running on {address}; dashboard: {link or 'not available'}", soft_wrap=True)
        yield client, quiet


def map_tasks(function: Callable[[Any], Any], tasks: Sequence[Any], settings: ClusterSettings,
              *, names: Sequence[str] | None = None, console: Any = None,
              on_done: Callable[[int, Any, TaskCost], None] | None = None) -> list[tuple[Any, TaskCost]]:
    """Run ``function(task)`` for every task, here or on a Dask cluster, results in task order.

    Parameters
    ----------
    function
        A top-level (picklable) function of one task; it must be deterministic given its task.
    tasks
        The tasks (picklable).
    settings
        Where to run them; ``ClusterSettings()`` runs them here, one after the other.
    names
        Short names of the tasks for messages (default ``task 1``, ``task 2``, ...).
    console
        A ``rich`` console for the dashboard line.
    on_done
        Called as ``on_done(index, result, cost)`` as each task finishes (in completion order), for
        progress.

    Returns
    -------
    list of (result, TaskCost)
        In the order of ``tasks``.

    Raises
    ------
    ClusterError
        The cluster is unreachable or lost, or a task lost its worker more than
        :data:`ALLOWED_WORKER_DEATHS` times. A :class:`GrassPixelError` raised by a task is raised
        as it is.

    Examples
    --------
    >>> map_tasks(abs, [-2, 3], ClusterSettings())[1][0]
    3
    """
    names = list(names) if names is not None else [f"task {i + 1}" for i in range(len(tasks))]
    results: list[tuple[Any, TaskCost] | None] = [None] * len(tasks)
    if not settings.distributed:
        for index, task in enumerate(tasks):
            results[index] = _run_task(function, task)
            if on_done is not None:
                on_done(index, *results[index])
        return results  # type: ignore[return-value]
    return _map_on_cluster(function, tasks, settings, names, console, on_done)


def _map_on_cluster(function: Callable[[Any], Any], tasks: Sequence[Any], settings: ClusterSettings,
                    names: Sequence[str], console: Any,
                    on_done: Callable[[int, Any, TaskCost], None] | None) -> list[tuple[Any, TaskCost]]:
    """:func:`map_tasks` on a Dask cluster: submit every task, gather them as they finish."""
    results: list[tuple[Any, TaskCost] | None] = [None] * len(tasks)
    from distributed import as_completed
    from distributed.client import FutureCancelledError
    from distributed.comm.core import CommClosedError
    from distributed.scheduler import KilledWorker

    lost = (CommClosedError, FutureCancelledError, OSError, TimeoutError)
    with _client(settings, console) as (client, quiet):
        token = f"{os.getpid()}-{time.time_ns()}"
        futures = [client.submit(_run_task, function, task, key=f"grasspixel-{token}-{index}", pure=False)
                   for index, task in enumerate(tasks)]
        index_of = {future.key: index for index, future in enumerate(futures)}
        finished = 0
        try:
            for future in as_completed(futures):
                index = index_of[future.key]
                try:
                    results[index] = future.result()
                except KilledWorker:
                    raise ClusterError(
                        f"{names[index]}: its worker died {ALLOWED_WORKER_DEATHS + 1} times (killed, or out "
                        "of memory: see the workers' logs); finished renders are in the render cache, run the "
                        "same command again to resume") from None
                finished += 1
                if on_done is not None:
                    on_done(index, *results[index])
        except GrassPixelError:
            raise
        except lost as error:
            quiet["keep"] = True
            raise ClusterError(
                f"the Dask scheduler was lost ({type(error).__name__}) after {finished} of {len(tasks)} tasks; "
                "finished renders are in the render cache: run the same command again to resume") from None
        finally:
            with contextlib.suppress(Exception):
                client.cancel([f for f in futures if not f.done()])
    return results  # type: ignore[return-value]
