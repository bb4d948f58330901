"""``grasspixel compare CG.csv REAL.csv``: CG against real Lab, per viewpoint (Table 3, Section 5.3.2).

Both files are Lab tables with the same viewpoints and, per viewpoint, the same lengths. For each
viewpoint: dE00 per length with its mean and maximum (Table 3), the colour-scale mapping of both, and
per level whether the CG choice is in the real list with the dE00 between the real Lab at the CG
choice and the real reference. Writes ``comparison.csv`` (:data:`grasspixel.tables.COMPARISON_COLUMNS`)
and ``comparison.json`` into ``--out`` through the one writer of each in :mod:`grasspixel.tables`
(keys in ``docs/mapping.md``); nothing is written when an input is bad.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from grasspixel import __version__
from grasspixel.commands.map import (
    check_levels_for_series,
    add_mapping_options,
    check_levels_tolerance,
    make_console,
    short_lengths,
    viewpoint_title,
    write_outputs,
)
from grasspixel.errors import DataFileError
from grasspixel.fileio import check_writable_dir
from grasspixel.tables import (
    COMPARISON_COLUMNS,
    LabSeries,
    ViewpointComparison,
    comparison_document,
    comparison_rows,
    comparison_table_text,
    read_lab_table,
)

if TYPE_CHECKING:  # the mapping stage (SciPy, colour-science) is imported when a command runs
    from grasspixel.mapping import ColorScaleMapping, MappingComparison, SeriesComparison

__all__ = ["register", "run", "run_compare", "pair_series", "COMPARISON_CSV_COLUMNS"]

#: Columns of ``comparison.csv`` (the one schema, :data:`grasspixel.tables.COMPARISON_COLUMNS`).
COMPARISON_CSV_COLUMNS = COMPARISON_COLUMNS


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "compare",
        help="compare CG with real Lab tables (paper Table 3 and Section 5.3.2)",
        description=(
            "Per viewpoint: dE00 of CG against real Lab per length (mean and max, Table 3) and whether "
            "the lengths the CG colour-scale mapping chooses fall in the real lists (Section 5.3.2). "
            "Both files need the same viewpoints and lengths. Writes comparison.csv and comparison.json."
        ),
    )
    parser.add_argument("cg_table", metavar="CG.csv", type=Path, help="Lab table of the renders")
    parser.add_argument("real_table", metavar="REAL.csv", type=Path, help="Lab table of the photos")
    add_mapping_options(parser)
    parser.add_argument("--out", metavar="DIR", type=Path, default=Path("."), help="output folder (default: .)")
    parser.set_defaults(func=run)


def _describe(key: tuple[str, float, float]) -> str:
    return f"environment {key[0]!r}, distance_m {key[1]:g}, angle_deg {key[2]:g}"


def pair_series(
    cg_path: Path, cg_list: list[LabSeries], real_path: Path, real_list: list[LabSeries]
) -> list[tuple[LabSeries, LabSeries]]:
    """Match CG and real series by viewpoint, in the real file's order; same viewpoints and lengths."""
    from grasspixel.mapping.compare import LENGTH_MATCH_MM

    cg_by_key = {s.key: s for s in cg_list}
    real_by_key = {s.key: s for s in real_list}
    only_real = [k for k in real_by_key if k not in cg_by_key]
    only_cg = [k for k in cg_by_key if k not in real_by_key]
    if only_real or only_cg:
        parts = []
        if only_real:
            parts.append(f"{cg_path} lacks " + "; ".join(_describe(k) for k in only_real) + f" (present in {real_path})")
        if only_cg:
            parts.append(f"{real_path} lacks " + "; ".join(_describe(k) for k in only_cg) + f" (present in {cg_path})")
        raise DataFileError("the two files must have the same viewpoints: " + ", and ".join(parts))
    pairs = []
    for key, real in real_by_key.items():
        cg = cg_by_key[key]
        same = cg.lengths_mm.shape == real.lengths_mm.shape and np.allclose(
            cg.lengths_mm, real.lengths_mm, rtol=0, atol=LENGTH_MATCH_MM
        )
        if not same:
            in_cg = [x for x in cg.lengths_mm if not np.any(np.abs(real.lengths_mm - x) <= LENGTH_MATCH_MM)]
            in_real = [x for x in real.lengths_mm if not np.any(np.abs(cg.lengths_mm - x) <= LENGTH_MATCH_MM)]
            raise DataFileError(
                f"{cg_path} and {real_path}: at {_describe(key)} the lengths differ "
                f"(only in CG: {', '.join(f'{x:g}' for x in in_cg) or 'none'}; "
                f"only in real: {', '.join(f'{x:g}' for x in in_real) or 'none'}); they must be the same"
            )
        pairs.append((cg, real))
    return pairs


Result = "tuple[LabSeries, SeriesComparison, ColorScaleMapping, ColorScaleMapping, MappingComparison]"


def _entry(result: Result) -> ViewpointComparison:
    real, series_cmp, cg_map, real_map, map_cmp = result
    return ViewpointComparison(real.environment, real.distance_m, real.angle_deg, series_cmp, cg_map, real_map,
                               map_cmp)


def _verdict(feasible: bool) -> str:
    return "feasible" if feasible else "impossible"


def _print(console, results: list[Result], tolerance: float) -> None:
    from rich.markup import escape
    from rich.table import Table

    summary = Table(title="CG against real per viewpoint (Table 3)", title_justify="left")
    summary.add_column("environment", no_wrap=True)
    for name in ("d [m]", "angle [deg]", "mean dE00", "max dE00", "at [mm]"):
        summary.add_column(escape(name), justify="right")
    summary.add_column("feasible CG / real")
    summary.add_column("CG choices in real lists", no_wrap=True)
    for real, s, _, _, m in results:
        summary.add_row(
            escape(real.environment),
            f"{real.distance_m:g}",
            f"{real.angle_deg:g}",
            f"{s.mean_delta_e:.2f}",
            f"{s.max_delta_e:.2f}",
            f"{s.max_length_mm:.2f}",
            f"{'yes' if m.cg_feasible else 'no'} / {'yes' if m.real_feasible else 'no'}",
            f"{sum(d.cg_in_real_list is True for d in m.levels_detail)} of {m.levels}",
        )
    console.print(summary)
    console.print()
    for real, _, _, _, m in results:
        table = Table(title=f"{viewpoint_title(real)}: colour-scale mapping, CG and real", title_justify="left")
        table.add_column("level", justify="right")
        table.add_column(escape("CG lengths [mm]"))
        table.add_column(escape("real lengths [mm]"))
        table.add_column(escape("CG choice [mm]"), justify="right")
        table.add_column("in real list")
        table.add_column("dE00 to real Gn", justify="right")
        for d in m.levels_detail:
            table.add_row(
                str(d.level),
                short_lengths(d.cg_lengths_mm),
                short_lengths(d.real_lengths_mm),
                "-" if d.cg_best_length_mm is None else f"{d.cg_best_length_mm:.2f}",
                "-" if d.cg_in_real_list is None else ("yes" if d.cg_in_real_list else "no"),
                "-" if d.real_delta_e_at_cg is None else f"{d.real_delta_e_at_cg:.2f}",
            )
        console.print(table)
        verdict = "every CG choice is in the real list" if m.all_in_real_lists else "not every CG choice is in the real list"
        console.print(
            f"  {verdict} (tolerance {tolerance:g}; CG mapping {_verdict(m.cg_feasible)}, "
            f"real mapping {_verdict(m.real_feasible)}); last column: dE00 between the real Lab at the "
            "CG choice and the real reference Gn"
        )
        console.print()


def run_compare(
    cg_table: Path, real_table: Path, levels: int, tolerance: float, out: Path, console=None
) -> tuple[list[Result], list[Path]]:
    """Read both tables, compare every viewpoint, write the outputs and print the tables."""
    from grasspixel.mapping import color_scale_mapping, compare_mappings, compare_series

    check_levels_tolerance(levels, tolerance)
    check_writable_dir(out, "--out")
    cg_list = read_lab_table(cg_table)
    real_list = read_lab_table(real_table)
    pairs = pair_series(cg_table, cg_list, real_table, real_list)
    check_levels_for_series(levels, real_list)
    results: list[Result] = []
    for cg, real in pairs:
        series_cmp = compare_series(cg.labs, real.labs, real.lengths_mm)
        # Map CG on the real lengths (equal within LENGTH_MATCH_MM) so that choices match exactly.
        cg_map = color_scale_mapping(real.lengths_mm, cg.labs, levels, tolerance)
        real_map = color_scale_mapping(real.lengths_mm, real.labs, levels, tolerance)
        results.append((real, series_cmp, cg_map, real_map, compare_mappings(cg_map, real_map)))
    entries = [_entry(r) for r in results]
    document = comparison_document(entries, levels, tolerance, str(cg_table), str(real_table), __version__)
    paths = write_outputs(out, {"comparison.csv": comparison_table_text(comparison_rows(entries)), "comparison.json": document})
    console = console or make_console()
    _print(console, results, tolerance)
    for path in paths:
        console.print(f"wrote {path}", soft_wrap=True)
    return results, paths


def run(args: argparse.Namespace) -> int:
    run_compare(args.cg_table, args.real_table, args.levels, args.tolerance, args.out)
    return 0
