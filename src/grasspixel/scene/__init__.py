"""The CG scene of the paper's Section 4.1: camera, materials, chart, lighting and their assembly.

Public API:

* :class:`Viewpoint`, :data:`PAPER_VIEWPOINTS`, :class:`Camera` (Nikon D7000 + 35 mm pinhole).
* :class:`GrassMaterials` (Table 2; ``model="subsurface"`` or ``"thin"``), the scattering-colour
  mapping :func:`scattering_color_to_albedo` / :func:`single_scattering_albedo`.
* Environments (linear ACEScg, Y in cd/m^2): :func:`hdri`, :func:`iso3664_booth`,
  :func:`classroom`, :func:`park`, :func:`uniform`, :func:`environment_from_name`.
* The chart card: :class:`ChartPlacement`, :func:`chart_board`.
* :func:`build_scene` / :func:`build_chart_scene` -> :class:`SceneDescription` with windows,
  ``to_mitsuba()`` and ``describe()``; :func:`display_instances` and :func:`build_display_scene`: a
  display of M x N pixels in one scene, its meshes instanced (:class:`PixelInstances`).

Building Mitsuba dictionaries needs a Mitsuba variant set first
(:func:`grasspixel.render.select_variant`); everything else is plain numpy.
"""

from typing import TYPE_CHECKING

from grasspixel._lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (grasspixel._lazy): the CLI builds its parsers cheaply
    from grasspixel.scene.assemble import (
        PIXEL_SHAPE_IDS,
        SCENE_VERSION,
        SceneDescription,
        build_chart_scene,
        build_scene,
        mesh_to_mitsuba,
    )
    from grasspixel.scene._mitsuba import SceneFrame
    from grasspixel.scene.display import (
        PixelInstances,
        PixelPlacement,
        build_display_scene,
        display_design,
        display_instances,
    )
    from grasspixel.scene.camera import PAPER_ANGLES_DEG, PAPER_DISTANCES_M, PAPER_VIEWPOINTS, Camera, Viewpoint
    from grasspixel.scene.chart import ChartBoard, ChartPlacement, chart_board
    from grasspixel.scene.lighting import (
        ENVIRONMENT_NAMES,
        Environment,
        HdriEnvironment,
        Iso3664Booth,
        UniformEnvironment,
        classroom,
        environment_from_name,
        hdri,
        iso3664_booth,
        luminance,
        park,
        uniform,
    )
    from grasspixel.scene.materials import (
        MATERIAL_MODELS,
        MIN_ALPHA,
        GrassMaterials,
        scattering_color_to_albedo,
        single_scattering_albedo,
    )

__all__ = [
    "Viewpoint",
    "Camera",
    "PAPER_VIEWPOINTS",
    "PAPER_DISTANCES_M",
    "PAPER_ANGLES_DEG",
    "GrassMaterials",
    "MATERIAL_MODELS",
    "MIN_ALPHA",
    "scattering_color_to_albedo",
    "single_scattering_albedo",
    "Environment",
    "HdriEnvironment",
    "Iso3664Booth",
    "UniformEnvironment",
    "ENVIRONMENT_NAMES",
    "hdri",
    "iso3664_booth",
    "classroom",
    "park",
    "uniform",
    "environment_from_name",
    "luminance",
    "ChartBoard",
    "ChartPlacement",
    "chart_board",
    "SceneDescription",
    "SCENE_VERSION",
    "PIXEL_SHAPE_IDS",
    "build_scene",
    "build_chart_scene",
    "mesh_to_mitsuba",
    "SceneFrame",
    "PixelInstances",
    "PixelPlacement",
    "display_design",
    "display_instances",
    "build_display_scene",
]

__getattr__, __dir__ = lazy_exports(__name__, __file__)
