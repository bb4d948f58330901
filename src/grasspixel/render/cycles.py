"""Rendering windows of a scene with Blender Cycles (``bpy``), the paper's kind of renderer (issue 22).

:class:`CyclesRenderer` has the contract of :class:`grasspixel.render.engine.Renderer`'s
``render_window``: the same :class:`grasspixel.scene.SceneDescription`, the same full-frame pixel
grid (2470 x 1636 px, windows ``(x0, y0, x1, y1)`` half-open), the same exposure convention (every
emitter times ``scene.exposure``) and linear ACEScg float32 out.

What is translated from where (the scene's own parts, not ``scene.to_mitsuba()``: that dictionary
holds Mitsuba objects -- in-memory meshes, bitmaps, transforms -- which exist only once a Mitsuba
variant is set, and reading them back is no more exact than reading the arrays they were made of):

- camera: :meth:`Camera.look_at` (Mitsuba's columns: left, up, forward) becomes Blender's
  (right, up, backward); the horizontal field of view is the sensor width over the focal length
  (``sensor_fit='HORIZONTAL'``), the frame 2470 x 1636 px with square pixels;
- window: a border render cropped to the border (``use_crop_to_border``), the border's fractions
  placed a quarter pixel inside each pixel edge so that Blender's float-to-pixel rounding cannot
  move it (tested: a projected 3-D point lands on the same pixel in both engines);
- pixel filter: a box of width 1 px, Mitsuba's ``box`` filter (radius 0.5 px): a pixel is the plain
  mean of samples uniform over its square;
- the millimetre scene frame (:class:`grasspixel.scene.SceneFrame`) of the Mitsuba scene, so the
  sub-surface radius and the blades' 0.1 mm are well inside float32 precision;
- environments: a uniform sky as a constant world colour; an HDRI as an equirectangular world
  texture (Blender's and Mitsuba's equirectangular maps agree once the rows are flipped: Blender
  images are stored bottom row first), turned by ``rotation_deg`` about +z, linear interpolation;
  the ISO 3664 booth as its six gray walls (diffuse, reflectance ``wall_reflectance``) and its two
  lamps (one-sided emitting squares of radiance ``lamp_radiance_acescg``, their backs black);
- the chart: the same texture (:meth:`ChartBoard.texture`), nearest-neighbour, as raw data;
- the pixel meshes: :meth:`SceneDescription.pixel_parts_m`, flat-shaded like Mitsuba's.

Colour: Blender's working space is set to ACEScg (``wm.set_working_color_space``), every colour is
given as raw numbers in it (image textures with colourspace ``Non-Color``), and the result is
written as a 32-bit float OpenEXR (scene-linear, no view transform) and read back.

Sampling: no denoiser, no adaptive sampling, no clamping, no light threshold, no glossy filter,
caustics on, every bounce limit ``max_depth``, ``seed`` the Cycles seed, ``spp`` the sample count.
Cycles' ``TABULATED_SOBOL`` pattern and its Russian roulette are unbiased.

Materials: see :func:`grass_material_spec` and :data:`SUBSURFACE_READINGS`.

bpy is process-global: one Blender scene exists per process, and one :class:`CyclesRenderer` at a
time owns it. The scene it builds carries the renderer's build id (a custom property); a renderer
whose id is no longer on bpy's current scene (another renderer built one, a .blend was opened)
rebuilds before rendering, so two renderers in one process are correct but rebuild each other's
scenes at every switch: use one per process.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import InputError, RenderError
from grasspixel.render.engine import check_sampling, validate_window
from grasspixel.render.output import read_exr

__all__ = [
    "SubsurfaceReading",
    "SUBSURFACE_READINGS",
    "DEFAULT_SUBSURFACE_READING",
    "validate_subsurface_reading",
    "READING_B_BASE_COLOR",
    "SUBSURFACE_SCALE_MM",
    "ALUMINIUM_ETA_RGB",
    "ALUMINIUM_K_RGB",
    "CYCLES_DEVICES",
    "CyclesRenderer",
    "thin_diffuse_factor",
]

#: Devices :class:`CyclesRenderer` accepts ("GPU": OptiX, else CUDA).
CYCLES_DEVICES = ("CPU", "GPU", "OPTIX", "CUDA")
#: The paper's "sub-surface scattering radius 0.1" (Table 2) read as Cycles' ``Subsurface Scale``
#: in millimetres (the radius colour's unit length).
SUBSURFACE_SCALE_MM = 0.1
#: Reading (b)'s fixed sub-surface (base) colour: invented. 0.8 is the multiple-scattering albedo
#: the Mitsuba models give scattering colour 1 (``GrassMaterials.reference_albedo``); plausible
#: range 0.5 - 1.0 (1.0 would make the grass absorb nothing).
READING_B_BASE_COLOR = (0.8, 0.8, 0.8)
#: Mitsuba's RGB complex index of aluminium (``roughconductor`` with ``material="Al"``, read from
#: ``mi.traverse`` in llvm_ad_rgb), so the frame is the same conductor in both engines.
ALUMINIUM_ETA_RGB = (1.6575, 0.880405, 0.521244)
ALUMINIUM_K_RGB = (9.22381, 6.2695, 4.837)

_PIN_GGX_ALPHA = 0.3  # scene.materials: the pin's roughplastic
_PIN_IOR = 1.49
_LAMP_BACK_REFLECTANCE = 0.02  # scene.lighting: the lamp housing's diffuse reflectance
_BORDER_INSET_PX = 0.25  # see the module docstring ("window")


# --- the sub-surface readings --------------------------------------------------------------------
@dataclass(frozen=True)
class SubsurfaceReading:
    """One reading of the paper's "scattering colour" as Principled BSDF inputs.

    ``inputs(color)`` gives ``(base_color, radius_rgb)`` for a scattering colour in [0, 2] per
    channel; the scale is always :data:`SUBSURFACE_SCALE_MM`.
    """

    name: str
    summary: str
    inputs: Callable[[Sequence[float]], tuple[tuple[float, ...], tuple[float, ...]]] = field(repr=False)


def _reading_subsurface_color(color: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Reading (a): the scattering colour is the sub-surface (base) colour.

    Base colour = the scattering colour clipped to [0, 1] (Cycles inverts the base colour into
    the random walk's single-scattering albedo [CKB16]; above 1 it would create energy), radius
    colour white, scale 0.1 mm: every channel has a 0.1 mm mean free path. Still invented: nothing
    but the clipping; the paper's search range [0, 2] is flat above 1 in this reading.
    """
    base = tuple(float(min(max(c, 0.0), 1.0)) for c in color)
    return base, (1.0, 1.0, 1.0)


def _reading_radius_color(color: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Reading (b): the scattering colour is the per-channel radius colour.

    Radius = the scattering colour (0 to 2, times the scale 0.1 mm: a channel's mean free path 0 to
    0.2 mm), base colour fixed at :data:`READING_B_BASE_COLOR`. Still invented: that base colour.
    A channel of radius 0 does not scatter below the surface (Cycles falls back to diffuse there).
    """
    radius = tuple(float(max(c, 0.0)) for c in color)
    return tuple(float(v) for v in READING_B_BASE_COLOR), radius


def _reading_both(color: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Reading (c): the scattering colour is both the sub-surface (base) colour and the radius colour.

    Base colour = the scattering colour clipped to [0, 1] (as reading a), radius colour = the
    scattering colour itself (0 to 2, times the scale 0.1 mm: a channel's mean free path 0 to
    0.2 mm), so a channel that scatters more also scatters deeper, and the range above 1 is not flat:
    it lengthens the channel's mean free path at the clipped albedo. Redshift's standard material
    has both a sub-surface colour and a radius colour; the paper names one colour. Still invented:
    the clipping and putting the one colour into both inputs; no constant.
    """
    base = tuple(float(min(max(c, 0.0), 1.0)) for c in color)
    radius = tuple(float(max(c, 0.0)) for c in color)
    return base, radius


#: The named readings of the paper's "scattering colour" (Table 1) for the sub-surface model.
SUBSURFACE_READINGS: dict[str, SubsurfaceReading] = {
    "subsurface_color": SubsurfaceReading(
        "subsurface_color", "scattering colour = sub-surface (base) colour, radius white, scale 0.1 mm",
        _reading_subsurface_color),
    "radius_color": SubsurfaceReading(
        "radius_color", "scattering colour = radius colour (scale 0.1 mm), base colour fixed 0.8",
        _reading_radius_color),
    "both": SubsurfaceReading(
        "both", "scattering colour = sub-surface colour (clipped to [0, 1]) and radius colour (scale 0.1 mm)",
        _reading_both),
}
#: The reading a Cycles engine uses unless told: ``both``, the one measured to calibrate to the
#: spectral reference where the others do not (docs/cycles.md, "Which reading reaches the paper's
#: data"): reading a's red channel has a ceiling at 1 that leaves the booth's 0 mm reference out of
#: reach at every distance, reading b stays gray-blue over the whole search box (dE00 36 - 41),
#: ``both`` calibrates in the booth at 1 and 3 m and in the classroom at 3 m.
DEFAULT_SUBSURFACE_READING = "both"


def validate_subsurface_reading(name: Any, key: str = "reading") -> str:
    """The reading ``name`` if :data:`SUBSURFACE_READINGS` has it, else an InputError naming ``key``.

    Examples
    --------
    >>> validate_subsurface_reading("radius_color")
    'radius_color'
    >>> validate_subsurface_reading("albedo", "render.subsurface_reading")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: render.subsurface_reading: 'albedo' is not a sub-surface reading; allowed: subsurface_color, radius_color, both
    """
    if not isinstance(name, str) or name not in SUBSURFACE_READINGS:
        raise InputError(f"{key}: {name!r} is not a sub-surface reading; allowed: {', '.join(SUBSURFACE_READINGS)}")
    return name


# --- the thin model's closest Cycles equivalent ---------------------------------------------------
def _fresnel_dielectric(cos_i: NDArray[np.float64], eta: float) -> NDArray[np.float64]:
    """Unpolarised Fresnel reflectance for light from the outside (relative index ``eta``)."""
    sin_t2 = (1.0 - cos_i**2) / eta**2
    cos_t = np.sqrt(np.clip(1.0 - sin_t2, 0.0, None))
    rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    return np.where(sin_t2 >= 1.0, 1.0, 0.5 * (rs**2 + rp**2))


@lru_cache(maxsize=32)
def thin_diffuse_factor(ior: float, alpha: float, grid: int = 192) -> float:
    """Factor ``k`` on the thin model's diffuse colour that makes Cycles' lobe Mitsuba's ``roughplastic``.

    Mitsuba's (linear) rough plastic reflects ``d / (1 - R_int) / eta^2 * t(wi) t(wo) cos / pi``
    (the coat's internal reflections folded in, ``t`` the coat's transmittance, both from Mitsuba's
    own tables). Its directional albedo is ``k t(wi) d`` with ``k`` nearly constant (0.9737 at IOR 1.49,
    alpha 1e-4, for every incidence up to 70 deg; the exact integral would give 1). Cycles' shading
    nodes see only the viewing direction: the graph weights a Lambertian lobe of colour ``k d`` by
    ``1 - F(view)`` (a Fresnel mix), so the directional albedo is Mitsuba's at every viewing angle
    and the light side's ``t(wo)`` is replaced by its cosine-weighted mean: exact under diffuse
    light, off by ``t(wo) / (1 - R_ext)`` (0.96 / 0.91 at normal incidence for IOR 1.49) for light
    from one direction. ``k`` is Mitsuba's diffuse albedo at normal incidence over ``1 - F(0)``,
    integrated on a deterministic ``grid`` x ``grid`` cosine-weighted quadrature of its ``eval``.
    """
    from grasspixel.render.backend import ensure_mitsuba

    mi = ensure_mitsuba()
    import drjit as dr  # after ensure_mitsuba: importing Dr.Jit first hides LLVM from it

    bsdf = mi.load_dict({"type": "roughplastic", "distribution": "beckmann", "alpha": float(alpha),
                         "int_ior": float(ior), "ext_ior": 1.0, "nonlinear": False,
                         "diffuse_reflectance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}})
    u = (np.arange(grid) + 0.5) / grid
    uu, vv = (a.ravel() for a in np.meshgrid(u, u))
    wo = mi.warp.square_to_cosine_hemisphere(mi.Point2f(uu.astype(np.float32), vv.astype(np.float32)))
    si = dr.zeros(mi.SurfaceInteraction3f, uu.size)
    si.wi = mi.Vector3f(0.0, 0.0, 1.0)
    si.n = mi.Normal3f(0.0, 0.0, 1.0)
    si.sh_frame = mi.Frame3f(si.n)
    context = mi.BSDFContext()
    context.component = 1  # the diffuse lobe
    value = np.asarray(bsdf.eval(context, si, wo))[0] / np.asarray(mi.warp.square_to_cosine_hemisphere_pdf(wo))
    return float(np.mean(value) / (1.0 - float(_fresnel_dielectric(np.array(1.0), float(ior)))))


def grass_material_spec(materials: Any, part: str, reading: str) -> dict:
    """The Cycles material of a grass (``part`` ``"yellow"``/``"green"``) as plain numbers.

    ``"subsurface"`` (and ``"refractive"``: Cycles has one sub-surface model) -> a Principled BSDF
    in random-walk mode, Table 2's IOR and roughness as given (Cycles' GGX roughness; the paper's
    Redshift takes the same kind of value), the reading's base and radius colours, scale 0.1 mm.
    ``"thin"`` -> the closest equivalent of Mitsuba's blend (see :func:`thin_diffuse_factor`):
    ``(1 - w) [F(view) Beckmann(alpha) + (1 - F(view)) k A diffuse] + w A translucent``, then the
    clear fraction as a transparent (null) mix, with Mitsuba's albedo ``A`` and alpha.
    """
    ior = materials.yellow_ior if part == "yellow" else materials.green_ior
    roughness = materials.yellow_roughness if part == "yellow" else materials.green_roughness
    color = materials.yellow_scattering_color if part == "yellow" else materials.green_scattering_color
    if materials.model == "thin":
        from grasspixel.scene.materials import MIN_ALPHA

        albedo = [float(v) for v in materials.albedo(part)]
        yellow = part == "yellow"
        return {
            "kind": "thin",
            "ior": float(ior),
            "glossy_roughness": math.sqrt(max(roughness, MIN_ALPHA)),  # Cycles roughness^2 = alpha
            "diffuse_color": [a * thin_diffuse_factor(float(ior), max(roughness, MIN_ALPHA)) for a in albedo],
            "translucent_color": albedo,
            "transmission_weight": materials.thin_yellow_transmission if yellow else materials.thin_green_transmission,
            "clear_fraction": materials.thin_yellow_clear_fraction if yellow else materials.thin_green_clear_fraction,
        }
    validate_subsurface_reading(reading)
    base, radius = SUBSURFACE_READINGS[reading].inputs(color)
    return {"kind": "subsurface", "ior": float(ior), "roughness": float(roughness), "base_color": list(base),
            "radius": list(radius), "scale_mm": SUBSURFACE_SCALE_MM}


# --- Blender scene construction ---------------------------------------------------------------------
def _bpy():
    try:
        import bpy
    except ImportError as error:
        raise RenderError(f"cycles: cannot import bpy (Blender as a Python module): {error}; "
                          "install it with 'pip install bpy' or use engine 'mitsuba'") from error
    return bpy


def _new_material(name: str):
    bpy = _bpy()
    material = bpy.data.materials.new(name)
    if material.node_tree is None:  # Blender < 5 (5.0 gives every new material its nodes)
        material.use_nodes = True
    tree = material.node_tree
    for node in list(tree.nodes):
        if node.bl_idname != "ShaderNodeOutputMaterial":
            tree.nodes.remove(node)
    return material, tree, tree.nodes["Material Output"]


def _rgba(rgb: Sequence[float]) -> tuple[float, float, float, float]:
    values = [float(v) for v in np.asarray(rgb, dtype=np.float64).reshape(3)]
    return (values[0], values[1], values[2], 1.0)


def _diffuse_material(name: str, rgb: Sequence[float]):
    material, tree, output = _new_material(name)
    diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = _rgba(rgb)
    diffuse.inputs["Roughness"].default_value = 0.0
    tree.links.new(diffuse.outputs["BSDF"], output.inputs["Surface"])
    return material


def _lamp_material(name: str, radiance_rgb: Sequence[float]):
    """Emits ``radiance_rgb`` from the front face only; diffuse 0.02 in front, black behind (Mitsuba's
    one-sided area emitter and one-sided diffuse housing)."""
    material, tree, output = _new_material(name)
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.inputs["Color"].default_value = _rgba(radiance_rgb)
    emission.inputs["Strength"].default_value = 1.0
    housing = tree.nodes.new("ShaderNodeBsdfDiffuse")
    housing.inputs["Color"].default_value = _rgba([_LAMP_BACK_REFLECTANCE] * 3)
    front = tree.nodes.new("ShaderNodeAddShader")
    tree.links.new(emission.outputs[0], front.inputs[0])
    tree.links.new(housing.outputs[0], front.inputs[1])
    back = tree.nodes.new("ShaderNodeBsdfDiffuse")
    back.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    geometry = tree.nodes.new("ShaderNodeNewGeometry")
    mix = tree.nodes.new("ShaderNodeMixShader")
    tree.links.new(geometry.outputs["Backfacing"], mix.inputs["Factor"])
    tree.links.new(front.outputs[0], mix.inputs[1])
    tree.links.new(back.outputs[0], mix.inputs[2])
    tree.links.new(mix.outputs[0], output.inputs["Surface"])
    material.cycles.emission_sampling = "FRONT"
    return material


def _image(name: str, pixels_top_down: NDArray[np.float32]):
    """A float Blender image of raw (``Non-Color``) ACEScg values; Blender stores rows bottom up."""
    bpy = _bpy()
    height, width = pixels_top_down.shape[:2]
    image = bpy.data.images.new(name, width, height, alpha=True, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    rgba = np.ones((height, width, 4), dtype=np.float32)
    rgba[..., :3] = pixels_top_down[::-1]
    image.pixels.foreach_set(rgba.reshape(-1))
    image.pack()
    return image


def _chart_material(name: str, texture: NDArray[np.float32]):
    material, tree, output = _new_material(name)
    node = tree.nodes.new("ShaderNodeTexImage")
    node.image = _image(name + "_texture", texture)
    node.interpolation = "Closest"
    node.extension = "EXTEND"
    diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
    tree.links.new(node.outputs["Color"], diffuse.inputs["Color"])
    tree.links.new(diffuse.outputs["BSDF"], output.inputs["Surface"])
    return material


def _pin_material(reflectance: float):
    """Black PLA: a Principled dielectric (GGX alpha 0.3, IOR 1.49) over diffuse ``reflectance``."""
    material, tree, output = _new_material("pixel_pin")
    bsdf = tree.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = _rgba([reflectance] * 3)
    bsdf.inputs["Roughness"].default_value = math.sqrt(_PIN_GGX_ALPHA)
    bsdf.inputs["IOR"].default_value = _PIN_IOR
    tree.links.new(bsdf.outputs[0], output.inputs["Surface"])
    return material


def _frame_material(alpha: float):
    """Rough aluminium: Cycles' physical conductor with Mitsuba's RGB eta and k, single-scatter GGX."""
    material, tree, output = _new_material("pixel_frame")
    metal = tree.nodes.new("ShaderNodeBsdfMetallic")
    metal.fresnel_type = "PHYSICAL_CONDUCTOR"
    metal.distribution = "GGX"
    metal.inputs["IOR"].default_value = ALUMINIUM_ETA_RGB
    metal.inputs["Extinction"].default_value = ALUMINIUM_K_RGB
    metal.inputs["Roughness"].default_value = math.sqrt(alpha)
    tree.links.new(metal.outputs[0], output.inputs["Surface"])
    return material


def _subsurface_material(name: str, spec: dict):
    material, tree, output = _new_material(name)
    bsdf = tree.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.subsurface_method = "RANDOM_WALK"
    bsdf.inputs["Base Color"].default_value = _rgba(spec["base_color"])
    bsdf.inputs["Subsurface Weight"].default_value = 1.0
    bsdf.inputs["Subsurface Radius"].default_value = tuple(spec["radius"])
    bsdf.inputs["Subsurface Scale"].default_value = spec["scale_mm"]  # scene units are millimetres
    if "Subsurface IOR" in bsdf.inputs:  # only shown (and used) by the "skin" random walk
        bsdf.inputs["Subsurface IOR"].default_value = spec["ior"]
    bsdf.inputs["IOR"].default_value = spec["ior"]
    bsdf.inputs["Roughness"].default_value = spec["roughness"]
    tree.links.new(bsdf.outputs[0], output.inputs["Surface"])
    return material


def _thin_material(name: str, spec: dict):
    material, tree, output = _new_material(name)
    nodes, link = tree.nodes, tree.links.new
    # Cycles' Fresnel node inverts its IOR on back faces (the inside of a dielectric); Mitsuba's
    # twosided plastic is the same from both sides, so a back face is given 1/IOR, which the node
    # inverts back: ior + backfacing * (1/ior - ior).
    fresnel = nodes.new("ShaderNodeFresnel")
    facing = nodes.new("ShaderNodeNewGeometry")
    ior = nodes.new("ShaderNodeMath")
    ior.operation = "MULTIPLY_ADD"
    link(facing.outputs["Backfacing"], ior.inputs[0])
    ior.inputs[1].default_value = 1.0 / spec["ior"] - spec["ior"]
    ior.inputs[2].default_value = spec["ior"]
    link(ior.outputs[0], fresnel.inputs["IOR"])
    diffuse = nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = _rgba(spec["diffuse_color"])
    glossy = nodes.new("ShaderNodeBsdfGlossy")
    glossy.distribution = "BECKMANN"
    glossy.inputs["Roughness"].default_value = spec["glossy_roughness"]
    glossy.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    plastic = nodes.new("ShaderNodeMixShader")  # factor F: (1 - F) diffuse + F glossy
    link(fresnel.outputs[0], plastic.inputs["Factor"])
    link(diffuse.outputs[0], plastic.inputs[1])
    link(glossy.outputs[0], plastic.inputs[2])
    translucent = nodes.new("ShaderNodeBsdfTranslucent")
    translucent.inputs["Color"].default_value = _rgba(spec["translucent_color"])
    blend = nodes.new("ShaderNodeMixShader")
    blend.inputs["Factor"].default_value = spec["transmission_weight"]
    link(plastic.outputs[0], blend.inputs[1])
    link(translucent.outputs[0], blend.inputs[2])
    surface = blend
    if spec["clear_fraction"] > 0.0:
        clear = nodes.new("ShaderNodeMixShader")
        clear.inputs["Factor"].default_value = spec["clear_fraction"]
        link(blend.outputs[0], clear.inputs[1])
        link(nodes.new("ShaderNodeBsdfTransparent").outputs[0], clear.inputs[2])
        surface = clear
    link(surface.outputs[0], output.inputs["Surface"])
    return material


def _grass_material(name: str, spec: dict):
    return _thin_material(name, spec) if spec["kind"] == "thin" else _subsurface_material(name, spec)


def _mesh_object(name: str, vertices: NDArray[np.float64], faces: NDArray[np.int64], material):
    """A flat-shaded triangle mesh object linked to the scene."""
    bpy = _bpy()
    vertices = np.ascontiguousarray(np.asarray(vertices, dtype=np.float32).reshape(-1, 3))
    faces = np.ascontiguousarray(np.asarray(faces, dtype=np.int32).reshape(-1))
    corners = faces.size
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.reshape(-1))
    mesh.loops.add(corners)
    mesh.loops.foreach_set("vertex_index", faces)
    mesh.polygons.add(corners // 3)
    mesh.polygons.foreach_set("loop_start", np.arange(0, corners, 3, dtype=np.int32))
    # Blender's new faces are smooth-shaded (interpolated normals); Mitsuba's in-memory meshes have
    # no vertex normals and shade with the face normal.
    mesh.polygons.foreach_set("use_smooth", np.zeros(corners // 3, dtype=bool))
    mesh.update()
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def _display_pixels(scene: Any, frame: Any, static: dict) -> None:
    """A display's pixels: each distinct grass geometry as two mesh datablocks
    (:attr:`grasspixel.scene.display.PixelInstances.grass_groups`) that the pixels' objects share,
    moved to their places (linked duplicates: Cycles builds a shared mesh's BVH once and instances
    it), and the merged frame cells and pins as one object each."""
    bpy = _bpy()
    from mathutils import Matrix  # bpy's own math module

    instances = scene.instances
    lift = [0.0, 0.0, scene.pixel_top_height_m]
    grass = {part: _diffuse_material(f"pixel_{part}_placeholder", [0.5] * 3) for part in ("yellow", "green")}
    datablocks = {}
    for group, meshes in instances.grass_groups.items():
        for part, mesh in meshes.items():
            vertices = frame.points(np.asarray(mesh.vertices, dtype=np.float64) * 1e-3 + lift)
            obj = _mesh_object(f"display_{part}_{group}", vertices, mesh.faces, grass[part])
            datablocks[group, part] = obj.data
            bpy.context.scene.collection.objects.unlink(obj)  # the datablock stays; the pixels' objects show it
            bpy.data.objects.remove(obj)
    for index, placement in enumerate(instances.placements):
        matrix = np.eye(4)
        matrix[:2, 3] = np.asarray(placement.offset_m) / frame.unit_m
        for part in ("yellow", "green"):
            obj = bpy.data.objects.new(f"pixel_{index}_{part}", datablocks[instances.pixel_groups[placement.mesh], part])
            obj.matrix_world = Matrix(matrix.tolist())
            bpy.context.scene.collection.objects.link(obj)
    for part, (vertices, faces) in instances.flat_meshes.items():
        _mesh_object(f"display_{part}", frame.points(np.asarray(vertices) * 1e-3 + lift), faces, static[part])


def _rectangle(name: str, to_world: NDArray[np.float64], material):
    """Mitsuba's ``rectangle`` ([-1, 1]^2 in local x, y, normal +z) with the given 4 x 4 to_world."""
    corners = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [1, 1, 0, 1], [-1, 1, 0, 1]], dtype=np.float64)
    world = (corners @ np.asarray(to_world, dtype=np.float64).T)[:, :3]
    obj = _mesh_object(name, world, np.array([[0, 1, 2], [0, 2, 3]]), material)
    uv = obj.data.uv_layers.new(name="UVMap")
    # Mitsuba's rectangle uv: (0, 0) at local (-1, -1), (1, 1) at (1, 1)
    uv.data.foreach_set("uv", np.array([0, 0, 1, 0, 1, 1, 0, 0, 1, 1, 0, 1], dtype=np.float32))
    return obj


def _world(bscene, environment: Any, exposure: float) -> None:
    """The world shader: black (the booth), a constant colour (uniform sky) or an HDRI map."""
    bpy = _bpy()
    world = bpy.data.worlds.new("grasspixel_world")
    bscene.world = world
    if world.node_tree is None:  # Blender < 5
        world.use_nodes = True
    tree = world.node_tree
    background = tree.nodes["Background"]
    radiance = getattr(environment, "radiance_rgb", None)
    table = getattr(environment, "radiance_acescg", None)
    if table is not None:
        texture = tree.nodes.new("ShaderNodeTexEnvironment")
        texture.image = _image("grasspixel_environment", np.asarray(table, dtype=np.float32))
        texture.interpolation = "Linear"
        texture.projection = "EQUIRECTANGULAR"
        coordinates = tree.nodes.new("ShaderNodeTexCoord")
        mapping = tree.nodes.new("ShaderNodeMapping")
        mapping.vector_type = "VECTOR"
        # Mitsuba turns the map by +rotation about z; the lookup direction turns by -rotation.
        mapping.inputs["Rotation"].default_value = (0.0, 0.0, -math.radians(environment.rotation_deg))
        tree.links.new(coordinates.outputs["Generated"], mapping.inputs["Vector"])
        tree.links.new(mapping.outputs["Vector"], texture.inputs["Vector"])
        tree.links.new(texture.outputs["Color"], background.inputs["Color"])
        background.inputs["Strength"].default_value = float(environment.scale * exposure)
        world.cycles.sampling_method = "MANUAL"
        # The importance map at the map's own width gave 5x the noise of twice that (measured on
        # the classroom: 3 % vs 0.5 % per 81 px at 64 spp on a card at the pixel top); finer maps
        # gain nothing more.
        world.cycles.sample_map_resolution = 2 * int(table.shape[1])
    elif radiance is not None:
        background.inputs["Color"].default_value = _rgba(np.asarray(radiance) * exposure)
        background.inputs["Strength"].default_value = 1.0
    else:
        background.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
        background.inputs["Strength"].default_value = 0.0
        world.cycles.sampling_method = "NONE"


def _booth(environment: Any, exposure: float, frame: Any) -> None:
    """The ISO 3664 booth's walls and lamps (the rectangles of ``Iso3664Booth.to_mitsuba``)."""
    from grasspixel.scene.lighting import rectangle_frame

    gray = _diffuse_material("booth_wall", [environment.wall_reflectance] * 3)
    for key, matrix in environment.room_rectangles().items():
        _rectangle(key, frame.matrix(matrix), gray)
    lamp = _lamp_material("booth_lamp", np.asarray(environment.lamp_radiance_acescg) * exposure)
    for i, (center, u, v) in enumerate(environment.lamp_frames()):
        _rectangle(f"booth_lamp_{i}", frame.matrix(rectangle_frame(center, u, v)), lamp)


def _chart(board: Any, frame: Any) -> None:
    """The chart card (``ChartBoard.to_mitsuba``'s rectangle and texture)."""
    matrix = np.eye(4)
    matrix[:3, 0] = board.right * board.width_m / 2.0
    matrix[:3, 1] = -board.down * board.height_m / 2.0
    matrix[:3, 2] = board.normal
    matrix[:3, 3] = board.center_m
    _rectangle("chart", frame.matrix(matrix), _chart_material("chart", board.texture()))


def _camera(bscene, scene: Any, frame: Any) -> None:
    """A Blender pinhole camera equal to ``Camera.to_mitsuba``'s perspective sensor."""
    bpy = _bpy()
    camera = scene.camera
    data = bpy.data.cameras.new("grasspixel_camera")
    data.type = "PERSP"
    data.lens_unit = "MILLIMETERS"
    data.lens = camera.focal_length_mm
    data.sensor_fit = "HORIZONTAL"
    data.sensor_width = camera.sensor_width_mm
    data.shift_x = data.shift_y = 0.0
    data.clip_start = camera.near_clip_m / frame.unit_m
    data.clip_end = camera.far_clip_m / frame.unit_m
    obj = bpy.data.objects.new("grasspixel_camera", data)
    bscene.collection.objects.link(obj)
    look = camera.look_at(scene.viewpoint, scene.target_m)  # columns: left, up, forward, position
    matrix = np.eye(4)
    matrix[:3, 0], matrix[:3, 1], matrix[:3, 2] = -look[:3, 0], look[:3, 1], -look[:3, 2]
    matrix[:3, 3] = frame.points(look[:3, 3])
    from mathutils import Matrix  # bpy's own math module

    obj.matrix_world = Matrix(matrix.tolist())
    bscene.camera = obj
    bscene.render.resolution_x = camera.width_px
    bscene.render.resolution_y = camera.height_px
    bscene.render.resolution_percentage = 100
    bscene.render.pixel_aspect_x = bscene.render.pixel_aspect_y = 1.0


def _device(bscene, device: str) -> str:
    """Set Cycles' device; "GPU" tries OptiX then CUDA. Returns the device used."""
    if device == "CPU":
        bscene.cycles.device = "CPU"
        return "CPU"
    bpy = _bpy()
    preferences = bpy.context.preferences.addons["cycles"].preferences
    for kind in (("OPTIX", "CUDA") if device == "GPU" else (device,)):
        try:
            preferences.compute_device_type = kind
        except TypeError:
            continue
        preferences.get_devices()
        found = [d for d in preferences.devices if d.type == kind]
        if found:
            for entry in preferences.devices:
                entry.use = entry.type == kind
            bscene.cycles.device = "GPU"
            return kind
    raise RenderError(f"device: {device!r} was asked for but Blender finds no such GPU; use device 'CPU'")


def _settings(bscene, threads: int, output: Path) -> None:
    """Unbiased, deterministic Cycles settings and a raw float EXR output (module docstring)."""
    render, cycles = bscene.render, bscene.cycles
    render.engine = "CYCLES"
    render.threads_mode = "FIXED"
    render.threads = int(threads)
    render.use_persistent_data = True  # keep the synced scene between renders of one geometry
    render.use_border = render.use_crop_to_border = True
    render.use_compositing = render.use_sequencer = False
    render.film_transparent = False
    render.filepath = str(output)
    settings = render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    settings.color_mode = "RGB"
    settings.exr_codec = "NONE"
    view = bscene.view_settings
    view.view_transform, view.look, view.exposure, view.gamma = "Standard", "None", 0.0, 1.0
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.sample_clamp_direct = cycles.sample_clamp_indirect = 0.0
    cycles.light_sampling_threshold = 0.0
    cycles.blur_glossy = 0.0
    cycles.caustics_reflective = cycles.caustics_refractive = True
    cycles.pixel_filter_type = "BOX"
    cycles.filter_width = 1.0
    cycles.film_exposure = 1.0
    cycles.use_guiding = False
    cycles.sampling_pattern = "TABULATED_SOBOL"


def _set_sampling(bscene, spp: int, seed: int, max_depth: int) -> None:
    cycles = bscene.cycles
    cycles.samples = int(spp)
    cycles.seed = int(seed) % 2**31  # Cycles' seed is a signed int
    # Mitsuba's max_depth counts path segments (2: direct light only); Cycles' bounces count the
    # scattering events after the first (0: direct light only), hence D - 2. -1 (unlimited) and
    # D = 1 (emitters only) have no Cycles equivalent: 1024 bounces and 0.
    depth = 1024 if max_depth == -1 else max(int(max_depth) - 2, 0)
    for name in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces",
                 "volume_bounces", "transparent_max_bounces"):
        setattr(cycles, name, depth)


def _set_border(bscene, window: tuple[int, int, int, int], width: int, height: int) -> None:
    """Border fractions a quarter pixel inside each pixel edge: any rounding gives the window."""
    x0, y0, x1, y1 = window
    render = bscene.render
    render.border_min_x = (x0 + _BORDER_INSET_PX) / width
    render.border_max_x = min(1.0, (x1 + _BORDER_INSET_PX) / width)
    render.border_min_y = (height - y1 + _BORDER_INSET_PX) / height  # Blender's y runs up
    render.border_max_y = min(1.0, (height - y0 + _BORDER_INSET_PX) / height)


@contextlib.contextmanager
def _quiet_stdout():
    """Silence Blender's per-render progress lines ("Fra:1 Mem: ...", "Saved: ...") on file
    descriptor 1 (they come from C, so ``sys.stdout`` cannot catch them); errors go to stderr."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no file descriptor 1 (embedded interpreters): leave it alone
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def _geometry_key(description: dict) -> str:
    """``describe()`` without the materials (what a rebuild of the scene depends on)."""
    return json.dumps({k: v for k, v in description.items() if k != "materials"}, sort_keys=True, default=repr)


_BUILD_PROPERTY = "grasspixel_build"  # custom property naming the renderer build a Blender scene is


class CyclesRenderer:
    """Renders windows of scenes with Blender Cycles, keeping the built Blender scene between calls.

    Parameters
    ----------
    device
        ``"CPU"`` (default), ``"GPU"`` (OptiX, else CUDA), ``"OPTIX"`` or ``"CUDA"``.
    threads
        CPU threads (``threads_mode='FIXED'``); None: ``os.cpu_count()``.
    reading
        The sub-surface model's reading of the scattering colour, a key of
        :data:`SUBSURFACE_READINGS`; part of :meth:`version_tag` (hence of the render cache key).

    The Blender scene is rebuilt when the scene's ``describe()`` without its materials changes, or
    another renderer used bpy since; a change of the materials only rebuilds the two grass
    materials (milliseconds), and a change of spp, seed, window or depth only sets settings.
    """

    name = "cycles"

    def __init__(self, device: str = "CPU", threads: int | None = None,
                 reading: str = DEFAULT_SUBSURFACE_READING) -> None:
        if device not in CYCLES_DEVICES:
            raise InputError(f"device: {device!r}; allowed: {', '.join(CYCLES_DEVICES)}")
        if threads is not None and (int(threads) != threads or threads < 1):
            raise InputError(f"threads: {threads!r} must be an integer >= 1 (or None for every core)")
        validate_subsurface_reading(reading)
        self.device = device
        self.threads = int(threads) if threads is not None else (os.cpu_count() or 1)
        self.reading = reading
        self.renders = 0
        self.builds = 0
        self.render_seconds = 0.0
        self._token: str | None = None
        self._geometry: str | None = None
        self._materials: str | None = None
        self._device_used: str | None = None
        self._folder = tempfile.TemporaryDirectory(prefix="grasspixel-cycles-")

    # --- the contract -----------------------------------------------------------------------------
    def version_tag(self) -> str:
        """Blender version, device and reading, e.g. ``cycles-5.0.1-CPU-subsurface_color``."""
        bpy = _bpy()
        return f"cycles-{bpy.app.version_string}-{self.device}-{self.reading}"

    def clear(self) -> None:
        """Drop the loaded Blender scene (the next call rebuilds it)."""
        if self._owns_scene():
            _bpy().ops.wm.read_factory_settings(use_empty=True)
        self._token = self._geometry = self._materials = None

    def _owns_scene(self) -> bool:
        """Whether bpy's current scene is still the one this renderer built (nothing replaced it)."""
        if self._token is None:
            return False
        return _bpy().context.scene.get(_BUILD_PROPERTY) == self._token

    def _set_up(self, scene: Any, window_px: Sequence[int] | None, spp: int, seed: int,
                max_depth: int) -> tuple[Any, tuple[int, int, int, int]]:
        """The Blender scene of ``scene`` with its sampling and border set for one window."""
        check_sampling(spp, seed, max_depth)
        camera = scene.camera
        window = validate_window(window_px, camera.width_px, camera.height_px)
        bscene = self._prepare(scene)
        _set_sampling(bscene, spp, seed, max_depth)
        _set_border(bscene, window, camera.width_px, camera.height_px)
        return bscene, window

    def render_window(self, scene: Any, window_px: Sequence[int] | None, spp: int, seed: int = 0,
                      max_depth: int = 64) -> NDArray[np.float32]:
        """Render one window ``(x0, y0, x1, y1)`` of the full frame: (y1-y0, x1-x0, 3) linear ACEScg."""
        bscene, window = self._set_up(scene, window_px, spp, seed, max_depth)
        output = Path(bscene.render.filepath)
        start = time.perf_counter()
        with _quiet_stdout():
            _bpy().ops.render.render(write_still=True)
        self.render_seconds += time.perf_counter() - start
        self.renders += 1
        image = read_exr(output)[..., :3].astype(np.float32)
        output.unlink(missing_ok=True)
        x0, y0, x1, y1 = window
        if image.shape != (y1 - y0, x1 - x0, 3):
            raise RenderError(f"window_px {window!r}: Cycles returned an image of shape {image.shape}")
        return image

    def write_blend(self, scene: Any, path: str | os.PathLike, window_px: Sequence[int] | None = None,
                    spp: int = 64, seed: int = 0, max_depth: int = 64) -> None:
        """Write the exact Cycles scene of :meth:`render_window` (settings included) as a .blend file.

        Images are packed into the file. ``window_px`` None: the full frame (border off).
        """
        from grasspixel.fileio import atomic_path

        bscene, _ = self._set_up(scene, window_px, spp, seed, max_depth)
        bscene.render.use_border = window_px is not None
        paths = _bpy().context.preferences.filepaths
        versions = paths.save_version
        paths.save_version = 0  # no "file.blend1" backup of the temporary file atomic_path made
        try:
            with atomic_path(path, suffix=".blend") as temporary:
                with _quiet_stdout():  # Blender's "Info: Saved copy as ..." line
                    _bpy().ops.wm.save_as_mainfile(filepath=str(temporary), copy=True, compress=True)
        finally:
            bscene.render.use_border = True
            paths.save_version = versions

    # --- building ---------------------------------------------------------------------------------
    def _prepare(self, scene: Any):
        bpy = _bpy()
        description = scene.describe()
        geometry = _geometry_key(description)
        if not self._owns_scene() or geometry != self._geometry:
            self._build(scene)
            self._geometry = geometry
        materials = json.dumps([description.get("materials"), self.reading], sort_keys=True, default=repr)
        if materials != self._materials:
            self._set_grass_materials(scene)
            self._materials = materials
        return bpy.context.scene

    def _build(self, scene: Any) -> None:
        bpy = _bpy()
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.wm.set_working_color_space(working_space="ACEScg")
        bscene = bpy.context.scene
        _settings(bscene, self.threads, Path(self._folder.name) / "window.exr")
        self._device_used = _device(bscene, self.device)
        frame = scene.frame
        _camera(bscene, scene, frame)
        environment = scene.environment
        _world(bscene, environment, scene.exposure)
        if hasattr(environment, "lamp_radiance_acescg"):
            _booth(environment, scene.exposure, frame)
        if scene.chart is not None:
            _chart(scene.chart, frame)
        materials = scene.materials
        static = {"pin": _pin_material(materials.pin_reflectance), "frame": _frame_material(materials.frame_alpha)}
        for part, (vertices, faces) in scene.pixel_parts_m().items():
            material = static.get(part) or _diffuse_material(f"pixel_{part}_placeholder", [0.5] * 3)
            _mesh_object(f"pixel_{part}", frame.points(vertices), faces, material)
        if getattr(scene, "instances", None) is not None:
            _display_pixels(scene, frame, static)
        self._token = f"{id(self):x}-{time.time_ns():x}"
        bscene[_BUILD_PROPERTY] = self._token
        self._materials = None
        self.builds += 1

    def _set_grass_materials(self, scene: Any) -> None:
        bpy = _bpy()
        for part in ("yellow", "green"):
            # the single pixel's mesh, or a display's distinct meshes of the part (_display_pixels)
            meshes = [m for m in bpy.data.meshes if m.name == f"pixel_{part}" or m.name.startswith(f"display_{part}_")]
            if not meshes:
                continue
            old = {m.materials[0].name for m in meshes}
            material = _grass_material(f"pixel_{part}", grass_material_spec(scene.materials, part, self.reading))
            for mesh in meshes:
                mesh.materials[0] = material
            for name in old:
                bpy.data.materials.remove(bpy.data.materials[name])
