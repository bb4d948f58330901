"""Access to Mitsuba for the scene stage, without choosing a variant.

The render stage (:func:`grasspixel.render.select_variant`) chooses the variant; the scene stage only
builds dictionaries and objects for whichever variant is active. Scene dictionaries contain
Mitsuba objects (transforms, bitmaps, meshes), which exist only once a variant is set.
"""

from __future__ import annotations

import os
from types import ModuleType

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
