"""``grasspixel lut LAB.csv``: the N-bit linear control table of every viewpoint in a Lab table.

One table (:func:`grasspixel.mapping.linear_control_lut`, Eq. 4 for every gray level) per
``(environment, distance_m, angle_deg)`` of the file, or of those that ``--environment``,
``--distance-m`` and ``--angle-deg`` pick. All of them go into one ``lut.csv`` (viewpoint columns
first, as ``mapping.csv``: the one writer :func:`grasspixel.tables.lut_table_text`) and one
``lut.json`` (:func:`grasspixel.tables.lut_document`) in ``--out``. Every input is read and every
table computed before anything is written, so a bad file or value leaves no output behind. See
``docs/display.md``.

The module imports only the standard library and :mod:`grasspixel.errors` when it is loaded
(``grasspixel --help`` loads every command); numpy, scipy and colour come inside :func:`run`.
"""

from __future__ import annotations

from grasspixel.commands._options import add_renamed_option

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from grasspixel.errors import InputError

__all__ = ["register", "run", "LutRequest", "run_lut", "select_series"]


@dataclass(frozen=True)
class LutRequest:
    """The options of one ``grasspixel lut`` call (None: not given)."""

    lab_table: Path
    bits: int = 8
    out: Path = Path(".")
    step_mm: float | None = None
    tolerance: float | None = None
    environment: str | None = None
    distance_m: float | None = None
    angle_deg: float | None = None


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "lut",
        help="N-bit linear control table of a Lab table (Eq. 4 for every gray level)",
        description=(
            "For every environment and viewpoint in LAB.csv (or those the viewpoint options pick), the "
            "green-grass length of each gray level 0 .. 2**bits - 1 whose colour lies that fraction of the "
            "way from G0 to Gmax in CIEDE2000. Writes lut.csv and lut.json into --out."
        ),
    )
    parser.add_argument("lab_table", metavar="LAB.csv", type=Path, help="tidy Lab table")
    parser.add_argument("--bits", type=int, default=8, help="bits per level, 1 to 10 (default 8: 256 levels)")
    parser.add_argument("--step-mm", type=float, default=None, metavar="S",
                        help="actuator resolution: lengths are the shortest + k * S (default: a dense grid)")
    add_renamed_option(parser, "--tolerance-de00", "--tolerance", dest="tolerance", type=float, default=None,
                       help="dE00 a viewer tells apart (default: the mapping's, 3.0, CGATS)")
    parser.add_argument("--environment", metavar="E", default=None, help="only the viewpoints of this environment")
    parser.add_argument("--distance-m", type=float, metavar="D", default=None, help="only the viewpoints at D m")
    parser.add_argument("--angle-deg", type=float, metavar="T", default=None, help="only the viewpoints at T deg")
    parser.add_argument("--out", metavar="DIR", type=Path, default=Path("."), help="output folder (default: .)")
    parser.set_defaults(func=run)


def _check_options(request: LutRequest) -> float:
    """Reject bad options by name before any file is read; returns the tolerance to use."""
    from grasspixel.mapping.lut import check_bits
    from grasspixel.mapping.scale import TOLERANCE_DE00

    check_bits(request.bits, "--bits")
    if request.step_mm is not None and not (math.isfinite(request.step_mm) and request.step_mm > 0):
        raise InputError(f"--step-mm {request.step_mm:g}: not allowed; expected a number > 0 (mm)")
    tolerance = TOLERANCE_DE00 if request.tolerance is None else request.tolerance
    if not math.isfinite(tolerance) or tolerance <= 0:
        raise InputError(f"--tolerance-de00 {tolerance}: not allowed; expected a finite dE00 > 0")
    return tolerance


def select_series(series_list: list[Any], request: LutRequest) -> list[Any]:
    """The series whose viewpoint matches every viewpoint option given (numbers by value)."""
    picked = [s for s in series_list
              if (request.environment is None or s.environment == request.environment.strip())
              and (request.distance_m is None or s.distance_m == request.distance_m)
              and (request.angle_deg is None or s.angle_deg == request.angle_deg)]
    if not picked:
        asked = ", ".join(f"{name} {value:g}" if isinstance(value, float) else f"{name} {value!r}"
                          for name, value in (("--environment", request.environment),
                                              ("--distance-m", request.distance_m),
                                              ("--angle-deg", request.angle_deg)) if value is not None)
        have = "; ".join(f"{s.environment} {s.distance_m:g} m {s.angle_deg:g} deg" for s in series_list)
        raise InputError(f"{asked}: no such viewpoint in {request.lab_table}; it has: {have}")
    return picked


def _describe(series: Any) -> str:
    return f"{series.environment}, {series.distance_m:g} m, {series.angle_deg:g} deg"


def _summary_line(series: Any, lut: Any) -> str:
    unreachable = lut.unreachable_levels
    return (f"{_describe(series)}: {lut.levels} levels, dE00(G0, G{lut.levels - 1}) = {lut.delta_e_ends:.2f}; "
            f"R^2 = {lut.r_squared:.4f}; largest error {lut.max_delta_e:.2f} at level {lut.max_delta_e_level}; "
            f"{lut.distinguishable_steps} steps a viewer tells apart (tolerance {lut.tolerance:g}); "
            f"{len(unreachable)} level(s) not reachable monotonically"
            + (f" (costing up to {lut.max_monotone_excess_de00:.3f})" if unreachable else ""))


def run_lut(request: LutRequest, console=None) -> tuple[list[tuple[Any, Any]], list[Path]]:
    """Check, read, compute every table, write ``lut.csv`` and ``lut.json``, print one line per
    viewpoint; returns ``[(series, LinearControlLut), ...]`` and the paths written."""
    from grasspixel import __version__
    from grasspixel.commands.map import make_console, write_outputs
    from grasspixel.fileio import check_writable_dir
    from grasspixel.mapping.lut import linear_control_lut
    from grasspixel.tables import LutTable, lut_document, lut_table_text, read_lab_table

    tolerance = _check_options(request)
    check_writable_dir(request.out, "--out")
    series_list = select_series(read_lab_table(request.lab_table), request)
    results = []
    for series in series_list:
        try:
            lut = linear_control_lut(series.lengths_mm, series.labs, request.bits, request.step_mm, tolerance)
        except InputError as error:
            raise type(error)(f"{request.lab_table}: {_describe(series)}: {error}") from None
        results.append((series, lut))
    tables = [LutTable.from_lut(*series.key, lut) for series, lut in results]
    paths = write_outputs(request.out, {"lut.csv": lut_table_text(tables),
                                        "lut.json": lut_document(tables, str(request.lab_table), __version__)})
    console = console or make_console()
    for series, lut in results:
        console.print(_summary_line(series, lut), soft_wrap=True)
    for path in paths:
        console.print(f"wrote {path}", soft_wrap=True)
    return results, paths


def run(args: argparse.Namespace) -> int:
    run_lut(LutRequest(args.lab_table, args.bits, args.out, args.step_mm, args.tolerance, args.environment,
                       args.distance_m, args.angle_deg))
    return 0
