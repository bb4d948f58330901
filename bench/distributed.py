"""Benchmark of experiments on a Dask cluster (``docs/cluster.md``).

Measures, on this machine, a small experiment (by default two booth viewpoints, lengths 0, 7.5,
15 mm, the thin model at 4 spp, a synthetic reference and a per-viewpoint fast calibration) run

- serially (no cluster), then on a LocalCluster of 1 and of 2 single-threaded workers, each with an
  empty render cache: wall time, the cluster's overhead and each task's (viewpoint's) wall time and
  peak memory on its worker;

and predicts from those figures the wall time of the full demo with the default (sub-surface)
model at the default quality on 16 and 64 workers: 24 viewpoint tasks (2 rooms x 12 viewpoints)
scheduled longest first over the workers, each task costing the renders of one viewpoint (21
reference lengths, ~12 calibration renders, 21 sweep lengths) at the per-length seconds measured
by ``bench/render.py`` for the default model (``docs/rendering.md``), on workers of this machine's
size, plus the cluster overhead measured here. The same schedule model applied to the small
experiment's own task costs is compared with its measured 2-worker wall time (a check of the model).

Prints one JSON document and a readable line per figure::

    python bench/distributed.py                 # ~5 min on 2 cores
    python bench/distributed.py --workers 1,2,4 --spp 8
"""

from __future__ import annotations

import argparse
import heapq
import json
import sys
import tempfile
import time
from pathlib import Path

# This file's name is the Dask package's: run as a script, its folder would come first on sys.path
# and `import distributed` would import this file.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

#: Seconds per length at the default quality (noise 0.1 dE00) of the default sub-surface model on
#: this project's 2-core machine, lowest and highest over the 12 viewpoints of each room, as
#: ``bench/render.py --model subsurface`` measured them (docs/rendering.md).
SUBSURFACE_SECONDS_PER_LENGTH = {"iso3664": (23.0, 350.0), "classroom": (4.7, 13.6)}

#: Renders of one viewpoint's chain, in lengths: 21 reference lengths, 21 sweep lengths and the
#: fast calibration's renders (12 in the runner's progress count); the chart's top-up is inside the
#: per-length figure (a 21st of the chart per length).
LENGTHS_PER_TASK = 21 + 21 + 12

EXPERIMENT = """
[experiment]
name = "bench-distributed"
[[environments]]
preset = "iso3664"
[viewpoints]
distances_m = [{distances}]
angles_deg = [0.0]
[lengths]
start_mm = 0.0
stop_mm = 15.0
step_mm = {step_mm}
[materials]
model = "thin"
[quality]
preset = "draft"
spp = {spp}
seed = 0
[synthetic_reference]
yellow = [1.12, 0.92, 0.18]
green = [0.38, 0.86, 0.33]
exposure = 0.85
white_balance = [1.06, 1.0, 0.9]
noise = 0.01
seed = 12345
[calibration]
method = "fast"
mode = "per-viewpoint"
[mapping]
levels = 3
tolerance = 3.0
"""


def longest_first_makespan(task_seconds: list[float], workers: int, overhead_s: float = 0.0) -> float:
    """Wall time of tasks scheduled longest first on ``workers`` identical workers (LPT), plus a fixed
    overhead (cluster start, results back, tables): a good estimate of Dask's greedy scheduling of
    independent tasks of known cost.

    >>> longest_first_makespan([4.0, 3.0, 3.0, 2.0], 2)
    6.0
    """
    loads = [0.0] * max(1, workers)
    heapq.heapify(loads)
    for seconds in sorted(task_seconds, reverse=True):
        heapq.heappush(loads, heapq.heappop(loads) + seconds)
    return max(loads) + overhead_s


def _run(config_path: Path, out: Path, cache: Path, workers: int | None) -> dict:
    from grasspixel.experiment import load_experiment
    from grasspixel.experiment.distributed import ClusterSettings
    from grasspixel.experiment.runner import run_experiment

    config = load_experiment(config_path)
    cluster = ClusterSettings(workers=workers) if workers else None
    started = time.perf_counter()
    summary = run_experiment(config, out_dir=out, cache_dir=cache, progress=False, report=False, cluster=cluster)
    wall = time.perf_counter() - started
    manifest = json.loads((out / "manifest.json").read_text())
    return {"workers": workers or 0, "wall_s": round(wall, 2), "renders": summary.renders,
            "tasks": (manifest.get("cluster") or {}).get("tasks", [])}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts (default 1,2)")
    parser.add_argument("--spp", type=int, default=4)
    parser.add_argument("--distances", default="1.0,3.0", help="booth distances at theta 0 (one task each)")
    parser.add_argument("--step-mm", type=float, default=7.5)
    parser.add_argument("--predict", default="16,64", help="worker counts to predict the full demo for")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="grasspixel-bench-distributed-") as tmp:
        root = Path(tmp)
        config_path = root / "experiment.toml"
        config_path.write_text(EXPERIMENT.format(distances=args.distances, step_mm=args.step_mm, spp=args.spp))
        runs = [_run(config_path, root / "serial", root / "cache-serial", None)]
        for count in (int(v) for v in args.workers.split(",")):
            runs.append(_run(config_path, root / f"w{count}", root / f"cache-w{count}", count))

    serial = runs[0]["wall_s"]
    one = next((r for r in runs if r["workers"] == 1), None)
    overhead = round(one["wall_s"] - sum(t["wall_s"] for t in one["tasks"]), 2) if one else None
    figures: dict = {"machine_cores": __import__("os").cpu_count(), "experiment": {
        "viewpoints": args.distances, "step_mm": args.step_mm, "spp": args.spp, "model": "thin"},
        "runs": runs, "cluster_overhead_s": overhead}
    for run in runs[1:]:
        costs = [t["wall_s"] for t in run["tasks"]]
        figures.setdefault("schedule_check", []).append({
            "workers": run["workers"], "measured_wall_s": run["wall_s"],
            "predicted_wall_s": round(longest_first_makespan(costs, run["workers"], overhead or 0.0), 2)})

    prediction = {}
    for bound, pick in (("best", 0), ("worst", 1)):
        tasks = [LENGTHS_PER_TASK * SUBSURFACE_SECONDS_PER_LENGTH[room][pick] for room in SUBSURFACE_SECONDS_PER_LENGTH
                 for _ in range(12)]
        prediction[bound] = {str(p): round(longest_first_makespan(tasks, int(p), overhead or 0.0) / 60.0, 1)
                             for p in args.predict.split(",")}
        prediction[bound]["serial"] = round(sum(tasks) / 60.0, 1)
    figures["full_demo_subsurface_default_quality_minutes"] = prediction
    print(json.dumps(figures, indent=2))
    print(f"serial {serial:.1f} s; " + "; ".join(f"{r['workers']} workers {r['wall_s']:.1f} s" for r in runs[1:])
          + f"; cluster overhead {overhead} s", file=sys.stderr)
    for check in figures.get("schedule_check", []):
        print(f"schedule model check, {check['workers']} workers: predicted {check['predicted_wall_s']} s, "
              f"measured {check['measured_wall_s']} s", file=sys.stderr)
    for bound, values in prediction.items():
        print(f"full demo, default model, default quality ({bound} case): serial {values['serial']} min, "
              + ", ".join(f"{p} workers {values[p]} min" for p in args.predict.split(",")), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
