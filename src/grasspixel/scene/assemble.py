"""Assembling a scene for one viewpoint: pixel meshes, materials, chart, environment and camera.

Section 4.1 of the paper: "a light source, a grass pixel CG model, a color checker CG model, and a
virtual camera are placed in the CG space". :func:`build_scene` does that and returns a
:class:`SceneDescription`, which knows its measurement windows (projected foundation top, chart,
chart patches) and produces a complete dictionary for ``mitsuba.load_dict``.

Placement: the meshes of :func:`grasspixel.pixel.build_pixel` (millimetres, origin at the centre
of the foundation top) are scaled to metres and raised so that the foundation top is centred on
the world z axis at ``pixel_top_height_m`` (0.30 m: the 300 mm frame standing on the floor).

Exposure: every emitter is multiplied by :attr:`SceneDescription.exposure`, by default
``pi / environment.reference_illuminance_lx``, so that a perfect white diffuser lying on the pixel
top would render at 1.0 and an 18 % gray card at 0.18, like the paper's camera exposed on a gray
card (Section 5.1.1). Renders are therefore linear ACEScg in [0, ~1] in every environment;
``exposure`` is recorded in :meth:`SceneDescription.describe`.

Units handed to Mitsuba: millimetres with the origin at the foundation-top centre
(:class:`grasspixel.scene.SceneFrame`): Mitsuba offsets new rays by about 1e-4 x (1 + |p|) scene
units, which in metres would be 0.1 mm, as thick as a green blade. Everything a user sees
(``project``, windows, ``pixel_parts_m``, placements) stays in world metres.

Integrator: ``volpath`` for the sub-surface grass models (media inside the grasses), ``path``
otherwise. The default path depth and the depth where Russian roulette starts are the materials'
(:data:`grasspixel.scene.materials.MODEL_PATH_DEPTHS`; see ``docs/scene.md`` for the measurements
behind them), and 32 / 5 for scenes without the pixel.

The chart depends on neither the green length nor the grass materials, so the chart is rendered
once per viewpoint and environment from :meth:`SceneDescription.chart_scene` (chart and
environment only): the placement of :mod:`grasspixel.scene.chart` keeps the pixel from shadowing or
hiding it.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color import Chart
from grasspixel.errors import InputError
from grasspixel.pixel import GrassPixelDesign, PixelGeometry, build_pixel
from grasspixel.scene._mitsuba import SceneFrame, require_mitsuba
from grasspixel.scene.camera import Camera, Viewpoint, Window, bounding_window
from grasspixel.scene.chart import ChartBoard, ChartPlacement, chart_board
from grasspixel.scene.lighting import Environment
from grasspixel.scene.materials import GrassMaterials

__all__ = [
    "SCENE_VERSION",
    "PIXEL_SHAPE_IDS",
    "SceneDescription",
    "build_scene",
    "build_chart_scene",
    "mesh_to_mitsuba",
]

#: Bumped whenever the scene a description maps to changes (part of every cache key).
SCENE_VERSION = 1
#: Mitsuba shape ids of the pixel parts.
PIXEL_SHAPE_IDS = {"yellow": "pixel_yellow", "green": "pixel_green", "pin": "pixel_pin", "frame": "pixel_frame"}


def mesh_to_mitsuba(name: str, vertices_m: ArrayLike, faces: ArrayLike, part_dict: dict):
    """A ``mi.Mesh`` built in memory from arrays, with the BSDF / interior medium of ``part_dict``."""
    mi = require_mitsuba()
    vertices = np.ascontiguousarray(np.asarray(vertices_m, dtype=np.float32).reshape(-1, 3))
    faces_u32 = np.ascontiguousarray(np.asarray(faces, dtype=np.uint32).reshape(-1, 3))
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(part_dict["bsdf"])
    if "interior" in part_dict:
        props["interior"] = mi.load_dict(part_dict["interior"])
    mesh = mi.Mesh(name, len(vertices), len(faces_u32), props=props)
    params = mi.traverse(mesh)
    # The buffers' own types (a JIT array or, in scalar variants, a dynamic CPU array) take the
    # flattened (x0, y0, z0, x1, ...) layout in every variant.
    params["vertex_positions"] = type(params["vertex_positions"])(vertices.reshape(-1))
    params["faces"] = type(params["faces"])(faces_u32.reshape(-1))
    params.update()
    return mesh


def _inscribed_box(quad: NDArray[np.float64]) -> tuple[int, int, int, int]:
    """Largest centred axis-aligned integer box inside a convex projected quad (see the class)."""
    center = quad.mean(axis=0)
    half = (quad.max(axis=0) - quad.min(axis=0)) / 2.0
    edges = np.roll(quad, -1, axis=0) - quad
    orientation = np.sign(edges[0, 0] * edges[1, 1] - edges[0, 1] * edges[1, 0])

    def inside(scale: float) -> bool:
        corners = center + scale * half * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
        rel = corners[:, None, :] - quad[None, :, :]
        cross = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]
        return bool(np.all(cross * orientation >= 0))

    low, high = 0.0, 1.0
    for _ in range(40):
        mid = (low + high) / 2.0
        low, high = (mid, high) if inside(mid) else (low, mid)
    x0, y0 = np.ceil(center - low * half).astype(int)
    x1, y1 = np.floor(center + low * half).astype(int)
    return int(x0), int(y0), int(max(x1, x0 + 1)), int(max(y1, y0 + 1))


def _json_value(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return [_json_value(v) for v in value]
    return value


@dataclass(frozen=True, eq=False)
class SceneDescription:
    """Everything that determines a render of one view (create with :func:`build_scene`).

    Attributes
    ----------
    design, green_length_mm, geometry
        The pixel (None in a chart-only scene).
    viewpoint, camera, environment, materials, chart
        The other inputs; ``chart`` is a placed :class:`~grasspixel.scene.chart.ChartBoard` or None.
    pixel_top_height_m
        World height of the foundation top.
    exposure
        Factor applied to every emitter (see the module docstring).
    instances
        A display's pixels (:class:`grasspixel.scene.display.PixelInstances`, built by
        :func:`grasspixel.scene.display.build_display_scene`; ``geometry`` is then None and
        ``pixel_window_px`` bounds every pixel's top); None: a single pixel (or a chart) scene, whose
        description and cache key are what they were before displays existed.
    pixel_window_px, chart_window_px, chart_patch_boxes_px
        Full-frame windows ``(x0, y0, x1, y1)``: the bounding box of the projected foundation top,
        the bounding box of the projected card, and one box per patch, shape (24, 4) int: the
        largest axis-aligned box centred on the projected patch centre (with the aspect of the
        patch's bounding box) whose pixels all lie on the patch. Seen from theta = 0 or 90 the card
        appears turned by about 40 deg, and the bounding box of a turned patch would include its
        gutters; the inscribed box never does, and the measurement's inset then keeps its centre.
    """

    design: GrassPixelDesign | None
    green_length_mm: float | None
    geometry: PixelGeometry | None
    viewpoint: Viewpoint
    camera: Camera
    environment: Environment
    materials: GrassMaterials
    chart: ChartBoard | None
    pixel_top_height_m: float
    exposure: float
    instances: Any = None
    pixel_window_px: Window | None = field(init=False)
    chart_window_px: Window | None = field(init=False)
    chart_patch_boxes_px: NDArray[np.int64] | None = field(init=False)

    def __post_init__(self) -> None:
        # The camera's own sensor dictionaries must match this scene's Mitsuba frame.
        if self.camera.mitsuba_frame != self.frame:
            object.__setattr__(self, "camera", dataclasses.replace(self.camera, mitsuba_frame=self.frame))
        position = self.viewpoint.position_m()
        if not self.environment.contains(position):
            raise InputError(
                f"viewpoint: the camera at {position.round(3).tolist()} m is outside the room of "
                f"environment {self.environment.name!r}"
            )
        target = self.target_m
        pixel_window = None
        if self.design is not None:
            corners = self.foundation_top_corners_m() if self.instances is None else np.concatenate(
                [self.instances.top_corners_m(p, self.pixel_top_height_m) for p in self.instances.placements])
            pixel_window = bounding_window(self.camera.project(corners, self.viewpoint, target), self.camera,
                                           "pixel top")
        object.__setattr__(self, "pixel_window_px", pixel_window)
        chart_window, boxes = None, None
        if self.chart is not None:
            corners = self.camera.project(self.chart.card_corners_m(), self.viewpoint, target)
            chart_window = bounding_window(corners, self.camera, "chart")
            quads = self.chart.patch_quads_m()
            projected = self.camera.project(quads.reshape(-1, 3), self.viewpoint, target).reshape(-1, 4, 2)
            boxes = np.array([_inscribed_box(q) for q in projected], dtype=np.int64)
            boxes.setflags(write=False)
        object.__setattr__(self, "chart_window_px", chart_window)
        object.__setattr__(self, "chart_patch_boxes_px", boxes)

    # --- geometry ------------------------------------------------------------------------------
    @property
    def target_m(self) -> NDArray[np.float64]:
        """The camera's aim: the foundation-top centre."""
        return np.array([0.0, 0.0, self.pixel_top_height_m])

    def foundation_top_corners_m(self) -> NDArray[np.float64]:
        """The four world corners (4, 3) of the foundation top, in order around it (m)."""
        hx, hy = self.design.foundation_width_mm / 2e3, self.design.foundation_depth_mm / 2e3
        return np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]]) + self.target_m

    @property
    def has_pixel(self) -> bool:
        return self.geometry is not None or self.instances is not None

    @property
    def chart_patch_quads_px(self) -> NDArray[np.float64] | None:
        """Projected corners of every patch, (24, 4, 2) full-frame px (exact, not boxed)."""
        if self.chart is None:
            return None
        quads = self.chart.patch_quads_m().reshape(-1, 3)
        return self.camera.project(quads, self.viewpoint, self.target_m).reshape(-1, 4, 2)

    def pixel_parts_m(self) -> dict[str, tuple[NDArray[np.float64], NDArray[np.int64]]]:
        """World-space (metres) vertices and faces of every pixel part."""
        if self.geometry is None:
            return {}
        offset = self.target_m
        return {
            name: (np.asarray(mesh.vertices, dtype=np.float64) * 1e-3 + offset, np.asarray(mesh.faces))
            for name, mesh in self.geometry.parts.items()
        }

    # --- rendering -----------------------------------------------------------------------------
    @property
    def frame(self) -> SceneFrame:
        """Mitsuba's coordinates: millimetres, origin at the foundation-top centre (see SceneFrame)."""
        return SceneFrame.pixel(self.pixel_top_height_m)

    @property
    def uses_media(self) -> bool:
        return self.has_pixel and self.materials.uses_media

    @property
    def default_max_depth(self) -> int:
        return self.materials.default_max_depth if self.has_pixel else 32

    @property
    def default_rr_depth(self) -> int:
        return self.materials.default_rr_depth if self.has_pixel else 5

    def integrator_to_mitsuba(self, max_depth: int | None = None, rr_depth: int | None = None) -> dict:
        """The integrator dictionary (``volpath`` with media, else ``path``)."""
        depth = self.default_max_depth if max_depth is None else int(max_depth)
        if depth < 1 and depth != -1:
            raise InputError(f"max_depth: {max_depth!r} must be >= 1 (or -1 for unlimited)")
        if rr_depth is None:
            rr_depth = self.default_rr_depth
        if rr_depth < 1:
            raise InputError(f"rr_depth: {rr_depth!r} must be >= 1")
        kind = "volpath" if self.uses_media else "path"
        return {"type": kind, "max_depth": depth, "rr_depth": int(rr_depth)}

    def to_mitsuba(
        self,
        window_px: ArrayLike | None = None,
        spp: int = 64,
        seed: int = 0,
        max_depth: int | None = None,
        rr_depth: int | None = None,
    ) -> dict:
        """A complete scene dictionary for ``mitsuba.load_dict`` (the active variant).

        ``window_px`` crops the film (None: the full frame); ``max_depth`` / ``rr_depth`` default to
        :attr:`default_max_depth` and the model's Russian-roulette depth. Mitsuba objects (meshes,
        bitmaps, transforms) are created fresh at each call.
        """
        frame = self.frame
        scene: dict = {
            "type": "scene",
            "integrator": self.integrator_to_mitsuba(max_depth, rr_depth),
            "sensor": self.camera.to_mitsuba(self.viewpoint, self.target_m, window_px, spp, seed, frame),
        }
        scene.update(self.environment.to_mitsuba(scale=self.exposure, frame=frame))
        if self.chart is not None:
            scene.update(self.chart.to_mitsuba(frame))
        for part, (vertices, faces) in self.pixel_parts_m().items():
            shape_id = PIXEL_SHAPE_IDS[part]
            part_dict = self.materials.part_to_mitsuba(part, scene_unit_m=frame.unit_m)
            scene[shape_id] = mesh_to_mitsuba(shape_id, frame.points(vertices), faces, part_dict)
        if self.instances is not None:
            scene.update(self.instances.to_mitsuba(self.materials, frame, self.pixel_top_height_m))
        return scene

    def material_parameters(self, materials: GrassMaterials | None = None) -> dict[str, list[float]]:
        """``mi.traverse`` keys and values that set ``materials``' scattering colours in a loaded scene.

        Valid when ``materials`` has the same model as the loaded scene (other fields must match
        too: only the colours are updated).
        """
        materials = materials or self.materials
        if materials.model != self.materials.model:
            raise InputError(
                f"materials.model: {materials.model!r} differs from the scene's {self.materials.model!r}; "
                "rebuild the scene"
            )
        if not self.has_pixel:
            return {}
        if self.instances is not None:
            return self.instances.material_parameters(materials)
        return materials.parameter_values({p: PIXEL_SHAPE_IDS[p] for p in ("yellow", "green")})

    def with_materials(self, materials: GrassMaterials) -> "SceneDescription":
        """The same scene with other materials (geometry, windows and their digests are reused).

        A shallow copy with the materials replaced: nothing :meth:`__post_init__` computes depends
        on the materials, and a calibration asks for hundreds of candidates of one scene.
        """
        if materials is self.materials:
            return self
        clone = copy.copy(self)
        object.__setattr__(clone, "materials", materials)
        return clone

    def chart_scene(self) -> "SceneDescription":
        """The chart-only scene of this view (no pixel): one chart render per viewpoint/environment."""
        if self.chart is None:
            raise InputError("chart: this scene has no chart")
        return dataclasses.replace(self, design=None, green_length_mm=None, geometry=None, instances=None)

    # --- description ---------------------------------------------------------------------------
    def mesh_sha256(self) -> str | None:
        """Digest of the pixel meshes (vertices and faces of every part); computed once per scene
        and shared by its :meth:`with_materials` copies."""
        return self._mesh_sha256

    @cached_property
    def _mesh_sha256(self) -> str | None:
        if self.instances is not None:
            return self.instances.digest
        if self.geometry is None:
            return None
        digest = hashlib.sha256()
        for name in sorted(self.geometry.parts):
            mesh = self.geometry.parts[name]
            digest.update(name.encode())
            digest.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
            digest.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
        return digest.hexdigest()

    def describe(self) -> dict:
        """Everything that determines a render, JSON-able (for the content-hash cache).

        A chart-only scene omits the pixel and the materials, so its description (and cache key) is
        shared by every green length and every calibration step.
        """
        description = {
            "scene_version": SCENE_VERSION,
            "kind": "pixel" if self.has_pixel else "chart",
            "viewpoint": self.viewpoint.describe(),
            "camera": self.camera.describe(),
            "environment": self.environment.describe(),
            "chart": None if self.chart is None else self.chart.describe(),
            "pixel_top_height_m": self.pixel_top_height_m,
            "exposure": self.exposure,
        }
        if self.instances is not None:
            description["kind"] = "display"
            description["design"] = {k: _json_value(v) for k, v in dataclasses.asdict(self.design).items()}
            description["display"] = self.instances.describe()
            description["mesh_sha256"] = self.mesh_sha256()
            description["materials"] = self.materials.describe()
        elif self.has_pixel:
            description["design"] = {k: _json_value(v) for k, v in dataclasses.asdict(self.design).items()}
            description["green_length_mm"] = self.green_length_mm
            description["mesh_sha256"] = self.mesh_sha256()
            description["materials"] = self.materials.describe()
        return description


def _resolve_chart(chart, pixel_top_height_m, design, placement) -> ChartBoard | None:
    if chart is None:
        return None
    if isinstance(chart, ChartBoard):
        return chart
    if design is not None:
        half = (design.frame_width_mm / 2e3, design.frame_depth_mm / 2e3)
    else:
        half = (0.055, 0.055)
    return chart_board(chart, pixel_top_height_m, half, placement)


def check_scene_inputs(environment: Environment, pixel_top_height_m: float, exposure: float | None) -> float:
    """The exposure of a scene in ``environment`` (its default when None), the pixel-top height and exposure checked."""
    if not (math.isfinite(pixel_top_height_m) and pixel_top_height_m >= 0):
        raise InputError(f"pixel_top_height_m: {pixel_top_height_m!r} must be a finite number >= 0")
    booth_top = getattr(environment, "pixel_top_height_m", None)
    if booth_top is not None and abs(booth_top - pixel_top_height_m) > 1e-9:
        raise InputError(
            f"pixel_top_height_m: {pixel_top_height_m} differs from the environment's "
            f"{booth_top} (its lamps are placed relative to the pixel top); build both with one value"
        )
    if exposure is None:
        reference = environment.reference_illuminance_lx
        if not reference > 0:
            raise InputError(f"environment: {environment.name!r} gives no light on the pixel top")
        return math.pi / reference
    if not (math.isfinite(exposure) and exposure > 0):
        raise InputError(f"exposure: {exposure!r} must be a finite number > 0")
    return float(exposure)


def build_scene(
    design: GrassPixelDesign,
    green_length_mm: float,
    viewpoint: Viewpoint,
    environment: Environment,
    materials: GrassMaterials | None = None,
    chart: str | Chart | ChartBoard | None = "spydercheckr24",
    camera: Camera | None = None,
    pixel_top_height_m: float = 0.30,
    *,
    exposure: float | None = None,
    geometry: PixelGeometry | None = None,
) -> SceneDescription:
    """The scene of one view of the pixel at one green length (Section 4.1).

    Parameters
    ----------
    design, green_length_mm
        The pixel; meshes come from :func:`grasspixel.pixel.build_pixel` (or ``geometry`` if
        given, which must have been built from the same design and length).
    viewpoint, environment
        Camera position and lighting.
    materials
        :class:`GrassMaterials` (default: the paper's GA range centres, sub-surface model).
    chart
        Chart name or :class:`~grasspixel.color.Chart` (placed by the default
        :class:`ChartPlacement`), a placed :class:`ChartBoard` (another placement:
        :func:`chart_board` with ``placement=``), or None.
    camera
        :class:`Camera` (default: Nikon D7000 + 35 mm).
    pixel_top_height_m
        Height of the foundation top above the floor.
    exposure
        Emitter multiplier; default ``pi / environment.reference_illuminance_lx``.
    geometry
        The pixel's meshes when already built (default: built here).
    """
    exposure_value = check_scene_inputs(environment, pixel_top_height_m, exposure)
    if geometry is None:
        geometry = build_pixel(design, green_length_mm)
    elif abs(geometry.green_length_mm - green_length_mm) > 1e-9 or geometry.design != design:
        raise InputError("geometry: was built for another design or green length")
    return SceneDescription(
        design=design,
        green_length_mm=float(green_length_mm),
        geometry=geometry,
        viewpoint=viewpoint,
        camera=camera or Camera(),
        environment=environment,
        materials=materials or GrassMaterials(),
        chart=_resolve_chart(chart, pixel_top_height_m, design, None),
        pixel_top_height_m=float(pixel_top_height_m),
        exposure=exposure_value,
    )


def build_chart_scene(
    viewpoint: Viewpoint,
    environment: Environment,
    chart: str | Chart | ChartBoard = "spydercheckr24",
    camera: Camera | None = None,
    pixel_top_height_m: float = 0.30,
    *,
    design: GrassPixelDesign | None = None,
    exposure: float | None = None,
    chart_placement: ChartPlacement | None = None,
) -> SceneDescription:
    """The chart-only scene (no pixel) of one view; ``design`` only sets the frame clearance."""
    exposure_value = check_scene_inputs(environment, pixel_top_height_m, exposure)
    if chart is None:
        raise InputError("chart: a chart scene needs a chart")
    return SceneDescription(
        design=None,
        green_length_mm=None,
        geometry=None,
        viewpoint=viewpoint,
        camera=camera or Camera(),
        environment=environment,
        materials=GrassMaterials(),
        chart=_resolve_chart(chart, pixel_top_height_m, design, chart_placement),
        pixel_top_height_m=float(pixel_top_height_m),
        exposure=exposure_value,
    )
