"""Choosing and starting Mitsuba 3: variant selection and LLVM discovery.

Mitsuba 3 renders in RGB mode with every input in linear ACEScg, so its output is linear ACEScg
(docs/architecture.md, "Conventions"). Three RGB variants matter here, in order of speed:

1. ``cuda_ad_rgb`` when Dr.Jit can start its CUDA backend (an NVIDIA GPU and driver);
2. ``llvm_ad_rgb`` when an LLVM shared library of version 16 or newer is found: Dr.Jit compiles
   its kernels with it for the CPU's vector units and all cores. Versions 14 and 15 are never
   used: with Dr.Jit 1.x they crash. Version 19 is preferred (the tested one), then the newest.
   Dr.Jit reads the library path from ``DRJIT_LIBLLVM_PATH`` when it is first imported, so
   :func:`select_variant` sets that variable *before* Mitsuba is imported;
3. ``scalar_rgb`` otherwise, one sample at a time on one core (correct but slow), with a one-line
   warning naming what to install (``apt-get install libllvm19``).

The environment variable ``GRASSPIXEL_VARIANT`` overrides the choice (any installed ``*_rgb``
variant). The variant is set once per process by :func:`ensure_mitsuba`; Mitsuba objects made in
one variant cannot be used in another, so a later request for another variant is an error.
"""

from __future__ import annotations

import glob
import logging
import os
import re
import sys
import warnings
from pathlib import Path
from types import ModuleType
from typing import Iterable, Sequence

from grasspixel.errors import RenderError

__all__ = [
    "LLVM_SEARCH_PATTERNS",
    "MIN_LLVM_VERSION",
    "PREFERRED_LLVM_VERSION",
    "llvm_version_of",
    "find_llvm_library",
    "cuda_available",
    "select_variant",
    "ensure_mitsuba",
    "active_variant",
]

logger = logging.getLogger(__name__)

#: Oldest LLVM that Dr.Jit 1.x runs on without crashing (14 and 15 crash).
MIN_LLVM_VERSION = 16
#: The version tested with this project; chosen first when several are installed.
PREFERRED_LLVM_VERSION = 19

#: Glob patterns searched for ``libLLVM`` (relative to a root, "/" on a real system), in order.
LLVM_SEARCH_PATTERNS: tuple[str, ...] = (
    "usr/lib/x86_64-linux-gnu/libLLVM*.so*",
    "usr/lib/aarch64-linux-gnu/libLLVM*.so*",
    "usr/lib/llvm-*/lib/libLLVM*.so*",
    "usr/lib64/libLLVM*.so*",
    "usr/lib/libLLVM*.so*",
    "usr/local/lib/libLLVM*.so*",
    "usr/local/opt/llvm/lib/libLLVM*.dylib",
    "opt/homebrew/opt/llvm/lib/libLLVM*.dylib",
)

_RGB_VARIANTS = ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")
_INSTALL_HINT = "install LLVM >= 16 (for example `apt-get install libllvm19`) for the fast llvm_ad_rgb variant"

# libLLVM-19.so, libLLVM-14.0.6.so.1, libLLVM.so.19.1, libLLVM.so.19, libLLVM-17.dylib
_NAME_VERSION = re.compile(r"^libLLVM-(\d+)(?:[.\d]*)\.(?:so|dylib)")
_SUFFIX_VERSION = re.compile(r"^libLLVM\.(?:so|dylib)\.(\d+)")
_DIR_VERSION = re.compile(r"^llvm-(\d+)$")

_state: dict[str, object] = {"variant": None, "module": None}


def llvm_version_of(path: str | os.PathLike) -> int | None:
    """Major LLVM version of a library path, from its name or its ``llvm-N`` folder.

    Parameters
    ----------
    path
        Path of a ``libLLVM`` shared library (the link itself, not its target, is named).

    Returns
    -------
    int or None
        The major version, or None when neither the file name nor the folder tells it.

    Examples
    --------
    >>> llvm_version_of("/usr/lib/x86_64-linux-gnu/libLLVM-14.0.6.so.1")
    14
    >>> llvm_version_of("/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")
    19
    >>> llvm_version_of("/usr/lib/llvm-18/lib/libLLVM.so")
    18
    >>> llvm_version_of("/opt/lib/libLLVM.so") is None
    True
    """
    path = Path(path)
    name = path.name
    for pattern in (_NAME_VERSION, _SUFFIX_VERSION):
        match = pattern.match(name)
        if match:
            return int(match.group(1))
    for parent in path.parents:
        match = _DIR_VERSION.match(parent.name)
        if match:
            return int(match.group(1))
    return None


def _candidates(root: Path, patterns: Iterable[str]) -> list[Path]:
    found: list[Path] = []
    seen: set[str] = set()
    for pattern in patterns:
        for name in sorted(glob.glob(str(root / pattern))):
            if name not in seen and os.path.isfile(name):  # follows links: a dangling one is no use
                seen.add(name)
                found.append(Path(name))
    return found


def find_llvm_library(
    root: str | os.PathLike = "/",
    patterns: Sequence[str] = LLVM_SEARCH_PATTERNS,
    environ: dict[str, str] | None = None,
) -> Path | None:
    """Find an LLVM shared library that Dr.Jit can use (version >= 16, 19 preferred).

    A ``DRJIT_LIBLLVM_PATH`` already set is used when the file exists and is not known to be
    version 14 or 15 (a version that cannot be read from its name is trusted: the user chose it).
    Otherwise the usual system folders are searched (:data:`LLVM_SEARCH_PATTERNS` under ``root``)
    and, among versions >= 16, version 19 is chosen first, then the newest; versions that cannot
    be read from the name or folder are skipped, because an unversioned ``libLLVM.so`` is often a
    link to an old one.

    Parameters
    ----------
    root
        Root of the file system to search (a fake tree in tests).
    patterns
        Glob patterns relative to ``root``.
    environ
        Environment to read ``DRJIT_LIBLLVM_PATH`` from (default ``os.environ``).

    Returns
    -------
    pathlib.Path or None
        The library path, or None when nothing usable is installed.
    """
    env = os.environ if environ is None else environ
    preset = env.get("DRJIT_LIBLLVM_PATH")
    if preset:
        version = llvm_version_of(preset)
        if not os.path.isfile(preset):
            logger.warning("DRJIT_LIBLLVM_PATH=%s does not exist; searching for LLVM", preset)
        elif version is not None and version < MIN_LLVM_VERSION:
            logger.warning(
                "DRJIT_LIBLLVM_PATH=%s is LLVM %d, which crashes Dr.Jit (need >= %d); searching",
                preset, version, MIN_LLVM_VERSION,
            )
        else:
            return Path(preset)

    usable: list[tuple[int, Path]] = []
    for path in _candidates(Path(root), patterns):
        version = llvm_version_of(path)
        if version is not None and version >= MIN_LLVM_VERSION:
            usable.append((version, path))
    if not usable:
        return None
    # Version 19 first, then the newest; within a version the first found (pattern order).
    usable.sort(key=lambda item: (item[0] != PREFERRED_LLVM_VERSION, -item[0]))
    return usable[0][1]


def cuda_available() -> bool:
    """Whether Dr.Jit's CUDA backend starts (a usable NVIDIA GPU and driver).

    Imports Dr.Jit, so call it only after ``DRJIT_LIBLLVM_PATH`` is settled.
    """
    try:
        import drjit as dr

        return bool(dr.has_backend(dr.JitBackend.CUDA))
    except Exception:  # any failure to start CUDA means "no GPU" here
        return False


def _installed_variants() -> list[str]:
    import mitsuba as mi

    return list(mi.variants())


def select_variant(prefer: str | None = None, *, root: str | os.PathLike = "/") -> str:
    """Choose the fastest usable Mitsuba RGB variant and prepare the process for it.

    Order: the ``GRASSPIXEL_VARIANT`` environment variable, then ``prefer``, then
    ``cuda_ad_rgb`` (GPU), ``llvm_ad_rgb`` (LLVM >= 16 found; ``DRJIT_LIBLLVM_PATH`` is set to
    it), ``scalar_rgb`` (with a one-line warning saying what to install). Does not set the
    variant; :func:`ensure_mitsuba` does.

    Parameters
    ----------
    prefer
        A variant to use when it is usable (for example ``"scalar_rgb"`` to compare).
    root
        File-system root for the LLVM search (tests pass a fake tree).

    Returns
    -------
    str
        The variant name.

    Raises
    ------
    RenderError
        When ``GRASSPIXEL_VARIANT`` or ``prefer`` names something that is not an installed RGB
        variant, or names an LLVM variant while no usable LLVM is installed.
    """
    requested = os.environ.get("GRASSPIXEL_VARIANT") or prefer
    source = "GRASSPIXEL_VARIANT" if os.environ.get("GRASSPIXEL_VARIANT") else "prefer"

    # LLVM must be settled before drjit is imported (cuda_available and mi.variants import it).
    llvm = None
    if "drjit" not in sys.modules:
        llvm = find_llvm_library(root)
        if llvm is not None:
            os.environ["DRJIT_LIBLLVM_PATH"] = str(llvm)
    else:
        preset = os.environ.get("DRJIT_LIBLLVM_PATH")
        llvm = Path(preset) if preset else None

    if requested:
        installed = _installed_variants()
        if not requested.endswith("_rgb") or requested not in installed:
            allowed = ", ".join(v for v in installed if v.endswith("_rgb"))
            raise RenderError(
                f"{source}: variant {requested!r} is not an installed Mitsuba RGB variant; "
                f"allowed: {allowed}"
            )
        if requested.startswith("llvm") and llvm is None:
            raise RenderError(f"{source}: variant {requested!r} needs LLVM >= 16; {_INSTALL_HINT}")
        if requested.startswith("cuda") and not cuda_available():
            raise RenderError(f"{source}: variant {requested!r} needs a CUDA GPU, none is usable")
        return requested

    if cuda_available():
        return "cuda_ad_rgb"
    if llvm is not None:
        return "llvm_ad_rgb"
    warnings.warn(f"grasspixel renders with the slow scalar_rgb variant: {_INSTALL_HINT}", stacklevel=2)
    return "scalar_rgb"


def ensure_mitsuba(variant: str | None = None) -> ModuleType:
    """Import Mitsuba with the selected variant set (once per process) and return the module.

    Parameters
    ----------
    variant
        A variant to prefer on the first call (see :func:`select_variant`); on later calls it must
        be None or the variant already in use.

    Returns
    -------
    module
        The ``mitsuba`` module, variant set.

    Raises
    ------
    RenderError
        When another variant than the one already in use is asked for.
    """
    current = _state["variant"]
    if current is not None:
        if variant is not None and variant != current and not os.environ.get("GRASSPIXEL_VARIANT"):
            raise RenderError(
                f"variant: {variant!r} asked for, but this process already renders with "
                f"{current!r}; Mitsuba's variant is set once per process"
            )
        return _state["module"]  # type: ignore[return-value]
    chosen = select_variant(variant)
    import mitsuba as mi

    mi.set_variant(chosen)
    _state["variant"] = chosen
    _state["module"] = mi
    logger.info("Mitsuba %s, variant %s, DRJIT_LIBLLVM_PATH=%s", mi.__version__, chosen,
                os.environ.get("DRJIT_LIBLLVM_PATH"))
    return mi


def active_variant() -> str | None:
    """The variant this process renders with, or None before :func:`ensure_mitsuba`."""
    return None if _state["variant"] is None else str(_state["variant"])
