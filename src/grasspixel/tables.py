"""Every CSV table grasspixel reads or writes: one module, one writer per table, one schema.

Two tables travel between the stages (and between labs: real data can be typed in by hand):

- the **Lab table**, one row per observation of the grass pixel,
  ``environment, distance_m, angle_deg, length_mm, L, a, b`` (CIE 1976 L*a*b*, ICC D50 white), read
  into one :class:`LabSeries` per environment and viewpoint (``environment, distance_m,
  angle_deg``) with its lengths sorted;
- the **reference chart table**, one row per chart patch,
  ``environment, distance_m, angle_deg, patch_id, R, G, B`` (linear ACEScg means of the chart in the
  0 mm photo at that viewpoint), read into one :class:`ChartMeasurement` per viewpoint.

Readers validate everything and raise :class:`~grasspixel.errors.DataFileError` with one line that
names the file, the row (the header is row 1, as in a spreadsheet) and the column. Extra columns are
ignored, so a hand-written file may carry notes; ``L*``, ``a*``, ``b*`` are accepted for ``L``, ``a``,
``b``. Writers go through :mod:`grasspixel.fileio`, so a
failed write never leaves a partial file, and write floats with ``repr`` so that a write followed by a
read gives back exactly the same numbers.

Viewpoints are matched on the numbers, not their spelling: ``3``, ``3.0`` and ``3.00`` are the same
distance.

Three result tables are written from the mapping stage's results, with the same columns whichever
command writes them (``map``, ``compare``, ``run``, ``demo``; ``docs/architecture.md``, "Tables"):

- ``mapping.csv`` (:data:`MAPPING_COLUMNS`), one row per mapped series, viewpoint and level, from
  :class:`ViewpointMapping`; ``source`` says which series was mapped (:data:`MAPPING_SOURCES`);
- ``comparison.csv`` (:data:`COMPARISON_COLUMNS`), one row per viewpoint and level, from
  :class:`ViewpointComparison` (Table 3 and Section 5.3.2);
- ``chart_check.csv`` (:data:`CHART_CHECK_COLUMNS`), one row per viewpoint, from
  :class:`ChartCheck` (Section 5.1.2).

Two tables are written by the sensitivity study (``sensitivity``; :mod:`grasspixel.uncertainty`), long
form, one value per cell:

- ``sensitivity.csv`` (:data:`SENSITIVITY_COLUMNS`), one row per viewpoint, parameter, output and
  statistic, from :class:`SensitivityRow`: the parameter's range (``low``, ``high``; ``levels``
  joined by ``;`` for a discrete one), the Morris effect (``mu_star``, ``sigma``, ``mu_star_conf``:
  in the output's unit per whole range, mm for a level length) and the Sobol indices (``S1``,
  ``ST`` and their confidence half-widths); read back by :func:`read_sensitivity_table`;
- ``bands.csv`` (:data:`BAND_COLUMNS`), one row per viewpoint and output, from :class:`BandRow`: the
  nominal value and its band (the percentiles ``low`` to ``high`` over the study's simulations).

One table is written from the measurement of every rendered length (``run``, ``demo``):

- ``noise.csv`` (:data:`NOISE_COLUMNS`), one row per viewpoint and length, from
  :class:`LengthNoise`: the samples, the measured noise (window, chart, total) and, with the
  jackknife and adaptive estimators, the estimated remaining bias of the Lab (empty otherwise: the
  other estimators do not estimate theirs); read back by :func:`read_noise_table`.

One table is written from the control tables of a display (``lut``, issue 26):

- ``lut.csv`` (:data:`LUT_COLUMNS`), one row per viewpoint and gray level, from :class:`LutTable`;
  read back by :func:`read_lut_table` (a display controller's input); its JSON companion
  ``lut.json`` (:func:`lut_document`) holds each table's summary (keys in ``docs/display.md``).

One table is written for an audience (``run`` with ``[display]``, issue 26):

- ``audience.csv`` (:data:`AUDIENCE_COLUMNS`), one row per environment and seat, from
  :class:`AudienceRow`: the seat's own control table's linearity R^2 and largest error, and the
  same for the table shared by the whole audience; read back by :func:`read_audience_table`. The
  shared table itself is ``shared_lut.csv`` in the format of ``lut.csv``: a :class:`LutTable` whose
  ``distance_m`` and ``angle_deg`` are NaN (``nan`` in the file) stands for every seat of its
  environment (:attr:`LutTable.shared`).

Two tables are written by a display showing an image (``display``, issue 26), one row per pixel:

- ``lengths.csv`` (:data:`LENGTHS_COLUMNS`), from :class:`PixelLength`: the length a display
  controller sets for each pixel; read back by :func:`read_lengths_table`;
- ``pixels.csv`` (:data:`DISPLAY_PIXEL_COLUMNS`), from :class:`DisplayPixel`: each pixel's Lab
  measured in the render against its level's target (:func:`display_pixels_text`).

Their JSON companions (``mapping.json``, ``comparison.json``, ``chart_check.json``) are built here too
(:func:`mapping_document`, :func:`comparison_document`, :func:`chart_check_document`); their keys
are listed in ``docs/mapping.md``. This module only reads the mapping results' attributes, so it
imports nothing downstream of it.

References
----------
Section 3.3 (measuring the Lab of a crop) and Section 5.2 (Lab per green-grass length, per camera
position and environment) of the paper (Tanaka et al., ``docs/index.md``).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import DataFileError, InputError
from grasspixel.validation import readonly_array
from grasspixel.fileio import atomic_path, write_text

__all__ = [
    "LAB_COLUMNS",
    "CHART_COLUMNS",
    "L_RANGE",
    "AB_LIMIT",
    "viewpoint_stem",
    "image_stem",
    "closeup_stem",
    "LabSeries",
    "ChartMeasurement",
    "read_lab_table",
    "write_lab_table",
    "read_chart_table",
    "write_chart_table",
    "MAPPING_COLUMNS",
    "MAPPING_SOURCES",
    "BANDED_SOURCES",
    "COMPARISON_COLUMNS",
    "CHART_CHECK_COLUMNS",
    "ViewpointMapping",
    "ViewpointComparison",
    "ChartCheck",
    "CHART_CHECK_LIMIT_DELTA_E",
    "MappingRow",
    "ComparisonRow",
    "LevelBand",
    "length_step_mm",
    "band_index",
    "level_band",
    "mapping_rows",
    "comparison_rows",
    "read_mapping_table",
    "read_comparison_table",
    "mapping_table_text",
    "comparison_table_text",
    "chart_check_table_text",
    "write_mapping_table",
    "write_comparison_table",
    "write_chart_check_table",
    "mapping_document",
    "comparison_document",
    "chart_check_document",
    "NOISE_COLUMNS",
    "LengthNoise",
    "noise_table_text",
    "write_noise_table",
    "read_noise_table",
    "LUT_COLUMNS",
    "LutTable",
    "lut_table_text",
    "write_lut_table",
    "read_lut_table",
    "lut_document",
    "AUDIENCE_COLUMNS",
    "AudienceRow",
    "audience_table_text",
    "write_audience_table",
    "read_audience_table",
    "LENGTHS_COLUMNS",
    "DISPLAY_PIXEL_COLUMNS",
    "PixelLength",
    "lengths_table_text",
    "write_lengths_table",
    "read_lengths_table",
    "DisplayPixel",
    "display_pixels_text",
    "SENSITIVITY_COLUMNS",
    "SENSITIVITY_STATISTICS",
    "SensitivityRow",
    "sensitivity_table_text",
    "write_sensitivity_table",
    "read_sensitivity_table",
    "BAND_COLUMNS",
    "BandRow",
    "band_table_text",
    "write_band_table",
    "read_band_table",
    "read_level_bands",
    "NEXT_MEASUREMENT_COLUMNS",
    "NextMeasurement",
    "next_measurements_table_text",
    "write_next_measurements_table",
    "read_next_measurements_table",
]

#: Columns of the Lab table, in the order the writer uses.
LAB_COLUMNS = ("environment", "distance_m", "angle_deg", "length_mm", "L", "a", "b")
#: Columns of the reference chart table, in the order the writer uses.
CHART_COLUMNS = ("environment", "distance_m", "angle_deg", "patch_id", "R", "G", "B")

#: Plausible range of L* in a measurement file. Reflective surfaces stay within [0, 100]; the
#: headroom admits specular highlights and renders slightly brighter than the chart white.
L_RANGE = (0.0, 120.0)
#: Plausible bound on |a*| and |b*| (real surface colours stay well inside +-130).
AB_LIMIT = 200.0

_ALIASES = {"L*": "L", "a*": "a", "b*": "b"}


# --------------------------------------------------------------------------------------------------
# File names of the results directory: every number zero-padded to two digits before the point, so
# that a listing sorts as the numbers do (lengths 0 to 15 mm always; distances below 100 m and
# angles 0 to 99.99 deg), as `grasspixel sweep`'s pixel_07.50mm.exr and the reference's L07.50.tif.


def viewpoint_stem(environment: str, distance_m: float, angle_deg: float) -> str:
    """The stem naming one viewpoint's files: ``<environment>_d<DD.DD>_t<TT.TT>``.

    Examples
    --------
    >>> viewpoint_stem("iso3664", 1, 30)
    'iso3664_d01.00_t30.00'
    """
    return f"{environment}_d{float(distance_m):05.2f}_t{float(angle_deg):05.2f}"


def image_stem(environment: str, distance_m: float, angle_deg: float, length_mm: float) -> str:
    """File stem of a window image in ``images/``: the viewpoint's stem and ``_L<LL.LL>``.

    Examples
    --------
    >>> sorted(image_stem("iso3664", 1, 0, v) for v in (10.5, 7.5, 0.75))
    ['iso3664_d01.00_t00.00_L00.75', 'iso3664_d01.00_t00.00_L07.50', 'iso3664_d01.00_t00.00_L10.50']
    """
    return f"{viewpoint_stem(environment, distance_m, angle_deg)}_L{float(length_mm):05.2f}"


def closeup_stem(length_mm: float) -> str:
    """File stem of a close-up in ``closeups/``.

    Examples
    --------
    >>> closeup_stem(7.5), closeup_stem(15)
    ('closeup_07.50mm', 'closeup_15.00mm')
    """
    return f"closeup_{float(length_mm):05.2f}mm"



def _check_viewpoint(environment: object, distance_m: object, angle_deg: object) -> tuple[str, float, float]:
    if not isinstance(environment, str) or not environment.strip():
        raise InputError(f"environment must be a non-empty name, got {environment!r}")
    environment = environment.strip()  # readers strip cells, so a stored name never has edge spaces
    try:
        distance = float(distance_m)  # type: ignore[arg-type]
        angle = float(angle_deg)  # type: ignore[arg-type]
    except (TypeError, ValueError) as error:
        raise InputError(f"distance_m and angle_deg must be numbers, got {distance_m!r}, {angle_deg!r}") from error
    if not math.isfinite(distance) or distance <= 0:
        raise InputError(f"distance_m must be a finite number > 0, got {distance_m!r}")
    if not math.isfinite(angle):
        raise InputError(f"angle_deg must be a finite number, got {angle_deg!r}")
    return environment, distance, angle


@dataclass(frozen=True, eq=False)
class LabSeries:
    """Lab of the grass pixel per green-grass length, for one environment and one viewpoint.

    Parameters
    ----------
    environment
        Name of the lighting environment (``"iso3664"``, ``"classroom"``, a file name, ...).
    distance_m
        Horizontal camera distance from the pixel axis in metres (> 0).
    angle_deg
        Camera azimuth in degrees (0: across the slits, 90: along them).
    lengths_mm
        Green-grass lengths in mm, shape (n,), distinct and >= 0. Stored sorted.
    labs
        CIE 1976 L*a*b* (ICC D50 white) per length, shape (n, 3), in the order of ``lengths_mm``;
        reordered together with the lengths.

    Arrays are stored as read-only copies. Equality compares the viewpoint and the numbers.

    Examples
    --------
    >>> s = LabSeries("classroom", 3.0, 0.0, [15.0, 0.0], [[40.0, -20.0, 30.0], [60.0, 0.0, 45.0]])
    >>> s.lengths_mm.tolist(), s.labs[0].tolist()
    ([0.0, 15.0], [60.0, 0.0, 45.0])
    """

    environment: str
    distance_m: float
    angle_deg: float
    lengths_mm: NDArray[np.float64]
    labs: NDArray[np.float64]

    def __post_init__(self) -> None:
        environment, distance, angle = _check_viewpoint(self.environment, self.distance_m, self.angle_deg)
        lengths = np.asarray(self.lengths_mm, dtype=np.float64)
        labs = np.asarray(self.labs, dtype=np.float64)
        if lengths.ndim != 1 or lengths.size == 0:
            raise InputError(f"lengths_mm must be a non-empty 1-D array, got shape {lengths.shape}")
        if labs.shape != (lengths.size, 3):
            raise InputError(
                f"labs must have shape ({lengths.size}, 3) to match lengths_mm, got {labs.shape}"
            )
        if not np.all(np.isfinite(lengths)) or np.any(lengths < 0):
            raise InputError(f"lengths_mm must be finite and >= 0, got {lengths.tolist()}")
        if not np.all(np.isfinite(labs)):
            raise InputError("labs must be finite (no NaN or inf)")
        order = np.argsort(lengths, kind="stable")
        lengths, labs = lengths[order], labs[order]
        repeated = lengths[1:][np.diff(lengths) == 0]
        if repeated.size:
            raise InputError(f"lengths_mm must be distinct, {repeated[0]!r} mm appears more than once")
        object.__setattr__(self, "environment", environment)
        object.__setattr__(self, "distance_m", distance)
        object.__setattr__(self, "angle_deg", angle)
        object.__setattr__(self, "lengths_mm", readonly_array(lengths))
        object.__setattr__(self, "labs", readonly_array(labs))

    @property
    def key(self) -> tuple[str, float, float]:
        """``(environment, distance_m, angle_deg)``: what identifies the series in a table."""
        return (self.environment, self.distance_m, self.angle_deg)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LabSeries):
            return NotImplemented
        return (
            self.key == other.key
            and np.array_equal(self.lengths_mm, other.lengths_mm)
            and np.array_equal(self.labs, other.labs)
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class ChartMeasurement:
    """Linear ACEScg means of the chart patches, for one environment and one viewpoint.

    Parameters
    ----------
    environment, distance_m, angle_deg
        The viewpoint, as in :class:`LabSeries`.
    patch_ids
        Patch identifiers (for example ``"A1"`` ... ``"D6"`` of the SpyderCheckr 24), distinct.
    rgb
        Linear ACEScg mean per patch, shape (n, 3), in the order of ``patch_ids``.

    Examples
    --------
    >>> c = ChartMeasurement("iso3664", 1.0, 0.0, ("A1", "A2"), [[0.8, 0.8, 0.8], [0.5, 0.5, 0.5]])
    >>> c.patch_ids, c.rgb.shape
    (('A1', 'A2'), (2, 3))
    """

    environment: str
    distance_m: float
    angle_deg: float
    patch_ids: tuple[str, ...]
    rgb: NDArray[np.float64]

    def __post_init__(self) -> None:
        environment, distance, angle = _check_viewpoint(self.environment, self.distance_m, self.angle_deg)
        patch_ids = tuple(str(p) for p in self.patch_ids)
        rgb = np.asarray(self.rgb, dtype=np.float64)
        if not patch_ids:
            raise InputError("patch_ids must not be empty")
        if any(not p.strip() for p in patch_ids):
            raise InputError(f"patch_ids must be non-empty names, got {patch_ids}")
        if len(set(patch_ids)) != len(patch_ids):
            raise InputError(f"patch_ids must be distinct, got {patch_ids}")
        if rgb.shape != (len(patch_ids), 3):
            raise InputError(f"rgb must have shape ({len(patch_ids)}, 3) to match patch_ids, got {rgb.shape}")
        if not np.all(np.isfinite(rgb)):
            raise InputError("rgb must be finite (no NaN or inf)")
        object.__setattr__(self, "environment", environment)
        object.__setattr__(self, "distance_m", distance)
        object.__setattr__(self, "angle_deg", angle)
        object.__setattr__(self, "patch_ids", patch_ids)
        object.__setattr__(self, "rgb", readonly_array(rgb))

    @property
    def key(self) -> tuple[str, float, float]:
        """``(environment, distance_m, angle_deg)``."""
        return (self.environment, self.distance_m, self.angle_deg)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ChartMeasurement):
            return NotImplemented
        return self.key == other.key and self.patch_ids == other.patch_ids and np.array_equal(self.rgb, other.rgb)

    __hash__ = None  # type: ignore[assignment]


# --------------------------------------------------------------------------------------------------
# Reading


class _Row:
    """One data row: its line number and its values by column name."""

    __slots__ = ("line", "values")

    def __init__(self, line: int, values: dict[str, str]):
        self.line = line
        self.values = values


def _read_rows(path: str | os.PathLike, required: Sequence[str], empty_ok: bool = False) -> list[_Row]:
    """Read a CSV file into rows, checking the header and the number of fields per row (a header
    without rows is an error unless ``empty_ok``)."""
    path = Path(path)
    try:
        handle = open(path, newline="", encoding="utf-8-sig")
    except FileNotFoundError:
        raise DataFileError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise DataFileError(f"{path}: is a folder, expected a CSV file") from None
    except OSError as error:
        raise DataFileError(f"{path}: cannot be read ({error.strerror})") from None
    rows: list[_Row] = []
    with handle:
        reader = csv.reader(handle)
        header: list[str] | None = None
        try:
            for fields in reader:
                if not fields or all(not f.strip() for f in fields):
                    continue  # blank lines are harmless in a hand-written file
                if header is None:
                    header = [f.strip() for f in fields]
                    # "L*", "a*", "b*" are how many people write the coordinates by hand.
                    header = [
                        _ALIASES[h] if h in _ALIASES and _ALIASES[h] not in header else h for h in header
                    ]
                    missing = [c for c in required if c not in header]
                    if missing:
                        raise DataFileError(
                            f"{path}: row {reader.line_num}: missing column(s) {', '.join(missing)}; "
                            f"the header must name {', '.join(required)}"
                        )
                    repeated = sorted({c for c in header if c and header.count(c) > 1})
                    if repeated:
                        raise DataFileError(
                            f"{path}: row {reader.line_num}: column(s) {', '.join(repeated)} appear more than once"
                        )
                    continue
                if len(fields) != len(header):
                    hint = " (a decimal comma? write decimals with a point)" if len(fields) > len(header) else ""
                    raise DataFileError(
                        f"{path}: row {reader.line_num}: has {len(fields)} values, "
                        f"the header has {len(header)} columns{hint}"
                    )
                rows.append(_Row(reader.line_num, {h: f.strip() for h, f in zip(header, fields)}))
        except csv.Error as error:
            raise DataFileError(f"{path}: row {reader.line_num}: not valid CSV ({error})") from None
        except UnicodeDecodeError:
            raise DataFileError(f"{path}: not a UTF-8 text file") from None
    if header is None:
        raise DataFileError(f"{path}: empty file; expected a header with {', '.join(required)}")
    if not rows and not empty_ok:
        raise DataFileError(f"{path}: has a header but no data rows")
    return rows


def _text(path: Path, row: _Row, column: str) -> str:
    value = row.values[column]
    if not value:
        raise DataFileError(f"{path}: row {row.line}, column {column}: empty; expected a name")
    return value


def _number(
    path: Path,
    row: _Row,
    column: str,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = True,
    allowed: str = "a finite number",
) -> float:
    text = row.values[column]
    where = f"{path}: row {row.line}, column {column}"
    try:
        value = float(text)
    except ValueError:
        raise DataFileError(f"{where}: {text!r} is not a number; expected {allowed}") from None
    if not math.isfinite(value):
        raise DataFileError(f"{where}: {text!r} is not finite; expected {allowed}")
    too_low = low is not None and (value < low if low_inclusive else value <= low)
    too_high = high is not None and value > high
    if too_low or too_high:
        raise DataFileError(f"{where}: {text} is out of range; expected {allowed}")
    return value


def _ruled(path: Path, row: _Row, column: str, quantity: str) -> float:
    """A cell checked against the one rule of its quantity (:data:`grasspixel.validation.RULES`)."""
    from grasspixel.validation import RULES

    rule = RULES[quantity]
    return _number(path, row, column, low=rule.low, high=rule.high, low_inclusive=not rule.low_open,
                   allowed=rule.allowed())


def _viewpoint(path: Path, row: _Row) -> tuple[str, float, float]:
    return (
        _text(path, row, "environment"),
        _ruled(path, row, "distance_m", "distance_m"),
        _ruled(path, row, "angle_deg", "angle_deg"),
    )


def _describe(key: tuple[str, float, float]) -> str:
    environment, distance, angle = key
    return f"environment {environment!r}, distance_m {distance:g}, angle_deg {angle:g}"


def read_lab_table(path: str | os.PathLike, min_lengths: int = 3) -> list[LabSeries]:
    """Read a Lab table into one :class:`LabSeries` per environment and viewpoint.

    Parameters
    ----------
    path
        CSV file with the columns :data:`LAB_COLUMNS` (any order; extra columns are ignored).
    min_lengths
        Fewest lengths a series may have (3 by default: the colour-scale mapping needs the two ends
        and at least one length between them). Pass 1 to read partial files.

    Returns
    -------
    list of LabSeries
        In the order in which each viewpoint first appears in the file, lengths sorted.

    Raises
    ------
    DataFileError
        Missing columns, a value that is not a finite number, a negative length, a distance <= 0,
        L* outside :data:`L_RANGE` or |a*|, |b*| above :data:`AB_LIMIT`, two rows with the same
        environment, viewpoint and length, or a series with fewer than ``min_lengths`` lengths.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "lab.csv"
    >>> _ = p.write_text(
    ...     "environment,distance_m,angle_deg,length_mm,L,a,b\\n"
    ...     "room,3,0,15,40,-20,30\\nroom,3,0,0,60,0,45\\nroom,3,0,7.5,52,-8,40\\n"
    ... )
    >>> [s] = read_lab_table(p)
    >>> s.key, s.lengths_mm.tolist(), s.labs[:, 0].tolist()
    (('room', 3.0, 0.0), [0.0, 7.5, 15.0], [60.0, 52.0, 40.0])
    """
    path = Path(path)
    rows = _read_rows(path, LAB_COLUMNS)
    groups: dict[tuple[str, float, float], list[tuple[float, tuple[float, float, float], int]]] = {}
    seen: dict[tuple[str, float, float, float], int] = {}
    lab_allowed = f"L* within [{L_RANGE[0]:g}, {L_RANGE[1]:g}]"
    ab_allowed = f"a number within [-{AB_LIMIT:g}, {AB_LIMIT:g}]"
    for row in rows:
        key = _viewpoint(path, row)
        length = _ruled(path, row, "length_mm", "length_mm")
        lab = (
            _number(path, row, "L", low=L_RANGE[0], high=L_RANGE[1], allowed=lab_allowed),
            _number(path, row, "a", low=-AB_LIMIT, high=AB_LIMIT, allowed=ab_allowed),
            _number(path, row, "b", low=-AB_LIMIT, high=AB_LIMIT, allowed=ab_allowed),
        )
        full = (*key, length)
        if full in seen:
            raise DataFileError(
                f"{path}: row {row.line}, column length_mm: duplicate of row {seen[full]} "
                f"({_describe(key)}, length_mm {length:g}); each length may appear once per viewpoint"
            )
        seen[full] = row.line
        groups.setdefault(key, []).append((length, lab, row.line))
    series = []
    for key, entries in groups.items():
        if len(entries) < min_lengths:
            lines = ", ".join(str(e[2]) for e in entries)
            raise DataFileError(
                f"{path}: row {entries[0][2]}, column length_mm: {_describe(key)} has "
                f"{len(entries)} length(s) (rows {lines}); at least {min_lengths} are needed"
            )
        lengths = [e[0] for e in entries]
        labs = [e[1] for e in entries]
        series.append(LabSeries(key[0], key[1], key[2], np.array(lengths), np.array(labs)))
    return series


def _known_charts() -> list[tuple[str, tuple[str, ...]]]:
    """Names and patch ids of the charts :mod:`grasspixel.color` knows (empty if unavailable)."""
    try:
        from grasspixel.color import get_chart  # noqa: PLC0415  (color is upstream; lazy on purpose)
    except ImportError:
        return []
    charts = []
    for name in ("spydercheckr24", "colorchecker-classic"):
        try:
            charts.append((name, tuple(get_chart(name).patch_ids)))
        except Exception:  # noqa: BLE001 - a chart that cannot be loaded is simply not offered
            continue
    return charts


def read_chart_table(
    path: str | os.PathLike, patch_ids: Sequence[str] | None = None
) -> list[ChartMeasurement]:
    """Read a reference chart table into one :class:`ChartMeasurement` per environment and viewpoint.

    Parameters
    ----------
    path
        CSV file with the columns :data:`CHART_COLUMNS` (any order; extra columns are ignored).
    patch_ids
        The patches every viewpoint must have, in the order to return them. By default the chart is
        recognised from the ids in the file among the charts :func:`grasspixel.color.get_chart`
        knows (SpyderCheckr 24, ColorChecker Classic: at least half of the file's ids must be that
        chart's, and then every other id is an error); when the ids belong to none of them, every
        viewpoint must list the same set of patches, returned in the order of the first viewpoint.

    Returns
    -------
    list of ChartMeasurement
        In the order in which each viewpoint first appears in the file.

    Raises
    ------
    DataFileError
        Missing columns, non-finite R, G, B, a distance <= 0, a patch listed twice for a viewpoint,
        an unknown patch id or a viewpoint without all patches.
    """
    path = Path(path)
    rows = _read_rows(path, CHART_COLUMNS)
    groups: dict[tuple[str, float, float], dict[str, tuple[tuple[float, float, float], int]]] = {}
    for row in rows:
        key = _viewpoint(path, row)
        patch = _text(path, row, "patch_id")
        rgb = tuple(_number(path, row, c, allowed="a finite linear ACEScg value") for c in ("R", "G", "B"))
        group = groups.setdefault(key, {})
        if patch in group:
            raise DataFileError(
                f"{path}: row {row.line}, column patch_id: duplicate of row {group[patch][1]} "
                f"({_describe(key)}, patch_id {patch}); each patch may appear once per viewpoint"
            )
        group[patch] = (rgb, row.line)  # type: ignore[assignment]

    all_ids = {p for group in groups.values() for p in group}
    if patch_ids is not None:
        expected = tuple(patch_ids)
        source = "the requested chart"
    else:
        expected = ()
        source = ""
        # A file whose ids are mostly those of a known chart is that chart with a typo or a gap,
        # which must be reported, not taken for a custom chart.
        best_overlap = 0
        for name, ids in _known_charts():
            overlap = len(all_ids & set(ids))
            if overlap > best_overlap and 2 * overlap >= len(all_ids):
                expected, source, best_overlap = ids, f"the {name} chart", overlap
        if not expected:
            first = next(iter(groups.values()))
            expected, source = tuple(first), "the first viewpoint in the file"
    expected_set = set(expected)
    result = []
    for key, group in groups.items():
        unknown = [p for p in group if p not in expected_set]
        if unknown:
            line = group[unknown[0]][1]
            raise DataFileError(
                f"{path}: row {line}, column patch_id: {unknown[0]!r} is not a patch of {source}; "
                f"allowed: {', '.join(expected)}"
            )
        missing = [p for p in expected if p not in group]
        if missing:
            line = min(entry[1] for entry in group.values())
            raise DataFileError(
                f"{path}: row {line}, column patch_id: {_describe(key)} lacks patch(es) "
                f"{', '.join(missing)} of {source}; every viewpoint needs all {len(expected)} patches"
            )
        rgb = np.array([group[p][0] for p in expected])
        _check_chart_plausible(path, key, expected, rgb, [group[p][1] for p in expected])
        result.append(ChartMeasurement(key[0], key[1], key[2], expected, rgb))
    return result


def _check_chart_plausible(path: Path, key: tuple[str, float, float], patch_ids: Sequence[str],
                           rgb: NDArray[np.float64], lines: Sequence[int]) -> None:
    """A reference chart must be a plausible measurement: one line per bad patch otherwise.

    The rules are :func:`grasspixel.color.charts.chart_measurement_problems` (finite, >= 0, not
    all zero, at most ``CHART_RGB_MAX``, no patch far above the white, a gray ramp that darkens).
    """
    try:
        from grasspixel.color.charts import chart_measurement_problems  # noqa: PLC0415 (color is upstream)
    except ImportError:  # pragma: no cover
        return
    problems = chart_measurement_problems(rgb, patch_ids)
    if not problems:
        return
    details = [f"  row {lines[i]}, patch {patch_ids[i]}: {text}" for i, text in problems]
    raise DataFileError(
        f"{path}: {_describe(key)}: {len(problems)} patch(es) are not a plausible chart measurement:\n"
        + "\n".join(details)
    )


# --------------------------------------------------------------------------------------------------
# Writing


def _format(value: float) -> str:
    # repr is the shortest text that reads back as the same float: exact round trips.
    return repr(float(value))


def _check_unique(items: Iterable[LabSeries | ChartMeasurement], what: str) -> list:
    items = list(items)
    keys = set()
    for item in items:
        if item.key in keys:
            raise InputError(f"{what}: two entries for {_describe(item.key)}; merge them into one")
        keys.add(item.key)
    if not items:
        raise InputError(f"{what}: nothing to write")
    return items


def write_lab_table(path: str | os.PathLike, series_list: Iterable[LabSeries]) -> Path:
    """Write Lab series as a tidy Lab table (columns :data:`LAB_COLUMNS`), atomically.

    Parameters
    ----------
    path
        Destination CSV file (its folder is created).
    series_list
        The series, each with a distinct ``(environment, distance_m, angle_deg)``.

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "lab.csv"
    >>> s = LabSeries("room", 3.0, 0.0, [0.0, 7.5, 15.0], [[60, 0, 45], [52, -8, 40], [40, -20, 30]])
    >>> _ = write_lab_table(p, [s])
    >>> print(p.read_text().splitlines()[1])
    room,3.0,0.0,0.0,60.0,0.0,45.0
    >>> read_lab_table(p) == [s]
    True
    """
    series_list = _check_unique(series_list, "write_lab_table")
    for series in series_list:
        if not isinstance(series, LabSeries):
            raise InputError(f"write_lab_table: expected LabSeries, got {type(series).__name__}")
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(LAB_COLUMNS)
            for s in series_list:
                for length, lab in zip(s.lengths_mm, s.labs):
                    writer.writerow(
                        [s.environment, _format(s.distance_m), _format(s.angle_deg), _format(length)]
                        + [_format(v) for v in lab]
                    )
    return Path(path)


def write_chart_table(path: str | os.PathLike, charts: Iterable[ChartMeasurement]) -> Path:
    """Write chart measurements as a tidy reference chart table (:data:`CHART_COLUMNS`), atomically.

    Parameters
    ----------
    path
        Destination CSV file (its folder is created).
    charts
        The measurements, each with a distinct ``(environment, distance_m, angle_deg)``.

    Returns
    -------
    Path
        ``path``.
    """
    charts = _check_unique(charts, "write_chart_table")
    for chart in charts:
        if not isinstance(chart, ChartMeasurement):
            raise InputError(f"write_chart_table: expected ChartMeasurement, got {type(chart).__name__}")
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(CHART_COLUMNS)
            for c in charts:
                for patch, rgb in zip(c.patch_ids, c.rgb):
                    writer.writerow(
                        [c.environment, _format(c.distance_m), _format(c.angle_deg), patch]
                        + [_format(v) for v in rgb]
                    )
    return Path(path)



# --------------------------------------------------------------------------------------------------
# Result tables: mapping.csv, comparison.csv, chart_check.csv and their JSON companions

#: Columns of ``mapping.csv``: one row per mapped series, viewpoint and level, one value per cell. A
#: level's list of lengths is given by its count, shortest and longest (the whole list is in
#: ``mapping.json``); the band columns are empty where no sensitivity study's band was given.
MAPPING_COLUMNS = (
    "source",
    "environment",
    "distance_m",
    "angle_deg",
    "levels",
    "tolerance",
    "level",
    "reference_L",
    "reference_a",
    "reference_b",
    "lengths_count",
    "lengths_low_mm",
    "lengths_high_mm",
    "best_length_mm",
    "best_delta_e",
    "feasible",
    "delta_e_ends",
    "length_step_mm",
    "band_low_mm",
    "band_high_mm",
    "band_wider_than_two_steps",
)
#: Values of ``source`` in ``mapping.csv``: the renders of a run, its reference, or a Lab table given
#: to ``grasspixel map``.
MAPPING_SOURCES = ("cg", "real", "table")
#: The sources whose chosen lengths a sensitivity study's bands belong to (the twin's or a table of
#: it), not the reference's: the study varies the twin, never the real pixel.
BANDED_SOURCES = ("cg", "table")
#: Columns of ``comparison.csv``: one row per viewpoint and level, one value per cell (each list of
#: lengths by its count, shortest and longest; the lists themselves are in ``comparison.json``).
COMPARISON_COLUMNS = (
    "environment",
    "distance_m",
    "angle_deg",
    "mean_delta_e",
    "max_delta_e",
    "max_delta_e_length_mm",
    "level",
    "cg_lengths_count",
    "cg_lengths_low_mm",
    "cg_lengths_high_mm",
    "real_lengths_count",
    "real_lengths_low_mm",
    "real_lengths_high_mm",
    "cg_best_length_mm",
    "real_best_length_mm",
    "cg_in_real_list",
    "real_delta_e_at_cg",
    "cg_feasible",
    "real_feasible",
)
#: Columns of ``chart_check.csv``: one row per viewpoint.
CHART_CHECK_COLUMNS = ("environment", "distance_m", "angle_deg", "mean_delta_e", "max_delta_e", "passed")


def _number_cell(value: float | None) -> str:
    """A float as text that reads back exactly; empty for None."""
    return "" if value is None else repr(float(value))


def _csv_text(columns: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows(rows)
    return buffer.getvalue()


def _viewpoint_dict(environment: str, distance_m: float, angle_deg: float) -> dict[str, Any]:
    return {"environment": environment, "distance_m": float(distance_m), "angle_deg": float(angle_deg)}


@dataclass(frozen=True)
class ViewpointMapping:
    """The colour-scale mapping of one series at one viewpoint: a block of rows of ``mapping.csv``.

    Parameters
    ----------
    source
        Which series was mapped, one of :data:`MAPPING_SOURCES`.
    environment, distance_m, angle_deg
        The viewpoint, as in :class:`LabSeries`.
    mapping
        A :class:`grasspixel.mapping.ColorScaleMapping`.
    """

    source: str
    environment: str
    distance_m: float
    angle_deg: float
    mapping: Any

    def __post_init__(self) -> None:
        if self.source not in MAPPING_SOURCES:
            raise InputError(f"source {self.source!r}: not allowed; expected one of {', '.join(MAPPING_SOURCES)}")

    @property
    def key(self) -> tuple[str, float, float]:
        """``(environment, distance_m, angle_deg)``."""
        return (self.environment, self.distance_m, self.angle_deg)

    def to_dict(self) -> dict[str, Any]:
        """One entry of ``mapping.json``'s ``mappings``: ``source``, the viewpoint, then
        :meth:`ColorScaleMapping.to_dict`."""
        return {"source": self.source, **_viewpoint_dict(*self.key), **self.mapping.to_dict()}


@dataclass(frozen=True)
class ViewpointComparison:
    """CG against real at one viewpoint (Table 3, Section 5.3.2): a block of rows of ``comparison.csv``.

    Parameters
    ----------
    environment, distance_m, angle_deg
        The viewpoint.
    series
        :class:`grasspixel.mapping.SeriesComparison` (dE00 per length, mean, max).
    cg_mapping, real_mapping
        The two :class:`grasspixel.mapping.ColorScaleMapping`.
    mapping
        :class:`grasspixel.mapping.MappingComparison` of the two.
    """

    environment: str
    distance_m: float
    angle_deg: float
    series: Any
    cg_mapping: Any
    real_mapping: Any
    mapping: Any

    @property
    def key(self) -> tuple[str, float, float]:
        """``(environment, distance_m, angle_deg)``."""
        return (self.environment, self.distance_m, self.angle_deg)

    def to_dict(self) -> dict[str, Any]:
        """One entry of ``comparison.json``'s ``comparisons`` (keys in ``docs/mapping.md``)."""
        series, mapping = self.series, self.mapping
        lengths = series.lengths_mm if series.lengths_mm is not None else self.real_mapping.lengths_mm
        return {
            **_viewpoint_dict(*self.key),
            "lengths_mm": [float(v) for v in lengths],
            "delta_e": series.delta_e.tolist(),
            "mean_delta_e": series.mean_delta_e,
            "max_delta_e": series.max_delta_e,
            "max_delta_e_length_mm": series.max_length_mm,
            "levels": mapping.levels,
            "tolerance": mapping.tolerance,
            "cg_feasible": mapping.cg_feasible,
            "real_feasible": mapping.real_feasible,
            "all_in_real_lists": mapping.all_in_real_lists,
            "max_real_delta_e_at_cg": mapping.max_real_delta_e_at_cg,
            "levels_detail": [d.to_dict() for d in mapping.levels_detail],
            "cg_mapping": self.cg_mapping.to_dict(),
            "real_mapping": self.real_mapping.to_dict(),
        }


#: The chart check's one pass mark (Section 5.1.2): it passes when the mean dE00 of the patches,
#: reference vs CG after correction, is below this. The runner, ``chart_check.json`` and the
#: report's colours all take it from here.
CHART_CHECK_LIMIT_DELTA_E = 3.0


@dataclass(frozen=True)
class ChartCheck:
    """The chart check of one viewpoint (Section 5.1.2): dE00 of the chart patches, reference vs CG
    after correction; the paper keeps the mean below :attr:`limit_delta_e`
    (:data:`CHART_CHECK_LIMIT_DELTA_E`, 3.0)."""

    environment: str
    distance_m: float
    angle_deg: float
    mean_delta_e: float
    max_delta_e: float
    limit_delta_e: float = CHART_CHECK_LIMIT_DELTA_E

    @property
    def key(self) -> tuple[str, float, float]:
        """``(environment, distance_m, angle_deg)``."""
        return (self.environment, self.distance_m, self.angle_deg)

    @property
    def passed(self) -> bool:
        """Whether the mean is below the limit."""
        return bool(self.mean_delta_e < self.limit_delta_e)

    def to_dict(self) -> dict[str, Any]:
        """One entry of ``chart_check.json``'s ``viewpoints``."""
        return {**_viewpoint_dict(*self.key), "mean_delta_e": float(self.mean_delta_e),
                "max_delta_e": float(self.max_delta_e), "limit_delta_e": float(self.limit_delta_e),
                "passed": self.passed}


def length_step_mm(lengths_mm: Iterable[float]) -> float:
    """The length step of a sweep: the median spacing of its distinct lengths (0 for one length).

    The median, so that one uneven spacing of a hand-typed Lab table does not set the step.

    Examples
    --------
    >>> length_step_mm([0.0, 0.75, 1.5, 2.25]), length_step_mm([0.0, 1.0, 1.5, 2.5, 3.5]), length_step_mm([7.5])
    (0.75, 1.0, 0.0)
    """
    lengths = np.unique(np.asarray(list(lengths_mm), dtype=np.float64))
    return float(np.median(np.diff(lengths))) if lengths.size > 1 else 0.0


def _float_or_none(value: Any) -> float | None:
    return None if value is None else float(value)


def _list_summary(lengths: Sequence[float]) -> tuple[int, float | None, float | None]:
    """A list of lengths as one value per cell: how many, the shortest and the longest (None, None
    for an empty list)."""
    values = [float(v) for v in lengths]
    return (len(values), min(values), max(values)) if values else (0, None, None)


@dataclass(frozen=True)
class LevelBand:
    """The band of one level's chosen length (a sensitivity study's 5 - 95 % range, ``bands.csv``),
    and whether it is wider than two steps of the sweep's lengths (issue 24)."""

    low_mm: float
    high_mm: float
    wider_than_two_steps: bool


def band_index(bands: Iterable["BandRow"], levels: int, where: str = "bands") -> dict[tuple[str, float, float],
                                                                                   dict[int, "BandRow"]]:
    """The bands of the middle levels by viewpoint and level, each viewpoint's complete.

    A viewpoint of ``bands`` must give exactly the middle levels 1 .. ``levels`` - 2 of a mapping of
    ``levels`` levels (a study made with another number of levels is refused); other outputs
    (``delta_e_ends``) are not lengths and are left out. ``where`` names the bands in messages.

    Raises
    ------
    InputError
        A viewpoint with a level twice, a level missing, or a level the mapping does not have.
    """
    index: dict[tuple[str, float, float], dict[int, BandRow]] = {}
    for band in bands:
        if not (band.output.startswith("level_") and band.output.endswith("_mm")):
            continue
        level = int(band.output[len("level_"):-len("_mm")])
        here = index.setdefault((band.environment, float(band.distance_m), float(band.angle_deg)), {})
        if level in here:
            raise InputError(f"{where}: {_describe(band.key)}: {band.output} is given twice")
        here[level] = band
    wanted = set(range(1, levels - 1))
    for key, here in index.items():
        if set(here) != wanted:
            raise InputError(f"{where}: {_describe(key)}: bands of levels {sorted(here)}; a mapping of {levels} "
                             f"levels needs levels {sorted(wanted)} (make the study with [mapping] levels = {levels})")
    return index


def level_band(level: int, levels: int, lengths_mm: Sequence[float],
               bands: dict[int, "BandRow"] | None) -> LevelBand | None:
    """The band of the chosen length at ``level`` of a mapping of ``levels`` levels over the sweep
    ``lengths_mm``, from one viewpoint's ``bands`` (:func:`band_index`); None without bands. The
    end levels' lengths are the sweep's ends by Eq. 4, whatever the design: their band is that one
    length.

    Examples
    --------
    >>> band = BandRow("room", 3.0, 0.0, "level_1_mm", 9.75, 9.0, 10.75, 5.0, 95.0, 20, "sobol")
    >>> lengths = [0.0, 0.75, 1.5, 15.0]
    >>> level_band(1, 3, lengths, {1: band}), level_band(2, 3, lengths, {1: band}).high_mm
    (LevelBand(low_mm=9.0, high_mm=10.75, wider_than_two_steps=True), 15.0)
    """
    if bands is None:
        return None
    if 0 < level < levels - 1:
        low, high = bands[level].low, bands[level].high
    else:
        low = high = float(min(lengths_mm) if level == 0 else max(lengths_mm))
    step = length_step_mm(lengths_mm)
    # a hair of slack: a band exactly two steps wide is not wider than two steps
    return LevelBand(float(low), float(high), bool(high - low > 2.0 * step + 1e-9))


@dataclass(frozen=True)
class MappingRow:
    """One row of ``mapping.csv`` (:data:`MAPPING_COLUMNS`): one level of one mapped series at one
    viewpoint. ``lengths_count``, ``lengths_low_mm`` and ``lengths_high_mm`` summarise the level's
    list (None for an empty one); ``band_*`` are None where no band was given."""

    source: str
    environment: str
    distance_m: float
    angle_deg: float
    levels: int
    tolerance: float
    level: int
    reference_L: float
    reference_a: float
    reference_b: float
    lengths_count: int
    lengths_low_mm: float | None
    lengths_high_mm: float | None
    best_length_mm: float | None
    best_delta_e: float | None
    feasible: bool
    delta_e_ends: float
    length_step_mm: float
    band_low_mm: float | None = None
    band_high_mm: float | None = None
    band_wider_than_two_steps: bool | None = None

    @property
    def key(self) -> tuple[str, float, float]:
        return (self.environment, self.distance_m, self.angle_deg)


def mapping_rows(entries: Iterable[ViewpointMapping], bands: Iterable["BandRow"] = ()) -> list[MappingRow]:
    """The rows of ``mapping.csv``: every level of every entry, with its band from ``bands`` (a
    study's ``bands.csv``, matched by viewpoint and level, :func:`band_index`) for the sources of
    :data:`BANDED_SOURCES`; a viewpoint without bands gets empty band cells."""
    entries = list(entries)
    index = band_index(bands, entries[0].mapping.levels) if entries else {}
    rows = []
    for entry in entries:
        m = entry.mapping
        here = index.get((entry.environment, float(entry.distance_m), float(entry.angle_deg)))
        here = here if entry.source in BANDED_SOURCES else None
        for n in range(m.levels):
            band = level_band(n, m.levels, m.lengths_mm, here)
            rows.append(MappingRow(
                entry.source, entry.environment, float(entry.distance_m), float(entry.angle_deg), int(m.levels),
                float(m.tolerance), n, *(float(v) for v in m.references[n]), *_list_summary(m.candidates[n]),
                _float_or_none(m.best_lengths[n]), _float_or_none(m.best_delta_e[n]), bool(m.feasible),
                float(m.delta_e_ends),
                length_step_mm(m.lengths_mm), *((None, None, None) if band is None else
                                               (band.low_mm, band.high_mm, band.wider_than_two_steps))))
    return rows


@dataclass(frozen=True)
class ComparisonRow:
    """One row of ``comparison.csv`` (:data:`COMPARISON_COLUMNS`): one level of the CG-against-real
    comparison at one viewpoint, with the viewpoint's Table 3 figures; each list of lengths as its
    count, shortest and longest (None for an empty one)."""

    environment: str
    distance_m: float
    angle_deg: float
    mean_delta_e: float
    max_delta_e: float
    max_delta_e_length_mm: float | None
    level: int
    cg_lengths_count: int
    cg_lengths_low_mm: float | None
    cg_lengths_high_mm: float | None
    real_lengths_count: int
    real_lengths_low_mm: float | None
    real_lengths_high_mm: float | None
    cg_best_length_mm: float | None
    real_best_length_mm: float | None
    cg_in_real_list: bool | None
    real_delta_e_at_cg: float | None
    cg_feasible: bool
    real_feasible: bool

    @property
    def key(self) -> tuple[str, float, float]:
        return (self.environment, self.distance_m, self.angle_deg)


def comparison_rows(entries: Iterable[ViewpointComparison]) -> list[ComparisonRow]:
    """The rows of ``comparison.csv``: every level of every entry."""
    rows = []
    for entry in entries:
        series, mapping = entry.series, entry.mapping
        for d in mapping.levels_detail:
            rows.append(ComparisonRow(
                entry.environment, float(entry.distance_m), float(entry.angle_deg), float(series.mean_delta_e),
                float(series.max_delta_e), None if series.max_length_mm is None else float(series.max_length_mm),
                int(d.level), *_list_summary(d.cg_lengths_mm), *_list_summary(d.real_lengths_mm),
                _float_or_none(d.cg_best_length_mm), _float_or_none(d.real_best_length_mm),
                None if d.cg_in_real_list is None else bool(d.cg_in_real_list), _float_or_none(d.real_delta_e_at_cg),
                bool(mapping.cg_feasible), bool(mapping.real_feasible)))
    return rows


def _cell(value: Any) -> str:
    """One cell: a number exactly, a bool as True/False, None empty, an int or text as is."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return str(value)


def _rows_text(columns: Sequence[str], rows: Iterable[Any]) -> str:
    """The CSV text of dataclass rows whose fields are ``columns``, in that order."""
    return _csv_text(columns, ([_cell(getattr(r, c)) for c in columns] for r in rows))


def mapping_table_text(rows: Iterable[MappingRow]) -> str:
    """``mapping.csv`` (:data:`MAPPING_COLUMNS`) of :func:`mapping_rows`: one row per series,
    viewpoint and level, one value per cell.

    Examples
    --------
    >>> from grasspixel.mapping import color_scale_mapping
    >>> m = color_scale_mapping([0.0, 7.5, 15.0], [[60, 0, 0], [50, 0, 0], [40, 0, 0]], levels=3)
    >>> lines = mapping_table_text(mapping_rows([ViewpointMapping("table", "room", 3, 0, m)])).splitlines()
    >>> lines[0] == ",".join(MAPPING_COLUMNS), len(lines)
    (True, 4)
    >>> lines[2].split(",")[:7], lines[2].split(",")[10:14], lines[2].split(",")[-4:]
    (['table', 'room', '3.0', '0.0', '3', '3.0', '1'], ['1', '7.5', '7.5', '7.5'], ['7.5', '', '', ''])
    """
    return _rows_text(MAPPING_COLUMNS, rows)


def comparison_table_text(rows: Iterable[ComparisonRow]) -> str:
    """``comparison.csv`` (:data:`COMPARISON_COLUMNS`) of :func:`comparison_rows`: one row per
    viewpoint and level, one value per cell; the viewpoint's Table 3 figures repeated on each row."""
    return _rows_text(COMPARISON_COLUMNS, rows)


def chart_check_table_text(checks: Iterable[ChartCheck]) -> str:
    """``chart_check.csv`` (:data:`CHART_CHECK_COLUMNS`): one row per viewpoint.

    Examples
    --------
    >>> print(chart_check_table_text([ChartCheck("iso3664", 1, 0, 0.42, 1.5)]), end="")
    environment,distance_m,angle_deg,mean_delta_e,max_delta_e,passed
    iso3664,1.0,0.0,0.42,1.5,True
    """
    rows = [[c.environment, _number_cell(c.distance_m), _number_cell(c.angle_deg), _number_cell(c.mean_delta_e),
             _number_cell(c.max_delta_e), c.passed] for c in checks]
    return _csv_text(CHART_CHECK_COLUMNS, rows)


def write_mapping_table(path: str | os.PathLike, rows: Iterable[MappingRow]) -> Path:
    """Write ``mapping.csv`` (:func:`mapping_table_text` of :func:`mapping_rows`) atomically; returns ``path``."""
    return write_text(path, mapping_table_text(rows))


def write_comparison_table(path: str | os.PathLike, rows: Iterable[ComparisonRow]) -> Path:
    """Write ``comparison.csv`` (:func:`comparison_table_text` of :func:`comparison_rows`) atomically;
    returns ``path``."""
    return write_text(path, comparison_table_text(rows))


def _whole(path: Path, row: _Row, column: str, low: int, optional: bool = False) -> int | None:
    if optional and not row.values[column]:
        return None
    value = _number(path, row, column, low=float(low), allowed=f"a whole number >= {low}")
    if value != int(value):
        raise DataFileError(f"{path}: row {row.line}, column {column}: {row.values[column]} is not a whole number")
    return int(value)


def _flag(path: Path, row: _Row, column: str, optional: bool = False) -> bool | None:
    text = row.values[column]
    if optional and not text:
        return None
    if text not in ("True", "False"):
        allowed = "True or False" + (" or empty" if optional else "")
        raise DataFileError(f"{path}: row {row.line}, column {column}: {text!r}; expected {allowed}")
    return text == "True"


def _maybe(path: Path, row: _Row, column: str, low: float | None = None) -> float | None:
    return None if not row.values[column] else _number(path, row, column, low=low,
                                                       allowed="a finite number" if low is None
                                                       else f"a number >= {low:g}")


def _list_cells(path: Path, row: _Row, prefix: str) -> tuple[int, float | None, float | None]:
    """``<prefix>count, <prefix>low_mm, <prefix>high_mm``: empty ends exactly for an empty list."""
    count = _whole(path, row, f"{prefix}count", 0)
    low, high = _maybe(path, row, f"{prefix}low_mm", 0.0), _maybe(path, row, f"{prefix}high_mm", 0.0)
    if (count == 0) != (low is None) or (low is None) != (high is None) or (low is not None and low > high):
        raise DataFileError(f"{path}: row {row.line}, columns {prefix}count/low_mm/high_mm: {count}, "
                            f"{row.values[prefix + 'low_mm']!r}, {row.values[prefix + 'high_mm']!r}; expected "
                            "0 and two empty cells, or a count >= 1 and low <= high")
    return count, low, high


def read_mapping_table(path: str | os.PathLike) -> list[MappingRow]:
    """Read ``mapping.csv``: a source of :data:`MAPPING_SOURCES`, the viewpoint's rules, a level
    from 0 to levels - 1, a list summary that agrees with itself, the band both ends or neither
    (low <= high) with its flag exactly when it has ends.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from grasspixel.mapping import color_scale_mapping
    >>> m = color_scale_mapping([0.0, 7.5, 15.0], [[60, 0, 0], [50, 0, 0], [40, 0, 0]], levels=3)
    >>> rows = mapping_rows([ViewpointMapping("cg", "room", 3, 0, m)])
    >>> p = write_mapping_table(pathlib.Path(tempfile.mkdtemp()) / "mapping.csv", rows)
    >>> read_mapping_table(p) == rows
    True
    """
    path = Path(path)
    rows = []
    for row in _read_rows(path, MAPPING_COLUMNS):
        source = _text(path, row, "source")
        if source not in MAPPING_SOURCES:
            raise DataFileError(f"{path}: row {row.line}, column source: {source!r}; expected one of "
                                + ", ".join(MAPPING_SOURCES))
        levels = _whole(path, row, "levels", 2)
        level = _whole(path, row, "level", 0)
        if level >= levels:
            raise DataFileError(f"{path}: row {row.line}, column level: {level}; expected 0 .. {levels - 1}")
        band = (_maybe(path, row, "band_low_mm"), _maybe(path, row, "band_high_mm"),
                _flag(path, row, "band_wider_than_two_steps", optional=True))
        if len({b is None for b in band}) > 1 or (band[0] is not None and band[0] > band[1]):
            raise DataFileError(f"{path}: row {row.line}, columns band_low_mm/band_high_mm/band_wider_than_two_steps: "
                                "all three empty (no band) or low <= high and True/False")
        rows.append(MappingRow(
            source, *_viewpoint(path, row), levels,
            _number(path, row, "tolerance", low=0.0, low_inclusive=False, allowed="a dE00 > 0"), level,
            *(_number(path, row, c) for c in ("reference_L", "reference_a", "reference_b")),
            *_list_cells(path, row, "lengths_"), _maybe(path, row, "best_length_mm", 0.0),
            _maybe(path, row, "best_delta_e", 0.0), _flag(path, row, "feasible"),
            _number(path, row, "delta_e_ends", low=0.0, allowed="a dE00 >= 0"),
            _number(path, row, "length_step_mm", low=0.0, allowed="a length >= 0 (mm)"), *band))
    return rows


def read_comparison_table(path: str | os.PathLike) -> list[ComparisonRow]:
    """Read ``comparison.csv``: the viewpoint's rules, dE00 >= 0, list summaries that agree with
    themselves, True/False flags (``cg_in_real_list`` empty where the CG level is empty)."""
    path = Path(path)
    rows = []
    for row in _read_rows(path, COMPARISON_COLUMNS):
        rows.append(ComparisonRow(
            *_viewpoint(path, row), _number(path, row, "mean_delta_e", low=0.0, allowed="a dE00 >= 0"),
            _number(path, row, "max_delta_e", low=0.0, allowed="a dE00 >= 0"),
            _maybe(path, row, "max_delta_e_length_mm", 0.0), _whole(path, row, "level", 0),
            *_list_cells(path, row, "cg_lengths_"), *_list_cells(path, row, "real_lengths_"),
            _maybe(path, row, "cg_best_length_mm", 0.0), _maybe(path, row, "real_best_length_mm", 0.0),
            _flag(path, row, "cg_in_real_list", optional=True), _maybe(path, row, "real_delta_e_at_cg", 0.0),
            _flag(path, row, "cg_feasible"), _flag(path, row, "real_feasible")))
    return rows


def write_chart_check_table(path: str | os.PathLike, checks: Iterable[ChartCheck]) -> Path:
    """Write ``chart_check.csv`` (:func:`chart_check_table_text`) atomically; returns ``path``."""
    return write_text(path, chart_check_table_text(checks))


def mapping_document(entries: Sequence[ViewpointMapping], levels: int, tolerance: float,
                     lab_tables: dict[str, str], version: str) -> dict[str, Any]:
    """``mapping.json``: ``grasspixel_version``, ``lab_tables`` (source -> the Lab table mapped),
    ``levels``, ``tolerance`` and ``mappings`` (one :meth:`ViewpointMapping.to_dict` per entry)."""
    return {"grasspixel_version": version, "lab_tables": dict(lab_tables), "levels": levels,
            "tolerance": tolerance, "mappings": [entry.to_dict() for entry in entries]}


def comparison_document(entries: Sequence[ViewpointComparison], levels: int, tolerance: float,
                        cg_source: str, real_source: str, version: str) -> dict[str, Any]:
    """``comparison.json``: run information, a ``summary`` over the viewpoints and ``comparisons``
    (one :meth:`ViewpointComparison.to_dict` per entry); keys in ``docs/mapping.md``."""
    entries = list(entries)
    if not entries:
        raise InputError("comparison_document: no viewpoint to compare")
    means = [e.series.mean_delta_e for e in entries]
    return {
        "grasspixel_version": version,
        "cg_source": cg_source,
        "real_source": real_source,
        "levels": levels,
        "tolerance": tolerance,
        "summary": {
            "viewpoints": len(entries),
            "mean_delta_e_min": min(means),
            "mean_delta_e_max": max(means),
            "max_delta_e": max(e.series.max_delta_e for e in entries),
            "viewpoints_all_in_real_lists": sum(bool(e.mapping.all_in_real_lists) for e in entries),
        },
        "comparisons": [entry.to_dict() for entry in entries],
    }


def chart_check_document(checks: Sequence[ChartCheck]) -> dict[str, Any]:
    """``chart_check.json``: ``viewpoints``, one :meth:`ChartCheck.to_dict` per viewpoint."""
    return {"viewpoints": [check.to_dict() for check in checks]}


# --------------------------------------------------------------------------------------------------
# noise.csv: the noise and bias of every measured length

#: Columns of ``noise.csv``: one row per viewpoint and length, in the order the writer uses.
NOISE_COLUMNS = ("environment", "distance_m", "angle_deg", "length_mm", "estimator", "spp",
                 "window_noise_de00", "chart_noise_de00", "total_noise_de00", "bias_de00", "bias_bound_de00")


@dataclass(frozen=True)
class LengthNoise:
    """How far one measured length may be from a converged render's measurement (issue 11).

    Parameters
    ----------
    environment, distance_m, angle_deg, length_mm
        The viewpoint and green-grass length, as in :class:`LabSeries`.
    estimator
        The measurement's estimator (``grasspixel.measure.measurement.ESTIMATORS``).
    spp
        Samples per pixel of the window, all its parts together (after any top-up).
    window_noise_de00, chart_noise_de00, total_noise_de00
        Seed-to-seed noise of the Lab measured from the independent parts: of the window's
        pixels, of the chart the correction was fitted to, and both together (their root sum of
        squares).
    bias_de00
        The estimator's estimate of its remaining bias, dE00: the jackknife's, how far its Lab still
        moves from half the samples to all of them (:func:`grasspixel.measure.jackknife.jackknife_bias_de00`);
        the adaptive estimator's, its clipped bright pixels' ``1 / spp`` term; None where the
        estimator estimates none.
    bias_bound_de00
        The adaptive estimator's bound on the bias of pixels it may have misclassified; None for
        the others.

    Examples
    --------
    >>> row = LengthNoise.from_measurement(("iso3664", 1.0, 0.0), "tiff",
    ...                                    {"length_mm": 7.5, "spp": 64, "window": 0.1, "chart": 0.05, "total": 0.11})
    >>> row.bias_de00 is None, row.total_noise_de00
    (True, 0.11)
    """

    environment: str
    distance_m: float
    angle_deg: float
    length_mm: float
    estimator: str
    spp: int
    window_noise_de00: float
    chart_noise_de00: float
    total_noise_de00: float
    bias_de00: float | None = None
    bias_bound_de00: float | None = None

    @property
    def key(self) -> tuple[str, float, float]:
        """``(environment, distance_m, angle_deg)``."""
        return (self.environment, self.distance_m, self.angle_deg)

    @classmethod
    def from_measurement(cls, key: tuple[str, float, float], estimator: str, noise: dict[str, Any]) -> "LengthNoise":
        """The row of one length from its measurement's noise record
        (``grasspixel.measure.measurement.LengthMeasurement.noise``: ``length_mm``, ``spp``,
        ``window``, ``chart``, ``total`` and, jackknife, ``bias_de00``; adaptive, ``bias_de00`` and
        ``suspect_de00``)."""
        def optional(name: str) -> float | None:
            return None if noise.get(name) is None else float(noise[name])

        environment, distance, angle = key
        return cls(str(environment), float(distance), float(angle), float(noise["length_mm"]), str(estimator),
                   int(noise["spp"]), float(noise["window"]), float(noise["chart"]), float(noise["total"]),
                   optional("bias_de00"), optional("suspect_de00"))


def noise_table_text(rows: Iterable[LengthNoise]) -> str:
    """``noise.csv`` (:data:`NOISE_COLUMNS`): one row per viewpoint and length; an empty bias cell
    means the estimator estimates no bias.

    Examples
    --------
    >>> text = noise_table_text([LengthNoise("iso3664", 1, 0, 7.5, "adaptive", 96, 0.08, 0.02, 0.0825, 0.01, 0.0)])
    >>> print(text, end="")
    environment,distance_m,angle_deg,length_mm,estimator,spp,window_noise_de00,chart_noise_de00,total_noise_de00,bias_de00,bias_bound_de00
    iso3664,1.0,0.0,7.5,adaptive,96,0.08,0.02,0.0825,0.01,0.0
    """
    table = [[r.environment, _number_cell(r.distance_m), _number_cell(r.angle_deg), _number_cell(r.length_mm),
              r.estimator, int(r.spp), _number_cell(r.window_noise_de00), _number_cell(r.chart_noise_de00),
              _number_cell(r.total_noise_de00), _number_cell(r.bias_de00), _number_cell(r.bias_bound_de00)]
             for r in rows]
    return _csv_text(NOISE_COLUMNS, table)


def write_noise_table(path: str | os.PathLike, rows: Iterable[LengthNoise]) -> Path:
    """Write ``noise.csv`` (:func:`noise_table_text`) atomically; returns ``path``."""
    return write_text(path, noise_table_text(rows))


def read_noise_table(path: str | os.PathLike) -> list[LengthNoise]:
    """Read ``noise.csv``: every row checked (viewpoint rules, spp >= 1, noise and bias >= 0 or
    an empty bias), errors naming the file, row and column.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "noise.csv"
    >>> rows = [LengthNoise("iso3664", 1.0, 0.0, 0.0, "tiff", 64, 0.1, 0.05, 0.1118)]
    >>> _ = write_noise_table(p, rows)
    >>> read_noise_table(p) == rows
    True
    """
    path = Path(path)
    rows = []
    for row in _read_rows(path, NOISE_COLUMNS):
        environment, distance, angle = _viewpoint(path, row)

        def noise(column: str, optional: bool = False) -> float | None:
            if optional and not row.values[column]:
                return None
            return _number(path, row, column, low=0.0, allowed="a number >= 0 (dE00)" + (" or empty" if optional else ""))

        spp = _number(path, row, "spp", low=1.0, allowed="a whole number >= 1")
        if spp != int(spp):
            raise DataFileError(f"{path}: row {row.line}, column spp: {row.values['spp']} is not a whole number")
        rows.append(LengthNoise(environment, distance, angle, _ruled(path, row, "length_mm", "length_mm"),
                                _text(path, row, "estimator"), int(spp), noise("window_noise_de00"),
                                noise("chart_noise_de00"), noise("total_noise_de00"), noise("bias_de00", True),
                                noise("bias_bound_de00", True)))
    return rows


# --------------------------------------------------------------------------------------------------
# lut.csv: the N-bit linear control table of each viewpoint (issue 26)

#: Columns of ``lut.csv``: one row per viewpoint and level, in the order the writer uses.
LUT_COLUMNS = ("environment", "distance_m", "angle_deg", "level", "length_mm", "target_L", "target_a", "target_b",
               "predicted_L", "predicted_a", "predicted_b", "delta_e_to_target", "delta_e_from_g0")


@dataclass(frozen=True, eq=False)
class LutTable:
    """The control table of one viewpoint: a block of rows of ``lut.csv``, and what
    :func:`read_lut_table` gives back (a display controller's input).

    Parameters
    ----------
    environment, distance_m, angle_deg
        The viewpoint, as in :class:`LabSeries`.
    lengths_mm
        Green-grass length of each level ``0 .. 2**bits - 1``, shape (levels,), level = index.
    target_labs, predicted_labs
        The Lab each level should show and the Lab its length shows, shape (levels, 3).
    delta_e_to_target, delta_e_from_g0
        dE00 from the predicted to the target Lab, and from the level-0 Lab to the predicted one.
    summary
        The JSON summary of the table (``lut.json``'s entry without the viewpoint); None when the
        table was read from ``lut.csv``. Not compared by ``==``.

    Examples
    --------
    >>> t = LutTable("room", 3, 0, [0.0, 15.0], [[60, 0, 40], [40, -20, 30]], [[60, 0, 40], [40, -20, 30]],
    ...              [0.0, 0.0], [0.0, 25.1])
    >>> t.bits, t.length_mm(1)
    (1, 15.0)
    """

    environment: str
    distance_m: float
    angle_deg: float
    lengths_mm: NDArray[np.float64]
    target_labs: NDArray[np.float64]
    predicted_labs: NDArray[np.float64]
    delta_e_to_target: NDArray[np.float64]
    delta_e_from_g0: NDArray[np.float64]
    summary: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        if _both_nan(self.distance_m, self.angle_deg):  # a table shared by every seat of the environment
            environment, _, _ = _check_viewpoint(self.environment, 1.0, 0.0)
            distance = angle = math.nan  # one NaN object: keys of shared tables compare and hash equal
        else:
            environment, distance, angle = _check_viewpoint(self.environment, self.distance_m, self.angle_deg)
        lengths = np.asarray(self.lengths_mm, dtype=np.float64)
        levels = lengths.size
        if lengths.ndim != 1 or levels < 2 or levels & (levels - 1):
            raise InputError(f"lengths_mm: {levels} level(s); expected 2**bits levels (2, 4, ..., 1024)")
        arrays = {"lengths_mm": lengths}
        for name, shape in (("target_labs", (levels, 3)), ("predicted_labs", (levels, 3)),
                            ("delta_e_to_target", (levels,)), ("delta_e_from_g0", (levels,))):
            arrays[name] = np.asarray(getattr(self, name), dtype=np.float64)
            if arrays[name].shape != shape:
                raise InputError(f"{name}: expected shape {shape} to match lengths_mm, got {arrays[name].shape}")
        for name, array in arrays.items():
            if not np.all(np.isfinite(array)):
                raise InputError(f"{name}: every value must be finite (no NaN or inf)")
            object.__setattr__(self, name, readonly_array(array))
        object.__setattr__(self, "environment", environment)
        object.__setattr__(self, "distance_m", distance)
        object.__setattr__(self, "angle_deg", angle)

    @classmethod
    def from_lut(cls, environment: str, distance_m: float, angle_deg: float, lut: Any) -> "LutTable":
        """The table of ``lut`` (a :class:`grasspixel.mapping.LinearControlLut`) at that viewpoint."""
        return cls(environment, distance_m, angle_deg, lut.lengths_mm, lut.target_labs, lut.predicted_labs,
                   lut.delta_e_target, lut.delta_e_from_g0, lut.to_dict())

    @property
    def key(self) -> tuple[str, float, float]:
        """``(environment, distance_m, angle_deg)``."""
        return (self.environment, self.distance_m, self.angle_deg)

    @property
    def shared(self) -> bool:
        """Whether this is the table an audience shares (``distance_m`` and ``angle_deg`` NaN: every
        seat of its environment; ``shared_lut.csv``)."""
        return math.isnan(self.distance_m)

    @property
    def bits(self) -> int:
        """Bits per level: ``levels = 2**bits``."""
        return int(self.lengths_mm.size).bit_length() - 1

    def length_mm(self, level: int) -> float:
        """The green-grass length of gray level ``level`` (0 ... 2**bits - 1)."""
        if isinstance(level, bool) or not isinstance(level, (int, np.integer)) or not 0 <= level < self.lengths_mm.size:
            raise InputError(f"level: {level!r} is not allowed; expected a whole number from 0 to "
                             f"{self.lengths_mm.size - 1}")
        return float(self.lengths_mm[level])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LutTable):
            return NotImplemented
        return self.key == other.key and all(
            np.array_equal(getattr(self, n), getattr(other, n))
            for n in ("lengths_mm", "target_labs", "predicted_labs", "delta_e_to_target", "delta_e_from_g0"))

    __hash__ = None  # type: ignore[assignment]


def lut_table_text(tables: Iterable[LutTable]) -> str:
    """``lut.csv`` (:data:`LUT_COLUMNS`): one row per viewpoint and level, floats exact.

    Examples
    --------
    >>> t = LutTable("room", 3, 0, [0.0, 15.0], [[60, 0, 40], [40, -20, 30]], [[60, 0, 40], [40, -20, 30]],
    ...              [0.0, 0.0], [0.0, 25.1])
    >>> print(lut_table_text([t]), end="")
    environment,distance_m,angle_deg,level,length_mm,target_L,target_a,target_b,predicted_L,predicted_a,predicted_b,delta_e_to_target,delta_e_from_g0
    room,3.0,0.0,0,0.0,60.0,0.0,40.0,60.0,0.0,40.0,0.0,0.0
    room,3.0,0.0,1,15.0,40.0,-20.0,30.0,40.0,-20.0,30.0,0.0,25.1
    """
    rows = []
    for t in _check_unique(tables, "lut_table_text"):
        for level in range(t.lengths_mm.size):
            rows.append([t.environment, _number_cell(t.distance_m), _number_cell(t.angle_deg), level,
                         _number_cell(t.lengths_mm[level]), *(_number_cell(v) for v in t.target_labs[level]),
                         *(_number_cell(v) for v in t.predicted_labs[level]), _number_cell(t.delta_e_to_target[level]),
                         _number_cell(t.delta_e_from_g0[level])])
    return _csv_text(LUT_COLUMNS, rows)


def write_lut_table(path: str | os.PathLike, tables: Iterable[LutTable]) -> Path:
    """Write ``lut.csv`` (:func:`lut_table_text`) atomically; returns ``path``."""
    return write_text(path, lut_table_text(tables))


def _lut_row(path: Path, row: _Row) -> tuple[int, list[float]]:
    """The level of one row of ``lut.csv`` and its values in :data:`LUT_COLUMNS` order after the level."""
    level = _number(path, row, "level", low=0.0, high=1023.0, allowed="a whole number from 0 to 1023")
    if level != int(level):
        raise DataFileError(f"{path}: row {row.line}, column level: {row.values['level']} is not a whole number")
    lab_allowed = {"L": (L_RANGE[0], L_RANGE[1], f"L* within [{L_RANGE[0]:g}, {L_RANGE[1]:g}]"),
                   "a": (-AB_LIMIT, AB_LIMIT, f"a number within [-{AB_LIMIT:g}, {AB_LIMIT:g}]")}
    lab_allowed["b"] = lab_allowed["a"]
    values = [_ruled(path, row, "length_mm", "length_mm")]
    for kind in ("target", "predicted"):
        for channel in "Lab":
            low, high, allowed = lab_allowed[channel]
            values.append(_number(path, row, f"{kind}_{channel}", low=low, high=high, allowed=allowed))
    values += [_number(path, row, c, low=0.0, allowed="a number >= 0 (dE00)")
               for c in ("delta_e_to_target", "delta_e_from_g0")]
    return int(level), values


def read_lut_table(path: str | os.PathLike) -> list[LutTable]:
    """Read ``lut.csv`` into one :class:`LutTable` per viewpoint (in the order of the file, levels
    sorted). Every cell is checked (viewpoint and length rules, Lab ranges, dE00 >= 0); each
    viewpoint must list every level ``0 .. 2**bits - 1`` once. Errors name the file, row and column.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "lut.csv"
    >>> t = LutTable("room", 3, 0, [0.0, 15.0], [[60, 0, 40], [40, -20, 30]], [[60, 0, 40], [40, -20, 30]],
    ...              [0.0, 0.0], [0.0, 25.1])
    >>> _ = write_lut_table(p, [t])
    >>> read_lut_table(p) == [t]
    True
    """
    path = Path(path)
    groups: dict[tuple[str, float, float], dict[int, tuple[list[float], int]]] = {}
    for row in _read_rows(path, LUT_COLUMNS):
        shared = all(row.values[c].lower() == "nan" for c in ("distance_m", "angle_deg"))
        key = (_text(path, row, "environment"), math.nan, math.nan) if shared else _viewpoint(path, row)
        level, values = _lut_row(path, row)
        group = groups.setdefault(key, {})
        if level in group:
            raise DataFileError(f"{path}: row {row.line}, column level: duplicate of row {group[level][1]} "
                                f"({_describe(key)}, level {level}); each level may appear once per viewpoint")
        group[level] = (values, row.line)
    tables = []
    for key, group in groups.items():
        count = len(group)
        missing = [level for level in range(count) if level not in group]
        if count < 2 or count & (count - 1) or missing:
            first = min(line for _, line in group.values())
            raise DataFileError(f"{path}: row {first}, column level: {_describe(key)} has {count} level(s)"
                                + (f", without level {missing[0]}" if missing else "")
                                + "; expected every level 0 .. 2**bits - 1 once (2, 4, ..., 1024 levels)")
        data = np.array([group[level][0] for level in range(count)])
        tables.append(LutTable(*key, data[:, 0], data[:, 1:4], data[:, 4:7], data[:, 7], data[:, 8]))
    return tables


def _both_nan(*values: Any) -> bool:
    try:
        return all(math.isnan(float(v)) for v in values)
    except (TypeError, ValueError):
        return False


def lut_document(tables: Sequence[LutTable], lab_table: str, version: str) -> dict[str, Any]:
    """``lut.json``: ``grasspixel_version``, ``lab_table`` (the Lab table the tables come from) and
    ``luts``, one entry per table: the viewpoint, then its ``summary`` (keys in ``docs/display.md``)."""
    tables = _check_unique(tables, "lut_document")
    missing = [t.key for t in tables if t.summary is None]
    if missing:
        raise InputError(f"lut_document: the table of {_describe(missing[0])} has no summary; build it with "
                         "LutTable.from_lut")
    return {"grasspixel_version": version, "lab_table": lab_table,
            "luts": [{**_viewpoint_dict(*t.key), **t.summary} for t in tables]}


# --------------------------------------------------------------------------------------------------
# audience.csv: every seat of an audience, its own control table and the shared one (issue 26)

#: Columns of ``audience.csv``: one row per environment and seat, in the order the writer uses.
AUDIENCE_COLUMNS = ("environment", "distance_m", "angle_deg", "eye_height_m", "own_r_squared", "own_max_delta_e",
                    "shared_r_squared", "shared_max_delta_e")


@dataclass(frozen=True)
class AudienceRow:
    """One seat of an audience: where it is, and how its own and the shared control table serve it.

    ``own_r_squared`` and ``own_max_delta_e`` are the linearity R^2 and the largest dE00 to target of
    the seat's own table; ``shared_r_squared`` and ``shared_max_delta_e`` the same when the table
    shared by every seat of the environment drives the display (:mod:`grasspixel.mapping.audience`).

    Examples
    --------
    >>> AudienceRow("classroom", 3, 30, 1.2, 0.999, 0.7, 0.98, 1.4).key
    ('classroom', 3.0, 30.0, 1.2)
    """

    environment: str
    distance_m: float
    angle_deg: float
    eye_height_m: float
    own_r_squared: float
    own_max_delta_e: float
    shared_r_squared: float
    shared_max_delta_e: float

    def __post_init__(self) -> None:
        from grasspixel.validation import check_quantity

        environment, distance, angle = _check_viewpoint(self.environment, self.distance_m, self.angle_deg)
        height = check_quantity("eye_height_m", "eye_height_m", self.eye_height_m)
        values = {"own_r_squared": self.own_r_squared, "shared_r_squared": self.shared_r_squared,
                  "own_max_delta_e": self.own_max_delta_e, "shared_max_delta_e": self.shared_max_delta_e}
        for name, value in values.items():
            number = float(value)
            if not math.isfinite(number) or (name.endswith("r_squared") and number > 1.0) or (
                    name.endswith("delta_e") and number < 0.0):
                allowed = "a number <= 1" if name.endswith("r_squared") else "a number >= 0 (dE00)"
                raise InputError(f"{name}: {value!r} is not allowed; expected {allowed}")
            object.__setattr__(self, name, number)
        for name, value in (("environment", environment), ("distance_m", distance), ("angle_deg", angle),
                            ("eye_height_m", height)):
            object.__setattr__(self, name, value)

    @property
    def key(self) -> tuple[str, float, float, float]:
        """``(environment, distance_m, angle_deg, eye_height_m)``: one seat."""
        return (self.environment, self.distance_m, self.angle_deg, self.eye_height_m)


def audience_table_text(rows: Iterable[AudienceRow]) -> str:
    """``audience.csv`` (:data:`AUDIENCE_COLUMNS`), floats exact; each seat once.

    Examples
    --------
    >>> print(audience_table_text([AudienceRow("classroom", 3, 30, 1.2, 0.999, 0.7, 0.98, 1.4)]), end="")
    environment,distance_m,angle_deg,eye_height_m,own_r_squared,own_max_delta_e,shared_r_squared,shared_max_delta_e
    classroom,3.0,30.0,1.2,0.999,0.7,0.98,1.4
    """
    rows = list(rows)
    keys = [r.key for r in rows]
    twice = next((k for i, k in enumerate(keys) if k in keys[:i]), None)
    if twice is not None:
        raise InputError(f"audience_table_text: two rows for the seat {twice}; each seat once")
    if not rows:
        raise InputError("audience_table_text: nothing to write")
    return _csv_text(AUDIENCE_COLUMNS, [[r.environment, *(_number_cell(getattr(r, c)) for c in AUDIENCE_COLUMNS[1:])]
                                        for r in rows])


def write_audience_table(path: str | os.PathLike, rows: Iterable[AudienceRow]) -> Path:
    """Write ``audience.csv`` (:func:`audience_table_text`) atomically; returns ``path``."""
    return write_text(path, audience_table_text(rows))


def read_audience_table(path: str | os.PathLike) -> list[AudienceRow]:
    """Read ``audience.csv`` into :class:`AudienceRow` (in the order of the file); every cell is
    checked, errors name the file, row and column."""
    path = Path(path)
    rows, seen = [], {}
    for row in _read_rows(path, AUDIENCE_COLUMNS):
        environment, distance, angle = _viewpoint(path, row)
        height = _ruled(path, row, "eye_height_m", "eye_height_m")
        fits = [_number(path, row, c, high=1.0, allowed="a number <= 1") if c.endswith("r_squared") else
                _number(path, row, c, low=0.0, allowed="a number >= 0 (dE00)") for c in AUDIENCE_COLUMNS[4:]]
        seat = AudienceRow(environment, distance, angle, height, *fits)
        if seat.key in seen:
            raise DataFileError(f"{path}: row {row.line}, column eye_height_m: duplicate of row {seen[seat.key]} "
                                f"(the seat {seat.key}); each seat may appear once")
        seen[seat.key] = row.line
        rows.append(seat)
    return rows


# --------------------------------------------------------------------------------------------------
# lengths.csv and pixels.csv: a display showing an image (issue 26)

#: Columns of ``lengths.csv``: one row per display pixel, row-major.
LENGTHS_COLUMNS = ("row", "col", "gray", "length_mm")
#: Columns of ``pixels.csv``: one row per display pixel, row-major.
DISPLAY_PIXEL_COLUMNS = ("row", "col", "gray", "level", "length_mm", "L", "a", "b", "target_L", "target_a",
                         "target_b", "delta_e00")


@dataclass(frozen=True)
class PixelLength:
    """One row of ``lengths.csv``: a display pixel (``row`` 0 is the image's top row, ``col`` 0 its
    left column), the gray code it shows and the green-grass length a controller sets for it.

    Examples
    --------
    >>> PixelLength(0, 1, 255, 15.0)
    PixelLength(row=0, col=1, gray=255, length_mm=15.0)
    """

    row: int
    col: int
    gray: int
    length_mm: float

    def __post_init__(self) -> None:
        from grasspixel.validation import check_quantity

        for name in ("row", "col", "gray"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise InputError(f"{name}: {value!r} must be a whole number >= 0")
            object.__setattr__(self, name, int(value))
        object.__setattr__(self, "length_mm", check_quantity("length_mm", "length_mm", self.length_mm))


def _check_grid(pixels: Sequence[Any], what: str) -> list:
    """The pixels, checked to cover a whole rows x cols grid once each, sorted row-major."""
    pixels = sorted(pixels, key=lambda p: (p.row, p.col))
    if not pixels:
        raise InputError(f"{what}: no pixels")
    rows, cols = pixels[-1].row + 1, max(p.col for p in pixels) + 1
    cells = [(p.row, p.col) for p in pixels]
    if cells != [(r, c) for r in range(rows) for c in range(cols)]:
        seen = set()
        repeated = next((cell for cell in cells if cell in seen or seen.add(cell)), None)
        problem = f"pixel {repeated} appears twice" if repeated else "some (row, col) of the grid are missing"
        raise InputError(f"{what}: {problem}; expected every pixel of a {cols} x {rows} display once")
    return pixels


def lengths_table_text(pixels: Iterable[PixelLength]) -> str:
    """``lengths.csv`` (:data:`LENGTHS_COLUMNS`): one row per pixel, row-major, lengths exact.

    Examples
    --------
    >>> print(lengths_table_text([PixelLength(0, 0, 0, 0.0), PixelLength(0, 1, 255, 15.0)]), end="")
    row,col,gray,length_mm
    0,0,0,0.0
    0,1,255,15.0
    """
    rows = [[p.row, p.col, p.gray, _number_cell(p.length_mm)] for p in _check_grid(list(pixels), "lengths_table_text")]
    return _csv_text(LENGTHS_COLUMNS, rows)


def write_lengths_table(path: str | os.PathLike, pixels: Iterable[PixelLength]) -> Path:
    """Write ``lengths.csv`` (:func:`lengths_table_text`) atomically; returns ``path``."""
    return write_text(path, lengths_table_text(pixels))


def read_lengths_table(path: str | os.PathLike) -> list[PixelLength]:
    """Read ``lengths.csv`` (a display controller's input): every cell checked (whole row, col and
    gray >= 0, the length rule), every pixel of a rows x cols grid once; row-major.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "lengths.csv"
    >>> pixels = [PixelLength(0, 0, 0, 0.0), PixelLength(0, 1, 255, 15.0)]
    >>> _ = write_lengths_table(p, pixels)
    >>> read_lengths_table(p) == pixels
    True
    """
    path = Path(path)
    pixels = [PixelLength(_whole(path, row, "row", 0), _whole(path, row, "col", 0), _whole(path, row, "gray", 0),
                          _ruled(path, row, "length_mm", "length_mm")) for row in _read_rows(path, LENGTHS_COLUMNS)]
    try:
        return _check_grid(pixels, str(path))
    except InputError as error:
        raise DataFileError(str(error)) from None


@dataclass(frozen=True)
class DisplayPixel:
    """One row of ``pixels.csv``: a display pixel, its gray code, level, rendered length, the Lab
    measured in the render, the table's target Lab of its level and dE00 between them."""

    row: int
    col: int
    gray: int
    level: int
    length_mm: float
    lab: tuple[float, float, float]
    target_lab: tuple[float, float, float]
    delta_e00: float


def display_pixels_text(pixels: Iterable[DisplayPixel]) -> str:
    """``pixels.csv`` (:data:`DISPLAY_PIXEL_COLUMNS`): one row per pixel, row-major, floats exact.

    Examples
    --------
    >>> print(display_pixels_text([DisplayPixel(0, 0, 255, 255, 15.0, (40, -20, 30), (41, -20, 30), 0.8)]), end="")
    row,col,gray,level,length_mm,L,a,b,target_L,target_a,target_b,delta_e00
    0,0,255,255,15.0,40.0,-20.0,30.0,41.0,-20.0,30.0,0.8
    """
    rows = [[p.row, p.col, int(p.gray), int(p.level), _number_cell(p.length_mm), *(_number_cell(v) for v in p.lab),
             *(_number_cell(v) for v in p.target_lab), _number_cell(p.delta_e00)]
            for p in _check_grid(list(pixels), "display_pixels_text")]
    return _csv_text(DISPLAY_PIXEL_COLUMNS, rows)


# --------------------------------------------------------------------------------------------------
# sensitivity.csv and bands.csv: the sensitivity study (issue 24)

#: Columns of ``sensitivity.csv``: one row per viewpoint, parameter, output and statistic.
SENSITIVITY_COLUMNS = ("environment", "distance_m", "angle_deg", "parameter", "low", "high", "levels", "output",
                       "method", "statistic", "value")
#: The statistics of each method in ``sensitivity.csv``.
SENSITIVITY_STATISTICS = {"morris": ("mu_star", "sigma", "mu_star_conf"), "sobol": ("S1", "S1_conf", "ST", "ST_conf")}


@dataclass(frozen=True)
class SensitivityRow:
    """One value of the sensitivity study: a statistic of one parameter for one output at one viewpoint.

    ``low`` and ``high`` bound a continuous parameter's range (None for a discrete one), ``levels``
    are a discrete one's levels as text (empty for a continuous one); ``output`` is ``level_<n>_mm``
    or ``delta_e_ends``; ``method`` and ``statistic`` are one of :data:`SENSITIVITY_STATISTICS`;
    ``value`` is None (an empty cell) where the statistic could not be estimated (a bootstrap of a
    few Sobol samples whose resamples have no variance).
    """

    environment: str
    distance_m: float
    angle_deg: float
    parameter: str
    low: float | None
    high: float | None
    levels: tuple[str, ...]
    output: str
    method: str
    statistic: str
    value: float | None

    @property
    def key(self) -> tuple[str, float, float]:
        return (self.environment, self.distance_m, self.angle_deg)


def sensitivity_table_text(rows: Iterable[SensitivityRow]) -> str:
    """``sensitivity.csv`` (:data:`SENSITIVITY_COLUMNS`).

    Examples
    --------
    >>> row = SensitivityRow("iso3664", 1.0, 0.0, "crop", None, None, ("pixel", "top"), "level_1_mm",
    ...                      "morris", "mu_star", 0.75)
    >>> print(sensitivity_table_text([row]), end="")
    environment,distance_m,angle_deg,parameter,low,high,levels,output,method,statistic,value
    iso3664,1.0,0.0,crop,,,pixel;top,level_1_mm,morris,mu_star,0.75
    """
    table = [[r.environment, _number_cell(r.distance_m), _number_cell(r.angle_deg), r.parameter,
              _number_cell(r.low), _number_cell(r.high), ";".join(r.levels), r.output, r.method, r.statistic,
              _number_cell(r.value)] for r in rows]
    return _csv_text(SENSITIVITY_COLUMNS, table)


def write_sensitivity_table(path: str | os.PathLike, rows: Iterable[SensitivityRow]) -> Path:
    """Write ``sensitivity.csv`` (:func:`sensitivity_table_text`) atomically; returns ``path``."""
    return write_text(path, sensitivity_table_text(rows))


def _optional_number(path: Path, row: _Row, column: str) -> float | None:
    return None if not row.values[column] else _number(path, row, column)


def read_sensitivity_table(path: str | os.PathLike) -> list[SensitivityRow]:
    """Read ``sensitivity.csv``: the viewpoint's rules, a method and statistic of
    :data:`SENSITIVITY_STATISTICS`, a finite value or an empty cell (not estimated), a range given
    as low and high or as levels."""
    path = Path(path)
    rows = []
    for row in _read_rows(path, SENSITIVITY_COLUMNS):
        environment, distance, angle = _viewpoint(path, row)
        method, statistic = _text(path, row, "method"), _text(path, row, "statistic")
        if statistic not in SENSITIVITY_STATISTICS.get(method, ()):
            allowed = "; ".join(f"{m}: {', '.join(s)}" for m, s in SENSITIVITY_STATISTICS.items())
            raise DataFileError(f"{path}: row {row.line}, columns method/statistic: {method!r}/{statistic!r}; "
                                f"allowed: {allowed}")
        low, high = _optional_number(path, row, "low"), _optional_number(path, row, "high")
        levels = tuple(row.values["levels"].split(";")) if row.values["levels"] else ()
        if (low is None or high is None) == (not levels) or (low is not None and low > high):
            raise DataFileError(f"{path}: row {row.line}, columns low/high/levels: a range is low <= high or "
                                "levels, not both nor neither")
        rows.append(SensitivityRow(environment, distance, angle, _text(path, row, "parameter"), low, high, levels,
                                   _text(path, row, "output"), method, statistic,
                                   _optional_number(path, row, "value")))
    return rows


BAND_COLUMNS = ("environment", "distance_m", "angle_deg", "output", "nominal", "low", "high", "percentile_low",
                "percentile_high", "samples", "source")


@dataclass(frozen=True)
class BandRow:
    """The band of one output at one viewpoint: its nominal value and its ``percentile_low`` to
    ``percentile_high`` range (``low`` .. ``high``) over ``samples`` simulations of the study's
    ``source`` stage (``sobol``, ``morris`` or ``nominal``)."""

    environment: str
    distance_m: float
    angle_deg: float
    output: str
    nominal: float
    low: float
    high: float
    percentile_low: float
    percentile_high: float
    samples: int
    source: str

    @property
    def key(self) -> tuple[str, float, float]:
        return (self.environment, self.distance_m, self.angle_deg)

    @property
    def width(self) -> float:
        return self.high - self.low


def band_table_text(rows: Iterable[BandRow]) -> str:
    """``bands.csv`` (:data:`BAND_COLUMNS`).

    Examples
    --------
    >>> print(band_table_text([BandRow("iso3664", 1.0, 0.0, "level_1_mm", 9.75, 9.0, 10.5, 5.0, 95.0, 320, "sobol")]), end="")
    environment,distance_m,angle_deg,output,nominal,low,high,percentile_low,percentile_high,samples,source
    iso3664,1.0,0.0,level_1_mm,9.75,9.0,10.5,5.0,95.0,320,sobol
    """
    table = [[r.environment, _number_cell(r.distance_m), _number_cell(r.angle_deg), r.output, _number_cell(r.nominal),
              _number_cell(r.low), _number_cell(r.high), _number_cell(r.percentile_low),
              _number_cell(r.percentile_high), int(r.samples), r.source] for r in rows]
    return _csv_text(BAND_COLUMNS, table)


def write_band_table(path: str | os.PathLike, rows: Iterable[BandRow]) -> Path:
    """Write ``bands.csv`` (:func:`band_table_text`) atomically; returns ``path``."""
    return write_text(path, band_table_text(rows))


def read_band_table(path: str | os.PathLike) -> list[BandRow]:
    """Read ``bands.csv``: low <= high, percentiles in [0, 100], at least one sample."""
    path = Path(path)
    rows = []
    for row in _read_rows(path, BAND_COLUMNS):
        environment, distance, angle = _viewpoint(path, row)
        low, high = _number(path, row, "low"), _number(path, row, "high")
        if low > high:
            raise DataFileError(f"{path}: row {row.line}, columns low/high: {low!r} > {high!r}; expected low <= high")
        samples = _number(path, row, "samples", low=1.0, allowed="a whole number >= 1")
        if samples != int(samples):
            raise DataFileError(f"{path}: row {row.line}, column samples: {row.values['samples']} is not a whole number")
        percentiles = [_number(path, row, c, 0.0, 100.0, allowed="a percentile from 0 to 100")
                       for c in ("percentile_low", "percentile_high")]
        rows.append(BandRow(environment, distance, angle, _text(path, row, "output"), _number(path, row, "nominal"),
                            low, high, percentiles[0], percentiles[1], int(samples), _text(path, row, "source")))
    return rows


def read_level_bands(path: str | os.PathLike, levels: int) -> list[BandRow]:
    """Read a study's ``bands.csv`` (:func:`read_band_table`) for a mapping of ``levels`` levels:
    every viewpoint's middle levels complete (:func:`band_index`), else one line naming the file."""
    bands = read_band_table(path)
    band_index(bands, levels, where=str(path))
    return bands


# --------------------------------------------------------------------------------------------------
# next_measurements.csv: what to photograph or measure next (issue 24)

#: Columns of ``next_measurements.csv``: one row per parameter that moves a level length, largest first.
NEXT_MEASUREMENT_COLUMNS = ("rank", "parameter", "what", "largest_mu_star_mm", "environment", "distance_m",
                            "angle_deg", "output", "largest_total_index", "narrowed_by")


@dataclass(frozen=True)
class NextMeasurement:
    """One parameter that moves the level lengths, and what would narrow it.

    ``largest_mu_star_mm`` is its largest Morris ``mu*`` on a middle level's chosen length (mm over
    its whole plausible range), at viewpoint ``environment, distance_m, angle_deg`` and ``output``;
    ``largest_total_index`` its largest Sobol ``ST`` on a level (None when it did not go on to
    Sobol); ``what`` and ``narrowed_by`` are the parameter's own text (``docs/uncertainty.md``).
    """

    rank: int
    parameter: str
    what: str
    largest_mu_star_mm: float
    environment: str
    distance_m: float
    angle_deg: float
    output: str
    largest_total_index: float | None
    narrowed_by: str


def next_measurements_table_text(rows: Iterable[NextMeasurement]) -> str:
    """``next_measurements.csv`` (:data:`NEXT_MEASUREMENT_COLUMNS`).

    Examples
    --------
    >>> row = NextMeasurement(1, "crop", "the measured window", 1.5, "classroom", 3.0, 0.0, "level_1_mm", 0.6,
    ...                       "the pixel coordinates of the paper's square")
    >>> print(next_measurements_table_text([row]), end="")
    rank,parameter,what,largest_mu_star_mm,environment,distance_m,angle_deg,output,largest_total_index,narrowed_by
    1,crop,the measured window,1.5,classroom,3.0,0.0,level_1_mm,0.6,the pixel coordinates of the paper's square
    """
    return _rows_text(NEXT_MEASUREMENT_COLUMNS, rows)


def write_next_measurements_table(path: str | os.PathLike, rows: Iterable[NextMeasurement]) -> Path:
    """Write ``next_measurements.csv`` (:func:`next_measurements_table_text`) atomically; returns ``path``."""
    return write_text(path, next_measurements_table_text(rows))


def read_next_measurements_table(path: str | os.PathLike) -> list[NextMeasurement]:
    """Read ``next_measurements.csv``: ranks from 1, the viewpoint's rules, ``mu*`` >= 0, ``ST`` a
    number or empty. A header alone is a study in which no parameter moved a level: no rows."""
    path = Path(path)
    rows = []
    for row in _read_rows(path, NEXT_MEASUREMENT_COLUMNS, empty_ok=True):
        rows.append(NextMeasurement(
            _whole(path, row, "rank", 1), _text(path, row, "parameter"), row.values["what"],
            _number(path, row, "largest_mu_star_mm", low=0.0, allowed="a length >= 0 (mm)"), *_viewpoint(path, row),
            _text(path, row, "output"), _maybe(path, row, "largest_total_index"), row.values["narrowed_by"]))
    return rows
