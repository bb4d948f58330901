"""The Mitsuba 3 backend: variant choice, window renders with a scene cache, quality presets,
image files, and the length sweep of one viewpoint (paper, Sections 4.1 and 4.2).

Everything radiometric is linear ACEScg: the scene stage gives Mitsuba ACEScg inputs in an RGB
variant, so the rendered float32 arrays are linear ACEScg.
"""

from grasspixel.render.backend import active_variant, ensure_mitsuba, find_llvm_library, select_variant
from grasspixel.render.engine import (
    DEFAULT_MAX_DEPTH,
    FRAME_HEIGHT_PX,
    FRAME_WIDTH_PX,
    Renderer,
    RenderStats,
    default_renderer,
    render_frame,
    render_window,
)

__all__ = [
    "active_variant",
    "ensure_mitsuba",
    "find_llvm_library",
    "select_variant",
    "DEFAULT_MAX_DEPTH",
    "FRAME_HEIGHT_PX",
    "FRAME_WIDTH_PX",
    "Renderer",
    "RenderStats",
    "default_renderer",
    "render_frame",
    "render_window",
]
