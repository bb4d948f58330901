"""A display of M x N grass pixels in one scene, its meshes built once and instanced (issue 26).

A display is many copies of a few meshes: every pixel has the same frame cell, pixels with one blade
seed share their yellow part, and pixels at one length and seed share their green grass (and pixels
at one length their pin). :class:`PixelInstances` holds each distinct pixel geometry once
(``geometries``, keyed by length and blade seed) and the display as a tuple of
:class:`PixelPlacement` (a mesh key and a translation); :func:`build_display_scene` puts it into a
:class:`grasspixel.scene.SceneDescription` (its ``instances``). The engines load every *distinct part
mesh* once (Mitsuba: one ``shapegroup`` per part mesh and one ``instance`` per pixel and part;
Cycles: one mesh datablock per part mesh, shared by the pixels' objects), so an 8 x 8 display of one
blade seed holds the triangles of one pixel plus one green grass and pin per distinct length, not
64 pixels' (``tests/test_display.py`` counts what the engine holds).

Layout (the world frame of :mod:`grasspixel.scene.camera`): the display's centre is the world z axis,
where a single pixel's foundation top is, so the camera aims at the display's centre and the
chart-only scene of a viewpoint is the one of a single pixel. Pixel ``(row, col)`` of an image of
``rows x cols`` pixels has its foundation-top centre at
``x = (row - (rows - 1) / 2) * pitch``, ``y = (col - (cols - 1) / 2) * pitch``: a viewer at
theta = 0 (on +x, looking across the slits) sees row 0 (the image's top row) farthest away, at the top
of the picture, and column 0 (the image's left column) on the left (the camera's left is -y there).

Frame: each pixel keeps the design's aluminium frame with its width and depth set to the pitch
(:func:`display_design`), so the cells' top plates tile into one plate with a square opening per
pixel. At the paper's 110 mm frame the display pixel is the paper's pixel exactly.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError
from grasspixel.pixel import GrassPixelDesign, PixelGeometry, build_pixel

__all__ = ["DISPLAY_MIN_POST_MM", "PixelPlacement", "PixelInstances", "display_design", "pixel_offsets_m",
           "top_corners_m", "extent_corners_m", "check_display_room", "display_instances", "build_display_scene",
           "mesh_key"]

#: Thinnest post (frame profile) of a display cell, mm: a pitch below the design's frame width
#: narrows the posts and the top plate to fit between two foundations, down to a 1 mm aluminium wall
#: (an invented floor: thinner is not buildable with an extruded profile; plausible 0.5 - 5 mm).
DISPLAY_MIN_POST_MM = 1.0
#: The parts of a pixel, in the order of :attr:`grasspixel.pixel.PixelGeometry.parts`.
_PARTS = ("yellow", "green", "pin", "frame")


def display_design(design: GrassPixelDesign, pitch_mm: float) -> GrassPixelDesign:
    """The pixel design of a display cell: the frame's width and depth are the pitch.

    The posts keep the design's profile when it fits; otherwise they shrink so that twice the frame
    clearance is left on each side of the foundation, down to :data:`DISPLAY_MIN_POST_MM`, and the
    top plate is no thicker than the posts.

    Examples
    --------
    >>> display_design(GrassPixelDesign(), 110.0) == GrassPixelDesign()
    True
    >>> round(display_design(GrassPixelDesign(), 40.0).frame_profile_mm, 3)
    2.85
    """
    pitch = float(pitch_mm)
    foundation = max(design.foundation_width_mm, design.foundation_depth_mm)
    profile = design.frame_profile_mm
    if not (math.isfinite(pitch) and pitch > 0):
        raise InputError(f"pitch_mm: {pitch_mm!r} must be a finite number > 0 (mm)")
    if pitch - 2 * profile <= foundation + 2 * design.frame_clearance_mm:
        profile = (pitch - foundation) / 2.0 - 2.0 * design.frame_clearance_mm
    if profile < DISPLAY_MIN_POST_MM:
        smallest = foundation + 4.0 * design.frame_clearance_mm + 2.0 * DISPLAY_MIN_POST_MM
        raise InputError(f"pitch_mm: {pitch:g} mm leaves no room for the frame between two {foundation:g} mm "
                         f"foundations; allowed: >= {smallest:g} mm")
    return dataclasses.replace(design, frame_width_mm=pitch, frame_depth_mm=pitch, frame_profile_mm=profile,
                               frame_plate_thickness_mm=min(design.frame_plate_thickness_mm, profile))


def mesh_key(length_mm: float, seed: int) -> str:
    """The key of a pixel geometry: its green length and blade seed.

    Examples
    --------
    >>> mesh_key(7.5, 3)
    'length_7.5_seed_3'
    """
    return f"length_{float(length_mm)!r}_seed_{int(seed)}"


@dataclass(frozen=True)
class PixelPlacement:
    """One pixel of a display: where it is (image row and column), which geometry it shows, and the
    world translation (x, y in m) of its foundation-top centre from the display's centre."""

    row: int
    col: int
    mesh: str
    offset_m: tuple[float, float]


def top_corners_m(design: GrassPixelDesign, offset_m: ArrayLike, top_height_m: float) -> NDArray[np.float64]:
    """The four world corners (4, 3) of the foundation top of a pixel at ``offset_m`` (x, y), in order (m)."""
    hx, hy = design.foundation_width_mm / 2e3, design.foundation_depth_mm / 2e3
    x, y = (float(v) for v in np.asarray(offset_m).reshape(2))
    return np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]]) + [x, y, top_height_m]


def extent_corners_m(design: GrassPixelDesign, rows: int, cols: int, pitch_mm: float,
                     top_height_m: float) -> NDArray[np.float64]:
    """The eight world corners (8, 3) of the box over a display's plate, up to its tallest grass (m)."""
    half_x, half_y = rows * float(pitch_mm) / 2e3, cols * float(pitch_mm) / 2e3
    height = max(design.yellow_height_mm, design.max_green_length_mm) * 1e-3
    return np.array([[sx * half_x, sy * half_y, top_height_m + z] for z in (0.0, height)
                     for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])


def check_display_room(corners_m: ArrayLike, environment: Any) -> None:
    """An InputError when a corner of the display's box lies outside the environment's room."""
    for corner in np.asarray(corners_m, dtype=np.float64).reshape(-1, 3):
        if not environment.contains(corner):
            raise InputError(f"display: its corner at {np.round(corner, 3).tolist()} m is outside the room of "
                             f"environment {environment.name!r}; use fewer pixels or a smaller pitch")


def _digest(mesh: Any) -> str:
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    return digest.hexdigest()


@dataclass(frozen=True, eq=False)
class PixelInstances:
    """The pixels of a display: each distinct geometry once, and where each pixel shows one.

    Attributes
    ----------
    rows, cols, pitch_mm
        The display's size in pixels and its centre-to-centre spacing.
    geometries
        Pixel geometry by :func:`mesh_key` (one per distinct length and blade seed).
    placements
        One :class:`PixelPlacement` per pixel, row-major.
    """

    rows: int
    cols: int
    pitch_mm: float
    geometries: Mapping[str, PixelGeometry]
    placements: tuple[PixelPlacement, ...]
    part_meshes: dict[str, tuple[str, Any]] = field(init=False, repr=False)
    pixel_groups: dict[str, dict[str, str]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if len(self.placements) != self.rows * self.cols:
            raise InputError(f"placements: {len(self.placements)} for a display of {self.rows} x {self.cols}")
        missing = sorted({p.mesh for p in self.placements} - set(self.geometries))
        if missing:
            raise InputError(f"placements: mesh {missing[0]!r} is not one of the geometries")
        meshes: dict[str, tuple[str, Any]] = {}
        groups: dict[str, dict[str, str]] = {}
        for key, geometry in self.geometries.items():
            groups[key] = {}
            for part in _PARTS:
                mesh = geometry.parts[part]
                group = f"display_{part}_{_digest(mesh)[:16]}"
                meshes.setdefault(group, (part, mesh))
                groups[key][part] = group
        object.__setattr__(self, "part_meshes", meshes)
        object.__setattr__(self, "pixel_groups", groups)

    @property
    def design(self) -> GrassPixelDesign:
        """The display cell's design (every geometry's but for the blade seed)."""
        return next(iter(self.geometries.values())).design

    def vertex_count(self) -> int:
        """Vertices of the distinct part meshes (what an instancing engine holds)."""
        return int(sum(len(mesh.vertices) for _, mesh in self.part_meshes.values()))

    def triangle_count(self) -> int:
        """Triangles of the distinct part meshes."""
        return int(sum(len(mesh.faces) for _, mesh in self.part_meshes.values()))

    def top_corners_m(self, placement: PixelPlacement, top_height_m: float) -> NDArray[np.float64]:
        """The four world corners (4, 3) of a pixel's foundation top, in order around it (m)."""
        return top_corners_m(self.design, placement.offset_m, top_height_m)

    def extent_corners_m(self, top_height_m: float) -> NDArray[np.float64]:
        """The eight world corners (8, 3) of the box over the display's plate, up to the tallest grass."""
        return extent_corners_m(self.design, self.rows, self.cols, self.pitch_mm, top_height_m)

    @cached_property
    def digest(self) -> str:
        """Digest of the distinct part meshes and of every placement."""
        digest = hashlib.sha256()
        for group in sorted(self.part_meshes):
            digest.update(group.encode())
        for p in self.placements:
            digest.update(f"{p.row},{p.col},{p.mesh},{p.offset_m[0]!r},{p.offset_m[1]!r};".encode())
        return digest.hexdigest()

    def describe(self) -> dict:
        """JSON-able: size, pitch, the geometries (length and seed) and the placements."""
        return {
            "rows": self.rows, "cols": self.cols, "pitch_mm": self.pitch_mm,
            "geometries": {key: {"green_length_mm": g.green_length_mm, "seed": g.design.seed}
                           for key, g in sorted(self.geometries.items())},
            "placements": [[p.row, p.col, p.mesh] for p in self.placements],
        }

    def to_mitsuba(self, materials: Any, frame: Any, top_height_m: float) -> dict:
        """Scene-dict entries: one ``shapegroup`` per distinct part mesh, one ``instance`` per pixel and part."""
        from grasspixel.scene._mitsuba import transform
        from grasspixel.scene.assemble import mesh_to_mitsuba

        entries: dict = {}
        for group, (part, mesh) in self.part_meshes.items():
            vertices = frame.points(np.asarray(mesh.vertices, dtype=np.float64) * 1e-3 + [0.0, 0.0, top_height_m])
            shape_id = f"pixel_{part}"
            part_dict = materials.part_to_mitsuba(part, scene_unit_m=frame.unit_m)
            entries[group] = {"type": "shapegroup", "id": group,
                              shape_id: mesh_to_mitsuba(shape_id, vertices, mesh.faces, part_dict)}
        for index, placement in enumerate(self.placements):
            matrix = np.eye(4)
            matrix[:2, 3] = np.asarray(placement.offset_m) / frame.unit_m
            for part, group in self.pixel_groups[placement.mesh].items():
                entries[f"pixel_{index}_{part}"] = {"type": "instance", "to_world": transform(matrix),
                                                    "shapegroup": {"type": "ref", "id": group}}
        return entries

    def material_parameters(self, materials: Any) -> dict[str, list[float]]:
        """``mi.traverse`` keys and values of the grass colours of every yellow and green shape group."""
        values: dict[str, list[float]] = {}
        for group, (part, _) in self.part_meshes.items():
            if part not in ("yellow", "green"):
                continue
            path = f"{group}.pixel_{part}"
            other = "green" if part == "yellow" else "yellow"
            found = materials.parameter_values({part: path, other: "-"})
            values.update({k: v for k, v in found.items() if k.startswith(path + ".")})
        return values


def pixel_offsets_m(rows: int, cols: int, pitch_mm: float) -> NDArray[np.float64]:
    """World (x, y) of each pixel's foundation-top centre from the display's centre, (rows, cols, 2) m
    (the layout of the module docstring).

    Examples
    --------
    >>> pixel_offsets_m(1, 2, 100.0).tolist()
    [[[0.0, -0.05], [0.0, 0.05]]]
    """
    row, col = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    return np.stack([(row - (rows - 1) / 2.0), (col - (cols - 1) / 2.0)], axis=-1) * float(pitch_mm) * 1e-3


def display_instances(design: GrassPixelDesign, lengths_mm: ArrayLike, seeds: ArrayLike,
                      pitch_mm: float) -> PixelInstances:
    """The :class:`PixelInstances` of a display: ``lengths_mm`` and ``seeds`` are (rows, cols) arrays
    (row 0 the image's top row); each distinct (length, seed) is built once with
    :func:`grasspixel.pixel.build_pixel` on :func:`display_design`."""
    lengths = np.asarray(lengths_mm, dtype=np.float64)
    seed_grid = np.asarray(seeds)
    if lengths.ndim != 2 or lengths.size == 0 or seed_grid.shape != lengths.shape:
        raise InputError(f"lengths_mm, seeds: expected two (rows, cols) arrays of one shape, got "
                         f"{lengths.shape} and {seed_grid.shape}")
    cell = display_design(design, pitch_mm)
    rows, cols = lengths.shape
    offsets = pixel_offsets_m(rows, cols, pitch_mm)
    geometries: dict[str, PixelGeometry] = {}
    placements = []
    for row in range(rows):
        for col in range(cols):
            length, seed = float(lengths[row, col]), int(seed_grid[row, col])
            key = mesh_key(length, seed)
            if key not in geometries:
                geometries[key] = build_pixel(dataclasses.replace(cell, seed=seed), length)
            placements.append(PixelPlacement(row, col, key, (float(offsets[row, col, 0]), float(offsets[row, col, 1]))))
    return PixelInstances(rows, cols, float(pitch_mm), geometries, tuple(placements))


def build_display_scene(instances: PixelInstances, viewpoint: Any, environment: Any, materials: Any = None,
                        camera: Any = None, pixel_top_height_m: float = 0.30, *,
                        exposure: float | None = None) -> Any:
    """The scene of a display seen from one viewpoint (no chart: the measurement's chart-only scene
    of the same viewpoint serves it, see the module docstring); a
    :class:`grasspixel.scene.SceneDescription` with ``instances``."""
    from grasspixel.scene.assemble import SceneDescription, check_scene_inputs
    from grasspixel.scene.camera import Camera
    from grasspixel.scene.materials import GrassMaterials

    exposure_value = check_scene_inputs(environment, pixel_top_height_m, exposure)
    check_display_room(instances.extent_corners_m(pixel_top_height_m), environment)
    return SceneDescription(design=instances.design, green_length_mm=None, geometry=None, viewpoint=viewpoint,
                            camera=camera or Camera(), environment=environment,
                            materials=materials or GrassMaterials(), chart=None,
                            pixel_top_height_m=float(pixel_top_height_m), exposure=exposure_value,
                            instances=instances)
