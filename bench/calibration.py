"""Benchmark: the paper's GA against the fast calibrator on the same twin targets (docs/calibration.md).

For each viewpoint, a twin target is rendered with hidden materials (its own seed) and perturbed
by a camera (:data:`grasspixel.calibrate.twin.TYPICAL_CAMERA`); then the GA with the paper's
settings and the fast calibrator each calibrate it from the paper's ranges, each with its own
empty render cache, at the same quality. Reported per viewpoint: renders, wall seconds, final
(verified) max dE00 over D = {0, 15} mm, whether dE00 < 1.0 was reached, and the ratio of renders
GA / fast (target >= 50 with no worse dE00).

Usage::

    python bench/calibration.py                      # real renderer, cheap quality (see --spp)
    python bench/calibration.py --simulator analytic # the closed-form stand-in (seconds)
    python bench/calibration.py --viewpoints 1,0 2,30 3,60 --spp 4 --json out.json

Prints one JSON document on stdout (and to ``--json``) and a readable line per viewpoint on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from grasspixel.calibrate import calibrate_fast, calibrate_ga
from grasspixel.calibrate.objective import AnalyticSimulator, Evaluator, MitsubaSimulator
from grasspixel.calibrate.twin import TYPICAL_CAMERA, describe_perturbation, make_twin_target
from grasspixel.errors import CalibrationError

HIDDEN_YELLOW = (1.15, 0.85, 0.20)
HIDDEN_GREEN = (0.35, 1.20, 0.30)
LENGTHS = tuple(np.round(np.arange(21) * 0.75, 2))


def _simulator(kind: str, environment: str, distance: float, angle: float, args, cache_dir: Path, seed: int,
               spp: int):
    if kind == "analytic":
        return AnalyticSimulator(environment="analytic", distance_m=distance, angle_deg=angle, seed=seed)
    from grasspixel.render.cache import RenderCache

    return MitsubaSimulator(environment, distance, angle, spp=spp, seed=seed, max_depth=args.max_depth,
                            cache=RenderCache(cache_dir), materials=_materials(args))


def _materials(args):
    if args.model == "subsurface":
        return None
    from grasspixel.scene import GrassMaterials

    return GrassMaterials(model=args.model)


def _run(method: str, evaluator: Evaluator, args) -> dict:
    start = time.perf_counter()
    try:
        if method == "ga":
            result = calibrate_ga([evaluator], evaluate_all_lengths=True)
        else:
            result = calibrate_fast([evaluator], evaluate_all_lengths=True)
    except CalibrationError as error:
        return {"method": method, "error": str(error), "renders": evaluator.renders,
                "wall_s": time.perf_counter() - start}
    label = next(iter(result.delta_e))
    unseen = [v for k, v in result.delta_e[label].items() if k not in ("0.00", "15.00")]
    return {
        "method": method,
        "renders": result.renders,
        "wall_s": round(result.wall_s, 2),
        "max_delta_e": round(result.max_delta_e, 4),
        "criterion_met": result.criterion_met,
        "max_delta_e_unseen_lengths": round(max(unseen), 4) if unseen else None,
        "yellow": [round(v, 4) for v in result.yellow],
        "green": [round(v, 4) for v in result.green],
        "generations": result.settings.get("generations_completed"),
        "iterations": sum(1 for h in result.history if h.get("step") == "verify") if method == "fast" else None,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--simulator", choices=("mitsuba", "analytic"), default="mitsuba")
    parser.add_argument("--environment", default="iso3664")
    parser.add_argument("--viewpoints", nargs="+", default=["1,0", "2,30", "3,60"], metavar="D,T")
    parser.add_argument("--spp", type=int, default=2, help="samples per pixel for both methods (cheap: 2)")
    parser.add_argument("--twin-spp", type=int, default=32,
                        help="samples per pixel of the twin target (a photo is not render noise: keep it high)")
    parser.add_argument("--max-depth", type=int, default=None)
    parser.add_argument("--model", choices=("subsurface", "refractive", "thin"), default="subsurface")
    parser.add_argument("--methods", nargs="+", default=["ga", "fast"], choices=("ga", "fast"))
    parser.add_argument("--json", default=None, help="also write the JSON here")
    args = parser.parse_args(argv)

    rows = []
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="gp-bench-cal-") as tmp:
        for text in args.viewpoints:
            distance, angle = (float(v) for v in text.split(","))
            twin_sim = _simulator(args.simulator, args.environment, distance, angle, args, Path(tmp) / "twin", 1000,
                                  args.twin_spp)
            target = make_twin_target(twin_sim, HIDDEN_YELLOW, HIDDEN_GREEN, LENGTHS, TYPICAL_CAMERA, seed=1000)
            row = {"viewpoint": {"environment": args.environment, "distance_m": distance, "angle_deg": angle}}
            for method in args.methods:
                sim = _simulator(args.simulator, args.environment, distance, angle, args, Path(tmp) / method / text, 0,
                                 args.spp)
                row[method] = _run(method, Evaluator(sim, target), args)
                row[method]["spp"] = getattr(sim, "spp", None)
                row[method]["window_px"] = list(sim.window_px()) if hasattr(sim, "window_px") else None
            if "ga" in row and "fast" in row and row["fast"].get("renders"):
                ga, fast = row["ga"], row["fast"]
                row["render_ratio"] = round(ga["renders"] / fast["renders"], 1)
                row["fast_no_worse"] = (
                    "max_delta_e" in fast and "max_delta_e" in ga and fast["max_delta_e"] <= max(ga["max_delta_e"], 1.0)
                )
            rows.append(row)
            parts = [f"{args.environment} d={distance:g} theta={angle:g}:"]
            for method in args.methods:
                r = row[method]
                parts.append(f"{method} {r['renders']} renders {r['wall_s']:.0f} s max dE00 "
                             f"{r.get('max_delta_e', float('nan')):.3f}" + (" (ERROR)" if "error" in r else ""))
            if "render_ratio" in row:
                parts.append(f"ratio {row['render_ratio']:.0f}x")
            print("  ".join(parts), file=sys.stderr, flush=True)
            if args.json:  # after every viewpoint, so a long run can be read while it goes
                Path(args.json).write_text(json.dumps({"partial": True, "rows": rows}, indent=2) + "\n")
    ratios = [r["render_ratio"] for r in rows if "render_ratio" in r]
    document = {
        "benchmark": "calibration",
        "simulator": args.simulator,
        "spp": args.spp,
        "twin_spp": args.twin_spp,
        "model": args.model,
        "hidden": {"yellow": HIDDEN_YELLOW, "green": HIDDEN_GREEN},
        "camera": describe_perturbation(TYPICAL_CAMERA),
        "rows": rows,
        "min_render_ratio": min(ratios) if ratios else None,
        "total_wall_s": round(time.perf_counter() - started, 1),
    }
    text = json.dumps(document, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    if ratios:
        print(f"render ratio GA/fast: min {min(ratios):.0f}x over {len(ratios)} viewpoints "
              f"(target >= 50); total {document['total_wall_s']:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
