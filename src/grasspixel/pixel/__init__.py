"""The physical design of the grass pixel (paper Section 3.2) and its triangle meshes.

Public API:

* :class:`GrassPixelDesign`: every dimension, material constant and the placement seed, validated.
* :func:`build_pixel` -> :class:`PixelGeometry` with ``parts`` "yellow", "green", "pin", "frame"
  (:class:`TriangleMesh`, mm, origin at the centre of the foundation top, z up, slits along y).
* :func:`solve_green_grass`: the pin position whose bent grass reaches a green length.
* :mod:`grasspixel.pixel.elastica`: the self-weight elastica of a blade.
* :func:`write_ply_parts`, :func:`write_obj_parts`: all parts in one file.
"""

from grasspixel.pixel.blades import GreenBlades, YellowBlades, place_green_blades
from grasspixel.pixel.build import (
    PART_DISPLAY_COLORS,
    PART_NAMES,
    GreenGrassShape,
    PixelGeometry,
    build_frame,
    build_pixel,
    clear_caches,
    solve_green_grass,
)
from grasspixel.pixel.design import GrassPixelDesign
from grasspixel.pixel.elastica import (
    ElasticaSolution,
    cantilever_tip_deflection_mm,
    solve_elastica,
    solve_elastica_bvp,
)
from grasspixel.pixel.foundation import build_yellow_part
from grasspixel.pixel.mesh import TriangleMesh, box_mesh, write_obj_parts, write_ply_parts

__all__ = [
    "GrassPixelDesign",
    "TriangleMesh",
    "box_mesh",
    "write_ply_parts",
    "write_obj_parts",
    "PART_NAMES",
    "PART_DISPLAY_COLORS",
    "PixelGeometry",
    "GreenGrassShape",
    "build_pixel",
    "build_frame",
    "build_yellow_part",
    "solve_green_grass",
    "clear_caches",
    "GreenBlades",
    "YellowBlades",
    "place_green_blades",
    "ElasticaSolution",
    "solve_elastica",
    "solve_elastica_bvp",
    "cantilever_tip_deflection_mm",
]
