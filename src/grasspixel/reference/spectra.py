"""Spectra of the simulated photographs: the booth's LED, the grasses, the charts.

Everything here is a spectral distribution sampled on :data:`WAVELENGTHS_NM` (380 to 780 nm every
5 nm, the range of the camera sensitivities of :mod:`grasspixel.reference.camera`; outside it the
simulated camera sees nothing).

Light
    The ISO 3664 booth's lamps (ECL-LD2EGN-L3A: "5000 K, Ra > 95", Section 5.1.1) are modelled as a
    phosphor-converted white LED (:func:`phosphor_led_spd`): an InGaN blue pump plus a broad
    green-yellow and a broad red phosphor band, each a Gaussian in wavelength. The band centres
    and widths are :data:`BOOTH_LED`'s (chosen in a grid search for the highest CIE 13.3 Ra at
    5000 K); the two phosphor weights are solved so that the chromaticity lies on the Planckian
    locus at 5000 K (Duv = 0). :func:`light_check` measures CCT (Ohno 2013) and Ra with
    colour-science: 5000 K, Ra 97.9. The classroom is an HDRI lit by ceiling lamps
    (:func:`classroom_lamp_spd`, CIE F3 "white" halophosphate fluorescent, 3450 K, Ra 57; why this
    one: :data:`CLASSROOM_LAMP`): each texel's RGB, white-balanced to the map's mean sky colour, is
    upsampled by Mitsuba to a reflectance-like Jakob-Hanika spectrum, the room's tint, and lit by
    the lamp instead of Mitsuba's CIE D65 (see :mod:`grasspixel.reference.spectral`). Other HDRIs
    (the park's daylight) keep Mitsuba's D65 (:func:`hdri_light_spd`).

Grass (the hidden truth of the reference)
    Multiple-scattering albedo curves ``A(lambda)`` (the quantity the twin's scattering colour maps
    to, :func:`grasspixel.scene.materials.scattering_color_to_albedo`):
    the dyed yellow polylactide absorbs below an edge and reflects above it, a logistic step
    (:func:`logistic_step_albedo`), as yellow azo dyes do; the green polypropylene has a
    reflectance peak in the green over a floor and rises again in the near infrared, as
    phthalocyanine-green pigmented plastics do (:func:`green_peak_albedo`). Their parameters
    (:data:`YELLOW_PLA`, :data:`GREEN_PP`) were chosen, not fitted, within two limits measured
    with the demo (docs/reference.md, "Grass albedo"): the photographed pixel must be mappable,
    dE00(0, 15) >= 12, at (1, 2, 3 m, 0 deg) in both rooms as the paper's real pixel was, and the
    RGB twin must be able to match it inside the paper's GA search ranges (a brighter yellow, 0.95,
    or a bluer green, peaking at 490 - 500 nm, put the measured colours out of their reach). They
    are near the demo's hidden RGB albedos (scattering colours (1.0, 0.7, 0.0) and (0.0, 1.2, 1.0)),
    not equal to them: an RGB albedo with a channel at 0 is no smooth spectrum's.

Charts
    ColorChecker Classic: colour-science's published "BabelColor Average" spectra.
    SpyderCheckr 24: no spectra are published; they are recovered from the datasheet Lab (D50)
    with Otsu, Yamamoto and Hachisuka's method (``colour.XYZ_to_sd(method="Otsu 2018")``: a
    clustered principal-component basis of measured reflectances, so the spectra have the shapes
    of real surface colours rather than the sigmoids Mitsuba upsamples RGB to; 0.3 s for 24 patches,
    Jakob-Hanika took 14 s); ``tests/test_reference.py`` checks that they give back the datasheet
    Lab under D50 (dE00 below 0.01).

References
----------
:cite:`OYH18` H. Otsu, M. Yamamoto, T. Hachisuka, Reproducing spectral reflectances from
tristimulus colours, Computer Graphics Forum 37(6), 2018.
:cite:`JH19` W. Jakob, J. Hanika, A low-dimensional function space for efficient spectral
upsampling, Computer Graphics Forum 38(2), 2019 (Mitsuba's RGB upsampling).
:cite:`CIE13` CIE 13.3-1995, Method of measuring and specifying colour rendering properties of
light sources.
:cite:`CIE15` CIE 15:2004, Colorimetry, 3rd edition (Table T.8: the F-series fluorescent
illuminants; F3: 3450 K, Ra 57).
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = [
    "WAVELENGTHS_NM",
    "LedModel",
    "BOOTH_LED",
    "phosphor_led_spd",
    "booth_led_spd",
    "CLASSROOM_LAMP",
    "cie_illuminant_spd",
    "classroom_lamp_spd",
    "hdri_light_spd",
    "light_check",
    "LogisticAlbedo",
    "PeakAlbedo",
    "YELLOW_PLA",
    "GREEN_PP",
    "logistic_step_albedo",
    "green_peak_albedo",
    "grass_albedo",
    "chart_reflectances",
    "spectrum_xyz",
    "reflectance_lab",
    "illuminant_spd",
]

#: Wavelength grid of every spectrum of the reference (nm).
WAVELENGTHS_NM: NDArray[np.float64] = np.arange(380.0, 781.0, 5.0)


def _shape():
    import colour

    return colour.SpectralShape(float(WAVELENGTHS_NM[0]), float(WAVELENGTHS_NM[-1]), 5.0)


def _on_grid(sd) -> NDArray[np.float64]:
    """Values of a colour-science distribution on :data:`WAVELENGTHS_NM` (constant extrapolation)."""
    return np.asarray(sd.copy().align(_shape()).values, dtype=np.float64)


def _gauss(center_nm: float, fwhm_nm: float) -> NDArray[np.float64]:
    sigma = fwhm_nm / (2.0 * np.sqrt(2.0 * np.log(2.0)))
    return np.exp(-0.5 * ((WAVELENGTHS_NM - center_nm) / sigma) ** 2)


# --------------------------------------------------------------------------- light


@dataclass(frozen=True)
class LedModel:
    """A phosphor-converted white LED: blue pump + green-yellow and red phosphor Gaussians.

    Parameters
    ----------
    cct_k
        Correlated colour temperature the phosphor weights are solved for (on the Planckian locus).
    pump_nm, pump_fwhm_nm
        InGaN blue emission (450-460 nm, 20 nm wide in commercial dies).
    green_nm, green_fwhm_nm, red_nm, red_fwhm_nm
        Phosphor bands: broad (100-150 nm) as LuAG/YAG and nitride phosphors are; broader bands
        fill the spectrum and raise the colour rendering index.
    """

    cct_k: float = 5000.0
    pump_nm: float = 455.0
    pump_fwhm_nm: float = 20.0
    green_nm: float = 525.0
    green_fwhm_nm: float = 140.0
    red_nm: float = 650.0
    red_fwhm_nm: float = 120.0


#: The booth's LED (5000 K, Ra > 95): band centres and widths from a grid search for the highest Ra.
BOOTH_LED = LedModel()


def _xyz_of(values: NDArray[np.float64]) -> NDArray[np.float64]:
    import colour

    sd = colour.SpectralDistribution(dict(zip(WAVELENGTHS_NM, values)))
    return np.asarray(colour.sd_to_XYZ(sd), dtype=np.float64)


@functools.lru_cache(maxsize=8)
def _led_values(model: LedModel) -> tuple[float, ...]:
    import colour
    from scipy.optimize import least_squares

    pump = _gauss(model.pump_nm, model.pump_fwhm_nm)
    green = _gauss(model.green_nm, model.green_fwhm_nm)
    red = _gauss(model.red_nm, model.red_fwhm_nm)
    target = colour.temperature.CCT_to_uv_Ohno2013(np.array([model.cct_k, 0.0]))

    def residual(weights):
        xy = colour.XYZ_to_xy(_xyz_of(pump + weights[0] * green + weights[1] * red))
        return (colour.xy_to_UCS_uv(xy) - target) * 1e3

    weights = least_squares(residual, [1.0, 1.0], bounds=(0.0, 100.0)).x
    if np.max(np.abs(residual(weights))) > 1e-3:
        raise InputError(f"led model {model}: no phosphor weights reach {model.cct_k} K on the Planckian locus")
    values = pump + weights[0] * green + weights[1] * red
    return tuple((values / values.max()).tolist())


def phosphor_led_spd(model: LedModel = BOOTH_LED) -> NDArray[np.float64]:
    """Relative spectral power of a phosphor-converted white LED (peak 1) on :data:`WAVELENGTHS_NM`.

    Examples
    --------
    >>> spd = phosphor_led_spd()
    >>> spd.shape, float(spd.max())
    ((81,), 1.0)
    """
    return np.array(_led_values(model))


def booth_led_spd() -> NDArray[np.float64]:
    """The ISO 3664 booth's LED (:data:`BOOTH_LED`)."""
    return phosphor_led_spd(BOOTH_LED)


#: The classroom's ceiling lamps: CIE F3, the "white" halophosphate fluorescent tube (3450 K, Ra 57 in
#: CIE 15:2004). The paper says only that it white-balanced the classroom at 3503 K with a tint of
#: 0.755, a strong cut of the green multiplier: a greenish light near 3500 K. Of the CIE fluorescent
#: and LED illuminants colour-science ships, F3 is the nearest to 3503 K, and seen by the stand-in
#: camera it is the greenest of the candidates near 3500 K (a spot white balance on it is 3275 K, tint
#: 0.924; a 3500 K phosphor LED of Ra 96 is 3512 K, tint 1.010; F11/F12 triphosphors: 3876 K / 0.968
#: and 2858 K / 0.958): halophosphate tubes, with their mercury lines, are what old classrooms have.
CLASSROOM_LAMP = "FL3"


def cie_illuminant_spd(name: str) -> NDArray[np.float64]:
    """Relative spectral power (peak 1) of one of colour-science's CIE illuminants on :data:`WAVELENGTHS_NM`.

    Examples
    --------
    >>> round(light_check(cie_illuminant_spd("FL3"))["cct_k"], -1)
    3450.0
    """
    import colour

    if name not in colour.SDS_ILLUMINANTS:
        raise InputError(f"illuminant: {name!r} is not one of colour-science's illuminants "
                         f"(for example FL3, FL11, LED-B3, D50)")
    values = _on_grid(colour.SDS_ILLUMINANTS[name])
    return values / values.max()


def classroom_lamp_spd() -> NDArray[np.float64]:
    """The classroom's ceiling lamps (:data:`CLASSROOM_LAMP`), peak 1."""
    return cie_illuminant_spd(CLASSROOM_LAMP)


def hdri_light_spd(environment_name: str) -> NDArray[np.float64] | None:
    """The light an HDRI environment's texels are lit by, or None for Mitsuba's CIE D65.

    The room's record says (:attr:`grasspixel.scene.lighting.Room.lamp`): the classroom's is
    ``"cie_f3"``, :func:`classroom_lamp_spd`; other maps (the park, a user's HDRI) are daylight,
    which Mitsuba's D65 upsampling already is.
    """
    from grasspixel.scene.lighting import room_for

    lamp = room_for(environment_name).lamp
    return {"cie_f3": classroom_lamp_spd}[lamp]() if lamp is not None else None


def light_check(spd: ArrayLike) -> dict[str, float]:
    """CCT (K, Ohno 2013), Duv and CIE 13.3 general colour rendering index Ra of a light.

    Examples
    --------
    >>> check = light_check(booth_led_spd())
    >>> round(check["cct_k"]), check["ra"] > 95
    (5000, True)
    """
    import colour

    values = np.asarray(spd, dtype=np.float64)
    sd = colour.SpectralDistribution(dict(zip(WAVELENGTHS_NM, values)))
    uv = colour.xy_to_UCS_uv(colour.XYZ_to_xy(colour.sd_to_XYZ(sd)))
    cct, duv = colour.uv_to_CCT(uv, method="Ohno 2013")
    return {"cct_k": float(cct), "duv": float(duv), "ra": float(colour.colour_rendering_index(sd))}


def illuminant_spd(cct_k: float) -> NDArray[np.float64]:
    """The illuminant a raw developer assumes at ``cct_k``: CIE daylight from 4000 K, Planck below.

    RawTherapee's convention (a blackbody below 4000 K, the CIE daylight series above); peak 1.

    Examples
    --------
    >>> illuminant_spd(3503).argmax() > illuminant_spd(6500).argmax()
    True
    """
    import colour

    cct = float(cct_k)
    if not 1000.0 <= cct <= 25000.0:
        raise InputError(f"cct_k: {cct_k!r} is outside the allowed range [1000, 25000] K")
    if cct >= 4000.0:
        xy = colour.temperature.CCT_to_xy_CIE_D(cct)
        sd = colour.sd_CIE_illuminant_D_series(xy)
    else:
        sd = colour.sd_blackbody(cct, _shape())
    values = _on_grid(sd)
    return values / values.max()


# --------------------------------------------------------------------------- grass


@dataclass(frozen=True)
class LogisticAlbedo:
    """A logistic absorption edge: ``low + (high - low) / (1 + exp(-(lambda - edge_nm) / width_nm))``."""

    low: float
    high: float
    edge_nm: float
    width_nm: float


@dataclass(frozen=True)
class PeakAlbedo:
    """A reflectance peak over a floor with a near-infrared rise (a green pigment)."""

    floor: float
    peak: float
    peak_nm: float
    sigma_nm: float
    infrared_rise: float
    infrared_edge_nm: float
    infrared_width_nm: float


#: Dyed yellow polylactide: absorbs the blue below ~512 nm (chosen, see the module docstring).
YELLOW_PLA = LogisticAlbedo(low=0.02, high=0.85, edge_nm=512.0, width_nm=13.5)
#: Green polypropylene: a green peak at 505 nm over a floor, rising past 700 nm (chosen, see the
#: module docstring; the infrared rise 0.3 at 700 nm, 15 nm wide, as phthalocyanine greens show).
GREEN_PP = PeakAlbedo(floor=0.02, peak=0.9, peak_nm=505.0, sigma_nm=45.0, infrared_rise=0.3,
                      infrared_edge_nm=700.0, infrared_width_nm=15.0)


def logistic_step_albedo(model: LogisticAlbedo = YELLOW_PLA) -> NDArray[np.float64]:
    """Albedo curve of :class:`LogisticAlbedo` on :data:`WAVELENGTHS_NM`.

    Examples
    --------
    >>> a = logistic_step_albedo()
    >>> bool(a[0] < 0.25 < 0.8 < a[-1] < 1.0)
    True
    """
    x = (WAVELENGTHS_NM - model.edge_nm) / model.width_nm
    return model.low + (model.high - model.low) / (1.0 + np.exp(-x))


def green_peak_albedo(model: PeakAlbedo = GREEN_PP) -> NDArray[np.float64]:
    """Albedo curve of :class:`PeakAlbedo` on :data:`WAVELENGTHS_NM` (values in (0, 1))."""
    peak = model.peak * np.exp(-0.5 * ((WAVELENGTHS_NM - model.peak_nm) / model.sigma_nm) ** 2)
    rise = model.infrared_rise / (1.0 + np.exp(-(WAVELENGTHS_NM - model.infrared_edge_nm) / model.infrared_width_nm))
    return np.clip(model.floor + peak + rise, 0.0, 0.999)


def grass_albedo(part: str, model: LogisticAlbedo | PeakAlbedo | None = None) -> NDArray[np.float64]:
    """Multiple-scattering albedo spectrum of ``"yellow"`` or ``"green"`` (default models)."""
    if part == "yellow":
        return logistic_step_albedo(model or YELLOW_PLA)  # type: ignore[arg-type]
    if part == "green":
        return green_peak_albedo(model or GREEN_PP)  # type: ignore[arg-type]
    raise InputError(f"part: {part!r} has no albedo spectrum; allowed: yellow, green")


def describe_grass() -> dict:
    """JSON-able description of the grass spectra models."""
    return {"yellow": dict(asdict(YELLOW_PLA), model="logistic edge"),
            "green": dict(asdict(GREEN_PP), model="green peak + infrared rise")}


# --------------------------------------------------------------------------- charts


@functools.lru_cache(maxsize=4)
def _chart_spectra(name: str) -> tuple[tuple[float, ...], ...]:
    import colour

    from grasspixel.color import get_chart
    from grasspixel.color.spaces import ICC_D50_WHITE_XYZ, lab_to_xyz

    chart = get_chart(name)
    if name == "colorchecker-classic":
        data = colour.SDS_COLOURCHECKERS["BabelColor Average"]
        rows = [_on_grid(data[patch]) for patch in data]
    elif name == "spydercheckr24":
        d50 = colour.SDS_ILLUMINANTS["D50"].copy().align(_shape())
        cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(_shape())
        white = np.asarray(ICC_D50_WHITE_XYZ, dtype=np.float64)
        rows = []
        for lab in chart.lab:
            xyz = lab_to_xyz(lab, white)
            sd = colour.XYZ_to_sd(xyz, method="Otsu 2018", cmfs=cmfs, illuminant=d50)
            rows.append(np.clip(_on_grid(sd), 0.0, 1.0))
    else:
        raise InputError(f"chart: {name!r} has no spectra; allowed: spydercheckr24, colorchecker-classic")
    return tuple(tuple(r.tolist()) for r in rows)


def chart_reflectances(name: str = "spydercheckr24") -> NDArray[np.float64]:
    """Spectral reflectances of the 24 patches of a chart, (24, len(WAVELENGTHS_NM)), in patch order.

    See the module docstring for their sources.
    """
    return np.array(_chart_spectra(name))


def spectrum_xyz(values: ArrayLike, illuminant: ArrayLike | None = None) -> NDArray[np.float64]:
    """CIE 1931 XYZ (Y of a perfect diffuser = 1) of reflectances under an illuminant (default D50).

    colour-science's own integration (``colour.sd_to_XYZ``, ASTM E308 weights), used as the
    independent check of the simulated camera and of the recovered chart spectra.
    """
    import colour

    shape = _shape()
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
    if illuminant is None:
        light = colour.SDS_ILLUMINANTS["D50"].copy().align(shape)
    else:
        light = colour.SpectralDistribution(dict(zip(WAVELENGTHS_NM, np.asarray(illuminant, float))))
    rows = np.atleast_2d(np.asarray(values, dtype=np.float64))
    out = [colour.sd_to_XYZ(colour.SpectralDistribution(dict(zip(WAVELENGTHS_NM, r))), cmfs, light) / 100.0
           for r in rows]
    return np.array(out).reshape(np.shape(values)[:-1] + (3,))


def reflectance_lab(values: ArrayLike) -> NDArray[np.float64]:
    """CIE Lab (ICC D50 white) of reflectances under D50."""
    from grasspixel.color.spaces import ICC_D50_WHITE_XYZ, xyz_to_lab

    return xyz_to_lab(spectrum_xyz(values), ICC_D50_WHITE_XYZ)
