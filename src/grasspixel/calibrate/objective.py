"""The calibration objective (Section 4.3, Eq. 3) and the evaluators that feed it.

A calibration finds the scattering colors M_Y (yellow grass) and M_G (green grass) whose renders,
corrected to the *real* chart of the viewpoint and measured like the real photos, match the real
Lab at the lengths D (Section 4.3, Fig. 5):

    G(M_Y, M_G) = 1 / (sum over l in D of dE00(Lab_l, Lab_hat_l(M_Y, M_G))^2 + eps)     (Eq. 3)

with eps = 1e-7 and D = {0, 15} mm (Section 5.1.2); the search stops when dE00 < 1.0 at every
length of D.

Pieces, from the bottom up:

- a **simulator** renders one viewpoint: the raw (uncorrected, linear ACEScg) window image of
  the pixel for given materials and length, and the chart image once (it depends neither on the
  length nor on the grass materials). :class:`MitsubaSimulator` is the real one (the scene and
  render stages, every render through :class:`grasspixel.render.cache.RenderCache`);
  :class:`AnalyticSimulator` is a closed-form stand-in with the same structure (per-pixel
  coverage of yellow and green grass, a non-linear albedo response, channel independence, fixed
  per-pixel noise), used to test the optimisers quickly and in doctests;
- a :class:`CalibrationTarget` holds what was measured at one viewpoint: the Lab series and the
  reference chart;
- an :class:`Evaluator` joins them: it fits the colour correction from the simulated chart to
  the real chart (once), and turns materials into corrected-and-measured Lab per length with the
  measurement code real photos go through (:func:`grasspixel.measure.window.image_to_lab`:
  correct each pixel, average, convert). It also hands out the raw window images, which the
  fast calibrator models.

Channel independence (docs/architecture.md, "Where speed comes from"): in an RGB renderer the expected
value of channel k of every pixel depends only on the channel-k scattering colors (y_k, g_k).
:class:`AnalyticSimulator` has that property by construction; the fast calibrator relies on it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color import delta_e00, fit_correction, get_chart
from grasspixel.color.correction import ColorCorrection
from grasspixel.errors import CalibrationError, InputError
from grasspixel.measure.measurement import TIFF_CLIP
from grasspixel.measure.estimators import ESTIMATORS
from grasspixel.measure.window import patch_means
from grasspixel.tables import ChartMeasurement, LabSeries

__all__ = [
    "EPSILON",
    "DELTA_E_STOP",
    "DEFAULT_LENGTHS_MM",
    "YELLOW_CENTER",
    "GREEN_CENTER",
    "HALF_WIDTH",
    "COLOR_LIMITS",
    "SearchBox",
    "paper_search_box",
    "fitness_eq3",
    "CalibrationTarget",
    "Simulator",
    "AnalyticSimulator",
    "MitsubaSimulator",
    "Evaluator",
    "length_key",
]

#: The tiny constant of Eq. 3 (Section 5.1.2).
EPSILON = 1e-7
#: Termination threshold epsilon_dE of Section 5.1.2: dE00 below it at every length of D.
DELTA_E_STOP = 1.0
#: The lengths D of Eq. 3 (Section 4.3): 0 mm (yellow dominates) and 15 mm (green dominates).
DEFAULT_LENGTHS_MM = (0.0, 15.0)
#: Centres and half-width of the GA's search ranges (Section 5.1.2), clipped to COLOR_LIMITS.
YELLOW_CENTER = (1.0, 1.0, 0.0)
GREEN_CENTER = (0.5, 1.0, 0.5)
HALF_WIDTH = 0.5
COLOR_LIMITS = (0.0, 2.0)


def length_key(length_mm: float) -> str:
    """The key of a length in calibration.json (2 decimals).

    Examples
    --------
    >>> length_key(0), length_key(7.5), length_key(15.0)
    ('0.00', '7.50', '15.00')
    """
    return f"{float(length_mm):.2f}"


@dataclass(frozen=True)
class SearchBox:
    """Bounds of the six genes ``(y_r, y_g, y_b, g_r, g_g, g_b)``.

    Examples
    --------
    >>> box = paper_search_box()
    >>> box.low.tolist(), box.high.tolist()
    ([0.5, 0.5, 0.0, 0.0, 0.5, 0.0], [1.5, 1.5, 0.5, 1.0, 1.5, 1.0])
    """

    low: NDArray[np.float64]
    high: NDArray[np.float64]

    def __post_init__(self) -> None:
        low = np.asarray(self.low, dtype=np.float64).reshape(6)
        high = np.asarray(self.high, dtype=np.float64).reshape(6)
        if np.any(high <= low):
            raise InputError(f"search box: every high must exceed its low, got {low.tolist()} / {high.tolist()}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    @property
    def width(self) -> NDArray[np.float64]:
        return self.high - self.low

    def to_unit(self, x: ArrayLike) -> NDArray[np.float64]:
        return (np.asarray(x, dtype=np.float64) - self.low) / self.width

    def from_unit(self, u: ArrayLike) -> NDArray[np.float64]:
        return self.low + np.asarray(u, dtype=np.float64) * self.width

    def clip(self, x: ArrayLike) -> NDArray[np.float64]:
        return np.clip(np.asarray(x, dtype=np.float64), self.low, self.high)

    def as_dict(self) -> dict[str, list[list[float]]]:
        return {
            "yellow": [[float(self.low[i]), float(self.high[i])] for i in range(3)],
            "green": [[float(self.low[i]), float(self.high[i])] for i in range(3, 6)],
        }


def paper_search_box(
    yellow_center: Sequence[float] = YELLOW_CENTER,
    green_center: Sequence[float] = GREEN_CENTER,
    half_width: float = HALF_WIDTH,
    limits: tuple[float, float] = COLOR_LIMITS,
) -> SearchBox:
    """The paper's ranges: yellow (1, 1, 0) +- 0.5, green (0.5, 1, 0.5) +- 0.5, clipped to [0, 2]."""
    center = np.concatenate([np.asarray(yellow_center, float), np.asarray(green_center, float)])
    return SearchBox(np.clip(center - half_width, *limits), np.clip(center + half_width, *limits))


def fitness_eq3(delta_e: ArrayLike, epsilon: float = EPSILON) -> float:
    """Eq. 3: the inverse of the sum of squared dE00 over the lengths D, plus ``epsilon``.

    Parameters
    ----------
    delta_e
        dE00 at each length of D (and, for a joint calibration, of each viewpoint).
    epsilon
        The tiny constant (1e-7 in the paper).

    Returns
    -------
    float
        G(M_Y, M_G), to be maximised.

    References
    ----------
    Paper, Section 4.3, Eq. (3); Section 5.1.2 (eps = 1e-7).

    Examples
    --------
    >>> fitness_eq3([1.0, 2.0])
    0.19999999600000007
    >>> fitness_eq3([0.0, 0.0])
    10000000.0
    """
    values = np.asarray(delta_e, dtype=np.float64)
    return float(1.0 / (np.sum(values**2) + epsilon))


@dataclass(frozen=True)
class CalibrationTarget:
    """What was measured at one viewpoint: the Lab series and the reference chart.

    Parameters
    ----------
    series
        Measured Lab per green length (:class:`grasspixel.tables.LabSeries`).
    chart
        The reference chart of the same viewpoint (linear ACEScg patch means of the 0 mm photo).
    lengths_mm
        The lengths D used by the objective; each must be a measured length.
    """

    series: LabSeries
    chart: ChartMeasurement
    lengths_mm: tuple[float, ...] = DEFAULT_LENGTHS_MM

    def __post_init__(self) -> None:
        lengths = tuple(float(v) for v in self.lengths_mm)
        if not lengths:
            raise InputError("lengths_mm: give at least one calibration length")
        measured = self.series.lengths_mm
        for length in lengths:
            if not np.any(np.isclose(measured, length, atol=1e-6)):
                raise InputError(
                    f"lengths_mm: {length:g} mm is not measured at {self.describe_viewpoint()}; "
                    f"measured lengths: {', '.join(f'{v:g}' for v in measured)}"
                )
        if self.series.key != self.chart.key:
            raise InputError(
                f"chart: the reference chart is of {self.chart.key}, the series of {self.series.key}"
            )
        object.__setattr__(self, "lengths_mm", lengths)

    @property
    def environment(self) -> str:
        return self.series.environment

    @property
    def distance_m(self) -> float:
        return self.series.distance_m

    @property
    def angle_deg(self) -> float:
        return self.series.angle_deg

    def describe_viewpoint(self) -> str:
        return f"{self.series.environment} d={self.series.distance_m:g} m, theta={self.series.angle_deg:g} deg"

    def lab_at(self, length_mm: float) -> NDArray[np.float64]:
        index = int(np.argmin(np.abs(self.series.lengths_mm - float(length_mm))))
        if abs(self.series.lengths_mm[index] - float(length_mm)) > 1e-6:
            raise InputError(f"length {length_mm:g} mm is not measured at {self.describe_viewpoint()}")
        return np.array(self.series.labs[index], dtype=np.float64)

    def labs_at(self, lengths_mm: Sequence[float] | None = None) -> NDArray[np.float64]:
        lengths = self.lengths_mm if lengths_mm is None else lengths_mm
        return np.array([self.lab_at(length) for length in lengths])


class Simulator(Protocol):
    """What an :class:`Evaluator` needs from a renderer of one viewpoint."""

    environment: str
    distance_m: float
    angle_deg: float

    def window_image(self, yellow: Sequence[float], green: Sequence[float], length_mm: float,
                     seed: int | None = None) -> NDArray[np.float32]:
        """Raw linear ACEScg window image of the pixel, (h, w, 3)."""

    def chart_image(self, seed: int | None = None) -> tuple[NDArray[np.float32], NDArray[np.float64]]:
        """Raw chart image and the 24 patch boxes in its coordinates (patch order of the chart)."""

    def describe(self) -> dict:
        """JSON-able settings (for calibration.json)."""


# --------------------------------------------------------------------------------------------------
# The analytic stand-in


def _albedo_reflectance(scattering_color: NDArray[np.float64]) -> NDArray[np.float64]:
    """Diffuse reflectance of a semi-infinite isotropic medium of albedo a = color / 2.

    The two-stream (Kubelka-Munk-like) result R = (1 - s) / (1 + s), s = sqrt(1 - a): strongly
    non-linear near a = 1, as sub-surface scattering is.
    """
    albedo = np.clip(np.asarray(scattering_color, dtype=np.float64) / 2.0, 0.0, 0.9999)
    s = np.sqrt(1.0 - albedo)
    return (1.0 - s) / (1.0 + s)


@dataclass
class AnalyticSimulator:
    """A closed-form grass pixel with the structure of a render, for testing the optimisers.

    The window is ``size_px`` square. Each pixel sees yellow grass, green grass or the dark pin
    in fractions that depend on the green length (the green fraction grows from
    ``green_fraction_range[0]`` at 0 mm to ``[1]`` at 15 mm, in stripes, as the slits do). Its
    channel k is ``illuminant_k * (c_y R(y_k) + c_g R(g_k) + c_b rho_pin + kappa c_y c_g R(y_k)
    R(g_k))`` with R the albedo response of :func:`_albedo_reflectance` (non-linear, monotone),
    kappa an interreflection term, plus a fixed per-pixel noise of the given relative size drawn
    from ``seed`` (common random numbers: the same seed gives the same noise for any materials).
    The chart is the datasheet chart lit by the same illuminant. Channel k depends only on
    (y_k, g_k), as in an RGB renderer.

    Examples
    --------
    >>> sim = AnalyticSimulator()
    >>> img = sim.window_image((1, 1, 0), (0.5, 1, 0.5), 0.0)
    >>> img.shape, bool(img[..., 0].mean() > img[..., 2].mean())
    ((24, 24, 3), True)
    """

    environment: str = "analytic"
    distance_m: float = 1.0
    angle_deg: float = 0.0
    size_px: int = 24
    illuminant_rgb: tuple[float, float, float] = (0.95, 1.0, 0.85)
    green_fraction_range: tuple[float, float] = (0.04, 0.62)
    pin_reflectance: float = 0.04
    interreflection: float = 0.15
    noise_relative: float = 0.05
    seed: int = 0
    renders: int = field(default=0, init=False)

    def _coverage(self, length_mm: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        n = self.size_px
        t = np.clip(float(length_mm) / 15.0, 0.0, 1.5)
        lo, hi = self.green_fraction_range
        # Oblique viewpoints see more of the green blades above the yellow tips.
        view = 1.0 + 0.2 * np.sin(np.radians(self.angle_deg)) - 0.05 * (self.distance_m - 1.0)
        green_mean = np.clip((lo + (hi - lo) * t**1.3) * view, 0.0, 0.95)
        columns = np.arange(n)
        stripes = 0.6 + 0.8 * (0.5 + 0.5 * np.cos(2 * np.pi * columns * 3 / n))  # three slits
        c_g = np.clip(np.broadcast_to(green_mean * stripes, (n, n)), 0.0, 0.97)
        rows = np.linspace(-1, 1, n)[:, None]
        c_b = np.broadcast_to(0.06 + 0.04 * rows**2, (n, n)) * (1.0 - c_g)
        c_y = 1.0 - c_g - c_b
        return c_y, c_g, c_b

    def window_image(self, yellow: Sequence[float], green: Sequence[float], length_mm: float,
                     seed: int | None = None) -> NDArray[np.float32]:
        self.renders += 1
        c_y, c_g, c_b = self._coverage(length_mm)
        ry = _albedo_reflectance(np.asarray(yellow, float))
        rg = _albedo_reflectance(np.asarray(green, float))
        light = np.asarray(self.illuminant_rgb, float)
        value = light * (
            c_y[..., None] * ry
            + c_g[..., None] * rg
            + c_b[..., None] * self.pin_reflectance
            + self.interreflection * (c_y * c_g)[..., None] * ry * rg
        )
        rng = np.random.default_rng([self.seed if seed is None else seed, int(round(length_mm * 100))])
        noise = rng.standard_normal(value.shape)
        return (value * (1.0 + self.noise_relative * noise)).astype(np.float32)

    def chart_image(self, seed: int | None = None) -> tuple[NDArray[np.float32], NDArray[np.float64]]:
        chart = get_chart("spydercheckr24")
        patch_px = 6
        image = np.zeros((chart.rows * patch_px, chart.columns * patch_px, 3), dtype=np.float32)
        boxes = np.zeros((chart.patch_count, 4))
        light = np.asarray(self.illuminant_rgb, float)
        for i, (row, col) in enumerate(chart.grid):
            y0, x0 = int(row) * patch_px, int(col) * patch_px
            image[y0:y0 + patch_px, x0:x0 + patch_px] = chart.reflectance_acescg[i] * light
            boxes[i] = (x0, y0, x0 + patch_px, y0 + patch_px)
        return image, boxes

    def describe(self) -> dict:
        return {"simulator": "analytic", **{k: v for k, v in dataclasses.asdict(self).items() if k != "renders"}}


# --------------------------------------------------------------------------------------------------
# The real simulator


class MitsubaSimulator:
    """Renders one viewpoint through the one measurement, :class:`grasspixel.measure.measurement.ViewpointMeasurement`.

    The calibrator's candidates are measured exactly as ``grasspixel sweep`` and the sweep step of
    ``grasspixel run`` measure (same renders, chart, correction and estimator), at a fixed spp per
    viewpoint (no top-up: the Lab must be a smooth function of the colours, with common random
    numbers). Every render goes through the render cache and one :class:`grasspixel.render.Renderer`,
    which writes a candidate's colours into the loaded scene (``mi.traverse``) instead of loading it
    again.

    Parameters
    ----------
    environment
        An environment name or path (``"iso3664"``, ``"classroom"``, ``"park"``, an HDRI) or an
        :class:`grasspixel.scene.Environment`.
    distance_m, angle_deg
        The viewpoint (camera height 1.7 m unless ``height_m`` is given).
    settings
        A :class:`~grasspixel.measure.measurement.MeasurementSettings`; None: built from its fields
        among ``options`` (:func:`~grasspixel.measure.measurement.split_settings`): ``spp``
        (samples per pixel of the pixel window; None: pilot renders for ``quality``'s noise target,
        :meth:`~grasspixel.measure.measurement.ViewpointMeasurement.window_spp`), ``quality``
        (preset name used when ``spp`` is None), ``seed`` (fixed across candidates: common random
        numbers), ``max_depth`` (None: the quality's, else the materials' own), ``chart``, ...
        Giving both is an error.
    design, materials
        Scene inputs; ``materials`` is the template whose scattering colors are replaced.
    cache
        A :class:`grasspixel.render.cache.RenderCache` (default: one in the default folder).
    environment_name
        Name written into tables (default: the environment's own name).
    chart_spp
        Samples per pixel of the whole-chart image of :meth:`chart_image` (the synthetic reference's
        photo); None: the measurement's chart rule (:func:`grasspixel.render.quality.chart_spp`).
    **options
        The settings' fields (see ``settings``), else ``build_scene`` options (``camera``,
        ``pixel_top_height_m``: an environment given by name is made for that pixel height).
    """

    def __init__(self, environment: Any, distance_m: float, angle_deg: float, *, settings: Any = None,
                 design: Any = None, materials: Any = None, height_m: float | None = None, cache: Any = None,
                 environment_name: str | None = None, chart_spp: int | None = None, **options: Any) -> None:
        from grasspixel import scene as scene_stage
        from grasspixel.measure.measurement import ViewpointMeasurement, split_settings
        from grasspixel.render.cache import RenderCache

        settings, scene_options = split_settings(settings, options)
        scene_options = {key: value for key, value in scene_options.items() if value is not None}
        if isinstance(environment, str):  # the booth's lamps hang above the pixel top, wherever it stands
            environment = scene_stage.environment_from_name(
                environment, **{k: float(v) for k, v in scene_options.items() if k == "pixel_top_height_m"})
        self.environment = environment_name or str(getattr(environment, "name", "environment"))
        self._environment = environment
        self.distance_m = float(distance_m)
        self.angle_deg = float(angle_deg)
        viewpoint_kwargs = {} if height_m is None else {"height_m": float(height_m)}
        self.viewpoint = scene_stage.Viewpoint(self.distance_m, self.angle_deg, **viewpoint_kwargs)
        self.settings = settings
        self.quality = settings.quality
        self.seed = int(settings.seed)
        self.chart = settings.chart
        self.camera = scene_options.get("camera")
        self.cache = cache if cache is not None else RenderCache()
        self.measurement = ViewpointMeasurement(
            environment, self.viewpoint, settings, design=design, materials=materials, cache=self.cache,
            **scene_options)
        self.design = self.measurement.design
        self.materials = self.measurement.materials
        self._chart_spp = None if chart_spp is None else int(chart_spp)
        self._twins: dict[int, Any] = {}

    @property
    def renderer(self) -> Any:
        return self.measurement.renderer

    @property
    def max_depth(self) -> int:
        return self.settings.depth_for(self.measurement.scene(0.0))

    @property
    def renders(self) -> int:
        """Renders actually traced (cache misses)."""
        return int(self.cache.stats.misses)

    @property
    def render_seconds(self) -> float:
        return float(self.measurement.render_seconds)

    def materials_with(self, yellow: Sequence[float], green: Sequence[float]) -> Any:
        """The simulator's materials with these scattering colours (a candidate of the calibration)."""
        return dataclasses.replace(self.materials, yellow_scattering_color=tuple(float(v) for v in yellow),
                                   green_scattering_color=tuple(float(v) for v in green))

    def _for_seed(self, seed: int | None) -> Any:
        """The measurement at another seed (the synthetic reference's), sharing renderer and cache."""
        from grasspixel.measure.measurement import ViewpointMeasurement

        if seed is None or int(seed) == self.seed:
            return self.measurement
        if int(seed) not in self._twins:
            base = self.measurement
            self._twins[int(seed)] = ViewpointMeasurement(
                base.environment, base.viewpoint, self.settings.with_seed(int(seed)), design=base.design,
                materials=base.materials, renderer=base.renderer, cache=self.cache, **base.scene_options)
        return self._twins[int(seed)]

    def release(self) -> None:
        """Drop the loaded Mitsuba scenes: a run over many viewpoints keeps memory bounded."""
        self.measurement.release()
        for twin in self._twins.values():
            twin.release()

    def window_px(self) -> tuple[int, int, int, int]:
        """The measured window (independent of length and materials)."""
        return self.measurement.window_px()

    @property
    def spp(self) -> int:
        """Samples per pixel of the pixel window (all its parts together)."""
        return int(self.measurement.window_spp()[0])

    def window_image(self, yellow: Sequence[float], green: Sequence[float], length_mm: float,
                     seed: int | None = None) -> NDArray[np.float32]:
        """The measured window image: the mean of the measurement's independent renders (float64,
        averaged as :func:`grasspixel.measure.estimators.corrected_window_lab` averages them, so that
        :meth:`Evaluator.measure` of it is :meth:`window_lab` to the last digit)."""
        parts = self._for_seed(seed).window_parts(length_mm, self.materials_with(yellow, green))
        return np.stack([np.asarray(p, dtype=np.float64) for p in parts]).mean(axis=0)

    def window_lab(self, yellow: Sequence[float], green: Sequence[float], length_mm: float,
                   target_chart_rgb: ArrayLike | None = None) -> NDArray[np.float64]:
        """Lab of a candidate, measured as ``grasspixel sweep`` measures (no top-up)."""
        return self.measurement.measure_length(length_mm, self.materials_with(yellow, green), target_chart_rgb).lab

    def chart_correction(self, target_chart_rgb: ArrayLike, method: str | None = None) -> ColorCorrection:
        """The measurement's correction of its rendered chart to ``target_chart_rgb``."""
        if method is not None and method != self.settings.correction_method:
            raise InputError(f"correction_method: {method!r} differs from the measurement's "
                             f"{self.settings.correction_method!r}")
        return self.measurement.corrections(target_chart_rgb)[0]

    def chart_rgb(self) -> NDArray[np.float64]:
        """The rendered chart's patch means (linear ACEScg) of the measurement."""
        return self.measurement.chart().rgb

    def chart_image(self, seed: int | None = None) -> tuple[NDArray[np.float32], NDArray[np.float64]]:
        """A render of the chart window with only the patches' measured inner parts rendered (zero
        elsewhere), and the patch boxes in its coordinates."""
        from grasspixel.render.quality import chart_spp

        measurement = self._for_seed(seed)
        scene = measurement.chart_scene
        boxes = np.asarray(scene.chart_patch_boxes_px, dtype=np.float64).reshape(-1, 4)
        window = tuple(int(v) for v in scene.chart_window_px)
        spp = self._chart_spp if self._chart_spp is not None else chart_spp(self.spp, self.window_px(), boxes)
        # chart_spp is the spp of the patches' measured inner parts: only they are rendered (the
        # whole window at that spp once asked Mitsuba for 2.4e9 samples and crashed it)
        image = measurement.chart_image(spp, patches_only=True)
        local = boxes - np.array([window[0], window[1], window[0], window[1]], dtype=np.float64)
        return image, local

    def describe(self) -> dict:
        env = self._environment.describe() if hasattr(self._environment, "describe") else str(self._environment)
        return {
            "simulator": "mitsuba",
            "environment": env,
            "viewpoint": {"distance_m": self.distance_m, "angle_deg": self.angle_deg,
                          "height_m": float(getattr(self.viewpoint, "height_m", 1.7))},
            "window_px": list(self.window_px()),
            "spp": self.spp,
            "quality": self.quality.name,
            "seed": self.seed,
            "max_depth": self.max_depth,
            "chart": self.chart,
            "measurement": self.settings.as_dict(),
            "cache_dir": str(self.cache.directory),
        }


# --------------------------------------------------------------------------------------------------
# The evaluator


def _chart_in_order(chart: ChartMeasurement, chart_name: str) -> NDArray[np.float64]:
    """The reference chart's RGB in the patch order of the named chart."""
    reference = get_chart(chart_name)
    index = {p: i for i, p in enumerate(chart.patch_ids)}
    missing = [p for p in reference.patch_ids if p not in index]
    if missing:
        raise InputError(
            f"chart: the reference chart of {chart.key} lacks patch(es) {', '.join(missing)} of "
            f"{chart_name}; all {reference.patch_count} are needed"
        )
    return np.array([chart.rgb[index[p]] for p in reference.patch_ids])


class Evaluator:
    """Materials in, corrected-and-measured Lab per length out, for one viewpoint (Fig. 5-a).

    The colour correction is fitted once, from the simulated chart's patch means to the real
    chart of the target (the paper corrects renders to the real chart, Section 4.2), and then
    applied per pixel to every window before averaging and converting to Lab.

    Parameters
    ----------
    simulator
        Renders the viewpoint (see :class:`Simulator`).
    target
        The measurements of the same viewpoint.
    correction_method
        One of :data:`grasspixel.color.CORRECTION_METHODS` (``"plantcv"``: the paper's), or None
        to measure uncorrected renders.
    chart_name
        Chart whose patch order the simulator's boxes follow.
    patch_inset
        Fraction trimmed from each side of a patch box before averaging.
    white_level
        Pixels are clipped to [0, white_level] before measuring (1.0: the 16-bit TIFF range of
        the paper's renders and photos); None measures the float image as it is.

    Examples
    --------
    >>> from grasspixel.calibrate.twin import make_twin_target
    >>> sim = AnalyticSimulator()
    >>> target = make_twin_target(sim, (1.0, 0.9, 0.1), (0.4, 0.9, 0.3), [0.0, 7.5, 15.0], seed=0)
    >>> ev = Evaluator(AnalyticSimulator(), target)
    >>> [round(float(v), 2) for v in ev.delta_e((1.0, 0.9, 0.1), (0.4, 0.9, 0.3))]
    [0.0, 0.0]
    """

    def __init__(self, simulator: Simulator, target: CalibrationTarget, correction_method: str | None = "plantcv",
                 chart_name: str = "spydercheckr24", patch_inset: float = 0.25,
                 white_level: float | None = TIFF_CLIP) -> None:
        self.simulator = simulator
        self.white_level = None if white_level is None else float(white_level)
        self.target = target
        self.correction_method = correction_method
        self.chart_name = chart_name
        self.patch_inset = patch_inset
        self._correction: ColorCorrection | None = None
        self._correction_ready = False
        self._seen: set[tuple] = set()
        self.requests = 0
        self.history: list[dict] = []  # one entry per distinct render: materials, length, Lab, dE00

    @property
    def reference_chart_rgb(self) -> NDArray[np.float64]:
        """The target's (real) chart means in the patch order of the evaluator's chart."""
        return _chart_in_order(self.target.chart, self.chart_name)

    @property
    def correction(self) -> ColorCorrection | None:
        """The correction from the simulated chart to the real chart (fitted on first use)."""
        if not self._correction_ready:
            own = getattr(self.simulator, "chart_correction", None)
            if self.correction_method is not None and callable(own):
                # the simulator measures as grasspixel sweep does: its chart, its correction
                self._correction = own(self.reference_chart_rgb, self.correction_method)
            elif self.correction_method is not None:
                image, boxes = self.simulator.chart_image()
                rendered = patch_means(self.develop(image), boxes, inset=self.patch_inset)
                real = self.reference_chart_rgb
                self._correction = fit_correction(rendered, real, method=self.correction_method)
            self._correction_ready = True
        return self._correction

    @property
    def renders(self) -> int:
        """Distinct window renders asked for (the cost with a cold cache)."""
        return len(self._seen)

    def image(self, yellow: Sequence[float], green: Sequence[float], length_mm: float) -> NDArray[np.float32]:
        """The raw window image at the calibration seed (counted once per distinct request)."""
        self._count(yellow, green, length_mm)
        return self.simulator.window_image(yellow, green, length_mm)

    def _count(self, yellow: Sequence[float], green: Sequence[float], length_mm: float) -> None:
        key = (tuple(round(float(v), 12) for v in yellow), tuple(round(float(v), 12) for v in green),
               round(float(length_mm), 6))
        self.requests += 1
        self._seen.add(key)

    def develop(self, image: ArrayLike) -> NDArray[np.float64]:
        """The render as the paper measured it: clipped to [0, ``white_level``].

        The paper's renders were 16-bit TIFFs (Section 5.1.2), as were the developed photos
        (Section 5.1.1), so every pixel was clipped to [0, 1] before PlantCV's correction. That
        matters: the smooth yellow grass mirrors the lamps (pixels of 10 and more), and the
        correction's cubic terms would turn an unclipped highlight into a mean dominated by a
        few pixels.
        """
        array = np.asarray(image, dtype=np.float64)
        if self.white_level is None:
            return array
        return np.clip(array, 0.0, self.white_level)

    def measure(self, image: ArrayLike) -> NDArray[np.float64]:
        """Lab of a window image by the paper's tiff estimator (clip to ``white_level``, correct each
        pixel, average, convert): the one measurement's, :data:`grasspixel.measure.estimators.ESTIMATORS`."""
        return ESTIMATORS["tiff"].window_lab([image], self.correction, self.white_level)

    def labs(self, yellow: Sequence[float], green: Sequence[float],
             lengths_mm: Sequence[float] | None = None) -> NDArray[np.float64]:
        """Corrected-and-measured Lab at each length, shape (n, 3)."""
        lengths = self.target.lengths_mm if lengths_mm is None else tuple(lengths_mm)
        own = getattr(self.simulator, "window_lab", None)
        if callable(own) and self.correction_method is not None:
            # one measurement: the simulator's, the same as grasspixel sweep's at these settings
            real = self.reference_chart_rgb
            rows = []
            for length in lengths:
                self._count(yellow, green, length)
                rows.append(own(yellow, green, length, real))
            return np.array(rows)
        return np.array([self.measure(self.image(yellow, green, length)) for length in lengths])

    def delta_e(self, yellow: Sequence[float], green: Sequence[float],
                lengths_mm: Sequence[float] | None = None) -> NDArray[np.float64]:
        """dE00 between the measured and the simulated Lab at each length."""
        lengths = self.target.lengths_mm if lengths_mm is None else tuple(lengths_mm)
        labs = self.labs(yellow, green, lengths)
        return np.atleast_1d(delta_e00(self.target.labs_at(lengths), labs))

    def check_reachable_inputs(self) -> None:
        """Raise when the correction cannot be fitted (a degenerate chart)."""
        correction = self.correction
        if correction is not None and not np.all(np.isfinite(np.asarray(correction.coefficients, float))):
            raise CalibrationError(
                f"chart: the colour correction for {self.target.describe_viewpoint()} is not finite; "
                "check the reference chart values"
            )


def make_evaluator_factory(**simulator_options: Any) -> Callable[[CalibrationTarget], Evaluator]:
    """A function making a :class:`MitsubaSimulator`-backed :class:`Evaluator` per target.

    ``environment`` (an Environment object or name) overrides the target's environment name as
    what is rendered; ``correction_method`` goes to the evaluator; everything else to
    :class:`MitsubaSimulator`.
    """
    correction_method = simulator_options.pop("correction_method", "plantcv")

    environment = simulator_options.pop("environment", None)

    def factory(target: CalibrationTarget) -> Evaluator:
        simulator = MitsubaSimulator(target.environment if environment is None else environment,
                                     target.distance_m, target.angle_deg, environment_name=target.environment,
                                     **simulator_options)
        return Evaluator(simulator, target, correction_method=correction_method, chart_name=simulator.chart)

    return factory
