"""``grasspixel map LAB.csv``: the colour-scale mapping of every viewpoint in a Lab table.

One mapping (Section 5.3.1, Eq. 4) per ``(environment, distance_m, angle_deg)`` in the file. Prints a
Table 4-style table per viewpoint and writes ``mapping.csv`` (one row per viewpoint and level, the
schema of :data:`grasspixel.tables.MAPPING_COLUMNS` with ``source`` = ``table``; with ``--bands``, a
sensitivity study's band of each chosen length and the flag of a band wider than two steps) and ``mapping.json``
into ``--out``, through the one writer of each in :mod:`grasspixel.tables`. Every input is read and every mapping computed before anything is
written, so a bad file or value leaves no output behind. See ``docs/mapping.md``.
"""

from __future__ import annotations

from grasspixel.commands._options import add_renamed_option

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Sequence

from grasspixel import __version__
from grasspixel.commands._options import add_bands_option
from grasspixel.errors import DataFileError, InputError
from grasspixel.fileio import check_writable_dir, write_json, write_text
from grasspixel.tables import (
    MAPPING_COLUMNS,
    BandRow,
    LabSeries,
    ViewpointMapping,
    band_index,
    level_band,
    mapping_document,
    mapping_rows,
    mapping_table_text,
    read_lab_table,
    read_level_bands,
)

if TYPE_CHECKING:  # the mapping stage (SciPy, colour-science) is imported when a command runs
    from grasspixel.mapping import ColorScaleMapping

__all__ = [
    "register",
    "run",
    "run_map",
    "check_levels_tolerance",
    "map_all",
    "mapping_record",
    "mapping_csv_text",
    "band_text",
    "write_outputs",
    "MAPPING_CSV_COLUMNS",
]

#: Columns of ``mapping.csv`` (the one schema, :data:`grasspixel.tables.MAPPING_COLUMNS`).
MAPPING_CSV_COLUMNS = MAPPING_COLUMNS

def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "map",
        help="colour-scale mapping of a Lab table (paper Section 5.3.1, Eq. 4)",
        description=(
            "For every environment and viewpoint in LAB.csv (columns environment, distance_m, "
            "angle_deg, length_mm, L, a, b), find which green-grass lengths show each of N "
            "perceptually even colour levels. Writes mapping.csv and mapping.json into --out."
        ),
    )
    parser.add_argument("lab_table", metavar="LAB.csv", type=Path, help="tidy Lab table")
    add_mapping_options(parser)
    parser.add_argument("--out", metavar="DIR", type=Path, default=Path("."), help="output folder (default: .)")
    add_bands_option(parser, "mapping.csv and the printed tables")
    parser.set_defaults(func=run)


def add_mapping_options(parser: argparse.ArgumentParser) -> None:
    """``--levels`` and ``--tolerance-de00``, shared with ``compare``."""
    parser.add_argument("--levels", type=int, default=5, help="number of colour levels N >= 2 (default 5)")
    add_renamed_option(parser, "--tolerance-de00", "--tolerance", dest="tolerance", type=float, default=3.0,
                       help="dE00 tolerance of a level, inclusive (default 3.0, CGATS)")


def check_levels_tolerance(levels: int, tolerance: float) -> None:
    """Reject bad ``--levels`` / ``--tolerance-de00`` with the option's name in the message."""
    if levels < 2:
        raise InputError(f"--levels {levels}: too few; allowed: a whole number >= 2")
    if not math.isfinite(tolerance) or tolerance <= 0:
        raise InputError(f"--tolerance-de00 {tolerance}: not allowed; expected a finite dE00 > 0")


def check_levels_for_series(levels: int, series_list: Iterable[LabSeries]) -> None:
    """``--levels`` is at most the number of lengths of the file's longest series.

    (:func:`grasspixel.validation.check_levels`.) A series with fewer lengths than levels is still
    mapped and reported impossible; more levels than any series has lengths is never a mapping.
    """
    from grasspixel.validation import check_levels

    series_list = list(series_list)
    longest = max(series_list, key=lambda s: len(s.lengths_mm))
    check_levels(levels, len(longest.lengths_mm), "--levels",
                 where=f" of the longest series ({longest.environment}, {longest.distance_m:g} m, "
                       f"{longest.angle_deg:g} deg)")


def map_all(series_list: Iterable[LabSeries], levels: int, tolerance: float) -> list[tuple[LabSeries, ColorScaleMapping]]:
    """The mapping of every series."""
    from grasspixel.mapping import color_scale_mapping

    return [(s, color_scale_mapping(s.lengths_mm, s.labs, levels, tolerance)) for s in series_list]


def viewpoint_mapping(series: LabSeries, mapping: ColorScaleMapping, source: str = "table") -> ViewpointMapping:
    """The mapping of ``series`` as the table writers take it."""
    return ViewpointMapping(source, series.environment, series.distance_m, series.angle_deg, mapping)


def mapping_record(series: LabSeries, mapping: ColorScaleMapping, source: str = "table") -> dict[str, Any]:
    """One entry of ``mapping.json``'s ``mappings`` (:meth:`grasspixel.tables.ViewpointMapping.to_dict`)."""
    return viewpoint_mapping(series, mapping, source).to_dict()


def mapping_csv_text(results: Sequence[tuple[LabSeries, ColorScaleMapping]], bands: Sequence[BandRow] = ()) -> str:
    """``mapping.csv``: one row per viewpoint and level (:func:`grasspixel.tables.mapping_table_text`),
    with the bands of a study (:func:`grasspixel.tables.mapping_rows`)."""
    return mapping_table_text(mapping_rows([viewpoint_mapping(s, m) for s, m in results], bands))


def write_outputs(out: Path, files: dict[str, str | dict]) -> list[Path]:
    """Write each ``name: text or JSON-able dict`` into folder ``out``, atomically, and return the paths.

    Called only after every input has been validated, so that a bad input writes nothing.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file; expected a folder (created when missing)")
    paths = []
    for name, content in files.items():
        path = out / name
        try:
            paths.append(write_text(path, content) if isinstance(content, str) else write_json(path, content))
        except OSError as error:
            raise DataFileError(f"{path}: cannot be written ({error.strerror or error})") from None
    return paths


def make_console():
    """A rich console; wide enough in logs (not a terminal) that lists of lengths do not wrap."""
    from rich.console import Console

    return Console(width=None if sys.stdout.isatty() else 120, highlight=False)


def viewpoint_title(series: LabSeries) -> str:
    from rich.markup import escape

    return f"{escape(series.environment)}: d = {series.distance_m:g} m, angle = {series.angle_deg:g} deg"


def short_lengths(lengths: Sequence[float]) -> str:
    """Lengths as the paper prints them (two decimals)."""
    return ", ".join(f"{x:.2f}" for x in lengths) if lengths else "(none)"


def print_mapping(console, series: LabSeries, m: ColorScaleMapping, bands: dict | None = None,
                  banded: bool = False) -> None:
    """A Table 4-style table for one viewpoint, then its verdict; with ``banded``, each chosen
    length's band from this viewpoint's ``bands`` (:func:`grasspixel.tables.band_index`), or a line
    saying the study has none here."""
    from rich.markup import escape
    from rich.table import Table

    table = Table(title=viewpoint_title(series), title_justify="left")
    table.add_column("level", justify="right")
    table.add_column("reference L*, a*, b*", justify="right")
    table.add_column(escape("lengths within tolerance [mm]"))
    table.add_column(escape("best [mm]"), justify="right")
    table.add_column("dE00", justify="right")
    if bands is not None:
        table.add_column(escape("band [mm]"), no_wrap=True)
    for n in range(m.levels):
        best = m.best_lengths[n]
        cells = [
            str(n),
            ", ".join(f"{v:6.2f}" for v in m.references[n]),
            short_lengths(m.candidates[n]),
            "-" if best is None else f"{best:.2f}",
            "-" if m.best_delta_e[n] is None else f"{m.best_delta_e[n]:.2f}",
        ]
        if bands is not None:
            cells.append(band_text(level_band(n, m.levels, m.lengths_mm, bands)))
        table.add_row(*cells)
    console.print(table)
    if banded and bands is None:
        console.print("  no band: the study's bands.csv has no band for this viewpoint")
    ends = f"dE00(G0, G{m.levels - 1}) = {m.delta_e_ends:.2f}, tolerance {m.tolerance:g}"
    if m.feasible:
        console.print(f"  feasible: {ends}")
    else:
        console.print(f"  impossible: {ends}")
        for problem in m.problems:
            console.print(f"    - {escape(problem)}")
    console.print()


def band_text(band: Any) -> str:
    """A band as the tables print it: ``9.00 - 10.50``, flagged when wider than two steps."""
    if band is None:
        return "-"
    return f"{band.low_mm:.2f} - {band.high_mm:.2f}" + (" (wider than two steps)" if band.wider_than_two_steps else "")


def run_map(
    lab_table: Path, levels: int, tolerance: float, out: Path, console=None, bands_file: Path | None = None
) -> tuple[list[tuple[LabSeries, ColorScaleMapping]], list[Path]]:
    """Read, map, write and print; returns the results and the paths written. ``bands_file``: a
    sensitivity study's ``bands.csv``, whose bands go into ``mapping.csv`` and the printed tables."""
    check_levels_tolerance(levels, tolerance)
    check_writable_dir(out, "--out")
    series_list = read_lab_table(lab_table)
    check_levels_for_series(levels, series_list)
    bands = read_level_bands(bands_file, levels) if bands_file is not None else []
    results = map_all(series_list, levels, tolerance)
    document = mapping_document([viewpoint_mapping(s, m) for s, m in results], levels, tolerance,
                                {"table": str(lab_table)}, __version__)
    paths = write_outputs(out, {"mapping.csv": mapping_csv_text(results, bands), "mapping.json": document})
    console = console or make_console()
    index = band_index(bands, levels)
    for series, m in results:
        print_mapping(console, series, m, index.get(series.key), banded=bands_file is not None)
    feasible = sum(m.feasible for _, m in results)
    console.print(f"{feasible} of {len(results)} viewpoint(s) can show {levels} levels.")
    for path in paths:
        console.print(f"wrote {path}", soft_wrap=True)
    return results, paths


def run(args: argparse.Namespace) -> int:
    run_map(args.lab_table, args.levels, args.tolerance, args.out, bands_file=args.bands)
    return 0
