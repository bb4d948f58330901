"""Benchmark: wall time of ``grasspixel --help`` and of every ``grasspixel SUBCOMMAND --help``.

Each figure is a fresh Python process (``python -m grasspixel ... --help``), so it includes the
interpreter's start and every import the parser needs, with byte code cached as in an installed
package: what a user waits for. The target is under
0.5 s each (issue 25); the commands import their heavy modules (colour-science, matplotlib, SciPy,
Mitsuba, Dask) only when they run.

Usage::

    python bench/cli_help.py                 # 3 runs of each, the median (and min) reported
    python bench/cli_help.py --repeat 5 --json out.json

Prints one JSON document on stdout (and to ``--json``) and a readable line on stderr. On a shared
machine the wall times follow its load (recorded with them); the minimum is the least disturbed.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The issue's limit for one ``--help``, in seconds.
TARGET_S = 0.5

_LIST_COMMANDS = (
    "import argparse; from grasspixel.cli import build_parser; p = build_parser(); "
    "a = next(x for x in p._actions if isinstance(x, argparse._SubParsersAction)); "
    "print('\\n'.join(sorted(a.choices)))"
)


def _environment(bytecode_dir: str) -> dict[str, str]:
    """This checkout's ``src`` first on the path, and byte code cached in ``bytecode_dir``.

    An installed package has its byte code compiled (pip does it); a checkout run with
    ``PYTHONDONTWRITEBYTECODE`` compiles every module at every start, which is not what a user
    waits for. The cache goes to a folder of its own (``PYTHONPYCACHEPREFIX``), not into the tree.
    """
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[1] / "src")
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = bytecode_dir
    return env


def subcommands(env: dict[str, str]) -> list[str]:
    """The sub-command names, from the parser itself (not timed)."""
    out = subprocess.run([sys.executable, "-c", _LIST_COMMANDS], env=env, check=True, capture_output=True, text=True)
    return out.stdout.split()


def time_help(argv: list[str], env: dict[str, str], repeat: int) -> list[float]:
    """Wall seconds of ``python -m grasspixel *argv --help``, ``repeat`` fresh processes."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "grasspixel", *argv, "--help"], env=env, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    return times


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="fresh processes per command (default 3)")
    parser.add_argument("--json", type=Path, default=None, help="also write the JSON here")
    args = parser.parse_args()
    bytecode = tempfile.TemporaryDirectory(prefix="grasspixel-bench-pycache-")
    env = _environment(bytecode.name)
    # Untimed starts first, so that the byte code of every command's imports is cached.
    names = subcommands(env)
    for name in names:
        time_help([name], env, 1)
    rows = {}
    for name in ["(none)", *names]:
        argv = [] if name == "(none)" else [name]
        times = time_help(argv, env, args.repeat)
        rows[name] = {"median_s": round(statistics.median(times), 3), "min_s": round(min(times), 3),
                      "max_s": round(max(times), 3)}
    worst = max(rows, key=lambda k: rows[k]["median_s"])
    document = {"bench": "cli_help", "python": sys.version.split()[0], "repeat": args.repeat,
                "target_s": TARGET_S, "cpu_count": os.cpu_count(), "load_average_1min": os.getloadavg()[0],
                "commands": rows,
                "worst": {"command": worst, **rows[worst]},
                "all_under_target": all(r["median_s"] < TARGET_S for r in rows.values())}
    text = json.dumps(document, indent=2)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n")
    bytecode.cleanup()
    top, load = rows["(none)"], os.getloadavg()[0]
    print(f"grasspixel --help: {top['median_s']:.2f} s (min {top['min_s']:.2f}); slowest SUBCOMMAND --help: {worst} "
          f"{rows[worst]['median_s']:.2f} s (min {rows[worst]['min_s']:.2f}); median and min of {args.repeat}, load "
          f"average {load:.1f} on {os.cpu_count()} cores; {'all' if document['all_under_target'] else 'NOT all'} "
          f"under {TARGET_S} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
