"""Lazy package exports: a stage's ``__init__`` names its public API without importing it.

A package writes its re-exports as ordinary ``from grasspixel.stage.module import name`` lines
inside ``if TYPE_CHECKING:`` (so that type checkers and readers see them) and ends with::

    __getattr__, __dir__ = lazy_exports(__name__, __file__)

The first access to a name imports the one module that defines it (PEP 562). Why: the command
line builds every sub-command's parser, and those need only small registries (quality presets,
estimators, material models); importing a stage's whole API there would load colour-science,
SciPy and matplotlib and make ``grasspixel --help`` take seconds (issue 25). The import lines stay
the one place that says what a package exports: the map is read from them, not written twice.
"""

from __future__ import annotations

import ast
import importlib
import sys
from pathlib import Path
from typing import Any, Callable

__all__ = ["lazy_exports"]


def _type_checking_imports(source: str) -> dict[str, str]:
    """``name -> module`` of every ``from MODULE import name`` under ``if TYPE_CHECKING:``.

    Examples
    --------
    >>> _type_checking_imports("if TYPE_CHECKING:\\n    from a.b import c, d as e\\n")
    {'c': 'a.b', 'e': 'a.b'}
    """
    exports: dict[str, str] = {}
    for node in ast.parse(source).body:
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            for statement in node.body:
                if isinstance(statement, ast.ImportFrom) and statement.module and statement.level == 0:
                    for alias in statement.names:
                        exports[alias.asname or alias.name] = statement.module
    return exports


def lazy_exports(package: str, init_file: str) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for the package ``package`` whose ``__init__`` is ``init_file``."""
    exports = _type_checking_imports(Path(init_file).read_text(encoding="utf-8"))

    def __getattr__(name: str) -> Any:
        module_name = exports.get(name)
        if module_name is None:
            # A submodule not imported yet (``grasspixel.render.engine`` after ``import grasspixel.render``).
            try:
                return importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as error:
                if error.name != f"{package}.{name}":
                    raise
                raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(module_name), name)
        setattr(sys.modules[package], name, value)  # later lookups skip __getattr__
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(exports))

    return __getattr__, __dir__
