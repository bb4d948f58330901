"""Measurement benchmark: each estimator's error against a converged render, at every spp, per preset.

The question (issue 11): does a measured Lab estimate what a *converged* render measures, at each
quality preset, within the preset's noise target? Its error has two parts, noise (seed to seed) and
bias (what the mean over many seeds misses), and both are measured here against one converged render
per setting (room, model, viewpoint) and length.

How, so that 8 to 8192 spp cost one render's samples rather than the sum of them all: each length's
window is rendered once as a **pool** of independent parts (``--base-spp`` samples each for the first
``--fine-spp`` samples, then ``--coarse-spp``), through the one measurement's render
(:meth:`grasspixel.measure.measurement.ViewpointMeasurement.render`, the same scene, crop, depth and
engine as every command). Then, for each spp ``n``:

- a measurement at ``n`` is the estimator applied to disjoint consecutive parts that sum to ``n``,
  in as many groups as the estimator renders parts (``tiff``: two, the mean clipped then corrected;
  ``jackknife``: four, :mod:`grasspixel.measure.jackknife`, with the remaining bias it reports;
  ``adaptive``: two triples, its classification and bright-pixel means taken from parts outside the
  measurement's own, at the spp
  :func:`grasspixel.measure.adaptive.classify_spp` and :func:`~grasspixel.measure.adaptive.bright_spp`
  give); the pool holds ``total / n`` of them, all independent (their bright parts may overlap);
- ``bias``: dE00 between the mean of those measurements (in corrected linear RGB) and the converged
  Lab, with an upper bound on its uncertainty (the spread of the measurements over sqrt(2 count)).
  From 64 spp up the measurements hold the whole pool (common random numbers: only the estimator's
  non-linearity differs); below, they hold its fine parts only, and the figure also holds the
  difference between those parts' mean and the whole pool's (noise, except where fireflies are);
- ``noise``: the mean dE00 between two of them (the quantity a preset's noise target bounds);
- ``error``: the mean dE00 of one measurement from the converged Lab *without its own samples*
  (independent of it), what a user gets; at least four measurements per level.

"Converged" is the tiff rule (clip, correct, average) on the whole pool; the issue's rule, doubling
until two doublings agree within a tenth of the target, is reported as the changes from a quarter to
a half and from a half to the whole pool (``agreed`` when both are within ``--tolerance``).
The correction is one fit to a chart rendered once at ``--chart-spp`` (the chart's own noise is
another term, measured by the measurement's chart noise; the errors here are the window's).
``drift_by_cause`` splits the tiff drift by its two non-linear steps (the clip and the cubic
correction, each on or off; a plain mean has none) at 8, 32, 128 and 512 spp: which one makes it.

Then for each preset (draft 0.5, default 0.1 dE00) and estimator: the spp the tool chooses (its pilot
renders, :meth:`~grasspixel.measure.measurement.ViewpointMeasurement.window_spp`), the error and
bias there (log-interpolated between the levels around it), the samples per length it costs
(window + the adaptive's classification and bright pixels), and the ratio to today's noise-only
cost (tiff at its preset spp). With ``--timed`` one real ``measure_length`` per preset and estimator,
with top-up, gives the spp the preset ends at and the seconds per length (the viewpoint's chart
rendered before the clock starts). ``--from-json`` summarises and plots earlier runs; ``--markdown``
writes the tables of docs/rendering.md.

Usage::

    python bench/measurement.py --quick                        # thin, booth, (3 m, 60 deg), 0 mm
    python bench/measurement.py --models thin --lengths 0,15 --timed --json out.json --plot fig.png

Prints one JSON document and one readable line per setting and preset.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Pool:
    """Independent renders of one window: ``parts[i]`` at ``spp[i]`` samples."""

    parts: np.ndarray  # (N, h, w, 3) float32
    spp: np.ndarray  # (N,) int
    seconds: float

    @property
    def total_spp(self) -> int:
        return int(self.spp.sum())

    def mean(self, index) -> np.ndarray:
        weights = self.spp[index].astype(np.float64)
        return np.tensordot(weights / weights.sum(), self.parts[index].astype(np.float64), axes=1)

    def blocks(self, spp: int, groups: int) -> list[list[np.ndarray]]:
        """Disjoint runs of consecutive parts, each ``groups`` groups of ``spp / groups`` samples
        (none when ``spp`` is not a multiple of ``groups`` or of the pool's parts)."""
        size = spp // groups
        if size < 1 or size * groups != spp:
            return []
        out, cursor, edges = [], 0, np.concatenate([[0], np.cumsum(self.spp)])
        while cursor < len(self.spp):
            block, start = [], cursor
            for _ in range(groups):
                stop = int(np.searchsorted(edges, edges[start] + size))
                if stop > len(self.spp) or edges[stop] - edges[start] != size:
                    block = None
                    break
                block.append(np.arange(start, stop))
                start = stop
            if block is None:
                cursor += 1  # not aligned here (a coarse part): try from the next part
                continue
            out.append(block)
            cursor = start
        return out

    def outside(self, used: np.ndarray, spp: int) -> np.ndarray:
        """Parts after ``used`` (cyclically, never in it) summing to at least ``spp`` samples."""
        order = [(int(used[-1]) + 1 + k) % len(self.spp) for k in range(len(self.spp))]
        chosen, total = [], 0
        for index in order:
            if index in used:
                continue
            chosen.append(index)
            total += int(self.spp[index])
            if total >= spp:
                return np.array(chosen)
        raise ValueError(f"the pool ({self.total_spp} spp) is too small for {spp} spp outside a measurement")


def render_pool(measurement, length_mm: float, base_spp: int, fine_spp: int, coarse_spp: int, total_spp: int) -> Pool:
    """The pool of one length: ``fine_spp`` samples in parts of ``base_spp``, the rest in ``coarse_spp``."""
    scene = measurement.scene(length_mm)
    window = measurement.measured_window(scene)
    sizes = [base_spp] * (fine_spp // base_spp) + [coarse_spp] * ((total_spp - fine_spp) // coarse_spp)
    start = time.perf_counter()
    parts = [measurement.render(scene, window, size, 3 * 2**30 + index) for index, size in enumerate(sizes)]
    return Pool(np.asarray(parts, dtype=np.float32), np.asarray(sizes), time.perf_counter() - start)


def tiff_value(image: np.ndarray, correction, clip: float) -> np.ndarray:
    """Corrected window mean (3,) of the tiff rule: clip, correct, average (the one measurement's)."""
    from grasspixel.measure.jackknife import tiff_pixel_values

    return tiff_pixel_values(image, correction, clip).mean(axis=0)


def estimates(pool: Pool, estimator: str, spp: int, correction, clip: float) -> list[dict]:
    """Every independent measurement at ``spp`` in the pool, by the one measurement's estimator
    functions: its corrected mean, the corrected mean of the converged render *without* its samples,
    the samples it cost, and the bias it reports (jackknife: ``jackknife_bias_de00``)."""
    from grasspixel.measure.adaptive import adaptive_corrected_mean, bright_pixels, bright_spp, classify_spp
    from grasspixel.measure.jackknife import jackknife_bias_de00, jackknife_pixel_values
    from grasspixel.measure.measurement import MeasurementSettings

    pixels = pool.parts.shape[1] * pool.parts.shape[2]
    weights = pool.spp.astype(np.float64)
    total = np.tensordot(weights, pool.parts.astype(np.float64), axes=1)
    out = []
    for block in pool.blocks(spp, MeasurementSettings(estimator=estimator).part_count):
        used = np.concatenate(block)
        rest = (total - np.tensordot(weights[used], pool.parts[used].astype(np.float64), axes=1)) / (weights.sum() - spp)
        row = {"reference": tiff_value(rest, correction, clip), "samples": spp * pixels}
        groups = [pool.mean(g) for g in block]
        if estimator == "tiff":
            row["value"] = tiff_value(pool.mean(used), correction, clip)
        elif estimator == "jackknife":
            row["value"] = jackknife_pixel_values(groups, correction, clip)[0].mean(axis=0)
            row["reported_bias_de00"] = jackknife_bias_de00(groups, correction, clip)["bias_de00"]
        else:
            try:
                classify = pool.outside(used, classify_spp(spp))
                bright_parts = pool.outside(np.concatenate([used, classify]), bright_spp(spp))
            except ValueError:
                break
            classification = pool.mean(classify)
            h, w = classification.shape[:2]
            found = bright_pixels(classification, (0, 0, w, h), clip)
            mask = np.zeros((h, w), dtype=bool)
            mask[found[:, 1], found[:, 0]] = True
            row["value"] = adaptive_corrected_mean(groups, mask, pool.mean(bright_parts)[mask], correction, clip)
            row["samples"] += classify_spp(spp) * pixels + bright_spp(spp) * int(mask.sum())
        out.append(row)
    return out


def level_record(rows: list[dict], spp: int, converged_lab) -> dict:
    """Bias, noise and error of the measurements at one spp (see the module docstring).

    ``error``: each measurement against the converged render without its own samples (independent
    of it); ``bias``: the mean of the measurements against the converged render (of the same samples
    from 64 spp up, where they hold the whole pool: common random numbers; below, of the whole pool,
    while they hold its fine parts); its uncertainty, the spread over sqrt(2 count), is an upper bound.
    """
    from grasspixel.color import acescg_to_lab, delta_e00

    values = [row["value"] for row in rows]
    labs = np.array([acescg_to_lab(v) for v in values])
    errors = [float(delta_e00(acescg_to_lab(row["value"]), acescg_to_lab(row["reference"]))) for row in rows]
    pairs = [float(delta_e00(labs[i], labs[i + 1])) for i in range(0, len(labs) - 1, 2)]
    noise = float(np.mean(pairs)) if pairs else math.nan
    mean_lab = acescg_to_lab(np.mean(values, axis=0))
    record = {"spp": int(spp), "count": len(labs), "lab_mean": mean_lab.round(4).tolist(),
              "bias_de00": float(delta_e00(mean_lab, converged_lab)),
              "bias_uncertainty_de00": noise / math.sqrt(2 * len(labs)) if pairs else math.nan,
              "noise_de00": noise, "error_de00": float(np.mean(errors)),
              "error_p90_de00": float(np.percentile(errors, 90)),
              "samples_per_length": float(np.mean([row["samples"] for row in rows]))}
    if "reported_bias_de00" in rows[0]:
        record["reported_bias_de00"] = float(np.mean([row["reported_bias_de00"] for row in rows]))
    return record


def converged(pool: Pool, correction, clip: float) -> dict:
    """The tiff rule on the whole pool, and the issue's doubling check (a quarter, a half, all)."""
    from grasspixel.color import acescg_to_lab, delta_e00

    edges = np.cumsum(pool.spp)
    labs = []
    for fraction in (0.25, 0.5, 1.0):
        count = int(np.searchsorted(edges, fraction * pool.total_spp)) + 1
        labs.append(acescg_to_lab(tiff_value(pool.mean(np.arange(min(count, len(pool.spp)))), correction, clip)))
    return {"lab": labs[-1].round(4).tolist(), "spp": pool.total_spp,
            "changes_de00": [float(delta_e00(labs[0], labs[1])), float(delta_e00(labs[1], labs[2]))]}


#: Fewest measurements at a level (so that the converged render without one keeps 3/4 of the pool).
MIN_MEASUREMENTS = 4


#: The tiff rule's two non-linear steps, each on or off: (clip to the TIFF range, colour correction).
#: With neither (a plain mean) the measurement is unbiased: against the same samples, exactly 0.
CAUSES = {"clip and correction": (True, True), "correction only": (False, True), "clip only": (True, False)}
#: spp at which the drift is split by cause.
CAUSE_SPP = (8, 32, 128, 512)


def drift_by_cause(pool: Pool, correction, clip: float) -> dict:
    """Which step of the tiff rule makes its drift: the bias of its mean measurement at each of
    :data:`CAUSE_SPP` with the clip and the correction each on or off, against the same rule on the
    samples those measurements used (common random numbers, as the levels' bias), and the share of
    pixels whose mean is above the clip (any channel) there and in the whole pool."""
    from grasspixel.color import acescg_to_lab, delta_e00

    whole = pool.mean(np.arange(len(pool.spp)))
    record = {"above_clip_share": {"pool": float((whole.reshape(-1, 3).max(axis=1) > clip).mean())}}
    for name in CAUSES:
        record[name] = {}
    for spp in CAUSE_SPP:
        blocks = pool.blocks(spp, 1)
        if len(blocks) < MIN_MEASUREMENTS:
            continue
        images = [pool.mean(block[0]) for block in blocks]
        used = pool.mean(np.concatenate([block[0] for block in blocks]))
        record["above_clip_share"][str(spp)] = float(np.mean(
            [(image.reshape(-1, 3).max(axis=1) > clip).mean() for image in images]))
        for name, (clipped, corrected) in CAUSES.items():
            def rule(image, corrected=corrected, clipped=clipped):
                return tiff_value(image, correction if corrected else None, clip if clipped else None)

            mean = np.mean([rule(image) for image in images], axis=0)
            record[name][str(spp)] = float(delta_e00(acescg_to_lab(mean), acescg_to_lab(rule(used))))
    return record


def interpolate(levels: list[dict], spp: float, key: str) -> float:
    """``key`` at ``spp``, linear in log(spp) and log(value) between the measured levels around it;
    NaN outside them (the record then says ``measured: false``)."""
    points = [(row["spp"], row[key]) for row in levels if row[key] > 0]
    if not points or not points[0][0] <= spp <= points[-1][0]:
        return math.nan
    xs, ys = np.log([p[0] for p in points]), np.log([p[1] for p in points])
    return float(np.exp(np.interp(math.log(spp), xs, ys)))


def preset_record(measurement_for, quality: str, estimator: str, levels: list[dict], converged_lab, length_mm: float,
                  timed: bool) -> dict:
    """What the preset does with this estimator: its spp (pilot, then the top-up), error, bias, cost."""
    from grasspixel.color import delta_e00
    from grasspixel.render.quality import QUALITY_PRESETS

    goal = QUALITY_PRESETS[quality].noise_target_de00
    measurement = measurement_for(quality, estimator)
    start = time.perf_counter()
    spp, constant = measurement.window_spp()
    record = {"noise_target_de00": goal, "pilot_spp": int(spp), "noise_constant": constant,
              "pilot_seconds": time.perf_counter() - start}
    if timed:
        start = time.perf_counter()
        measurement.chart()  # once per viewpoint, shared by its lengths: not a length's time
        record["chart_seconds"] = time.perf_counter() - start
        start = time.perf_counter()
        result = measurement.measure_length(length_mm, top_up=True)
        record.update(seconds_per_length=time.perf_counter() - start, spp=int(result.noise["spp"]),
                      reported_noise_de00=float(result.noise["total"]),
                      one_measurement_error_de00=float(delta_e00(result.lab, converged_lab)))
    else:
        record["spp"] = int(spp)
    for key in ("error_de00", "bias_de00", "noise_de00", "samples_per_length"):
        record[key] = interpolate(levels, record["spp"], key)
    record["measured"] = bool(math.isfinite(record["error_de00"]))
    record["meets_target"] = bool(record["error_de00"] <= goal) if record["measured"] else None
    return record


def run_setting(room: str, model: str, viewpoint, length_mm: float, args, renderer) -> dict:
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.scene import GrassMaterials, Viewpoint

    from grasspixel.render.cache import RenderCache

    materials = GrassMaterials(model=model)
    view = Viewpoint(*viewpoint)
    # in memory only: the presets' pilot renders are the same for every estimator
    cache = RenderCache(enabled=False, memory_entries=256)

    def measurement_for(quality="default", estimator="tiff", spp=None):
        settings = MeasurementSettings(quality=quality, estimator=estimator, spp=spp, engine=args.engine)
        return ViewpointMeasurement(room, view, settings, materials=materials, renderer=renderer, cache=cache)

    chart = measurement_for(spp=args.chart_spp)
    correction, _ = chart.corrections()
    clip = chart.settings.clip_level
    pool = render_pool(chart, length_mm, args.base_spp, args.fine_spp, args.coarse_spp, args.total_spp)
    reference = converged(pool, correction, clip)
    record = {"room": room, "model": model, "distance_m": view.distance_m, "angle_deg": view.angle_deg,
              "length_mm": length_mm, "window_pixels": int(pool.parts.shape[1] * pool.parts.shape[2]),
              "pool_seconds": pool.seconds, "converged": reference}
    reference["agreed"] = bool(max(reference["changes_de00"]) <= args.tolerance)
    record["drift_by_cause"] = drift_by_cause(pool, correction, clip)
    for estimator in args.estimators.split(","):
        levels = []
        for spp in sorted({int(v) for v in args.spp.split(",")}):
            rows = estimates(pool, estimator, spp, correction, clip)
            # four or more: the converged render without one measurement still holds 3/4 of the pool
            if len(rows) >= MIN_MEASUREMENTS:
                levels.append(level_record(rows, spp, np.array(reference["lab"])))
        presets = {q: preset_record(measurement_for, q, estimator, levels, reference["lab"], length_mm, args.timed)
                   for q in args.presets.split(",")}
        record[estimator] = {"levels": levels, "presets": presets}
    tiff = record.get("tiff", {}).get("presets", {})
    for estimator in args.estimators.split(","):
        for name, preset in record[estimator]["presets"].items():
            today = tiff.get(name, {}).get("samples_per_length")
            preset["cost_vs_tiff"] = preset["samples_per_length"] / today if today else math.nan
    return record


def summary(record: dict) -> str:
    lines = [f"{record['room']} {record['model']} ({record['distance_m']:g} m, {record['angle_deg']:g} deg) "
             f"L={record['length_mm']:g} mm, {record['window_pixels']} px: converged {record['converged']['lab']} "
             f"at {record['converged']['spp']} spp (doublings {record['converged']['changes_de00'][0]:.3f}, "
             f"{record['converged']['changes_de00'][1]:.3f})"]
    causes = record.get("drift_by_cause")
    if causes:
        spps = list(causes["clip and correction"])
        lines.append(f"  tiff drift at {'/'.join(spps)} spp by cause: " + "; ".join(
            f"{name} {'/'.join(f'{causes[name][n]:.2f}' for n in spps)}" for name in CAUSES)
            + f" (pixels above the clip: {causes['above_clip_share']['pool']:.3f} converged)")
    for estimator in [key for key in record if isinstance(record[key], dict) and "presets" in record[key]]:
        for name, p in record[estimator]["presets"].items():
            verdict = {True: "meets", False: "MISSES", None: "beyond the pool"}[p["meets_target"]]
            lines.append(f"  {estimator:8s} {name:7s} spp {p['spp']:6d}: error {p['error_de00']:.3f} (target "
                         f"{p['noise_target_de00']:g}, {verdict}), bias "
                         f"{p['bias_de00']:.3f}, noise {p['noise_de00']:.3f}, cost x{p['cost_vs_tiff']:.2f} of tiff"
                         + (f", {p['seconds_per_length']:.1f} s / length" if "seconds_per_length" in p else ""))
    return "\n".join(lines)


ESTIMATOR_COLUMNS = ("tiff", "jackknife", "adaptive")
#: spp of the bias / noise table's columns, each with the level to show where the pool has not that one.
TABLE_SPP = {8: 12, 32: 24, 128: 96, 512: 384, 2048: 1536}


def _number(value, digits: int = 2) -> str:
    return "-" if value is None or value != value else f"{value:.{digits}f}"


def _setting(record: dict, units: str = " m") -> str:
    return (f"{record['room']}, {record['model']}, ({record['distance_m']:g}{units}, {record['angle_deg']:g}), "
            f"{record['length_mm']:g} mm")


def _preset_cell(preset: dict, estimator: str) -> str:
    verdict = "" if preset["meets_target"] is None else (" ok" if preset["meets_target"] else " **miss**")
    cell = f"{preset['spp']} spp: {_number(preset['error_de00'])} / {_number(preset['bias_de00'])}{verdict}"
    if estimator != "tiff":
        cell += f", x{_number(preset['cost_vs_tiff'], 1)}"
    if "seconds_per_length" in preset:
        cell += f", {preset['seconds_per_length']:.1f} s"
    return cell


def preset_table(records: list[dict]) -> list[str]:
    """Per setting and preset: each estimator's spp, error / bias, cost and seconds (docs/rendering.md)."""
    lines = ["| room, model, view (px) | converged L\\*a\\*b\\* (doublings) | preset | "
             + " | ".join(f"{e} (default)" if e == "jackknife" else e for e in ESTIMATOR_COLUMNS) + " |",
             "| --- | --- | --- | " + " | ".join("---" for _ in ESTIMATOR_COLUMNS) + " |"]
    for record in records:
        c = record["converged"]
        for quality in record["tiff"]["presets"]:
            first = quality == next(iter(record["tiff"]["presets"]))
            head = f"{_setting(record)} ({record['window_pixels']})" if first else ""
            conv = (f"({', '.join(f'{v:.2f}' for v in c['lab'])}) at {c['spp']} spp "
                    f"({_number(c['changes_de00'][0])}, {_number(c['changes_de00'][1])})") if first else ""
            cells = [_preset_cell(record[e]["presets"][quality], e) if e in record else "not run"
                     for e in ESTIMATOR_COLUMNS]
            goal = record["tiff"]["presets"][quality]["noise_target_de00"]
            lines.append(f"| {head} | {conv} | {quality} ({goal:g}) | " + " | ".join(cells) + " |")
    return lines


def level_table(records: list[dict]) -> list[str]:
    """Bias / noise per estimator at the spp of :data:`TABLE_SPP`."""
    lines = ["| room, model, view | estimator | " + " | ".join(f"{n} spp" for n in TABLE_SPP) + " |",
             "| --- | --- | " + " | ".join("---" for _ in TABLE_SPP) + " |"]
    for record in records:
        for estimator in [e for e in ESTIMATOR_COLUMNS if e in record]:
            by = {level["spp"]: level for level in record[estimator]["levels"]}
            cells = []
            for spp, other in TABLE_SPP.items():
                level = by.get(spp) or by.get(other)
                cells.append("-" if level is None else f"{_number(level['bias_de00'])} / {_number(level['noise_de00'])}"
                             + ("" if level is None or level["spp"] == spp else f" ({level['spp']})"))
            name = _setting(record, "") if estimator == "tiff" else ""
            lines.append(f"| {name} | {estimator} | " + " | ".join(cells) + " |")
    return lines


def cause_table(records: list[dict]) -> list[str]:
    """The tiff drift split by cause (:func:`drift_by_cause`), for the records that have it."""
    lines = ["| room, model, view, length | " + " | ".join(
                 f"{name} (the paper's)" if name == "clip and correction" else name for name in CAUSES)
             + " | pixels above the clip at 8 spp / converged |",
             "| --- | " + " | ".join("---" for _ in CAUSES) + " | --- |"]
    for record in records:
        causes = record.get("drift_by_cause")
        if not causes or any(name not in causes for name in CAUSES):
            continue
        cells = [" / ".join(_number(causes[name].get(str(n))) for n in CAUSE_SPP) for name in CAUSES]
        share = causes["above_clip_share"]
        lines.append(f"| {_setting(record, '')} | " + " | ".join(cells)
                     + f" | {100 * share.get('8', math.nan):.1f} % / {100 * share['pool']:.1f} % |")
    return lines


def markdown(records: list[dict]) -> str:
    """The three tables of docs/rendering.md's benchmark section, for ``--markdown``."""
    return "\n\n".join("\n".join(table(records)) for table in (preset_table, level_table, cause_table)) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="thin model, booth, (3 m, 60 deg), 0 mm, 8448 spp pool")
    parser.add_argument("--rooms", default="iso3664,classroom")
    parser.add_argument("--engine", default="mitsuba", choices=("mitsuba", "cycles"),
                        help="the render engine (cycles: without the adaptive estimator, which needs Mitsuba)")
    parser.add_argument("--threads", type=int, default=1, help="Cycles' threads (Mitsuba: GRASSPIXEL_DRJIT_THREADS)")
    parser.add_argument("--models", default="subsurface,thin")
    parser.add_argument("--viewpoints", default="1:0,2:30,3:60", help="d:theta,...")
    parser.add_argument("--lengths", default="0", help="comma list of mm")
    parser.add_argument("--spp", default=",".join(str(v) for v in sorted({b * 2**k for b in (4, 6) for k in range(12)})))
    parser.add_argument("--estimators", default="tiff,jackknife,adaptive")
    parser.add_argument("--presets", default="draft,default")
    parser.add_argument("--base-spp", type=int, default=2, help="spp of each fine part of the pool")
    parser.add_argument("--fine-spp", type=int, default=768, help="samples of the pool in fine parts")
    parser.add_argument("--coarse-spp", type=int, default=64, help="spp of each further part")
    parser.add_argument("--total-spp", type=int, default=16384, help="samples per pixel of the whole pool")
    parser.add_argument("--chart-spp", type=int, default=4096, help="window spp the correction's chart is scaled from")
    parser.add_argument("--tolerance", type=float, default=0.05, help="the doubling rule's agreement, dE00")
    parser.add_argument("--timed", action="store_true", help="one real measure_length per preset (seconds, top-up)")
    parser.add_argument("--json", default=None, help="also write the JSON here")
    parser.add_argument("--plot", default=None, help="write a PNG of error and bias against spp")
    parser.add_argument("--markdown", default=None, help="write the tables of docs/rendering.md here")
    parser.add_argument("--from-json", default=None, help="comma list of earlier --json outputs: no renders, "
                        "their settings summarised (and plotted with --plot) together")
    args = parser.parse_args(argv)
    if args.from_json:
        records = [r for path in args.from_json.split(",") for r in json.load(open(path))["settings"]]
        for record in records:
            print(summary(record), flush=True)
        if args.plot:
            plot({"settings": records}, args.plot)
        if args.markdown:
            Path(args.markdown).write_text(markdown(records), encoding="utf-8")
        return 0
    if args.quick:
        args.rooms, args.models, args.viewpoints = "iso3664", "thin", "3:60"
        args.total_spp = 8448

    if args.engine == "cycles":
        from grasspixel.render.cycles import CyclesRenderer

        renderer = CyclesRenderer(threads=args.threads)
        engine_tag = renderer.version_tag()
        # the adaptive estimator renders a list of bright pixels, which only Mitsuba can
        args.estimators = ",".join(e for e in args.estimators.split(",") if e != "adaptive")
    else:
        from grasspixel.render.backend import active_variant, ensure_mitsuba
        from grasspixel.render.engine import Renderer

        ensure_mitsuba()
        renderer = Renderer(max_scenes=2)
        engine_tag = active_variant()
    records = []
    for room, model, viewpoint, length in itertools.product(
            args.rooms.split(","), args.models.split(","),
            [tuple(float(v) for v in item.split(":")) for item in args.viewpoints.split(",")],
            [float(v) for v in args.lengths.split(",")]):
        record = run_setting(room, model, viewpoint, length, args, renderer)
        records.append(record)
        print(summary(record), file=sys.stderr, flush=True)
        renderer.clear()
    result = {"variant": engine_tag, "engine": args.engine, "command": " ".join(["python", "bench/measurement.py", *(argv or sys.argv[1:])]),
              "settings": records}
    text = json.dumps(result, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w") as handle:
            handle.write(text)
    if args.plot:
        plot(result, args.plot)
    if args.markdown:
        Path(args.markdown).write_text(markdown(records), encoding="utf-8")
    for record in records:
        print(summary(record), flush=True)
    return 0


def plot(result: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    settings = result["settings"]
    columns = min(len(settings), 6)
    rows = math.ceil(len(settings) / columns)
    figure, axes = plt.subplots(rows, columns, figsize=(3.3 * columns, 2.9 * rows), squeeze=False)
    for axis, record in zip(axes.ravel(), settings):
        for estimator, colour in (("tiff", "tab:red"), ("jackknife", "tab:green"), ("adaptive", "tab:blue")):
            if estimator not in record:
                continue
            levels = [row for row in record[estimator]["levels"] if row["count"] >= 2]
            spp = [row["spp"] for row in levels]
            axis.plot(spp, [row["error_de00"] for row in levels], "-", color=colour, label=f"{estimator} error")
            axis.errorbar(spp, [row["bias_de00"] for row in levels], yerr=[row["bias_uncertainty_de00"] for row in levels],
                          fmt="o", ms=3, color=colour, capsize=1.5, alpha=0.7, label=f"{estimator} bias")
            for name, preset in record[estimator]["presets"].items():
                axis.plot([preset["spp"]], [preset["error_de00"]], "*", ms=9, color=colour)
        for goal in (0.5, 0.1):
            axis.axhline(goal, color="grey", lw=0.8, ls="--")
        axis.set_xscale("log", base=2)
        axis.set_yscale("log")
        axis.set_xlabel("spp")
        axis.set_title(f"{record['room']} {record['model']} ({record['distance_m']:g} m, {record['angle_deg']:g})"
                       f" {record['length_mm']:g} mm", fontsize=7)
    axes[0, 0].set_ylabel("dE00 from converged")
    axes[0, 0].legend(fontsize=6)
    for axis in axes.ravel()[len(settings):]:
        axis.axis("off")
    figure.tight_layout()
    figure.savefig(path, dpi=80)


if __name__ == "__main__":
    raise SystemExit(main())
