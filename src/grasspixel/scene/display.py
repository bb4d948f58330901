"""A display of M x N grass pixels in one scene, its meshes built once and instanced (issue 26).

A display is many copies of a few meshes: pixels at one length and blade seed have the same grass.
:class:`PixelInstances` holds each distinct pixel geometry once (``geometries``, keyed by length and
blade seed) and the display as a tuple of :class:`PixelPlacement` (a mesh key and a translation);
:func:`build_display_scene` puts it into a :class:`grasspixel.scene.SceneDescription` (its
``instances``). The engines load each distinct grass geometry (yellow part and green grass, 55,000
vertices) once and place it per pixel (Mitsuba: a ``shapegroup`` and one ``instance`` per pixel;
Cycles: mesh datablocks shared by the pixels' objects); the frame cells and pins, 136 vertices a
pixel, are merged into one mesh each. An 8 x 8 display showing four gray levels with one blade seed
holds four pixels' grass, not 64 (``tests/test_display.py`` counts what the engines hold).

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

__all__ = ["DISPLAY_MIN_POST_MM", "GRASS_PARTS", "FLAT_PARTS", "PixelPlacement", "PixelInstances", "display_design",
           "pixel_offsets_m", "top_corners_m", "extent_corners_m", "check_display_room", "display_instances", "build_display_scene",
           "mesh_key"]

#: Thinnest post (frame profile) of a display cell, mm: a pitch below the design's frame width
#: narrows the posts and the top plate to fit between two foundations, down to a 1 mm aluminium wall
#: (an invented floor: thinner is not buildable with an extruded profile; plausible 0.5 - 5 mm).
DISPLAY_MIN_POST_MM = 1.0
#: The parts of a pixel that are instanced (the grass), and those merged into one mesh for the display.
GRASS_PARTS = ("yellow", "green")
FLAT_PARTS = ("frame", "pin")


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


def _digest(*meshes: Any) -> str:
    digest = hashlib.sha256()
    for mesh in meshes:
        digest.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
        digest.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    return digest.hexdigest()


@dataclass(frozen=True, eq=False)
class PixelInstances:
    """The pixels of a display: each distinct geometry once, and where each pixel shows one.

    The grass (the yellow part and the green grass: 55,000 vertices at the paper's design) is
    instanced: one group of both meshes per distinct geometry (length and blade seed), placed once per
    pixel. The frame cell and the pin (136 vertices together) are merged into one mesh each for the
    whole display: Mitsuba's CPU variant traces an instance at a cost that grows with the number of
    instances (a 4 x 4 display's crop: 7.0 s with four instances per pixel, 3.7 s with one, 2.2 s with
    none; subsurface model, booth, 3 m, 8 spp, one thread), so the small parts are not worth one.

    Attributes
    ----------
    rows, cols, pitch_mm
        The display's size in pixels and its centre-to-centre spacing.
    geometries
        Pixel geometry by :func:`mesh_key` (one per distinct length and blade seed).
    placements
        One :class:`PixelPlacement` per pixel, row-major.
    grass_groups
        ``{group id: {"yellow": mesh, "green": mesh}}``, one per distinct grass geometry.
    pixel_groups
        The group id of each geometry key.
    """

    rows: int
    cols: int
    pitch_mm: float
    geometries: Mapping[str, PixelGeometry]
    placements: tuple[PixelPlacement, ...]
    grass_groups: dict[str, dict[str, Any]] = field(init=False, repr=False)
    pixel_groups: dict[str, str] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if len(self.placements) != self.rows * self.cols:
            raise InputError(f"placements: {len(self.placements)} for a display of {self.rows} x {self.cols}")
        missing = sorted({p.mesh for p in self.placements} - set(self.geometries))
        if missing:
            raise InputError(f"placements: mesh {missing[0]!r} is not one of the geometries")
        groups: dict[str, dict[str, Any]] = {}
        keys: dict[str, str] = {}
        for key, geometry in self.geometries.items():
            meshes = {part: geometry.parts[part] for part in GRASS_PARTS}
            group = f"display_grass_{_digest(*meshes.values())[:16]}"
            groups.setdefault(group, meshes)
            keys[key] = group
        object.__setattr__(self, "grass_groups", groups)
        object.__setattr__(self, "pixel_groups", keys)

    @property
    def design(self) -> GrassPixelDesign:
        """The display cell's design (every geometry's but for the blade seed)."""
        return next(iter(self.geometries.values())).design

    @cached_property
    def flat_meshes(self) -> dict[str, tuple[NDArray[np.float64], NDArray[np.int64]]]:
        """The frame cells and the pins of every pixel merged: ``{part: (vertices, faces)}``, vertices in
        mm from the display's centre on the foundation-top plane."""
        merged = {}
        for part in FLAT_PARTS:
            vertices, faces, count = [], [], 0
            for placement in self.placements:
                mesh = self.geometries[placement.mesh].parts[part]
                vertices.append(np.asarray(mesh.vertices, dtype=np.float64)
                                + [placement.offset_m[0] * 1e3, placement.offset_m[1] * 1e3, 0.0])
                faces.append(np.asarray(mesh.faces, dtype=np.int64) + count)
                count += len(mesh.vertices)
            merged[part] = (np.concatenate(vertices), np.concatenate(faces))
        return merged

    def vertex_count(self) -> int:
        """Vertices of the distinct grass meshes and of the merged frame and pins (what an engine holds)."""
        grass = sum(len(m.vertices) for meshes in self.grass_groups.values() for m in meshes.values())
        return int(grass + sum(len(v) for v, _ in self.flat_meshes.values()))

    def triangle_count(self) -> int:
        """Triangles of the distinct grass meshes and of the merged frame and pins."""
        grass = sum(len(m.faces) for meshes in self.grass_groups.values() for m in meshes.values())
        return int(grass + sum(len(f) for _, f in self.flat_meshes.values()))

    def top_corners_m(self, placement: PixelPlacement, top_height_m: float) -> NDArray[np.float64]:
        """The four world corners (4, 3) of a pixel's foundation top, in order around it (m)."""
        return top_corners_m(self.design, placement.offset_m, top_height_m)

    def extent_corners_m(self, top_height_m: float) -> NDArray[np.float64]:
        """The eight world corners (8, 3) of the box over the display's plate, up to the tallest grass."""
        return extent_corners_m(self.design, self.rows, self.cols, self.pitch_mm, top_height_m)

    @cached_property
    def digest(self) -> str:
        """Digest of the distinct grass meshes, the merged frame and pins, and every placement."""
        digest = hashlib.sha256()
        for group in sorted(self.grass_groups):
            digest.update(group.encode())
        for vertices, faces in self.flat_meshes.values():
            digest.update(np.ascontiguousarray(vertices).tobytes())
            digest.update(np.ascontiguousarray(faces).tobytes())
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
        """Scene-dict entries: a ``shapegroup`` of both grasses per distinct geometry, an ``instance`` of
        it per pixel, and the merged frame cells and pins as two meshes."""
        from grasspixel.scene._mitsuba import transform
        from grasspixel.scene.assemble import mesh_to_mitsuba

        def mesh(name: str, part: str, vertices_mm: Any, faces: Any) -> Any:
            points = frame.points(np.asarray(vertices_mm, dtype=np.float64) * 1e-3 + [0.0, 0.0, top_height_m])
            return mesh_to_mitsuba(name, points, faces, materials.part_to_mitsuba(part, scene_unit_m=frame.unit_m))

        entries: dict = {}
        for group, meshes in self.grass_groups.items():
            entries[group] = {"type": "shapegroup", "id": group}
            for part, grass in meshes.items():
                entries[group][f"pixel_{part}"] = mesh(f"pixel_{part}", part, grass.vertices, grass.faces)
        for index, placement in enumerate(self.placements):
            matrix = np.eye(4)
            matrix[:2, 3] = np.asarray(placement.offset_m) / frame.unit_m
            entries[f"pixel_{index}"] = {"type": "instance", "to_world": transform(matrix),
                                         "shapegroup": {"type": "ref", "id": self.pixel_groups[placement.mesh]}}
        for part, (vertices, faces) in self.flat_meshes.items():
            entries[f"display_{part}"] = mesh(f"display_{part}", part, vertices, faces)
        return entries

    def material_parameters(self, materials: Any) -> dict[str, list[float]]:
        """``mi.traverse`` keys and values of the grass colours of every shape group."""
        values: dict[str, list[float]] = {}
        for group in self.grass_groups:
            values.update(materials.parameter_values({part: f"{group}.pixel_{part}" for part in GRASS_PARTS}))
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
