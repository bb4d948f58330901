"""The machine's own render rates: seconds per sample (spp x pixels) of each kind of render.

The plan of a run (:mod:`grasspixel.experiment.plan`) says how long the run will take before it
starts; a constant rate guessed once (the plan of ``demo --quick`` said "about 5 s" for a run of
4 min 45 s) says nothing about this machine, its engine or its load. So the rates are measured
where the renders are made: the render cache counts, by kind (:func:`grasspixel.render.service.render_kind`:
engine, variant, material model or ``chart``), the samples and seconds of every render it had to
make (:attr:`grasspixel.render.cache.RenderCache.costs`), and a finished run adds them to
``rates.json`` in the render cache's ``plans/`` folder. Older figures count half at each update, so
the record follows a machine whose load changes. Without a record of a kind the plan makes four
short calibration renders (:func:`calibration_rate`: a scene's load, a render's fixed cost and the
cost of a sample, on the run's own window and spp).

The file is a plain JSON object; one that cannot be read is ignored (the plan then calibrates),
one that cannot be written is skipped (it only improves the next plan).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

__all__ = ["RenderRates", "PLAN_LIMIT_S", "RATES_FILE", "RATE_DECAY", "calibration_rate", "CalibratedRate"]

#: A plan above this many seconds asks for ``--yes`` before it starts (:func:`grasspixel.experiment.plan.check_plan_limit`):
#: two hours is more than anything the README asks a new user to run (the full demo takes about
#: half an hour on 2 cores), and a slip such as ``--spp 2000000`` plans days.
PLAN_LIMIT_S = 2 * 3600.0
#: Most samples of a calibration render at the run's spp (the last takes four times as many: a few
#: seconds on one core at the thin model's rate): an experiment at 2,000,000 spp is timed at fewer,
#: not rendered for hours before its plan is said.
CALIBRATION_MAX_SAMPLES = 100_000
#: The record's file name, in ``<render cache>/plans/``.
RATES_FILE = "rates.json"
#: Weight of the older figures at each update: the last run counts as much as all before it, so a
#: record made on a busy machine is mostly replaced after one run on an idle one.
RATE_DECAY = 0.5


@dataclass
class RenderRates:
    """Seconds and samples by render kind (``{kind: {"samples": S, "seconds": T, "renders": N}}``)."""

    path: Path
    kinds: dict[str, dict[str, float]] = field(default_factory=dict)
    #: The last finished run's wall time less its renders' (imports, scenes, crops, report), s.
    overhead_s: float | None = None

    @classmethod
    def load(cls, cache_directory: str | Path) -> "RenderRates":
        """The record of the render cache in ``cache_directory`` (empty when there is none).

        Examples
        --------
        >>> import tempfile
        >>> RenderRates.load(tempfile.mkdtemp()).kinds
        {}
        """
        path = Path(cache_directory) / "plans" / RATES_FILE
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return cls(path)
        kinds = {}
        for kind, entry in (data.get("kinds", {}) if isinstance(data, dict) else {}).items():
            try:
                samples, seconds = float(entry["samples"]), float(entry["seconds"])
            except (KeyError, TypeError, ValueError):
                continue
            if samples > 0 and seconds >= 0:
                kinds[str(kind)] = {"samples": samples, "seconds": seconds, "renders": float(entry.get("renders", 0))}
        overhead = data.get("overhead_s") if isinstance(data, dict) else None
        valid = isinstance(overhead, (int, float)) and not isinstance(overhead, bool) and 0 <= overhead < 1e7
        return cls(path, kinds, float(overhead) if valid else None)

    def seconds_per_sample(self, kind: str) -> float | None:
        """The measured rate of ``kind``, or None without a record of it."""
        entry = self.kinds.get(kind)
        return entry["seconds"] / entry["samples"] if entry else None

    def update(self, costs: Mapping[str, Any]) -> None:
        """Add a run's costs (:class:`grasspixel.render.cache.RenderCost` by kind), the older figures
        weighted by :data:`RATE_DECAY`.

        Examples
        --------
        >>> from grasspixel.render.cache import RenderCost
        >>> rates = RenderRates(Path("unused"))
        >>> rates.update({"mitsuba:thin": RenderCost(10, 1_000_000, 4.0)})
        >>> rates.update({"mitsuba:thin": RenderCost(10, 1_000_000, 1.0)})
        >>> f"{rates.seconds_per_sample('mitsuba:thin') * 1e6:.2f} us"  # (0.5 * 4 + 1) / (0.5 * 1e6 + 1e6)
        '2.00 us'
        """
        for kind, cost in costs.items():
            if cost.samples <= 0:
                continue
            old = self.kinds.get(kind, {"samples": 0.0, "seconds": 0.0, "renders": 0.0})
            self.kinds[kind] = {name: RATE_DECAY * old[name] + float(getattr(cost, name))
                                for name in ("samples", "seconds", "renders")}

    def save(self) -> Path | None:
        """Write the record (atomically); None when the folder cannot be written."""
        from grasspixel.fileio import write_json

        try:
            return write_json(self.path, {"kinds": self.kinds, "overhead_s": self.overhead_s})
        except OSError:
            return None


@dataclass(frozen=True)
class CalibratedRate:
    """A kind's cost measured by :func:`calibration_rate`: seconds per scene loaded, per render and
    per sample (spp x pixels)."""

    load_s: float
    render_s: float
    sample_s: float

    def seconds(self, renders: float, samples: float, scenes: float) -> float:
        return scenes * self.load_s + renders * self.render_s + samples * self.sample_s


def calibration_rate(scenes: Any, window_px: Any, spp: int, engine: str = "mitsuba",
                     max_depth: int | None = None) -> CalibratedRate:
    """The cost of ``engine``'s renders, measured now on the run's own renders: ``scenes`` (two scenes
    of one kind, e.g. two lengths) in ``window_px`` at the run's ``spp`` (at most
    :data:`CALIBRATION_MAX_SAMPLES` samples a render). The first scene at 1 spp
    loads it and compiles the kernels (once per run); the second at ``spp`` costs a load, a render's
    fixed cost and the samples; again, with another seed, no load; at 4 x ``spp``, three times the
    samples more. Nothing goes into the render cache."""
    from grasspixel.render.service import RenderService

    x0, y0, x1, y1 = (int(v) for v in window_px)
    # the run's spp, up to a few seconds' worth: the rate of a sample holds above that
    spp = max(1, min(int(spp), CALIBRATION_MAX_SAMPLES // max(1, (x1 - x0) * (y1 - y0))))
    service = RenderService(engine, max_scenes=2)
    first, second = scenes
    service.render_window(first, window_px, 1, 0, max_depth)
    timed = []
    for seed, factor in ((1, 1), (2, 1), (3, 4)):
        start = time.perf_counter()
        service.render_window(second, window_px, int(spp) * factor, seed, max_depth)
        timed.append(time.perf_counter() - start)
    service.clear()
    samples = int(spp) * (x1 - x0) * (y1 - y0)
    sample_s = max(timed[2] - timed[1], 0.0) / (3 * samples) or timed[1] / samples
    render_s = max(0.0, timed[1] - samples * sample_s)
    return CalibratedRate(max(0.0, timed[0] - timed[1]), render_s, sample_s)
