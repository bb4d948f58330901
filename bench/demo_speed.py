"""Benchmark: how long ``grasspixel demo`` takes on this machine, and how busy it keeps its cores.

Runs the demo (``--quick`` by default, the whole one with ``--full``) as a fresh process into a new,
empty render cache in a temporary folder, and measures

- the wall time (what a user waits for: the interpreter's start and imports included);
- the CPU time, user + system, of the process and every process it started (the spectral
  reference's photographing process, Dask workers): ``getrusage(RUSAGE_CHILDREN)`` before and
  after, which counts every child that was waited for;
- CPU / wall (on 2 cores, 2.0 is both cores busy all the time; issue 23 asks for at least 1.8 on
  the whole demo) and the renders the run made (its summary line).

``--warm`` runs the demo a second time into the same cache (everything cached: the work around
the renders alone). ``--compare REV`` first runs the code of the git revision ``REV`` (its ``src/``
from ``git archive`` into a temporary folder, put first on ``PYTHONPATH``) and then this working
tree's, back to back in one call (a shared machine's load drifts: compare only runs of one call),
and says whether every CSV of the two results directories is byte-identical (the renders have
fixed seeds, so a change of speed alone must not change a digit).

Usage::

    python bench/demo_speed.py                       # demo --quick, cold
    python bench/demo_speed.py --warm --compare main # main's code and this tree's, cold then cached
    python bench/demo_speed.py --full --compare main # the whole demo, twice (about an hour on 2 cores)

Prints one JSON document on stdout (and to ``--json``) and a readable line per run on stderr, with
the load average before the run (on a shared machine the figures follow it). Dr.Jit's threads are
what the environment says (``GRASSPIXEL_DRJIT_THREADS``; by default one per core), as for any run.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _load_average() -> float:
    return round(os.getloadavg()[0], 2)


def run_demo(src: Path, out: Path, cache: Path, full: bool) -> dict:
    """One demo run with the package at ``src`` (a ``src/`` folder) into ``out`` with the cache ``cache``."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(src)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    command = [sys.executable, "-m", "grasspixel", "demo", "--out", str(out), "--cache", str(cache), "--no-progress",
               "--yes"] + ([] if full else ["--quick"])
    load = _load_average()
    cpu_before = _children_cpu_s()
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    cpu = _children_cpu_s() - cpu_before
    if done.returncode != 0:
        raise SystemExit(f"demo failed (exit {done.returncode}): {done.stderr[-2000:]}")
    found = re.search(r"(\d+) renders, (\d+) cache hits", done.stdout + done.stderr)
    return {"wall_s": round(wall, 1), "cpu_s": round(cpu, 1), "cpu_per_wall": round(cpu / wall, 2),
            "renders": int(found.group(1)) if found else None, "cache_hits": int(found.group(2)) if found else None,
            "load_average_before": load}


def differing_csvs(first: Path, second: Path) -> list[str]:
    """The CSV files (relative paths) that are not byte-identical in two results directories."""
    names = sorted({p.relative_to(first) for p in first.rglob("*.csv")} | {p.relative_to(second) for p in second.rglob("*.csv")})
    return [str(n) for n in names
            if not ((first / n).is_file() and (second / n).is_file() and filecmp.cmp(first / n, second / n, shallow=False))]


def _revision_src(revision: str, folder: Path) -> Path:
    """``src/`` of a git revision, extracted into ``folder``."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", revision, "src"],
                             capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive.stdout, check=True)
    return folder / "src"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--full", action="store_true", help="the whole demo (default: demo --quick)")
    parser.add_argument("--warm", action="store_true", help="run again into the same cache (everything cached)")
    parser.add_argument("--compare", metavar="REV", default=None,
                        help="first run git revision REV's code, then this tree's, and compare their CSVs")
    parser.add_argument("--json", type=Path, default=None, help="also write the JSON document here")
    parser.add_argument("--keep", type=Path, default=None, help="keep the results and caches in this folder")
    args = parser.parse_args(argv)

    work = Path(tempfile.mkdtemp(prefix="grasspixel-demo-speed-")) if args.keep is None else args.keep
    work.mkdir(parents=True, exist_ok=True)
    codes = {}
    if args.compare is not None:
        (work / "revision").mkdir(exist_ok=True)
        codes[args.compare] = _revision_src(args.compare, work / "revision")
    codes["working tree"] = ROOT / "src"
    report: dict = {"demo": "full" if args.full else "quick", "cores": os.cpu_count(),
                    "drjit_threads": os.environ.get("GRASSPIXEL_DRJIT_THREADS") or "one per core", "runs": []}
    try:
        for index, (name, src) in enumerate(codes.items()):
            case = work / f"case{index}"
            for phase in ("cold", "warm") if args.warm else ("cold",):
                figures = run_demo(src, case / f"out-{phase}", case / "cache", args.full)
                figures.update(code=name, cache=phase)
                report["runs"].append(figures)
                print(f"demo{'' if args.full else ' --quick'} [{name}, {phase} cache]: {figures['wall_s']:.1f} s wall, "
                      f"{figures['cpu_s']:.1f} s CPU, CPU/wall {figures['cpu_per_wall']:.2f}, "
                      f"{figures['renders']} renders (load average {figures['load_average_before']})", file=sys.stderr)
        if args.compare is not None:
            report["csv_differing"] = differing_csvs(work / "case0" / "out-cold", work / "case1" / "out-cold")
            cold = [r for r in report["runs"] if r["cache"] == "cold"]
            report["speedup_cold"] = round(cold[0]["wall_s"] / cold[1]["wall_s"], 2)
            print(f"cold: {report['speedup_cold']:.2f} x faster than {args.compare}; CSVs "
                  + ("byte-identical" if not report["csv_differing"] else f"differing: {report['csv_differing']}"),
                  file=sys.stderr)
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    text = json.dumps(report, indent=2)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
