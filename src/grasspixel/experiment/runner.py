"""The runner: the paper's whole Section 5 for every environment and viewpoint of an experiment.

:class:`ExperimentChain` chains named steps, as pvlib's ``ModelChain`` does; each is a method with
typed inputs and outputs (the records of :mod:`grasspixel.experiment.records`) and each can be replaced by a callable of the same
signature (``ExperimentChain(config, reference=my_reference)``):

1. ``reference`` (:class:`RunState` -> :class:`Reference`): the measurements to compare with, made by
   the method of :data:`grasspixel.experiment.references.REFERENCE_METHODS` that the experiment asks for: read from the Lab and chart
   tables (``"measurements"``), or made by the simulator from hidden materials with camera
   perturbations (``"rgb"``, a *synthetic* reference as the demo uses; every output then says so);
   none in prediction mode;
2. ``calibrate`` (evaluators by viewpoint -> :class:`Calibration`): fit M_Y, M_G to the reference at
   the calibration lengths D (Section 4.3), per viewpoint, or jointly with
   :func:`grasspixel.calibrate.joint.calibrate_joint` and the held-out viewpoints predicted (beyond
   the paper);
3. ``sweep`` (one viewpoint -> :class:`SweepOutcome`): render and measure every length with the
   calibrated materials, corrected to the reference chart (Section 4.2); in prediction mode with the
   default materials, corrected to the datasheet chart;
4. ``compare`` (-> :class:`Comparison`): Table 3 (dE00 per length, mean and max) and the chart check
   (mean dE00 of the 24 patches, real vs CG after correction, Section 5.1.2);
5. ``map`` (-> :class:`Mapping`): the colour-scale mappings of CG and reference (Section 5.3.1) and
   their comparison (Section 5.3.2);
   ``closeups`` (optional, ``[report] closeups``): close oblique pictures of the pixel at a few lengths;
   ``audience`` (optional, ``[display]``): one sweep per seat of the seating area through step 3
   (a seat that is a viewpoint reuses its sweep), each seat's own control table and the one
   table the audience shares (:mod:`grasspixel.experiment.audience`);
6. ``report``: figures and ``report.html`` from the results directory (:mod:`grasspixel.report`).

Per viewpoint, each viewpoint is calibrated, swept and its loaded scenes released before the next,
so memory stays bounded; a joint fit needs every viewpoint's evaluator at once. The result files
are written (atomically, through the one writer of each table in :mod:`grasspixel.tables`) after
the ``map`` step, the report last. Every render goes through the content-hash render cache, so a run
stopped at any moment (Ctrl-C, ``kill -9``) and started again redoes no finished render.
"""

from __future__ import annotations

import datetime as dt
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from grasspixel.errors import ConfigError
from grasspixel.experiment.audience import new_seats
from grasspixel.experiment.config import ExperimentConfig
from grasspixel.experiment.plan import check_plan_limit, make_plan, record_run, reference_record
from grasspixel.experiment.progress import RunProgress, interrupt_message
from grasspixel.experiment.records import (CHART_CHECK_LIMIT_DELTA_E, Calibration,
                                           Comparison, Key, Mapping, Reference, RunState, RunSummary,
                                           SimulatorSettings, SweepOutcome)
from grasspixel.experiment.references import (CLIENT_REFERENCE_METHODS, REFERENCE_METHODS, prediction_target,
                                              reference_labs_at, reference_method, settle_reference)
from grasspixel.experiment.results import manifest, write_results
from grasspixel.experiment.store import clean_up_interrupted, new_run_id, staged_results
from grasspixel.experiment.tasks import ViewResult, ViewTask, merge_task_cache, run_view_task, run_view_task_here
from grasspixel.fileio import write_json
from grasspixel.scene.camera import Viewpoint

__all__ = ["ExperimentChain", "run_experiment"]


Step = Callable[..., Any]


class ExperimentChain:
    """The paper's Section 5 as a chain of named, swappable steps (pvlib's ``ModelChain`` style).

    Parameters
    ----------
    config
        A validated experiment (:func:`grasspixel.experiment.load_experiment`).
    reference, calibrate, sweep, compare, map, closeups, audience, report
        Replacements of the steps of the same name: callables with the signature of the method
        (without ``self``). None keeps the method.

    Examples
    --------
    A reference of one's own instead of the experiment's (here: the measured tables read some other
    way) is one argument::

        chain = ExperimentChain(config, reference=lambda state: my_reference(state))
        summary = chain.run(out_dir="results/mine")
    """

    STEPS = ("reference", "calibrate", "sweep", "compare", "map", "closeups", "audience", "report")

    def __init__(self, config: ExperimentConfig, *, reference: Step | None = None, calibrate: Step | None = None,
                 sweep: Step | None = None, compare: Step | None = None, map: Step | None = None,
                 closeups: Step | None = None, audience: Step | None = None, report: Step | None = None) -> None:
        self.config = config
        replacements = dict(reference=reference, calibrate=calibrate, sweep=sweep, compare=compare, map=map,
                            closeups=closeups, audience=audience, report=report)
        for name, step in replacements.items():
            if step is not None:
                if not callable(step):
                    raise ConfigError(f"{name}: a step must be callable, got {type(step).__name__}")
                setattr(self, name, step)

    # ---------------------------------------------------------------------------------------- steps

    def reference(self, state: RunState) -> Reference:
        """Step 1: the reference measurements, by the method of :data:`REFERENCE_METHODS` the
        experiment asks for (an empty :class:`Reference` in prediction mode)."""
        name = reference_method(state.config)
        if name is None:
            return Reference()
        if name not in REFERENCE_METHODS:
            raise ConfigError(f"synthetic_reference.kind: {name!r} is not available; allowed: "
                              f"{', '.join(k for k in REFERENCE_METHODS if k != 'measurements')}")
        return REFERENCE_METHODS[name](state)

    def calibrate(self, state: RunState, evaluators: dict[Key, Any]) -> Calibration:
        """Step 2: fit M_Y, M_G (Section 4.3) with the experiment's method.

        Per viewpoint, ``evaluators`` holds one viewpoint; jointly, all of them: one pair is fitted
        by :func:`~grasspixel.calibrate.joint.calibrate_joint` on the viewpoints not held out, and
        each held-out viewpoint is predicted (:func:`~grasspixel.calibrate.joint.holdout_prediction`).
        """
        from grasspixel.calibrate import calibrate
        from grasspixel.calibrate.joint import calibrate_joint, holdout_prediction

        config = state.config
        outcome = Calibration()
        if config.calibration_mode == "per-viewpoint":
            for key, evaluator in evaluators.items():
                state.progress.describe(f"calibrate  {Viewpoint.from_key(key).label}")
                result = calibrate(evaluator, method=config.calibration_method)
                outcome.results[key] = result
                outcome.records.append(result.to_dict())
            return outcome
        fitted = [e for (_, d, a), e in evaluators.items() if (d, a) not in config.holdout]
        state.progress.describe(f"calibrate  joint over {len(fitted)} viewpoints")
        result = calibrate_joint(fitted, method=config.calibration_method)
        outcome.records.append(result.to_dict())
        for (environment, d, a), evaluator in evaluators.items():
            outcome.results[(environment, d, a)] = result
            if (d, a) in config.holdout:
                prediction = holdout_prediction(fitted + [evaluator], evaluator, method=config.calibration_method,
                                                levels=config.levels, tolerance=config.tolerance)
                outcome.holdouts.append(prediction.to_dict())
        return outcome

    def sweep(self, state: RunState, view: Viewpoint, evaluator: Any, calibration: Any | None) -> SweepOutcome:
        """Step 3: render and measure every length of one viewpoint with the calibrated materials
        (the default materials without a calibration), corrected to the reference chart, through the
        one measurement (:class:`grasspixel.measure.measurement.ViewpointMeasurement`, as
        ``grasspixel sweep`` runs it at these settings); then release its loaded scenes."""
        from grasspixel.scene import GrassMaterials
        from grasspixel.tables import ChartMeasurement, LabSeries

        seat = "" if view.height_m == state.simulator.height_m else f" h={view.height_m:g}"  # a seat's eyes
        state.progress.describe(f"sweep      {view.label}{seat}")
        simulator = evaluator.simulator
        default = GrassMaterials()
        yellow = calibration.yellow if calibration is not None else default.yellow_scattering_color
        green = calibration.green if calibration is not None else default.green_scattering_color
        result = simulator.measurement.sweep(state.lengths_mm, materials=simulator.materials_with(yellow, green),
                                             target_chart_rgb=evaluator.reference_chart_rgb, chart_image_spp=0)
        series = LabSeries(view.room, view.distance_m, view.angle_deg, np.asarray(state.lengths_mm, float),
                           result.series.labs)
        chart = ChartMeasurement(view.room, view.distance_m, view.angle_deg,
                                 tuple(evaluator.target.chart.patch_ids), result.chart.rgb)
        residual = np.asarray(evaluator.correction.residual_delta_e, float)  # fitted before the scenes go
        simulator.release()
        return SweepOutcome(view, series, chart, residual, dict(zip(state.lengths_mm, result.windows)),
                            list(result.noise_de00))

    def compare(self, state: RunState, reference: Reference, sweeps: Sequence[SweepOutcome]) -> Comparison:
        """Step 4: Table 3 (dE00 of CG against the reference per length, Section 5.2) and the chart
        check (Section 5.1.2) of every viewpoint with a reference."""
        from grasspixel.mapping import compare_series
        from grasspixel.tables import ChartCheck

        outcome = Comparison()
        for sweep in sweeps:
            key = sweep.view.key
            if key not in reference.series:
                continue
            cg = sweep.series
            outcome.series[key] = compare_series(cg.labs, reference_labs_at(reference.series[key], cg.lengths_mm),
                                                 cg.lengths_mm)
            residual = sweep.chart_residual_delta_e
            outcome.chart_checks.append(ChartCheck(*key, float(residual.mean()), float(residual.max()),
                                                   CHART_CHECK_LIMIT_DELTA_E))
        return outcome

    def map(self, state: RunState, reference: Reference, sweeps: Sequence[SweepOutcome],
            comparison: Comparison) -> Mapping:
        """Step 5: the colour-scale mapping of the CG and reference series (Section 5.3.1, Eq. 4) and,
        per viewpoint with a reference, whether the CG choices fall in the real lists (5.3.2)."""
        from grasspixel.mapping import color_scale_mapping, compare_mappings
        from grasspixel.tables import ViewpointComparison, ViewpointMapping

        config = state.config
        outcome = Mapping()
        if config.bands is not None:  # a study's bands, checked when the experiment was read
            from grasspixel.uncertainty.study import read_study

            outcome.bands, outcome.next_measurements = read_study(config.bands, config.levels)
        for sweep in sweeps:
            key, lengths = sweep.view.key, sweep.series.lengths_mm
            cg = color_scale_mapping(lengths, sweep.series.labs, config.levels, config.tolerance)
            outcome.mappings.append(ViewpointMapping("cg", *key, cg))
            if key not in reference.series:
                continue
            real_labs = reference_labs_at(reference.series[key], lengths)
            real = color_scale_mapping(lengths, real_labs, config.levels, config.tolerance)
            outcome.mappings.append(ViewpointMapping("real", *key, real))
            outcome.comparisons.append(ViewpointComparison(*key, comparison.series[key], cg, real,
                                                           compare_mappings(cg, real)))
        return outcome

    def closeups(self, state: RunState, calibration: Calibration) -> dict[float, np.ndarray]:
        """Optional step (``[report] closeups``, ``run --closeups``): close oblique pictures of the
        pixel (:func:`grasspixel.scene.camera.closeup_view`, as ``grasspixel render --closeup``) at
        ``closeup_lengths_mm``, ``closeup_width_px`` wide at ``closeup_spp``, in the run's first
        environment, across the slits (theta 0) from :data:`~grasspixel.scene.camera.CLOSEUP_ELEVATION_DEG`
        above the pixel's horizon, with the first viewpoint's calibrated materials (the default
        ones in prediction mode). Rendered through the render cache and the one engine; returns the
        linear ACEScg image of each length."""
        import dataclasses

        from grasspixel.render.service import RenderService
        from grasspixel.scene import build_scene
        from grasspixel.scene.camera import CLOSEUP_ELEVATION_DEG, closeup_view

        config, first = state.config, state.views[0]
        viewpoint, camera = closeup_view(0.0, CLOSEUP_ELEVATION_DEG, config.pixel_top_height_m,
                                         config.closeup_width_px)
        materials = state.simulator.materials
        fitted = calibration.results.get(first.key)
        if fitted is not None:
            materials = dataclasses.replace(materials, yellow_scattering_color=tuple(fitted.yellow),
                                            green_scattering_color=tuple(fitted.green))
        sampling = state.simulator.sampling
        service = RenderService(sampling.engine, state.cache, max_scenes=1,
                                subsurface_reading=sampling.subsurface_reading)  # one close-up scene loaded at a time
        images: dict[float, np.ndarray] = {}
        for length in config.closeup_lengths_mm:
            state.progress.describe(f"close-up   {length:g} mm")
            scene = build_scene(state.design, float(length), viewpoint, state.environments[first.room],
                                materials, chart=None, camera=camera, pixel_top_height_m=config.pixel_top_height_m)
            images[float(length)] = service.render_window(scene, None, config.closeup_spp, config.seed,
                                                          sampling.depth_for(scene))
        service.clear()
        return images

    def audience(self, state: RunState, reference: Reference, calibration: Calibration,
                 sweeps: Sequence[SweepOutcome]) -> Any:
        """Optional step (``[display]``): every seat of the seating area swept once through the
        sweep step (:meth:`sweep`, the camera at the seat's eye height) or, where the seat is a
        viewpoint of the run, that viewpoint's sweep; then each environment's control tables
        (:func:`grasspixel.experiment.audience.audience_result`). Returns an
        :class:`~grasspixel.experiment.audience.Audience`."""
        from grasspixel.experiment.audience import SeatSweep, audience_result, seat_plan

        done = {sweep.view.key: sweep.series for sweep in sweeps}
        seats = []
        for planned in seat_plan(state.config):
            series = done.get(planned.same_as) if planned.same_as is not None else None
            if series is None:
                evaluator = self.evaluator(state, planned.view, reference, chart_of=planned.nearest)
                series = self.sweep(state, planned.view, evaluator, calibration.results.get(planned.nearest)).series
            seats.append(SeatSweep(planned, series))
        return audience_result(state.config.display, seats)

    def report(self, state: RunState) -> Path | None:
        """Step 6: figures and ``report.html`` from the results directory."""
        from grasspixel.report import build_report

        return build_report(state.out_dir)

    # ------------------------------------------------------------------------------------ the chain

    def evaluator(self, state: RunState, view: Viewpoint, reference: Reference, chart_of: Key | None = None) -> Any:
        """The evaluator of one viewpoint: its simulator (the camera at ``view.height_m``) measured
        against its reference, or, in prediction mode, against the datasheet chart
        (:func:`prediction_target`). A seat of ``[display]`` (``chart_of``: the viewpoint whose
        calibration it uses) is measured against that viewpoint's reference chart when the run has one."""
        from grasspixel.calibrate import make_evaluator_factory
        from grasspixel.calibrate.objective import CalibrationTarget

        options = state.simulator.evaluator_options()
        options["height_m"] = view.height_m
        factory = make_evaluator_factory(environment=state.environments[view.room], **options)
        if view.key in reference.series and chart_of is None:
            target = CalibrationTarget(reference.series[view.key], reference.charts[view.key],
                                       state.config.calibration_lengths_mm)
        else:
            target = prediction_target(view, state.lengths_mm, state.config.chart, reference.charts.get(chart_of))
        return factory(target)

    def calibrate_and_sweep(self, state: RunState, reference: Reference) -> tuple[Calibration, list[SweepOutcome]]:
        """Steps 2 and 3 in the order that keeps memory bounded: per viewpoint, one viewpoint after
        the other; jointly, every evaluator first, one fit, then the sweeps."""
        calibration, sweeps = Calibration(), []
        if not reference or state.config.calibration_mode == "per-viewpoint":
            if self._in_processes(state):
                return self.calibrate_and_sweep_in_processes(state, reference)
            for view in state.views:
                evaluator = self.evaluator(state, view, reference)
                if reference:
                    calibration.extend(self.calibrate(state, {view.key: evaluator}))
                sweeps.append(self.sweep(state, view, evaluator, calibration.results.get(view.key)))
            return calibration, sweeps
        evaluators = {view.key: self.evaluator(state, view, reference) for view in state.views}
        calibration.extend(self.calibrate(state, evaluators))
        for view in state.views:
            sweeps.append(self.sweep(state, view, evaluators[view.key], calibration.results.get(view.key)))
        return calibration, sweeps

    #: Viewpoints calibrated and swept at once, each in a process of its own
    #: (:meth:`calibrate_and_sweep_in_processes`); 1: one after the other in this process. ``run``
    #: sets it; the command line's default is :func:`~grasspixel.experiment.distributed.viewpoint_processes`.
    viewpoint_processes = 1

    def _in_processes(self, state: RunState) -> bool:
        """Whether steps 2 and 3 run in processes of their own: more than one viewpoint and
        process, renders to do (a process's start and imports, about 5 s of CPU each, would be
        most of a run whose renders are all cached) and a chain that can be pickled."""
        plan = getattr(state, "plan", None)
        return (self.viewpoint_processes > 1 and len(state.views) > 1 and plan is not None
                and plan.to_render > 0 and _picklable(self))

    def calibrate_and_sweep_in_processes(self, state: RunState,
                                         reference: Reference) -> tuple[Calibration, list[SweepOutcome]]:
        """Steps 2 and 3 per viewpoint, :attr:`viewpoint_processes` viewpoints at once, each in a
        process of its own (one viewpoint's task, :func:`run_view_task`, as a cluster's worker runs
        it), each submitted as soon as its reference is there (a spectral one arrives viewpoint by
        viewpoint).

        The twin's work between two renders (scenes, meshes, the calibrator, the measurement) is
        Python on one core, so one viewpoint leaves a 2-core machine half idle (issue 23); two
        overlap. Every render has its own seed and each process keeps Dr.Jit's thread count, so
        the results, merged in viewpoint order, are those of one viewpoint after the other.
        """
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        calibration, sweeps = Calibration(), []
        processes = min(int(self.viewpoint_processes), len(state.views))
        self._overlapped = True
        state.progress.describe(f"calibrate and sweep  {len(state.views)} viewpoints, {processes} at a time")
        # spawn: a fresh interpreter sets Mitsuba up as this one did (a fork would copy Dr.Jit's threads)
        with ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(run_view_task_here, ViewTask(self, view, str(state.out_dir), str(state.cache.directory),
                                                           reference=reference.subset([view.key])))
                       for view in state.views]  # subset waits for that viewpoint's reference
            for view, future in zip(state.views, futures):
                result = future.result()
                calibration.extend(result.calibration)
                sweeps.extend(result.sweeps)
                state.progress.advance(merge_task_cache(state.cache, result))
                state.progress.describe(f"calibrated and swept  {view.label}")
        return calibration, sweeps

    def prepare(self, out_dir: str | Path | None, cache_dir: str | Path | None, progress: Any) -> RunState:
        """The run's state: results directory, render cache, design, environments and viewpoints."""
        from grasspixel.render.cache import RenderCache

        config = self.config
        out = Path(out_dir) if out_dir is not None else config.output
        if out.exists() and not out.is_dir():
            raise ConfigError(f"output: {str(out)!r} exists and is not a directory")
        cache = RenderCache(cache_dir)
        design = _design(config)
        environments = {spec.name: _environment(spec, config.pixel_top_height_m) for spec in config.environments}
        views = [Viewpoint(d, a, config.camera_height_m, room=name) for name in environments
                 for d, a in config.viewpoints]
        return RunState(config=config, out_dir=out, cache=cache, design=design, environments=environments,
                        views=views, simulator=SimulatorSettings.from_config(config, design, cache),
                        progress=progress)

    def run_on_cluster(self, state: RunState, cluster: Any, console: Any) -> tuple[Reference, Calibration,
                                                                                   list[SweepOutcome]]:
        """Steps 1-3 on a Dask cluster (:mod:`grasspixel.experiment.distributed`, ``docs/cluster.md``).

        One task per viewpoint: its reference, calibration and sweep on one worker
        (:func:`run_view_task`), its scenes loaded there once and released at the end. A joint
        calibration needs every viewpoint's evaluator at once, so in ``joint`` mode the tasks make
        the references and the client calibrates and sweeps. Results are merged in viewpoint
        order, so the tables are those of a serial run.
        """
        from grasspixel.experiment.distributed import map_tasks

        joint = bool(self.config.has_reference and self.config.calibration_mode == "joint")
        given = None
        if reference_method(self.config) in CLIENT_REFERENCE_METHODS:
            given = settle_reference(self.reference(state))  # read here (tables) or made here once for all viewpoints
            state.reference_record = reference_record(state, given.settings or {})
        tasks = [ViewTask(self, view, str(state.out_dir), str(state.cache.directory), reference_only=joint,
                          reference=None if given is None else given.subset([view.key]))
                 for view in state.views]
        state.progress.describe(f"cluster    0 of {len(tasks)} viewpoints")
        done = [0]

        def on_done(index: int, result: "ViewResult", cost: Any) -> None:
            done[0] += 1
            state.progress.describe(f"cluster    {done[0]} of {len(tasks)} viewpoints")
            state.progress.advance(1)

        outcomes = map_tasks(run_view_task, tasks, cluster, names=[v.label for v in state.views], console=console,
                             on_done=on_done)
        reference, calibration, sweeps = given or Reference(), Calibration(), []
        for task, (result, cost) in zip(tasks, outcomes):
            reference.series.update(result.reference.series)
            reference.charts.update(result.reference.charts)
            reference.settings = reference.settings or result.reference.settings
            calibration.extend(result.calibration)
            sweeps.extend(result.sweeps)
            merge_task_cache(state.cache, result, costs=False)  # the renders' seconds are the workers'

        state.cluster = {
            "scheduler": cluster.scheduler,
            "workers": cluster.workers,
            "tasks": [dict(view=task.view.label, **cost.to_dict()) for task, (_, cost) in zip(tasks, outcomes)],
        }
        if joint:
            calibration, sweeps = self.calibrate_and_sweep(state, reference)
        return reference, calibration, sweeps

    def run(self, out_dir: str | Path | None = None, cache_dir: str | Path | None = None, console: Any = None,
            progress: bool = True, report: bool = True, command_hint: str = "grasspixel run",
            cluster: Any = None, yes: bool = False, viewpoint_processes: int = 1) -> RunSummary:
        """Run every step and write the results directory (see ``docs/experiment.md``); with a
        ``cluster`` (:class:`grasspixel.experiment.distributed.ClusterSettings`) steps 1-3 run on
        Dask workers (:meth:`run_on_cluster`); a plan above :data:`~grasspixel.experiment.plan.PLAN_LIMIT_S`
        runs only with ``yes``; ``viewpoint_processes`` viewpoints are calibrated and swept at once
        (:meth:`calibrate_and_sweep_in_processes`). The run is the list of its steps."""
        self.viewpoint_processes = int(viewpoint_processes)
        self._overlapped = False  # renders of different processes ran at once (the plan's overhead)
        state, console = self.start(out_dir, cache_dir, console, progress, cluster, yes)
        stopped = lambda: record_run(state, time.perf_counter() - state.started_wall_s, finished=False)  # noqa: E731
        with interrupt_message(console, command_hint, stopped), state.progress:
            if cluster is not None and cluster.distributed:
                reference, calibration, sweeps = self.run_on_cluster(state, cluster, console)
            else:
                # A spectral reference is photographed meanwhile: each viewpoint is calibrated and
                # swept as soon as its photographs are measured (PendingReference).
                reference = self.reference(state)
                calibration, sweeps = self.calibrate_and_sweep(state, reference)
                photographed = getattr(reference.series, "pending", None) is not None
                settle_reference(reference)
                self._overlapped |= photographed and not (reference.settings or {}).get("cached", True)
                state.reference_record = reference_record(state, reference.settings or {})
            closeups = self.closeups(state, calibration) if self.config.closeups else {}
            audience = (self.audience(state, reference, calibration, sweeps)
                        if self.config.display is not None else None)
        comparison = self.compare(state, reference, sweeps)
        mapping = self.map(state, reference, sweeps, comparison)
        self.write(state, console, reference, calibration, sweeps, comparison, mapping, closeups, audience)
        report_path = self.report(state) if report else None
        record_run(state, time.perf_counter() - state.started_wall_s,  # the report is part of the overhead
                   overlapped=self._overlapped)
        return RunSummary(out_dir=state.out_dir, report=report_path, renders=state.cache.stats.misses,
                          cache_hits=state.cache.stats.hits, wall_s=time.perf_counter() - state.started_wall_s,
                          synthetic_reference=self.config.synthetic_reference is not None,
                          table3=comparison.table3(), cache_corrupt=state.cache.stats.corrupt,
                          reference_kind=getattr(self.config.synthetic_reference, "kind", None),
                          viewpoints=mapping.viewpoint_summaries(comparison))

    def start(self, out_dir: str | Path | None, cache_dir: str | Path | None, console: Any, progress: bool,
              cluster: Any, yes: bool = False) -> tuple[RunState, Any]:
        """Before step 1: the run's state, a killed run's staging folders cleaned, the plan printed
        and the progress display sized to the run."""
        from rich.console import Console

        from grasspixel.experiment.distributed import apply_drjit_threads

        console = console or Console(stderr=True)
        apply_drjit_threads()  # GRASSPIXEL_DRJIT_THREADS, when the user set it (workers get it from a plugin)
        started_wall = time.perf_counter()
        state = self.prepare(out_dir, cache_dir, RunProgress(0, console, progress))
        state.started_wall_s = started_wall
        state.started = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
        state.plan = self.plan(state)
        check_plan_limit(state.plan, yes)  # before a word or a file: a refusal is one line
        for line in clean_up_interrupted(state.out_dir):  # a killed run's staging folders
            console.print(f"[yellow]{line}[/]")
        console.print(state.plan.describe(), soft_wrap=True)
        state.progress.total = self.progress_units(state, cluster)
        state.cache.on_new_key = lambda: state.progress.advance(1)  # the bar counts renders
        return state, console

    def plan(self, state: RunState) -> Any:
        """The plan printed before step 1 (:func:`grasspixel.experiment.plan.make_plan`: renders, the
        cached ones, the time from measured rates); a chain whose steps render otherwise (a closed-form
        simulator) replaces it."""
        return make_plan(state)

    def progress_units(self, state: RunState, cluster: Any) -> int:
        """The progress display's total at the start: the renders the plan counts (each render asked
        of the render cache, and each spectral photograph, is one unit); on a cluster, one unit per
        viewpoint task, the spectral reference's photographs and, in joint mode, the client's renders.
        The display ends at what was done (:meth:`RunProgress.finish`), whatever the estimate."""
        if cluster is None or not cluster.distributed:
            return state.plan.renders
        config = self.config
        total = len(state.views)
        if reference_method(config) == "spectral":  # photographed in the client
            total += len(state.views) * (len(state.lengths_mm) + 1)
        if config.has_reference and config.calibration_mode == "joint":
            total += state.plan.renders
        # the audience's own sweeps run in the client, each render one unit
        return total + len(new_seats(config)) * (len(state.lengths_mm) + 1)

    def write(self, state: RunState, console: Any, reference: Reference, calibration: Calibration,
              sweeps: Sequence[SweepOutcome], comparison: Comparison, mapping: Mapping,
              closeups: dict[float, np.ndarray], audience: Any = None) -> None:
        """After step 5: every file of the run, written into a staging folder swapped in whole
        (:mod:`grasspixel.experiment.store`), so a results directory always holds exactly one run."""
        corrupt = state.cache.stats.corrupt
        if corrupt:
            console.print(f"[yellow]{corrupt} corrupt render cache entr{'y was' if corrupt == 1 else 'ies were'} "
                          "found and rendered again.[/]")
        run_id = new_run_id()
        finished = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
        record = manifest(state, reference, state.started, finished, time.perf_counter() - state.started_wall_s)
        record.update(run_id=run_id, cache_corrupt=corrupt, plan=state.plan.as_dict())
        with staged_results(state.out_dir, run_id) as stage:
            write_results(state, reference, calibration, sweeps, comparison, mapping, directory=stage,
                          closeups=closeups, audience=audience)
            write_json(stage / "manifest.json", record)
        if reference.files is not None and Path(reference.files).parent.name.startswith("grasspixel-reference-"):
            import shutil

            shutil.rmtree(Path(reference.files).parent, ignore_errors=True)  # copied into the results


def run_experiment(
    config: ExperimentConfig,
    out_dir: str | Path | None = None,
    cache_dir: str | Path | None = None,
    console: Any = None,
    progress: bool = True,
    report: bool = True,
    command_hint: str = "grasspixel run",
    cluster: Any = None,
    yes: bool = False,
    viewpoint_processes: int = 1,
) -> RunSummary:
    """Run an experiment and write its results directory (see ``docs/experiment.md``).

    ``ExperimentChain(config).run(...)``: the default steps; build an :class:`ExperimentChain` to
    replace one.

    Parameters
    ----------
    config
        A validated experiment (:func:`grasspixel.experiment.load_experiment`).
    out_dir
        Results directory (default ``config.output``).
    cache_dir
        Render cache folder (default ``$XDG_CACHE_HOME/grasspixel``).
    console
        A ``rich.console.Console`` for messages (default: a new one on stderr).
    progress
        Show progress bars.
    report
        Build figures and ``report.html`` at the end.
    command_hint
        The command that resumes the run, for the message after Ctrl-C.
    cluster
        :class:`grasspixel.experiment.distributed.ClusterSettings`: run the viewpoints on a Dask
        cluster (``docs/cluster.md``); None runs them here.
    yes
        Start a run whose plan is above :data:`grasspixel.experiment.plan.PLAN_LIMIT_S` (else an
        InputError that says the estimate, before any work).
    viewpoint_processes
        Viewpoints calibrated and swept at once, each in a process of its own (the same results;
        ``grasspixel run`` and ``demo`` use :func:`grasspixel.experiment.distributed.viewpoint_processes`).

    Returns
    -------
    RunSummary
    """
    return ExperimentChain(config).run(out_dir=out_dir, cache_dir=cache_dir, console=console, progress=progress,
                                       report=report, command_hint=command_hint, cluster=cluster, yes=yes,
                                       viewpoint_processes=viewpoint_processes)


def _picklable(chain: ExperimentChain) -> bool:
    """Whether the chain can travel to another process (steps replaced by lambdas cannot: such a
    chain runs its viewpoints here, one after the other)."""
    import pickle

    try:
        pickle.dumps(chain)
    except Exception:  # pickle raises PicklingError, AttributeError or TypeError, by the object
        return False
    return True


def _environment(spec: Any, pixel_top_height_m: float) -> Any:
    from grasspixel.scene import environment_from_name, hdri

    if spec.preset is not None:  # the booth's lamps hang above the pixel top, wherever it stands
        return environment_from_name(spec.preset, pixel_top_height_m)
    return hdri(spec.hdri, rotation_deg=spec.rotation_deg, scale=spec.scale)


def _design(config: ExperimentConfig) -> Any:
    from grasspixel.pixel import GrassPixelDesign

    try:
        return GrassPixelDesign(**config.design_overrides)
    except TypeError as error:
        raise ConfigError(f"design: {error}") from None
