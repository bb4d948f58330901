"""The spectral path of a scene: the twin's scene dictionary with spectra instead of ACEScg values.

:func:`grasspixel.scene.build_scene` describes a view once (geometry, camera, lamps, chart, pixel) and
writes it for Mitsuba's RGB variants in linear ACEScg. A spectral variant (``llvm_ad_spectral``)
reads the same dictionary but wants spectra where the physics has them; :class:`SpectralScene`
wraps a :class:`~grasspixel.scene.SceneDescription` and rewrites its dictionary, leaving the
geometry, the camera pose and every other material to the scene modules:

- **lamps and uniform skies**: the emitter's radiance becomes ``spectra.light_spd`` (the booth's
  LED) scaled to the same luminance (Y with CIE 1931 y-bar, Mitsuba's normalisation: a constant
  spectrum of 1 has Y = 1);
- **HDRIs**: the equirectangular map is handed over in linear sRGB (converted from ACEScg, clipped
  at 0), which Mitsuba upsamples per texel (Jakob-Hanika spectra times CIE D65): "HDRIs upsampled
  from RGB". An HDRI with a light of its own (``spectra.hdri_light_spd``, the classroom's
  fluorescent lamps) is first white-balanced to its cosine-weighted mean sky colour (von Kries in
  linear sRGB, mean luminance kept), so that a texel's upsampled spectrum is the room's *tint*
  (reflectance-like, 1 where the room is neutral), and lit by that light instead of D65: Mitsuba's
  ``envmap`` multiplies every texel by D65, hard-coded, so the film's bands are multiplied by
  ``light / D65`` (both at luminance 1). That is exact, not an approximation: the map is the scene's
  only emitter, every path's radiance is linear in its emission, and the factor is the same for
  every texel, so it moves from the emitter to the sensor unchanged;
- **chart**: the card keeps its neutral border; each of the 24 patches is a rectangle 0.1 mm in
  front of it with its own reflectance spectrum (a bitmap texture cannot hold spectra);
- **grass**: the thin model's colours and the sub-surface media's albedos become spectra: the
  albedo curve ``A(lambda)`` of :mod:`grasspixel.reference.spectra`, mapped per wavelength as the
  twin maps its RGB (:func:`~grasspixel.scene.materials.single_scattering_albedo` for the media);
- **film**: Mitsuba's ``specfilm`` with the camera's three spectral sensitivities, so a render *is*
  the camera's raw signal ``integral L S_c dlambda``;
- neutral RGB values (walls, pin, frame border) are left: Mitsuba upsamples a gray to a flat
  spectrum.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import InputError
from grasspixel.reference.camera import camera_sensitivities
from grasspixel.reference.spectra import WAVELENGTHS_NM

__all__ = ["SceneSpectra", "SpectralScene", "spectrum_dict", "white_radiance_spd", "hdri_srgb", "hdri_band_factor",
           "PATCH_OFFSET_M"]

#: Patch rectangles lie this far in front of the card (world metres): far above Mitsuba's ray
#: offset at the card's distance (about 0.01 mm in millimetre scene units), far below anything a
#: camera metres away can see as parallax.
PATCH_OFFSET_M = 1e-4


def spectrum_dict(values: Any) -> dict:
    """A Mitsuba irregular ``spectrum`` on :data:`WAVELENGTHS_NM`."""
    array = np.asarray(values, dtype=np.float64).reshape(-1)
    if array.shape != WAVELENGTHS_NM.shape or not np.all(np.isfinite(array)) or np.any(array < 0):
        raise InputError(f"spectrum: expected {WAVELENGTHS_NM.size} finite values >= 0, got shape {array.shape}")
    return {"type": "spectrum", "value": [(float(w), float(v)) for w, v in zip(WAVELENGTHS_NM, array)]}


def _luminance_of_spectrum(values: NDArray[np.float64]) -> float:
    import colour

    shape = colour.SpectralShape(float(WAVELENGTHS_NM[0]), float(WAVELENGTHS_NM[-1]), 5.0)
    ybar = np.asarray(colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape).values)[:, 1]
    return float(np.sum(values * ybar) / np.sum(ybar))


@dataclass(frozen=True, eq=False)
class SceneSpectra:
    """The spectra a :class:`SpectralScene` writes (all on :data:`WAVELENGTHS_NM`).

    Parameters
    ----------
    light_spd
        Relative spectral power of lamps and uniform skies (any scale; luminance is the scene's).
    yellow_albedo, green_albedo
        Multiple-scattering albedo curves of the grasses, in [0, 1).
    chart_reflectances
        (24, n) patch reflectances, in the chart's patch order.
    sensitivities
        (3, n) camera sensitivities R, G, B (default: the stand-in camera's).
    hdri_light_spd
        Relative spectral power of the light an HDRI environment's texels are lit by (see the
        module docstring; any scale); None: Mitsuba's CIE D65 and the map's colours as they are.
    """

    light_spd: NDArray[np.float64]
    yellow_albedo: NDArray[np.float64]
    green_albedo: NDArray[np.float64]
    chart_reflectances: NDArray[np.float64]
    sensitivities: NDArray[np.float64] | None = None
    hdri_light_spd: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        n = WAVELENGTHS_NM.size
        for name in ("light_spd", "yellow_albedo", "green_albedo"):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.shape != (n,) or not np.all(np.isfinite(value)) or np.any(value < 0):
                raise InputError(f"{name}: expected {n} finite values >= 0 on 380..780 nm, got shape {value.shape}")
            object.__setattr__(self, name, value)
        if np.any(self.yellow_albedo >= 1) or np.any(self.green_albedo >= 1):
            raise InputError("yellow_albedo, green_albedo: albedos must stay below 1")
        chart = np.asarray(self.chart_reflectances, dtype=np.float64)
        if chart.ndim != 2 or chart.shape[1] != n or np.any(chart < 0) or np.any(chart > 1):
            raise InputError(f"chart_reflectances: expected (patches, {n}) values in [0, 1], got {chart.shape}")
        object.__setattr__(self, "chart_reflectances", chart)
        sens = camera_sensitivities() if self.sensitivities is None else np.asarray(self.sensitivities, float)
        if sens.shape != (3, n):
            raise InputError(f"sensitivities: expected (3, {n}), got {sens.shape}")
        object.__setattr__(self, "sensitivities", sens)
        if self.hdri_light_spd is not None:
            light = np.asarray(self.hdri_light_spd, dtype=np.float64)
            if light.shape != (n,) or not np.all(np.isfinite(light)) or np.any(light < 0) or not light.max() > 0:
                raise InputError(f"hdri_light_spd: expected {n} finite values >= 0 (not all 0) on 380..780 nm, "
                                 f"got shape {light.shape}")
            object.__setattr__(self, "hdri_light_spd", light)

    @property
    def light_luminance(self) -> float:
        """Y of ``light_spd`` (Mitsuba's normalisation)."""
        return _luminance_of_spectrum(self.light_spd)

    def describe(self) -> dict:
        """JSON-able digest of every spectrum (for cache keys and manifests)."""
        import hashlib

        digest = hashlib.sha256()
        for array in (self.light_spd, self.yellow_albedo, self.green_albedo, self.chart_reflectances,
                      self.sensitivities):
            digest.update(np.ascontiguousarray(array, dtype=np.float64).tobytes())
        if self.hdri_light_spd is not None:  # absent: the digest of the spectra before the HDRI had a light
            digest.update(b"hdri_light_spd")
            digest.update(np.ascontiguousarray(self.hdri_light_spd, dtype=np.float64).tobytes())
        return {"wavelengths_nm": [float(WAVELENGTHS_NM[0]), float(WAVELENGTHS_NM[-1]), 5.0],
                "spectra_sha256": digest.hexdigest()}


def _mean_sky_srgb(radiance_acescg: Any) -> NDArray[np.float64]:
    """Cosine-weighted mean linear sRGB of an HDRI's upper hemisphere (what lights the pixel top)."""
    from grasspixel.color.spaces import acescg_to_srgb_linear
    from grasspixel.scene.lighting import equirect_directions

    directions, solid_angle = equirect_directions(*radiance_acescg.shape[:2])  # world, z up
    cosine = np.clip(directions[..., 2], 0.0, None)  # the pixel top faces +z; rotation keeps z
    mean_acescg = np.einsum("hwc,hw->c", np.asarray(radiance_acescg, float), cosine * solid_angle)
    return np.clip(acescg_to_srgb_linear(mean_acescg), 1e-6, None)


def hdri_srgb(radiance_acescg: Any, spectra: SceneSpectra) -> NDArray[np.float32]:
    """The linear sRGB texels handed to Mitsuba's ``envmap`` (clipped at 0).

    With ``spectra.hdri_light_spd`` the map is white-balanced to its mean sky colour (von Kries in
    linear sRGB, normalised to luminance 1, so the mean luminance, the scene's illuminance, is kept):
    the texels become the room's tints, lit by that light (see the module docstring).
    """
    from grasspixel.color.spaces import acescg_to_srgb_linear

    acescg = np.asarray(radiance_acescg, dtype=np.float64)
    srgb = np.clip(acescg_to_srgb_linear(acescg.reshape(-1, 3)).reshape(acescg.shape), 0.0, None)
    if spectra.hdri_light_spd is not None:
        mean = _mean_sky_srgb(acescg)
        srgb = srgb / (mean / float(mean @ _SRGB_LUMINANCE))
    return np.ascontiguousarray(srgb, dtype=np.float32)


#: Luminance (Y) of linear sRGB (Rec. 709 primaries, D65).
_SRGB_LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def _d65_unit() -> NDArray[np.float64]:
    """CIE D65 on :data:`WAVELENGTHS_NM` at luminance 1, the white Mitsuba's ``envmap`` multiplies by."""
    import colour

    shape = colour.SpectralShape(float(WAVELENGTHS_NM[0]), float(WAVELENGTHS_NM[-1]), 5.0)
    values = np.asarray(colour.SDS_ILLUMINANTS["D65"].copy().align(shape).values, dtype=np.float64)
    return values / _luminance_of_spectrum(values)


def hdri_band_factor(spectra: SceneSpectra) -> NDArray[np.float64] | None:
    """``light / D65`` (both at luminance 1) by which the film's bands are multiplied under an HDRI.

    None without ``spectra.hdri_light_spd``. Its luminance-weighted mean over D65 is 1, so the
    rendered white keeps the twin's luminance.
    """
    if spectra.hdri_light_spd is None:
        return None
    light = spectra.hdri_light_spd / _luminance_of_spectrum(spectra.hdri_light_spd)
    return light / _d65_unit()


def white_radiance_spd(environment: Any, spectra: SceneSpectra) -> NDArray[np.float64]:
    """Spectral radiance of a perfect white diffuser on the pixel top, in the renderer's units (Y = 1).

    The scene's exposure makes that diffuser's luminance 1 (:mod:`grasspixel.scene.assemble`); its
    spectrum is the lamps' (booth, uniform), for an HDRI with a light of its own that light (the
    white-balanced map's mean is neutral, which Jakob-Hanika upsamples to a flat spectrum), and for
    another HDRI the Jakob-Hanika upsampling times D65 of the cosine-weighted mean sky colour (an
    approximation: upsampling is not linear in RGB).
    """
    radiance = getattr(environment, "radiance_acescg", None)
    if radiance is None:
        return spectra.light_spd / spectra.light_luminance
    if spectra.hdri_light_spd is not None:
        return spectra.hdri_light_spd / _luminance_of_spectrum(spectra.hdri_light_spd)
    import colour

    srgb = _mean_sky_srgb(radiance)
    shape = colour.SpectralShape(float(WAVELENGTHS_NM[0]), float(WAVELENGTHS_NM[-1]), 5.0)
    srgb_space = colour.RGB_COLOURSPACES["sRGB"]
    xyz_reflectance = colour.RGB_to_XYZ(srgb / srgb.max(), srgb_space.whitepoint, srgb_space.whitepoint,
                                        srgb_space.matrix_RGB_to_XYZ)
    d65 = colour.SDS_ILLUMINANTS["D65"].copy().align(shape)
    sd = colour.XYZ_to_sd(xyz_reflectance, method="Jakob 2019", illuminant=d65)
    values = np.asarray(sd.copy().align(shape).values) * np.asarray(d65.values)
    return values / _luminance_of_spectrum(values)


def _specfilm(film: dict, sensitivities: NDArray[np.float64]) -> dict:
    kept = {k: v for k, v in film.items() if k in ("width", "height", "crop_offset_x", "crop_offset_y",
                                                    "crop_width", "crop_height", "rfilter")}
    # specfilm writes its bands in the order of their names: 1_r, 2_g, 3_b.
    for index, channel in enumerate("rgb"):
        kept[f"band{index + 1}_{channel}"] = spectrum_dict(sensitivities[index])
    return dict(kept, type="specfilm", component_format="float32")


class SpectralScene:
    """A :class:`~grasspixel.scene.SceneDescription` written with spectra (see the module docstring).

    Satisfies the renderer's scene contract (``to_mitsuba`` and ``describe``); render it with a
    :class:`~grasspixel.render.Renderer` of a spectral variant, in a process whose variant is spectral.
    """

    def __init__(self, description: Any, spectra: SceneSpectra) -> None:
        self.description = description
        self.spectra = spectra

    def describe(self) -> dict:
        return {"spectral": self.spectra.describe(), "scene": self.description.describe()}

    def to_mitsuba(self, window_px: Any = None, spp: int = 64, seed: int = 0, max_depth: int | None = None) -> dict:
        from grasspixel.scene.assemble import PIXEL_SHAPE_IDS, mesh_to_mitsuba
        from grasspixel.scene.materials import single_scattering_albedo

        scene = self.description
        frame = scene.frame
        out: dict = {
            "type": "scene",
            "integrator": scene.integrator_to_mitsuba(max_depth),
            "sensor": dict(scene.camera.to_mitsuba(scene.viewpoint, scene.target_m, window_px, spp, seed, frame)),
        }
        sensitivities = self.spectra.sensitivities
        factor = hdri_band_factor(self.spectra)
        if factor is not None and getattr(scene.environment, "radiance_acescg", None) is not None:
            sensitivities = sensitivities * factor  # the HDRI's light (see the module docstring)
        out["sensor"]["film"] = _specfilm(out["sensor"]["film"], sensitivities)
        out.update(self._environment(scene.environment.to_mitsuba(scale=scene.exposure, frame=frame)))
        if scene.chart is not None:
            out.update(self._chart(scene.chart, frame))
        for part, (vertices, faces) in scene.pixel_parts_m().items():
            part_dict = scene.materials.part_to_mitsuba(part, scene_unit_m=frame.unit_m)
            if part in ("yellow", "green"):
                albedo = self.spectra.yellow_albedo if part == "yellow" else self.spectra.green_albedo
                if "interior" in part_dict:
                    part_dict["interior"] = dict(part_dict["interior"],
                                                 albedo=spectrum_dict(single_scattering_albedo(albedo)))
                else:
                    part_dict["bsdf"] = _replace_colors(part_dict["bsdf"], spectrum_dict(albedo))
            shape_id = PIXEL_SHAPE_IDS[part]
            out[shape_id] = mesh_to_mitsuba(shape_id, frame.points(vertices), faces, part_dict)
        return out

    def _environment(self, entries: dict) -> dict:
        mi = _mitsuba()
        spd = self.spectra.light_spd / self.spectra.light_luminance
        result = {}
        for key, entry in entries.items():
            entry = dict(entry)
            if entry.get("type") == "envmap":
                entry["bitmap"] = mi.Bitmap(hdri_srgb(self.description.environment.radiance_acescg, self.spectra))
            elif entry.get("type") == "constant":
                entry["radiance"] = spectrum_dict(spd * _rgb_luminance(entry["radiance"]))
            elif isinstance(entry.get("emitter"), dict):
                emitter = dict(entry["emitter"])
                emitter["radiance"] = spectrum_dict(spd * _rgb_luminance(emitter["radiance"]))
                entry["emitter"] = emitter
            result[key] = entry
        return result

    def _chart(self, board: Any, frame: Any) -> dict:
        from grasspixel.scene._mitsuba import transform

        entries = board.to_mitsuba(frame)
        card = dict(entries["chart"])
        card["bsdf"] = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [board.border_reflectance] * 3}}
        result = {"chart": card}
        reflectances = self.spectra.chart_reflectances
        if reflectances.shape[0] != board.chart.patch_count:
            raise InputError(f"chart_reflectances: {reflectances.shape[0]} spectra for the "
                             f"{board.chart.patch_count} patches of {board.chart.name!r}")
        for index in range(board.chart.patch_count):
            x0, y0, x1, y1 = board.chart.patch_rect_mm(index)
            matrix = np.eye(4)
            matrix[:3, 0] = board.right * (x1 - x0) / 2e3
            matrix[:3, 1] = -board.down * (y1 - y0) / 2e3
            matrix[:3, 2] = board.normal
            matrix[:3, 3] = board.card_to_world([((x0 + x1) / 2.0, (y0 + y1) / 2.0)]).reshape(3) \
                + PATCH_OFFSET_M * np.asarray(board.normal)
            result[f"chart_patch_{index:02d}"] = {
                "type": "rectangle",
                "to_world": transform(frame.matrix(matrix)),
                "bsdf": {"type": "diffuse", "reflectance": spectrum_dict(reflectances[index])},
            }
        return result


def _mitsuba():
    from grasspixel.scene._mitsuba import require_mitsuba

    return require_mitsuba()


def _rgb_luminance(value: dict) -> float:
    from grasspixel.scene.lighting import luminance

    if not (isinstance(value, dict) and value.get("type") == "rgb"):
        raise InputError(f"emitter radiance: expected an rgb value to convert to a spectrum, got {value!r}")
    return float(luminance(np.asarray(value["value"], dtype=np.float64)))


def _replace_colors(tree: Any, spectrum: dict) -> Any:
    """Every non-neutral ``rgb`` leaf of a BSDF tree replaced by ``spectrum`` (the grass colour)."""
    if isinstance(tree, dict):
        if tree.get("type") == "rgb":
            return spectrum
        return {k: _replace_colors(v, spectrum) for k, v in tree.items()}
    return tree
