"""Lighting environments, all in linear ACEScg: HDRI maps, the ISO 3664 booth, uniform light.

Section 4.1 of the paper lights the CG scene with an omnidirectional HDRI captured where the pixel
stands; Section 5.1 photographs in an ISO 3664:2009 room ("no external light", two 5000 K LEDs with
Ra > 95 at 0.50 m, 2000 +- 250 lx on the pixel top) and in a classroom.

Photometric units
-----------------
Every radiance handed to Mitsuba is linear ACEScg whose luminance ``Y`` (the middle row of Eq. 1,
:data:`LUMINANCE_WEIGHTS`) is in cd/m^2 (the 683 lm/W of photometry is folded into the unit). An
irradiance computed from such radiances then has ``Y`` in lux: ``E_v = integral L_v cos dw``. So
``uniform((1, 1, 1))`` is a 1 cd/m^2 sky giving pi lx on a horizontal plane. A render's exposure
(:class:`grasspixel.scene.SceneDescription.exposure`) scales all emitters at once; by default it is
``pi / reference_illuminance_lx``, which renders a perfect white diffuser lying on the pixel top
at 1.0 (the camera exposed on a gray card, Section 5.1.1).

Environment maps
----------------
Equirectangular (latitude-longitude) maps in linear Rec. 709 (OpenEXR through the ``OpenEXR``
package; Radiance ``.hdr`` and ``.pfm`` through ``mitsuba.Bitmap``, which needs a variant set) are
converted on load with
:func:`grasspixel.color.srgb_linear_to_acescg`. Mitsuba's ``envmap`` is y-up: texel (u, v) looks
along ``(sin(2 pi u) sin(pi v), cos(pi v), -cos(2 pi u) sin(pi v))`` in its local frame. It is turned
into the z-up world so that the top row of the image is the zenith (+z), the centre of the image
(u = 0.5, on the horizon) faces world +x, u = 0.25 faces +y and u = 0.75 faces -y (the panorama is
seen from inside, not mirrored). ``rotation_deg`` then turns the map about +z, counter-clockwise
seen from above: with ``rotation_deg = 90`` the image centre faces +y. Each map's absolute scale is
set by the horizontal illuminance it gives at the pixel top (:attr:`HdriEnvironment.reference_illuminance_lx`,
the upper hemisphere's ``integral L_v cos dw``): the packaged maps carry no absolute calibration.

- :func:`classroom`: Poly Haven "hotel_room" (CC0, by Greg Zaal), an ordinary interior lit by
  ceiling and window light, scaled to 500 lx on a horizontal plane (EN 12464-1's value for
  classrooms, and what the paper's classroom exposure of f/5.6, 1/6 s, ISO 100 on an 18 % gray card
  implies: about 400 lx).
- :func:`park`: Poly Haven "ninomaru_teien" (a Japanese garden under trees), scaled to 10 000 lx,
  a shaded outdoor daylight level (direct sun would be about 100 000 lx).

The ISO 3664 booth
------------------
:func:`iso3664_booth`: a closed, dark room (matte neutral gray walls, floor and ceiling of
reflectance 0.2; no other light) with two square 5000 K lamps (the CIE daylight locus at 5000 K, a
D50 simulator as ISO 3664 requires; high CRI means the spectrum is close to it) 0.50 m above the
pixel top and 0.30 m to either side of it (azimuths 135 and 315 deg: perpendicular to the middle of
the camera arc, so that no lamp stands between a camera and the pixel or the chart), each facing
the pixel-top centre. The lamps' luminance is computed so that the *direct* illuminance on the pixel
top is ``target_illuminance_lx`` (2000 lx), from the exact irradiance of a Lambertian polygon
(Lambert's contour integral, :func:`polygon_illuminance`). Interreflections from the gray room add a
little more; ``tests/test_scene_lighting.py`` measures the total with Mitsuba's ``irradiancemeter``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import colour
import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color import MATRIX_ACESCG_TO_XYZ, srgb_linear_to_acescg, xyz_to_acescg
from grasspixel.errors import DataFileError, InputError
from grasspixel.scene._mitsuba import IDENTITY_FRAME, SceneFrame, require_mitsuba, transform

__all__ = [
    "LUMINANCE_WEIGHTS",
    "ENVIRONMENT_NAMES",
    "luminance",
    "polygon_illuminance",
    "daylight_acescg",
    "read_equirect",
    "Environment",
    "HdriEnvironment",
    "UniformEnvironment",
    "Iso3664Booth",
    "hdri",
    "iso3664_booth",
    "classroom",
    "park",
    "uniform",
    "environment_from_name",
    "packaged_hdri_path",
    "Room",
    "ROOMS",
    "room_for",
]

#: Y row of Eq. (1): luminance of a linear ACEScg triplet.
LUMINANCE_WEIGHTS = np.asarray(MATRIX_ACESCG_TO_XYZ[1], dtype=np.float64)

# Mitsuba's envmap frame (y up, image centre toward local +z) to the world (z up, centre toward +x).
_ENVMAP_LOCAL_TO_WORLD = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def luminance(rgb: ArrayLike) -> NDArray[np.float64]:
    """Luminance ``Y`` of linear ACEScg values (..., 3) by Eq. (1).

    Examples
    --------
    >>> round(float(luminance([1.0, 1.0, 1.0])), 5)
    1.0
    """
    return np.asarray(rgb, dtype=np.float64) @ LUMINANCE_WEIGHTS


def _rotation_z(angle_deg: float) -> NDArray[np.float64]:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def polygon_illuminance(
    vertices_m: ArrayLike, point_m: ArrayLike, normal: ArrayLike = (0.0, 0.0, 1.0)
) -> float:
    """Irradiance at ``point_m`` (surface ``normal``) from a planar Lambertian polygon of radiance 1.

    Lambert's contour integral: ``E = 1/2 sum_i theta_i (n . g_i)``, where ``theta_i`` is the angle
    the edge (v_i, v_i+1) subtends at the point and ``g_i`` the unit normal of the plane through
    the point and that edge. Exact for a polygon entirely above the receiver's horizon; the polygon
    emits from the side toward which its vertices run counter-clockwise.

    Examples
    --------
    A 1 m square 1 m straight above the point, facing down (numerical quadrature: 0.75231):

    >>> square = [(-0.5, -0.5, 1.0), (-0.5, 0.5, 1.0), (0.5, 0.5, 1.0), (0.5, -0.5, 1.0)]
    >>> round(polygon_illuminance(square, (0, 0, 0)), 4)
    0.7523
    """
    v = np.asarray(vertices_m, dtype=np.float64).reshape(-1, 3)
    p = np.asarray(point_m, dtype=np.float64).reshape(3)
    n = np.asarray(normal, dtype=np.float64).reshape(3)
    n = n / np.linalg.norm(n)
    r = v - p
    if np.any(r @ n <= 0):
        raise InputError("vertices_m: the polygon is not entirely above the receiver's horizon")
    emitter_normal = np.cross(v[1] - v[0], v[2] - v[1])
    if np.dot(emitter_normal, p - v[0]) <= 0:
        return 0.0  # the point is behind the emitting side
    r = r / np.linalg.norm(r, axis=1, keepdims=True)
    total = 0.0
    for i in range(len(r)):
        a, b = r[i], r[(i + 1) % len(r)]
        cross = np.cross(a, b)
        theta = math.atan2(np.linalg.norm(cross), float(np.dot(a, b)))
        total += theta * float(np.dot(n, cross / np.linalg.norm(cross)))
    return abs(total) / 2.0


def daylight_acescg(cct_k: float) -> NDArray[np.float64]:
    """Linear ACEScg of CIE daylight at ``cct_k`` (the D-series locus), normalised to Y = 1.

    Examples
    --------
    >>> daylight_acescg(5000.0).round(4).tolist()
    [1.0622, 0.9894, 0.8176]
    """
    if not 4000.0 <= cct_k <= 25000.0:
        raise InputError(f"cct_k: {cct_k!r} is outside the CIE daylight locus range [4000, 25000] K")
    xy = colour.temperature.CCT_to_xy_CIE_D(cct_k)
    xyz = colour.xy_to_XYZ(xy)
    rgb = xyz_to_acescg(xyz, adapted_to_d50=False)  # the light itself: no adaptation
    return rgb / float(luminance(rgb))


@lru_cache(maxsize=8)
def _read_equirect_cached(path: str, mtime: float) -> tuple[NDArray[np.float32], str]:
    data = Path(path).read_bytes()
    digest = hashlib.sha256(data).hexdigest()
    suffix = Path(path).suffix.lower()
    if suffix == ".exr":
        import OpenEXR

        try:
            with OpenEXR.File(path) as exr:
                channels = exr.parts[0].channels
                if "RGB" in channels:
                    rgb = np.asarray(channels["RGB"].pixels, dtype=np.float32)
                elif all(k in channels for k in "RGB"):
                    rgb = np.stack([np.asarray(channels[k].pixels, np.float32) for k in "RGB"], -1)
                else:
                    raise DataFileError(f"{path}: no R, G, B channels (found {', '.join(channels)})")
        except DataFileError:
            raise
        except Exception as error:
            raise DataFileError(f"{path}: cannot read as OpenEXR ({error})") from error
    elif suffix in (".hdr", ".pfm"):
        # imageio has no reader for Radiance HDR / PFM without extra plugins; Mitsuba has one.
        mi = require_mitsuba()
        try:
            rgb = np.array(mi.Bitmap(path), dtype=np.float32)[..., :3]
        except Exception as error:
            raise DataFileError(f"{path}: cannot read as a Radiance HDR / PFM image ({error})") from error
    else:
        raise DataFileError(f"{path}: unknown HDRI format {suffix!r}; allowed .exr, .hdr, .pfm")
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[1] != 2 * rgb.shape[0]:
        raise DataFileError(
            f"{path}: shape {rgb.shape} is not an equirectangular RGB map (width = 2 x height)"
        )
    if not np.all(np.isfinite(rgb)):
        raise DataFileError(f"{path}: contains non-finite values")
    acescg = srgb_linear_to_acescg(rgb).astype(np.float32)
    # Lossy EXR compression leaves tiny negative values, and a saturated Rec. 709 colour can fall
    # marginally outside AP1; negative radiance is not physical.
    np.maximum(acescg, 0.0, out=acescg)
    acescg.setflags(write=False)
    return acescg, digest


def read_equirect(path: str | os.PathLike) -> tuple[NDArray[np.float32], str]:
    """Read an equirectangular linear Rec. 709 map; return (ACEScg float32 (H, W, 3), sha256)."""
    resolved = Path(path).expanduser().resolve()
    if not resolved.is_file():
        raise DataFileError(f"{path}: HDRI file not found")
    return _read_equirect_cached(str(resolved), resolved.stat().st_mtime)


@lru_cache(maxsize=8)
def equirect_directions(height: int, width: int) -> tuple[NDArray, NDArray]:
    """World directions (before rotation) and solid angles of the texels of an H x W map
    (read-only; computed once per map size)."""
    theta = (np.arange(height) + 0.5) / height * math.pi
    phi = (np.arange(width) + 0.5) / width * 2.0 * math.pi
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    local = np.stack(
        [np.sin(phi)[None, :] * st, np.broadcast_to(ct, (height, width)), -np.cos(phi)[None, :] * st],
        axis=-1,
    )
    solid_angle = (2.0 * math.pi / width) * (math.pi / height) * np.broadcast_to(st, (height, width))
    directions = local @ _ENVMAP_LOCAL_TO_WORLD.T
    directions.setflags(write=False)
    return directions, solid_angle


class Environment:
    """Base of every lighting environment.

    Subclasses provide ``name``, :meth:`to_mitsuba`, :meth:`describe`,
    :meth:`illuminance_lx_at` and :attr:`reference_illuminance_lx`.
    """

    name: str

    def to_mitsuba(self, scale: float = 1.0, frame: SceneFrame | None = None) -> dict[str, dict]:
        """Entries to add to a Mitsuba scene dictionary; every emitter multiplied by ``scale``.

        ``frame``: Mitsuba's scene coordinates (default world metres); radiances do not depend on it.
        """
        raise NotImplementedError

    def describe(self) -> dict:
        """JSON-able description (for manifests and cache keys)."""
        raise NotImplementedError

    def illuminance_lx_at(self, point_m: ArrayLike, normal: ArrayLike = (0.0, 0.0, 1.0)) -> float:
        """Direct, unoccluded illuminance (lx) on a surface at ``point_m`` facing ``normal``."""
        raise NotImplementedError

    @property
    def reference_illuminance_lx(self) -> float:
        """Direct illuminance on the upward-facing pixel top (what sets the default exposure)."""
        raise NotImplementedError

    def contains(self, point_m: ArrayLike) -> bool:
        """Whether a point is inside the environment's room (always true without a room)."""
        return True


@dataclass(frozen=True, eq=False)
class HdriEnvironment(Environment):
    """An equirectangular environment map at infinity (Mitsuba ``envmap``), in ACEScg.

    Create with :func:`hdri`, :func:`classroom` or :func:`park`.
    """

    name: str
    path: str
    rotation_deg: float
    scale: float
    radiance_acescg: NDArray[np.float32] = field(repr=False)
    sha256: str = field(repr=False)

    def _to_world(self) -> NDArray[np.float64]:
        matrix = np.eye(4)
        matrix[:3, :3] = _rotation_z(self.rotation_deg) @ _ENVMAP_LOCAL_TO_WORLD
        return matrix

    def illuminance_lx_at(self, point_m: ArrayLike = (0.0, 0.0, 0.0), normal: ArrayLike = (0.0, 0.0, 1.0)) -> float:
        n = np.asarray(normal, dtype=np.float64).reshape(3)
        n = n / np.linalg.norm(n)
        directions, solid_angle = equirect_directions(*self.radiance_acescg.shape[:2])
        directions = directions @ _rotation_z(self.rotation_deg).T
        weight = np.maximum(directions @ n, 0.0) * solid_angle
        return float(self.scale * np.einsum("hw,hw->", luminance(self.radiance_acescg), weight))

    @cached_property
    def reference_illuminance_lx(self) -> float:
        # An integral over the whole map: computed once per environment (every render's describe()
        # and exposure read it; recomputed it was a quarter of a calibration's time).
        return self.illuminance_lx_at()

    def to_mitsuba(self, scale: float = 1.0, frame: SceneFrame | None = None) -> dict[str, dict]:
        mi = require_mitsuba()
        # At infinity: only the rotation matters, whatever the scene frame.
        return {
            "environment": {
                "type": "envmap",
                "bitmap": mi.Bitmap(np.array(self.radiance_acescg, dtype=np.float32, order="C")),
                "scale": float(self.scale * scale),
                "to_world": transform(self._to_world()),
            }
        }

    def describe(self) -> dict:
        return {
            "type": "hdri",
            "name": self.name,
            "path": self.path,
            "sha256": self.sha256,
            "rotation_deg": self.rotation_deg,
            "scale": self.scale,
            "reference_illuminance_lx": self.reference_illuminance_lx,
        }


@dataclass(frozen=True)
class UniformEnvironment(Environment):
    """Constant radiance from every direction (Mitsuba ``constant``), for furnace tests."""

    radiance_rgb: tuple[float, float, float] = (1.0, 1.0, 1.0)
    name: str = "uniform"

    def __post_init__(self) -> None:
        rgb = np.asarray(self.radiance_rgb, dtype=np.float64).reshape(-1)
        if rgb.size != 3 or not np.all(np.isfinite(rgb)) or np.any(rgb < 0):
            raise InputError(f"radiance_rgb: {self.radiance_rgb!r} must be three finite numbers >= 0")
        object.__setattr__(self, "radiance_rgb", tuple(float(v) for v in rgb))

    def illuminance_lx_at(self, point_m: ArrayLike = (0.0, 0.0, 0.0), normal: ArrayLike = (0.0, 0.0, 1.0)) -> float:
        return float(math.pi * luminance(self.radiance_rgb))

    @property
    def reference_illuminance_lx(self) -> float:
        return self.illuminance_lx_at()

    def to_mitsuba(self, scale: float = 1.0, frame: SceneFrame | None = None) -> dict[str, dict]:
        value = [v * float(scale) for v in self.radiance_rgb]
        return {"environment": {"type": "constant", "radiance": {"type": "rgb", "value": value}}}

    def describe(self) -> dict:
        return {"type": "uniform", "name": self.name, "radiance_rgb": list(self.radiance_rgb)}


def rectangle_frame(center, u_half, v_half) -> NDArray[np.float64]:
    """4 x 4 to_world of Mitsuba's ``rectangle`` ([-1, 1]^2, normal +z) spanning the given axes."""
    normal = np.cross(u_half, v_half)
    matrix = np.eye(4)
    matrix[:3, 0], matrix[:3, 1] = u_half, v_half
    matrix[:3, 2] = normal / np.linalg.norm(normal)
    matrix[:3, 3] = center
    return matrix


@dataclass(frozen=True)
class Iso3664Booth(Environment):
    """A dark ISO 3664 room with two 5000 K lamps set to a target illuminance on the pixel top.

    See the module docstring; create with :func:`iso3664_booth`. Lengths in metres, world frame.

    Examples
    --------
    >>> booth = Iso3664Booth()
    >>> round(booth.reference_illuminance_lx, 6)
    2000.0
    >>> round(booth.lamp_luminance_cd_m2), round(booth.lamp_flux_lm)
    (40039, 1258)
    """

    target_illuminance_lx: float = 2000.0
    pixel_top_height_m: float = 0.30
    lamp_height_above_top_m: float = 0.50
    lamp_distance_m: float = 0.30
    lamp_azimuths_deg: tuple[float, ...] = (135.0, 315.0)
    lamp_size_m: float = 0.10
    cct_k: float = 5000.0
    room_min_m: tuple[float, float, float] = (-2.0, -2.0, 0.0)
    room_max_m: tuple[float, float, float] = (4.0, 4.0, 2.7)
    wall_reflectance: float = 0.2
    name: str = "iso3664"

    def __post_init__(self) -> None:
        for key in ("target_illuminance_lx", "lamp_height_above_top_m", "lamp_size_m"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"{key}: {value!r} must be a finite number > 0")
        if not 0.0 <= self.wall_reflectance < 1.0:
            raise InputError(f"wall_reflectance: {self.wall_reflectance!r} must lie in [0, 1)")
        if len(self.lamp_azimuths_deg) < 1:
            raise InputError("lamp_azimuths_deg: at least one lamp is needed")
        lo, hi = np.asarray(self.room_min_m, float), np.asarray(self.room_max_m, float)
        if lo.shape != (3,) or hi.shape != (3,) or np.any(hi <= lo):
            raise InputError(f"room_min_m/room_max_m: {self.room_min_m} .. {self.room_max_m} is not a box")
        for corner in self.lamp_polygons_m():
            if np.any(corner < lo) or np.any(corner > hi):
                raise InputError("lamp_*: a lamp lies outside the room")
        daylight_acescg(self.cct_k)  # validates the CCT

    @property
    def pixel_top_m(self) -> NDArray[np.float64]:
        """Centre of the pixel top (the target of the lamps)."""
        return np.array([0.0, 0.0, self.pixel_top_height_m])

    def lamp_centers_m(self) -> NDArray[np.float64]:
        """Lamp centres, shape (n, 3)."""
        a = np.radians(np.asarray(self.lamp_azimuths_deg, dtype=np.float64))
        z = np.full_like(a, self.pixel_top_height_m + self.lamp_height_above_top_m)
        return np.stack([self.lamp_distance_m * np.cos(a), self.lamp_distance_m * np.sin(a), z], 1)

    def lamp_frames(self) -> list[tuple[NDArray, NDArray, NDArray]]:
        """(centre, u half-axis, v half-axis) of each lamp's emitting face (m), facing the pixel top."""
        frames = []
        for center in self.lamp_centers_m():
            normal = self.pixel_top_m - center
            normal /= np.linalg.norm(normal)
            u = np.cross(normal, [0.0, 0.0, 1.0])
            if np.linalg.norm(u) < 1e-9:  # lamp straight above
                u = np.array([1.0, 0.0, 0.0])
            u /= np.linalg.norm(u)
            v = np.cross(normal, u)  # so that u x v = normal
            half = self.lamp_size_m / 2.0
            frames.append((center, u * half, v * half))
        return frames

    def lamp_polygons_m(self) -> list[NDArray[np.float64]]:
        """Each lamp's four corners (counter-clockwise seen from its emitting side)."""
        return [
            np.array([c - u - v, c + u - v, c + u + v, c - u + v]) for c, u, v in self.lamp_frames()
        ]

    def _illuminance_per_luminance(self, point_m, normal) -> float:
        return sum(polygon_illuminance(poly, point_m, normal) for poly in self.lamp_polygons_m())

    @property
    def lamp_luminance_cd_m2(self) -> float:
        """Luminance of each lamp's emitting face, set by the target illuminance."""
        per_unit = self._illuminance_per_luminance(self.pixel_top_m, (0.0, 0.0, 1.0))
        return self.target_illuminance_lx / per_unit

    @property
    def lamp_flux_lm(self) -> float:
        """Luminous flux of one lamp (a Lambertian face: pi L A)."""
        return math.pi * self.lamp_luminance_cd_m2 * self.lamp_size_m**2

    @property
    def lamp_radiance_acescg(self) -> NDArray[np.float64]:
        """ACEScg radiance of each lamp (Y in cd/m^2)."""
        return daylight_acescg(self.cct_k) * self.lamp_luminance_cd_m2

    def illuminance_lx_at(self, point_m: ArrayLike, normal: ArrayLike = (0.0, 0.0, 1.0)) -> float:
        """Direct illuminance from the lamps (analytic; no occlusion, no interreflection)."""
        return self.lamp_luminance_cd_m2 * self._illuminance_per_luminance(point_m, normal)

    @property
    def reference_illuminance_lx(self) -> float:
        return self.illuminance_lx_at(self.pixel_top_m)

    def contains(self, point_m: ArrayLike) -> bool:
        p = np.asarray(point_m, dtype=np.float64).reshape(3)
        return bool(np.all(p > np.asarray(self.room_min_m)) and np.all(p < np.asarray(self.room_max_m)))

    def room_rectangles(self) -> dict[str, NDArray[np.float64]]:
        """The room's six walls as rectangle to_world matrices (m), each normal pointing into the room."""
        lo, hi = np.asarray(self.room_min_m, float), np.asarray(self.room_max_m, float)
        c, h = (lo + hi) / 2.0, (hi - lo) / 2.0
        ex, ey, ez = np.eye(3)
        # Each face's normal points into the room (u x v = inward normal).
        return {
            "booth_floor": rectangle_frame([c[0], c[1], lo[2]], ex * h[0], ey * h[1]),
            "booth_ceiling": rectangle_frame([c[0], c[1], hi[2]], ey * h[1], ex * h[0]),
            "booth_wall_xmin": rectangle_frame([lo[0], c[1], c[2]], ey * h[1], ez * h[2]),
            "booth_wall_xmax": rectangle_frame([hi[0], c[1], c[2]], ez * h[2], ey * h[1]),
            "booth_wall_ymin": rectangle_frame([c[0], lo[1], c[2]], ez * h[2], ex * h[0]),
            "booth_wall_ymax": rectangle_frame([c[0], hi[1], c[2]], ex * h[0], ez * h[2]),
        }

    def to_mitsuba(self, scale: float = 1.0, frame: SceneFrame | None = None) -> dict[str, dict]:
        require_mitsuba()
        frame = frame or IDENTITY_FRAME
        gray = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [self.wall_reflectance] * 3}}
        entries: dict[str, dict] = {}
        for key, matrix in self.room_rectangles().items():
            entries[key] = {"type": "rectangle", "to_world": transform(frame.matrix(matrix)), "bsdf": gray}
        radiance = (self.lamp_radiance_acescg * float(scale)).tolist()
        for i, (center, u, v) in enumerate(self.lamp_frames()):
            entries[f"booth_lamp_{i}"] = {
                "type": "rectangle",
                "to_world": transform(frame.matrix(rectangle_frame(center, u, v))),
                "emitter": {"type": "area", "radiance": {"type": "rgb", "value": radiance}},
                # The housing seen from behind: black.
                "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.02] * 3}},
            }
        return entries

    def describe(self) -> dict:
        return {
            "type": "iso3664",
            "name": self.name,
            "target_illuminance_lx": self.target_illuminance_lx,
            "pixel_top_height_m": self.pixel_top_height_m,
            "lamp_height_above_top_m": self.lamp_height_above_top_m,
            "lamp_distance_m": self.lamp_distance_m,
            "lamp_azimuths_deg": list(self.lamp_azimuths_deg),
            "lamp_size_m": self.lamp_size_m,
            "cct_k": self.cct_k,
            "room_min_m": list(self.room_min_m),
            "room_max_m": list(self.room_max_m),
            "wall_reflectance": self.wall_reflectance,
            "lamp_luminance_cd_m2": self.lamp_luminance_cd_m2,
        }


# --- factories --------------------------------------------------------------------------------


def packaged_hdri_path(filename: str) -> Path:
    """Path of an HDRI shipped in ``grasspixel/data/hdri``."""
    path = Path(str(resources.files("grasspixel").joinpath("data", "hdri", filename)))
    if not path.is_file():
        raise DataFileError(f"{path}: packaged HDRI missing (reinstall grasspixel)")
    return path


def hdri(
    path: str | os.PathLike,
    rotation_deg: float = 0.0,
    scale: float = 1.0,
    *,
    illuminance_lx: float | None = None,
    name: str | None = None,
) -> HdriEnvironment:
    """An environment from an equirectangular linear Rec. 709 EXR/HDR/PFM map.

    Parameters
    ----------
    path
        The map (width = 2 x height; top row = zenith).
    rotation_deg
        Turn about +z, counter-clockwise from above (see the module docstring).
    scale
        Multiplier from the file's values to cd/m^2. Ignored when ``illuminance_lx`` is given.
    illuminance_lx
        If given, ``scale`` is chosen so that the horizontal illuminance is this value.
    name
        Environment name (default: the file's stem).
    """
    for key, value in (("rotation_deg", rotation_deg), ("scale", scale)):
        if not math.isfinite(float(value)):
            raise InputError(f"{key}: {value!r} must be finite")
    if scale <= 0:
        raise InputError(f"scale: {scale!r} must be > 0")
    radiance, digest = read_equirect(path)
    environment = HdriEnvironment(
        name=name or Path(path).stem,
        path=str(Path(path).expanduser().resolve()),
        rotation_deg=float(rotation_deg),
        scale=1.0,
        radiance_acescg=radiance,
        sha256=digest,
    )
    if illuminance_lx is not None:
        if not (math.isfinite(illuminance_lx) and illuminance_lx > 0):
            raise InputError(f"illuminance_lx: {illuminance_lx!r} must be a finite number > 0")
        native = environment.reference_illuminance_lx
        if native <= 0:
            raise DataFileError(f"{path}: the upper hemisphere is black; cannot scale to {illuminance_lx} lx")
        scale = illuminance_lx / native
    # a new object, not a changed one: the illuminance is cached on the environment
    return dataclasses.replace(environment, scale=float(scale))


def classroom(rotation_deg: float = 0.0, illuminance_lx: float = 500.0) -> HdriEnvironment:
    """The packaged interior HDRI, scaled to ``illuminance_lx`` on a horizontal plane."""
    return hdri(packaged_hdri_path("interior.exr"), rotation_deg, illuminance_lx=illuminance_lx, name="classroom")


def park(rotation_deg: float = 0.0, illuminance_lx: float = 10000.0) -> HdriEnvironment:
    """The packaged outdoor (garden under trees) HDRI, scaled to ``illuminance_lx``."""
    return hdri(packaged_hdri_path("forest.exr"), rotation_deg, illuminance_lx=illuminance_lx, name="park")


def iso3664_booth(target_illuminance_lx: float = 2000.0, pixel_top_height_m: float = 0.30, **kwargs) -> Iso3664Booth:
    """The ISO 3664 room of Section 5.1 (keyword arguments: the fields of :class:`Iso3664Booth`)."""
    return Iso3664Booth(target_illuminance_lx=target_illuminance_lx, pixel_top_height_m=pixel_top_height_m, **kwargs)


def uniform(radiance_rgb: ArrayLike = (1.0, 1.0, 1.0)) -> UniformEnvironment:
    """Constant ACEScg radiance from every direction."""
    return UniformEnvironment(radiance_rgb=tuple(np.asarray(radiance_rgb, float).reshape(-1)))


@dataclass(frozen=True)
class Room:
    """A lighting environment as a record: everything the stages need to know of a room.

    The scene builds it (``build``), the spectral reference lights and develops its photographs
    (``lamp``, ``development``), the experiment files name it (``preset``), the report labels it.
    :data:`ROOMS` holds the packaged ones; :func:`room_for` makes the record of a user's HDRI.

    Parameters
    ----------
    name
        The name in tables, experiment files and ``--environment``.
    build
        ``build(pixel_top_height_m) -> Environment``.
    description
        One line for people.
    illuminance_lx
        The illuminance the room gives on the pixel top (lx); None: whatever the map gives.
    lamp
        The light spectrum of an HDRI's texels for the spectral reference
        (``"cie_f3"``: the classroom's fluorescent tubes; None: daylight, Mitsuba's D65 upsampling;
        the booth's LED is the booth's own).
    development
        Which of the paper's photo developments its photographs get (Section 5.1.1): ``"booth"`` or
        ``"classroom"``.
    preset
        Whether an experiment's ``[[environments]] preset`` may name it.
    aliases
        Other names ``--environment`` accepts.
    """

    name: str
    build: Any
    description: str
    illuminance_lx: float | None = None
    lamp: str | None = None
    development: str = "booth"
    preset: bool = True
    aliases: tuple[str, ...] = ()


#: The packaged rooms by name (the only list of their names).
ROOMS: dict[str, Room] = {
    room.name: room for room in (
        Room("iso3664", lambda height: iso3664_booth(pixel_top_height_m=height),
             "the ISO 3664 viewing booth of Section 5.1 (2000 lx, D50 LEDs, gray walls)", 2000.0,
             aliases=("iso", "iso3664_booth", "booth")),
        Room("classroom", lambda height: classroom(),
             "an interior lit by fluorescent ceiling lamps (stand-in HDRI for the paper's classroom)", 500.0,
             lamp="cie_f3", development="classroom"),
        Room("park", lambda height: park(), "a garden under trees in daylight (outdoor HDRI)", 10000.0),
        Room("uniform", lambda height: uniform(), "a constant white sky (furnace tests)", None, preset=False),
    )
}
#: Names accepted by :func:`environment_from_name` (besides a file path).
ENVIRONMENT_NAMES = tuple(ROOMS)


def room_for(name: str) -> Room:
    """The record of the room called ``name``: a packaged one (or an alias), else a user's HDRI room
    (daylight, the booth's development, the map's own illuminance).

    Examples
    --------
    >>> room_for("booth").name, room_for("classroom").development, room_for("my_hall").lamp
    ('iso3664', 'classroom', None)
    """
    key = str(name)
    for room in ROOMS.values():
        if key == room.name or key in room.aliases:
            return room
    return Room(Path(key).stem or key, lambda height: hdri(key), f"the HDRI {key}", preset=False)


def environment_from_name(name_or_path: str | os.PathLike, pixel_top_height_m: float = 0.30) -> Environment:
    """A room of :data:`ROOMS` by name (or alias), or the path of an HDRI file.

    Examples
    --------
    >>> environment_from_name("iso3664").name
    'iso3664'
    >>> environment_from_name("moon")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: environment: 'moon' is neither a known environment (iso3664, classroom, park, uniform) nor an existing HDRI file
    """
    key = str(name_or_path)
    room = room_for(key)
    if room.name in ROOMS:
        return room.build(pixel_top_height_m)
    if Path(key).expanduser().is_file():
        return room.build(pixel_top_height_m)
    raise InputError(
        f"environment: {key!r} is neither a known environment ({', '.join(ENVIRONMENT_NAMES)}) "
        "nor an existing HDRI file"
    )
