"""Reading a results directory into one :class:`Results` object for the figures and the report.

A results directory (``docs/experiment.md``, "The results directory") is written by
:mod:`grasspixel.experiment`; this module only reads it. ``manifest.json`` is what makes a folder a
results directory: without it :func:`load_results` raises a
:class:`~grasspixel.errors.DataFileError` and nothing else is read. Every other file is optional --
a prediction run has no reference measurements (``lab_real.csv``), no comparison and no
calibration -- and a missing one becomes a note that the report prints in the section that would
have used it. A file that is present but unreadable is an error (one line naming the file), because
a report silently built from half the data would mislead.

What is read, and from where:

- the CG and reference Lab series from ``lab.csv`` and ``lab_real.csv``
  (:func:`grasspixel.tables.read_lab_table`);
- the colour-scale mappings from ``mapping.json`` (``grasspixel map`` format, each entry with
  ``"source": "cg" | "real"``); when the file is missing but Lab series are there, the mappings are
  recomputed with :func:`grasspixel.mapping.color_scale_mapping` at the run's levels and tolerance;
- the Table 3 figures (mean and max dE00 over lengths, per viewpoint) from ``comparison.json``;
  when it is missing they are recomputed from the two Lab tables (same lengths only);
- the calibrations from ``calibration.json`` and the chart check from ``chart_check.json``;
- the noise and bias of every measured length from ``noise.csv``
  (:func:`grasspixel.tables.read_noise_table`);
- a sensitivity study's bands from ``bands.csv`` (:func:`grasspixel.tables.read_band_table`; the
  copy a run given a study writes, or the study's own file handed to :func:`load_results`) and what
  to photograph next from ``next_measurements.csv`` (in the results directory, or beside that
  ``bands.csv``);
- the window images ``images/<env>_d<DD.DD>_t<TT.TT>_L<LL.LL>.png`` (:func:`image_path`).

References
----------
Section 5 of the paper (Tanaka et al., ``docs/index.md``): Table 3 (5.2), Table 4 and the mapping comparison (5.3.2),
the chart check (5.1.2).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from grasspixel.errors import DataFileError, InputError
from grasspixel.tables import (CHART_CHECK_LIMIT_DELTA_E, AudienceRow, BandRow, ChartCheck, LabSeries, LengthNoise,
                               NextMeasurement, band_index, image_stem, read_audience_table, read_band_table,
                               read_lab_table, read_next_measurements_table, read_noise_table)

__all__ = [
    "Results",
    "TableThreeRow",
    "ChartCheckRow",
    "load_results",
    "image_path",
    "viewpoint_key",
    "viewpoint_label",
    "experiment_name",
    "DEFAULT_LEVELS",
    "DEFAULT_TOLERANCE",
]

#: Levels and tolerance of the paper (Section 5.3.1), used when neither the manifest nor
#: ``mapping.json`` says otherwise.
DEFAULT_LEVELS = 5
DEFAULT_TOLERANCE = 3.0

Key = tuple[str, float, float]


def viewpoint_key(environment: str, distance_m: Any, angle_deg: Any) -> Key:
    """``(environment, distance_m, angle_deg)`` with the numbers as floats, rounded to 1e-9.

    Viewpoints are matched on numbers, not spelling, as in :mod:`grasspixel.tables`.

    Examples
    --------
    >>> viewpoint_key("iso3664", "3", 0)
    ('iso3664', 3.0, 0.0)
    """
    return (str(environment), round(float(distance_m), 9), round(float(angle_deg), 9))


def viewpoint_label(key: Key) -> str:
    """A short human label of a viewpoint, e.g. ``"iso3664, d = 2 m, theta = 30 deg"``.

    Examples
    --------
    >>> viewpoint_label(("classroom", 3.0, 0.0))
    'classroom, d = 3 m, theta = 0 deg'
    """
    environment, distance, angle = key
    return f"{environment}, d = {distance:g} m, theta = {angle:g} deg"


def image_path(directory: str | os.PathLike, environment: str, distance_m: float, angle_deg: float,
               length_mm: float, suffix: str = ".png") -> Path:
    """Path of a window image in a results directory, as the experiment stage names it
    (:func:`grasspixel.tables.image_stem`); a directory written before the names were zero-padded
    (``iso3664_d1.00_t0.00_L7.50.png``) has its image found under the old name.

    Examples
    --------
    >>> image_path("run", "iso3664", 1, 0, 7.5).as_posix()
    'run/images/iso3664_d01.00_t00.00_L07.50.png'
    """
    images = Path(directory) / "images"
    path = images / f"{image_stem(environment, distance_m, angle_deg, length_mm)}{suffix}"
    old = images / f"{environment}_d{float(distance_m):.2f}_t{float(angle_deg):.2f}_L{float(length_mm):.2f}{suffix}"
    return old if not path.is_file() and old.is_file() else path


@dataclass(frozen=True)
class TableThreeRow:
    """Table 3 figures of one viewpoint: dE00 between CG and reference Lab over the lengths."""

    key: Key
    mean_delta_e: float
    max_delta_e: float
    lengths_mm: tuple[float, ...] = ()
    delta_e: tuple[float, ...] = ()


@dataclass(frozen=True)
class ChartCheckRow:
    """Chart check of one viewpoint (Section 5.1.2): dE00 of the 24 patches, reference vs CG.

    ``passed`` is the verdict ``chart_check.json`` recorded (the mean below ``limit_delta_e``);
    a file without one (an older run) gets the verdict of :class:`grasspixel.tables.ChartCheck`, so
    the report's colours and counts never disagree with the run's own pass/fail.
    """

    key: Key
    mean_delta_e: float
    max_delta_e: float
    limit_delta_e: float = CHART_CHECK_LIMIT_DELTA_E
    passed: bool = True


@dataclass
class Results:
    """Everything the report shows, read from one results directory.

    Attributes
    ----------
    directory
        The results directory.
    manifest
        ``manifest.json`` as a dict.
    cg, real
        Lab series by viewpoint key (``real`` is empty without reference measurements).
    mappings
        ``{"cg": {key: entry}, "real": {key: entry}}`` with entries in the ``grasspixel map`` JSON
        format (``levels_detail`` etc.).
    table3
        Table 3 rows by viewpoint key.
    calibrations
        The objects of ``calibration.json``'s ``calibrations`` list.
    chart_check
        Chart check rows by viewpoint key.
    noise
        The noise and bias of each measured length (:class:`grasspixel.tables.LengthNoise`) by
        viewpoint key, in the order of ``noise.csv``.
    audience
        The seats of ``audience.csv`` (:class:`grasspixel.tables.AudienceRow`; ``[display]``).
    audience_summary
        ``audience.json`` (None when the run had no ``[display]``).
    display
        A display rendered into the directory's ``display/`` folder (``grasspixel display ... --out
        DIR/display``): its ``display.json`` and, per frame, :class:`DisplayFrameFiles`; None without.
    bands
        A sensitivity study's bands of the middle levels (:class:`grasspixel.tables.BandRow`) by
        viewpoint key and level (:func:`grasspixel.tables.band_index`); empty without a study.
    bands_file
        Where they were read (None without a study).
    next_measurements
        What to photograph next (:class:`grasspixel.tables.NextMeasurement`), largest effect first;
        None without a ``next_measurements.csv``.
    notes
        Sentences about what was missing or recomputed, keyed by report section.
    """

    directory: Path
    manifest: dict
    cg: dict[Key, LabSeries] = field(default_factory=dict)
    real: dict[Key, LabSeries] = field(default_factory=dict)
    mappings: dict[str, dict[Key, dict]] = field(default_factory=lambda: {"cg": {}, "real": {}})
    table3: dict[Key, TableThreeRow] = field(default_factory=dict)
    calibrations: list[dict] = field(default_factory=list)
    chart_check: dict[Key, ChartCheckRow] = field(default_factory=dict)
    noise: dict[Key, list[LengthNoise]] = field(default_factory=dict)
    notes: dict[str, list[str]] = field(default_factory=dict)
    audience: list[AudienceRow] = field(default_factory=list)
    audience_summary: dict | None = None
    display: "dict | None" = None
    bands: dict[Key, dict[int, BandRow]] = field(default_factory=dict)
    bands_file: Path | None = None
    next_measurements: list[NextMeasurement] | None = None

    @property
    def mode(self) -> str:
        """``"calibrated"`` or ``"prediction"`` (from the manifest; inferred when absent)."""
        mode = self.manifest.get("mode")
        if isinstance(mode, str) and mode:
            return mode
        return "calibrated" if self.real else "prediction"

    @property
    def synthetic_reference(self) -> bool:
        """Whether the reference measurements were made by the simulator (manifest flag)."""
        return bool(self.manifest.get("synthetic_reference", False))

    @property
    def levels(self) -> int:
        """Number of colour-scale levels of the run."""
        value = _find_setting(self.manifest, "levels")
        if value is None:
            for entries in self.mappings.values():
                for entry in entries.values():
                    if "levels" in entry:
                        return int(entry["levels"])
            return DEFAULT_LEVELS
        return int(value)

    @property
    def tolerance(self) -> float:
        """Colour tolerance (dE00) of the run."""
        value = _find_setting(self.manifest, "tolerance")
        if value is None:
            for entries in self.mappings.values():
                for entry in entries.values():
                    if "tolerance" in entry:
                        return float(entry["tolerance"])
            return DEFAULT_TOLERANCE
        return float(value)

    @property
    def keys(self) -> list[Key]:
        """Every viewpoint seen in the CG or reference series, sorted by environment (in order of
        first appearance), then angle, then distance."""
        environments: list[str] = []
        seen: set[Key] = set()
        for key in [*self.cg, *self.real]:
            if key[0] not in environments:
                environments.append(key[0])
            seen.add(key)
        return sorted(seen, key=lambda k: (environments.index(k[0]), k[2], k[1]))

    @property
    def environments(self) -> list[str]:
        """Environment names in order of first appearance."""
        names: list[str] = []
        for key in self.keys:
            if key[0] not in names:
                names.append(key[0])
        return names

    def note(self, section: str, text: str) -> None:
        """Record a sentence for a section of the report."""
        self.notes.setdefault(section, []).append(text)


def _find_setting(manifest: dict, name: str) -> Any:
    """A mapping setting of the run's experiment: ``experiment.mapping.<name>`` (the TOML file's
    table) or ``experiment.<name>`` (a parsed, flat configuration); None when absent."""
    experiment = manifest.get("experiment")
    if isinstance(experiment, dict):
        mapping = experiment.get("mapping")
        if isinstance(mapping, dict) and isinstance(mapping.get(name), (int, float)):
            return mapping[name]
        if isinstance(experiment.get(name), (int, float)) and not isinstance(experiment.get(name), bool):
            return experiment[name]
    return None


def experiment_name(manifest: dict) -> str | None:
    """The experiment's name: ``experiment.name`` or ``experiment.experiment.name`` (TOML table).

    Examples
    --------
    >>> experiment_name({"experiment": {"experiment": {"name": "iso-booth"}}})
    'iso-booth'
    """
    experiment = manifest.get("experiment")
    if not isinstance(experiment, dict):
        return None
    for holder in (experiment, experiment.get("experiment")):
        if isinstance(holder, dict) and isinstance(holder.get("name"), str) and holder["name"]:
            return holder["name"]
    return None


def _read_json(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise DataFileError(f"{path}: cannot be read ({error.strerror})") from None
    except UnicodeDecodeError:
        raise DataFileError(f"{path}: not a UTF-8 text file") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise DataFileError(f"{path}: not valid JSON (line {error.lineno}, column {error.colno}: {error.msg})") from None


def _number(value: Any, path: Path, what: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise DataFileError(f"{path}: {what}: {value!r} is not a number") from None
    return number


def _entry_key(entry: dict, path: Path, what: str) -> Key:
    try:
        return viewpoint_key(entry["environment"], entry["distance_m"], entry["angle_deg"])
    except KeyError as error:
        raise DataFileError(
            f"{path}: {what}: missing key {error.args[0]!r}; each entry needs environment, distance_m, angle_deg"
        ) from None
    except (TypeError, ValueError):
        raise DataFileError(f"{path}: {what}: distance_m and angle_deg must be numbers") from None


def _entries(data: Any, names: Iterable[str], path: Path) -> list[dict]:
    """The list of per-viewpoint objects in a JSON file: ``data`` itself or ``data[name]``."""
    if isinstance(data, list):
        items = data
    elif isinstance(data, dict):
        items = None
        for name in names:
            if isinstance(data.get(name), list):
                items = data[name]
                break
        if items is None:
            raise DataFileError(f"{path}: expected a list under one of the keys {', '.join(names)}")
    else:
        raise DataFileError(f"{path}: expected a JSON object or list, got {type(data).__name__}")
    for i, item in enumerate(items):
        if not isinstance(item, dict):
            raise DataFileError(f"{path}: entry {i}: expected an object, got {type(item).__name__}")
    return items


def _first(entry: dict, names: Iterable[str]) -> Any:
    for name in names:
        if name in entry and entry[name] is not None:
            return entry[name]
    return None


def _load_series(results: Results, name: str) -> dict[Key, LabSeries]:
    path = results.directory / name
    if not path.is_file():
        return {}
    return {viewpoint_key(*s.key): s for s in read_lab_table(path, min_lengths=1)}


def _load_mappings(results: Results) -> None:
    path = results.directory / "mapping.json"
    if path.is_file():
        for i, entry in enumerate(_entries(_read_json(path), ("mappings",), path)):
            key = _entry_key(entry, path, f"mappings[{i}]")
            source = str(entry.get("source", "cg"))
            if source not in ("cg", "real"):
                raise DataFileError(f"{path}: mappings[{i}]: source {source!r}; expected 'cg' or 'real'")
            if not isinstance(entry.get("levels_detail"), list):
                raise DataFileError(f"{path}: mappings[{i}]: missing the list 'levels_detail'")
            results.mappings[source][key] = entry
        return
    if not results.cg and not results.real:
        return
    try:
        from grasspixel.mapping import color_scale_mapping
    except ImportError:  # pragma: no cover - the mapping stage is part of the package
        results.note("mapping", "mapping.json is missing and the mapping stage is not available.")
        return
    results.note("mapping", "mapping.json is missing: the mappings shown were recomputed from the Lab tables.")
    for source, series_by_key in (("cg", results.cg), ("real", results.real)):
        for key, series in series_by_key.items():
            if series.lengths_mm.size < 3:
                continue
            mapping = color_scale_mapping(series.lengths_mm, series.labs, levels=results.levels,
                                          tolerance=results.tolerance)
            entry = dict(mapping.to_dict())
            entry.update(environment=key[0], distance_m=key[1], angle_deg=key[2], source=source)
            results.mappings[source][key] = entry


def _table3_from_labs(cg: LabSeries, real: LabSeries) -> TableThreeRow | None:
    from grasspixel.color import delta_e00

    common, cg_index, real_index = np.intersect1d(
        np.round(cg.lengths_mm, 6), np.round(real.lengths_mm, 6), return_indices=True
    )
    if common.size == 0:
        return None
    delta_e = delta_e00(cg.labs[cg_index], real.labs[real_index])
    return TableThreeRow(viewpoint_key(*cg.key), float(delta_e.mean()), float(delta_e.max()),
                         tuple(float(v) for v in common), tuple(float(v) for v in delta_e))


def _load_table3(results: Results) -> None:
    path = results.directory / "comparison.json"
    if path.is_file():
        data = _read_json(path)
        for i, entry in enumerate(_entries(data, ("comparisons", "viewpoints", "series", "table3"), path)):
            key = _entry_key(entry, path, f"entry {i}")
            # Accept the Table 3 figures flat on the entry or in a nested "series" object.
            holder = entry
            for nested in ("series", "table3", "color_difference"):
                if isinstance(entry.get(nested), dict):
                    holder = entry[nested]
                    break
            mean = _first(holder, ("mean_delta_e", "mean_delta_e00", "mean", "delta_e_mean"))
            peak = _first(holder, ("max_delta_e", "max_delta_e00", "max", "delta_e_max"))
            if mean is None or peak is None:
                raise DataFileError(f"{path}: entry {i}: missing mean_delta_e or max_delta_e")
            lengths = _first(holder, ("lengths_mm",)) or ()
            per_length = _first(holder, ("delta_e", "delta_e00")) or ()
            if isinstance(per_length, dict):  # {length: dE}
                pairs = sorted((float(k), float(v)) for k, v in per_length.items())
                lengths, per_length = [p[0] for p in pairs], [p[1] for p in pairs]
            results.table3[key] = TableThreeRow(
                key, _number(mean, path, f"entry {i} mean"), _number(peak, path, f"entry {i} max"),
                tuple(float(v) for v in lengths), tuple(float(v) for v in per_length),
            )
        return
    if not results.real:
        return
    computed = 0
    for key, cg in results.cg.items():
        real = results.real.get(key)
        if real is not None:
            row = _table3_from_labs(cg, real)
            if row is not None:
                results.table3[key] = row
                computed += 1
    if computed:
        results.note("table3", "comparison.json is missing: Table 3 was recomputed from lab.csv and lab_real.csv.")


def _load_calibrations(results: Results) -> None:
    path = results.directory / "calibration.json"
    if not path.is_file():
        return
    data = _read_json(path)
    if isinstance(data, dict) and "calibrations" not in data and "method" in data:
        data = [data]  # a calibration.json of `grasspixel calibrate`: one calibration object
    results.calibrations = _entries(data, ("calibrations",), path)


def _load_chart_check(results: Results) -> None:
    path = results.directory / "chart_check.json"
    if not path.is_file():
        return
    data = _read_json(path)
    for i, entry in enumerate(_entries(data, ("viewpoints", "chart_check", "checks", "charts"), path)):
        key = _entry_key(entry, path, f"entry {i}")
        mean = _first(entry, ("mean_delta_e", "mean_delta_e00", "mean"))
        peak = _first(entry, ("max_delta_e", "max_delta_e00", "max"))
        if mean is None or peak is None:
            raise DataFileError(f"{path}: entry {i}: missing mean_delta_e or max_delta_e")
        mean, peak = _number(mean, path, f"entry {i} mean"), _number(peak, path, f"entry {i} max")
        limit = _number(entry.get("limit_delta_e", CHART_CHECK_LIMIT_DELTA_E), path, f"entry {i} limit_delta_e")
        passed = entry.get("passed")
        if not isinstance(passed, bool):
            passed = ChartCheck(*key, mean, peak, limit).passed
        results.chart_check[key] = ChartCheckRow(key, mean, peak, limit, passed)


def _load_noise(results: Results) -> None:
    path = results.directory / "noise.csv"
    if not path.is_file():
        results.note("noise", "noise.csv is missing: this run recorded no noise per length.")
        return
    for row in read_noise_table(path):
        results.noise.setdefault(viewpoint_key(*row.key), []).append(row)


@dataclass(frozen=True)
class DisplayFrameFiles:
    """One frame of a display in ``display/``: its name, the image it shows, its mean and largest dE00
    to the targets, and the PNG bytes of the rendered picture, the target picture and the dE00 map
    (None where the file is missing)."""

    name: str
    image: str
    mean_delta_e00: float
    max_delta_e00: float
    picture_png: bytes | None
    target_png: bytes | None
    delta_e_png: bytes | None


def _load_display(results: Results) -> None:
    """``display/display.json`` and each frame's pictures (docs/display.md, "Rendering a display")."""
    folder = results.directory / "display"
    path = folder / "display.json"
    if not path.is_file():
        return
    summary = _read_json(path)
    if not isinstance(summary, dict) or not isinstance(summary.get("frames"), list):
        raise DataFileError(f"{path}: expected a JSON object with a 'frames' list (written by grasspixel display)")

    def png(name: str) -> bytes | None:
        file = folder / name
        return file.read_bytes() if file.is_file() else None

    frames = []
    for entry in summary["frames"]:
        name = str(entry.get("name", "frame")) if isinstance(entry, dict) else "frame"
        suffix = name[len("frame"):] if name.startswith("frame") else ""
        frames.append(DisplayFrameFiles(name, Path(str(entry.get("image", ""))).name,
                                        float(entry.get("mean_delta_e00", math.nan)),
                                        float(entry.get("max_delta_e00", math.nan)), png(f"{name}.png"),
                                        png(f"target{suffix}.png"), png(f"delta_e{suffix}.png")))
        if frames[-1].target_png is None:
            results.note("display", f"display/target{suffix}.png is missing (a display rendered before the "
                                    "target pictures were written): its frame is shown without it")
    results.display = {**summary, "frames": frames}


def _load_audience(results: Results) -> None:
    """``audience.json`` and ``audience.csv`` of a run with ``[display]`` (neither: nothing to show)."""
    path = results.directory / "audience.json"
    if not path.is_file():
        return
    summary = _read_json(path)
    if not isinstance(summary, dict) or not isinstance(summary.get("environments"), list):
        raise DataFileError(f"{path}: expected a JSON object with an 'environments' list")
    results.audience_summary = summary
    table = results.directory / "audience.csv"
    if table.is_file():
        results.audience = read_audience_table(table)
    for entry in summary["environments"]:
        if isinstance(entry, dict) and entry.get("problem"):
            results.note("audience", f"{entry.get('environment')}: no control tables: {entry['problem']}")


def _load_bands(results: Results, bands_file: str | os.PathLike | None) -> None:
    """The study's bands (``bands_file``, else the directory's ``bands.csv``) and what to photograph
    next (``next_measurements.csv`` in the directory, else beside the bands)."""
    path = Path(bands_file) if bands_file is not None else results.directory / "bands.csv"
    if not path.is_file():
        if bands_file is not None:
            raise DataFileError(f"{path}: no such file; expected a sensitivity study's bands.csv")
        return
    results.bands = {viewpoint_key(*key): here
                     for key, here in band_index(read_band_table(path), results.levels, where=str(path)).items()}
    results.bands_file = path
    for folder in (results.directory, path.parent):
        if (folder / "next_measurements.csv").is_file():
            results.next_measurements = read_next_measurements_table(folder / "next_measurements.csv")
            return
    results.note("next", f"no next_measurements.csv in this directory or beside {path.name}: "
                         "`grasspixel sensitivity` writes it")


def load_results(directory: str | os.PathLike, bands_file: str | os.PathLike | None = None) -> Results:
    """Read a results directory.

    Parameters
    ----------
    directory
        A folder written by ``grasspixel run`` or ``grasspixel demo``.
    bands_file
        A sensitivity study's ``bands.csv`` to show beside the chosen lengths (default: the
        directory's own ``bands.csv``, if any).

    Returns
    -------
    Results

    Raises
    ------
    DataFileError
        The folder does not exist, has no ``manifest.json`` (not a results directory), or a file in
        it is present but unreadable (invalid JSON, a bad Lab table, entries without a viewpoint).

    Examples
    --------
    >>> import tempfile, pathlib, json
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "manifest.json").write_text(json.dumps({"mode": "prediction"}))
    >>> r = load_results(d)
    >>> r.mode, r.synthetic_reference, r.tolerance, len(r.keys)
    ('prediction', False, 3.0, 0)
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise DataFileError(f"{directory}: no such folder; expected a results directory with a manifest.json")
    manifest_path = directory / "manifest.json"
    if not manifest_path.is_file():
        raise DataFileError(
            f"{directory}: not a results directory (no manifest.json); expected a folder written by "
            "`grasspixel run` or `grasspixel demo`"
        )
    manifest = _read_json(manifest_path)
    if not isinstance(manifest, dict):
        raise DataFileError(f"{manifest_path}: expected a JSON object, got {type(manifest).__name__}")
    results = Results(directory=directory, manifest=manifest)
    results.cg = _load_series(results, "lab.csv")
    results.real = _load_series(results, "lab_real.csv")
    if not results.cg:
        results.note("series", "lab.csv is missing: there are no CG Lab series in this directory.")
    if not results.real:
        results.note("series", "lab_real.csv is missing: there are no reference measurements "
                               "(prediction mode), so nothing is compared with real data.")
    _load_mappings(results)
    _load_table3(results)
    _load_calibrations(results)
    _load_chart_check(results)
    _load_noise(results)
    _load_audience(results)
    _load_display(results)
    try:
        _load_bands(results, bands_file)
    except InputError as error:  # a study of another number of levels
        raise DataFileError(str(error)) from None
    for key, row in results.table3.items():
        if not (math.isfinite(row.mean_delta_e) and math.isfinite(row.max_delta_e)):
            raise DataFileError(f"{directory / 'comparison.json'}: {viewpoint_label(key)}: dE00 is not finite")
    return results
