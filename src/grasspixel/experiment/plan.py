"""The plan of a run, said before the first render: what will be rendered, what is cached, how long.

``grasspixel run`` and ``demo`` print it first (an experiment file with a typo in a number once
started hours of rendering without a word). The time is ``overhead + sum(samples x rate)`` over the
renders still to do, each at the measured rate of its kind (:mod:`grasspixel.render.rates`: this
machine's record beside the render cache, or a short calibration render without one). The counts
come from two places:

- the **journal** of the last run of the same experiment (the same file contents and grasspixel
  version), in ``plans/<experiment digest>.json`` in the render cache folder: the render-cache
  keys it asked for with the kind and samples of each, the spectral reference's folder, and the
  run's overhead (its wall time less its renders). With it the plan checks which of those renders
  are in the cache now: the count is exact;
- for a first run, a count from the experiment's shape (per viewpoint: the synthetic reference,
  the calibration's renders, the sweep's windows and chart), with the windows of the first
  viewpoint as its crop makes them. The calibration's count is an estimate: the fast method decides
  when it has converged (:data:`CALIBRATION_EVALUATIONS_ESTIMATE`).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from grasspixel.render.rates import PLAN_LIMIT_S

__all__ = [
    "RunPlan",
    "make_plan",
    "record_run",
    "experiment_digest",
    "check_plan_limit",
    "check_command_limit",
    "reference_record",
    "PLAN_LIMIT_S",
    "CALIBRATION_EVALUATIONS_ESTIMATE",
    "FIRST_RUN_OVERHEAD_S",
    "SPECTRAL_RATE_FACTOR",
]

#: New window evaluations a calibration of one viewpoint typically asks for, each at every calibration
#: length (the fast method at the demo's settings: ``demo --quick`` asked the render cache for 40
#: calibration windows of two parts at two lengths over its two viewpoints; the rest were repeats).
CALIBRATION_EVALUATIONS_ESTIMATE = 5
#: Height over width of the camera's frame (1636 / 2470 px): a close-up's shape.
FRAME_ASPECT = 1636 / 2470
#: spp of a render when the experiment gives none (the quality preset's bound, as a worst case).
DEFAULT_SPP_ESTIMATE = 4096
#: Overhead of a first run on a machine without a record (scenes built, crops traced, measurements,
#: the report), seconds: a fixed part and a part per viewpoint, from ``demo --quick`` (2 viewpoints)
#: on a shared 2-core machine: 32 s besides its renders before the report, which took about 25 s
#: more (bench/plan_estimate.py); a run's own overhead replaces it in its journal and the record.
FIRST_RUN_OVERHEAD_S = (30.0, 15.0)
#: Cost per sample of the spectral reference's renders, all in (Mitsuba's spectral variant in a process
#: of its own, its scenes' loads), over the twin's per-sample cost at the run's spp, when the record
#: has none: 92 s for 7.0e6 samples against 1.6e-5 s per sample on ``demo --quick`` (2 cores).
SPECTRAL_RATE_FACTOR = 0.8


@dataclass(frozen=True)
class RunPlan:
    """What a run will do, before it does it."""

    viewpoints: int
    lengths: int
    renders: int
    cached: int
    estimate_s: float
    from_journal: bool
    stopped: bool = False  # counted from a run stopped before its end (its renders so far) and estimated
    rates: str = "measured"  # where the rates came from: "measured" (this machine's record), "calibrated"
    seats: int = 0  # seats of [display] swept on their own (no viewpoint of the run is the seat)

    @property
    def to_render(self) -> int:
        return max(0, self.renders - self.cached)

    def describe(self) -> str:
        """One sentence for the console.

        Examples
        --------
        >>> RunPlan(2, 11, 120, 30, 95.0, True).describe()
        'plan: 2 viewpoint(s) x 11 lengths: 120 renders, 30 of them in the render cache, 90 to do, about 1.6 min (from the last run of this experiment, rates measured on this machine)'
        >>> RunPlan(2, 11, 240, 0, 190.0, False, seats=2).describe().split(": ")[1]
        '2 viewpoint(s) and 2 seat(s) of the audience x 11 lengths'
        """
        source = ("from the last run of this experiment" if self.from_journal else
                  "counted from a stopped run, the rest estimated" if self.stopped else
                  "first run: counts estimated")
        rates = ("rates measured on this machine" if self.rates == "measured"
                 else "rates from a calibration render")
        approx = "" if self.from_journal else "about "
        seats = f" and {self.seats} seat(s) of the audience" if self.seats else ""
        return (f"plan: {self.viewpoints} viewpoint(s){seats} x {self.lengths} lengths: {approx}{self.renders} renders, "
                f"{self.cached} of them in the render cache, {self.to_render} to do, about "
                f"{_duration(self.estimate_s)} ({source}, {rates})")

    def as_dict(self) -> dict[str, Any]:
        return {"viewpoints": self.viewpoints, "lengths": self.lengths, "renders": self.renders,
                "cached": self.cached, "to_render": self.to_render, "estimate_s": round(self.estimate_s, 1),
                "from_journal": self.from_journal, "stopped": self.stopped, "rates": self.rates,
                **({"seats": self.seats} if self.seats else {})}


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def experiment_digest(config: Any) -> str:
    """SHA-256 (16 hex digits) of the experiment's contents and the grasspixel version."""
    from grasspixel import __version__

    text = json.dumps({"experiment": config.source, "version": __version__}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def _journal_path(cache: Any, config: Any) -> Path:
    return Path(cache.directory) / "plans" / f"{experiment_digest(config)}.json"


Work = dict[str, list[float]]  # kind -> [renders, samples, scenes loaded]


def _add(work: Work, kind: str, renders: float, samples: float, scenes: float = 0.0) -> None:
    entry = work.setdefault(kind, [0.0, 0.0, 0.0])
    entry[0] += renders
    entry[1] += samples
    entry[2] += scenes


@dataclass
class _Probe:
    """The first viewpoint's renders as the run will make them: scenes, windows and spp by kind."""

    pixel_kind: str
    chart_kind: str
    scenes: tuple[Any, Any]
    window: tuple[int, int, int, int]
    spp: int  # of one render of a window (one part)
    chart_scene: Any
    chart_crop: tuple[int, int, int, int]
    chart_spp: int  # of one render of a patch (one part)
    depth: int


def _probe(state: Any) -> tuple[_Probe, Work]:
    """The renders of a first run of ``state``'s experiment by kind, from its shape and the windows
    of its first viewpoint (their pixels scale as 1 / d**2 at the other distances)."""
    from grasspixel.measure.measurement import MIN_CHART_SPP
    from grasspixel.measure.parts import CHART_PARTS, chart_patch_crops
    from grasspixel.render.quality import chart_spp
    from grasspixel.render.service import render_kind

    config, first = state.config, state.views[0]
    measurement = _first_measurement(state)
    scene, window, chart = measurement.scene(0.0), measurement.window_px(), measurement.chart_scene
    window_px = (window[2] - window[0]) * (window[3] - window[1])
    crops = chart_patch_crops(chart)
    crop_px = sum((c[2] - c[0]) * (c[3] - c[1]) for c, _ in crops)
    spp, parts = config.spp or DEFAULT_SPP_ESTIMATE, measurement.settings.part_count
    chart_total = CHART_PARTS * math.ceil(max(MIN_CHART_SPP, chart_spp(spp, window, chart.chart_patch_boxes_px))
                                          / CHART_PARTS)
    lengths, calibration_lengths = len(config.lengths_mm), len(config.calibration_lengths_mm)
    probe = _Probe(render_kind(config.engine, scene), render_kind(config.engine, chart),
                   (scene, measurement.scene(float(config.lengths_mm[-1]))), window, max(1, spp // parts), chart,
                   crops[0][0], chart_total // CHART_PARTS, measurement.settings.depth_for(scene))
    reference = getattr(config.synthetic_reference, "kind", None)
    work: Work = {}
    evaluations = CALIBRATION_EVALUATIONS_ESTIMATE * calibration_lengths if config.has_reference else 0
    for view in state.views:
        scale = (first.distance_m / view.distance_m) ** 2
        _add(work, probe.pixel_kind, (lengths + evaluations) * parts, (lengths + evaluations) * spp * window_px * scale,
             lengths + calibration_lengths * bool(evaluations))
        _add(work, probe.chart_kind, CHART_PARTS * len(crops), chart_total * crop_px * scale, 1)
        if reference == "rgb":  # the twin's photos: two renders a length, and its chart
            _add(work, probe.pixel_kind, 2 * lengths, lengths * spp * window_px * scale, lengths)
            _add(work, probe.chart_kind, CHART_PARTS * len(crops), chart_total * crop_px * scale, 1)
    for distance_m in _new_seat_distances(config):  # the audience's seats that are no viewpoint: a sweep each
        scale = (first.distance_m / distance_m) ** 2
        _add(work, probe.pixel_kind, lengths * parts, lengths * spp * window_px * scale, lengths)
        _add(work, probe.chart_kind, CHART_PARTS * len(crops), chart_total * crop_px * scale, 1)
    if reference == "spectral":
        _add(work, f"spectral-reference:{config.material_model}", *_spectral_work(state, measurement))
    if getattr(config, "closeups", False) and config.closeup_lengths_mm:
        count, width = len(config.closeup_lengths_mm), config.closeup_width_px
        _add(work, probe.pixel_kind, count, count * config.closeup_spp * width * round(width * FRAME_ASPECT), count)
    return probe, work


def _new_seat_distances(config: Any) -> list[float]:
    """The distance of each seat of ``[display]`` that needs a sweep of its own."""
    if getattr(config, "display", None) is None:
        return []
    from grasspixel.experiment.audience import new_seats

    return [planned.view.distance_m for planned in new_seats(config)]


def _first_measurement(state: Any) -> Any:
    from grasspixel.measure.measurement import ViewpointMeasurement
    from grasspixel.scene import Viewpoint

    first, simulator = state.views[0], state.simulator
    return ViewpointMeasurement(state.environments[first.room],
                                Viewpoint(first.distance_m, first.angle_deg, height_m=simulator.height_m),
                                simulator.sampling, design=simulator.design, materials=simulator.materials,
                                pixel_top_height_m=simulator.pixel_top_height_m)


def _spectral_work(state: Any, measurement: Any) -> tuple[float, float]:
    """(renders, samples) of the spectral reference's photographs: every length's seen pixel and the
    chart window, per viewpoint."""
    from grasspixel.measure.crop import seen_pixel_window_px
    from grasspixel.reference.photograph import ReferenceSettings

    spec, first = state.config.synthetic_reference, state.views[0]
    seen = seen_pixel_window_px(measurement.scene(0.0))
    chart = measurement.chart_scene.chart_window_px
    per_view = (len(state.config.lengths_mm) * int(spec.spp) * (seen[2] - seen[0]) * (seen[3] - seen[1])
                + ReferenceSettings().chart_spp * (chart[2] - chart[0]) * (chart[3] - chart[1]))
    samples = sum(per_view * (first.distance_m / v.distance_m) ** 2 for v in state.views)
    return len(state.views) * (len(state.config.lengths_mm) + 1), samples


def _spectral_reference_cached(state: Any, folder: str | None = None) -> bool:
    """Whether the spectral reference's photographs named by the journal are complete in the cache."""
    return folder is not None and (Path(state.cache.directory) / folder / "complete.json").is_file()


class _Rates:
    """The rate of each kind for one plan: the machine's record, else calibration renders of the
    run's own first viewpoint (made once per plan, only for a kind the plan needs)."""

    def __init__(self, state: Any, calibrate: bool, probe: "_Probe | None" = None) -> None:
        from grasspixel.render.rates import RenderRates

        self.state, self.calibrate, self.probe = state, calibrate, probe
        self.record = RenderRates.load(state.cache.directory)
        self.measured: dict[str, Any] = {}  # kind -> CalibratedRate, measured now

    def seconds(self, work: Work) -> float:
        return sum(self.cost(kind, renders, samples, scenes) for kind, (renders, samples, scenes) in work.items())

    def cost(self, kind: str, renders: float, samples: float, scenes: float) -> float:
        recorded = self.record.seconds_per_sample(kind)
        if recorded is not None:  # all in: the loads of the run that measured it are in its seconds
            return samples * recorded
        engine, _, model = kind.partition(":")
        if engine == "spectral-reference":  # its process, all in, per sample over the twin's own
            twin = self._calibrated(f"{self.state.config.engine}:{model}")
            return renders * twin.render_s + samples * twin.sample_s * SPECTRAL_RATE_FACTOR
        return self._calibrated(kind).seconds(renders, samples, scenes)

    def _calibrated(self, kind: str) -> Any:
        from grasspixel.render.rates import CalibratedRate

        if kind not in self.measured:
            recorded = self.record.seconds_per_sample(kind)
            if recorded is not None:
                self.measured[kind] = CalibratedRate(0.0, 0.0, recorded)
            elif not self.calibrate:  # only to tell hours from minutes
                self.measured[kind] = CalibratedRate(0.0, 0.0, FALLBACK_SECONDS_PER_SAMPLE)
            else:
                from grasspixel.render.rates import calibration_rate

                probe = self.probe or _probe(self.state)[0]
                self.probe = probe
                engine = kind.partition(":")[0]
                if kind.endswith(":chart"):
                    scenes, window, spp = (probe.chart_scene, probe.chart_scene), probe.chart_crop, probe.chart_spp
                else:
                    scenes, window, spp = probe.scenes, probe.window, probe.spp
                self.measured[kind] = calibration_rate(scenes, window, spp, engine, probe.depth)
        return self.measured[kind]

    @property
    def source(self) -> str:
        return "calibrated" if any(self.record.seconds_per_sample(k) is None for k in self.measured) else "measured"


def make_plan(state: Any, calibrate: bool = True) -> RunPlan:
    """The plan of running ``state``'s experiment (a :class:`~grasspixel.experiment.records.RunState`)
    with its render cache (see the module docstring); ``calibrate`` False: no calibration render
    (a rough rate where the record has none)."""
    config, cache = state.config, state.cache
    views, lengths = len(state.views), len(config.lengths_mm)
    seats = len(_new_seat_distances(config))
    journal = _read_journal(_journal_path(cache, config))
    if journal is not None and journal["finished"]:
        todo: Work = {}
        for key, (kind, samples) in journal["work"].items():
            if not cache.has(key):
                _add(todo, kind, 1, samples)
        renders = len(journal["keys"])
        cached = renders - int(sum(entry[0] for entry in todo.values()))
        reference = journal.get("reference") or {}
        if reference and not _spectral_reference_cached(state, reference.get("folder")):
            renders += int(reference["renders"])  # complete, the photographs are one folder, not asked for
            _add(todo, reference["kind"], reference["renders"], reference["samples"])
        rates = _Rates(state, calibrate)
        seconds = journal["overhead_s"] + rates.seconds(todo)
        return RunPlan(views, lengths, renders, cached, seconds, True, rates=rates.source, seats=seats)
    probe, work = _probe(state)
    rates = _Rates(state, calibrate, probe)
    estimated = int(round(sum(entry[0] for entry in work.values())))
    overhead = (rates.record.overhead_s if rates.record.overhead_s is not None
                else FIRST_RUN_OVERHEAD_S[0] + FIRST_RUN_OVERHEAD_S[1] * views)
    seconds = rates.seconds(work)
    if journal is None:
        return RunPlan(views, lengths, estimated, 0, overhead + seconds, False, rates=rates.source, seats=seats)
    # a stopped run: what it asked for is counted (and what of it is cached), the rest estimated
    keys = journal["keys"]
    cached = sum(1 for key in keys if cache.has(key))
    total = max(estimated, len(keys))
    return RunPlan(views, lengths, total, cached, overhead + seconds * (total - cached) / max(1, total), False,
                   stopped=True, rates=rates.source, seats=seats)


def _read_journal(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(data, dict) and isinstance(data.get("keys"), list)
            and all(isinstance(k, str) for k in data["keys"])):
        return None
    work = data.get("work") if isinstance(data.get("work"), dict) else {}
    try:
        data["work"] = {str(k): (str(v[0]), float(v[1])) for k, v in work.items()}
        data["overhead_s"] = max(0.0, float(data.get("overhead_s", 0.0)))
    except (TypeError, ValueError, IndexError):
        return None
    data.setdefault("finished", True)  # journals before the key existed were written at a run's end
    return data


def record_run(state: Any, wall_s: float, finished: bool = True, overlapped: bool = False) -> Path | None:
    """Write the journal of a run (the keys it asked for with their kind and samples, the spectral
    reference's folder, its overhead) and, for a finished run, add its costs to the machine's rate
    record; ``finished`` False for a run stopped before its end (Ctrl-C), whose keys are only those
    it got to. ``overlapped``: renders of several processes ran at once (the spectral photographs
    beside the twin, viewpoints in processes of their own), so that their seconds add up to more
    than the wall time they took and the wall time less them is no overhead: the record's overhead
    (else the first-run default) is kept.

    A journal that cannot be written (a read-only cache folder) is skipped: it only improves the
    next plan.
    """
    from grasspixel.fileio import write_json
    from grasspixel.render.rates import RenderRates

    config, cache = state.config, state.cache
    keys = list(dict.fromkeys(cache.keys_used))
    costs = dict(cache.costs)
    rendered_s = sum(c.seconds for c in costs.values())
    overhead = max(0.0, float(wall_s) - rendered_s)
    reference = getattr(state, "reference_record", None)
    rates = RenderRates.load(cache.directory)
    if overlapped:
        overhead = (rates.overhead_s if rates.overhead_s is not None
                    else FIRST_RUN_OVERHEAD_S[0] + FIRST_RUN_OVERHEAD_S[1] * len(getattr(state, "views", ())))
    if finished:
        rates.update(costs)
        if getattr(state, "cluster", None) is None and not overlapped:  # else the renders' seconds overlap
            rates.overhead_s = overhead
        rates.save()
    try:
        return write_json(_journal_path(cache, config), {
            "experiment": config.name, "keys": keys,
            "work": {k: list(cache.work[k]) for k in keys if k in cache.work},
            "reference": reference, "overhead_s": round(overhead, 2), "wall_s": round(float(wall_s), 2),
            "renders": int(cache.stats.misses), "cache_hits": int(cache.stats.hits), "finished": bool(finished)})
    except OSError:
        return None


def reference_record(state: Any, settings: dict[str, Any]) -> dict[str, Any] | None:
    """What the journal keeps of a spectral reference (its folder in the render cache, its renders'
    kind, count and samples), from the reference step's ``settings``; None for another kind."""
    if settings.get("kind") != "spectral" or not settings.get("key"):
        return None
    kind = f"spectral-reference:{state.config.material_model}"
    cost = state.cache.costs.get(kind)
    previous = (_read_journal(_journal_path(state.cache, state.config)) or {}).get("reference") or {}
    if cost is None and previous.get("kind") != kind:
        return None  # photographed before journals named it: nothing to count
    renders = cost.renders if cost is not None else previous["renders"]
    samples = cost.samples if cost is not None else previous["samples"]
    return {"folder": f"spectral-reference/{settings['key'][:24]}", "kind": kind, "renders": int(renders),
            "samples": int(samples)}


def check_plan_limit(plan: RunPlan, yes: bool, option: str = "--yes") -> None:
    """Refuse a plan above :data:`PLAN_LIMIT_S` unless ``yes``: an InputError that says the estimate.

    Examples
    --------
    >>> check_plan_limit(RunPlan(1, 3, 10, 0, 60.0, False), yes=False)
    >>> check_plan_limit(RunPlan(1, 3, 10, 0, 90000.0, False), yes=False)
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: plan: about 10 renders, about 25.0 h, more than the 2 h that runs without asking; give --yes to start it
    """
    from grasspixel.errors import InputError

    if plan.estimate_s > PLAN_LIMIT_S and not yes:
        raise InputError(f"plan: about {plan.to_render} renders, about {_duration(plan.estimate_s)}, more than the "
                         f"{PLAN_LIMIT_S / 3600:g} h that runs without asking; give {option} to start it")


#: Pixels of the pixel window at 1 m (70 x 40 px at 2 m; the window's area falls as 1 / d**2): the
#: size a command without a plan (sweep, calibrate, sensitivity) assumes for its limit.
WINDOW_PIXELS_AT_1M = 11200
#: Seconds per sample where the machine's record has no rate of the kind: the thin model's on a
#: 2-core machine, all in (bench/plan_estimate.py); only to tell hours from minutes.
FALLBACK_SECONDS_PER_SAMPLE = 2.0e-6


def check_command_limit(windows: int, spp: int, distance_m: float, kind: str, cache_dir: Any, yes: bool,
                        what: str) -> None:
    """The limit of :func:`check_plan_limit` for a command without a run's plan: ``windows``
    renders of the pixel window at ``distance_m`` and ``spp``, at the record's rate of ``kind``.

    Examples
    --------
    >>> check_command_limit(22, 16, 1.0, "mitsuba:thin", "/nonexistent", False, "sweep")
    >>> check_command_limit(22, 2_000_000, 1.0, "mitsuba:thin", "/nonexistent", False, "sweep")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: sweep: about 22 renders at 2000000 spp, about 273.8 h, more than the 2 h that runs without asking; give --yes to start it
    """
    from grasspixel.errors import InputError
    from grasspixel.render.cache import default_cache_dir
    from grasspixel.render.rates import RenderRates

    rates = RenderRates.load(cache_dir if cache_dir is not None else default_cache_dir())
    rate = rates.seconds_per_sample(kind) or FALLBACK_SECONDS_PER_SAMPLE
    seconds = windows * spp * WINDOW_PIXELS_AT_1M / max(distance_m, 0.25) ** 2 * rate
    if seconds > PLAN_LIMIT_S and not yes:
        raise InputError(f"{what}: about {windows} renders at {spp} spp, about {_duration(seconds)}, more than the "
                         f"{PLAN_LIMIT_S / 3600:g} h that runs without asking; give --yes to start it")
