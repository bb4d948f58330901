"""One viewpoint as a task of its own: its reference, calibration and sweep in one process.

A Dask worker runs :func:`run_view_task` (:mod:`grasspixel.experiment.distributed`); the task carries
the experiment's chain, whose replaced steps travel with it, so a worker runs the same steps with the
same seeds as a serial run and its results are the same.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from grasspixel.experiment.progress import SilentProgress
from grasspixel.experiment.records import Calibration, Reference, SweepOutcome
from grasspixel.scene.camera import Viewpoint

__all__ = ["ViewTask", "ViewResult", "run_view_task"]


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
    stats = state.cache.stats
    return ViewResult(reference, calibration, sweeps, {"hits": stats.hits, "misses": stats.misses,
                                                       "corrupt": stats.corrupt, "writes": stats.writes})
