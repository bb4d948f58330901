"""The render stage: the one render service (:class:`RenderService`, :data:`ENGINES`: Mitsuba 3 and
Blender Cycles), the render cache, quality presets, image files (paper, Section 4.1). The length
sweep of one viewpoint, which renders and measures, is :func:`grasspixel.measure.sweep.sweep`
(Section 4.2).

Everything radiometric is linear ACEScg: the scene stage gives the engines ACEScg inputs (Mitsuba's
RGB variants, Cycles in its ACEScg working space), so the rendered float32 arrays are linear ACEScg.
"""

from typing import TYPE_CHECKING

from grasspixel._lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (grasspixel._lazy): the CLI builds its parsers cheaply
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

    from grasspixel.render.output import (
        read_exr,
        read_tiff16,
        write_exr,
        write_png_preview,
        write_tiff16,
    )
    from grasspixel.render.service import DEFAULT_ENGINE, ENGINES, RenderService, path_depth, validate_engine
    from grasspixel.render.quality import (
        QUALITY_PRESETS,
        Quality,
        estimate_noise_de00,
        get_quality,
        pilot_spp,
    )

__all__ = [
    "DEFAULT_ENGINE",
    "ENGINES",
    "RenderService",
    "path_depth",
    "validate_engine",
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
    "read_exr",
    "read_tiff16",
    "write_exr",
    "write_png_preview",
    "write_tiff16",
    "QUALITY_PRESETS",
    "Quality",
    "estimate_noise_de00",
    "get_quality",
    "pilot_spp",
]

__getattr__, __dir__ = lazy_exports(__name__, __file__)
