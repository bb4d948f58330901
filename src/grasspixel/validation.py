"""Checks of values read from TOML files (experiment files, photo sessions).

Every message names the key, the value and what is allowed, as one :class:`ConfigError` line.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from grasspixel.errors import ConfigError

__all__ = ["fail", "check_keys", "number", "string"]


def fail(key: str, value: Any, allowed: str) -> ConfigError:
    """The error for ``key = value`` when ``allowed`` was expected.

    Examples
    --------
    >>> str(fail("mapping.levels", 1, "an integer >= 2"))
    'mapping.levels: 1 is not allowed; expected an integer >= 2'
    """
    return ConfigError(f"{key}: {value!r} is not allowed; expected {allowed}")


def check_keys(key: str, table: Any, allowed: Mapping[str, str] | Sequence[str]) -> dict[str, Any]:
    """``table`` itself, after checking it is a table whose keys are all in ``allowed``."""
    if not isinstance(table, dict):
        raise fail(key, table, "a table")
    for name in table:
        if name not in allowed:
            raise ConfigError(f"{key}.{name}: unknown key; allowed keys in [{key}]: " + ", ".join(allowed))
    return table


def number(key: str, value: Any, low: float | None = None, high: float | None = None,
           low_open: bool = False) -> float:
    """A finite number within [low, high] (``low_open``: strictly above ``low``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise fail(key, value, "a finite number")
    lo_ok = low is None or (value > low if low_open else value >= low)
    hi_ok = high is None or value <= high
    if not (lo_ok and hi_ok):
        bounds = [f"{'>' if low_open else '>='} {low:g}"] if low is not None else []
        bounds += [f"<= {high:g}"] if high is not None else []
        raise fail(key, value, "a number " + " and ".join(bounds))
    return float(value)


def string(key: str, value: Any, choices: Sequence[str] | None = None) -> str:
    """A non-empty string, one of ``choices`` when given."""
    if not isinstance(value, str) or not value.strip():
        raise fail(key, value, "a non-empty string")
    if choices is not None and value not in choices:
        raise fail(key, value, "one of " + ", ".join(repr(c) for c in choices))
    return value
