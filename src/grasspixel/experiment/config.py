"""Experiment files (TOML): one documented schema, validated before anything renders.

An experiment file describes the paper's whole Section 5 for any room and any pixel: design
overrides, environments, viewpoints, lengths, quality, optional measurements (real or synthetic),
calibration, mapping and the output directory. Every key is checked: an unknown key is an error, not
ignored, and each message names the key, the value and what is allowed. The reference of every key
is in ``docs/experiment.md``; :data:`SCHEMA` is the single source of truth for both.

Example
-------
::

    [experiment]
    name = "iso-booth"
    output = "results/iso-booth"

    [[environments]]
    preset = "iso3664"

    [viewpoints]
    distances_m = [1.0, 2.0, 3.0]
    angles_deg = [0, 30, 60, 90]

    [lengths]
    start_mm = 0.0
    stop_mm = 15.0
    step_mm = 0.75

    [measurements]
    lab = "lab.csv"        # paths relative to the experiment file
    chart = "chart.csv"
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from grasspixel.errors import ConfigError
from grasspixel.fileio import read_toml
from grasspixel.measure.measurement import setting_default
from grasspixel.validation import RULES, check_levels, check_quantity, read_lengths_mm
from grasspixel.scene.camera import Camera, Viewpoint, read_viewpoint
from grasspixel.scene.lighting import ROOMS
from grasspixel.scene.materials import MATERIAL_MODELS
from grasspixel.validation import check_keys, fail, number, string


__all__ = [
    "EnvironmentSpec",
    "AudienceSpec",
    "SyntheticReferenceSpec",
    "UncertaintySpec",
    "ExperimentConfig",
    "DEFAULT_PIXEL_TOP_HEIGHT_M",
    "load_experiment",
    "parse_experiment",
    "ENVIRONMENT_PRESETS",
    "SCHEMA",
]

#: The rooms an experiment's ``[[environments]] preset`` may name (from the one registry of rooms).
ENVIRONMENT_PRESETS = tuple(name for name, room in ROOMS.items() if room.preset)
CALIBRATION_METHODS = ("fast", "ga")
CALIBRATION_MODES = ("per-viewpoint", "joint")
QUALITY_PRESETS = ("draft", "default", "final")
CHARTS = ("spydercheckr24", "colorchecker-classic")
#: Kinds of synthetic reference: the twin's own RGB renders, or simulated spectral photographs.
REFERENCE_KINDS = ("rgb", "spectral")


def _scene_default_pixel_top_height_m() -> float:
    import inspect

    from grasspixel.scene import build_scene

    return float(inspect.signature(build_scene).parameters["pixel_top_height_m"].default)


#: The pixel's foundation top above the floor when ``[viewpoints] pixel_top_height_m`` is absent:
#: the scene's own default (0.30 m, the paper's 300 mm frame standing on the floor).
DEFAULT_PIXEL_TOP_HEIGHT_M = _scene_default_pixel_top_height_m()


# --------------------------------------------------------------------------- value checkers


def _integer(key: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise fail(key, value, f"an integer >= {low}")
    return int(value)


def _quantity_list(quantity: str, key: str, value: Any) -> tuple[float, ...]:
    """A non-empty list without duplicates, each entry obeying the rule of ``quantity``."""
    if not isinstance(value, list) or not value:
        raise fail(key, value, f"a non-empty list of numbers, each {RULES[quantity].allowed()}")
    numbers = tuple(check_quantity(quantity, f"{key}[{i}]", v, ConfigError) for i, v in enumerate(value))
    if len(set(numbers)) != len(numbers):
        raise fail(key, value, "a list without duplicates")
    return numbers


def _boolean(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise fail(key, value, "true or false")
    return value


def _number_list(key: str, value: Any, low: float | None = None, high: float | None = None,
                 low_open: bool = False, length: int | None = None) -> tuple[float, ...]:
    if not isinstance(value, list) or not value:
        raise fail(key, value, "a non-empty list of numbers")
    if length is not None and len(value) != length:
        raise fail(key, value, f"a list of {length} numbers")
    numbers = tuple(number(f"{key}[{i}]", v, low, high, low_open) for i, v in enumerate(value))
    if length is None and len(set(numbers)) != len(numbers):
        raise fail(key, value, "a list without duplicates")
    return numbers


#: Every section and key of an experiment file with its meaning (rendered into docs/experiment.md).
SCHEMA: dict[str, dict[str, str]] = {
    "experiment": {
        "name": "run name (string; default: the file's stem)",
        "output": "results directory, relative to the experiment file (default: results/<name>)",
        "chart": "chart beside the pixel: spydercheckr24 (default) or colorchecker-classic",
    },
    "materials": {
        "model": "subsurface (default: Table 2's sub-surface scattering under a glossy coat), refractive (the same medium behind a refracting surface; slower, noisier) or thin (surfaces only, cheaper)",
        "scattering_radius_mm": "mean free path inside both grasses (default 0.1, Table 2)",
    },
    "design": {"*": "any field of grasspixel.pixel.GrassPixelDesign, e.g. foundation_width_mm = 33.5"},
    "environments": {
        "preset": "one of iso3664, classroom, park",
        "hdri": "path of an equirectangular EXR/HDR (instead of preset)",
        "rotation_deg": "HDRI rotation about the vertical axis (default 0)",
        "scale": "HDRI radiance scale (default 1)",
        "name": "label used in tables (default: the preset or the HDRI file stem)",
    },
    "viewpoints": {
        "distances_m": "horizontal camera distances d (m, > 0 and <= 100); required",
        "angles_deg": "camera azimuths theta (deg, -360 to 360, 0 = across the slits, 90 = along them); required",
        "camera_height_m": "camera height (default 1.7)",
        "pixel_top_height_m": "height of the pixel's foundation top above the floor (m, 0 to 2 and below "
                              "camera_height_m; default 0.30: the 300 mm frame standing on the floor; a table "
                              "makes every view flatter)",
    },
    "lengths": {
        "start_mm": "shortest green-grass length (default 0)",
        "stop_mm": "longest green-grass length (default 15)",
        "step_mm": "step (default 0.75); it must divide stop_mm - start_mm (0:15:0.7 is an error, not a sweep ending at 14.7)",
    },
    "quality": {
        "preset": "draft, default or final (noise targets of the renderer)",
        "spp": "samples per pixel (overrides preset)",
        "seed": "random seed of the renders (default 0)",
    },
    "render": {
        "engine": "the render engine of the twin: mitsuba (default) or cycles (Blender Cycles, random-walk "
                  "sub-surface scattering as the paper's Redshift); grasspixel.render.service.ENGINES",
        "subsurface_reading": "cycles only: which Principled BSDF input takes the paper's scattering colour in the "
                              "sub-surface model, a name of grasspixel.render.cycles.SUBSURFACE_READINGS (default: "
                              "the engine's, subsurface_color; docs/cycles.md)",
    },
    "measurement": {
        "estimator": "how a rendered window becomes one Lab: jackknife (the tiff measurement with its 1 / spp drift "
                     "removed), tiff (clipped pixel means, as a 16-bit TIFF), adaptive (the converged render's "
                     "measurement pixel by pixel), unbiased or per-pixel (docs/rendering.md); default: "
                     "grasspixel.measure.measurement.MeasurementSettings's",
        "crop": "the measured window of renders and (synthetic) photographs alike: pixel (the largest centred "
                "square inside the pixel as it is seen with its grass, the paper's square about its centre), top "
                "(the same inside the projected foundation top), bbox or seen (the bounding boxes of the top and "
                "of the pixel as seen); default: MeasurementSettings's (grasspixel.measure.crop.CROP_METHODS)",
        "crop_size": "fraction in [0.1, 1] of the square's side (default 1: the largest square)",
    },
    "measurements": {
        "lab": "Lab table CSV of the reference measurements (relative path)",
        "chart": "reference chart table CSV (linear ACEScg chart means of the 0 mm photos)",
    },
    "synthetic_reference": {
        "kind": "spectral (simulated photographs: spectral transport, LED and chart spectra, a camera's sensitivities, noise and raw development; grasspixel.reference) or rgb (default: the twin's own renders with hidden colours and gains)",
        "spp": "spectral: samples per pixel of the photographed pixel windows (default 32)",
        "design_seed_offset": "spectral: the photographed pixel's blade-placement seed is the design's + this (default 1: another pixel; 0: the twin's own blades)",
        "sensor_noise": "spectral: draw shot and read noise (default true)",
        "yellow": "rgb: hidden yellow scattering color [r, g, b] of the simulated reference",
        "green": "rgb: hidden green scattering color [r, g, b]",
        "exposure": "rgb: camera exposure gain applied to image and chart (default 1)",
        "white_balance": "rgb: per-channel gains [r, g, b] (default [1, 1, 1])",
        "noise": "rgb: relative sensor noise per pixel (default 0.01)",
        "seed": "seed of the reference renders (default 12345)",
    },
    "calibration": {
        "method": "fast (default) or ga (the paper's genetic algorithm)",
        "mode": "per-viewpoint (the paper) or joint (one material pair for all viewpoints)",
        "lengths_mm": "calibration lengths D (default [start_mm, stop_mm])",
        "holdout": "viewpoints [[d, theta], ...] left out of a joint fit and predicted",
    },
    "mapping": {
        "levels": "number of color-scale levels N, from 2 to the number of lengths (default 5)",
        "tolerance": "dE00 tolerance (default 3.0, CGATS)",
    },
    "uncertainty": {
        "parameters": "names of grasspixel.uncertainty.PARAMETERS to vary (default: every one of the twin that "
                      "applies at a viewpoint, and of the spectral reference when calibrate; docs/uncertainty.md)",
        "ranges": "a table: parameter = [low, high] (continuous) or [level, ...] (discrete), overriding the "
                  "registry's plausible range; low = high (or one level) holds it there",
        "morris_trajectories": "Morris trajectories r, >= 2 (default 10; the screening costs r (k + 1) sweeps)",
        "morris_levels": "Morris grid levels, even, >= 2 (default 4)",
        "sobol_base_samples": "Saltelli base sample N, a power of 2 >= 4 (default 64; Sobol costs N (k + 2) sweeps)",
        "sobol_parameters": "at most this many parameters go on to Sobol (default 4; 0: screening only)",
        "screening_share": "a parameter goes on to Sobol when its mu* reaches this share of an output's largest "
                           "(default 0.1)",
        "seed": "seed of the samples (default 0)",
        "calibrate": "true: every simulation photographs the spectral reference, calibrates the twin to it and sweeps "
                     "the calibrated twin, as a run does (needs [synthetic_reference] kind = \"spectral\"); false: "
                     "sweeps of the uncalibrated twin (default: true exactly when a reference-stage parameter is "
                     "studied; docs/uncertainty.md)",
        "bands": "a sensitivity study's bands.csv (grasspixel sensitivity): a run carries each chosen length's band "
                 "into mapping.csv and the report (the study needs this file's [mapping] levels)",
    },
    "display": {
        "distances_m": "seat distances from the pixel's axis (m, > 0 and <= 100); with angles_deg and eye_heights_m a "
                       "grid of seats, every combination (instead of seats)",
        "angles_deg": "seat azimuths theta (deg, -360 to 360, as [viewpoints] angles_deg); with distances_m",
        "eye_heights_m": "the seats' eye heights above the floor (m, 0.5 to 3 and above the pixel's foundation top: "
                         "the viewer looks down on it; default [camera_height_m])",
        "seats": "instead of the grid: an explicit list of seats [[distance_m, angle_deg, eye_height_m], ...]",
        "environments": "names of [[environments]] the audience sits in (default: every one)",
        "bits": "bits per level of the control tables, 1 to 10 (default 8: 256 levels)",
        "tolerance": "dE00 a viewer tells apart, for the tables' steps (default: [mapping] tolerance)",
        "step_mm": "the actuator's resolution of the tables (mm, > 0; default: the dense grid, docs/display.md)",
    },
    "report": {
        "closeups": "render close oblique pictures of the pixel into closeups/, shown in the report (default false; "
                    "grasspixel run --closeups turns it on)",
        "closeup_lengths_mm": "green lengths of the close-ups (default [0, 7.5, 10, 15])",
        "closeup_width_px": "width of a close-up in px, 16 to 2470 (default 2470: the full frame; the height "
                            "keeps the frame's aspect ratio)",
        "closeup_spp": "samples per pixel of a close-up (default 16)",
    },
}

#: Width of the camera's full frame (px): the close-ups' default and largest width.
FULL_FRAME_WIDTH_PX = Camera().width_px
#: Green lengths of the close-ups when ``[report] closeup_lengths_mm`` is absent: the lengths issue 10
#: asks to see (the bare slits, the middle, the yellow tips, the longest).
CLOSEUP_LENGTHS_MM = (0.0, 7.5, 10.0, 15.0)


@dataclass(frozen=True)
class EnvironmentSpec:
    """One lighting environment: a preset name or an HDRI file with rotation and scale."""

    name: str
    preset: str | None = None
    hdri: Path | None = None
    rotation_deg: float = 0.0
    scale: float = 1.0

    def describe(self) -> dict[str, Any]:
        """JSON-able description."""
        return {"name": self.name, "preset": self.preset,
                "hdri": None if self.hdri is None else str(self.hdri),
                "rotation_deg": self.rotation_deg, "scale": self.scale}


@dataclass(frozen=True)
class SyntheticReferenceSpec:
    """Settings of a reference made by the simulator (the demo's twin measurements)."""

    yellow: tuple[float, float, float] = (1.12, 0.92, 0.18)
    green: tuple[float, float, float] = (0.38, 0.86, 0.33)
    exposure: float = 0.8
    white_balance: tuple[float, float, float] = (1.06, 1.0, 0.9)
    noise: float = 0.01
    seed: int = 12345
    kind: str = "rgb"
    spp: int = 32
    design_seed_offset: int = 1
    sensor_noise: bool = True


@dataclass(frozen=True)
class UncertaintySpec:
    """``[uncertainty]``: what the sensitivity study varies and how it samples.

    ``parameters`` is None for every parameter of the twin that applies at a viewpoint (and of the
    spectral reference when ``calibrate``); ``ranges`` holds the validated overrides
    (:class:`grasspixel.uncertainty.parameters.ParameterRange`); ``settings`` the
    :class:`grasspixel.uncertainty.study.StudySettings` (with ``[mapping]``'s levels and tolerance);
    ``calibrate`` whether each simulation calibrates the twin to the spectral reference first
    (``[uncertainty] calibrate``, resolved: true exactly when a reference-stage parameter is
    studied, where the key is absent).
    """

    parameters: tuple[str, ...] | None
    ranges: dict[str, Any]
    settings: Any
    calibrate: bool = False


@dataclass(frozen=True)
class AudienceSpec:
    """``[display]``: the seating area of an audience and the settings of its control tables.

    ``seats`` in the order of the file (a grid: distance-major, then angle, then eye height), each
    where a viewer's eyes are: a :class:`~grasspixel.scene.camera.Viewpoint` whose ``height_m`` is
    the eye height (the ``eye_height_m`` rule) and whose room is each of ``environments`` in turn;
    ``environments`` the names of the run's environments the audience sits in; ``bits``,
    ``tolerance`` and ``step_mm`` as in :func:`grasspixel.mapping.linear_control_lut`.
    """

    seats: tuple[Viewpoint, ...]
    environments: tuple[str, ...]
    bits: int = 8
    tolerance: float = 3.0
    step_mm: float | None = None


@dataclass(frozen=True)
class ExperimentConfig:
    """A validated experiment. Paths are absolute."""

    name: str
    output: Path
    source: dict[str, Any]
    design_overrides: dict[str, Any] = field(default_factory=dict)
    environments: tuple[EnvironmentSpec, ...] = ()
    distances_m: tuple[float, ...] = (1.0, 2.0, 3.0)
    angles_deg: tuple[float, ...] = (0.0, 30.0, 60.0, 90.0)
    camera_height_m: float = 1.7
    lengths_mm: tuple[float, ...] = ()
    quality_preset: str = "default"
    spp: int | None = None
    seed: int = 0
    measurements_lab: Path | None = None
    measurements_chart: Path | None = None
    synthetic_reference: SyntheticReferenceSpec | None = None
    calibration_method: str = "fast"
    calibration_mode: str = "per-viewpoint"
    calibration_lengths_mm: tuple[float, ...] = ()
    holdout: tuple[tuple[float, float], ...] = ()
    levels: int = 5
    tolerance: float = 3.0
    chart: str = "spydercheckr24"
    material_model: str = "subsurface"
    scattering_radius_mm: float = 0.1
    estimator: str = field(default_factory=lambda: setting_default("estimator"))
    engine: str = field(default_factory=lambda: setting_default("engine"))
    subsurface_reading: str | None = None
    crop: str = field(default_factory=lambda: setting_default("crop"))
    crop_size: float = field(default_factory=lambda: setting_default("crop_size"))
    pixel_top_height_m: float = field(default_factory=lambda: DEFAULT_PIXEL_TOP_HEIGHT_M)
    closeups: bool = False
    closeup_lengths_mm: tuple[float, ...] = CLOSEUP_LENGTHS_MM
    closeup_width_px: int = field(default_factory=lambda: FULL_FRAME_WIDTH_PX)
    closeup_spp: int = 16
    uncertainty: "UncertaintySpec | None" = None
    display: "AudienceSpec | None" = None
    bands: Path | None = None

    @property
    def viewpoints(self) -> tuple[tuple[float, float], ...]:
        """(distance_m, angle_deg) of every viewpoint, distance-major."""
        return tuple((d, a) for d in self.distances_m for a in self.angles_deg)

    @property
    def has_reference(self) -> bool:
        """Whether the run compares with reference measurements (real or synthetic)."""
        return self.measurements_lab is not None or self.synthetic_reference is not None

    @property
    def mode(self) -> str:
        """``"calibrated"`` with a reference, else ``"prediction"``."""
        return "calibrated" if self.has_reference else "prediction"


def _lengths(table: dict[str, Any], max_length_mm: float | None = None) -> tuple[float, ...]:
    start = check_quantity("length_mm", "lengths.start_mm", table.get("start_mm", 0.0), ConfigError, max_length_mm)
    stop = check_quantity("length_mm", "lengths.stop_mm", table.get("stop_mm", 15.0), ConfigError, max_length_mm)
    step = number("lengths.step_mm", table.get("step_mm", 0.75), 0.0, low_open=True)
    if stop <= start:
        raise fail("lengths.stop_mm", stop, f"a length greater than start_mm = {start}")
    lengths = read_lengths_mm({"start": start, "stop": stop, "step": step}, "lengths.step_mm", ConfigError)
    if len(lengths) < 3:
        raise fail("lengths.step_mm", step, "a step giving at least 3 lengths (the mapping needs 3)")
    return lengths


def _measurement(table: Any) -> dict[str, Any]:
    """``[measurement]``: the estimator, crop and crop size of every measurement of the run, checked
    against :data:`grasspixel.measure.measurement.ESTIMATORS` and :data:`grasspixel.measure.crop.CROPS`."""
    from grasspixel.measure.crop import CROPS, MIN_CROP_SIZE
    from grasspixel.measure.measurement import ESTIMATORS

    table = check_keys("measurement", table, SCHEMA["measurement"])
    return {
        "estimator": string("measurement.estimator", table.get("estimator", setting_default("estimator")),
                            ESTIMATORS),
        "crop": string("measurement.crop", table.get("crop", setting_default("crop")), CROPS),
        "crop_size": number("measurement.crop_size", table.get("crop_size", setting_default("crop_size")),
                            MIN_CROP_SIZE, 1.0),
    }


def _render(table: Any) -> dict[str, Any]:
    """``[render]``: the engine of every render of the twin (:data:`grasspixel.render.service.ENGINES`)."""
    from grasspixel.render.service import ENGINES

    table = check_keys("render", table, SCHEMA["render"])
    engine = string("render.engine", table.get("engine", setting_default("engine")), tuple(ENGINES))
    reading = table.get("subsurface_reading")
    if reading is not None:
        from grasspixel.render.cycles import SUBSURFACE_READINGS

        reading = string("render.subsurface_reading", reading, tuple(SUBSURFACE_READINGS))
        if engine != "cycles":
            raise fail("render.subsurface_reading", reading, "no reading with engine = "
                       f"{engine!r} (a reading is an option of the cycles engine)")
    return {"engine": engine, "subsurface_reading": reading}


def _pixel_top_height_m(views: dict[str, Any], camera_height_m: float) -> float:
    """``[viewpoints] pixel_top_height_m``: within its rule and below the camera, which looks down on
    the foundation top (from below it the measured top would not be seen)."""
    height = check_quantity("pixel_top_height_m", "viewpoints.pixel_top_height_m",
                            views.get("pixel_top_height_m", DEFAULT_PIXEL_TOP_HEIGHT_M), ConfigError)
    if height >= camera_height_m:
        raise fail("viewpoints.pixel_top_height_m", views.get("pixel_top_height_m", height),
                   f"a height below camera_height_m = {camera_height_m:g} m (the camera looks down on the pixel)")
    return height


def _report(table: Any, max_length_mm: float | None) -> dict[str, Any]:
    """``[report]``: whether the run renders close-ups of the pixel, at which lengths, size and spp."""
    table = check_keys("report", table, SCHEMA["report"])
    lengths = table.get("closeup_lengths_mm", list(CLOSEUP_LENGTHS_MM))
    if not isinstance(lengths, list) or not lengths:
        raise fail("report.closeup_lengths_mm", lengths, "a non-empty list of green lengths (mm)")
    checked = tuple(check_quantity("length_mm", f"report.closeup_lengths_mm[{i}]", v, ConfigError, max_length_mm)
                    for i, v in enumerate(lengths))
    width = _integer("report.closeup_width_px", table.get("closeup_width_px", FULL_FRAME_WIDTH_PX), 16)
    if width > FULL_FRAME_WIDTH_PX:
        raise fail("report.closeup_width_px", width, f"a whole number from 16 to {FULL_FRAME_WIDTH_PX} (the full frame)")
    return {"closeups": _boolean("report.closeups", table.get("closeups", False)),
            "closeup_lengths_mm": tuple(sorted(set(checked))),
            "closeup_width_px": width,
            "closeup_spp": int(check_quantity("spp", "report.closeup_spp", table.get("closeup_spp", 16), ConfigError))}


def _design(table: Any, validate: Callable[[dict[str, Any]], None] | None) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise fail("design", table, "a table of GrassPixelDesign fields")
    if validate is not None:
        validate(table)
    return dict(table)


def _validate_design_with_pixel_stage(overrides: dict[str, Any]) -> None:
    try:
        import dataclasses

        from grasspixel.pixel import GrassPixelDesign
    except ImportError:  # pragma: no cover - the pixel stage is part of the package
        return
    names = {f.name for f in dataclasses.fields(GrassPixelDesign)}
    for key in overrides:
        if key not in names:
            raise ConfigError(
                f"design.{key}: unknown key; allowed keys in [design]: " + ", ".join(sorted(names))
            )
    try:
        GrassPixelDesign(**overrides)
    except ConfigError:
        raise
    except Exception as error:  # the design's own message names the field and the value
        raise ConfigError(f"design: {error}") from None


def parse_experiment(data: dict[str, Any], base_dir: Path, default_name: str = "experiment",
                     validate_design: bool = True) -> ExperimentConfig:
    """Validate a parsed TOML document and return an :class:`ExperimentConfig`.

    Parameters
    ----------
    data
        The document (``tomllib.loads`` output).
    base_dir
        Folder relative paths are resolved against (the experiment file's folder).
    default_name
        Run name when ``[experiment] name`` is absent.

    Examples
    --------
    >>> import pathlib
    >>> config = parse_experiment({"environments": [{"preset": "iso3664"}],
    ...                            "viewpoints": {"distances_m": [1.0], "angles_deg": [0]}},
    ...                           pathlib.Path("/tmp"), validate_design=False)
    >>> config.viewpoints, len(config.lengths_mm), config.mode
    (((1.0, 0.0),), 21, 'prediction')
    """
    check_keys("(top level)", data, {k: "" for k in SCHEMA})
    experiment = check_keys("experiment", data.get("experiment", {}), SCHEMA["experiment"])
    name = string("experiment.name", experiment.get("name", default_name))
    output = base_dir / string("experiment.output", experiment.get("output", f"results/{name}"))
    chart = string("experiment.chart", experiment.get("chart", "spydercheckr24"), CHARTS)
    material_model, radius = _materials(data.get("materials", {}))
    design = _design(data.get("design", {}),
                     _validate_design_with_pixel_stage if validate_design else None)

    # No defaults for what to render: an empty file once started the paper's whole 12-viewpoint run
    # (hours) without a word.
    for section, example in (("environments", '[[environments]] preset = "iso3664"'),
                             ("viewpoints", "[viewpoints] distances_m = [1.0], angles_deg = [0]")):
        if section not in data:
            raise ConfigError(f"{section}: missing; an experiment must say what to render, for example {example}")
    environments = _environments(data.get("environments"), base_dir)

    distances, angles, height, pixel_top_height = _viewpoints(data.get("viewpoints", {}))

    max_length = design.get("max_green_length_mm") if isinstance(design.get("max_green_length_mm"), (int, float)) else None
    lengths = _lengths(check_keys("lengths", data.get("lengths", {}), SCHEMA["lengths"]), max_length)

    quality = check_keys("quality", data.get("quality", {}), SCHEMA["quality"])
    preset = string("quality.preset", quality.get("preset", "default"), QUALITY_PRESETS)
    spp = int(check_quantity("spp", "quality.spp", quality["spp"], ConfigError)) if "spp" in quality else None
    seed = int(check_quantity("seed", "quality.seed", quality.get("seed", 0), ConfigError))

    lab_path, chart_path = _measurements(data.get("measurements", {}), base_dir)
    synthetic = None
    if "synthetic_reference" in data:
        if lab_path is not None:
            raise ConfigError("synthetic_reference: not allowed together with [measurements]")
        synthetic = _synthetic_reference(data["synthetic_reference"])

    calibration = _calibration(data.get("calibration", {}), lengths, [(d, a) for d in distances for a in angles])

    mapping = check_keys("mapping", data.get("mapping", {}), SCHEMA["mapping"])
    levels = check_levels(mapping.get("levels", 5), len(lengths), "mapping.levels", ConfigError,
                          " in [lengths]")
    tolerance = number("mapping.tolerance", mapping.get("tolerance", 3.0), 0.0, low_open=True)

    return ExperimentConfig(
        name=name, output=output, source=data, design_overrides=design,
        environments=environments, distances_m=distances, angles_deg=angles,
        camera_height_m=height, lengths_mm=lengths, quality_preset=preset, spp=spp, seed=seed,
        measurements_lab=lab_path, measurements_chart=chart_path, synthetic_reference=synthetic,
        levels=levels, tolerance=tolerance, chart=chart,
        material_model=material_model, scattering_radius_mm=radius, **calibration,
        pixel_top_height_m=pixel_top_height, **_measurement(data.get("measurement", {})),
        **_render(data.get("render", {})),
        **_report(data.get("report", {}), max_length),
        uncertainty=(_uncertainty(data["uncertainty"], levels, tolerance, synthetic)
                     if "uncertainty" in data else None),
        display=(_display(data["display"], environments, height, pixel_top_height, lengths, tolerance)
                 if "display" in data else None),
        bands=_bands(data.get("uncertainty", {}), base_dir, levels),
    )


def _viewpoints(table: Any) -> tuple[tuple[float, ...], tuple[float, ...], float, float]:
    """``[viewpoints]``: distances (m), azimuths (deg), the camera's and the pixel top's heights (m)."""
    views = check_keys("viewpoints", table, SCHEMA["viewpoints"])
    for key in ("distances_m", "angles_deg"):
        if key not in views:
            raise ConfigError(f"viewpoints.{key}: missing; give the list of {key.split('_')[0]} to render")
    distances = _quantity_list("distance_m", "viewpoints.distances_m", views.get("distances_m", [1.0, 2.0, 3.0]))
    angles = _quantity_list("angle_deg", "viewpoints.angles_deg", views.get("angles_deg", [0, 30, 60, 90]))
    height = check_quantity("camera_height_m", "viewpoints.camera_height_m", views.get("camera_height_m", 1.7),
                            ConfigError)
    return distances, angles, height, _pixel_top_height_m(views, height)


def _materials(table: Any) -> tuple[str, float]:
    """``[materials]``: the material model and the scattering radius (mm)."""
    materials = check_keys("materials", table, SCHEMA["materials"])
    material_model = string("materials.model", materials.get("model", "subsurface"), MATERIAL_MODELS)
    radius = number("materials.scattering_radius_mm", materials.get("scattering_radius_mm", 0.1), 0.0,
                    100.0, low_open=True)
    return material_model, radius


def _environments(raw_envs: Any, base_dir: Path) -> tuple[EnvironmentSpec, ...]:
    """``[[environments]]``: presets or HDRI files, with distinct names."""
    if not isinstance(raw_envs, list) or not raw_envs:
        raise fail("environments", raw_envs, "a non-empty array of tables [[environments]]")
    environments = []
    for i, raw in enumerate(raw_envs):
        key = f"environments[{i}]"
        table = check_keys(key, raw, SCHEMA["environments"])
        if ("preset" in table) == ("hdri" in table):
            raise ConfigError(f"{key}: give exactly one of 'preset' or 'hdri'")
        if "preset" in table:
            preset = string(f"{key}.preset", table["preset"], ENVIRONMENT_PRESETS)
            for extra in ("rotation_deg", "scale"):
                if extra in table:
                    raise ConfigError(f"{key}.{extra}: only allowed with 'hdri', not with a preset")
            environments.append(EnvironmentSpec(name=check_quantity("room", f"{key}.name", table.get("name", preset),
                                                                    ConfigError),
                                                preset=preset))
        else:
            path = base_dir / string(f"{key}.hdri", table["hdri"])
            if not path.is_file():
                raise ConfigError(f"{key}.hdri: file {str(path)!r} does not exist")
            environments.append(EnvironmentSpec(
                name=check_quantity("room", f"{key}.name", table.get("name", path.stem), ConfigError), hdri=path,
                rotation_deg=number(f"{key}.rotation_deg", table.get("rotation_deg", 0.0), -360.0, 360.0),
                scale=number(f"{key}.scale", table.get("scale", 1.0), 0.0, low_open=True)))
    names = [e.name for e in environments]
    if len(set(names)) != len(names):
        raise fail("environments", names, "environments with distinct names")
    return tuple(environments)


def _measurements(table: Any, base_dir: Path) -> tuple[Path | None, Path | None]:
    """``[measurements]``: the Lab and reference chart tables, both or neither."""
    measurements = check_keys("measurements", table, SCHEMA["measurements"])
    if not measurements:
        return None, None
    if set(measurements) != {"lab", "chart"}:
        raise ConfigError("measurements: give both 'lab' (Lab table) and 'chart' (reference chart table)")
    lab_path = base_dir / string("measurements.lab", measurements["lab"])
    chart_path = base_dir / string("measurements.chart", measurements["chart"])
    for key, path in (("measurements.lab", lab_path), ("measurements.chart", chart_path)):
        if not path.is_file():
            raise ConfigError(f"{key}: file {str(path)!r} does not exist")
    return lab_path, chart_path


def _synthetic_reference(raw: Any) -> SyntheticReferenceSpec:
    """``[synthetic_reference]``: the hidden materials and the simulated camera."""
    table = check_keys("synthetic_reference", raw, SCHEMA["synthetic_reference"])
    defaults = SyntheticReferenceSpec()
    return SyntheticReferenceSpec(
        yellow=_number_list("synthetic_reference.yellow", table.get("yellow", list(defaults.yellow)),
                            0.0, 2.0, length=3),
        green=_number_list("synthetic_reference.green", table.get("green", list(defaults.green)),
                           0.0, 2.0, length=3),
        exposure=number("synthetic_reference.exposure", table.get("exposure", defaults.exposure),
                         0.0, 100.0, low_open=True),
        white_balance=_number_list("synthetic_reference.white_balance",
                                   table.get("white_balance", list(defaults.white_balance)),
                                   0.0, 100.0, low_open=True, length=3),
        noise=number("synthetic_reference.noise", table.get("noise", defaults.noise), 0.0, 1.0),
        seed=_integer("synthetic_reference.seed", table.get("seed", defaults.seed), 0),
        kind=string("synthetic_reference.kind", table.get("kind", defaults.kind), REFERENCE_KINDS),
        spp=_integer("synthetic_reference.spp", table.get("spp", defaults.spp), 1),
        design_seed_offset=_integer("synthetic_reference.design_seed_offset",
                                    table.get("design_seed_offset", defaults.design_seed_offset), 0),
        sensor_noise=_boolean("synthetic_reference.sensor_noise",
                              table.get("sensor_noise", defaults.sensor_noise)),
    )


def _calibration(table: Any, lengths: Sequence[float], viewpoints: Sequence[tuple[float, float]]) -> dict[str, Any]:
    """``[calibration]``: method, mode, calibration lengths (of the sweep) and held-out viewpoints."""
    calibration = check_keys("calibration", table, SCHEMA["calibration"])
    method = string("calibration.method", calibration.get("method", "fast"), CALIBRATION_METHODS)
    mode = string("calibration.mode", calibration.get("mode", "per-viewpoint"), CALIBRATION_MODES)
    cal_lengths = _number_list("calibration.lengths_mm",
                               calibration.get("lengths_mm", [lengths[0], lengths[-1]]), 0.0)
    for value in cal_lengths:
        if not any(abs(value - length) < 1e-6 for length in lengths):
            raise fail("calibration.lengths_mm", value, "lengths of the [lengths] sweep")
    holdout_raw = calibration.get("holdout", [])
    if not isinstance(holdout_raw, list):
        raise fail("calibration.holdout", holdout_raw, "a list of [distance_m, angle_deg] pairs")
    holdout = []
    for i, pair in enumerate(holdout_raw):
        if not isinstance(pair, list) or len(pair) != 2:
            raise fail(f"calibration.holdout[{i}]", pair, "a list of 2 numbers")
        view = read_viewpoint(pair, f"calibration.holdout[{i}]", ConfigError)
        holdout.append((view.distance_m, view.angle_deg))
    holdout = tuple(holdout)
    for pair in holdout:
        if pair not in viewpoints:
            raise fail("calibration.holdout", list(pair), "a viewpoint of [viewpoints]")
    if holdout and mode != "joint":
        raise ConfigError("calibration.holdout: held-out viewpoints need mode = 'joint'")
    return {"calibration_method": method, "calibration_mode": mode, "calibration_lengths_mm": cal_lengths,
            "holdout": holdout}


def load_experiment(path: str | Path) -> ExperimentConfig:
    """Read and validate an experiment file; errors name the file, the key and the value."""
    file = Path(path)
    data = read_toml(file, "experiment file")
    try:
        return parse_experiment(data, file.resolve().parent, default_name=file.stem)
    except ConfigError as error:
        raise ConfigError(f"{file}: {error}") from None


def _bands(table: Any, base_dir: Path, levels: int) -> Path | None:
    """``[uncertainty] bands``: a study's ``bands.csv``, read and matched to the mapping's levels
    here, before anything renders (:func:`grasspixel.tables.read_level_bands`)."""
    from grasspixel.errors import GrassPixelError
    from grasspixel.tables import read_level_bands

    if not isinstance(table, dict) or "bands" not in table:
        return None
    path = base_dir / string("uncertainty.bands", table["bands"])
    try:
        read_level_bands(path, levels)
    except GrassPixelError as error:
        raise ConfigError(f"uncertainty.bands: {error}") from None
    return path


def _uncertainty(table: Any, levels: int, tolerance: float, synthetic: Any = None) -> UncertaintySpec:
    """``[uncertainty]``: the parameters (registry names), their ranges (each checked against its
    parameter's rule by :func:`grasspixel.uncertainty.parameters.parameter_range`), the sampling and
    whether the study calibrates (:func:`_study_calibrates`)."""
    from grasspixel.errors import InputError
    from grasspixel.uncertainty.parameters import PARAMETERS, parameter_range
    from grasspixel.uncertainty.study import StudySettings

    table = check_keys("uncertainty", table, SCHEMA["uncertainty"])
    names = None
    if "parameters" in table:
        raw = table["parameters"]
        if not isinstance(raw, list) or not raw or not all(isinstance(n, str) for n in raw) or len(set(raw)) != len(raw):
            raise fail("uncertainty.parameters", raw, "a non-empty list of distinct parameter names")
        for name in raw:
            if name not in PARAMETERS:
                raise fail("uncertainty.parameters", name, "a name of grasspixel.uncertainty.PARAMETERS: "
                           + ", ".join(PARAMETERS))
        names = tuple(raw)
    ranges = {}
    for name, value in check_keys("uncertainty.ranges", table.get("ranges", {}), list(PARAMETERS)).items():
        if names is not None and name not in names:
            raise fail(f"uncertainty.ranges.{name}", value, "a range of a parameter listed in uncertainty.parameters")
        if not isinstance(value, list) or not value:
            raise fail(f"uncertainty.ranges.{name}", value, "[low, high] or a list of levels")
        try:
            if PARAMETERS[name].discrete:
                ranges[name] = parameter_range(name, levels=value)
            elif len(value) != 2:
                raise fail(f"uncertainty.ranges.{name}", value, "[low, high] (a continuous parameter)")
            else:
                ranges[name] = parameter_range(name, value[0], value[1])
        except InputError as error:
            raise ConfigError(f"uncertainty.ranges.{error}") from None
    sampling = {key: table[key] for key in ("morris_trajectories", "morris_levels", "sobol_base_samples",
                                              "sobol_parameters", "screening_share", "seed") if key in table}
    for key, value in sampling.items():
        kind = (int, float) if key == "screening_share" else int
        if isinstance(value, bool) or not isinstance(value, kind):
            raise fail(f"uncertainty.{key}", value, "a number" if key == "screening_share" else "an integer")
    try:
        settings = StudySettings(levels=levels, tolerance=tolerance, **sampling)
    except InputError as error:
        raise ConfigError(str(error)) from None
    calibrate = _study_calibrates(table.get("calibrate"), names if names is not None else tuple(ranges), synthetic)
    return UncertaintySpec(names, ranges, settings, calibrate)


def _study_calibrates(value: Any, names: Sequence[str], synthetic: Any) -> bool:
    """``[uncertainty] calibrate`` resolved: the given boolean, or (absent) whether one of ``names``
    acts on the spectral reference; a calibrating study needs the spectral reference to make."""
    from grasspixel.uncertainty.parameters import PARAMETERS

    if value is not None and not isinstance(value, bool):
        raise fail("uncertainty.calibrate", value, "true or false")
    on_reference = [name for name in names if PARAMETERS[name].stage == "reference"]
    if value is False and on_reference:
        raise ConfigError(f"uncertainty.calibrate: false, but {on_reference[0]} acts on the spectral reference "
                          "photographs, which only a calibrating study makes; set calibrate = true or leave it out")
    calibrate = bool(on_reference) if value is None else value
    kind = None if synthetic is None else synthetic.kind
    if calibrate and kind != "spectral":
        what = f"{on_reference[0]} acts on the spectral reference photographs; " if on_reference else ""
        raise ConfigError(f"uncertainty.calibrate: {what}a calibrating study photographs the spectral reference and "
                          f"calibrates the twin to it, which needs [synthetic_reference] kind = \"spectral\" "
                          f"(this experiment's reference: {kind or 'none'})")
    return calibrate


def _seats(table: dict[str, Any], camera_height_m: float) -> tuple[Viewpoint, ...]:
    """``[display]``'s seats: the grid of distances, angles and eye heights, or the explicit list."""
    grid = [key for key in ("distances_m", "angles_deg", "eye_heights_m") if key in table]
    if "seats" in table:
        if grid:
            raise ConfigError(f"display.{grid[0]}: not allowed together with display.seats; give the grid "
                              "(distances_m, angles_deg, eye_heights_m) or the list of seats")
        raw = table["seats"]
        if not isinstance(raw, list) or not raw:
            raise fail("display.seats", raw, "a non-empty list of [distance_m, angle_deg, eye_height_m]")
        seats = []
        for i, seat in enumerate(raw):
            key = f"display.seats[{i}]"
            if not isinstance(seat, list) or len(seat) != 3:
                raise fail(key, seat, "[distance_m, angle_deg, eye_height_m]")
            seats.append(read_viewpoint(seat, key, ConfigError, height_quantity="eye_height_m"))
        twice = [seat for i, seat in enumerate(seats) if seat in seats[:i]]
        if twice:
            raise fail("display.seats", [twice[0].distance_m, twice[0].angle_deg, twice[0].height_m],
                       "each seat once")
        return tuple(seats)
    for key in ("distances_m", "angles_deg"):
        if key not in table:
            raise ConfigError(f"display.{key}: missing; give the seats' {key.split('_')[0]} (a grid) or display.seats")
    distances = _quantity_list("distance_m", "display.distances_m", table["distances_m"])
    angles = _quantity_list("angle_deg", "display.angles_deg", table["angles_deg"])
    if "eye_heights_m" not in table and not RULES["eye_height_m"].low <= camera_height_m <= RULES["eye_height_m"].high:
        raise ConfigError(f"display.eye_heights_m: missing, and its default, viewpoints.camera_height_m = "
                          f"{camera_height_m:g}, is not allowed; expected {RULES['eye_height_m'].allowed()}")
    heights = (_quantity_list("eye_height_m", "display.eye_heights_m", table["eye_heights_m"])
               if "eye_heights_m" in table else (camera_height_m,))
    return tuple(Viewpoint(d, a, h) for d in distances for a in angles for h in heights)


def _display(table: Any, environments: Sequence[EnvironmentSpec], camera_height_m: float,
             pixel_top_height_m: float, lengths: Sequence[float], tolerance: float) -> AudienceSpec:
    """``[display]``: the seats (each eye within the ``eye_height_m`` rule and above the pixel's
    foundation top, which the camera of every viewpoint must look down on), the environments
    (names of ``[[environments]]``) and the control tables' bits, tolerance and actuator step
    (the rules of :mod:`grasspixel.mapping.lut`)."""
    from grasspixel.errors import InputError
    from grasspixel.mapping.lut import check_bits, check_step

    table = check_keys("display", table, SCHEMA["display"])
    seats = _seats(table, camera_height_m)
    for i, seat in enumerate(seats):
        if seat.height_m <= pixel_top_height_m:
            key = f"display.seats[{i}][2]" if "seats" in table else "display.eye_heights_m"
            raise fail(key, seat.height_m, f"an eye height above the pixel's foundation top at "
                       f"{pixel_top_height_m:g} m ([viewpoints] pixel_top_height_m): the viewer looks down on it")
    names = [e.name for e in environments]
    chosen = table.get("environments", names)
    if not isinstance(chosen, list) or not chosen or len(set(map(str, chosen))) != len(chosen):
        raise fail("display.environments", chosen, "a non-empty list of distinct names of [[environments]]")
    for name in chosen:
        if name not in names:
            raise fail("display.environments", name, "a name of [[environments]]: " + ", ".join(names))
    try:
        bits = check_bits(table.get("bits", 8), "display.bits")
        step = check_step(table.get("step_mm"), float(lengths[-1] - lengths[0]))
    except InputError as error:
        message = str(error)
        raise ConfigError(message if message.startswith("display.") else f"display.{message}") from None
    return AudienceSpec(seats=seats, environments=tuple(chosen), bits=bits,
                       tolerance=number("display.tolerance", table.get("tolerance", tolerance), 0.0, low_open=True),
                       step_mm=step)
