"""Benchmark: the shared control table of an audience (docs/display.md, "One setting for an audience").

The seats' sweeps are the expensive part of ``[display]`` (one per seat, through the render cache);
this times what comes after them: :func:`grasspixel.mapping.audience_lut` for a growing number of
seats, each a copy of one of the shipped example Lab table's series shifted a little (made-up
illustration values), at ``--bits``. Reported per seat count: wall seconds of the whole call (the
seats' own tables included) and of the seats' own tables alone, and the worst seat's error.

Usage::

    python bench/audience.py                 # 1, 3, 9 and 18 seats at 8 bits
    python bench/audience.py --seats 1 27 --bits 10 --json out.json

Prints one JSON document on stdout (and to ``--json``) and a readable line per seat count on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from grasspixel.commands.example import EXAMPLE_LAB, example_path
from grasspixel.mapping import audience_lut, linear_control_lut
from grasspixel.tables import read_lab_table


def seat_series(count: int) -> tuple[np.ndarray, np.ndarray]:
    """``count`` seats: the example's series in turn, each seat shifted by up to 1 in L* (seeded)."""
    series = read_lab_table(example_path(EXAMPLE_LAB))
    rng = np.random.default_rng(0)
    labs = [series[i % len(series)].labs + [rng.uniform(-1.0, 1.0), 0.0, 0.0] for i in range(count)]
    return series[0].lengths_mm, np.stack(labs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seats", type=int, nargs="+", default=[1, 3, 9, 18])
    parser.add_argument("--bits", type=int, default=8)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    rows = []
    for count in args.seats:
        lengths, labs = seat_series(count)
        start = time.perf_counter()
        for seat in labs:
            linear_control_lut(lengths, seat, bits=args.bits)
        own_s = time.perf_counter() - start
        start = time.perf_counter()
        audience = audience_lut(lengths, labs, bits=args.bits)
        total_s = time.perf_counter() - start
        rows.append({"seats": count, "bits": args.bits, "wall_s": round(total_s, 3), "own_tables_s": round(own_s, 3),
                     "max_delta_e": audience.max_delta_e})
        print(f"{count} seat(s) at {args.bits} bits: {total_s:.2f} s in all, {own_s:.2f} s of it the seats' own "
              f"tables; worst seat {audience.max_delta_e:.2f} dE00", file=sys.stderr)
    document = {"benchmark": "audience_lut", "rows": rows}
    text = json.dumps(document, indent=2)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
