"""A content-hash cache of rendered windows, on disk (docs/architecture.md, "Where speed comes from").

A calibration asks for the same render again and again: the GA keeps its elite, a surrogate
method verifies at a point it already rendered, a second run of the same command repeats the first.
Every render is therefore keyed by a SHA-256 hash of *everything that determines it*:

- ``scene.describe()`` (geometry, camera, viewpoint, environment, materials, chart),
- the window ``(x0, y0, x1, y1)``, ``spp``, ``seed`` and ``max_depth``,
- the Mitsuba variant and the versions of Mitsuba and grasspixel,

so a key never names two different images, and a render with fixed seeds (common random numbers)
is looked up instead of traced.

Entries are ``.npz`` files (the float32 image, the key it was stored under and a SHA-256 of the
image bytes) in two-level folders (``ab/abcdef....npz``), written atomically (temporary name, then
rename: :func:`grasspixel.fileio.atomic_path`), so a crash never leaves half an entry. Loading
checks the key, the checksum, the shape and that every value is finite; an entry that fails is
counted as ``corrupt``, ignored and rendered again (and overwritten).

One key never names two images, and the cache checks it whenever it can: when an entry is
written over an existing one (a corrupt entry whose stored fingerprint is still readable, or an
entry another process wrote meanwhile), the per-channel mean stored with the image must match that
of the new render (to :data:`FINGERPRINT_RTOL`: the last bits of a pixel depend on the order of
Dr.Jit's parallel sums); with ``verify=True`` (or ``GRASSPIXEL_CACHE_VERIFY=1``) every hit is also
rendered again and compared. A mismatch is a :class:`CacheConflictError` (the same inputs rendered two images:
the renderer is not deterministic), counted as ``conflicts``.

The folder defaults to the platform's user cache folder: ``$XDG_CACHE_HOME/grasspixel/renders``
(``~/.cache/grasspixel/renders``) on Linux, ``~/Library/Caches/grasspixel/renders`` on macOS,
``%LOCALAPPDATA%\\grasspixel\\Cache\\renders`` on Windows; the environment variable
``GRASSPIXEL_CACHE_DIR`` or the ``directory`` argument overrides it.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
import zipfile
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import RenderError
from grasspixel.fileio import atomic_path

__all__ = [
    "CACHE_FORMAT_VERSION",
    "default_cache_dir",
    "render_key",
    "CacheStats",
    "RenderCost",
    "RenderCache",
    "CacheConflictError",
]

#: Bumped whenever the entry layout or the meaning of a key changes.
CACHE_FORMAT_VERSION = 3  # 2: the seed is given to mi.render only (without_sampler_seed)
# 3: scenes loaded without Mitsuba's mesh merging (load_scene_dict): a key names one image only


class CacheConflictError(RenderError):
    """One cache key was found to name two different images (the render is not deterministic)."""


def default_cache_dir(environ: dict[str, str] | None = None, platform: str | None = None) -> Path:
    """The folder of the render cache on this platform.

    Parameters
    ----------
    environ
        Environment to read (default ``os.environ``).
    platform
        ``sys.platform`` value to assume (for tests).

    Returns
    -------
    pathlib.Path
        ``GRASSPIXEL_CACHE_DIR`` when set, else the platform's user cache folder plus
        ``grasspixel/renders``.

    Examples
    --------
    >>> str(default_cache_dir({"XDG_CACHE_HOME": "/tmp/xdg"}, "linux"))
    '/tmp/xdg/grasspixel/renders'
    >>> str(default_cache_dir({"GRASSPIXEL_CACHE_DIR": "/data/c"}, "linux"))
    '/data/c'
    """
    env = os.environ if environ is None else environ
    system = sys.platform if platform is None else platform
    if env.get("GRASSPIXEL_CACHE_DIR"):
        return Path(env["GRASSPIXEL_CACHE_DIR"])
    home = Path(env.get("HOME") or Path.home())
    if system.startswith("win"):
        base = Path(env.get("LOCALAPPDATA") or home / "AppData" / "Local") / "grasspixel" / "Cache"
        return base / "renders"
    if system == "darwin":
        return home / "Library" / "Caches" / "grasspixel" / "renders"
    base = Path(env["XDG_CACHE_HOME"]) if env.get("XDG_CACHE_HOME") else home / ".cache"
    return base / "grasspixel" / "renders"


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value)
    if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
        return int(value)
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (str, bool)) or value is None:
        return value
    return repr(value)


def render_key(
    description: dict,
    window_px: Sequence[int] | None,
    spp: int,
    seed: int,
    max_depth: int,
    variant: str,
    versions: dict[str, str] | None = None,
) -> str:
    """SHA-256 (hex) of everything that determines a render.

    Parameters
    ----------
    description
        ``scene.describe()`` (JSON-able).
    window_px
        ``(x0, y0, x1, y1)`` or None (full frame).
    spp, seed, max_depth
        Sampling of the render.
    variant
        Mitsuba variant (``"llvm_ad_rgb"``, ...): variants differ in their noise.
    versions
        Versions of the software that renders (default: grasspixel and Mitsuba as installed).

    Returns
    -------
    str
        64 hex digits.

    Examples
    --------
    >>> a = render_key({"scene": 1}, (0, 0, 4, 4), 16, 0, 8, "scalar_rgb", {"grasspixel": "0"})
    >>> b = render_key({"scene": 1}, (0, 0, 4, 4), 16, 1, 8, "scalar_rgb", {"grasspixel": "0"})
    >>> len(a), a == b
    (64, False)
    """
    if versions is None:
        versions = _software_versions()
    payload = {
        "format": CACHE_FORMAT_VERSION,
        "scene": _jsonable(description),
        "window_px": None if window_px is None else [int(v) for v in window_px],
        "spp": int(spp),
        "seed": int(seed),
        "max_depth": int(max_depth),
        "variant": str(variant),
        "versions": _jsonable(versions),
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _software_versions() -> dict[str, str]:
    from grasspixel import __version__

    versions = {"grasspixel": __version__}
    try:
        from importlib.metadata import version

        versions["mitsuba"] = version("mitsuba")
        versions["drjit"] = version("drjit")
    except Exception:  # noqa: BLE001 - a missing distribution only weakens the key, never breaks it
        pass
    return versions


@dataclass
class CacheStats:
    """Counters of one :class:`RenderCache`."""

    hits: int = 0
    misses: int = 0
    corrupt: int = 0
    writes: int = 0
    verified: int = 0
    conflicts: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


@dataclass
class RenderCost:
    """What the renders of one kind (:func:`grasspixel.render.service.render_kind`) cost: their
    number, their samples (spp x pixels) and the seconds their ``render()`` took."""

    renders: int = 0
    samples: int = 0
    seconds: float = 0.0

    def add(self, samples: int, seconds: float) -> None:
        self.renders += 1
        self.samples += int(samples)
        self.seconds += float(seconds)


#: How close a re-render's fingerprint (per-channel mean) must be to the stored one. Dr.Jit adds a
#: pixel's samples with parallel atomic adds, so with 3 or more samples per pixel the order of the
#: float32 sums, and the last bits of a pixel, can change between two renders of the same inputs
#: (measured: chart patch means 1e-10 apart); a different image (a swapped lamp: 1.5 % in mean) is
#: far outside this.
FINGERPRINT_RTOL = 1e-5


def _fingerprint(image: NDArray[np.float32]) -> NDArray[np.float64]:
    """Per-channel mean of an image (float64): a digest that survives float32 summation order."""
    return np.asarray(image, dtype=np.float64).reshape(-1, image.shape[-1]).mean(axis=0)


def _checksum(image: NDArray[np.float32]) -> str:
    return hashlib.sha256(np.ascontiguousarray(image).tobytes()).hexdigest()


class RenderCache:
    """Rendered windows on disk, keyed by :func:`render_key`, with hit/miss counters.

    Parameters
    ----------
    directory
        Folder of the entries (default :func:`default_cache_dir`). Created when first written.
    enabled
        False turns the disk off (every lookup a miss, nothing written); the counters still count.
    memory_entries
        Number of recent images also kept in memory (no disk read for a repeated key).

    Examples
    --------
    >>> import tempfile
    >>> cache = RenderCache(tempfile.mkdtemp())
    >>> calls = []
    >>> def render():
    ...     calls.append(1)
    ...     return np.full((2, 3, 3), 0.5, dtype=np.float32)
    >>> key = "0" * 64
    >>> cache.get_or_render(key, render).shape, cache.get_or_render(key, render).shape
    ((2, 3, 3), (2, 3, 3))
    >>> len(calls), cache.stats.hits, cache.stats.misses
    (1, 1, 1)
    """

    def __init__(self, directory: str | os.PathLike | None = None, enabled: bool = True,
                 memory_entries: int = 64, verify: bool | None = None) -> None:
        self.directory = Path(directory) if directory is not None else default_cache_dir()
        self.enabled = bool(enabled)
        if verify is None:
            verify = os.environ.get("GRASSPIXEL_CACHE_VERIFY", "") not in ("", "0")
        self.verify = bool(verify)
        self.memory_entries = int(memory_entries)
        self.stats = CacheStats()
        #: Every key asked for through :meth:`get_or_render`, in order (a run's plan journal).
        self.keys_used: list[str] = []
        #: The kind and samples of every key asked for with them (the plan's count of the work).
        self.work: dict[str, tuple[str, int]] = {}
        #: What this cache's misses cost to render, by kind (the plan's measured rates).
        self.costs: dict[str, RenderCost] = {}
        #: Called once per key the first time it is asked for (a run's progress counts renders).
        self.on_new_key: Callable[[], None] | None = None
        self._seen: set[str] = set()
        self._memory: OrderedDict[str, NDArray[np.float32]] = OrderedDict()

    def has(self, key: str) -> bool:
        """Whether an entry for ``key`` is on disk (not checked for corruption)."""
        return self.enabled and self.path_for(key).is_file()

    def path_for(self, key: str) -> Path:
        """Where the entry of ``key`` lives."""
        return self.directory / key[:2] / f"{key}.npz"

    def _remember(self, key: str, image: NDArray[np.float32]) -> None:
        if self.memory_entries <= 0:
            return
        self._memory[key] = image
        self._memory.move_to_end(key)
        while len(self._memory) > self.memory_entries:
            self._memory.popitem(last=False)

    def load(self, key: str, shape: tuple[int, ...] | None = None) -> NDArray[np.float32] | None:
        """The cached image of ``key``, or None when absent or corrupt (corrupt ones are counted).

        Does not change the hit/miss counters (:meth:`get_or_render` does).
        """
        if key in self._memory:
            self._memory.move_to_end(key)
            return self._memory[key]
        if not self.enabled:
            return None
        path = self.path_for(key)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                image = np.array(data["image"], dtype=np.float32)
                stored_key = str(data["key"])
                checksum = str(data["checksum"])
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            self.stats.corrupt += 1
            return None
        ok = (
            stored_key == key
            and checksum == _checksum(image)
            and image.ndim == 3
            and image.shape[2] == 3
            and (shape is None or tuple(image.shape) == tuple(shape))
            and bool(np.all(np.isfinite(image)))
        )
        if not ok:
            self.stats.corrupt += 1
            return None
        image.setflags(write=False)
        self._remember(key, image)
        return image

    def store(self, key: str, image: NDArray[np.float32]) -> None:
        """Write ``image`` under ``key`` (atomically); kept in memory as well."""
        array = np.ascontiguousarray(image, dtype=np.float32)
        array.setflags(write=False)
        if self.enabled:
            self._check_same_as_stored(key, array)
        self._remember(key, array)
        if not self.enabled:
            return
        path = self.path_for(key)
        with atomic_path(path, suffix=".npz") as tmp:
            with open(tmp, "wb") as handle:
                np.savez(handle, image=array, key=np.array(key), checksum=np.array(_checksum(array)),
                         mean=_fingerprint(array))
        self.stats.writes += 1

    def get_or_render(self, key: str, render: Callable[[], NDArray[np.float32]],
                      shape: tuple[int, ...] | None = None, kind: str | None = None,
                      samples: int = 0) -> NDArray[np.float32]:
        """The cached image of ``key``, or ``render()`` stored under it (a miss).

        The returned array is read-only (it may be shared with later callers). ``kind`` and
        ``samples`` (spp x pixels) say what the render is, for :attr:`work` and :attr:`costs`: the
        time of a miss's ``render()`` is counted under its kind.
        """
        if key not in self._seen:
            self._seen.add(key)
            if self.on_new_key is not None:
                self.on_new_key()
        self.keys_used.append(key)
        if kind is not None:
            self.work[key] = (str(kind), int(samples))
        image = self.load(key, shape)
        if image is not None:
            self.stats.hits += 1
            if self.verify:
                self._check_digest(key, _fingerprint(image), np.ascontiguousarray(render(), dtype=np.float32))
            return image
        self.stats.misses += 1
        start = time.perf_counter()
        image = np.ascontiguousarray(render(), dtype=np.float32)
        if kind is not None:
            self.costs.setdefault(str(kind), RenderCost()).add(samples, time.perf_counter() - start)
        self.store(key, image)
        return self._memory.get(key, image)

    def stored_fingerprint(self, key: str, shape: tuple[int, ...] | None = None) -> NDArray[np.float64] | None:
        """The per-channel mean stored in the entry of ``key``, when it can vouch for an image.

        None when the entry is absent, unreadable or has no fingerprint (written before it was
        stored), or when it holds an intact image of a shape other than ``shape`` (an entry that
        cannot be a render of this request). Read even when the image bytes are damaged: the
        stored fingerprint still describes the image the entry held.
        """
        path = self.path_for(key)
        if not self.enabled or not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data["key"]) != key:
                    return None
                checksum = str(data["checksum"])
                mean = np.array(data["mean"], dtype=np.float64)
                try:
                    stored = np.array(data["image"], dtype=np.float32)
                except (OSError, ValueError, EOFError, zipfile.BadZipFile):
                    stored = None
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            return None
        if mean.ndim != 1 or not np.all(np.isfinite(mean)):
            return None
        intact = stored is not None and _checksum(stored) == checksum
        if intact and shape is not None and tuple(stored.shape) != tuple(shape):
            return None
        return mean

    def _check_same_as_stored(self, key: str, image: NDArray[np.float32]) -> None:
        stored = self.stored_fingerprint(key, image.shape)
        if stored is not None:
            self._check_digest(key, stored, image)

    def _check_digest(self, key: str, stored: NDArray[np.float64], image: NDArray[np.float32]) -> None:
        """Raise :class:`CacheConflictError` when ``image`` is not the image of fingerprint ``stored``."""
        self.stats.verified += 1
        new = _fingerprint(image)
        if new.shape != stored.shape or not np.allclose(new, stored, rtol=FINGERPRINT_RTOL, atol=1e-9):
            self.stats.conflicts += 1
            raise CacheConflictError(
                f"render cache {self.directory}: key {key[:12]}... names two images (stored mean "
                f"{np.round(stored, 6).tolist()}, rendered again {np.round(new, 6).tolist()}): the same scene, "
                "window, spp and seed rendered differently; the renderer is not deterministic here (please report it)"
            )
