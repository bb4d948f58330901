"""The plan of a run, said before the first render: what will be rendered, what is cached, how long.

``grasspixel run`` and ``demo`` print it first (an experiment file with a typo in a number once
started hours of rendering without a word). The counts come from two places:

- the **journal** of the last run of the same experiment (the same file contents and grasspixel
  version): the render-cache keys it asked for and its wall time, kept beside the render cache in
  ``plans/<experiment digest>.json`` in the render cache folder. With it the plan says exactly how many of those renders are in
  the cache now, and estimates the time from that run's seconds per render;
- for a first run, a count from the experiment's shape (per viewpoint: the synthetic reference's
  windows and chart, the calibration's renders, the sweep's windows and chart) and a time from
  :data:`SECONDS_PER_SAMPLE`. The calibration's count is an estimate: the fast method decides when
  it has converged (:data:`CALIBRATION_RENDERS_ESTIMATE`).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "RunPlan",
    "make_plan",
    "record_run",
    "experiment_digest",
    "SECONDS_PER_SAMPLE",
    "CALIBRATION_RENDERS_ESTIMATE",
    "WINDOW_PIXELS_AT_1M",
]

#: Render cost per sample (spp x pixels) on one core, by material model, for a first run's estimate.
#: Measured from ``grasspixel demo --quick`` (thin model, 8 spp) on a 2-core machine and the render
#: benchmark of docs/rendering.md (coated sub-surface model: 5.8 to 17.8 us per sample): rough, only
#: to tell minutes from hours.
SECONDS_PER_SAMPLE = {"thin": 2.0e-6, "refractive": 8.0e-6, "subsurface": 12.0e-6}
#: Renders a calibration of one viewpoint typically asks for (the fast method at the demo's
#: settings: about a dozen window renders per calibration length, and the chart).
CALIBRATION_RENDERS_ESTIMATE = 30
#: Renders of one chart measurement: its 24 patches, each in a crop of its own.
CHART_RENDERS = 24
#: Pixels of the pixel window at 1 m (70 x 40 px at 2 m; the window's area falls as 1 / d**2).
WINDOW_PIXELS_AT_1M = 11200
#: spp of a render when the experiment gives none (the quality preset's bound, as a worst case).
DEFAULT_SPP_ESTIMATE = 4096
#: Height over width of the camera's frame (1636 / 2470 px): a close-up's shape.
FRAME_ASPECT = 1636 / 2470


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
    seats: int = 0  # seats of [display] swept on their own (no viewpoint of the run is the seat)

    @property
    def to_render(self) -> int:
        return max(0, self.renders - self.cached)

    def describe(self) -> str:
        """One sentence for the console.

        Examples
        --------
        >>> RunPlan(2, 11, 120, 30, 95.0, True).describe()
        'plan: 2 viewpoint(s) x 11 lengths: 120 renders, 30 of them in the render cache, 90 to do, about 1.6 min (from the last run of this experiment)'
        >>> RunPlan(2, 11, 240, 0, 190.0, False, seats=2).describe().split(": ")[1]
        '2 viewpoint(s) and 2 seat(s) of the audience x 11 lengths'
        """
        source = ("from the last run of this experiment" if self.from_journal else
                  "counted from a stopped run, the rest estimated" if self.stopped else
                  "first run: counts and time estimated")
        approx = "" if self.from_journal else "about "
        seats = f" and {self.seats} seat(s) of the audience" if self.seats else ""
        return (f"plan: {self.viewpoints} viewpoint(s){seats} x {self.lengths} lengths: {approx}{self.renders} renders, "
                f"{self.cached} of them in the render cache, {self.to_render} to do, about "
                f"{_duration(self.estimate_s)} ({source})")

    def as_dict(self) -> dict[str, Any]:
        return {"viewpoints": self.viewpoints, "lengths": self.lengths, "renders": self.renders,
                "cached": self.cached, "to_render": self.to_render, "estimate_s": round(self.estimate_s, 1),
                "from_journal": self.from_journal, "stopped": self.stopped, **({"seats": self.seats} if self.seats else {})}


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


def _estimated_renders(config: Any) -> tuple[int, float]:
    """(renders, samples) of a first run, from the experiment's shape."""
    lengths = len(config.lengths_mm)
    views = len(config.environments) * len(config.viewpoints)
    per_view = lengths + CHART_RENDERS  # the sweep: every length, and the chart
    if config.synthetic_reference is not None:
        per_view += lengths + CHART_RENDERS  # the twin's windows and chart
    if config.has_reference:
        per_view += CALIBRATION_RENDERS_ESTIMATE
    spp = config.spp or DEFAULT_SPP_ESTIMATE
    samples = 0.0
    for distance, _ in config.viewpoints:
        pixels = WINDOW_PIXELS_AT_1M / max(distance, 0.25) ** 2
        # a chart's patches together take about the samples of one window render (chart_spp's rule)
        windows = per_view - CHART_RENDERS * (1 + (config.synthetic_reference is not None)) + 2
        samples += windows * spp * pixels * len(config.environments)
    seats = _new_seat_distances(config)  # the audience's seats that are no viewpoint: a sweep each
    for distance in seats:
        samples += (lengths + 2) * spp * WINDOW_PIXELS_AT_1M / max(distance, 0.25) ** 2
    closeups = len(config.closeup_lengths_mm) if getattr(config, "closeups", False) else 0
    if closeups:  # whole (close) frames at the frame's aspect ratio
        width = config.closeup_width_px
        samples += closeups * config.closeup_spp * width * round(width * FRAME_ASPECT)
    return views * per_view + len(seats) * (lengths + CHART_RENDERS) + closeups, samples


def _new_seat_distances(config: Any) -> list[float]:
    """The distance of each seat of ``[display]`` that needs a sweep of its own."""
    if getattr(config, "display", None) is None:
        return []
    from grasspixel.experiment.audience import new_seats

    return [planned.seat.distance_m for planned in new_seats(config)]


def make_plan(config: Any, cache: Any) -> RunPlan:
    """The plan of running ``config`` with ``cache`` (see the module docstring)."""
    views = len(config.environments) * len(config.viewpoints)
    journal = _read_journal(_journal_path(cache, config))
    renders, samples = _estimated_renders(config)
    cores = max(1, os.cpu_count() or 1)
    estimate = samples * SECONDS_PER_SAMPLE.get(config.material_model, max(SECONDS_PER_SAMPLE.values())) / cores
    seats = len(_new_seat_distances(config))
    if journal is None:
        return RunPlan(views, len(config.lengths_mm), renders, 0, estimate, False, seats=seats)
    keys = set(journal["keys"])
    cached = sum(1 for key in keys if cache.has(key))
    per_render = journal["render_s"] / max(1, journal["renders"]) if journal["renders"] else 0.0
    if journal["finished"]:
        return RunPlan(views, len(config.lengths_mm), len(keys), cached, (len(keys) - cached) * per_render, True,
                       seats=seats)
    # a stopped run: what it asked for is counted (and what of it is cached), the rest estimated
    total = max(renders, len(keys))
    seconds = (total - cached) * per_render if per_render else estimate * (total - cached) / max(1, total)
    return RunPlan(views, len(config.lengths_mm), total, cached, seconds, False, stopped=True, seats=seats)


def _read_journal(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(data, dict) and isinstance(data.get("keys"), list)
            and all(isinstance(k, str) for k in data["keys"])):
        return None
    data.setdefault("renders", 0)
    data.setdefault("render_s", 0.0)
    data.setdefault("finished", True)  # journals before the key existed were written at a run's end
    return data


def record_run(config: Any, cache: Any, wall_s: float, finished: bool = True) -> Path | None:
    """Write the journal of a run (the keys it asked for, its renders and wall time); ``finished``
    False for a run stopped before its end (Ctrl-C), whose keys are only those it got to.

    A journal that cannot be written (a read-only cache folder) is skipped: it only improves the
    next plan.
    """
    from grasspixel.fileio import write_json

    path = _journal_path(cache, config)
    keys = list(dict.fromkeys(getattr(cache, "keys_used", [])))
    renders, render_s = int(cache.stats.misses), float(wall_s)
    if renders == 0:  # nothing rendered: keep the timing of the last run that rendered
        previous = _read_journal(path) or {}
        renders, render_s = int(previous.get("renders", 0)), float(previous.get("render_s", 0.0))
    try:
        return write_json(path, {"experiment": config.name, "keys": keys, "renders": renders,
                                 "render_s": render_s if renders else 0.0,
                                 "cache_hits": int(cache.stats.hits), "finished": bool(finished)})
    except OSError:
        return None
