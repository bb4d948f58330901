"""The registry of every value the paper never gave and the project chose or fitted (issue 24).

:data:`PARAMETERS` is the only list of names (colour-science's ``DELTA_E_METHODS`` +
``validate_method`` style: :func:`get_parameter` refuses any other name with the list). Each
:class:`Parameter` holds

- its name (with its unit) and what it is;
- where the code keeps its nominal value (``module:Class.field``, ``module:CONSTANT`` or
  ``module:function(argument)``): the nominal is *read* from there (:func:`read_nominal`), never
  copied, so a change of the design's default moves the registry with it;
- its plausible range (continuous) or its levels (a discrete choice: the crop's reading, the HDRI
  stand-in, the material model), the rule a study's range must obey, and why the range is what it
  is (a sentence, with a source where there is one);
- how a value is applied: :meth:`Parameter.apply` returns the :class:`Configuration` (design,
  environment, materials, measurement settings, pixel height, spectral reference settings) with the
  value set, and :meth:`Parameter.applies` says whether the parameter means anything for a
  configuration (the booth's lamps do not light the classroom).

Two parameters act on the spectral reference (:mod:`grasspixel.reference`), the photographs the
twin is calibrated to, not on the twin's own renders; their ``stage`` is ``"reference"``. Only the
calibrating simulator of :mod:`grasspixel.uncertainty.simulators` (:class:`CalibratingSimulator`:
photograph, calibrate, sweep, as a run does) applies them; the uncalibrated one
(:class:`SweepSimulator`) refuses them.

:func:`uncertainty_markdown` writes ``docs/uncertainty.md`` from the registry.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

from grasspixel.errors import InputError
from grasspixel.validation import Rule

__all__ = [
    "Configuration",
    "Parameter",
    "ParameterRange",
    "PARAMETERS",
    "STAGES",
    "get_parameter",
    "read_nominal",
    "parameter_range",
    "default_ranges",
    "validate_ranges",
    "apply_values",
    "uncertainty_markdown",
]

#: Where a parameter acts: the twin's renders, or the spectral reference photographs.
STAGES = ("twin", "reference")


@dataclass(frozen=True)
class Configuration:
    """Everything a parameter can change: what one simulation of a viewpoint is made of.

    Attributes
    ----------
    design
        :class:`grasspixel.pixel.GrassPixelDesign`.
    environment
        A :class:`grasspixel.scene.lighting.Environment` (the booth, an HDRI, a uniform sky).
    materials
        :class:`grasspixel.scene.GrassMaterials`.
    settings
        :class:`grasspixel.measure.measurement.MeasurementSettings`.
    pixel_top_height_m
        The pixel's foundation top above the floor (``build_scene``'s ``pixel_top_height_m``).
    reference
        :class:`grasspixel.reference.photograph.ReferenceSettings` of the spectral reference, or
        None for its defaults.
    cycles_reading
        The Cycles engine's reading of the scattering colour in the sub-surface model (a key of
        :data:`grasspixel.render.cycles.SUBSURFACE_READINGS`; default :class:`CyclesRenderer`'s):
        an engine option, not a scene's, so the simulator renders it with an engine of that reading.
    """

    design: Any
    environment: Any
    materials: Any
    settings: Any
    pixel_top_height_m: float
    reference: Any = None
    cycles_reading: str = field(default_factory=lambda: read_nominal(_CYCLES_READING))

    @classmethod
    def nominal(cls, environment: Any = "iso3664", design: Any = None, materials: Any = None, settings: Any = None,
                pixel_top_height_m: float | None = None, reference: Any = None) -> "Configuration":
        """The project's defaults where an argument is None; ``environment`` may be a name."""
        from grasspixel.measure.measurement import MeasurementSettings
        from grasspixel.pixel import GrassPixelDesign
        from grasspixel.scene import GrassMaterials, environment_from_name

        height = read_nominal(_PIXEL_HEIGHT) if pixel_top_height_m is None else float(pixel_top_height_m)
        if isinstance(environment, str):
            environment = environment_from_name(environment, height)
        return cls(GrassPixelDesign() if design is None else design, environment,
                   GrassMaterials() if materials is None else materials,
                   MeasurementSettings() if settings is None else settings, height, reference)


def read_nominal(where: str) -> Any:
    """The value the code has at ``where``: ``module:Class.field`` (a dataclass field's default),
    ``module:CONSTANT`` or ``module:function(argument)`` (an argument's default).

    Examples
    --------
    >>> read_nominal("grasspixel.pixel.design:GrassPixelDesign.yellow_height_mm")
    10.0
    >>> read_nominal("grasspixel.measure.crop:DEFAULT_CROP") in ("pixel", "top", "bbox", "seen")
    True
    """
    module_name, _, path = where.partition(":")
    module = importlib.import_module(module_name)
    if path.endswith(")"):
        function, _, argument = path[:-1].partition("(")
        return inspect.signature(getattr(module, function)).parameters[argument].default
    owner, _, attribute = path.partition(".")
    value = getattr(module, owner)
    if not attribute:
        return value
    if dataclasses.is_dataclass(value):
        fields = {f.name: f for f in dataclasses.fields(value)}
        if attribute in fields:
            f = fields[attribute]
            return f.default_factory() if f.default is dataclasses.MISSING else f.default
    return getattr(value, attribute)


@dataclass(frozen=True)
class Parameter:
    """One value the paper never gave (see the module docstring).

    Attributes
    ----------
    name
        Registry key, with its unit (``yellow_lean_mm``).
    quantity
        What it is, in words.
    where
        Where the code keeps the nominal value (:func:`read_nominal`).
    reason
        Why the plausible range is what it is (one or two sentences, with the source).
    apply_value
        ``apply_value(configuration, value) -> Configuration``.
    low, high
        Plausible range of a continuous parameter (None for a discrete one).
    levels
        The levels of a discrete parameter (None for a continuous one).
    rule
        What a study's range may be (continuous: a :class:`grasspixel.validation.Rule`).
    allowed_levels
        What a discrete parameter's levels may be (a callable returning them: read from the code).
    applies_to
        ``applies_to(configuration) -> bool``: whether the parameter means anything there.
    stage
        ``"twin"`` or ``"reference"`` (:data:`STAGES`).
    nominal_value
        A callable giving the nominal where it is not the value at ``where`` itself (an offset from
        it, a level's name); None: :func:`read_nominal` of ``where``.
    narrowed_by
        The photograph or measurement of a real pixel (or set-up) that would narrow the range.
    """

    name: str
    quantity: str
    where: str
    reason: str
    apply_value: Callable[[Configuration, Any], Configuration]
    low: float | None = None
    high: float | None = None
    levels: tuple[Any, ...] | None = None
    rule: Rule | None = None
    allowed_levels: Callable[[], Sequence[Any]] | None = None  # a range for integers
    applies_to: Callable[[Configuration], bool] | None = None
    stage: str = "twin"
    nominal_value: Callable[[], Any] | None = None
    narrowed_by: str = ""

    @property
    def discrete(self) -> bool:
        """Whether the parameter is a choice among levels."""
        return self.levels is not None

    @property
    def nominal(self) -> Any:
        """The value the project uses now, read from the code."""
        return self.nominal_value() if self.nominal_value is not None else read_nominal(self.where)

    def apply(self, configuration: Configuration, value: Any) -> Configuration:
        """``configuration`` with this parameter at ``value``."""
        return self.apply_value(configuration, value)

    def applies(self, configuration: Configuration) -> bool:
        """Whether the parameter changes anything in ``configuration``."""
        return True if self.applies_to is None else bool(self.applies_to(configuration))


@dataclass(frozen=True)
class ParameterRange:
    """The range one study gives a parameter: ``[low, high]`` or ``levels``; held when one value.

    Examples
    --------
    >>> r = ParameterRange("yellow_lean_mm", low=1.5, high=3.5)
    >>> r.value_at(0.25), r.held
    (2.0, False)
    >>> ParameterRange("crop", levels=("pixel", "top")).value_at(0.7)
    'top'
    """

    name: str
    low: float | None = None
    high: float | None = None
    levels: tuple[Any, ...] | None = None

    @property
    def discrete(self) -> bool:
        return self.levels is not None

    @property
    def held(self) -> bool:
        """One value only: the parameter is not sampled."""
        return len(self.levels) == 1 if self.discrete else self.low == self.high

    def value_at(self, unit: float) -> Any:
        """The value at ``unit`` in [0, 1]: linear in [low, high], or level ``floor(unit * n)``."""
        if self.discrete:
            return self.levels[min(int(math.floor(float(unit) * len(self.levels))), len(self.levels) - 1)]
        return float(self.low + float(unit) * (self.high - self.low))

    def describe(self) -> str:
        """``1.5 .. 3.5`` or ``pixel; top``."""
        if self.discrete:
            return "; ".join(str(v) for v in self.levels)
        return f"{self.low:g} .. {self.high:g}"


# --------------------------------------------------------------------------- how values are applied

_PIXEL_HEIGHT = "grasspixel.scene.assemble:build_scene(pixel_top_height_m)"


def _replace_part(part: str, field: str) -> Callable[[Configuration, Any], Configuration]:
    """Apply a value as ``field`` of the configuration's ``part`` (design, materials, settings)."""
    def apply(configuration: Configuration, value: Any) -> Configuration:
        changed = dataclasses.replace(getattr(configuration, part), **{field: value})
        return dataclasses.replace(configuration, **{part: changed})

    return apply


def _is_booth(configuration: Configuration) -> bool:
    from grasspixel.scene import Iso3664Booth

    return isinstance(configuration.environment, Iso3664Booth)


def _is_hdri(configuration: Configuration) -> bool:
    from grasspixel.scene import HdriEnvironment

    return isinstance(configuration.environment, HdriEnvironment)


def _is_thin(configuration: Configuration) -> bool:
    return configuration.materials.model == "thin"


def _is_cycles_subsurface(configuration: Configuration) -> bool:
    return configuration.settings.engine == "cycles" and configuration.materials.model == "subsurface"


def _cycles_reading(configuration: Configuration, value: str) -> Configuration:
    return dataclasses.replace(configuration, cycles_reading=str(value))


def _booth_field(field: str) -> Callable[[Configuration, Any], Configuration]:
    """Apply a value as a field of the ISO booth (nothing elsewhere)."""
    def apply(configuration: Configuration, value: Any) -> Configuration:
        if not _is_booth(configuration):
            return configuration
        return dataclasses.replace(configuration,
                                   environment=dataclasses.replace(configuration.environment, **{field: value}))

    return apply


def _lamp_azimuth_offset(configuration: Configuration, value: float) -> Configuration:
    """Both lamps turned by ``value`` deg about the pixel from the booth's own azimuths."""
    nominal = read_nominal("grasspixel.scene.lighting:Iso3664Booth.lamp_azimuths_deg")
    return _booth_field("lamp_azimuths_deg")(configuration, tuple(float(a) + float(value) for a in nominal))


def _hdri_rotation(configuration: Configuration, value: float) -> Configuration:
    if not _is_hdri(configuration):
        return configuration
    return dataclasses.replace(configuration,
                               environment=dataclasses.replace(configuration.environment, rotation_deg=float(value)))


def _hdri_stand_in(configuration: Configuration, value: str) -> Configuration:
    """``as-given``: the environment map as it is; ``uniform``: a sky of constant radiance (the room's
    light from everywhere alike), under the same name, the other bracket of an unknown room."""
    if value == "as-given" or not _is_hdri(configuration):
        return configuration
    from grasspixel.scene import UniformEnvironment

    return dataclasses.replace(configuration, environment=UniformEnvironment(name=configuration.environment.name))


def _pixel_height(configuration: Configuration, value: float) -> Configuration:
    """The pixel top's height; the booth's lamps hang above the top wherever it stands (as the
    runner builds the booth for ``[viewpoints] pixel_top_height_m``)."""
    moved = dataclasses.replace(configuration, pixel_top_height_m=float(value))
    return _booth_field("pixel_top_height_m")(moved, float(value))


def _reference_field(field: str) -> Callable[[Configuration, Any], Configuration]:
    def apply(configuration: Configuration, value: Any) -> Configuration:
        from grasspixel.reference.photograph import ReferenceSettings

        base = configuration.reference if configuration.reference is not None else ReferenceSettings()
        return dataclasses.replace(configuration, reference=dataclasses.replace(base, **{field: value}))

    return apply


def _levels_of(where: str) -> Callable[[], tuple[Any, ...]]:
    return lambda: tuple(read_nominal(where))


def _integers(low: int, high: int) -> Callable[[], range]:
    return lambda: range(low, high + 1)


def _number(quantity: str, unit: str, low: float | None, high: float | None, low_open: bool = False,
            why: str = "") -> Rule:
    return Rule(quantity, unit, low, high, low_open=low_open, why=why)


_DESIGN = "grasspixel.pixel.design:GrassPixelDesign."
_MATERIALS = "grasspixel.scene.materials:GrassMaterials."
_SETTINGS = "grasspixel.measure.measurement:MeasurementSettings."
_BOOTH = "grasspixel.scene.lighting:Iso3664Booth."
_REFERENCE = "grasspixel.reference.photograph:ReferenceSettings."
_CYCLES_READING = "grasspixel.render.cycles:CyclesRenderer(reading)"
_FIT = "docs/pixel.md, \"What the camera sees, and the fit\" (bench/geometry_fit.py)"


def _continuous(name: str, quantity: str, where: str, apply_value: Callable, low: float, high: float,
                rule: Rule, reason: str, **extra: Any) -> Parameter:
    return Parameter(name=name, quantity=quantity, where=where, reason=reason, apply_value=apply_value,
                     low=float(low), high=float(high), rule=rule, **extra)


def _discrete(name: str, quantity: str, where: str, apply_value: Callable, levels: Sequence[Any],
              allowed_levels: Callable[[], Sequence[Any]], reason: str, **extra: Any) -> Parameter:
    return Parameter(name=name, quantity=quantity, where=where, reason=reason, apply_value=apply_value,
                     levels=tuple(levels), allowed_levels=allowed_levels, **extra)


def _design(name: str, quantity: str, low: float, high: float, rule: Rule, reason: str, **extra: Any) -> Parameter:
    return _continuous(name, quantity, _DESIGN + name, _replace_part("design", name), low, high, rule, reason, **extra)


def _design_parameters() -> list[Parameter]:
    """The parameters of the pixel (its blade grid, leans, taper; the green turf; the placement)."""
    mm = "mm"
    return [
        _design("yellow_lean_mm", "lean of the yellow grid's columns along the slits", 1.5, 3.5,
                _number("yellow lean", mm, 0.0, None),
                "A choice that keeps neighbouring blades from meeting; the paper shows the printed part only in a "
                "photograph, so a millimetre either way is as likely (docs/pixel.md).",
                narrowed_by="a photograph along the slits of the printed part, or its print file"),
        _design("yellow_slit_overhang_mm", "how far the slit-edge yellow blades lean over a slit", 0.3, 1.3,
                _number("slit overhang", mm, 0.0, None),
                f"Fitted to Table 4 at one viewpoint; the objective is flat (J 1.1 - 2.0) from 0.5 to 1.66 mm "
                f"({_FIT}).",
                narrowed_by="a close-up photograph across the slits (the blade tips over a slit), or the print file"),
        _design("yellow_outer_lean_mm", "outward lean of the two outer bands' blades", 1.7, 2.5,
                _number("outer lean", mm, 0.0, None),
                f"Fitted to Table 4 at one viewpoint; the search's points spanned 1.7 - 2.5 mm at J within 0.5 of "
                f"the best ({_FIT}).",
                narrowed_by="a close-up photograph of the outer bands from the side, or the print file"),
        _design("yellow_tip_scale", "tip size of a yellow blade over its base size", 0.77, 0.89,
                _number("taper", "ratio", 0.0, 1.0, low_open=True),
                f"Fitted to Table 4 at one viewpoint; the search's points spanned 0.77 - 0.89 ({_FIT}).",
                narrowed_by="calipers on a few printed blades at the base and the tip"),
        _discrete("yellow_rows_per_band", "yellow blade columns per solid band (the blade grid)",
                  _DESIGN + "yellow_rows_per_band", _replace_part("design", "yellow_rows_per_band"), (3, 4),
                  _integers(1, 8),
                  "The paper gives no blade count; 4 is as dense as 0.9 mm blades fit a 4.1 mm band, 3 the next "
                  "sparser grid (docs/pixel.md).",
                narrowed_by="counting the blades of one band on the printed part"),
        _discrete("yellow_cells_along_slit", "yellow cells along a slit (the blade grid)",
                  _DESIGN + "yellow_cells_along_slit", _replace_part("design", "yellow_cells_along_slit"), (20, 24),
                  _integers(1, 48),
                  "The paper gives no blade count; 24 puts the blades on a 1.0 mm pitch (the densest), 20 on "
                  "1.2 mm.",
                narrowed_by="counting the blades along one slit on the printed part"),
        _design("green_lean_max_deg", "largest random lean of a green blade at its clamp", 5.0, 30.0,
                _number("green lean", "deg", 0.0, 80.0),
                "A choice; the paper's turf is bent by self-weight only (Section 4.1); hand-tuned leans up to "
                "70 deg moved no level by more than 0.2 mm (docs/pixel.md).",
                narrowed_by="a side photograph of the green turf standing free above the yellow tips"),
        _design("green_curvature_max_per_mm", "largest natural curl of a green blade", 0.0, 0.05,
                _number("natural curvature", "1/mm", 0.0, None),
                "A choice for turf off the roll; a curl of 0.1 /mm moved no level by more than 0.2 mm "
                "(docs/pixel.md).",
                narrowed_by="a side photograph of a few loose green blades"),
        _design("green_youngs_modulus_pa", "Young's modulus of the polypropylene turf", 1.0e9, 2.0e9,
                _number("Young's modulus", "Pa", 0.0, None, low_open=True),
                "Handbook polypropylene, 1.0 - 2.0 GPa by grade (the paper gives the material only, Section 3.2).",
                narrowed_by="the turf's datasheet, or a cantilever sag test of one blade"),
        _design("green_confined_height_mm", "height up to which the yellow blades hold the green upright",
                8.0, 10.0, _number("clamp height", mm, 0.0, None),
                "The yellow tips (10 mm) by default; a clamp at 8 or 9 mm was tried (docs/pixel.md).",
                narrowed_by="a side photograph of the green at 12 - 15 mm where it leaves the yellow"),
        _discrete("design_seed", "blade placement (random orientations, leans) of one printed pixel",
                  _DESIGN + "seed", _replace_part("design", "seed"), (0, 1, 2, 3), _integers(0, 2**30 - 1),
                  "Another pixel of the same design places its blades otherwise: the seed-to-seed spread is what "
                  "no measurement of the design can narrow.",
                narrowed_by="photographs of a second and third pixel of the same design (the spread no design measurement narrows)"),
    ]

def _material_parameters() -> list[Parameter]:
    """The parameters of the materials (the model, the scattering radius and colour readings)."""
    mm = "mm"
    return [
        _discrete("material_model", "rendering model of the grasses (Section 4.1's sub-surface reading)",
                  _MATERIALS + "model", _replace_part("materials", "model"), ("subsurface", "thin"),
                  _levels_of("grasspixel.scene.materials:MATERIAL_MODELS"),
                  "Table 2 names sub-surface scattering; the thin surface model moves level 1 by about 0.7 mm "
                  "(issue 24; docs/scene.md).",
                narrowed_by="a photograph of one yellow blade against a lamp (how much light crosses it unscattered)"),
        _discrete("cycles_subsurface_reading", "Cycles: which input of the sub-surface model takes the "
                  "paper's scattering colour", _CYCLES_READING, _cycles_reading,
                  _levels_of("grasspixel.render.cycles:SUBSURFACE_READINGS")(),  # every reading: the registry
                  _levels_of("grasspixel.render.cycles:SUBSURFACE_READINGS"),
                  "Table 1 gives a scattering colour per grass, Table 2 a radius 0.1, not which input of Redshift's "
                  "sub-surface material took the colour; Cycles reads it as the base colour (a), the radius "
                  "colour (b) or both (c); only (c) calibrates in the booth (docs/cycles.md).", applies_to=_is_cycles_subsurface,
                narrowed_by="the paper's Redshift material settings, or a photograph of one blade against a lamp "
                            "(the colour of the light through it)"),
        _continuous("scattering_radius_mm", "mean free path inside both grasses", _MATERIALS + "scattering_radius_mm",
                    _replace_part("materials", "scattering_radius_mm"), 0.05, 1.0,
                    _number("scattering radius", mm, 0.0, None, low_open=True),
                    "Table 2 gives 0.1 without a unit; read in centimetres (Redshift's scene unit) it is 1 mm.",
                narrowed_by="the paper's scene unit (Redshift's), or a laser spot on a blade (the glow's radius)"),
        _continuous("reference_albedo", "multiple-scattering albedo of scattering colour 1", _MATERIALS + "reference_albedo",
                    _replace_part("materials", "reference_albedo"), 0.6, 0.95,
                    _number("albedo of colour 1", "ratio", 0.0, 1.0, low_open=True),
                    "Redshift does not document how its scattering colour maps to the medium (docs/scene.md); "
                    "the mapping's anchor is a choice.",
                narrowed_by="a spectrophotometer reading of a thick printed PLA slab"),
        _continuous("thin_yellow_transmission", "thin model: diffuse transmission of a yellow blade",
                    _MATERIALS + "thin_yellow_transmission", _replace_part("materials", "thin_yellow_transmission"),
                    0.1, 0.5, _number("transmission", "ratio", 0.0, 1.0),
                    "0.25 matches a 1 mm slab of the refractive yellow to dE00 1.4 (docs/scene.md); a factor 2 "
                    "either way.", applies_to=_is_thin,
                narrowed_by="a transmission reading of one printed yellow blade"),
        _continuous("thin_green_transmission", "thin model: diffuse transmission of a green blade",
                    _MATERIALS + "thin_green_transmission", _replace_part("materials", "thin_green_transmission"),
                    0.3, 0.7, _number("transmission", "ratio", 0.0, 1.0),
                    "A choice for the 0.1 mm blades, one mean free path thick.", applies_to=_is_thin,
                narrowed_by="a transmission reading of one green blade"),
    ]

def _measurement_parameters() -> list[Parameter]:
    """The parameters of the measurement (crop, clip) and the pixel's height."""
    return [
        _discrete("crop", "the measured window (two readings of the paper's \"square region about the center\")",
                  _SETTINGS + "crop", _replace_part("settings", "crop"), ("pixel", "top"),
                  _levels_of("grasspixel.measure.crop:CROPS"),
                  "The two readings move the levels by 0.6 - 2.7 mm (issue 24; docs/rendering.md, \"The paper's "
                  "crop\").",
                narrowed_by="the paper's authors' crop, or the pixel coordinates of their square in one photograph"),
        _continuous("crop_size", "side of the measured square over the largest one", _SETTINGS + "crop_size",
                    _replace_part("settings", "crop_size"), 0.6, 1.0, _number("crop size", "ratio", 0.0, 1.0, low_open=True),
                    "The paper does not say how large its square was (Section 3.3).",
                narrowed_by="the same: the side of the paper's square in pixels"),
        _continuous("clip_level", "the sensor's clip level at the scene's exposure", _SETTINGS + "clip_level",
                    _replace_part("settings", "clip_level"), 0.5, 2.0,
                    _number("clip level", "ratio", 0.0, None, low_open=True),
                    "The paper's 16-bit TIFFs clip where its camera's exposure put white; one stop either way of a "
                    "white diffuser at 1.",
                narrowed_by="the exposure of the paper's photographs (a grey card's value in one TIFF)"),
        _continuous("pixel_top_height_m", "height of the pixel's foundation top above the floor", _PIXEL_HEIGHT,
                    _pixel_height, 0.30, 0.90, _number("pixel top height", "m", 0.0, 2.0),
                    "The 300 mm frame on the floor (Section 3.2) or on a table; the set-up's figure is not "
                    "available.",
                narrowed_by="a photograph or a tape measure of the set-up (the frame on the floor or on a table)"),
    ]

def _room_parameters() -> list[Parameter]:
    """The parameters of the rooms (the booth's lamps and walls, the classroom's map)."""
    return [
        _continuous("lamp_size_m", "side of each square booth lamp", _BOOTH + "lamp_size_m", _booth_field("lamp_size_m"),
                    0.05, 0.20, _number("lamp size", "m", 0.0, None, low_open=True),
                    "ISO 3664 fixes the illuminance, not the luminaires; a 5 - 20 cm panel.", applies_to=_is_booth,
                narrowed_by="a photograph of the booth's lamps"),
        _continuous("lamp_distance_m", "horizontal distance of the booth lamps from the pixel",
                    _BOOTH + "lamp_distance_m", _booth_field("lamp_distance_m"), 0.15, 0.50,
                    _number("lamp distance", "m", 0.0, None), "A choice; the paper gives no lamp position.",
                    applies_to=_is_booth,
                narrowed_by="a photograph of the booth from above, or a tape measure"),
        _continuous("lamp_height_above_top_m", "height of the booth lamps above the pixel top",
                    _BOOTH + "lamp_height_above_top_m", _booth_field("lamp_height_above_top_m"), 0.30, 0.80,
                    _number("lamp height", "m", 0.0, None, low_open=True), "A choice; the paper gives no lamp position.",
                    applies_to=_is_booth,
                narrowed_by="a photograph of the booth from the side, or a tape measure"),
        _continuous("lamp_azimuth_offset_deg", "turn of both booth lamps about the pixel from their azimuths",
                    _BOOTH + "lamp_azimuths_deg", _lamp_azimuth_offset, -45.0, 45.0,
                    _number("lamp turn", "deg", -180.0, 180.0), "A choice; the paper gives no lamp position.",
                    applies_to=_is_booth, nominal_value=lambda: 0.0,
                narrowed_by="a photograph of the booth from above"),
        _continuous("wall_reflectance", "reflectance of the booth room's walls", _BOOTH + "wall_reflectance",
                    _booth_field("wall_reflectance"), 0.05, 0.5, _number("wall reflectance", "ratio", 0.0, 0.99),
                    "ISO 3664 asks for a neutral matt surround of at most 60 % reflectance; dark to mid grey.",
                    applies_to=_is_booth,
                narrowed_by="a grey card reading of the booth's walls"),
        _continuous("hdri_rotation_deg", "turn of the classroom's environment map about the vertical",
                    "grasspixel.scene.lighting:classroom(rotation_deg)", _hdri_rotation, -180.0, 180.0,
                    _number("map rotation", "deg", -360.0, 360.0),
                    "The packaged interior map stands in for the paper's classroom; where its windows were is "
                    "unknown.", applies_to=_is_hdri,
                narrowed_by="an environment map (a mirror ball photograph) of the classroom at the pixel"),
        _discrete("hdri_stand_in", "what lights the classroom: the packaged map, or a uniform sky",
                  "grasspixel.scene.lighting:classroom", _hdri_stand_in, ("as-given", "uniform"),
                  lambda: ("as-given", "uniform"),
                  "The paper's own environment map is not available; a uniform sky brackets a room lit from "
                  "everywhere.", applies_to=_is_hdri, nominal_value=lambda: "as-given",
                narrowed_by="an environment map (a mirror ball photograph) of the classroom at the pixel"),
    ]

def _reference_parameters() -> list[Parameter]:
    """The parameters of the spectral reference photographs."""
    return [
        _discrete("reference_camera", "camera sensitivities of the spectral reference photographs",
                  _REFERENCE + "camera", _reference_field("camera"),
                  ("Nikon 5100 (NPL)", "CIE 1931 2 Degree Standard Observer"),
                  lambda: tuple(read_nominal("grasspixel.reference.camera:CAMERAS")),
                  "The paper's Nikon D7000 sensitivities are not published; a Nikon 5100 stands in "
                  "(docs/reference.md).", stage="reference",
                narrowed_by="the D7000's spectral sensitivities (a monochromator sweep of the camera)"),
        _discrete("reference_white_balance", "white balance of the spectral reference's raw development",
                  _REFERENCE + "white_balance", _reference_field("white_balance"), ("paper", "spot"),
                  _levels_of("grasspixel.reference.photograph:WHITE_BALANCES"),
                  "The paper names its white balance, not how it was set (docs/reference.md).", stage="reference",
                narrowed_by="the raw files' white-balance tags"),
    ]

def _registry() -> dict[str, Parameter]:
    """The parameters, in the order they are applied (the HDRI stand-in after the HDRI's rotation)."""
    groups = (_design_parameters, _material_parameters, _measurement_parameters, _room_parameters,
              _reference_parameters)
    return {p.name: p for group in groups for p in group()}


#: Every parameter by name: the only list of names.
PARAMETERS: dict[str, Parameter] = _registry()


def get_parameter(name: str) -> Parameter:
    """The registry's parameter ``name``, or an InputError listing the names.

    Examples
    --------
    >>> get_parameter("yellow_lean_mm").low
    1.5
    >>> get_parameter("yellow_leans")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: parameter: 'yellow_leans' is not a parameter of the registry; allowed: yellow_lean_mm, ...
    """
    if name not in PARAMETERS:
        raise InputError(f"parameter: {name!r} is not a parameter of the registry; allowed: {', '.join(PARAMETERS)}")
    return PARAMETERS[name]


def _check_level(parameter: Parameter, value: Any, allowed: Sequence[Any]) -> Any:
    """``value`` as the allowed level it equals (``3.0`` is the level ``3``)."""
    if isinstance(allowed, range):
        if (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
                and value == int(value) and int(value) in allowed):
            return int(value)
        raise InputError(f"{parameter.name}: level {value!r} is not allowed; allowed: an integer from "
                         f"{allowed.start} to {allowed.stop - 1}")
    for level in allowed:
        if value == level and not isinstance(value, bool):
            return level
    raise InputError(f"{parameter.name}: level {value!r} is not allowed; allowed: "
                     + ", ".join(repr(v) for v in allowed))


def parameter_range(name: str, low: Any = None, high: Any = None, levels: Sequence[Any] | None = None) -> ParameterRange:
    """The range a study gives ``name``: the registry's plausible range where nothing is given,
    else ``[low, high]`` (continuous) or ``levels`` (discrete), checked against the parameter's rule.

    ``low == high`` (or one level) holds the parameter at that value.

    Raises
    ------
    InputError
        An unknown name, a bound outside the rule, ``low > high``, levels for a continuous
        parameter (or bounds for a discrete one), a level that is not allowed, a repeated level.

    Examples
    --------
    >>> parameter_range("crop_size", 0.5, 0.9)
    ParameterRange(name='crop_size', low=0.5, high=0.9, levels=None)
    >>> parameter_range("crop_size", 0.5, 1.5)
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: crop_size (high): 1.5 is not allowed; expected a number > 0 and <= 1 (ratio)
    """
    parameter = get_parameter(name)
    if parameter.discrete:
        if low is not None or high is not None:
            raise InputError(f"{name}: a discrete parameter takes levels, not low/high; its levels are "
                             + ", ".join(repr(v) for v in parameter.levels))
        chosen = parameter.levels if levels is None else tuple(levels)
        if not chosen:
            raise InputError(f"{name}: levels: at least one level is needed")
        allowed = parameter.allowed_levels()
        checked = tuple(_check_level(parameter, v, allowed) for v in chosen)
        if len(set(checked)) != len(checked):
            raise InputError(f"{name}: levels {list(chosen)!r} repeat a level")
        return ParameterRange(name, levels=checked)
    if levels is not None:
        raise InputError(f"{name}: a continuous parameter takes low and high, not levels")
    low = parameter.low if low is None else low
    high = parameter.high if high is None else high
    lo = parameter.rule.check(f"{name} (low)", low)
    hi = parameter.rule.check(f"{name} (high)", high)
    if lo > hi:
        raise InputError(f"{name}: low {low!r} is above high {high!r}; expected low <= high")
    return ParameterRange(name, low=float(lo), high=float(hi))


def default_ranges(configuration: Configuration | None = None, stage: str = "twin") -> dict[str, ParameterRange]:
    """The plausible range of every parameter of ``stage`` that applies to ``configuration``
    (every one of the stage when None), in the registry's order."""
    if stage not in STAGES:
        raise InputError(f"stage: {stage!r}; allowed: {', '.join(STAGES)}")
    return {name: parameter_range(name) for name, p in PARAMETERS.items()
            if p.stage == stage and (configuration is None or p.applies(configuration))}


def apply_values(configuration: Configuration, values: Mapping[str, Any]) -> Configuration:
    """``configuration`` with every parameter of ``values`` set, in the registry's order."""
    for name in values:
        get_parameter(name)
    for name, parameter in PARAMETERS.items():
        if name in values:
            configuration = parameter.apply(configuration, values[name])
    return configuration


def validate_ranges(configuration: Configuration, ranges: Mapping[str, ParameterRange]) -> None:
    """Apply each range's ends (every level of a discrete one) to ``configuration`` alone, so that a
    value the design, the scene or the settings refuse fails before anything renders.

    Raises
    ------
    InputError
        Naming the parameter, the value and the refusing object's own message.
    """
    from grasspixel.errors import GrassPixelError

    for name, parameter_range_ in ranges.items():
        values = parameter_range_.levels if parameter_range_.discrete else (parameter_range_.low, parameter_range_.high)
        for value in values:
            try:
                get_parameter(name).apply(configuration, value)
            except GrassPixelError as error:
                raise InputError(f"{name}: {value!r} cannot be applied: {error}") from None


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _nominal_text(parameter: Parameter) -> str:
    value = parameter.nominal
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple):
        return ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    return str(value)


def _calibrating_section() -> list[str]:
    """The lines of docs/uncertainty.md's "Calibrating studies" (what the calibrating simulator does,
    and when a study is one)."""
    return [
        "## Calibrating studies",
        "",
        "A run calibrates the twin to the reference photographs (at the calibration lengths, Section 4.3)",
        "and sweeps the calibrated twin, so a value of the spectral reference (stage `reference` below: the",
        "camera's sensitivities, the white balance) changes the photographs, hence the calibrated materials,",
        "hence the level lengths. A *calibrating* study (`[uncertainty] calibrate = true`, docs/experiment.md;",
        "`grasspixel.uncertainty.simulators.CalibratingSimulator`) makes every simulation that way: the",
        "sample's values applied (the twin's to the twin, the reference's to the reference settings of",
        "`[synthetic_reference] kind = \"spectral\"`), the spectral photographs of the viewpoint made at the",
        "calibration lengths by the run's own photographer (`grasspixel.reference.photograph.spectral_reference`)",
        "and measured as photographs (at those lengths only: a run photographs every length, and as a",
        "photograph's sensor noise is drawn in sequence, the study's photograph at the last calibration",
        "length differs from the run's by its noise), the twin with the sample's twin values calibrated to",
        "them by the run's calibrator (`[calibration] method`; each viewpoint alone, the run's",
        "`per-viewpoint` mode, whatever the experiment's mode), then the calibrated twin swept, corrected to",
        "the reference chart as the run's",
        "sweep step corrects. The photographed pixel is the experiment's own (its design, materials and room)",
        "whatever the twin's values: the real pixel is what it is, the twin's values are guesses about it.",
        "Each distinct reference (camera, white balance) is photographed once per viewpoint (kept by",
        "`reference_key`), and a configuration met twice is calibrated once. The plan counts the calibration's",
        "renders in each sweep (at most: every point the calibrator may render) and the reference photographs'",
        "spectral renders apart; `bench/sensitivity.py --calibrate --measure classroom,3,0` prints the plan of",
        "the demo's six 0 deg viewpoints with the reference's parameters and its minutes from one simulation",
        "timed in parts (photographs, calibration, sweep). A calibration out of reach of the search ranges",
        "stops the study with the calibrator's one-line error.",
        "",
        "The choice: a study is calibrating exactly when it studies a parameter of stage `reference`, unless",
        "`calibrate` says otherwise (`calibrate = false` with a reference parameter is refused, and so is a",
        "calibrating study without a spectral reference to make). A study of twin parameters only stays",
        "uncalibrated by default: cheaper (no calibration per simulation), and what its bands mean is",
        "different. An uncalibrated band says how far the twin's own levels (prediction mode, the default",
        "scattering colours) move with a guess; a calibrating band says how far the levels of the twin",
        "calibrated to fixed photographs move with it, as the demo's and the paper's procedure chooses them.",
        "The calibration can absorb what the scattering colours can mimic, so the two bands of one guess",
        "may differ: a calibrating band is the one to put beside a calibrated run's mapping, an uncalibrated",
        "one beside a prediction.",
        "",
    ]


def uncertainty_markdown() -> str:
    """``docs/uncertainty.md``: the registry as one table (``tests/test_uncertainty_parameters.py``
    checks that the committed file is what this writes now).

    Write it with ``python -c "from grasspixel.uncertainty.parameters import write_uncertainty_docs;
    write_uncertainty_docs()"``.
    """
    lines = [
        "# Uncertainty: the values the paper never gave",
        "",
        "<!-- Generated by grasspixel.uncertainty.parameters.uncertainty_markdown(); do not edit by hand. -->",
        "",
        "Every value below was chosen or fitted by this project where the paper (Tanaka et al.) is silent.",
        "`grasspixel sensitivity EXPERIMENT.toml --out DIR` varies them over their plausible ranges and",
        "reports which level lengths hang on which guess (Morris screening, then Sobol indices; the",
        "`[uncertainty]` table of an experiment file sets the parameters and ranges, docs/experiment.md).",
        "The nominal value is read from the code (the column \"where\"), not copied; a range given in an",
        "experiment must obey the rule, else the command stops with one line (exit code 2).",
        "",
        "## The study",
        "",
        "At each viewpoint (`grasspixel.uncertainty.study`): Morris screening over every parameter whose",
        "range is more than one value (mu*: the mean absolute change of a level's chosen length, in mm,",
        "when the parameter moves across its whole range), then Sobol indices (Saltelli's scheme; S1 alone,",
        "ST with interactions) on the few whose mu* reaches `screening_share` of an output's largest, the",
        "others at the experiment's own value. The band of a length is its 5 - 95 % range over the Sobol",
        "simulations. Every simulation is a length sweep of the twin through the public sweep and the render",
        "cache; the mapping (Eq. 4) turns it into the level lengths. The files: `sensitivity.csv`,",
        "`bands.csv` and `next_measurements.csv` (docs/architecture.md, \"Tables\"), a tornado and a band",
        "chart per viewpoint in `figures/`, `study.json`.",
        "",
        *_calibrating_section(),
        "## The bands in a run",
        "",
        "`grasspixel run EXPERIMENT.toml --bands DIR/bands.csv` (or `[uncertainty] bands`), `grasspixel map",
        "LAB.csv --bands ...` and `grasspixel report RESULTS --bands ...` put each chosen length's band next",
        "to it, matched by viewpoint (environment, distance, angle) and level: in `mapping.csv`",
        "(`band_low_mm`, `band_high_mm`, `band_wider_than_two_steps`: wider than 2 x the sweep's length",
        "step) and in the report (\"9.75 mm, 9.00 - 10.50\" over the plausible designs, flagged when wider",
        "than two steps), with a \"What to photograph next\" table: the parameters ranked by their largest",
        "Morris mu* on a level, with the photograph or measurement of the last column below. A viewpoint",
        "the study did not visit says so. `bench/bands_paper.py DIR/bands.csv` compares a study's bands with",
        "the paper's data (Table 4's real lists, the CG choices of Section 5.3.2); the figures measured so",
        "far are in `bench/bands_2m.md`.",
        "",
        "## The parameters",
        "",
        "Stage `twin`: the parameter changes the twin's renders (every study applies it).",
        "Stage `reference`: it changes the spectral reference photographs only (`grasspixel.reference`),",
        "which only a calibrating study makes (above).",
        "",
        "| parameter | what | nominal | plausible range or levels | rule | stage | where | why | what would narrow it |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, p in PARAMETERS.items():
        span = "; ".join(str(v) for v in p.levels) if p.discrete else f"{p.low:g} .. {p.high:g}"
        if p.discrete:
            allowed = p.allowed_levels()
            rule = (f"an integer from {allowed.start} to {allowed.stop - 1}" if isinstance(allowed, range)
                    else "one of " + ", ".join(str(v) for v in allowed))
        else:
            rule = p.rule.allowed()
        where = p.where.replace(":", ".")
        lines.append(f"| `{name}` | {_cell(p.quantity)} | {_cell(_nominal_text(p))} | {_cell(span)} | {_cell(rule)} "
                     f"| {p.stage} | `{where}` | {_cell(p.reason)} | {_cell(p.narrowed_by)} |")
    return "\n".join(lines) + "\n"


def write_uncertainty_docs(path: Any = None) -> Any:
    """Write :func:`uncertainty_markdown` to ``path`` (default: the repository's docs/uncertainty.md)."""
    from pathlib import Path

    from grasspixel.fileio import write_text

    target = Path(__file__).resolve().parents[3] / "docs" / "uncertainty.md" if path is None else Path(path)
    return write_text(target, uncertainty_markdown())
