"""The simulated camera: spectral sensitivities, exposure, sensor noise and raw development.

The paper's Nikon D7000 has no published spectral sensitivities; colour-science ships measured ones
of the Nikon D5100 (``"Nikon 5100 (NPL)"``, National Physical Laboratory), a camera of the same
generation and sensor family, used here as the stand-in. The chain, as the paper's photos went
(Sections 3.3 and 5.1.1):

1. **Raw signal.** The renderer integrates radiance against each channel's sensitivity
   (Mitsuba's ``specfilm``), giving ``raw_c = integral L(lambda) S_c(lambda) dlambda``;
   :func:`gray_card_exposure` fixes the exposure so that an 18 % gray card lit as the pixel top is
   gives ``gray_card_level`` of full scale in the green channel ("the light intensity of the
   captured gray card is in the middle of the luminance distribution").
2. **Sensor.** :func:`expose_raw` converts to electrons (``full_well_electrons`` at full scale,
   ISO 100), draws photon shot noise (Poisson) and read noise (Gaussian, ``read_noise_electrons``),
   optionally multiplies a ``cos^4`` natural vignetting, clips at full well and quantises to
   ``adc_bits``.
3. **Development** (:func:`develop`), as the paper's RawTherapee settings: white balance from a
   colour temperature and tint (booth 4611 K / 0.907, classroom 3503 K / 0.755;
   :func:`white_balance_gains`), then a 3x3 camera-to-ACEScg matrix
   (:func:`camera_to_acescg_matrix`: colour-science's ``matrix_idt``, the rawtoaces IDT fitted on
   its 190 training reflectances under the white-balance illuminant, followed by AP0 -> AP1), giving
   linear ACEScg, written as 16-bit TIFF.

The camera is named by its sensitivities (:data:`CAMERAS`, one dispatcher
:func:`camera_sensitivities`): the stand-in Nikon, or the CIE 1931 observer as a *colorimetric*
camera (its raw is XYZ, so the IDT is exact: no metameric error), which ``bench/reference_ablation.py``
swaps in to measure what the Nikon's own colour vision adds to the mismatch.

References
----------
:cite:`NPL` M. Mauer et al. / NPL camera sensitivity measurements, shipped by colour-science as
``MSDS_CAMERA_SENSITIVITIES["Nikon 5100 (NPL)"]``.
:cite:`rawtoaces` Academy rawtoaces: IDT matrix from camera spectral sensitivities.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError
from grasspixel.reference.spectra import WAVELENGTHS_NM, illuminant_spd

__all__ = [
    "CAMERA_SENSITIVITIES",
    "COLORIMETRIC_CAMERA",
    "CAMERAS",
    "SensorSettings",
    "Development",
    "BOOTH_DEVELOPMENT",
    "CLASSROOM_DEVELOPMENT",
    "development_for",
    "camera_sensitivities",
    "camera_response",
    "gray_card_exposure",
    "expose_raw",
    "white_balance_gains",
    "camera_to_acescg_matrix",
    "develop",
]

#: colour-science's sensitivities used as the stand-in for the paper's Nikon D7000.
CAMERA_SENSITIVITIES = "Nikon 5100 (NPL)"
#: A colorimetric camera: the CIE 1931 colour matching functions as sensitivities (raw = XYZ).
COLORIMETRIC_CAMERA = "CIE 1931 2 Degree Standard Observer"
#: Cameras by name: where colour-science keeps their sensitivities.
CAMERAS = {CAMERA_SENSITIVITIES: "MSDS_CAMERA_SENSITIVITIES", COLORIMETRIC_CAMERA: "MSDS_CMFS"}


@dataclass(frozen=True)
class SensorSettings:
    """The sensor at ISO 100 (values of the D7000's 16 MP APS-C sensor class).

    Parameters
    ----------
    full_well_electrons
        Electrons at raw full scale at ISO 100 (D7000 class sensors: about 49 000 e-).
    read_noise_electrons
        Read noise at ISO 100, e- rms (about 5 e- at base ISO for this sensor class).
    adc_bits
        Raw bit depth (the D7000 writes 14-bit raws).
    gray_card_level
        Raw green of the 18 % gray card as a fraction of full scale: 0.18 puts a perfect white
        at about full scale, the gray card 2.5 stops below clipping ("middle of the histogram").
    vignetting
        Multiply the natural ``cos^4`` fall-off of a 35 mm lens on the APS-C frame (off by default:
        the paper corrects neither way, and the chart correction cannot undo it).
    noise
        Draw shot and read noise (off: the exact expected signal, still quantised; for studies of
        what the noise contributes).
    """

    full_well_electrons: float = 49000.0
    read_noise_electrons: float = 5.0
    adc_bits: int = 14
    gray_card_level: float = 0.18
    vignetting: bool = False
    noise: bool = True

    def __post_init__(self) -> None:
        if not (self.full_well_electrons > 0 and self.read_noise_electrons >= 0 and 8 <= self.adc_bits <= 16
                and 0 < self.gray_card_level < 1):
            raise InputError(f"sensor: {self} has a value outside the allowed ranges (full well > 0, read noise "
                             ">= 0, adc_bits 8..16, gray_card_level in (0, 1))")


@dataclass(frozen=True)
class Development:
    """The raw developer's white balance: colour temperature (K) and tint (RawTherapee's "green").

    The tint multiplies the green white-balance multiplier (RawTherapee's ``temp2mul`` divides the
    illuminant's green response by it before inverting; so a tint below 1 gives less green gain,
    a more magenta image). The camera-to-ACEScg matrix is fitted under the same illuminant.
    """

    temperature_k: float
    tint: float
    gains: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not (1000.0 <= self.temperature_k <= 25000.0 and 0.1 <= self.tint <= 10.0):
            raise InputError(f"development: temperature {self.temperature_k} K must be in [1000, 25000], "
                             f"tint {self.tint} in [0.1, 10]")
        if self.gains is not None:
            gains = tuple(float(v) for v in self.gains)
            if len(gains) != 3 or min(gains) <= 0:
                raise InputError(f"development: gains {self.gains!r} must be three numbers > 0")
            object.__setattr__(self, "gains", gains)

    @classmethod
    def spot(cls, raw_white: ArrayLike, temperature_k: float = 5000.0) -> "Development":
        """A spot white balance on a raw white (multipliers ``G / raw``); the matrix's illuminant at ``temperature_k``."""
        raw = np.asarray(raw_white, dtype=np.float64).reshape(3)
        return cls(temperature_k=temperature_k, tint=1.0, gains=tuple((raw[1] / raw).tolist()))


#: The paper's development of the booth photos (Section 5.1.1).
BOOTH_DEVELOPMENT = Development(temperature_k=4611.0, tint=0.907)
#: The paper's development of the classroom photos (Section 5.1.1).
CLASSROOM_DEVELOPMENT = Development(temperature_k=3503.0, tint=0.755)


#: The paper's developments by the name a room's record gives (:attr:`grasspixel.scene.lighting.Room.development`).
DEVELOPMENTS = {"booth": BOOTH_DEVELOPMENT, "classroom": CLASSROOM_DEVELOPMENT}


def development_for(environment_name: str) -> Development:
    """The paper's development of a room's photographs, as its record says
    (:func:`grasspixel.scene.lighting.room_for`: the booth's, the classroom's; a user's HDRI: the booth's)."""
    from grasspixel.scene.lighting import room_for

    return DEVELOPMENTS[room_for(environment_name).development]


def _msds(camera: str):
    """colour-science's sensitivities of ``camera`` on :data:`WAVELENGTHS_NM`."""
    import colour

    if camera not in CAMERAS:
        raise InputError(f"camera: {camera!r} has no sensitivities; allowed: {', '.join(CAMERAS)}")
    shape = colour.SpectralShape(float(WAVELENGTHS_NM[0]), float(WAVELENGTHS_NM[-1]), 5.0)
    return getattr(colour, CAMERAS[camera])[camera].copy().align(shape)


@functools.lru_cache(maxsize=4)
def _sensitivities(camera: str) -> tuple[tuple[float, ...], ...]:
    values = np.asarray(_msds(camera).values, dtype=np.float64)
    return tuple(tuple(row) for row in np.clip(values, 0.0, None).T.tolist())


def camera_sensitivities(camera: str = CAMERA_SENSITIVITIES) -> NDArray[np.float64]:
    """Spectral sensitivities (3, len(WAVELENGTHS_NM)) of a camera of :data:`CAMERAS`, R, G, B.

    Examples
    --------
    >>> s = camera_sensitivities()
    >>> s.shape, bool(s[1].argmax() < s[0].argmax())
    ((3, 81), True)
    """
    return np.array(_sensitivities(camera))


def camera_response(radiance: ArrayLike, camera: str = CAMERA_SENSITIVITIES) -> NDArray[np.float64]:
    """Raw RGB ``sum_lambda L(lambda) S_c(lambda) dlambda`` of spectra (..., n_wavelengths).

    The same integral Mitsuba's ``specfilm`` estimates (rectangle rule on the 5 nm grid).
    """
    values = np.asarray(radiance, dtype=np.float64)
    return values @ camera_sensitivities(camera).T * 5.0


def gray_card_exposure(irradiance_spd: ArrayLike, sensor: SensorSettings = SensorSettings(),
                       reflectance: float = 0.18, camera: str = CAMERA_SENSITIVITIES) -> float:
    """Factor from rendered raw to full-scale fraction that puts the gray card at ``gray_card_level``.

    ``irradiance_spd`` is the spectral radiance a perfect white diffuser on the pixel top reflects
    (the renderer's units): the card reflects ``reflectance`` of it.
    """
    green = float(camera_response(reflectance * np.asarray(irradiance_spd, dtype=np.float64), camera)[1])
    if not green > 0:
        raise InputError("irradiance_spd: the gray card gives no green signal")
    return sensor.gray_card_level / green


def _vignetting(shape: tuple[int, int], origin_px: tuple[int, int], frame_px: tuple[int, int],
                focal_px: float) -> NDArray[np.float64]:
    rows = np.arange(shape[0]) + origin_px[1] + 0.5 - frame_px[1] / 2.0
    cols = np.arange(shape[1]) + origin_px[0] + 0.5 - frame_px[0] / 2.0
    radius2 = rows[:, None] ** 2 + cols[None, :] ** 2
    return (focal_px**2 / (focal_px**2 + radius2)) ** 2


def expose_raw(raw: ArrayLike, exposure: float, sensor: SensorSettings, rng: np.random.Generator,
               origin_px: tuple[int, int] = (0, 0), frame_px: tuple[int, int] = (2470, 1636),
               focal_px: float = 3640.0) -> NDArray[np.float64]:
    """Rendered raw (h, w, 3) to a noisy raw in fractions of full scale (see the module docstring).

    ``origin_px`` is the full-frame pixel of the image's (0, 0), used by the vignetting only.

    Examples
    --------
    >>> out = expose_raw(np.full((64, 64, 3), 0.5), 1.0, SensorSettings(), np.random.default_rng(0))
    >>> round(float(out.mean()), 3), round(float(out.std()), 4)  # sqrt(24500) / 49000
    (0.5, 0.0032)
    """
    signal = np.asarray(raw, dtype=np.float64) * float(exposure)
    if sensor.vignetting:
        signal = signal * _vignetting(signal.shape[:2], origin_px, frame_px, focal_px)[..., None]
    electrons = np.clip(signal, 0.0, None) * sensor.full_well_electrons
    if sensor.noise:
        electrons = rng.poisson(electrons).astype(np.float64)
        electrons += rng.normal(0.0, sensor.read_noise_electrons, electrons.shape)
    levels = 2**sensor.adc_bits - 1
    codes = np.clip(np.round(electrons / sensor.full_well_electrons * levels), 0, levels)
    return codes / levels


def white_balance_gains(development: Development, camera: str = CAMERA_SENSITIVITIES) -> NDArray[np.float64]:
    """Multipliers (R, G, B) of the raw, green-normalised: ``1 / response`` of the illuminant, G times tint.

    ``development.gains``, when given (a spot or as-shot white balance), are returned as they are.

    Examples
    --------
    >>> gains = white_balance_gains(Development(5000.0, 1.0))
    >>> float(gains[1]), bool(gains[0] > 1 and gains[2] > 1)
    (1.0, True)
    """
    if development.gains is not None:
        return np.array(development.gains, dtype=np.float64)
    response = camera_response(illuminant_spd(development.temperature_k), camera)
    gains = response[1] / response
    gains[1] *= development.tint
    return gains


@functools.lru_cache(maxsize=8)
def _idt(temperature_k: float, camera: str) -> tuple[tuple[float, ...], ...]:
    import colour

    light = illuminant_spd(temperature_k)
    if camera == COLORIMETRIC_CAMERA:
        # Raw = XYZ: white-balanced raw times the illuminant's white is XYZ, adapted to the ACES white
        # with CAT02 (as matrix_idt adapts its training data), then XYZ -> ACEScg. Exact, where
        # matrix_idt's fit is not (measured: 0.9 dE00 mean on the SpyderCheckr under 5000 K).
        acescg = colour.RGB_COLOURSPACES["ACEScg"]
        white = camera_response(light, camera)
        white = white / white[1]
        aces_white = colour.xy_to_XYZ(acescg.whitepoint)
        cat = colour.adaptation.matrix_chromatic_adaptation_VonKries(white, aces_white, transform="CAT02")
        return tuple(tuple(row) for row in (acescg.matrix_XYZ_to_RGB @ cat @ np.diag(white)).tolist())
    illuminant = colour.SpectralDistribution(dict(zip(WAVELENGTHS_NM, light)))
    matrix, _ = colour.matrix_idt(_msds(camera), illuminant)
    ap0_to_ap1 = colour.matrix_RGB_to_RGB(colour.RGB_COLOURSPACES["ACES2065-1"], colour.RGB_COLOURSPACES["ACEScg"])
    return tuple(tuple(row) for row in (ap0_to_ap1 @ matrix).tolist())


def camera_to_acescg_matrix(development: Development, camera: str = CAMERA_SENSITIVITIES) -> NDArray[np.float64]:
    """3x3 matrix from white-balanced camera RGB to linear ACEScg (rawtoaces IDT, then AP0 -> AP1;
    for the colorimetric camera the exact XYZ -> ACEScg with a CAT02 adaptation).

    White-balanced camera white (1, 1, 1) maps to ACES white (1, 1, 1) (rows sum to 1).
    """
    return np.array(_idt(float(development.temperature_k), camera))


def develop(raw: ArrayLike, development: Development, camera: str = CAMERA_SENSITIVITIES) -> NDArray[np.float32]:
    """Raw (h, w, 3) in full-scale fractions to linear ACEScg: white balance, then the IDT matrix.

    Examples
    --------
    >>> dev = Development(5000.0, 1.0)
    >>> white = 1.0 / white_balance_gains(dev)  # the raw of the white-balance illuminant itself
    >>> develop(white[None, None, :], dev)[0, 0].round(3).tolist()
    [1.0, 1.0, 1.0]
    """
    values = np.asarray(raw, dtype=np.float64) * white_balance_gains(development, camera)
    return (values @ camera_to_acescg_matrix(development, camera).T).astype(np.float32)


def describe_camera(sensor: SensorSettings, development: Development, camera: str = CAMERA_SENSITIVITIES) -> dict:
    """JSON-able description of the camera and its development."""
    return {"sensitivities": camera, "stand_in_for": "Nikon D7000" if camera == CAMERA_SENSITIVITIES else None,
            "sensor": asdict(sensor), "development": asdict(development),
            "white_balance_gains": white_balance_gains(development, camera).tolist(),
            "camera_to_acescg": camera_to_acescg_matrix(development, camera).tolist()}
