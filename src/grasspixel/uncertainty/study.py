"""The global sensitivity study: which level lengths hang on which guess (issue 24).

For each viewpoint, with SALib:

1. **Morris screening** over every parameter whose range is more than one value
   (:func:`SALib.sample.morris.sample`, ``morris_trajectories`` trajectories on a grid of
   ``morris_levels`` levels): ``mu*`` is the mean absolute change of an output when a parameter
   moves across its whole range (in mm for a level length), ``sigma`` the spread of that change
   (interactions, non-linearity).
2. **Sobol indices** (Saltelli's scheme, :func:`SALib.sample.sobol.sample` and
   :func:`SALib.analyze.sobol.analyze`, ``N (k + 2)`` simulations for ``k`` parameters) on the few
   that matter: the parameters whose ``mu*`` reaches ``screening_share`` of the largest ``mu*`` of
   any output, at most ``sobol_parameters`` of them; the others stay at the baseline's value (the
   experiment's own).
   ``S1`` is the share of an output's variance a parameter causes alone, ``ST`` with all its
   interactions.
3. **Bands**: the 5 - 95 % range of each output over the simulations of the last stage (Sobol's
   quasi-random points over the important parameters' ranges; Morris's grid when nothing went on
   to Sobol).

Every parameter is mapped to the unit interval (a level of a discrete one is ``floor(u * n)``), so
``mu*`` is per whole range and every sample is a valid design. The outputs are the mapping's chosen
length of every middle level (``level_1_mm`` ... ``level_{N-2}_mm``: the length whose Lab is nearest
the level's reference Gn, which is the mapping's choice whenever its list is not empty, and defined
when it is) and ``delta_e_ends``, dE00(G0, G(N-1)) (Section 5.3.1, Eq. 4). A simulator gives the Lab
series (:mod:`grasspixel.uncertainty.simulators`), the mapping stage (:func:`grasspixel.mapping.color_scale_mapping`)
makes the outputs.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Mapping, Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import InputError
from grasspixel.uncertainty.parameters import ParameterRange

__all__ = [
    "DELTA_E_OUTPUT",
    "StudySimulator",
    "StudySettings",
    "StudyPlan",
    "ViewpointStudy",
    "output_names",
    "mapping_outputs",
    "study_plan",
    "study_viewpoint",
    "run_study",
    "sensitivity_rows",
    "band_rows",
    "dominant_parameters",
    "next_measurements",
    "read_study",
]

#: Name of the output dE00(G0, G(N-1)) (the mapping's ``delta_e_ends``).
DELTA_E_OUTPUT = "delta_e_ends"

ViewKey = tuple  # (environment, distance_m, angle_deg)


class StudySimulator(Protocol):
    """What the study needs of a simulator: the Lab series of a viewpoint at given parameter values."""

    def lab_series(self, values: Mapping[str, Any], key: ViewKey) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lengths_mm (n,), labs (n, 3))`` with the parameters of ``values`` set (the others at the
        simulator's baseline)."""

    def applies(self, name: str, key: ViewKey) -> bool:
        """Whether parameter ``name`` changes anything at viewpoint ``key``."""


@dataclass(frozen=True)
class StudySettings:
    """How the study samples (the ``[uncertainty]`` table of an experiment sets them).

    Parameters
    ----------
    morris_trajectories
        Morris trajectories r (>= 2); the screening costs ``r (k + 1)`` simulations.
    morris_levels
        Grid levels of the Morris design (even, >= 2).
    sobol_base_samples
        Saltelli's base sample N (a power of 2, >= 4); Sobol costs ``N (k + 2)`` simulations.
    sobol_parameters
        At most this many parameters go on to Sobol (0: screening only).
    screening_share
        A parameter goes on to Sobol when its ``mu*`` reaches this share of the largest ``mu*`` of
        an output, for some output.
    seed
        Seed of the samples and the bootstrap.
    levels, tolerance
        The mapping's number of levels and dE00 tolerance (Section 5.3.1).
    band_percentiles
        The band's lower and upper percentiles.
    """

    morris_trajectories: int = 10
    morris_levels: int = 4
    sobol_base_samples: int = 64
    sobol_parameters: int = 4
    screening_share: float = 0.1
    seed: int = 0
    levels: int = 5
    tolerance: float = 3.0
    band_percentiles: tuple[float, float] = (5.0, 95.0)

    def __post_init__(self) -> None:
        checks = [
            ("morris_trajectories", self.morris_trajectories >= 2, "an integer >= 2"),
            ("morris_levels", self.morris_levels >= 2 and self.morris_levels % 2 == 0, "an even integer >= 2"),
            ("sobol_base_samples", self.sobol_base_samples >= 4
             and self.sobol_base_samples & (self.sobol_base_samples - 1) == 0, "a power of 2, >= 4"),
            ("sobol_parameters", self.sobol_parameters >= 0, "an integer >= 0"),
            ("seed", 0 <= self.seed < 2**32, "an integer in [0, 2**32)"),
            ("levels", self.levels >= 3, "an integer >= 3 (a middle level to study)"),
        ]
        for name, ok, allowed in checks:
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or not ok:
                raise InputError(f"uncertainty.{name}: {value!r} is not allowed; expected {allowed}")
        if not (0.0 < self.screening_share <= 1.0):
            raise InputError(f"uncertainty.screening_share: {self.screening_share!r} is not allowed; "
                             "expected a number > 0 and <= 1")
        if not (math.isfinite(self.tolerance) and self.tolerance > 0):
            raise InputError(f"tolerance: {self.tolerance!r} must be > 0")
        low, high = self.band_percentiles
        if not 0.0 <= low < high <= 100.0:
            raise InputError(f"band_percentiles: {self.band_percentiles!r}; expected 0 <= low < high <= 100")


def output_names(levels: int) -> tuple[str, ...]:
    """The study's outputs for ``levels`` levels.

    Examples
    --------
    >>> output_names(5)
    ('level_1_mm', 'level_2_mm', 'level_3_mm', 'delta_e_ends')
    """
    return tuple(f"level_{n}_mm" for n in range(1, levels - 1)) + (DELTA_E_OUTPUT,)


def mapping_outputs(lengths_mm: Any, labs: Any, levels: int = 5, tolerance: float = 3.0) -> NDArray[np.float64]:
    """The outputs (:func:`output_names`) of one Lab series, from the colour-scale mapping.

    A middle level's length is the one whose Lab is nearest its reference (the shorter on a tie),
    the mapping's ``best_lengths`` whenever its list is not empty.

    Examples
    --------
    >>> lengths = [0.0, 3.75, 7.5, 11.25, 15.0]
    >>> labs = [[62, 2, 46], [58, -4, 43], [53, -10, 40], [48, -17, 35], [44, -24, 30]]
    >>> mapping_outputs(lengths, labs).round(2).tolist()
    [3.75, 7.5, 11.25, 26.21]
    """
    from grasspixel.mapping import color_scale_mapping

    mapping = color_scale_mapping(lengths_mm, labs, levels, tolerance)
    chosen = [float(mapping.lengths_mm[int(np.argmin(mapping.delta_e[:, n]))]) for n in range(1, levels - 1)]
    return np.array(chosen + [float(mapping.delta_e_ends)])


@dataclass(frozen=True)
class StudyPlan:
    """What a study will cost: simulations per viewpoint and renders in all (at most: Sobol takes the
    most parameters ``sobol_parameters`` allows).

    ``renders_per_simulation`` counts a simulation's sweep and, for a calibrating study
    (:class:`grasspixel.uncertainty.simulators.CalibratingSimulator`), its calibration
    (``calibration_renders_per_simulation`` of them); ``reference_renders`` the spectral reference's
    renders, made once per distinct reference and viewpoint, not per simulation."""

    viewpoints: int
    simulations_per_viewpoint: tuple[int, ...]
    renders_per_simulation: int
    reference_renders: int = 0
    calibration_renders_per_simulation: int = 0

    @property
    def simulations(self) -> int:
        return int(sum(self.simulations_per_viewpoint))

    @property
    def renders(self) -> int:
        return self.simulations * self.renders_per_simulation + self.reference_renders

    def minutes(self, seconds_per_simulation: float) -> float:
        return self.simulations * float(seconds_per_simulation) / 60.0


def _varying(ranges: Mapping[str, ParameterRange]) -> list[str]:
    return [name for name, r in ranges.items() if not r.held]


def study_plan(ranges_by_view: Sequence[Mapping[str, ParameterRange]], settings: StudySettings,
               renders_per_simulation: int = 1, reference_renders: int = 0,
               calibration_renders_per_simulation: int = 0) -> StudyPlan:
    """The cost of a study with these ranges at each viewpoint (nominal + Morris + the largest Sobol);
    the render counts as :class:`StudyPlan` holds them.

    Examples
    --------
    >>> from grasspixel.uncertainty.parameters import parameter_range
    >>> ranges = {n: parameter_range(n) for n in ("yellow_lean_mm", "crop", "crop_size")}
    >>> plan = study_plan([ranges], StudySettings(morris_trajectories=4, sobol_base_samples=8, sobol_parameters=2))
    >>> plan.simulations_per_viewpoint  # 1 + 4 (3 + 1) + 8 (2 + 2)
    (49,)
    """
    counts = []
    for ranges in ranges_by_view:
        k = len(_varying(ranges))
        morris = settings.morris_trajectories * (k + 1) if k else 0
        sobol_k = min(k, settings.sobol_parameters)
        sobol = settings.sobol_base_samples * (sobol_k + 2) if sobol_k else 0
        counts.append(1 + morris + sobol)
    return StudyPlan(len(counts), tuple(counts), int(renders_per_simulation), int(reference_renders),
                     int(calibration_renders_per_simulation))


@dataclass
class ViewpointStudy:
    """The study of one viewpoint.

    Attributes
    ----------
    key
        ``(environment, distance_m, angle_deg)``.
    outputs
        Output names (:func:`output_names`).
    ranges
        Every parameter's range in the study, held ones included.
    nominal
        The outputs at the nominal values (held parameters at their one value), shape (outputs,).
    screened
        The parameters Morris varied (in ``ranges`` order).
    morris
        ``mu_star``, ``sigma``, ``mu_star_conf`` -> array (screened, outputs), in output units per
        whole range (mm for a level length).
    selected
        The parameters Sobol varied (by screening score, largest first).
    sobol
        ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` -> array (selected, outputs).
    band_low, band_high
        The band of each output (the settings' percentiles), shape (outputs,).
    band_source
        ``"sobol"``, ``"morris"`` or ``"nominal"`` (nothing varied): the simulations the band is over.
    band_samples
        How many simulations the band is over.
    simulations, seconds
        Simulations made (repeats of the same values counted once) and wall time.
    """

    key: ViewKey
    outputs: tuple[str, ...]
    ranges: dict[str, ParameterRange]
    nominal: NDArray[np.float64]
    screened: tuple[str, ...] = ()
    morris: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    selected: tuple[str, ...] = ()
    sobol: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    band_low: NDArray[np.float64] | None = None
    band_high: NDArray[np.float64] | None = None
    band_source: str = "nominal"
    band_samples: int = 1
    band_percentiles: tuple[float, float] = (5.0, 95.0)
    simulations: int = 0
    seconds: float = 0.0

    def band(self, output: str) -> tuple[float, float]:
        """``(low, high)`` of one output's band."""
        i = self.outputs.index(output)
        return float(self.band_low[i]), float(self.band_high[i])

    def statistic(self, method: str, statistic: str, parameter: str, output: str) -> float:
        """One statistic of one parameter and output; 0 for a parameter the stage did not vary."""
        names = self.screened if method == "morris" else self.selected
        table = self.morris if method == "morris" else self.sobol
        if parameter not in names:
            return 0.0
        return float(table[statistic][names.index(parameter), self.outputs.index(output)])


class _Evaluator:
    """The outputs of one viewpoint at points of the unit cube, each distinct point simulated once."""

    def __init__(self, simulator: StudySimulator, key: ViewKey, ranges: Mapping[str, ParameterRange],
                 settings: StudySettings) -> None:
        self.simulator, self.key, self.ranges, self.settings = simulator, key, dict(ranges), settings
        self.memo: dict[tuple, NDArray[np.float64]] = {}

    def values(self, names: Sequence[str], unit_row: Sequence[float]) -> dict[str, Any]:
        """The values to set: the named parameters at ``unit_row``, held ones at their value; the
        others are not set, so the simulator's baseline (the experiment's own value) stands."""
        values = {name: r.value_at(0.0) for name, r in self.ranges.items() if r.held}
        for name, unit in zip(names, unit_row):
            values[name] = self.ranges[name].value_at(unit)
        return values

    def __call__(self, names: Sequence[str], units: NDArray[np.float64]) -> NDArray[np.float64]:
        out = []
        for row in np.atleast_2d(units):
            values = self.values(names, row)
            memo_key = tuple((k, repr(v)) for k, v in sorted(values.items()))
            if memo_key not in self.memo:
                lengths, labs = self.simulator.lab_series(values, self.key)
                self.memo[memo_key] = mapping_outputs(lengths, labs, self.settings.levels, self.settings.tolerance)
            out.append(self.memo[memo_key])
        return np.array(out)


def _problem(names: Sequence[str]) -> dict[str, Any]:
    """SALib's problem over the unit cube."""
    return {"num_vars": len(names), "names": list(names), "bounds": [[0.0, 1.0]] * len(names)}


@contextlib.contextmanager
def _seeded(seed: int) -> Iterator[None]:
    """numpy's global generator seeded with ``seed`` inside, restored after: SALib 1.5's Morris
    sampler and its analysers seed it only ``if seed:``, so the default seed 0 drew a new Morris
    design on every run (no study was reproducible, nor resumed from the render cache)."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def _morris(evaluate: _Evaluator, names: Sequence[str], outputs: int,
            settings: StudySettings) -> dict[str, NDArray[np.float64]]:
    """Morris statistics (names, outputs) from ``morris_trajectories`` trajectories."""
    from SALib.analyze import morris as morris_analyze
    from SALib.sample import morris as morris_sample

    problem = _problem(names)
    with _seeded(settings.seed):
        units = morris_sample.sample(problem, settings.morris_trajectories, num_levels=settings.morris_levels,
                                     seed=settings.seed)
    y = evaluate(names, units)
    stats = {s: np.zeros((len(names), outputs)) for s in ("mu_star", "sigma", "mu_star_conf")}
    for j in range(outputs):
        with _seeded(settings.seed):
            result = morris_analyze.analyze(problem, units, y[:, j], num_levels=settings.morris_levels,
                                            seed=settings.seed, print_to_console=False)
        for s in stats:
            stats[s][:, j] = np.nan_to_num(np.asarray(result[s], dtype=float))
    stats["_samples"] = y
    return stats


def _select(names: Sequence[str], mu_star: NDArray[np.float64], settings: StudySettings) -> tuple[str, ...]:
    """The parameters that go on to Sobol: ``mu*`` at least ``screening_share`` of an output's
    largest, ranked by their best share, at most ``sobol_parameters``."""
    largest = mu_star.max(axis=0)
    share = np.divide(mu_star, largest, out=np.zeros_like(mu_star), where=largest > 0)
    score = share.max(axis=1)
    ranked = [i for i in np.argsort(-score, kind="stable") if score[i] >= settings.screening_share and score[i] > 0]
    return tuple(names[i] for i in ranked[:settings.sobol_parameters])


def _sobol(evaluate: _Evaluator, names: Sequence[str], outputs: int,
           settings: StudySettings) -> dict[str, NDArray[np.float64]]:
    """Sobol first-order and total indices (names, outputs) from Saltelli's ``N (k + 2)`` points."""
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    problem = _problem(names)
    units = sobol_sample.sample(problem, settings.sobol_base_samples, calc_second_order=False, scramble=True,
                                seed=settings.seed)
    y = evaluate(names, units)
    stats = {s: np.zeros((len(names), outputs)) for s in ("S1", "S1_conf", "ST", "ST_conf")}
    for j in range(outputs):
        if np.ptp(y[:, j]) == 0.0:
            continue  # no variance to share: every index is 0
        # the names as an array: SALib 1.5's Sobol analysis hands them to pandas.unique, which
        # refuses a list in pandas >= 2.2 (its Morris analysis wants the list)
        with _seeded(settings.seed):  # the bootstrap's resamples (SALib seeds them only if seed)
            result = sobol_analyze.analyze(dict(problem, names=np.array(names, dtype=object)), y[:, j],
                                           calc_second_order=False, seed=settings.seed, print_to_console=False)
        for s in stats:
            stats[s][:, j] = np.asarray(result[s], dtype=float)
    stats["_samples"] = y
    return stats


def study_viewpoint(simulator: StudySimulator, key: ViewKey, ranges: Mapping[str, ParameterRange],
                    settings: StudySettings | None = None) -> ViewpointStudy:
    """Morris screening, Sobol indices on the few that matter and the bands, at one viewpoint."""
    settings = StudySettings() if settings is None else settings
    start = time.perf_counter()
    evaluate = _Evaluator(simulator, key, ranges, settings)
    outputs = output_names(settings.levels)
    nominal = evaluate([], np.zeros((1, 0)))[0]
    study = ViewpointStudy(key, outputs, dict(ranges), nominal, band_low=nominal.copy(), band_high=nominal.copy())
    varying = _varying(ranges)
    samples = nominal[None, :]
    if varying:
        morris = _morris(evaluate, varying, len(outputs), settings)
        samples = morris.pop("_samples")
        study.screened, study.morris, study.band_source = tuple(varying), morris, "morris"
        study.selected = _select(varying, morris["mu_star"], settings)
    if study.selected:
        sobol = _sobol(evaluate, study.selected, len(outputs), settings)
        samples = sobol.pop("_samples")
        study.sobol, study.band_source = sobol, "sobol"
    low, high = settings.band_percentiles
    study.band_low, study.band_high = np.percentile(samples, [low, high], axis=0)
    study.band_samples, study.band_percentiles = len(samples), settings.band_percentiles
    study.simulations, study.seconds = len(evaluate.memo), time.perf_counter() - start
    return study


def run_study(simulator: StudySimulator, keys: Sequence[ViewKey], ranges: Mapping[str, ParameterRange],
              settings: StudySettings | None = None,
              progress: Callable[[ViewKey, int, int], None] | None = None) -> list[ViewpointStudy]:
    """:func:`study_viewpoint` at every viewpoint of ``keys``, each with the ranges of the parameters
    that apply there (``simulator.applies``); ``progress(key, i, n)`` before each."""
    studies = []
    for i, key in enumerate(keys):
        if progress is not None:
            progress(key, i, len(keys))
        here = {name: r for name, r in ranges.items() if simulator.applies(name, key)}
        studies.append(study_viewpoint(simulator, key, here, settings))
    return studies


def sensitivity_rows(study: ViewpointStudy) -> list:
    """The rows of ``sensitivity.csv`` (:class:`grasspixel.tables.SensitivityRow`) of one study: every
    parameter of the study (held ones with Morris statistics 0: holding it has no effect), the
    Morris statistics of each output, and the Sobol indices of the selected parameters (None where
    SALib's bootstrap gave no number)."""
    from grasspixel.tables import SENSITIVITY_STATISTICS, SensitivityRow

    environment, distance, angle = study.key
    rows = []
    for name, r in study.ranges.items():
        low, high = (None, None) if r.discrete else (r.low, r.high)
        levels = tuple(str(v) for v in r.levels) if r.discrete else ()
        methods = ["morris"] + (["sobol"] if name in study.selected else [])
        for output in study.outputs:
            for method in methods:
                for statistic in SENSITIVITY_STATISTICS[method]:
                    value = study.statistic(method, statistic, name, output)
                    rows.append(SensitivityRow(str(environment), float(distance), float(angle), name, low, high, levels,
                                               output, method, statistic, value if math.isfinite(value) else None))
    return rows


def band_rows(study: ViewpointStudy) -> list:
    """The rows of ``bands.csv`` (:class:`grasspixel.tables.BandRow`) of one study."""
    from grasspixel.tables import BandRow

    environment, distance, angle = study.key
    low, high = study.band_percentiles
    return [BandRow(str(environment), float(distance), float(angle), output, float(study.nominal[i]),
                    float(study.band_low[i]), float(study.band_high[i]), float(low), float(high),
                    int(study.band_samples), study.band_source)
            for i, output in enumerate(study.outputs)]


def dominant_parameters(studies: Sequence[ViewpointStudy], count: int = 5) -> list[tuple[str, float]]:
    """The parameters that move the level lengths most: ``(name, mu*)`` with each one's largest
    Morris ``mu*`` (mm) over the middle levels and the viewpoints, largest first, at most ``count``
    (none of zero effect): what to photograph or measure next (:attr:`Parameter.narrowed_by`)."""
    largest: dict[str, float] = {}
    for study in studies:
        levels = [i for i, o in enumerate(study.outputs) if o != DELTA_E_OUTPUT]
        for k, name in enumerate(study.screened):
            effect = float(np.max(study.morris["mu_star"][k, levels])) if levels else 0.0
            largest[name] = max(largest.get(name, 0.0), effect)
    ranked = sorted((item for item in largest.items() if item[1] > 0), key=lambda item: -item[1])
    return ranked[:count]


def next_measurements(rows: Sequence[Any]) -> list:
    """What to photograph or measure next, from a study's ``sensitivity.csv`` rows
    (:class:`grasspixel.tables.SensitivityRow`): every parameter with an effect on a middle level's
    chosen length, ranked by its largest Morris ``mu*`` (mm) over the levels and viewpoints, with
    where that largest is, its largest Sobol ``ST`` on a level (None where it did not go on to
    Sobol) and the registry's text on what it is and what would narrow it
    (:class:`grasspixel.tables.NextMeasurement`, ``next_measurements.csv``).

    Examples
    --------
    >>> from grasspixel.tables import SensitivityRow
    >>> rows = [SensitivityRow("classroom", 3.0, 0.0, "crop", None, None, ("pixel", "top"), "level_1_mm",
    ...                        "morris", "mu_star", 1.5),
    ...         SensitivityRow("classroom", 3.0, 0.0, "crop", None, None, ("pixel", "top"), "delta_e_ends",
    ...                        "morris", "mu_star", 4.0),
    ...         SensitivityRow("classroom", 3.0, 0.0, "clip_level", 0.5, 2.0, (), "level_1_mm",
    ...                        "morris", "mu_star", 0.0)]
    >>> [(m.rank, m.parameter, m.largest_mu_star_mm, m.output, m.largest_total_index) for m in next_measurements(rows)]
    [(1, 'crop', 1.5, 'level_1_mm', None)]
    """
    from grasspixel.tables import NextMeasurement
    from grasspixel.uncertainty.parameters import PARAMETERS

    best: dict[str, Any] = {}
    total: dict[str, float] = {}
    for row in rows:
        if not row.output.startswith("level_") or row.value is None:
            continue
        if row.method == "morris" and row.statistic == "mu_star" and row.value > 0:
            if row.parameter not in best or row.value > best[row.parameter].value:
                best[row.parameter] = row
        elif row.method == "sobol" and row.statistic == "ST":
            total[row.parameter] = max(total.get(row.parameter, -math.inf), float(row.value))
    ranked = sorted(best.values(), key=lambda r: -r.value)
    out = []
    for rank, row in enumerate(ranked, start=1):
        known = PARAMETERS.get(row.parameter)
        out.append(NextMeasurement(rank, row.parameter, known.quantity if known else "", float(row.value),
                                   row.environment, float(row.distance_m), float(row.angle_deg), row.output,
                                   total.get(row.parameter), known.narrowed_by if known else ""))
    return out


def read_study(bands_path: Any, levels: int) -> tuple[list, list | None]:
    """A finished study's bands and what to photograph next, from its ``bands.csv`` (checked for a
    mapping of ``levels`` levels, :func:`grasspixel.tables.read_level_bands`) and the
    ``sensitivity.csv`` beside it (:func:`next_measurements`; None when that file is absent)."""
    from pathlib import Path

    from grasspixel.tables import read_level_bands, read_sensitivity_table

    bands = read_level_bands(bands_path, levels)
    sensitivity = Path(bands_path).parent / "sensitivity.csv"
    return bands, next_measurements(read_sensitivity_table(sensitivity)) if sensitivity.is_file() else None
