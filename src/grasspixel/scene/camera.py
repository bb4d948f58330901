"""The virtual camera: a Nikon D7000 with a 35 mm lens, placed from the paper's viewpoints.

Section 5.1.1 of the paper photographs the pixel with a Nikon D7000 (APS-C sensor, 23.6 x 15.6 mm) at
35 mm focal length, developed to 2470 x 1636 px, from a height of 1.7 m at horizontal distances
d in {1, 2, 3} m and azimuths theta in {0, 30, 60, 90} deg; Section 5.1.2 renders from the same
positions. The camera here is an ideal pinhole (Mitsuba's ``perspective`` sensor): depth of field at
f/5.6 over a 34 mm pixel seen from 1 m or more is far below a pixel of blur.

Frame (docs/architecture.md, "Conventions"; an assumption: the paper's figure is not available): world z up, metres; the
pixel's foundation top is centred on the z axis; theta = 0 puts the camera on +x (looking across
the slits, which run along y), theta = 90 on +y (looking along them). The camera aims at the
foundation-top centre with world z as its up direction.

Field of view: the horizontal one follows from the sensor width and focal length,
``2 atan(23.6 / (2 * 35)) = 37.26 deg`` (Mitsuba ``fov_axis="x"``). Pixels are square, so the
vertical extent is the width times 1636 / 2470, i.e. an effective sensor height of 15.63 mm rather
than 15.6 mm: the developed image crops 0.2 % from the sensor's aspect ratio.

Image coordinates (used by :meth:`Camera.project` and every window): x right, y down, origin at the
top-left corner of the full frame, in pixels; pixel (i, j) covers [i, i+1) x [j, j+1), so its centre
is at (i + 0.5, j + 0.5). Windows are half-open integer boxes ``(x0, y0, x1, y1)`` in those
coordinates (docs/architecture.md, "Conventions"; ``grasspixel.measure.window``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError
from grasspixel.scene._mitsuba import IDENTITY_FRAME, SceneFrame, require_mitsuba, transform
from grasspixel.validation import RULES, check_quantity

__all__ = [
    "Viewpoint",
    "VIEWPOINT_PARTS",
    "read_viewpoint",
    "PAPER_DISTANCES_M",
    "PAPER_ANGLES_DEG",
    "PAPER_VIEWPOINTS",
    "Camera",
    "Window",
    "CLOSEUP_FOCAL_LENGTH_MM",
    "CLOSEUP_DISTANCE_M",
    "CLOSEUP_ELEVATION_DEG",
    "closeup_view",
]

Window = tuple[int, int, int, int]

#: Camera distances of Section 5.1.1 (m) and azimuths (deg).
PAPER_DISTANCES_M = (1.0, 2.0, 3.0)
PAPER_ANGLES_DEG = (0.0, 30.0, 60.0, 90.0)


def _finite(name: str, value: float) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: {value!r} is not a number; a finite number is required") from None
    if not math.isfinite(number):
        raise InputError(f"{name}: {value!r} is not finite; a finite number is required")
    return number


@dataclass(frozen=True)
class Viewpoint:
    """A camera position: horizontal distance, azimuth, height and the room it is in.

    The one position type of the package: a scene's camera, a run's viewpoint (and a seat of
    ``[display]``, at the seat's eye height), a photographed viewpoint of the spectral reference and
    a photo session's viewpoint are all this record. Each field obeys its rule of
    :data:`grasspixel.validation.RULES` (``distance_m``, ``angle_deg``, ``camera_height_m``,
    ``room``); :func:`read_viewpoint` reads one from an option, a text ``"D,T"``, a list or a table.

    Parameters
    ----------
    distance_m
        Horizontal distance from the pixel's vertical axis (the world z axis), > 0.
    angle_deg
        Azimuth theta: 0 puts the camera on +x (across the slits), 90 on +y (along the slits).
    height_m
        Camera height above the floor (z = 0); the paper fixes 1.7 m.
    room
        The name of the lighting environment the camera stands in (a room of
        :data:`grasspixel.scene.lighting.ROOMS`, an experiment's ``[[environments]]`` name or a
        session's label; :func:`grasspixel.scene.lighting.room_for` gives its record); None: a
        position only (a scene's camera, whose environment the scene holds itself).

    Examples
    --------
    >>> Viewpoint(2.0, 90.0).position_m().round(6).tolist()
    [0.0, 2.0, 1.7]
    >>> view = Viewpoint(1.0, 0.0, room="iso3664")
    >>> view.key, view.label
    (('iso3664', 1.0, 0.0), 'iso3664 d=1 theta=0')
    """

    distance_m: float
    angle_deg: float
    height_m: float = 1.7
    room: str | None = None

    def __post_init__(self) -> None:
        for field_name, quantity in VIEWPOINT_PARTS:  # a room may be absent (a scene's camera)
            if getattr(self, field_name) is not None or field_name != "room":
                object.__setattr__(self, field_name, check_quantity(quantity, field_name, getattr(self, field_name)))

    @classmethod
    def from_key(cls, key: tuple[str, float, float], height_m: float = 1.7) -> "Viewpoint":
        """The viewpoint of a key ``(room, distance_m, angle_deg)`` (:attr:`key`) at ``height_m``."""
        room, distance_m, angle_deg = key
        return cls(distance_m, angle_deg, height_m, room=room)

    @property
    def key(self) -> tuple[Any, float, float]:
        """``(room, distance_m, angle_deg)``: the viewpoint in every table and dictionary of results
        (:attr:`grasspixel.tables.LabSeries.key`); the height is the run's, not part of it."""
        return (self.room, self.distance_m, self.angle_deg)

    @property
    def label(self) -> str:
        """Short text for progress lines: ``iso3664 d=1 theta=0``."""
        where = f"d={self.distance_m:g} theta={self.angle_deg:g}"
        return where if self.room is None else f"{self.room} {where}"

    def position_m(self) -> NDArray[np.float64]:
        """Camera position in world metres, shape (3,)."""
        theta = math.radians(self.angle_deg)
        return np.array(
            [self.distance_m * math.cos(theta), self.distance_m * math.sin(theta), self.height_m]
        )

    def describe(self) -> dict:
        """JSON-able description of the position (part of a scene's description, so of every render
        cache key). The room is not in it: a scene describes its environment itself."""
        return {"distance_m": self.distance_m, "angle_deg": self.angle_deg, "height_m": self.height_m}


#: The parts of a viewpoint :func:`read_viewpoint` reads, with the rule of each.
VIEWPOINT_PARTS = (("distance_m", "distance_m"), ("angle_deg", "angle_deg"), ("height_m", "camera_height_m"),
                   ("room", "room"))


def read_viewpoint(value: Any, name: str, error: type[Exception] = InputError, *, height_m: float = 1.7,
                   room: str | None = None, names: Mapping[str, str] | None = None,
                   height_quantity: str = "camera_height_m") -> Viewpoint:
    """A :class:`Viewpoint` from any input: the one reader of viewpoints.

    ``value`` is the text ``"D,T"`` or ``"D:T"`` (``--viewpoint 1,30``), a list ``[D, T]`` or ``[D, T, H]``
    (``calibration.holdout``, ``display.seats``) or a table with ``distance_m``, ``angle_deg`` and
    optionally ``height_m`` and ``room`` (command-line options, a session's ``[[viewpoint]]``).
    Every part is checked by its rule of :data:`grasspixel.validation.RULES` (the height by
    ``height_quantity``'s: a seat's ``eye_height_m``) and a bad one raises ``error`` naming it: by
    ``names`` (part to option or key) where given, else ``NAME distance`` / ``NAME angle`` for text,
    ``NAME[i]`` for a list and ``NAME.part`` for a table. ``height_m`` and ``room`` apply where the
    input gives none.

    Examples
    --------
    >>> read_viewpoint("1,30", "--viewpoint")
    Viewpoint(distance_m=1.0, angle_deg=30.0, height_m=1.7, room=None)
    >>> read_viewpoint({"distance_m": 2, "angle_deg": 0}, "viewpoint[0]", room="iso3664").key
    ('iso3664', 2.0, 0.0)
    >>> read_viewpoint("1,400", "--viewpoint")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: --viewpoint angle: 400.0 is not allowed; expected a number >= -360 and <= 360 (deg)
    """
    given: dict[str, Any] = {"height_m": height_m, "room": room}
    if isinstance(value, str):
        parts = [p.strip() for p in re.split(r"[,:]", value)]
        try:
            distance, angle = (float(p) for p in parts)
        except ValueError:
            raise error(f"{name}: {value!r} is not D,T (distance in m, angle in degrees), e.g. 1,30") from None
        given.update(distance_m=distance, angle_deg=angle)
        keys = {"distance_m": f"{name} distance", "angle_deg": f"{name} angle", "height_m": f"{name} height",
                "room": f"{name} room"}
    elif isinstance(value, Mapping):
        given.update({k: v for k, v in value.items() if v is not None})
        keys = {part: f"{name}.{part}" for part, _ in VIEWPOINT_PARTS}
    elif isinstance(value, (list, tuple)) and len(value) in (2, 3):
        given.update(zip(("distance_m", "angle_deg", "height_m"), value))
        keys = {part: f"{name}[{i}]" for i, (part, _) in enumerate(VIEWPOINT_PARTS)}
    else:
        raise error(f"{name}: {value!r} is not a viewpoint; expected D,T, [distance_m, angle_deg] or a table "
                    "with distance_m and angle_deg")
    keys.update(names or {})
    checked = {}
    for part, quantity in VIEWPOINT_PARTS:
        if part == "height_m":
            quantity = height_quantity
        if part not in given:
            raise error(f"{keys[part]}: missing; expected {RULES[quantity].allowed()}")
        checked[part] = None if given[part] is None else check_quantity(quantity, keys[part], given[part], error)
    return Viewpoint(**checked)


#: The 12 viewpoints of Section 5.1.1 (d outer, theta inner).
PAPER_VIEWPOINTS: tuple[Viewpoint, ...] = tuple(
    Viewpoint(d, a) for d in PAPER_DISTANCES_M for a in PAPER_ANGLES_DEG
)


@dataclass(frozen=True)
class Camera:
    """An ideal pinhole camera with the Nikon D7000 + 35 mm geometry of Section 5.1.1.

    Parameters
    ----------
    sensor_width_mm, sensor_height_mm
        Sensor size (APS-C, 23.6 x 15.6 mm). The width sets the field of view; the height is kept
        for reference (pixels are square, see the module docstring).
    focal_length_mm
        Lens focal length (35 mm).
    width_px, height_px
        Developed image size (2470 x 1636 px).
    near_clip_m, far_clip_m
        Mitsuba clipping distances.
    mitsuba_frame
        Scene coordinates :meth:`to_mitsuba` uses when called without ``frame`` (None: world
        metres). :func:`grasspixel.scene.build_scene` sets it to the scene's millimetre frame, so
        ``scene.camera.to_mitsuba(scene.viewpoint, scene.target_m, ...)`` fits ``scene.to_mitsuba()``.

    Examples
    --------
    >>> camera = Camera()
    >>> round(camera.fov_x_deg, 4), round(camera.focal_length_px, 2)
    (37.2623, 3663.14)
    >>> camera.project([[0.0, 0.0, 0.3]], Viewpoint(1.0, 0.0), (0.0, 0.0, 0.3)).round(6).tolist()
    [[1235.0, 818.0]]
    """

    sensor_width_mm: float = 23.6
    sensor_height_mm: float = 15.6
    focal_length_mm: float = 35.0
    width_px: int = 2470
    height_px: int = 1636
    near_clip_m: float = 0.01
    far_clip_m: float = 100.0
    mitsuba_frame: SceneFrame | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("sensor_width_mm", "sensor_height_mm", "focal_length_mm", "near_clip_m"):
            if _finite(name, getattr(self, name)) <= 0:
                raise InputError(f"{name}: {getattr(self, name)!r} must be > 0")
        if _finite("far_clip_m", self.far_clip_m) <= self.near_clip_m:
            raise InputError(f"far_clip_m: {self.far_clip_m!r} must exceed near_clip_m {self.near_clip_m!r}")
        for name in ("width_px", "height_px"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise InputError(f"{name}: {value!r} must be a positive integer")
            object.__setattr__(self, name, int(value))

    @property
    def fov_x_deg(self) -> float:
        """Horizontal field of view, from the sensor width and the focal length (deg)."""
        return math.degrees(2.0 * math.atan(self.sensor_width_mm / (2.0 * self.focal_length_mm)))

    @property
    def focal_length_px(self) -> float:
        """Focal length in pixels (the same on both axes: square pixels)."""
        return (self.width_px / 2.0) / math.tan(math.radians(self.fov_x_deg) / 2.0)

    @property
    def frame_px(self) -> Window:
        """The full frame as a window ``(0, 0, width_px, height_px)``."""
        return (0, 0, self.width_px, self.height_px)

    def look_at(self, viewpoint: Viewpoint, target_m: ArrayLike) -> NDArray[np.float64]:
        """Camera-to-world matrix (4 x 4) in Mitsuba's convention.

        Columns: camera x (pointing to the image's left, as in Mitsuba's ``look_at``), camera up,
        viewing direction, position. World z is the up reference.
        """
        origin = viewpoint.position_m()
        target = np.asarray(target_m, dtype=np.float64).reshape(3)
        forward = target - origin
        norm = np.linalg.norm(forward)
        if norm == 0:
            raise InputError(f"target_m: {target.tolist()} coincides with the camera position")
        forward /= norm
        left = np.cross([0.0, 0.0, 1.0], forward)
        if np.linalg.norm(left) < 1e-9:
            raise InputError(f"viewpoint: {viewpoint} looks straight down; the up direction is undefined")
        left /= np.linalg.norm(left)
        up = np.cross(forward, left)
        matrix = np.eye(4)
        matrix[:3, 0], matrix[:3, 1], matrix[:3, 2], matrix[:3, 3] = left, up, forward, origin
        return matrix

    def camera_coordinates(
        self, points_world_m: ArrayLike, viewpoint: Viewpoint, target_m: ArrayLike
    ) -> NDArray[np.float64]:
        """Points in camera coordinates (left, up, depth along the view), shape (N, 3)."""
        points = np.asarray(points_world_m, dtype=np.float64).reshape(-1, 3)
        matrix = self.look_at(viewpoint, target_m)
        return (points - matrix[:3, 3]) @ matrix[:3, :3]

    def project(
        self, points_world_m: ArrayLike, viewpoint: Viewpoint, target_m: ArrayLike
    ) -> NDArray[np.float64]:
        """Full-frame pixel coordinates (x right, y down, origin top-left) of world points, (N, 2).

        Agrees with Mitsuba's ``perspective`` sensor of :meth:`to_mitsuba` (tested to well under
        0.5 px). Points behind the camera raise :class:`InputError`.
        """
        local = self.camera_coordinates(points_world_m, viewpoint, target_m)
        depth = local[:, 2]
        if np.any(depth <= 0):
            raise InputError("points_world_m: some points lie behind the camera; cannot project them")
        f = self.focal_length_px
        x = self.width_px / 2.0 - f * local[:, 0] / depth
        y = self.height_px / 2.0 - f * local[:, 1] / depth
        return np.stack([x, y], axis=1)

    def check_window(self, window_px: ArrayLike | None) -> Window:
        """Validate a window ``(x0, y0, x1, y1)`` (None means the full frame) against the frame."""
        if window_px is None:
            return self.frame_px
        values = tuple(np.asarray(window_px).reshape(-1).tolist())
        if len(values) != 4 or any(int(v) != v for v in values):
            raise InputError(f"window_px: {window_px!r} must be four integers (x0, y0, x1, y1)")
        x0, y0, x1, y1 = (int(v) for v in values)
        if not (0 <= x0 < x1 <= self.width_px and 0 <= y0 < y1 <= self.height_px):
            raise InputError(
                f"window_px: {(x0, y0, x1, y1)} must satisfy 0 <= x0 < x1 <= {self.width_px} and "
                f"0 <= y0 < y1 <= {self.height_px}"
            )
        return (x0, y0, x1, y1)

    def to_mitsuba(
        self,
        viewpoint: Viewpoint,
        target_m: ArrayLike,
        window_px: ArrayLike | None = None,
        spp: int = 64,
        seed: int = 0,
        frame: SceneFrame | None = None,
    ) -> dict:
        """Mitsuba sensor dictionary: ``perspective`` + ``hdrfilm`` cropped to the window.

        ``frame`` gives Mitsuba's scene coordinates (default: world metres); the sensor stays rigid.

        The film keeps the full-frame size and crops to ``window_px``, so the crop's pixel (0, 0) is
        full-frame pixel (x0, y0); the box reconstruction filter makes every pixel the plain mean of
        its samples (no leakage across window or patch edges). The sampler is ``independent`` with
        ``spp`` samples per pixel and the given ``seed``.
        """
        if int(spp) != spp or spp < 1:
            raise InputError(f"spp: {spp!r} must be a positive integer")
        if int(seed) != seed or seed < 0:
            raise InputError(f"seed: {seed!r} must be a non-negative integer")
        x0, y0, x1, y1 = self.check_window(window_px)
        require_mitsuba()
        frame = frame or self.mitsuba_frame or IDENTITY_FRAME
        matrix = self.look_at(viewpoint, target_m)
        matrix[:3, 3] = frame.points(matrix[:3, 3])
        return {
            "type": "perspective",
            "fov_axis": "x",
            "fov": self.fov_x_deg,
            "near_clip": self.near_clip_m / frame.unit_m,
            "far_clip": self.far_clip_m / frame.unit_m,
            "to_world": transform(matrix),
            "film": {
                "type": "hdrfilm",
                "width": self.width_px,
                "height": self.height_px,
                "crop_offset_x": x0,
                "crop_offset_y": y0,
                "crop_width": x1 - x0,
                "crop_height": y1 - y0,
                "pixel_format": "rgb",
                "component_format": "float32",
                "rfilter": {"type": "box"},
            },
            "sampler": {"type": "independent", "sample_count": int(spp), "seed": int(seed)},
        }

    def describe(self) -> dict:
        """JSON-able description."""
        return {
            "model": "pinhole",
            "sensor_width_mm": self.sensor_width_mm,
            "sensor_height_mm": self.sensor_height_mm,
            "focal_length_mm": self.focal_length_mm,
            "width_px": self.width_px,
            "height_px": self.height_px,
            "near_clip_m": self.near_clip_m,
            "far_clip_m": self.far_clip_m,
        }


def bounding_window(points_px: ArrayLike, camera: Camera, name: str = "points") -> Window:
    """Smallest integer window containing the points (half-open), clipped to the frame."""
    points = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    x0 = max(0, int(math.floor(points[:, 0].min())))
    y0 = max(0, int(math.floor(points[:, 1].min())))
    x1 = min(camera.width_px, int(math.ceil(points[:, 0].max())))
    y1 = min(camera.height_px, int(math.ceil(points[:, 1].max())))
    if x1 <= x0 or y1 <= y0:
        raise InputError(f"{name}: projects outside the frame (window {(x0, y0, x1, y1)})")
    return (x0, y0, x1, y1)


#: The close-up camera (``grasspixel render --closeup``, a run's close-ups): a 90 mm lens on the same
#: sensor (14.9 deg across) at ``CLOSEUP_DISTANCE_M`` from the foundation-top centre frames the 33.5 mm
#: pixel with its frame plate around it (about 52 mm across) in the full 2470 x 1636 frame, about 74 px
#: per mm.
CLOSEUP_FOCAL_LENGTH_MM = 90.0
CLOSEUP_DISTANCE_M = 0.2
#: Default elevation of the close-up camera above the pixel's horizon (deg): between the 25 deg of the
#: farthest viewpoint (3 m) and the 54 deg of the nearest, so the slits' depth and the grass's lean show.
CLOSEUP_ELEVATION_DEG = 35.0


def closeup_view(angle_deg: float, elevation_deg: float, pixel_top_height_m: float = 0.30,
                 width_px: int | None = None, name: str = "elevation_deg") -> tuple[Viewpoint, Camera]:
    """The (Viewpoint, Camera) of a close oblique picture of the pixel.

    The camera is :data:`CLOSEUP_DISTANCE_M` from the foundation-top centre, ``elevation_deg``
    above its horizon at azimuth ``angle_deg``, with a :data:`CLOSEUP_FOCAL_LENGTH_MM` lens.
    ``width_px`` makes a smaller image of the same view (the frame's aspect ratio; None: the
    full 2470 x 1636 frame); ``name`` is how error messages call the elevation.

    Examples
    --------
    >>> view, camera = closeup_view(0.0, 35.0)
    >>> round(view.distance_m, 4), round(view.height_m, 4), camera.focal_length_mm
    (0.1638, 0.4147, 90.0)
    >>> closeup_view(0.0, 35.0, width_px=618)[1].height_px
    409
    """
    from grasspixel.errors import InputError

    if not (math.isfinite(elevation_deg) and 0.0 < elevation_deg < 90.0):
        raise InputError(f"{name}: {elevation_deg!r} must lie in (0, 90)")
    e = math.radians(elevation_deg)
    view = Viewpoint(CLOSEUP_DISTANCE_M * math.cos(e), angle_deg,
                     height_m=pixel_top_height_m + CLOSEUP_DISTANCE_M * math.sin(e))
    camera = Camera(focal_length_mm=CLOSEUP_FOCAL_LENGTH_MM)
    if width_px is not None:
        if int(width_px) != width_px or not 16 <= width_px <= camera.width_px:
            raise InputError(f"closeup width_px: {width_px!r} must be a whole number from 16 to {camera.width_px}")
        camera = Camera(focal_length_mm=CLOSEUP_FOCAL_LENGTH_MM, width_px=int(width_px),
                        height_px=max(1, round(int(width_px) * camera.height_px / camera.width_px)))
    return view, camera
