"""Materials of the grass pixel (Table 2 of the paper) as Mitsuba 3 BSDFs and media.

Both grasses are "sub-surface scattering materials because they are translucent and non-metallic"
(Section 4.1) with a glossy dielectric surface (Table 2):

============================  ===============  ===============
                              green grass (PP)  yellow grass (PLA)
============================  ===============  ===============
reflection model              Cook-Torrance     Cook-Torrance
reflection roughness          0.0429            0
index of refraction           1.518             1.49
sub-surface scattering radius 0.1               0.1
============================  ===============  ===============

Three renderings of that description are offered, chosen by ``GrassMaterials(model=...)``:

``"subsurface"`` (default: volumetric sub-surface scattering under a glossy dielectric coat)
    Each grass is a closed body filled with a ``homogeneous`` medium (isotropic phase function, the
    mean free path = the scattering radius: ``sigma_t = 1 / radius``), bounded by Mitsuba's
    ``thindielectric`` BSDF: the surface reflects specularly with the Fresnel reflectance of a
    dielectric and lets the rest through *without refraction* (an index-matched boundary), the
    way production random-walk sub-surface shaders such as Redshift's (the paper's renderer) put
    a reflection coat over the scattering volume. Rendered with ``volpath``, which treats such a
    boundary as index-matched: at every scattering event inside a blade it samples the lamps and
    the sky through the boundary (a shadow ray weighted by the coat's transmission) instead of
    waiting for a random path to leave the blade and hit a 10 cm lamp by chance. Measured at
    (1 m, 0 deg) in the ISO booth at 256 spp: 3.6 times less variance per sample than
    ``"refractive"`` (7 to 15 times at 8 spp) and 1.3 times cheaper per sample (``docs/scene.md``). ``thindielectric`` models the two interfaces of a thin clear
    sheet (reflectance ``2 R / (1 + R)``), so the coat is given the index :func:`coat_ior` whose
    sheet reflectance at normal incidence equals one interface of Table 2's index (1.49 -> 1.327,
    1.518 -> 1.345); the angular rise of the Fresnel term is kept. The coat is smooth: Table 2's
    yellow roughness is 0 anyway, the green's 0.0429 is not represented (the ``"refractive"`` model
    keeps it).

``"refractive"`` (the same medium behind a refracting rough dielectric interface)
    A ``roughdielectric`` boundary (Beckmann microfacets, the Cook-Torrance distribution of Table 2,
    ``alpha`` = the table's roughness: the value comes from Ngan et al.'s Cook-Torrance fits
    [NDM05], whose parameter is the Beckmann slope ``m = alpha``) enclosing the same medium. The
    yellow grass's roughness 0 is rendered as ``alpha = MIN_ALPHA = 1e-4``, the smallest value
    Mitsuba's microfacet distribution accepts (it clamps anything smaller to 1e-4 itself), so the
    surface is optically smooth. Exact refraction and total internal reflection trap light inside
    a blade (paths of hundreds of events) and block light sampling from inside: noisy and slow,
    kept for comparison.

``"thin"`` (cheaper, surfaces only)
    A surface-only translucent model on the same meshes, rendered with the ordinary ``path``
    integrator: ``blendbsdf`` of (a) a two-sided ``roughplastic`` (the glossy dielectric surface of
    Table 2, same IOR and Beckmann alpha, over a Lambertian base of colour
    :func:`scattering_color_to_albedo`) and (b) a pure diffuse transmitter of the same colour
    (``principledthin`` with ``diff_trans = 2``), with weight ``thin_yellow_transmission`` /
    ``thin_green_transmission`` (0.25 and 0.5): the fraction of the diffusely scattered light
    that leaves through the far side of a blade (0.25 matches a 1 mm slab of the refractive
    yellow to dE00 1.4). (``principledthin`` alone has no specular reflection
    unless it also transmits specularly, hence the blend.) It cannot represent light that crosses a
    blade unscattered, which the sub-surface models do for blades thinner than a few mean free
    paths.

The calibrated parameter is each grass's RGB *scattering colour* (Section 4.2, Table 1: ``M_Y`` and
``M_G``); the paper's GA searches it in [0, 2] per channel (Section 5.1.2). Redshift does not
document how its scattering colour maps to the medium, so this module defines a monotone mapping and
states it (:func:`scattering_color_to_albedo`, :func:`single_scattering_albedo`):

1. colour ``c`` to the *multiple-scattering albedo* ``A`` (the diffuse reflectance that a thick
   slab of the medium would have without its surface): ``A = 1 - (1 - A1) ** c`` with
   ``A1 = reference_albedo = 0.8``. So ``c = 0`` is black (A = 0), ``c = 1`` gives A = 0.8,
   ``c = 2`` gives A = 0.96: monotone, brighter with ``c``, always below 1;
2. ``A`` to the medium's single-scattering albedo ``alpha_ss`` with the inversion of Chiang, Kutz and
   Burley [CKB16], ``alpha_ss = 1 - (4.09712 + 4.20863 A - sqrt(9.59217 + 41.6808 A + 17.7126 A^2))^2``,
   which is 0 at A = 0, increases monotonically and stays below 1 for A < 1. The fit was made
   for an index-matched semi-infinite medium, which is what the default model's boundary is.

With the 0.1 mm mean free path a yellow blade is 6 to 9 optical depths thick (a green blade only
1) and light takes tens to hundreds of scattering events before leaving a bright medium
(``alpha_ss`` = 0.9906 at c = 1): the path depth must be large (:data:`MODEL_PATH_DEPTHS`), or
energy is lost and the grass renders dark (``tests/test_scene_materials.py`` renders a 1 mm slab
of colour 1 under a uniform white sky at depths 16 to 4096 for both media models; the figures are
in ``docs/scene.md``).

Media need millimetre scene units: Mitsuba offsets every spawned ray by about 1e-4 scene units
times (1 + |p|), i.e. 0.1 mm in metres, as much as a blade's thickness.
:func:`grasspixel.scene.build_scene` therefore hands Mitsuba millimetres around the pixel top
(``part_to_mitsuba(part, scene_unit_m=1e-3)`` gives ``sigma_t`` per mm).

The other parts: the pin is black PLA (``roughplastic``, diffuse reflectance 0.03, IOR 1.49, GGX
alpha 0.3); the frame is rough aluminium (``roughconductor``, material "Al", GGX alpha 0.25).

References
----------
[NDM05] A. Ngan, F. Durand, W. Matusik, Experimental analysis of BRDF models, EGSR 2005.
[CKB16] M. J.-Y. Chiang, P. Kutz, B. Burley, Practical and controllable subsurface scattering for
production path tracing, ACM SIGGRAPH 2016 Talks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = [
    "MIN_ALPHA",
    "SCATTERING_COLOR_RANGE",
    "MATERIAL_MODELS",
    "MEDIA_MODELS",
    "MODEL_PATH_DEPTHS",
    "coat_ior",
    "scattering_color_to_albedo",
    "single_scattering_albedo",
    "GrassMaterials",
]

#: Smallest microfacet alpha Mitsuba accepts (its MicrofacetDistribution clamps to 1e-4).
MIN_ALPHA = 1e-4
#: Search range of the scattering colour per channel (Section 5.1.2).
SCATTERING_COLOR_RANGE = (0.0, 2.0)
#: Rendering models of the grasses (the first is the default).
MATERIAL_MODELS = ("subsurface", "refractive", "thin")
#: The models whose grasses are filled with a scattering medium (rendered with ``volpath``).
MEDIA_MODELS = ("subsurface", "refractive")
#: (max_depth, rr_depth) per model: path depth and the depth where Russian roulette starts,
#: measured to converge (``docs/scene.md``).
MODEL_PATH_DEPTHS = {"subsurface": (1024, 256), "refractive": (1024, 256), "thin": (32, 5)}

_PARTS = ("yellow", "green", "pin", "frame")


def _color(name: str, value: ArrayLike) -> tuple[float, float, float]:
    try:
        array = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name}: {value!r} is not an RGB triplet of numbers") from None
    if array.size != 3 or not np.all(np.isfinite(array)):
        raise InputError(f"{name}: {value!r} must be three finite numbers (R, G, B)")
    low, high = SCATTERING_COLOR_RANGE
    if np.any(array < low) or np.any(array > high):
        raise InputError(
            f"{name}: {tuple(array.tolist())} is outside the allowed range [{low}, {high}] per channel"
        )
    return tuple(float(v) for v in array)


def coat_ior(ior: float) -> float:
    """Index of a ``thindielectric`` coat whose normal-incidence reflectance is one interface's.

    A thin dielectric sheet reflects ``R' = 2 R / (1 + R)`` of the light (both faces, with their
    inter-reflections), where ``R = ((n - 1) / (n + 1))^2``. The default sub-surface model uses the
    sheet as the boundary of a blade, which has one interface, so it is given the index ``n'``
    with ``R'(n') = R(ior)``: ``R_e = R / (2 - R)``, ``n' = (1 + sqrt(R_e)) / (1 - sqrt(R_e))``.

    Parameters
    ----------
    ior
        Index of refraction of the material (Table 2), > 1.

    Returns
    -------
    float
        The coat's index, between 1 and ``ior``.

    Examples
    --------
    >>> round(coat_ior(1.49), 4), round(coat_ior(1.518), 4)
    (1.327, 1.3447)
    """
    n = float(ior)
    if not (math.isfinite(n) and n > 1.0):
        raise InputError(f"ior: {ior!r} must be a finite number > 1")
    single = ((n - 1.0) / (n + 1.0)) ** 2
    root = math.sqrt(single / (2.0 - single))
    return (1.0 + root) / (1.0 - root)


def scattering_color_to_albedo(color: ArrayLike, reference_albedo: float = 0.8) -> NDArray[np.float64]:
    """Multiple-scattering albedo ``A = 1 - (1 - reference_albedo) ** color`` of a scattering colour.

    Parameters
    ----------
    color
        Scattering colour(s), any shape, values in [0, 2].
    reference_albedo
        The albedo of colour 1, in (0, 1).

    Returns
    -------
    ndarray
        ``A`` in [0, 1), same shape: 0 at colour 0, ``reference_albedo`` at 1, increasing.

    Examples
    --------
    >>> scattering_color_to_albedo([0.0, 0.5, 1.0, 2.0]).round(4).tolist()
    [0.0, 0.5528, 0.8, 0.96]
    """
    if not 0.0 < reference_albedo < 1.0:
        raise InputError(f"reference_albedo: {reference_albedo!r} must lie in (0, 1)")
    c = np.asarray(color, dtype=np.float64)
    return 1.0 - (1.0 - reference_albedo) ** c


def single_scattering_albedo(multiple_scattering_albedo: ArrayLike) -> NDArray[np.float64]:
    """Single-scattering albedo of a medium whose thick-slab diffuse albedo is ``A`` [CKB16].

    Examples
    --------
    >>> single_scattering_albedo([0.0, 0.5, 0.8, 0.96]).round(5).tolist()
    [0.0, 0.91171, 0.99059, 0.99969]
    """
    a = np.clip(np.asarray(multiple_scattering_albedo, dtype=np.float64), 0.0, 1.0)
    inner = 4.09712 + 4.20863 * a - np.sqrt(9.59217 + 41.6808 * a + 17.7126 * a * a)
    # The fit leaves 1e-5 at A = 0; colour 0 is meant to be black.
    return np.where(a > 0.0, np.clip(1.0 - inner * inner, 0.0, 1.0), 0.0)


def _rgb(value) -> dict:
    return {"type": "rgb", "value": [float(v) for v in np.asarray(value).reshape(3)]}


@dataclass(frozen=True)
class GrassMaterials:
    """Materials of every part of the pixel; the grasses' scattering colours are calibrated.

    Parameters
    ----------
    yellow_scattering_color, green_scattering_color
        RGB scattering colours ``M_Y`` and ``M_G`` in [0, 2] per channel; defaults are the centres
        of the paper's GA ranges, yellow (1, 1, 0) and green (0.5, 1, 0.5).
    model
        ``"subsurface"`` (homogeneous medium under a thin-dielectric coat, ``volpath``; default),
        ``"refractive"`` (the medium behind a rough dielectric interface, ``volpath``) or
        ``"thin"`` (surfaces only, ``path``); see the module docstring.
    scattering_radius_mm
        Mean free path inside both grasses (Table 2: 0.1).
    yellow_roughness, yellow_ior, green_roughness, green_ior
        Table 2 (roughness is the Beckmann alpha; 0 is rendered as :data:`MIN_ALPHA`).
    reference_albedo
        Multiple-scattering albedo of scattering colour 1 (see the module docstring).
    thin_yellow_transmission, thin_green_transmission
        Thin model: fraction of the diffusely scattered light transmitted through a blade, [0, 1].
    thin_yellow_clear_fraction, thin_green_clear_fraction
        Thin model: fraction of the light crossing a blade unscattered (a ``null`` BSDF in the
        blend), [0, 1]; 0.5 for the 0.1 mm green blades (one mean free path thick).
    pin_reflectance, frame_alpha
        Black PLA pin diffuse reflectance; aluminium frame GGX roughness.

    Examples
    --------
    >>> materials = GrassMaterials()
    >>> materials.yellow_albedo.round(4).tolist()
    [0.9906, 0.9906, 0.0]
    >>> GrassMaterials(green_scattering_color=(0.5, 2.5, 0.5))
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: green_scattering_color: (0.5, 2.5, 0.5) is outside the allowed range [0.0, 2.0] per channel
    """

    yellow_scattering_color: tuple[float, float, float] = (1.0, 1.0, 0.0)
    green_scattering_color: tuple[float, float, float] = (0.5, 1.0, 0.5)
    model: str = "subsurface"
    scattering_radius_mm: float = 0.1
    yellow_roughness: float = 0.0
    yellow_ior: float = 1.49
    green_roughness: float = 0.0429
    green_ior: float = 1.518
    reference_albedo: float = 0.8
    thin_yellow_transmission: float = 0.25
    thin_green_transmission: float = 0.5
    thin_yellow_clear_fraction: float = 0.0
    thin_green_clear_fraction: float = 0.5
    pin_reflectance: float = 0.03
    frame_alpha: float = 0.25

    def __post_init__(self) -> None:
        for name in ("yellow_scattering_color", "green_scattering_color"):
            object.__setattr__(self, name, _color(name, getattr(self, name)))
        if self.model not in MATERIAL_MODELS:
            raise InputError(f"model: {self.model!r} is not a material model; allowed: {', '.join(MATERIAL_MODELS)}")
        checks = {
            "scattering_radius_mm": (0.0, math.inf, False),
            "yellow_roughness": (0.0, 1.0, True),
            "green_roughness": (0.0, 1.0, True),
            "yellow_ior": (1.0, 3.0, False),
            "green_ior": (1.0, 3.0, False),
            "reference_albedo": (0.0, 1.0, False),
            "thin_yellow_transmission": (0.0, 1.0, True),
            "thin_green_transmission": (0.0, 1.0, True),
            "thin_yellow_clear_fraction": (0.0, 1.0, True),
            "thin_green_clear_fraction": (0.0, 1.0, True),
            "pin_reflectance": (0.0, 1.0, True),
            "frame_alpha": (0.0, 1.0, False),
        }
        for name, (low, high, closed) in checks.items():
            value = getattr(self, name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise InputError(f"{name}: {value!r} is not a number") from None
            ok = math.isfinite(number) and (
                (low <= number <= high) if closed else (low < number < high or (high == 3.0 and number == 3.0))
            )
            if not ok:
                bounds = f"[{low}, {high}]" if closed else f"({low}, {high})"
                raise InputError(f"{name}: {value!r} is outside the allowed range {bounds}")
            object.__setattr__(self, name, number)

    # --- derived quantities -------------------------------------------------------------------
    def albedo(self, part: str) -> NDArray[np.float64]:
        """Multiple-scattering albedo ``A`` of ``"yellow"`` or ``"green"`` (the thin model's colour)."""
        return scattering_color_to_albedo(self._scattering_color(part), self.reference_albedo)

    def medium_albedo(self, part: str) -> NDArray[np.float64]:
        """Single-scattering albedo of the medium of ``"yellow"`` or ``"green"``."""
        return single_scattering_albedo(self.albedo(part))

    @property
    def yellow_albedo(self) -> NDArray[np.float64]:
        """Single-scattering albedo of the yellow grass's medium."""
        return self.medium_albedo("yellow")

    @property
    def green_albedo(self) -> NDArray[np.float64]:
        """Single-scattering albedo of the green grass's medium."""
        return self.medium_albedo("green")

    @property
    def sigma_t_per_m(self) -> float:
        """Extinction coefficient of both media in 1/m (world units are metres)."""
        return 1.0 / (self.scattering_radius_mm * 1e-3)

    @property
    def uses_media(self) -> bool:
        """Whether the grasses are filled with a scattering medium (the sub-surface models)."""
        return self.model in MEDIA_MODELS

    @property
    def integrator(self) -> str:
        """The Mitsuba integrator the model needs."""
        return "volpath" if self.uses_media else "path"

    @property
    def default_max_depth(self) -> int:
        """Path depth that converges for this model."""
        return MODEL_PATH_DEPTHS[self.model][0]

    @property
    def default_rr_depth(self) -> int:
        """Depth at which Russian roulette starts for this model."""
        return MODEL_PATH_DEPTHS[self.model][1]

    def _scattering_color(self, part: str) -> tuple[float, float, float]:
        if part == "yellow":
            return self.yellow_scattering_color
        if part == "green":
            return self.green_scattering_color
        raise InputError(f"part: {part!r} has no scattering colour; allowed: yellow, green")

    def _surface(self, part: str) -> tuple[float, float]:
        if part == "yellow":
            return max(self.yellow_roughness, MIN_ALPHA), self.yellow_ior
        return max(self.green_roughness, MIN_ALPHA), self.green_ior

    # --- Mitsuba ------------------------------------------------------------------------------
    def part_to_mitsuba(self, part: str, scene_unit_m: float = 1.0) -> dict:
        """``{"bsdf": {...}}`` plus ``"interior": {...}`` for a grass in the sub-surface model.

        ``part`` is one of ``"yellow"``, ``"green"``, ``"pin"``, ``"frame"`` (the keys of
        :attr:`grasspixel.pixel.PixelGeometry.parts`). Plain dictionaries, valid in every variant.
        ``scene_unit_m`` is the length of Mitsuba's scene unit (``sigma_t`` is per scene unit):
        :func:`grasspixel.scene.build_scene` renders in millimetres (1e-3).
        """
        if part not in _PARTS:
            raise InputError(f"part: {part!r} is not a pixel part; allowed: {', '.join(_PARTS)}")
        if part == "pin":
            return {
                "bsdf": {
                    "type": "roughplastic",
                    "distribution": "ggx",
                    "alpha": 0.3,
                    "int_ior": 1.49,
                    "ext_ior": 1.0,
                    "diffuse_reflectance": _rgb([self.pin_reflectance] * 3),
                    "nonlinear": False,
                }
            }
        if part == "frame":
            return {
                "bsdf": {
                    "type": "roughconductor",
                    "material": "Al",
                    "distribution": "ggx",
                    "alpha": self.frame_alpha,
                }
            }
        alpha, ior = self._surface(part)
        if self.model == "thin":
            return self._thin_surface(part, alpha, ior)
        if self.model == "subsurface":
            boundary = {"type": "thindielectric", "int_ior": coat_ior(ior), "ext_ior": 1.0}
        else:
            boundary = {
                "type": "roughdielectric",
                "distribution": "beckmann",
                "alpha": alpha,
                "int_ior": ior,
                "ext_ior": 1.0,
            }
        return {
            "bsdf": boundary,
            "interior": {
                "type": "homogeneous",
                "albedo": _rgb(self.medium_albedo(part)),
                "sigma_t": self.sigma_t_per_m * float(scene_unit_m),
                "scale": 1.0,
                "phase": {"type": "isotropic"},
            },
        }

    def _thin_surface(self, part: str, alpha: float, ior: float) -> dict:
        """The thin model's grass surface: a rough plastic reflection blended with a diffuse
        transmission, and a clear fraction (``null``) of the blade's area."""
        color = _rgb(self.albedo(part))
        weight = self.thin_yellow_transmission if part == "yellow" else self.thin_green_transmission
        surface = {
            "bsdf": {
                "type": "blendbsdf",
                "weight": weight,
                "reflection": {
                    "type": "twosided",
                    "surface": {
                        "type": "roughplastic",
                        "distribution": "beckmann",
                        "alpha": alpha,
                        "int_ior": ior,
                        "ext_ior": 1.0,
                        "diffuse_reflectance": color,
                        "nonlinear": False,
                    },
                },
                "transmission": {
                    "type": "principledthin",
                    "base_color": color,
                    "diff_trans": 2.0,
                    "spec_trans": 0.0,
                    "roughness": 1.0,
                    "eta": ior,
                },
            }
        }
        clear = self.thin_yellow_clear_fraction if part == "yellow" else self.thin_green_clear_fraction
        if clear > 0.0:
            surface = {
                "bsdf": {"type": "blendbsdf", "weight": clear, "a": surface["bsdf"], "b": {"type": "null"}}
            }
        return surface

    def parameter_values(self, shape_ids: dict[str, str] | None = None) -> dict[str, list[float]]:
        """Values to write into ``mi.traverse(scene)`` when only the scattering colours change.

        ``shape_ids`` maps ``"yellow"``/``"green"`` to the shapes' ids in the scene (default
        ``pixel_yellow``/``pixel_green``, those of :func:`grasspixel.scene.build_scene`). Keys are
        Mitsuba parameter names: ``<id>.interior_medium.albedo.value.value`` (sub-surface) or
        the two colour entries of the thin model's blend (both set to the same colour).
        """
        ids = shape_ids or {"yellow": "pixel_yellow", "green": "pixel_green"}
        values = {}
        for part in ("yellow", "green"):
            if self.uses_media:
                key = f"{ids[part]}.interior_medium.albedo.value.value"
                values[key] = self.medium_albedo(part).tolist()
            else:
                color = self.albedo(part).tolist()
                clear = self.thin_yellow_clear_fraction if part == "yellow" else self.thin_green_clear_fraction
                prefix = f"{ids[part]}.bsdf." + ("bsdf_0." if clear > 0.0 else "")
                values[prefix + "bsdf_0.brdf_0.diffuse_reflectance.value"] = color
                values[prefix + "bsdf_1.base_color.value"] = color
        return values

    def with_scattering_colors(self, yellow: ArrayLike, green: ArrayLike) -> "GrassMaterials":
        """A copy with other scattering colours (validated)."""
        from dataclasses import replace

        return replace(self, yellow_scattering_color=tuple(np.asarray(yellow, float).reshape(-1)),
                       green_scattering_color=tuple(np.asarray(green, float).reshape(-1)))

    def describe(self) -> dict:
        """JSON-able description of every parameter (for manifests and cache keys)."""
        return {
            "model": self.model,
            "yellow_scattering_color": list(self.yellow_scattering_color),
            "green_scattering_color": list(self.green_scattering_color),
            "scattering_radius_mm": self.scattering_radius_mm,
            "yellow_roughness": self.yellow_roughness,
            "yellow_ior": self.yellow_ior,
            "green_roughness": self.green_roughness,
            "green_ior": self.green_ior,
            "reference_albedo": self.reference_albedo,
            "thin_yellow_transmission": self.thin_yellow_transmission,
            "thin_green_transmission": self.thin_green_transmission,
            "thin_yellow_clear_fraction": self.thin_yellow_clear_fraction,
            "thin_green_clear_fraction": self.thin_green_clear_fraction,
            "pin_reflectance": self.pin_reflectance,
            "frame_alpha": self.frame_alpha,
            "mapping": "A = 1 - (1 - reference_albedo)**c; alpha_ss = CKB16 inversion; sigma_t = 1/radius",
            "boundary": {"subsurface": "thindielectric coat, index coat_ior(ior)",
                         "refractive": "roughdielectric (beckmann)", "thin": "blendbsdf"}[self.model],
        }
