"""Synthetic twin measurements: a target made by the simulator, then "photographed".

To test a calibrator on a target whose answer is known, the pixel is rendered with *hidden*
materials and the result is perturbed as a real camera would perturb it (Section 5.1.1: a gray
card fixes the exposure, the raw developer fixes a white balance, the sensor adds noise):

1. exposure gain ``exposure_gain`` and white-balance gains ``white_balance_gains`` (R, G, B),
   multiplied on the window image **and** on the chart image (they are in the same photo);
2. sensor noise: per pixel, Gaussian with standard deviation
   ``sqrt((noise_relative * v)^2 + noise_floor^2)`` for a pixel value v (shot noise is
   proportional to sqrt(v) in electrons; at the levels of a developed photo a relative term and a
   read-noise floor describe it), drawn from the twin's own seed; then the developed photo is
   clipped to [0, ``white_level``] (1.0: a 16-bit TIFF, as the paper's photos were);
3. measured exactly like real photos: the chart's patch means become the reference chart table
   (the chart of the 0 mm photo), and each window's mean, corrected to that same chart (the
   identity here: all photos of a twin share one chart), becomes the Lab table.

The twin renders with its own seed (by default the calibration seed + 1000), so its noise is
independent of the calibrator's renders, as a real photo's is.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.calibrate.objective import DEFAULT_LENGTHS_MM, CalibrationTarget, MitsubaSimulator, Simulator
from grasspixel.color import get_chart
from grasspixel.errors import InputError
from grasspixel.measure.measurement import DEFAULT_LENGTHS_MM as SWEEP_LENGTHS_MM, TIFF_CLIP
from grasspixel.measure.window import image_to_lab, patch_means
from grasspixel.tables import ChartMeasurement, LabSeries

__all__ = [
    "CameraPerturbation",
    "NO_PERTURBATION",
    "TYPICAL_CAMERA",
    "perturb_image",
    "make_twin_target",
    "make_twin_reference",
    "TWIN_SEED_OFFSET",
]

#: The twin's renders use the calibration seed plus this offset (independent noise).
TWIN_SEED_OFFSET = 1000


@dataclass(frozen=True)
class CameraPerturbation:
    """What a camera does to the light of a scene (see the module docstring).

    Examples
    --------
    >>> p = CameraPerturbation(exposure_gain=2.0, white_balance_gains=(1.0, 1.0, 0.5))
    >>> img = np.full((2, 2, 3), 0.25, dtype=np.float32)
    >>> perturb_image(img, p, np.random.default_rng(0))[0, 0].tolist()
    [0.5, 0.5, 0.25]
    """

    exposure_gain: float = 1.0
    white_balance_gains: tuple[float, float, float] = (1.0, 1.0, 1.0)
    noise_relative: float = 0.0
    noise_floor: float = 0.0
    white_level: float | None = TIFF_CLIP

    def __post_init__(self) -> None:
        gains = tuple(float(v) for v in self.white_balance_gains)
        if len(gains) != 3 or min(gains) <= 0 or self.exposure_gain <= 0:
            raise InputError(
                f"perturbation: exposure_gain {self.exposure_gain} and white_balance_gains {gains} must be > 0"
            )
        if self.noise_relative < 0 or self.noise_floor < 0:
            raise InputError("perturbation: noise_relative and noise_floor must be >= 0")
        object.__setattr__(self, "white_balance_gains", gains)

    @property
    def gains(self) -> NDArray[np.float64]:
        return float(self.exposure_gain) * np.asarray(self.white_balance_gains, dtype=np.float64)


NO_PERTURBATION = CameraPerturbation()
#: A plausible camera: exposed 10 % under the renderer's scale (a gray-card exposure keeps the
#: chart's white patch below saturation), a warm white balance, 2 % relative noise.
TYPICAL_CAMERA = CameraPerturbation(exposure_gain=0.9, white_balance_gains=(1.06, 1.0, 0.9),
                                    noise_relative=0.02, noise_floor=0.001)


def perturb_image(image: NDArray, perturbation: CameraPerturbation, rng: np.random.Generator) -> NDArray[np.float32]:
    """Apply the gains and the sensor noise of ``perturbation`` to a linear image."""
    value = np.asarray(image, dtype=np.float64) * perturbation.gains
    if perturbation.noise_relative > 0 or perturbation.noise_floor > 0:
        sigma = np.sqrt((perturbation.noise_relative * value) ** 2 + perturbation.noise_floor**2)
        value = value + sigma * rng.standard_normal(value.shape)
    if perturbation.white_level is not None:
        value = np.clip(value, 0.0, perturbation.white_level)
    return value.astype(np.float32)


def make_twin_target(
    simulator: Simulator,
    hidden_yellow: Sequence[float],
    hidden_green: Sequence[float],
    lengths_mm: Sequence[float],
    perturbation: CameraPerturbation = NO_PERTURBATION,
    seed: int | None = None,
    calibration_lengths_mm: Sequence[float] = DEFAULT_LENGTHS_MM,
    chart_name: str = "spydercheckr24",
    patch_inset: float = 0.25,
) -> CalibrationTarget:
    """A :class:`CalibrationTarget` measured from ``simulator`` with hidden materials.

    Parameters
    ----------
    simulator
        Renders the viewpoint (its seed is the calibration's; the twin uses ``seed``).
    hidden_yellow, hidden_green
        The materials the calibrator must find.
    lengths_mm
        Lengths of the Lab series (the paper's 21: 0 to 15 mm every 0.75 mm).
    perturbation
        The camera (:class:`CameraPerturbation`).
    seed
        Render seed of the twin (default: the simulator's seed + :data:`TWIN_SEED_OFFSET`); also
        seeds the sensor noise.
    calibration_lengths_mm
        D of the returned target.

    Returns
    -------
    CalibrationTarget
    """
    base_seed = int(getattr(simulator, "seed", 0))
    twin_seed = base_seed + TWIN_SEED_OFFSET if seed is None else int(seed)
    rng = np.random.default_rng([twin_seed, 7])
    chart = get_chart(chart_name)
    chart_image, boxes = simulator.chart_image(seed=twin_seed)
    photo_chart = perturb_image(chart_image, perturbation, rng)
    chart_rgb = patch_means(photo_chart, boxes, inset=patch_inset)
    labs = []
    for length in lengths_mm:
        window = simulator.window_image(hidden_yellow, hidden_green, float(length), seed=twin_seed)
        photo = perturb_image(window, perturbation, rng)
        # Real photos are corrected to the chart of their own 0 mm photo: one chart per twin, so
        # that correction is the identity and the window is measured as it is.
        labs.append(image_to_lab(photo, None, None))
    series = LabSeries(simulator.environment, simulator.distance_m, simulator.angle_deg,
                       np.asarray(lengths_mm, dtype=np.float64), np.array(labs))
    measurement = ChartMeasurement(simulator.environment, simulator.distance_m, simulator.angle_deg,
                                   tuple(chart.patch_ids), chart_rgb)
    lengths = tuple(float(v) for v in calibration_lengths_mm if np.any(np.isclose(series.lengths_mm, v)))
    return CalibrationTarget(series, measurement, lengths or (float(series.lengths_mm[0]),))


def make_twin_reference(
    environment: str | Any,
    viewpoints: Sequence[Any],
    hidden_yellow: Sequence[float],
    hidden_green: Sequence[float],
    lengths_mm: Sequence[float] | None = None,
    perturbation: CameraPerturbation = TYPICAL_CAMERA,
    seed: int = TWIN_SEED_OFFSET,
    **simulator_options: Any,
) -> tuple[list[LabSeries], list[ChartMeasurement]]:
    """Synthetic real measurements of several viewpoints, rendered with hidden materials.

    Parameters
    ----------
    environment
        Environment name or path, or an Environment object.
    viewpoints
        ``(distance_m, angle_deg)`` pairs or :class:`grasspixel.scene.Viewpoint` objects (whose
        ``height_m`` is the camera height).
    hidden_yellow, hidden_green
        Hidden scattering colors.
    lengths_mm
        Lengths of each series (default the paper's 21: 0 to 15 mm every 0.75 mm).
    perturbation
        The camera; :data:`TYPICAL_CAMERA` by default.
    seed
        Render and noise seed of the twin (keep it away from the calibration's seed).
    **simulator_options
        How to render, passed to :class:`grasspixel.calibrate.objective.MitsubaSimulator` (``spp``,
        ``quality``, ``max_depth``, ``design``, ``materials``, ``camera``, ``chart``, ``cache``,
        ``environment_name``, ``chart_spp``, ``pixel_top_height_m``, or ``settings``, a
        MeasurementSettings whose seed is replaced by ``seed``, ...; not its seed, which is ``seed``,
        nor the height, which comes with the viewpoint).

    Returns
    -------
    (list of LabSeries, list of ChartMeasurement)
        Exactly what :func:`grasspixel.tables.read_lab_table` and
        :func:`grasspixel.tables.read_chart_table` return for real files: write them with
        ``write_lab_table`` / ``write_chart_table``.
    """
    for name in ("seed", "height_m"):
        if name in simulator_options:
            raise InputError(f"{name}: not a rendering option of make_twin_reference (the twin's seed is "
                             "`seed`; the camera height comes with each viewpoint)")
    if lengths_mm is None:
        lengths_mm = SWEEP_LENGTHS_MM
    series_list, charts = [], []
    for viewpoint in viewpoints:
        if hasattr(viewpoint, "distance_m"):
            distance, angle = float(viewpoint.distance_m), float(viewpoint.angle_deg)
            height = float(getattr(viewpoint, "height_m", 1.7))
        else:
            distance, angle = (float(v) for v in viewpoint)
            height = None
        options = dict(simulator_options)
        if options.get("settings") is not None:  # a MeasurementSettings: the twin renders at its own seed
            options["settings"] = options["settings"].with_seed(int(seed))
        else:
            options["seed"] = int(seed)
        simulator = MitsubaSimulator(environment, distance, angle, height_m=height, **options)
        target = make_twin_target(simulator, hidden_yellow, hidden_green, lengths_mm, perturbation,
                                  seed=int(seed), chart_name=simulator.chart)
        series_list.append(target.series)
        charts.append(target.chart)
    return series_list, charts


def describe_perturbation(perturbation: CameraPerturbation) -> dict:
    """JSON-able description of a perturbation."""
    data = asdict(perturbation)
    data["white_balance_gains"] = list(data["white_balance_gains"])
    return data
