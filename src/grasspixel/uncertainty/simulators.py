"""Simulators for the study: the Lab series of a viewpoint at given parameter values.

- :class:`SweepSimulator` renders: it applies the values to the viewpoint's baseline
  :class:`~grasspixel.uncertainty.parameters.Configuration` and measures the length sweep through
  the public :func:`grasspixel.measure.sweep.sweep` (the one measurement path), every render through
  one :class:`grasspixel.render.cache.RenderCache`, so a study stopped and started again redoes no
  finished render and a chart that no parameter changed is rendered once. It sweeps the
  uncalibrated twin and refuses the spectral reference's parameters.
- :class:`CalibratingSimulator` is the run's procedure per simulation: the spectral reference
  photographed with the sample's reference values (once per distinct reference and viewpoint), the
  twin with the sample's twin values calibrated to it by the run's calibrator, then swept through
  the same sweep as :class:`SweepSimulator` (docs/uncertainty.md, "Calibrating studies").
- :class:`LinearStandIn` is closed form: its level lengths are a known function of the parameters
  (linear, with one interaction), so its Sobol indices and Morris ``mu*`` are known analytically
  (:meth:`LinearStandIn.analytic_sobol`, :meth:`LinearStandIn.analytic_mu_star`): the tests' check
  of the study.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import InputError
from grasspixel.uncertainty.parameters import Configuration, ParameterRange, apply_values, get_parameter

__all__ = ["SweepSimulator", "CalibratingSimulator", "LinearStandIn", "standin_unit_variance"]


class SweepSimulator:
    """The twin itself: a length sweep per simulation (see the module docstring).

    Parameters
    ----------
    baselines
        ``(environment, distance_m, angle_deg)`` -> ``(Configuration, Viewpoint)``.
    lengths_mm
        The lengths of every sweep.
    cache
        A :class:`grasspixel.render.cache.RenderCache` (default: memory only).
    renderer
        An engine instance shared by the sweeps (default: a new one of the settings' engine, from the
        render service's registry).
    """

    def __init__(self, baselines: Mapping[tuple, tuple[Configuration, Any]], lengths_mm: Sequence[float],
                 cache: Any = None, renderer: Any = None) -> None:
        self.baselines = dict(baselines)
        self.lengths_mm = tuple(float(v) for v in lengths_mm)
        self.cache, self.renderer = cache, renderer
        self.readings: dict[str, Any] = {}  # Cycles engines of other sub-surface readings (engine_for)
        self.renders = 0
        self.cache_hits = 0
        self.sweeps = 0
        self.seconds = 0.0

    def check(self, names: Sequence[str]) -> None:
        """Refuse a parameter this simulator cannot apply: the spectral reference's (it sweeps the
        uncalibrated twin; :class:`CalibratingSimulator` makes the photographs)."""
        for name in names:
            parameter = get_parameter(name)
            if parameter.stage != "twin":
                raise InputError(f"{name}: acts on the spectral reference photographs ({parameter.where}), which "
                                 "the uncalibrated twin's study does not make; set [uncertainty] calibrate = true "
                                 "or leave it out of [uncertainty] parameters")

    def applies(self, name: str, key: tuple) -> bool:
        parameter = get_parameter(name)
        return parameter.stage == "twin" and parameter.applies(self.baselines[key][0])

    def configuration(self, values: Mapping[str, Any], key: tuple) -> Configuration:
        """The viewpoint's baseline with ``values`` applied."""
        return apply_values(self.baselines[key][0], values)

    def lab_series(self, values: Mapping[str, Any], key: tuple) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        self.check(list(values))
        return self.sweep_series(self.configuration(values, key), key)

    def sweep_series(self, configuration: Configuration, key: tuple,
                     target_chart_rgb: Any = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The Lab series of ``configuration`` at viewpoint ``key``: one sweep through the public
        :func:`grasspixel.measure.sweep.sweep`, corrected to ``target_chart_rgb`` (None: the
        datasheet chart; a calibrated twin: its reference chart, as the run's sweep step corrects)."""
        from grasspixel.measure.sweep import sweep

        start = time.perf_counter()
        result = sweep(configuration.environment, self.baselines[key][1], self.lengths_mm,
                       materials=configuration.materials, design=configuration.design,
                       settings=configuration.settings, cache=self.render_cache(),
                       renderer=self.engine_for(configuration), pixel_top_height_m=configuration.pixel_top_height_m,
                       chart_image_spp=0, target_chart_rgb=target_chart_rgb)
        self.seconds += time.perf_counter() - start
        self.renders += int(result.renders)
        self.cache_hits += int(result.cache_hits)
        self.sweeps += 1
        return np.asarray(result.series.lengths_mm, dtype=float), np.asarray(result.series.labs, dtype=float)

    def render_cache(self) -> Any:
        """The study's render cache (a memory-only one when none was given)."""
        from grasspixel.render.cache import RenderCache

        if self.cache is None:
            self.cache = RenderCache(enabled=False)
        return self.cache

    def engine_for(self, configuration: Configuration) -> Any:
        """The engine of one simulation: the shared one, or (``cycles_subsurface_reading``) a Cycles
        engine of another reading on the shared one's device and threads, one per reading, kept for
        the study (the reading is in the engine's cache tag, so the renders of each are their own)."""
        from grasspixel.render.service import RenderService

        if self.renderer is None:  # one engine whose loaded scenes every sweep of the study shares
            self.renderer = RenderService(configuration.settings.engine, max_scenes=4).engine
        reading = configuration.cycles_reading
        if getattr(self.renderer, "name", None) != "cycles":
            if reading != get_parameter("cycles_subsurface_reading").nominal:
                raise InputError(f"cycles_subsurface_reading: {reading!r} needs the cycles engine; this study "
                                 f"renders with {getattr(self.renderer, 'name', 'another engine')!r}")
            return self.renderer
        if self.renderer.reading == reading:
            return self.renderer
        if reading not in self.readings:  # the shared engine's kind, made like it (the service made that one)
            self.readings[reading] = type(self.renderer)(device=self.renderer.device, threads=self.renderer.threads,
                                                         reading=reading)
        return self.readings[reading]

    def renders_per_simulation(self, key: tuple) -> int:
        """Renders one sweep makes with an empty cache: every length's window parts and the chart's
        patches in their parts (pilot renders for the spp and top-ups not counted)."""
        from grasspixel.measure.parts import CHART_PARTS

        configuration = self.baselines[key][0]
        settings = configuration.settings
        from grasspixel.color import get_chart

        patches = len(get_chart(settings.chart).patch_ids)
        return len(self.lengths_mm) * settings.part_count + patches * CHART_PARTS


class CalibratingSimulator(SweepSimulator):
    """The demo's procedure per simulation: photograph, calibrate, then sweep the calibrated twin.

    For one sample (a dict of parameter values) at one viewpoint:

    1. the sample's values are applied to the viewpoint's baseline :class:`Configuration` (the
       twin-stage ones to the twin, the reference-stage ones to its
       :attr:`Configuration.reference`, the experiment's
       :func:`grasspixel.reference.photograph.experiment_reference_settings`);
    2. the spectral reference photographs of the viewpoint at the calibration lengths D are made by
       :func:`grasspixel.reference.photograph.spectral_reference` (what the run's ``spectral``
       reference method photographs with) and measured as photographs; the photographed pixel is the
       *baseline's* (design, materials, room): the real pixel stays what it is whatever the twin
       guesses, so only the reference-stage values change the photographs. They are kept by
       :func:`grasspixel.reference.photograph.reference_key`, so each distinct reference (camera,
       white balance) is photographed once per viewpoint;
    3. the twin with the sample's twin-stage values is calibrated to them (M_Y, M_G, Section 4.3) by
       :func:`grasspixel.calibrate.calibrate` with the experiment's method, through the evaluator the
       run's calibrate step builds (:func:`grasspixel.calibrate.make_evaluator_factory`: the one
       measurement, corrected to the reference chart);
    4. the calibrated twin is swept through :meth:`SweepSimulator.sweep_series` (the one sweep, the
       render cache), corrected to the reference chart, as the run's sweep step does.

    Each viewpoint is calibrated alone (the run's ``per-viewpoint`` mode) whatever the experiment's
    mode. A calibration out of reach stops the study with the calibrator's one-line error.

    Parameters
    ----------
    baselines, lengths_mm, cache, renderer
        As :class:`SweepSimulator`; each baseline's :attr:`Configuration.reference` is the
        experiment's reference settings.
    calibration_lengths_mm
        The calibration lengths D (``[calibration] lengths_mm``).
    calibration_method
        A key of :data:`grasspixel.calibrate.CALIBRATION_METHODS` (``[calibration] method``).
    """

    def __init__(self, baselines: Mapping[tuple, tuple[Configuration, Any]], lengths_mm: Sequence[float],
                 calibration_lengths_mm: Sequence[float], calibration_method: str = "fast", cache: Any = None,
                 renderer: Any = None) -> None:
        from grasspixel.calibrate import CALIBRATION_METHODS

        super().__init__(baselines, lengths_mm, cache, renderer)
        if calibration_method not in CALIBRATION_METHODS:
            raise InputError(f"calibration_method: {calibration_method!r} is not known; allowed: "
                             + ", ".join(CALIBRATION_METHODS))
        self.calibration_lengths_mm = tuple(float(v) for v in calibration_lengths_mm)
        self.calibration_method = calibration_method
        self.references: dict[str, tuple[Any, Any]] = {}  # reference_key -> (LabSeries, ChartMeasurement)
        self.reference_seconds = 0.0
        self.calibrations: list[dict[str, Any]] = []  # one record per calibration
        self._series: dict[tuple, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

    def check(self, names: Sequence[str]) -> None:
        """Every parameter of the registry can be applied (an unknown name is refused)."""
        for name in names:
            get_parameter(name)

    def applies(self, name: str, key: tuple) -> bool:
        return get_parameter(name).applies(self.baselines[key][0])

    def reference_view(self, key: tuple) -> Any:
        """The photographed :class:`grasspixel.scene.camera.Viewpoint` of viewpoint ``key`` (the
        baseline's room, the viewpoint's camera height)."""
        import dataclasses

        viewpoint = self.baselines[key][1]
        return dataclasses.replace(viewpoint, room=str(key[0]))

    def reference_settings(self, configuration: Configuration) -> Any:
        from grasspixel.reference.photograph import ReferenceSettings

        return configuration.reference if configuration.reference is not None else ReferenceSettings()

    def reference(self, configuration: Configuration, key: tuple) -> tuple[Any, Any]:
        """The measured reference ``(LabSeries, ChartMeasurement)`` of ``configuration``'s reference
        settings at ``key``: photographed once per distinct reference."""
        from grasspixel.reference import photograph

        baseline = self.baselines[key][0]
        settings, views = self.reference_settings(configuration), [self.reference_view(key)]
        arguments = (views, self.calibration_lengths_mm, baseline.design, baseline.materials)
        environments = {str(key[0]): baseline.environment}  # the baseline's own (an HDRI with its rotation)
        identity = photograph.reference_key(*arguments, baseline.settings.chart, settings,
                                            environments=environments)
        if identity not in self.references:
            start = time.perf_counter()
            series, charts, _ = photograph.spectral_reference(*arguments, chart=baseline.settings.chart,
                                                              settings=settings,
                                                              cache_dir=self.render_cache().directory,
                                                              environments=environments)
            self.reference_seconds += time.perf_counter() - start
            self.references[identity] = (series[0], charts[0])
        return self.references[identity]

    def evaluator(self, configuration: Configuration, key: tuple, reference: tuple[Any, Any]) -> Any:
        """The calibration's evaluator of ``configuration`` at ``key`` against ``reference``: the
        run's (:func:`grasspixel.calibrate.make_evaluator_factory` with the run's simulator options),
        rendering through the study's engine and cache."""
        from grasspixel.calibrate import CalibrationTarget, make_evaluator_factory

        factory = make_evaluator_factory(environment=configuration.environment, settings=configuration.settings,
                                         design=configuration.design, materials=configuration.materials,
                                         height_m=float(self.baselines[key][1].height_m), cache=self.render_cache(),
                                         pixel_top_height_m=configuration.pixel_top_height_m,
                                         renderer=self.engine_for(configuration))
        return factory(CalibrationTarget(reference[0], reference[1], self.calibration_lengths_mm))

    def calibrated(self, configuration: Configuration, key: tuple) -> tuple[Configuration, Any]:
        """``configuration`` with the scattering colours calibrated to its reference, and the
        reference chart the sweep is corrected to."""
        import dataclasses

        from grasspixel.calibrate import calibrate

        evaluator = self.evaluator(configuration, key, self.reference(configuration, key))
        start = time.perf_counter()
        result = calibrate(evaluator, method=self.calibration_method)
        chart = evaluator.reference_chart_rgb
        release = getattr(evaluator.simulator, "release", None)
        if callable(release):  # its loaded scenes; the sweep loads its own
            release()
        self.calibrations.append({"key": list(key), "yellow": list(result.yellow), "green": list(result.green),
                                  "max_delta_e": float(result.max_delta_e), "renders": int(result.renders),
                                  "seconds": time.perf_counter() - start})
        materials = dataclasses.replace(configuration.materials,
                                        yellow_scattering_color=tuple(float(v) for v in result.yellow),
                                        green_scattering_color=tuple(float(v) for v in result.green))
        return dataclasses.replace(configuration, materials=materials), chart

    def lab_series(self, values: Mapping[str, Any], key: tuple) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        self.check(list(values))
        # a configuration seen before (the command's timing run is the study's nominal; a value given
        # that equals the baseline's) is not calibrated again: its renders are in the cache, but the
        # calibrator's search is not
        configuration = self.configuration(values, key)
        memo = (tuple(key), repr(configuration))
        if memo not in self._series:
            calibrated, chart = self.calibrated(configuration, key)
            self._series[memo] = self.sweep_series(calibrated, key, target_chart_rgb=chart)
        lengths, labs = self._series[memo]
        return lengths.copy(), labs.copy()

    def calibration_renders_per_simulation(self, key: tuple) -> int:
        """Renders one calibration makes at most with an empty cache: every point the calibrator may
        render (the fast one's design and verifications; the GA's population over its generations)
        at every calibration length, in the measurement's parts (the chart is the sweep's)."""
        from grasspixel.calibrate import PAPER_GA_SETTINGS, FastSettings

        if self.calibration_method == "fast":
            points = FastSettings().points_at_most
        else:
            points = int(PAPER_GA_SETTINGS["sol_per_pop"]) * (int(PAPER_GA_SETTINGS["num_generations"]) + 1)
        return points * len(self.calibration_lengths_mm) * self.baselines[key][0].settings.part_count

    def renders_per_simulation(self, key: tuple) -> int:
        """The sweep's renders (:meth:`SweepSimulator.renders_per_simulation`) and the calibration's."""
        return super().renders_per_simulation(key) + self.calibration_renders_per_simulation(key)

    def distinct_references(self, key: tuple, ranges: Mapping[str, ParameterRange]) -> int:
        """The references a study with ``ranges`` photographs at ``key``: one per distinct reference
        settings among every combination of the reference-stage levels, and the baseline's."""
        import itertools

        baseline = self.baselines[key][0]
        levels = [[(name, v) for v in r.levels] for name, r in ranges.items()
                  if get_parameter(name).stage == "reference" and r.discrete]
        held = {name: r.value_at(0.0) for name, r in ranges.items() if r.held}
        seen = {repr(self.reference_settings(apply_values(baseline, held)))}
        for combination in itertools.product(*levels):
            seen.add(repr(self.reference_settings(apply_values(baseline, dict(combination)))))
        return len(seen)

    def reference_renders(self, ranges_by_view: Mapping[tuple, Mapping[str, ParameterRange]]) -> int:
        """Spectral renders of the study's references: per viewpoint and distinct reference, the
        pixel window at each calibration length and the chart once."""
        return sum(self.distinct_references(key, ranges) * (len(self.calibration_lengths_mm) + 1)
                   for key, ranges in ranges_by_view.items())


def standin_unit_variance(r: ParameterRange) -> float:
    """Variance of the stand-in's centred variable ``z`` of a parameter sampled uniformly over its range:
    ``z`` uniform on [-1, 1] (1/3) for a continuous one, the mean of ``z_k^2`` over the levels
    ``z_k = 2 k / (n - 1) - 1`` for a discrete one (1 for two levels)."""
    if r.held:
        return 0.0
    if not r.discrete:
        return 1.0 / 3.0
    n = len(r.levels)
    return float(np.mean([(2.0 * k / (n - 1) - 1.0) ** 2 for k in range(n)]))


@dataclass
class LinearStandIn:
    """A closed-form pixel whose middle level lengths are ``base + sum_i beta_i z_i + gamma z_a z_b``.

    ``z`` of a parameter is its value scaled to [-1, 1] over the study's range (a discrete one's
    level ``k`` of ``n``: ``2 k / (n - 1) - 1``), 0 where the value is not given (the stand-in's
    nominal is the centre). The Lab series runs along the straight segment from ``g0`` to ``g_end``
    with the share of the way piecewise linear in length through the level lengths, so the mapping's
    reference Gn lies exactly on the series at level n's length: the study must find these lengths
    (to the grid step) and hence these indices.

    Parameters
    ----------
    ranges
        The study's ranges (they define ``z``).
    base_mm
        Level lengths at the centre, one per middle level, increasing, inside (0, 15).
    coefficients_mm
        Parameter -> its ``beta`` per middle level (mm).
    interaction
        ``(a, b, gamma per middle level)`` or None.
    step_mm
        Spacing of the lengths of the series.
    """

    ranges: Mapping[str, ParameterRange]
    base_mm: tuple[float, ...] = (8.0, 11.0, 13.0)
    coefficients_mm: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    interaction: tuple[str, str, tuple[float, ...]] | None = None
    step_mm: float = 0.05
    g0: tuple[float, float, float] = (62.0, 4.0, 48.0)
    g_end: tuple[float, float, float] = (45.0, -22.0, 28.0)
    calls: int = 0

    def __post_init__(self) -> None:
        from grasspixel.mapping import color_scale_mapping

        levels = len(self.base_mm) + 2
        straight = np.array([self.g0, np.add(self.g0, self.g_end) / 2.0, self.g_end], dtype=float)
        self._t = np.asarray(color_scale_mapping([0.0, 7.5, 15.0], straight, levels).reference_t)[1:-1]
        self._lengths = np.round(np.arange(0.0, 15.0 + self.step_mm / 2.0, self.step_mm), 10)
        reach = np.sum([np.abs(b) for b in self.coefficients_mm.values()], axis=0) if self.coefficients_mm else 0.0
        if self.interaction is not None:
            reach = reach + np.abs(self.interaction[2])
        lows, highs = np.asarray(self.base_mm) - reach, np.asarray(self.base_mm) + reach
        if lows[0] <= 0.0 or highs[-1] >= 15.0 or np.any(lows[1:] <= highs[:-1]):
            raise InputError("LinearStandIn: the level lengths can leave (0, 15) mm or cross; smaller coefficients")

    def z(self, name: str, values: Mapping[str, Any]) -> float:
        if name not in values:
            return 0.0
        r = self.ranges[name]
        if r.discrete:
            return 0.0 if len(r.levels) == 1 else 2.0 * r.levels.index(values[name]) / (len(r.levels) - 1) - 1.0
        return 0.0 if r.high == r.low else 2.0 * (float(values[name]) - r.low) / (r.high - r.low) - 1.0

    def level_lengths_mm(self, values: Mapping[str, Any]) -> NDArray[np.float64]:
        lengths = np.array(self.base_mm, dtype=float)
        for name, beta in self.coefficients_mm.items():
            lengths += np.asarray(beta) * self.z(name, values)
        if self.interaction is not None:
            a, b, gamma = self.interaction
            lengths += np.asarray(gamma) * self.z(a, values) * self.z(b, values)
        return lengths

    def lab_series(self, values: Mapping[str, Any], key: tuple) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        self.calls += 1
        knots = np.concatenate([[0.0], self.level_lengths_mm(values), [15.0]])
        share = np.interp(self._lengths, knots, np.concatenate([[0.0], self._t, [1.0]]))
        g0, g_end = np.asarray(self.g0, float), np.asarray(self.g_end, float)
        return self._lengths.copy(), g0 + share[:, None] * (g_end - g0)

    def applies(self, name: str, key: tuple) -> bool:
        return True

    def _parts(self, level: int) -> tuple[dict[str, float], float]:
        """Each parameter's own variance of level ``level``'s length, and the interaction's."""
        own = {name: float(beta[level]) ** 2 * standin_unit_variance(self.ranges[name])
               for name, beta in self.coefficients_mm.items()}
        joint = 0.0
        if self.interaction is not None:
            a, b, gamma = self.interaction
            joint = float(gamma[level]) ** 2 * standin_unit_variance(self.ranges[a]) * standin_unit_variance(self.ranges[b])
        return own, joint

    def analytic_sobol(self, level: int) -> dict[str, tuple[float, float]]:
        """Parameter -> ``(S1, ST)`` of the length of middle level ``level`` (0-based)."""
        own, joint = self._parts(level)
        total = sum(own.values()) + joint
        out = {}
        for name, v in own.items():
            extra = joint if self.interaction is not None and name in self.interaction[:2] else 0.0
            out[name] = (v / total, (v + extra) / total) if total > 0 else (0.0, 0.0)
        return out

    def analytic_mu_star(self, level: int, morris_levels: int = 4) -> dict[str, float]:
        """Parameter -> Morris ``mu*`` (mm per whole range) of middle level ``level``'s length:
        a continuous parameter's step of ``delta`` moves ``z`` by ``2 delta``, so ``mu* = 2 |beta|``;
        a two-level one's step always crosses the middle, ``z`` moves by 2, ``mu* = 2 |beta| / delta``
        (``delta = levels / (2 (levels - 1))``). Exact while the interaction is no larger than the
        interacting parameters' own coefficients."""
        delta = morris_levels / (2.0 * (morris_levels - 1))
        out = {}
        for name, beta in self.coefficients_mm.items():
            r = self.ranges[name]
            if r.held:
                out[name] = 0.0
                continue
            if r.discrete and len(r.levels) != 2:
                raise InputError(f"{name}: the analytic mu* is given for two-level discrete parameters only")
            out[name] = 2.0 * abs(float(beta[level])) / (delta if r.discrete else 1.0)
        return out
