"""Access to Mitsuba for the scene stage, without choosing a variant.

The render stage (:func:`grasspixel.render.select_variant`) chooses the variant; the scene stage only
builds dictionaries and objects for whichever variant is active. Scene dictionaries contain
Mitsuba objects (transforms, bitmaps, meshes), which exist only once a variant is set.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from grasspixel.errors import RenderError

# Dr.Jit reads this when first imported; a default keeps `import mitsuba` from failing to find LLVM
# on the usual Debian/Ubuntu location. The render stage sets it properly before this runs.
_DEFAULT_LLVM = "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"


def require_mitsuba() -> ModuleType:
    """Return the ``mitsuba`` module with a variant set, or raise :class:`RenderError`."""
    if os.path.exists(_DEFAULT_LLVM):
        os.environ.setdefault("DRJIT_LIBLLVM_PATH", _DEFAULT_LLVM)
    try:
        import mitsuba as mi
    except ImportError as error:  # pragma: no cover - mitsuba is a dependency
        raise RenderError(f"mitsuba: cannot import Mitsuba 3 ({error}); install it with pip") from error
    if mi.variant() is None:
        raise RenderError(
            "mitsuba variant: none is set; call grasspixel.render.select_variant() (or "
            "mitsuba.set_variant('llvm_ad_rgb')) before building Mitsuba scene dictionaries"
        )
    return mi


def transform(matrix) -> object:
    """A ``mi.ScalarTransform4f`` from a 4 x 4 array-like (row-major)."""
    mi = require_mitsuba()
    return mi.ScalarTransform4f([[float(v) for v in row] for row in matrix])


@dataclass(frozen=True)
class SceneFrame:
    """Mitsuba's scene coordinates: ``(world_m - origin_m) / unit_m``.

    Mitsuba offsets every new ray from a surface by ``(1 + max|p|) * 8.9e-5`` scene units (its
    ``RayEpsilon`` for float32). In metres with the pixel 0.3 m up that is 0.12 mm: more than a green
    blade's thickness (0.1 mm) and about one mean free path of the grass media, which silently
    corrupts sub-surface transport. Scenes are therefore handed to Mitsuba in millimetres with the
    origin at the foundation-top centre (:meth:`pixel`), where the offset is about 2 um.
    """

    origin_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    unit_m: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin_m", tuple(float(v) for v in np.asarray(self.origin_m).reshape(3)))
        object.__setattr__(self, "unit_m", float(self.unit_m))

    @classmethod
    def pixel(cls, pixel_top_height_m: float) -> "SceneFrame":
        """Millimetres, origin at the foundation-top centre (0, 0, pixel_top_height_m)."""
        return cls((0.0, 0.0, float(pixel_top_height_m)), 1e-3)

    def points(self, points_m):
        """Scene coordinates of world points (..., 3)."""
        return (np.asarray(points_m, dtype=np.float64) - np.asarray(self.origin_m)) / self.unit_m

    def matrix(self, to_world_m):
        """A 4 x 4 object-to-world matrix (world metres) re-expressed in scene coordinates."""
        frame = np.eye(4)
        frame[:3, :3] /= self.unit_m
        frame[:3, 3] = -np.asarray(self.origin_m) / self.unit_m
        return frame @ np.asarray(to_world_m, dtype=np.float64)

    def describe(self) -> dict:
        return {"origin_m": list(self.origin_m), "unit_m": self.unit_m}


#: World metres, as given.
IDENTITY_FRAME = SceneFrame()
