"""Rendering windows of a scene with Mitsuba 3, keeping loaded scenes between calls.

Where the time goes (docs/architecture.md, "Where speed comes from"): only the measured windows are rendered,
and a calibration renders the *same geometry* many times with only the grass scattering colors
changed. :class:`Renderer` therefore keeps each loaded Mitsuba scene, keyed by the geometry part of
``scene.describe()`` (everything but the materials), and when a later call differs from the loaded
scene only in numeric material values (an RGB scattering color, a medium albedo), writes the new
values through ``mi.traverse(scene)`` and ``params.update()`` instead of loading again. The sensor
(camera, film crop, sampler) is loaded on its own for every call (a fraction of a millisecond) and
passed to ``mi.render(scene, sensor=...)``, so one loaded scene serves every window of a viewpoint.

Windows are film crops (``crop_offset_x/y``, ``crop_width/height`` of Mitsuba's ``hdrfilm``) of the
full 2470 x 1636 px frame, so a window's pixels see exactly the rays of the same pixels of a full
frame. Their *expected* values are identical; their noise is not the same sample for sample,
because Mitsuba seeds each sample by its index in the wavefront, which depends on the crop size.

The scene object only needs ``to_mitsuba(window_px=None, spp=..., seed=..., max_depth=...) -> dict``
and ``describe() -> dict`` (the contract of :class:`grasspixel.scene.SceneDescription`). A scene
that also has ``material_parameters() -> {traverse key: value}`` (``SceneDescription`` does: the
grass media's albedos, which live inside in-memory ``mi.Mesh`` objects that a dictionary
comparison cannot see) has exactly those values written; other scenes (plain dictionaries, as in
the tests' furnace) are compared leaf by leaf and their changed numbers are matched to traverse
keys. Anything that cannot be written as a parameter loads the scene again, so a cached scene is
never stale.
"""

from __future__ import annotations

import json
import logging
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Iterator, Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import InputError, RenderError
from grasspixel.render.backend import ensure_mitsuba, load_scene_dict

__all__ = [
    "FRAME_WIDTH_PX",
    "FRAME_HEIGHT_PX",
    "DEFAULT_MAX_DEPTH",
    "SceneLike",
    "RenderStats",
    "Renderer",
    "default_renderer",
    "render_window",
    "render_frame",
    "render_pixels",
    "validate_window",
    "without_sampler_seed",
    "MAX_SAMPLES_PER_PASS",
    "MAX_SPP",
    "pass_plan",
    "pass_seed",
]

logger = logging.getLogger(__name__)

#: Full frame of the paper's renders and photos (Section 5.1.1, 5.1.2), in pixels.
FRAME_WIDTH_PX = 2470
FRAME_HEIGHT_PX = 1636

#: Path depth used when none is given: light inside thin translucent blades needs many
#: scattering events; a too-low depth loses energy and darkens the grass.
DEFAULT_MAX_DEPTH = 64

_SENSOR_TYPES = {"perspective", "thinlens", "orthographic", "radiancemeter", "irradiancemeter", "batch"}
# Names under which Mitsuba's traverse() exposes a child given in a dict under another name.
_TRAVERSE_RENAMES = {"interior": "interior_medium", "exterior": "exterior_medium"}


class SceneLike(Protocol):
    """What :func:`render_window` needs from a scene (satisfied by ``SceneDescription``)."""

    def to_mitsuba(self, window_px: Any = None, spp: int = ..., seed: int = ..., max_depth: int = ...) -> dict:
        ...

    def describe(self) -> dict:
        ...


@dataclass
class RenderStats:
    """Counters of one :class:`Renderer` (for the benchmark and the speed-up report)."""

    loads: int = 0
    parameter_updates: int = 0
    reloads_for_unmappable_change: int = 0
    renders: int = 0
    samples: int = 0
    load_seconds: float = 0.0
    update_seconds: float = 0.0
    render_seconds: float = 0.0

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


@dataclass
class _Entry:
    scene: Any
    params: Any
    leaves: dict[tuple[str, ...], Any]
    ids: dict[str, str] = field(default_factory=dict)
    fast: bool | None = None


def without_sampler_seed(sensor_dict: dict) -> dict:
    """A copy of a sensor dictionary whose sampler has seed 0.

    Mitsuba adds the sampler's own ``seed`` to the seed given to ``mi.render``. Every render here
    passes its seed to ``mi.render``, so a sensor is loaded without one: otherwise a reused sensor
    would carry the seed of the call that created it and the same seed would give another image
    depending on what was rendered before (``tests/test_render_engine.py``).
    """
    if "sampler" not in sensor_dict:
        return sensor_dict
    return dict(sensor_dict, sampler=dict(sensor_dict["sampler"], seed=0))


def validate_window(
    window_px: Sequence[int] | None,
    frame_width_px: int = FRAME_WIDTH_PX,
    frame_height_px: int = FRAME_HEIGHT_PX,
) -> tuple[int, int, int, int]:
    """Check a window ``(x0, y0, x1, y1)`` (half-open, full-frame px) and return it as ints.

    None means the full frame.

    Examples
    --------
    >>> validate_window((10, 20, 74, 68))
    (10, 20, 74, 68)
    >>> validate_window(None)
    (0, 0, 2470, 1636)
    """
    if window_px is None:
        return (0, 0, int(frame_width_px), int(frame_height_px))
    values = np.asarray(window_px)
    if values.shape != (4,) or not np.all(np.isfinite(values.astype(float))):
        raise InputError(f"window_px: expected (x0, y0, x1, y1), got {window_px!r}")
    if not np.all(values == np.round(values)):
        raise InputError(f"window_px: pixel bounds must be integers, got {window_px!r}")
    x0, y0, x1, y1 = (int(v) for v in values)
    if not (0 <= x0 < x1 <= frame_width_px and 0 <= y0 < y1 <= frame_height_px):
        raise InputError(
            f"window_px: {window_px!r} must satisfy 0 <= x0 < x1 <= {frame_width_px} and "
            f"0 <= y0 < y1 <= {frame_height_px}"
        )
    return (x0, y0, x1, y1)


def check_sampling(spp: int, seed: int, max_depth: int) -> None:
    """Refuse a sampling no engine can render: spp >= 1, a 32-bit seed, depth >= 1 or -1 (every engine's rule)."""
    if int(spp) != spp or spp < 1:
        raise InputError(f"spp: samples per pixel must be an integer >= 1, got {spp!r}")
    if int(seed) != seed or not 0 <= seed < 2**32:
        raise InputError(f"seed: must be an integer in [0, 2**32), got {seed!r}")
    if int(max_depth) != max_depth or not (max_depth == -1 or max_depth >= 1):
        raise InputError(f"max_depth: must be an integer >= 1 (or -1 for unlimited), got {max_depth!r}")


def _geometry_key(description: dict, integrator: Any, colors_only: bool) -> str:
    """Cache key: ``describe()`` without what parameter updates can change, plus the integrator.

    With ``colors_only`` (scenes that list their updatable parameters through
    ``material_parameters()``) only the ``*_scattering_color`` entries are left out, so a change of
    any other material field (model, IOR, roughness, scattering radius) loads a new scene; without
    it every entry whose name contains "material" is left out and changes are found by comparing
    the scene dictionaries (:meth:`Renderer._update`).
    """

    def strip(value: Any, inside_materials: bool = False) -> Any:
        if isinstance(value, dict):
            kept = {}
            for k, v in value.items():
                name = str(k).lower()
                if colors_only:
                    if inside_materials and name.endswith("scattering_color"):
                        continue
                    kept[k] = strip(v, inside_materials or "material" in name)
                elif "material" not in name:
                    kept[k] = strip(v)
            return kept
        if isinstance(value, (list, tuple)):
            return [strip(v, inside_materials) for v in value]
        return value

    return json.dumps([strip(description), _canonical(integrator)], sort_keys=True, default=repr)


def _canonical(value: Any) -> Any:
    """A comparable, JSON-able form of a scene-dict leaf (numbers, arrays, transforms)."""
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in value.items()}
    if isinstance(value, (str, bool, int, float)) or value is None:
        return value
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    matrix = getattr(value, "matrix", None)  # mi.ScalarTransform4f
    if matrix is not None:
        return np.asarray(matrix, dtype=float).round(12).tolist()
    try:
        return np.asarray(value, dtype=float).tolist()
    except (TypeError, ValueError):
        return f"<{type(value).__name__}>"


def _flatten(tree: dict, prefix: tuple[str, ...] = ()) -> Iterator[tuple[tuple[str, ...], Any]]:
    for key, value in tree.items():
        path = prefix + (str(key),)
        if isinstance(value, dict):
            yield from _flatten(value, path)
        else:
            yield path, value


def _is_mitsuba_object(value: Any) -> bool:
    mi = ensure_mitsuba()
    return isinstance(value, mi.Object)


def _leaf_value(value: Any) -> Any:
    # Mitsuba objects (meshes, bitmaps) are part of the geometry the cache key vouches for; two
    # calls build equal but distinct objects, so they are not compared.
    if _is_mitsuba_object(value):
        return None
    return _canonical(value)


def _split(scene_dict: dict) -> tuple[dict, dict, Any]:
    """Split a complete scene dict into (sensor dict, the rest, integrator dict)."""
    if not isinstance(scene_dict, dict) or scene_dict.get("type") != "scene":
        raise RenderError("scene.to_mitsuba(): expected a Mitsuba scene dict with type 'scene'")
    sensors = [k for k, v in scene_dict.items() if isinstance(v, dict) and v.get("type") in _SENSOR_TYPES]
    if len(sensors) != 1:
        raise RenderError(f"scene.to_mitsuba(): expected exactly one sensor, found {len(sensors)}")
    rest = {k: v for k, v in scene_dict.items() if k != sensors[0]}
    integrator = next((v for v in rest.values() if isinstance(v, dict) and _is_integrator(v)), None)
    return scene_dict[sensors[0]], rest, integrator


_INTEGRATOR_TYPES = {
    "path", "volpath", "volpathmis", "direct", "prb", "prbvolpath", "aov", "depth", "moment",
    "stokes", "ptracer", "prb_projective", "direct_projective",
}


def _is_integrator(entry: dict) -> bool:
    return str(entry.get("type")) in _INTEGRATOR_TYPES


def _film_frame_size(sensor: dict) -> tuple[int, int]:
    film = sensor.get("film", {})
    return int(film.get("width", FRAME_WIDTH_PX)), int(film.get("height", FRAME_HEIGHT_PX))


def _match_param(params: Any, path: tuple[str, ...], ids: dict[str, str]) -> str | None:
    """The ``mi.traverse`` key of a dict leaf, or None when it cannot be told for certain.

    Mitsuba names a parameter by the object ids on the way down and the names each plugin gives
    its children, which mostly are the dict keys (``interior`` becomes ``interior_medium``; a
    medium's ``albedo`` is a volume holding a texture, hence ``albedo.value.value``). A key
    matches when the renamed path is an ordered sub-sequence of it with the same first and last
    names; the shortest match wins.
    """
    mapped = [ids.get(path[0], path[0])] + [_TRAVERSE_RENAMES.get(p, p) for p in path[1:]]
    best: str | None = None
    for key in params.keys():
        parts = key.split(".")
        if parts[0] != mapped[0] or parts[-1] != mapped[-1]:
            continue
        position = 0
        for part in parts:
            if position < len(mapped) and part == mapped[position]:
                position += 1
        if position == len(mapped) and (best is None or len(parts) < len(best.split("."))):
            best = key
    return best


class Renderer:
    """Renders windows of scenes, keeping up to ``max_scenes`` loaded Mitsuba scenes.

    Parameters
    ----------
    max_scenes
        Number of loaded scenes kept (least recently used dropped first).
    variant
        Mitsuba variant to prefer (see :func:`grasspixel.render.backend.select_variant`).
    rr_depth
        Depth from which Russian roulette may end paths, written into the integrator when the
        scene does not set it: ``"max_depth"`` (default: never, see ``_with_russian_roulette``),
        ``"scene"`` (leave Mitsuba's default of 5) or an integer.
    reuse_sensors
        Move a loaded sensor's principal point to render another window of the same size instead
        of loading a new sensor (avoids a kernel compilation per window position; see ``_sensor``).
    """

    #: The name in :data:`grasspixel.render.service.ENGINES`.
    name = "mitsuba"

    def __init__(self, max_scenes: int = 4, variant: str | None = None,
                 rr_depth: int | str = "max_depth", reuse_sensors: bool = True) -> None:
        if not (rr_depth in ("max_depth", "scene") or (isinstance(rr_depth, int) and rr_depth >= 1)):
            raise InputError(f"rr_depth: {rr_depth!r}; allowed: 'max_depth', 'scene' or an integer >= 1")
        self.max_scenes = int(max_scenes)
        self.variant = variant
        self.rr_depth = rr_depth
        self.reuse_sensors = bool(reuse_sensors)
        self.stats = RenderStats()
        self._cache: OrderedDict[str, _Entry] = OrderedDict()
        self._sensors: OrderedDict[str, tuple[Any, Any, int, int]] = OrderedDict()

    def version_tag(self) -> str:
        """What of this engine determines its noise, for the cache key: the Mitsuba variant (the
        keys of every render cache written before the render service had engines)."""
        from grasspixel.render.backend import active_variant

        ensure_mitsuba(self.variant)
        return str(active_variant())

    def clear(self) -> None:
        """Forget every loaded scene and sensor."""
        self._cache.clear()
        self._sensors.clear()

    def _load(self, key: str, rest: dict, leaves: dict) -> _Entry:
        mi = ensure_mitsuba(self.variant)
        start = time.perf_counter()
        try:
            scene = load_scene_dict(rest, self.variant)
        except Exception as error:  # Mitsuba raises RuntimeError with its parser's message
            raise RenderError(f"scene: Mitsuba could not load the scene: {error}") from error
        params = mi.traverse(scene)
        ids = {k: str(v["id"]) for k, v in rest.items() if isinstance(v, dict) and "id" in v}
        self.stats.loads += 1
        self.stats.load_seconds += time.perf_counter() - start
        entry = _Entry(scene=scene, params=params, leaves=leaves, ids=ids)
        self._cache[key] = entry
        self._cache.move_to_end(key)
        while len(self._cache) > self.max_scenes:
            self._cache.popitem(last=False)
        return entry

    def _set_named(self, entry: _Entry, values: dict[str, Any]) -> bool:
        """Write ``scene.material_parameters()`` values that differ from the loaded scene's."""
        changes = []
        for key, value in values.items():
            if key not in entry.params:
                return False
            wanted = np.asarray(value, dtype=float).ravel()
            current = np.asarray(entry.params[key], dtype=float).ravel()
            if current.shape != wanted.shape:
                return False
            # float32 storage: a value that rounds to the stored one is unchanged
            if not np.array_equal(current.astype(np.float32), wanted.astype(np.float32)):
                changes.append((key, wanted))
        if changes:
            start = time.perf_counter()
            for key, wanted in changes:
                kind = type(entry.params[key])
                entry.params[key] = kind(*wanted.tolist()) if wanted.size > 1 else kind(float(wanted[0]))
            entry.params.update()
            self.stats.parameter_updates += 1
            self.stats.update_seconds += time.perf_counter() - start
        return True

    def _update(self, entry: _Entry, leaves: dict) -> bool:
        """Write changed numeric leaves through traverse(); False when that cannot be done."""
        mi = ensure_mitsuba(self.variant)
        if leaves.keys() != entry.leaves.keys():
            return False
        changes = []
        for path, new in leaves.items():
            old = entry.leaves[path]
            if new == old:
                continue
            if not (_is_numeric(new) and _is_numeric(old)):
                return False
            key = _match_param(entry.params, path, entry.ids)
            if key is None:
                return False
            current = np.asarray(entry.params[key], dtype=float).ravel()
            old_values = np.asarray(old, dtype=float).ravel()
            # The key must hold the old value: a guard against a wrong match.
            if old_values.size == 1 and current.size > 1:
                old_values = np.repeat(old_values, current.size)
            if current.shape != old_values.shape or not np.allclose(current, old_values, rtol=1e-5, atol=1e-7):
                return False
            changes.append((key, new))
        if not changes:
            return True
        start = time.perf_counter()
        for key, new in changes:
            current = entry.params[key]
            values = np.asarray(new, dtype=float).ravel()
            kind = type(current)
            if values.size == 1 and getattr(kind, "Size", 1) == 3:
                values = np.repeat(values, 3)
            entry.params[key] = kind(*values.tolist()) if values.size > 1 else kind(float(values[0]))
        entry.params.update()
        entry.leaves = leaves
        self.stats.parameter_updates += 1
        self.stats.update_seconds += time.perf_counter() - start
        return True

    def _with_russian_roulette(self, rest: dict, integrator: Any, max_depth: int) -> Any:
        # Russian roulette (Mitsuba's default from depth 5) keeps a path with probability at most
        # 0.95 per bounce and divides by it: after the hundreds of scattering events of a bright
        # thin medium the surviving weights are huge and the window mean is dominated by rare
        # paths. In a slab of the grass medium (albedo 0.99, 0.1 mm mean free path) turning it off
        # reached dE00 0.1 about 35x faster than the default (docs/rendering.md).
        if integrator is None or "rr_depth" in integrator or self.rr_depth == "scene":
            return integrator
        depth = int(integrator.get("max_depth", max_depth))
        value = depth if self.rr_depth == "max_depth" else int(self.rr_depth)
        if value < 1:
            return integrator
        updated = dict(integrator, rr_depth=value)
        for key, entry in rest.items():
            if entry is integrator:
                rest[key] = updated
        return updated

    def prepare(self, scene: SceneLike, window_px: Sequence[int] | None, spp: int, seed: int,
                max_depth: int) -> tuple[Any, Any, tuple[int, int, int, int]]:
        """Load or update the Mitsuba scene for ``scene``; return (mi scene, sensor, window)."""
        ensure_mitsuba(self.variant)
        check_sampling(spp, seed, max_depth)
        fast = self._prepare_fast(scene, window_px, spp, seed, max_depth)
        if fast is not None:
            return fast
        scene_dict = scene.to_mitsuba(window_px=window_px, spp=int(spp), seed=int(seed), max_depth=int(max_depth))
        sensor_dict, rest, integrator = _split(scene_dict)
        integrator = self._with_russian_roulette(rest, integrator, max_depth)
        width, height = _film_frame_size(sensor_dict)
        window = validate_window(window_px, width, height)
        named = getattr(scene, "material_parameters", None)
        values = dict(named()) if callable(named) else None
        key = _geometry_key(scene.describe(), integrator, colors_only=values is not None)
        leaves = {path: _leaf_value(value) for path, value in _flatten(rest)}
        entry = self._cache.get(key)
        if entry is None:
            entry = self._load(key, rest, leaves)
        else:
            self._cache.move_to_end(key)
            done = self._set_named(entry, values) if values is not None else self._update(entry, leaves)
            if not done:
                logger.debug("material change not expressible as parameter updates; reloading")
                self.stats.reloads_for_unmappable_change += 1
                entry = self._load(key, rest, leaves)
            elif values is not None and entry.fast is None:
                # allow the sensor-only path for this scene once it is seen to give the same sensor
                quick = self._fast_sensor_dict(scene, window_px, spp, seed)
                entry.fast = quick is not None and _canonical(quick) == _canonical(sensor_dict)
        return entry.scene, self._sensor(sensor_dict, window), window

    @staticmethod
    def _fast_sensor_dict(scene: Any, window_px: Any, spp: int, seed: int) -> dict | None:
        camera = getattr(scene, "camera", None)
        build = getattr(camera, "to_mitsuba", None)
        if not callable(build) or not hasattr(scene, "viewpoint") or not hasattr(scene, "target_m"):
            return None
        try:
            return build(scene.viewpoint, scene.target_m, window_px, int(spp), int(seed))
        except Exception:  # not the expected camera: use the whole scene dictionary
            return None

    def _prepare_fast(self, scene: Any, window_px: Any, spp: int, seed: int, max_depth: int) -> Any:
        """A cache hit without building the whole scene dictionary, when the scene allows it.

        ``SceneDescription.to_mitsuba`` builds fresh in-memory meshes and bitmaps at every call
        (tens of milliseconds); on a cache hit only the sensor, the integrator (for the key) and the
        material values are needed, which it gives through ``camera.to_mitsuba``,
        ``integrator_to_mitsuba`` and ``material_parameters``. Used only for a loaded scene whose
        sensor from ``camera.to_mitsuba`` was once seen to equal the one in its full dictionary.
        """
        named = getattr(scene, "material_parameters", None)
        integrate = getattr(scene, "integrator_to_mitsuba", None)
        if not (callable(named) and callable(integrate)):
            return None
        integrator = self._with_russian_roulette({}, dict(integrate(int(max_depth))), max_depth)
        key = _geometry_key(scene.describe(), integrator, colors_only=True)
        entry = self._cache.get(key)
        if entry is None or not entry.fast:
            return None
        sensor_dict = self._fast_sensor_dict(scene, window_px, spp, seed)
        if sensor_dict is None or not self._set_named(entry, dict(named())):
            return None
        width, height = _film_frame_size(sensor_dict)
        window = validate_window(window_px, width, height)
        self._cache.move_to_end(key)
        return entry.scene, self._sensor(sensor_dict, window), window

    def _sensor(self, sensor_dict: dict, window: tuple[int, int, int, int]) -> Any:
        """A loaded sensor for ``window``, reusing one of the same crop size when possible.

        Dr.Jit bakes the film's crop offset into the compiled kernel, so each new window position
        costs a kernel compilation (about 0.3 s), which would dominate the renders of the 24 small
        chart patches. For a ``perspective`` sensor a crop at another position is exactly the crop
        at the first position with the principal point shifted by the difference (in film-size
        fractions; an ideal pinhole's image plane just slides), and the principal point is a
        traversable, opaque parameter: one sensor per crop size, anchored at the frame origin, is
        kept and its principal point moved onto each window (:meth:`_anchored_sensor`). Checked to
        1e-7 against a fresh sensor (``tests/test_render_engine.py``).
        """
        mi = ensure_mitsuba(self.variant)
        sensor_dict = without_sampler_seed(sensor_dict)
        film = sensor_dict.get("film", {})
        movable = sensor_dict.get("type") == "perspective" and "crop_offset_x" in film and "crop_offset_y" in film
        if movable and self.reuse_sensors:
            return self._anchored_sensor(sensor_dict, window)
        try:
            return mi.load_dict(sensor_dict)
        except Exception as error:
            raise RenderError(f"scene: Mitsuba could not load the sensor: {error}") from error

    def sensor_for(self, sensor_dict: dict, window: tuple[int, int, int, int]) -> Any:
        """The loaded sensor this renderer uses for ``window`` (for callers that render themselves)."""
        return self._sensor(sensor_dict, tuple(int(v) for v in window))

    def _anchored_sensor(self, sensor_dict: dict, window: tuple[int, int, int, int]) -> Any:
        """The sensor of a crop at the frame origin, its principal point moved onto ``window``.

        Every window of a crop size is rendered by this one computation, the first as well as any
        later one, so a window's image does not depend on which window was rendered before: moving
        the principal point from another first window's crop gave values differing in the last
        float32 bit (measured) and one cache key two images.
        """
        mi = ensure_mitsuba(self.variant)
        film = sensor_dict["film"]
        base = dict(sensor_dict, film=dict(film, crop_offset_x=0, crop_offset_y=0))
        key = json.dumps(_canonical(base), sort_keys=True, default=repr)
        cached = self._sensors.get(key)
        if cached is None:
            try:
                sensor = mi.load_dict(base)
            except Exception as error:
                raise RenderError(f"scene: Mitsuba could not load the sensor: {error}") from error
            cached = (sensor, mi.traverse(sensor), 0, 0)
            self._sensors[key] = cached
            while len(self._sensors) > 16:
                self._sensors.popitem(last=False)
        sensor, params, _, _ = cached
        width, height = _film_frame_size(sensor_dict)
        params["principal_point_offset_x"] = float(sensor_dict.get("principal_point_offset_x", 0.0)) + window[0] / width
        params["principal_point_offset_y"] = float(sensor_dict.get("principal_point_offset_y", 0.0)) + window[1] / height
        params.update()
        self._sensors.move_to_end(key)
        return sensor

    def render_window(self, scene: SceneLike, window_px: Sequence[int] | None, spp: int, seed: int = 0,
                      max_depth: int = DEFAULT_MAX_DEPTH) -> NDArray[np.float32]:
        """Render one window; see :func:`render_window`."""
        mi = ensure_mitsuba(self.variant)
        mi_scene, sensor, (x0, y0, x1, y1) = self.prepare(scene, window_px, spp, seed, max_depth)
        start = time.perf_counter()
        image = _render_in_passes(mi, mi_scene, sensor, int(spp), int(seed), (x1 - x0) * (y1 - y0))
        self.stats.render_seconds += time.perf_counter() - start
        self.stats.renders += 1
        self.stats.samples += int(spp) * (x1 - x0) * (y1 - y0)
        image = image[..., :3]
        if image.shape != (y1 - y0, x1 - x0, 3):
            raise RenderError(
                f"window_px {window_px!r}: Mitsuba returned an image of shape {image.shape}; the "
                "scene's film does not crop to the window (does to_mitsuba honour window_px?)"
            )
        return np.ascontiguousarray(image)

    def render_pixels(self, scene: SceneLike, window_px: Sequence[int], pixels_xy: Any, spp: int, seed: int = 0,
                      max_depth: int = DEFAULT_MAX_DEPTH, chunk_samples: int = 1 << 22) -> NDArray[np.float64]:
        """Mean radiance of a list of pixels of a window, each at ``spp`` samples; see :func:`render_pixels`."""
        import drjit as dr

        mi = ensure_mitsuba(self.variant)
        pixels = np.asarray(pixels_xy, dtype=np.int64).reshape(-1, 2)
        check_sampling(spp, seed, max_depth)
        mi_scene, sensor, (x0, y0, x1, y1) = self.prepare(scene, window_px, spp, seed, max_depth)
        if len(pixels) and not (np.all((pixels[:, 0] >= x0) & (pixels[:, 0] < x1))
                                and np.all((pixels[:, 1] >= y0) & (pixels[:, 1] < y1))):
            raise InputError(f"pixels_xy: every pixel must lie in the window {(x0, y0, x1, y1)}")
        width, height = x1 - x0, y1 - y0
        integrator = mi_scene.integrator()
        means = np.zeros((len(pixels), 3))
        per_pass = max(1, int(chunk_samples) // int(spp))
        start_time = time.perf_counter()
        for index, start in enumerate(range(0, len(pixels), per_pass)):
            block = pixels[start:start + per_pass]
            count = len(block) * int(spp)
            sampler = sensor.sampler().clone()
            sampler.set_sample_count(int(spp))
            # one seed per pass, spread so that passes of one call and calls with neighbouring seeds
            # never share a random stream
            sampler.seed((int(seed) * 1_000_003 + index) % 2**32, count)
            lane = dr.arange(mi.UInt32, count) // int(spp)
            column = dr.gather(mi.Float, mi.Float(np.ascontiguousarray(block[:, 0] - x0, dtype=np.float32)), lane)
            row = dr.gather(mi.Float, mi.Float(np.ascontiguousarray(block[:, 1] - y0, dtype=np.float32)), lane)
            offset = sampler.next_2d()
            # the film position in [0, 1]^2 of the crop, as Mitsuba's own sample_rays computes it
            position = mi.Vector2f((column + offset.x) / width, (row + offset.y) / height)
            ray, weight = sensor.sample_ray_differential(time=sensor.shutter_open(), sample1=0.0, sample2=position,
                                                         sample3=mi.Point2f(0.5, 0.5))
            spectrum, _, _ = integrator.sample(mi_scene, sampler, ray, None, mi.Bool(True))
            value = spectrum * weight
            samples = np.stack([np.asarray(value.x), np.asarray(value.y), np.asarray(value.z)], axis=1)
            means[start:start + len(block)] = samples.astype(np.float64).reshape(len(block), int(spp), 3).mean(axis=1)
        self.stats.render_seconds += time.perf_counter() - start_time
        self.stats.renders += 1
        self.stats.samples += int(spp) * len(pixels)
        return means


#: Most samples (spp x pixels) given to one ``mi.render`` call. Mitsuba runs a render as one
#: wavefront of 32-bit sample indices and splits one above 2**32 samples itself, and that crashed
#: the process (exit 139) at 2.4e9 samples (a chart window at 29,867 spp) and at
#: ``render --spp 2000000``; 2**28 keeps every wavefront 16 times below that limit, at the cost of
#: one more ``mi.render`` call per 2.7e8 samples (a few minutes of CPU each).
MAX_SAMPLES_PER_PASS = 2**28
#: Largest spp of one render, a sanity bound: 256 times CHART_MAX_SPP (65,536), the most any
#: measurement here asks for. A 70 x 40 px window at 2**24 spp is already 4.7e10 samples (hours on
#: a CPU), so more is a typing mistake.
MAX_SPP = 2**24


def pass_plan(spp: int, pixels: int, max_samples: int = MAX_SAMPLES_PER_PASS) -> list[int]:
    """The spp of each pass of a render of ``spp`` samples per pixel over ``pixels`` pixels.

    One pass when ``spp * pixels`` fits in ``max_samples``; otherwise equal passes (the first ones
    one sample larger), each below the limit.

    Examples
    --------
    >>> pass_plan(16, 2800)
    [16]
    >>> pass_plan(29867, 81624)
    [2987, 2987, 2987, 2987, 2987, 2987, 2987, 2986, 2986, 2986]
    """
    if int(spp) > MAX_SPP:
        raise InputError(f"spp: {spp} samples per pixel is above the limit of {MAX_SPP} (2**24) for one render")
    per_pass = max(1, int(max_samples) // max(1, int(pixels)))
    if int(spp) * int(pixels) <= max_samples or per_pass >= spp:
        return [int(spp)]
    count = -(-int(spp) // per_pass)
    base, extra = divmod(int(spp), count)
    return [base + 1] * extra + [base] * (count - extra)


def pass_seed(seed: int, index: int) -> int:
    """Sampler seed of pass ``index`` of a render with ``seed``: the seed itself for the first pass.

    Later passes step by a large odd constant (the golden-ratio increment), so their samples are
    independent of the first pass and of the small seeds of other measurements.

    Examples
    --------
    >>> pass_seed(7, 0), pass_seed(7, 1)
    (7, 2654435768)
    """
    return (int(seed) + int(index) * 2654435761) % 2**32


def _render_in_passes(mi: Any, mi_scene: Any, sensor: Any, spp: int, seed: int, pixels: int) -> NDArray[np.float32]:
    """``mi.render`` of ``spp`` samples per pixel in passes below :data:`MAX_SAMPLES_PER_PASS`.

    A render that fits in one pass is exactly ``mi.render(spp, seed)``; a larger one is the
    sample-weighted mean of passes with :func:`pass_seed` seeds (the same image every time).
    """
    plan = pass_plan(spp, pixels, MAX_SAMPLES_PER_PASS)
    if len(plan) == 1:
        return np.array(mi.render(mi_scene, sensor=sensor, spp=int(spp), seed=int(seed)), dtype=np.float32)
    total = None
    for index, count in enumerate(plan):
        image = np.array(mi.render(mi_scene, sensor=sensor, spp=int(count), seed=pass_seed(seed, index)),
                         dtype=np.float64)
        total = image * count if total is None else total + image * count
    return (total / float(sum(plan))).astype(np.float32)


_default: dict[str, Renderer] = {}


def default_renderer() -> Renderer:
    """The process-wide :class:`Renderer` used by :func:`render_window` and :func:`render_frame`."""
    if "renderer" not in _default:
        _default["renderer"] = Renderer()
    return _default["renderer"]


def _is_numeric(value: Any) -> bool:
    if isinstance(value, bool) or value is None:
        return False
    if isinstance(value, (int, float)):
        return True
    if isinstance(value, list):
        return bool(value) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    return False


def render_window(
    scene: SceneLike,
    window_px: Sequence[int] | None,
    spp: int,
    seed: int = 0,
    max_depth: int = DEFAULT_MAX_DEPTH,
    renderer: Renderer | None = None,
) -> NDArray[np.float32]:
    """Render the pixels of ``window_px`` of the full frame of ``scene``, in linear ACEScg.

    Parameters
    ----------
    scene
        A :class:`grasspixel.scene.SceneDescription` (or anything with ``to_mitsuba`` and
        ``describe``, see :class:`SceneLike`).
    window_px
        ``(x0, y0, x1, y1)``, half-open, full-frame pixels (x = column, y = row); None renders
        the full frame.
    spp
        Samples per pixel.
    seed
        Seed of the sampler; the same seed gives the same image, another seed an independent one.
    max_depth
        Longest light path (``-1``: unlimited).
    renderer
        The :class:`Renderer` whose scene cache is used (default: the process-wide one).

    Returns
    -------
    numpy.ndarray
        float32, shape (y1 - y0, x1 - x0, 3), linear ACEScg (every input is ACEScg).

    Notes
    -----
    Calling again with the same geometry and other grass scattering colors updates the loaded
    scene through ``mi.traverse`` instead of loading it again (see the module docstring).
    """
    return (renderer or default_renderer()).render_window(scene, window_px, spp, seed, max_depth)


def render_frame(
    scene: SceneLike,
    spp: int,
    seed: int = 0,
    max_depth: int = DEFAULT_MAX_DEPTH,
    renderer: Renderer | None = None,
) -> NDArray[np.float32]:
    """Render the full 2470 x 1636 px frame (for previews); see :func:`render_window`."""
    return render_window(scene, None, spp, seed, max_depth, renderer)


def render_pixels(
    scene: SceneLike,
    window_px: Sequence[int],
    pixels_xy: Any,
    spp: int,
    seed: int = 0,
    max_depth: int = DEFAULT_MAX_DEPTH,
    renderer: Renderer | None = None,
) -> NDArray[np.float64]:
    """Mean linear ACEScg radiance of listed pixels of a window, each at ``spp`` samples.

    The adaptive measurement (:mod:`grasspixel.measure.measurement`) needs many more samples in a
    few pixels (those that see a lamp glint) than in the rest; a window render would trace them
    everywhere. Here Python drives Mitsuba's sensor and integrator over exactly the listed pixels:
    one wavefront of ``len(pixels) * spp`` lanes per pass (at most ``chunk_samples``), each lane a
    uniform position inside its pixel (the box filter's footprint), a ray from
    ``sensor.sample_ray_differential`` and a path from ``integrator.sample``; the samples are
    averaged per pixel. Same scene, sensor, integrator and Russian-roulette rule as
    :func:`render_window`, so a pixel's expected value is its value there (tested against a window
    render); the samples are independent of any ``mi.render`` call.

    Parameters
    ----------
    scene
        As for :func:`render_window`.
    window_px
        The window the pixels belong to (its sensor is used), full-frame px.
    pixels_xy
        (n, 2) full-frame pixel coordinates (column, row), each inside the window.
    spp, seed, max_depth
        Samples per listed pixel, seed, path depth.
    renderer
        The :class:`Renderer` (default: the process-wide one).

    Returns
    -------
    numpy.ndarray
        (n, 3) float64 per-pixel means.
    """
    return (renderer or default_renderer()).render_pixels(scene, window_px, pixels_xy, spp, seed, max_depth)

