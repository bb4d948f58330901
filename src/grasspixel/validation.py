"""Checks of input values: one rule per quantity, shared by every command and file reader.

Every message names the key or option, the value and what is allowed, as one line. The rules of
the physical quantities (:data:`RULES`: distance, angle, green length, camera height, samples per
pixel, seed) and of a room's name are stated once here and applied by the command-line options, the
experiment file, the photo sessions and the table readers alike, so ``render --angle-deg 400`` is
refused exactly as ``viewpoints.angles_deg = [400]`` and a session's ``angle_deg = 400`` are (a
camera position is :class:`grasspixel.scene.camera.Viewpoint`, which checks its fields by these
rules, read from any input by :func:`grasspixel.scene.camera.read_viewpoint`); lengths given as a
range must land on STOP (:func:`lengths_from_range`); colour levels are limited by the number of
lengths (:func:`check_levels`).

TOML checks (:func:`number`, :func:`string`, ...) raise :class:`ConfigError`; the quantity rules
raise the error class they are given (:class:`InputError` for options by default).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from grasspixel.errors import ConfigError, InputError

__all__ = [
    "readonly_array",
    "fail",
    "check_keys",
    "number",
    "string",
    "Rule",
    "RULES",
    "check_quantity",
    "lengths_from_range",
    "read_lengths_mm",
    "check_levels",
    "LENGTH_RANGE_TOLERANCE_MM",
]


@dataclass(frozen=True)
class Rule:
    """The allowed values of one quantity.

    Attributes
    ----------
    quantity, unit
        Name and unit (for messages).
    low, high
        Bounds (None: unbounded); ``low_open`` excludes ``low`` itself.
    integer
        Whole numbers only.
    name
        A name, not a number: a non-empty string (``low`` and ``high`` unused).
    why
        Why the bounds are what they are (documentation).
    """

    quantity: str
    unit: str
    low: float | None
    high: float | None
    low_open: bool = False
    integer: bool = False
    name: bool = False
    why: str = ""

    def allowed(self) -> str:
        """What is allowed, in words.

        Examples
        --------
        >>> RULES["angle_deg"].allowed()
        'a number >= -360 and <= 360 (deg)'
        >>> RULES["spp"].allowed()  # integers written out, not as 1.67772e+07
        'an integer >= 1 and <= 16777216 (samples)'
        >>> RULES["room"].allowed()
        'a non-empty name (room)'
        """
        if self.name:
            return f"a non-empty name ({self.unit})"
        kind = "an integer" if self.integer else "a number"

        def shown(bound: float) -> str:
            return str(int(bound)) if self.integer else f"{bound:g}"

        bounds = []
        if self.low is not None:
            bounds.append(f"{'>' if self.low_open else '>='} {shown(self.low)}")
        if self.high is not None:
            bounds.append(f"<= {shown(self.high)}")
        return f"{kind} {' and '.join(bounds)} ({self.unit})" if bounds else f"{kind} ({self.unit})"

    def check(self, name: str, value: Any, error: type[Exception] = InputError) -> Any:
        """``value`` as a float (int for integer rules, the string itself for a name rule), or
        ``error`` naming ``name`` and the rule."""
        if self.name:
            if not isinstance(value, str) or not value.strip():
                raise error(f"{name}: {value!r} is not allowed; expected {self.allowed()}")
            return value
        ok = not isinstance(value, bool)
        try:
            number_value = float(value)
        except (TypeError, ValueError):
            ok = False
            number_value = math.nan
        ok = ok and math.isfinite(number_value)
        if ok and self.integer:
            ok = number_value == int(number_value)
        if ok and self.low is not None:
            ok = number_value > self.low if self.low_open else number_value >= self.low
        if ok and self.high is not None:
            ok = number_value <= self.high
        if not ok:
            raise error(f"{name}: {value!r} is not allowed; expected {self.allowed()}")
        return int(number_value) if self.integer else number_value


#: The one rule of each quantity. The bounds are sanity limits of the digital twin, not physics:
RULES: dict[str, Rule] = {
    "distance_m": Rule("distance", "m", 0.0, 100.0, low_open=True,
                       why="a camera in front of the pixel (> 0) and within a large hall (100 m)"),
    "angle_deg": Rule("azimuth angle", "deg", -360.0, 360.0,
                      why="one turn either way; a larger number is a typing mistake, not a view"),
    "length_mm": Rule("green grass length", "mm", 0.0, 15.0,
                      why="the paper's pixel: the green grass rises 0 to 15 mm above the foundation "
                          "(GrassPixelDesign.max_green_length_mm)"),
    "camera_height_m": Rule("camera height", "m", 0.0, 20.0, low_open=True,
                            why="above the floor, below the roof of a hall"),
    "pixel_top_height_m": Rule("pixel top height", "m", 0.0, 2.0,
                               why="the foundation top above the floor: 0.30 m with the 300 mm frame standing on "
                                   "the floor, about 1 m on a table; 2 m is above any table or stand of the "
                                   "paper's rooms"),
    "eye_height_m": Rule("eye height", "m", 0.5, 3.0,
                         why="a viewer's eyes above the floor: about 0.5 m sitting on the floor, 1.2 m on a chair, "
                             "1.7 m standing, up to 3 m standing on the top tier of a raked seating area"),
    "spp": Rule("samples per pixel", "samples", 1, 2**24, integer=True,
                why="at least one sample; 2**24 is the render stage's MAX_SPP"),
    "room": Rule("room", "room", None, None, name=True,
                 why="the lighting environment a viewpoint is in, by name: a room of "
                     "grasspixel.scene.lighting.ROOMS, an experiment's [[environments]] name or a photo "
                     "session's label of the room it photographed"),
    "seed": Rule("sampler seed", "integer", 0, 2**32 - 1, integer=True,
                 why="Mitsuba's seeds are 32-bit unsigned integers"),
}


def check_quantity(quantity: str, name: str, value: Any, error: type[Exception] = InputError,
                   high: float | None = None) -> Any:
    """Check ``value`` of option or key ``name`` against the rule of ``quantity``.

    ``high`` replaces the rule's upper bound where the input itself states a tighter one (a design
    whose maximum green length is not 15 mm).

    Examples
    --------
    >>> check_quantity("angle_deg", "--angle-deg", 30)
    30.0
    >>> check_quantity("angle_deg", "--angle-deg", 400)
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: --angle-deg: 400 is not allowed; expected a number >= -360 and <= 360 (deg)
    """
    rule = RULES[quantity]
    if high is not None:
        rule = Rule(rule.quantity, rule.unit, rule.low, high, rule.low_open, rule.integer, rule.name, rule.why)
    return rule.check(name, value, error)


#: How far the last length of START:STOP:STEP may miss STOP and still count as STOP (rounding).
LENGTH_RANGE_TOLERANCE_MM = 1e-6


def lengths_from_range(start: float, stop: float, step: float, name: str,
                       error: type[Exception] = InputError) -> tuple[float, ...]:
    """The lengths START, START + STEP, ..., STOP; STEP must divide STOP - START.

    A range whose last step would stop short of STOP (``0:15:0.7`` ends at 14.7) is an error, not a
    silent truncation: the user asked for STOP.

    Examples
    --------
    >>> lengths_from_range(0, 15, 0.75, "--lengths-mm")[-1], len(lengths_from_range(0, 15, 0.75, "--lengths-mm"))
    (15.0, 21)
    >>> lengths_from_range(0, 15, 0.7, "--lengths-mm")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: --lengths-mm: step 0.7 does not divide 15 - 0 = 15 mm (the last length would be 14.7, not 15); expected a step such as 0.75 or 0.5
    """
    if not (math.isfinite(step) and step > 0):
        raise error(f"{name}: step {step!r} is not allowed; expected a number > 0 (mm)")
    if not stop >= start:
        raise error(f"{name}: stop {stop:g} is below start {start:g}; expected START <= STOP")
    count = (stop - start) / step
    if count > 10000:
        raise error(f"{name}: {start:g}:{stop:g}:{step:g} gives {math.floor(count) + 1} lengths; at most 10001 allowed")
    steps = round(count)
    if abs(start + steps * step - stop) > LENGTH_RANGE_TOLERANCE_MM:
        last = start + math.floor(count + 1e-9) * step
        span = stop - start
        suggestions = [s for s in (0.75, 0.5, 1.5, 1.0, 0.25) if abs(span / s - round(span / s)) < 1e-9] or [span]
        raise error(
            f"{name}: step {step:g} does not divide {stop:g} - {start:g} = {span:g} mm (the last length would be "
            f"{round(last, 6):g}, not {stop:g}); expected a step such as "
            + " or ".join(f"{s:g}" for s in suggestions[:2])
        )
    return tuple(round(start + i * step, 6) for i in range(int(steps) + 1))


_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"


def _range_lengths(value: Any, name: str, error: type[Exception]) -> tuple[float, ...] | None:
    """The lengths of a range (``"START:STOP:STEP"`` or a ``{start, stop, step}`` table), else None."""
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - {"start", "stop", "step"})
        missing = [k for k in ("start", "stop", "step") if k not in value]
        if unknown or missing:
            raise error(f"{name}: {dict(value)!r} is not a range; expected {{ start, stop, step }} in mm")
        bounds = []
        for key in ("start", "stop", "step"):
            item = value[key]
            if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
                raise error(f"{name}.{key}: {item!r} is not allowed; expected a finite number (mm)")
            bounds.append(float(item))
        return lengths_from_range(*bounds, name, error)
    if isinstance(value, str):
        match = re.fullmatch(rf"\s*({_NUMBER})\s*:\s*({_NUMBER})\s*:\s*({_NUMBER})\s*", value)
        if match:
            return lengths_from_range(*(float(v) for v in match.groups()), name, error)
    return None


def read_lengths_mm(value: Any, name: str, error: type[Exception] = InputError,
                    max_length_mm: float | None = None) -> tuple[float, ...]:
    """Green-grass lengths (mm) as any input gives them: the one reader of lengths.

    The command line (``--lengths-mm 0:15:0.75`` or ``0,7.5,15``), an experiment's ranges and a photo
    session's ``lengths_mm`` (a list or ``{ start, stop, step }``) all come here, so one rule holds
    everywhere: a range's STEP divides STOP - START (:func:`lengths_from_range`: ``0:15:0.7`` is an
    error, it would end at 14.7), every length obeys the ``length_mm`` rule of :data:`RULES` (at most
    ``max_length_mm`` when the design says so), no length is given twice. Returned sorted.

    Examples
    --------
    >>> read_lengths_mm("0:15:0.75", "--lengths-mm")[-1], read_lengths_mm({"start": 0, "stop": 1.5, "step": 0.75}, "x")
    (15.0, (0.0, 0.75, 1.5))
    >>> read_lengths_mm("15, 0, 7.5", "--lengths-mm")
    (0.0, 7.5, 15.0)
    >>> read_lengths_mm([0, 99], "lengths_mm")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: lengths_mm: 99 is not allowed; expected a number >= 0 and <= 15 (mm)
    """
    values = _range_lengths(value, name, error)
    if values is None:
        if isinstance(value, str):
            if not re.fullmatch(rf"\s*{_NUMBER}(?:\s*,\s*{_NUMBER})*\s*", value):
                raise error(f"{name}: {value!r} is not START:STOP:STEP (for example 0:15:0.75) or a comma "
                            "list of lengths in mm")
            values = tuple(float(v) for v in value.split(","))
        elif isinstance(value, (list, tuple)) and value:
            values = tuple(value)
        else:
            raise error(f"{name}: {value!r} is not allowed; expected a non-empty list of lengths in mm or a range")
    lengths = [check_quantity("length_mm", name, v, error, high=max_length_mm) for v in values]
    twice = sorted({v for v in lengths if lengths.count(v) > 1})
    if twice:
        raise error(f"{name}: {', '.join(f'{v:g}' for v in twice)} mm given more than once; expected each length once")
    return tuple(sorted(lengths))


def check_levels(levels: Any, length_count: int, name: str = "--levels",
                 error: type[Exception] = InputError, where: str = "") -> int:
    """Colour levels N: a whole number from 2 to the number of lengths.

    Each level lists the lengths that show it and every level needs a length of its own to be
    shown at all, so more levels than lengths can never be a mapping (and cost memory: ``map
    --levels 10000`` took 6.4 GB).

    Examples
    --------
    >>> check_levels(5, 21)
    5
    >>> check_levels(10000, 11, where=" of (iso3664, 1 m, 0 deg)")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: --levels: 10000 is not allowed; expected a whole number from 2 to 11, the number of lengths of (iso3664, 1 m, 0 deg)
    """
    if isinstance(levels, bool) or not isinstance(levels, int) or not 2 <= levels <= max(2, int(length_count)):
        raise error(f"{name}: {levels!r} is not allowed; expected a whole number from 2 to {int(length_count)}, "
                    f"the number of lengths{where}")
    return int(levels)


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


def readonly_array(array: Any, dtype: Any = None) -> Any:
    """A read-only copy of ``array`` as a numpy array of ``dtype`` (default float64): the arrays of a
    result or a table cannot be changed behind the object that validated them.

    Examples
    --------
    >>> values = readonly_array([1, 2])
    >>> values.dtype.name, values.flags.writeable
    ('float64', False)
    """
    import numpy as np  # here, not at the top: the command line's parser imports this module

    copy = np.array(array, dtype=np.float64 if dtype is None else dtype, copy=True)
    copy.setflags(write=False)
    return copy
