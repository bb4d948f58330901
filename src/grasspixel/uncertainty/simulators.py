"""Simulators for the study: the Lab series of a viewpoint at given parameter values.

- :class:`SweepSimulator` renders: it applies the values to the viewpoint's baseline
  :class:`~grasspixel.uncertainty.parameters.Configuration` and measures the length sweep through
  the public :func:`grasspixel.measure.sweep.sweep` (the one measurement path), every render through
  one :class:`grasspixel.render.cache.RenderCache`, so a study stopped and started again redoes no
  finished render and a chart that no parameter changed is rendered once.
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

__all__ = ["SweepSimulator", "LinearStandIn", "standin_unit_variance"]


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
        """Refuse a parameter this simulator cannot apply (the spectral reference's)."""
        for name in names:
            parameter = get_parameter(name)
            if parameter.stage != "twin":
                raise InputError(f"{name}: acts on the spectral reference photographs ({parameter.where}), which "
                                 "the render simulator does not make; leave it out of [uncertainty] parameters")

    def applies(self, name: str, key: tuple) -> bool:
        parameter = get_parameter(name)
        return parameter.stage == "twin" and parameter.applies(self.baselines[key][0])

    def configuration(self, values: Mapping[str, Any], key: tuple) -> Configuration:
        """The viewpoint's baseline with ``values`` applied."""
        return apply_values(self.baselines[key][0], values)

    def lab_series(self, values: Mapping[str, Any], key: tuple) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        from grasspixel.measure.sweep import sweep
        from grasspixel.render.cache import RenderCache
        from grasspixel.render.service import RenderService

        self.check(list(values))
        if self.cache is None:
            self.cache = RenderCache(enabled=False)
        configuration = self.configuration(values, key)
        if self.renderer is None:  # one engine whose loaded scenes every sweep of the study shares
            self.renderer = RenderService(configuration.settings.engine, max_scenes=4).engine
        start = time.perf_counter()
        result = sweep(configuration.environment, self.baselines[key][1], self.lengths_mm,
                       materials=configuration.materials, design=configuration.design,
                       settings=configuration.settings, cache=self.cache, renderer=self.engine_for(configuration),
                       pixel_top_height_m=configuration.pixel_top_height_m, chart_image_spp=0)
        self.seconds += time.perf_counter() - start
        self.renders += int(result.renders)
        self.cache_hits += int(result.cache_hits)
        self.sweeps += 1
        return np.asarray(result.series.lengths_mm, dtype=float), np.asarray(result.series.labs, dtype=float)

    def engine_for(self, configuration: Configuration) -> Any:
        """The engine of one simulation: the shared one, or (``cycles_subsurface_reading``) a Cycles
        engine of another reading on the shared one's device and threads, one per reading, kept for
        the study (the reading is in the engine's cache tag, so the renders of each are their own)."""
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
