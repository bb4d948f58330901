"""The one render service: every window, pixel list and frame of the package is rendered here.

Whoever needs an image of a scene (the measurement of a viewpoint, the runner's close-ups, the
spectral reference's photographs, ``grasspixel render``, the quality pilots) asks a
:class:`RenderService`. The service owns what must be the same for every caller:

- **the engine**, chosen by name from :data:`ENGINES` (the registry is the only list of names, as
  colour-science's ``DELTA_E_METHODS``): ``"mitsuba"`` (:class:`grasspixel.render.engine.Renderer`,
  Mitsuba 3, RGB or spectral variants) and ``"cycles"`` (:class:`grasspixel.render.cycles.CyclesRenderer`,
  Blender Cycles with random-walk sub-surface scattering, the renderer class of the paper's Redshift).
  An engine is a class with ``render_window(scene, window_px, spp, seed, max_depth)`` returning the
  window's linear ACEScg image ``(h, w, 3)`` float32, ``clear()`` and ``version_tag()``; an engine
  that can also render a list of pixels (Mitsuba: the adaptive estimator's bright pixels) has
  ``render_pixels``. Engines are imported when first used, so naming one costs nothing.
- **the cache key** (:func:`grasspixel.render.cache.render_key` of the scene's ``describe()``, the
  window, the sampling and the engine's tag: the Mitsuba variant, so the keys of every cache written
  before engines existed stay valid);
- **the path-depth rule** (:func:`path_depth`);
- **the frame and the windows** (:meth:`RenderService.frame_window`, the camera's full frame).

Like Mitsuba 3's ``ADIntegrator``, there is one render path (:meth:`RenderService.render_window`) and an
engine overrides one thing: how a window's pixels are computed.
"""

from __future__ import annotations

import importlib
import time
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = [
    "ENGINES",
    "DEFAULT_ENGINE",
    "validate_engine",
    "engine_class",
    "path_depth",
    "ENGINE_MODEL_DEPTHS",
    "RenderService",
    "render_kind",
]

#: The render engines by name: ``module:class`` of each, imported on first use (the only list).
ENGINES: dict[str, str] = {
    "mitsuba": "grasspixel.render.engine:Renderer",
    "cycles": "grasspixel.render.cycles:CyclesRenderer",
}

#: The engine used where none is named.
DEFAULT_ENGINE = "mitsuba"

#: Path depth of a scene that states none (what :data:`grasspixel.render.engine.DEFAULT_MAX_DEPTH` is).
_FALLBACK_DEPTH = 64
#: Path depth of a material model on an engine that needs another than the model's own
#: (:data:`grasspixel.scene.materials.MODEL_PATH_DEPTHS`, Mitsuba's media: 1024). Cycles walks a
#: blade's sub-surface scattering as one random walk per bounce, so it does not need the media's
#: hundreds of scattering events as path segments: 62 bounces gave the same window Lab as 1022
#: within noise, 1.7 x faster (docs/cycles.md, ``bench/render_cycles.py --max-depth 64``; booth,
#: 1 m, 0 deg). Plausible range 32 - 1024; below about 16 the grass darkens.
ENGINE_MODEL_DEPTHS: dict[str, dict[str, int]] = {"cycles": {"subsurface": 64, "refractive": 64}}


def validate_engine(name: Any, key: str = "engine") -> str:
    """The engine name ``name`` (case-insensitive) if :data:`ENGINES` has it, else an InputError.

    Examples
    --------
    >>> validate_engine("Mitsuba")
    'mitsuba'
    >>> validate_engine("redshift")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: engine: 'redshift' is not a render engine; allowed: mitsuba, cycles
    """
    text = str(name).strip().lower() if isinstance(name, str) else None
    if text not in ENGINES:
        raise InputError(f"{key}: {name!r} is not a render engine; allowed: {', '.join(ENGINES)}")
    return text


def engine_class(name: str) -> type:
    """The engine class registered under ``name`` (imported now)."""
    module_name, _, class_name = ENGINES[validate_engine(name)].partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise InputError(
            f"engine: {name!r} needs a package that is not installed ({error}); "
            "`make setup` installs every engine"
        ) from error
    return getattr(module, class_name)


def path_depth(scene: Any, max_depth: int | None = None, quality_max_depth: int | None = None,
               engine: str = DEFAULT_ENGINE) -> int:
    """The path depth a render of ``scene`` uses: the one rule of the package.

    An explicit ``max_depth`` wins; else the quality preset's depth (``quality_max_depth``); else the
    engine's depth for the scene's material model (:data:`ENGINE_MODEL_DEPTHS`); else the scene's own
    ``default_max_depth`` (the depth its materials converge at,
    :data:`grasspixel.scene.materials.MODEL_PATH_DEPTHS`); else 64.

    Examples
    --------
    >>> class Scene:
    ...     default_max_depth = 32
    >>> path_depth(Scene()), path_depth(Scene(), quality_max_depth=8), path_depth(Scene(), 4, 8)
    (32, 8, 4)
    >>> from grasspixel.pixel import GrassPixelDesign
    >>> from grasspixel.scene import Viewpoint, build_scene, environment_from_name
    >>> pixel = build_scene(GrassPixelDesign(), 0.0, Viewpoint(3.0, 0.0), environment_from_name("iso3664"))
    >>> path_depth(pixel), path_depth(pixel, engine="cycles")
    (1024, 64)
    """
    if max_depth is not None:
        return int(max_depth)
    if quality_max_depth is not None:
        return int(quality_max_depth)
    materials = getattr(scene, "materials", None) if getattr(scene, "has_pixel", False) else None
    model = getattr(materials, "model", None)
    if model in ENGINE_MODEL_DEPTHS.get(engine, {}):
        return ENGINE_MODEL_DEPTHS[engine][model]
    return int(getattr(scene, "default_max_depth", _FALLBACK_DEPTH))


def render_kind(engine: str, scene: Any, variant: str | None = None) -> str:
    """What a render of ``scene`` costs like, for the measured rates of the plan
    (:mod:`grasspixel.experiment.plan`): ``ENGINE[-VARIANT]:MODEL``, the model of the scene's grass
    (``thin``, ``refractive``, ``subsurface``) or ``chart`` for a scene without the pixel.

    Examples
    --------
    >>> from grasspixel.pixel import GrassPixelDesign
    >>> from grasspixel.scene import Viewpoint, build_chart_scene, build_scene, environment_from_name
    >>> booth = environment_from_name("iso3664")
    >>> render_kind("cycles", build_scene(GrassPixelDesign(), 0.0, Viewpoint(3.0, 0.0), booth))
    'cycles:subsurface'
    >>> render_kind("mitsuba", build_chart_scene(Viewpoint(3.0, 0.0), booth), "llvm_ad_spectral")
    'mitsuba-llvm_ad_spectral:chart'
    """
    description = getattr(scene, "description", scene)  # a spectral scene wraps its description
    materials = getattr(description, "materials", None) if getattr(description, "has_pixel", False) else None
    model = getattr(materials, "model", None) or "chart"
    return f"{engine}{'-' + variant if variant else ''}:{model}"


class RenderService:
    """Renders windows of scenes with one engine, through one render cache.

    Parameters
    ----------
    engine
        An engine name from :data:`ENGINES`, or an engine instance to share (its loaded scenes are
        reused: tests and benchmarks that render with one engine from several places).
    cache
        A :class:`grasspixel.render.cache.RenderCache`; None: no cache (every call renders).
    max_scenes
        Loaded scenes the engine keeps (Mitsuba).
    variant
        The Mitsuba variant to use (the spectral reference's); None: the package's choice.
    subsurface_reading
        The Cycles engine's reading of the scattering colour (a key of
        :data:`grasspixel.render.cycles.SUBSURFACE_READINGS`); None: the engine's default. The
        Mitsuba engine has one sub-surface model and ignores it.

    Examples
    --------
    >>> RenderService("cycles").engine_name
    'cycles'
    """

    def __init__(self, engine: Any = DEFAULT_ENGINE, cache: Any = None, max_scenes: int = 4,
                 variant: str | None = None, subsurface_reading: str | None = None) -> None:
        from grasspixel.render.cache import RenderCache

        if isinstance(engine, str):
            self.engine_name = validate_engine(engine)
            self._engine: Any = None
        else:
            self.engine_name = str(getattr(engine, "name", DEFAULT_ENGINE))
            self._engine = engine
        self.cache = cache if cache is not None else RenderCache(enabled=False, memory_entries=0)
        self.max_scenes = int(max_scenes)
        self.variant = variant
        self.subsurface_reading = subsurface_reading
        self.render_seconds = 0.0

    # --- the engine ------------------------------------------------------------------------------
    @property
    def engine(self) -> Any:
        """The engine instance (created on first use)."""
        if self._engine is None:
            cls = engine_class(self.engine_name)
            if self.engine_name == "mitsuba":
                self._engine = cls(max_scenes=self.max_scenes, variant=self.variant)
            elif self.subsurface_reading is not None:
                self._engine = cls(reading=self.subsurface_reading)
            else:
                self._engine = cls()
        return self._engine

    @property
    def stats(self) -> Any:
        """The engine's counters (loads, renders, samples, seconds)."""
        return self.engine.stats

    def engine_tag(self) -> str:
        """What of the engine determines its noise, for the cache key (the Mitsuba variant; Cycles'
        version, device and sub-surface reading)."""
        return str(self.engine.version_tag())

    def clear(self) -> None:
        """Drop the engine's loaded scenes (the cache is kept)."""
        if self._engine is not None:
            self._engine.clear()

    # --- keys, depth, frame ----------------------------------------------------------------------
    def key(self, description: dict, window_px: Sequence[int] | None, spp: int, seed: int, max_depth: int) -> str:
        """The cache key of one render of a scene described by ``description``."""
        from grasspixel.render.cache import render_key

        window = None if window_px is None else tuple(int(v) for v in window_px)
        return render_key(description, window, int(spp), int(seed), int(max_depth), self.engine_tag())

    @staticmethod
    def frame_window(scene: Any) -> tuple[int, int, int, int]:
        """The full frame of ``scene``'s camera as a window (the paper's 2470 x 1636 by default)."""
        from grasspixel.render.engine import FRAME_HEIGHT_PX, FRAME_WIDTH_PX

        camera = getattr(scene, "camera", None)
        if camera is None and hasattr(scene, "description"):
            camera = getattr(scene.description, "camera", None)
        width = int(getattr(camera, "width_px", FRAME_WIDTH_PX))
        height = int(getattr(camera, "height_px", FRAME_HEIGHT_PX))
        return (0, 0, width, height)

    # --- rendering -------------------------------------------------------------------------------
    def render_window(self, scene: Any, window_px: Sequence[int] | None, spp: int, seed: int,
                      max_depth: int | None = None) -> NDArray[np.float32]:
        """One window of ``scene`` (None: the full frame) at ``spp``, through the cache.

        The image is linear ACEScg, ``(y1 - y0, x1 - x0, 3)`` float32, read-only when it comes from
        the cache. ``max_depth`` None: the scene's own depth (:func:`path_depth`).
        """
        window = self.frame_window(scene) if window_px is None else tuple(int(v) for v in window_px)
        depth = path_depth(scene, max_depth, engine=self.engine_name)
        key = self.key(scene.describe(), None if window_px is None else window, spp, seed, depth)

        def render() -> NDArray[np.float32]:
            start = time.perf_counter()
            image = self.engine.render_window(scene, None if window_px is None else window, int(spp), int(seed), depth)
            self.render_seconds += time.perf_counter() - start
            return image

        height, width = window[3] - window[1], window[2] - window[0]
        return self.cache.get_or_render(key, render, shape=(height, width, 3), samples=int(spp) * width * height,
                                        kind=render_kind(self.engine_name, scene, self.variant))

    def render_pixels(self, scene: Any, window_px: Sequence[int], pixels_xy: ArrayLike, spp: int, seed: int,
                      max_depth: int | None = None) -> NDArray[np.float32]:
        """Per-pixel means ``(n, 3)`` of the listed full-frame pixels of a window, through the cache.

        Only engines with ``render_pixels`` can (Mitsuba); the others raise an InputError naming the
        engine, before anything is rendered.
        """
        import hashlib

        if not callable(getattr(engine_class(self.engine_name), "render_pixels", None)):
            raise InputError(f"engine: {self.engine_name!r} cannot render a list of pixels (the adaptive "
                             "estimator's bright pixels); use the mitsuba engine or another estimator")
        pixels = np.ascontiguousarray(np.asarray(pixels_xy, dtype=np.int64).reshape(-1, 2))
        if len(pixels) == 0:
            return np.zeros((0, 3), dtype=np.float32)
        window = tuple(int(v) for v in window_px)
        depth = path_depth(scene, max_depth, engine=self.engine_name)
        listed = {"scene": scene.describe(), "pixels_sha256": hashlib.sha256(pixels.tobytes()).hexdigest(),
                  "render": "render_pixels"}
        key = self.key(listed, window, spp, seed, depth)

        def render() -> NDArray[np.float32]:
            start = time.perf_counter()
            values = self.engine.render_pixels(scene, window, pixels, int(spp), int(seed), depth)
            self.render_seconds += time.perf_counter() - start
            return np.asarray(values, dtype=np.float32).reshape(-1, 1, 3)

        image = self.cache.get_or_render(key, render, shape=(len(pixels), 1, 3), samples=int(spp) * len(pixels),
                                         kind=render_kind(self.engine_name, scene, self.variant))
        return np.asarray(image).reshape(-1, 3)

    def prepared_mitsuba_scene(self, scene: Any, window_px: Sequence[int]) -> tuple[Any, Any, tuple[int, int, int, int]]:
        """The loaded Mitsuba scene, sensor and window of ``scene`` for ray queries (the crop's
        :func:`grasspixel.measure.crop.trace_window`: geometry, not rendering; always Mitsuba)."""
        from grasspixel.render.engine import Renderer

        engine = self.engine if self.engine_name == "mitsuba" else Renderer(max_scenes=1)
        return engine.prepare(scene, tuple(int(v) for v in window_px), 1, 0, 8)
