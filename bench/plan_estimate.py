"""Benchmark: the plan's estimate against the run, on ``grasspixel demo --quick``, cold and warm.

Runs ``demo --quick`` twice into one new render cache (so the first run finds no render, no
journal and no rate record: its plan counts from the experiment's shape and times a few
calibration renders; the second finds everything cached and the first run's journal and record),
each as a fresh process with its progress bar on (stderr is a pipe, so the bar is printed once, at
its end). For each run it compares

- the plan's seconds (``manifest.json``'s ``plan.estimate_s``) with the process's wall time (what
  a user waits for: the interpreter's start and imports included);
- the plan's renders to do with the renders made (the run's journal: render-cache misses, and the
  spectral reference's photographs when they were made);
- the bar's last ``N/N`` with the renders the run asked for (it must end at N/N).

The issue's target (issue 25) is a plan within 1.5 x of the actual, cold and warm.

Usage::

    python bench/plan_estimate.py                   # into a temporary folder, removed after
    python bench/plan_estimate.py --json out.json --keep DIR

Prints one JSON document on stdout (and to ``--json``) and a readable line per run on stderr. Set
``GRASSPIXEL_DRJIT_THREADS`` as for any run; on a shared machine the figures follow its load
(the load average is recorded with them).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The issue's bound on planned / actual (and actual / planned).
TARGET_RATIO = 1.5


def _run_demo(out: Path, cache: Path) -> dict:
    """One ``demo --quick`` into ``out`` with the render cache ``cache``: its figures."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "grasspixel", "demo", "--quick", "--out", str(out),
                           "--cache", str(cache)], capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"demo --quick failed (exit {done.returncode}): {done.stderr[-2000:]}")
    manifest = json.loads((out / "manifest.json").read_text())
    journal = max((cache / "plans").glob("[0-9a-f]*.json"), key=lambda p: p.stat().st_mtime)
    record = json.loads(journal.read_text())
    reference = record.get("reference") or {}
    # the spectral photographs are asked for (and counted) only when they are made; cached, they are one folder
    made_reference = not (manifest.get("synthetic_reference_settings") or {}).get("cached", True) if reference else False
    # the bar's last "N/M", before its bar and elapsed time (rich prints the bar once, at its end, to a pipe)
    bars = re.findall(r"(\d+)/(\d+) +[\u2501\u2578\u257a ]*\d+:\d\d:\d\d", done.stderr)
    plan = manifest["plan"]
    return {
        "planned_s": plan["estimate_s"], "actual_s": round(wall, 1),
        "ratio": round(plan["estimate_s"] / wall, 3) if wall else None,
        "planned_renders": plan["renders"], "planned_to_render": plan["to_render"],
        "asked_renders": len(record["keys"]) + (int(reference.get("renders", 0)) if made_reference else 0),
        "made_renders": int(record["renders"]) + (int(reference.get("renders", 0)) if made_reference else 0),
        "bar_end": [int(v) for v in bars[-1]] if bars else None,
        "plan_line": next((line for line in done.stderr.splitlines() if line.startswith("plan:")), ""),
        "load_average": os.getloadavg()[0],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=None, help="also write the JSON document here")
    parser.add_argument("--keep", type=Path, default=None, help="work in DIR (kept) instead of a temporary folder")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="grasspixel-plan-bench-") as scratch:
        root = args.keep or Path(scratch)
        runs = {}
        for name in ("cold", "warm"):
            runs[name] = _run_demo(root / f"out-{name}", root / "cache")
            run = runs[name]
            within = 1 / TARGET_RATIO <= run["ratio"] <= TARGET_RATIO
            print(f"{name}: planned {run['planned_s']:.0f} s, took {run['actual_s']:.0f} s (x{run['ratio']:.2f}, "
                  f"{'within' if within else 'outside'} {TARGET_RATIO}x); planned {run['planned_to_render']} renders "
                  f"to do, made {run['made_renders']}; bar ended at {run['bar_end']} of "
                  f"{run['asked_renders']} asked; load {run['load_average']:.1f}", file=sys.stderr)
    document = {"benchmark": "plan_estimate", "command": "grasspixel demo --quick", "cpu_count": os.cpu_count(),
                "drjit_threads": os.environ.get("GRASSPIXEL_DRJIT_THREADS"), "target_ratio": TARGET_RATIO,
                "runs": runs}
    text = json.dumps(document, indent=2)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
