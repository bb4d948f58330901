"""One viewpoint as a task of its own: its reference, calibration and sweep in one process.

A Dask worker runs :func:`run_view_task` (:mod:`grasspixel.experiment.distributed`); the task carries
the experiment's chain, whose replaced steps travel with it, so a worker runs the same steps with the
same seeds as a serial run and its results are the same.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from grasspixel.experiment.progress import SilentProgress
from grasspixel.experiment.records import Calibration, Reference, SweepOutcome
from grasspixel.scene.camera import Viewpoint

__all__ = ["ViewTask", "ViewResult", "run_view_task", "run_view_task_here", "merge_task_cache"]


@dataclass(frozen=True)
class ViewTask:
    """One viewpoint's steps 1-3 (or step 1 only), as a worker runs them.

    ``chain`` is the experiment's chain (its replaced steps travel with it: Dask pickles them);
    ``cache_dir`` the render cache, which the worker writes as each render finishes.
    """

    chain: Any  # the experiment's ExperimentChain (its replaced steps travel with it)
    view: Viewpoint  # with its room
    out_dir: str
    cache_dir: str
    reference_only: bool = False
    reference: "Reference | None" = None  # made by the client (CLIENT_REFERENCE_METHODS)


@dataclass
class ViewResult:
    """What a :class:`ViewTask` returns to the client."""

    reference: Reference
    calibration: Calibration
    sweeps: list[SweepOutcome]
    cache_stats: dict[str, int]
    #: The keys the task asked of the render cache, in order, with their kind and samples, and
    #: what its renders cost by kind (``[renders, samples, seconds]``): the client's plan journal.
    cache_record: dict[str, Any] = field(default_factory=dict)


def run_view_task(task: ViewTask) -> ViewResult:
    """Run one viewpoint's reference, calibration and sweep (or only its reference) in this
    process, with the same steps and seeds as a serial run, so its results are the same."""
    chain = task.chain
    state = chain.prepare(task.out_dir, task.cache_dir, SilentProgress())
    state.views = [task.view]
    reference = task.reference if task.reference is not None else chain.reference(state)
    calibration, sweeps = Calibration(), []
    if not task.reference_only:
        calibration, sweeps = chain.calibrate_and_sweep(state, reference)
    cache = state.cache
    stats = cache.stats
    record = {"keys": list(cache.keys_used), "work": dict(cache.work),
              "costs": {kind: [c.renders, c.samples, c.seconds] for kind, c in cache.costs.items()}}
    return ViewResult(reference, calibration, sweeps, {"hits": stats.hits, "misses": stats.misses,
                                                       "corrupt": stats.corrupt, "writes": stats.writes}, record)


def run_view_task_here(task: ViewTask) -> ViewResult:
    """:func:`run_view_task` in a process of the runner's own pool
    (:meth:`~grasspixel.experiment.runner.ExperimentChain.calibrate_and_sweep_in_processes`), with
    Dr.Jit's threads set as the parent set them (``GRASSPIXEL_DRJIT_THREADS``)."""
    from grasspixel.experiment.distributed import apply_drjit_threads

    apply_drjit_threads()
    return run_view_task(task)


def merge_task_cache(cache: Any, result: ViewResult, costs: bool = True) -> int:
    """Add a task's render-cache counters and keys to the client's ``cache`` (so that its journal
    and summary are a serial run's); with ``costs``, its renders' costs too. Returns the number of
    keys new to ``cache`` (the progress display's units)."""
    from grasspixel.render.cache import RenderCost

    for name, value in result.cache_stats.items():
        setattr(cache.stats, name, getattr(cache.stats, name) + value)
    record = result.cache_record
    keys = record.get("keys", [])
    new = len(set(keys) - set(cache.keys_used))
    cache.keys_used.extend(keys)
    cache.work.update(record.get("work", {}))
    for kind, (renders, samples, seconds) in (record.get("costs", {}) if costs else {}).items():
        cost = cache.costs.setdefault(kind, RenderCost())
        cost.renders, cost.samples, cost.seconds = cost.renders + renders, cost.samples + samples, cost.seconds + seconds
    return new
