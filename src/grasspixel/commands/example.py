"""``grasspixel example``: the colour-scale mapping and the CG-vs-real comparison on bundled tables.

Needs no renderer: runs ``map`` on the bundled example Lab table and ``compare`` on the bundled
example "CG" table against it (the renderer-based main job is ``grasspixel demo``). The example values are made up for
illustration (environment ``example-illustration``); they are not the paper's data. One viewpoint
has dE00(G0, G4) > 12 and can show five levels, another has dE00(G0, G4) < 12 and cannot.
"""

from __future__ import annotations

import argparse
from importlib import resources
from pathlib import Path

from grasspixel.commands.compare import run_compare
from grasspixel.commands.map import make_console, run_map

__all__ = ["register", "run", "EXAMPLE_LAB", "EXAMPLE_LAB_CG", "example_path"]

EXAMPLE_LAB = "example_lab.csv"
EXAMPLE_LAB_CG = "example_lab_cg.csv"
NOTICE = "illustration values, not the paper's data"


def example_path(name: str) -> Path:
    """Path of a bundled example table (package data under ``grasspixel/data``)."""
    return Path(str(resources.files("grasspixel") / "data" / name))


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "example",
        help="map and compare the bundled example Lab tables (no rendering)",
        description=f"Runs `grasspixel map` and `grasspixel compare` on the bundled example tables ({NOTICE}).",
    )
    parser.add_argument(
        "--out", metavar="DIR", type=Path, default=Path("example-out"), help="output folder (default: example-out)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    console = make_console()
    real, cg = example_path(EXAMPLE_LAB), example_path(EXAMPLE_LAB_CG)
    out = Path(args.out)
    console.print(f"Example Lab tables: {NOTICE}.")
    console.print(f"  real: {real}\n  CG:   {cg}\n", soft_wrap=True)
    console.rule("grasspixel map (Section 5.3.1, Eq. 4)")
    run_map(real, 5, 3.0, out / "map", console=console)
    console.print()
    console.rule("grasspixel compare (Table 3, Section 5.3.2)")
    run_compare(cg, real, 5, 3.0, out / "compare", console=console)
    console.print()
    console.print(f"Outputs are in {out.resolve()} ({NOTICE}).", soft_wrap=True)
    return 0
