"""The N-bit linear control table of a grass pixel: Eq. 4 of the paper for every level of a gray scale.

A grass display driven with linear 8-bit colour control (issue 26; Tanaka et al.'s
ProgrammableGrass, IEEE Access 2024) needs, for every gray level ``g = 0 .. 2**bits - 1``, the
green-grass length that shows the colour lying the fraction ``g / (2**bits - 1)`` of the way from
``G0`` to ``Gmax`` in CIEDE2000. :func:`linear_control_lut` builds that table from a Lab series over
length (measured or simulated), the way :func:`grasspixel.mapping.color_scale_mapping` builds the
paper's five levels (Section 5.3.1, Eq. 4):

1. The targets are the references of the N-level mapping with ``N = 2**bits``
   (:func:`grasspixel.mapping.scale.solve_references`, the same code): ``G0`` is the Lab at the
   shortest length, ``Gmax`` the Lab at the longest, and ``Gg = G0 + t_g (Gmax - G0)`` on the straight
   Lab segment with ``dE00(G0, Gg) = g / (N-1) * dE00(G0, Gmax)``. The five references of the paper's
   mapping are the targets of levels 0, 63.75, 127.5, 191.25 and 255 of an 8-bit table; levels 64,
   128 and 192 lie 0.1, 0.2 and 0.3 % of ``dE00(G0, Gmax)`` beyond them.
2. The colour between the measured lengths is a monotone cubic (PCHIP, Fritsch and Carlson 1980) of
   length per L*, a*, b* channel (why: :data:`INTERPOLANT`), evaluated at candidate lengths: a dense
   grid of the measured range with the measured lengths on it, or the actuator's positions
   ``shortest + k * step_mm``.
3. The choice, as the mapping's: each level takes the candidate whose colour has the smallest dE00
   to its target; levels 0 and max take the shortest and the longest length (the mapping's levels
   0 and N-1). A control table must also be monotone (a gray ramp must not drive the grass back
   and forth), so the table is the non-decreasing sequence of candidate lengths with the smallest
   sum of squared dE00 to the targets (dynamic programming over levels and candidates; ties go to
   the shorter length). Where the curve is monotone this is each level's own best candidate; a
   level whose own best would break the order is *not reachable monotonically* and is listed.

"Monotone enough"
-----------------
A series is monotone enough for a control table when the distance of its colour from ``G0``,
``dE00(G0, Lab(L))`` at the given lengths, never falls more than the tolerance below the largest
distance at a shorter length: the colour never turns back towards ``G0`` by a difference a viewer
can see (the mapping's tolerance, 3.0 by default). Measurement noise turns a plateau back by far
less (0.1 to 1 dE00); a pixel whose colour really returns cannot be driven by a monotone table, and
:func:`linear_control_lut` refuses it with :class:`~grasspixel.errors.NotMonotoneError`. A series
whose two ends have the same colour has no scale and is refused the same way.

References
----------
Section 5.3.1 and Eq. (4) of the paper (Tanaka et al., ``docs/index.md``); issue 26 (8-bit linear
control, linearity R^2 of dE00 against level); F. N. Fritsch and R. E. Carlson, SIAM J. Numer. Anal.
17 (1980) 238-246 (monotone piecewise cubic interpolation).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color import delta_e00
from grasspixel.errors import InputError, NotMonotoneError
from grasspixel.validation import readonly_array
from grasspixel.mapping.scale import TOLERANCE_DE00, check_series, solve_references

__all__ = ["LinearControlLut", "linear_control_lut", "check_bits", "check_step", "candidate_lengths",
           "candidate_colours", "monotone_choice", "linearity_r_squared", "BITS_RANGE", "INTERPOLANT",
           "MIN_CANDIDATES", "CANDIDATES_PER_LEVEL", "MAX_STEP_POSITIONS"]

#: Allowed bits per level: 1 (two levels, the ends) to 10 (1024 levels, a 10-bit display). Above
#: 10 bits the table needs more than 100 MB and the steps are far below what a viewer sees.
BITS_RANGE = (1, 10)

#: How the colour between the measured lengths is interpolated. PCHIP (scipy's
#: ``PchipInterpolator``, per Lab channel, in length) because it (a) passes through every measured
#: Lab, so the mapping's choices keep their colours; (b) is monotone between two measurements and
#: never overshoots them, so the plateau and the knee of a grass curve (flat below ~5 mm, steep
#: towards the yellow tips) create no colour the pixel never showed and no false turn-back, as a
#: cubic spline would; (c) is local: a noisy length moves only its two neighbouring intervals; and
#: (d) is smooth (C1), unlike straight lines, so dE00 along the curve has no kinks at the grid. The
#: paper's 0.75 mm grid is coarser than 8 bits: 21 lengths for 256 levels.
INTERPOLANT = "pchip"

#: Fewest candidate lengths of the dense grid (4096 intervals: 3.7 micrometres over 0 ... 15 mm) ...
MIN_CANDIDATES = 4097
#: ... and at least this many intervals per level, so that the grid never decides which level a
#: length serves: at 8 bits on the shipped example tables a level is 0.04 to 0.09 dE00 from
#: the next, one interval of the grid moves the colour by 0.021 dE00 at most.
CANDIDATES_PER_LEVEL = 16
#: Most actuator positions ``step_mm`` may give: a step finer than range / 16384 (0.9 micrometres
#: over 15 mm) is finer than the dense grid even of a 10-bit table (leave ``step_mm`` out), and
#: costs 4 bytes per level and position.
MAX_STEP_POSITIONS = 16385

# Levels per block when dE00 to the targets is computed for many levels at once (bounds memory).
_BLOCK_LEVELS = 32



@dataclass(frozen=True, eq=False)
class LinearControlLut:
    """The result of :func:`linear_control_lut`: per level the length, its colour and its errors.

    Attributes
    ----------
    bits, levels
        Bits per level and the number of levels ``2**bits``; level ``g`` is row ``g`` of the arrays.
    tolerance
        The dE00 a viewer needs to tell two colours apart (the mapping's tolerance).
    step_mm
        The actuator's resolution the lengths are quantized to; None for the dense grid.
    measured_lengths_mm, measured_labs
        The series, sorted by length, shapes (n,) and (n, 3).
    lengths_mm
        The length of each level, non-decreasing, shape (levels,).
    target_labs
        The Lab each level should show (Eq. 4 on the segment ``G0 -> Gmax``), shape (levels, 3).
    predicted_labs
        The interpolated Lab at each level's length, shape (levels, 3).
    delta_e_target
        dE00 from the predicted to the target Lab, shape (levels,).
    delta_e_from_g0
        dE00 from ``G0`` to the predicted Lab, shape (levels,): linear in the level for a perfect table.
    delta_e_ends
        ``dE00(G0, Gmax)``.
    r_squared
        Linearity: R^2 of the least-squares line of ``delta_e_from_g0`` against the level
        (ProgrammableGrass reports R^2 > 0.9); 1.0 for two levels.
    max_delta_e, max_delta_e_level
        The largest ``delta_e_target`` and its (lowest) level.
    distinguishable_levels
        Levels a viewer can tell apart in a row: level 0, then each first level more than
        ``tolerance`` from the last one listed (dE00 of the predicted colours).
    unreachable_levels
        Levels whose own best candidate would make the table go back: the monotone table gives them
        a worse colour (by ``max_monotone_excess_de00`` at most).
    max_monotone_excess_de00
        The most that monotonicity costs one level, dE00 (0.0 when no level is unreachable).
    max_reversal_de00
        The most the series' ``dE00(G0, Lab(L))`` falls below its largest value at a shorter length
        (at the given lengths; at most ``tolerance``, else the series was refused).
    resolution_mm, resolution_de00
        The largest spacing of the candidate lengths, and the largest dE00 between the colours of
        two neighbouring candidates: the error the grid (or the actuator's step) alone can cause.
    segment_monotone, problems
        As in :class:`~grasspixel.mapping.ColorScaleMapping`: whether dE00 from ``G0`` grows along
        the segment, and the targets Eq. 4 cannot place (a segment through the neutral axis).
    """

    bits: int
    levels: int
    tolerance: float
    step_mm: float | None
    measured_lengths_mm: NDArray[np.float64]
    measured_labs: NDArray[np.float64]
    lengths_mm: NDArray[np.float64]
    target_labs: NDArray[np.float64]
    predicted_labs: NDArray[np.float64]
    delta_e_target: NDArray[np.float64]
    delta_e_from_g0: NDArray[np.float64]
    delta_e_ends: float
    r_squared: float
    max_delta_e: float
    max_delta_e_level: int
    distinguishable_levels: tuple[int, ...]
    unreachable_levels: tuple[int, ...]
    max_monotone_excess_de00: float
    max_reversal_de00: float
    resolution_mm: float
    resolution_de00: float
    segment_monotone: bool
    problems: tuple[str, ...]

    @property
    def distinguishable_steps(self) -> int:
        """How many steps of the gray scale a viewer can tell apart: ``len(distinguishable_levels)``."""
        return len(self.distinguishable_levels)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary: one entry of ``lut.json``'s ``luts`` without the viewpoint (the
        per-level columns are in ``lut.csv``); keys in ``docs/display.md``."""
        return {
            "bits": self.bits, "levels": self.levels, "tolerance": self.tolerance, "step_mm": self.step_mm,
            "interpolant": INTERPOLANT, "delta_e_ends": self.delta_e_ends, "r_squared": self.r_squared,
            "max_delta_e": self.max_delta_e, "max_delta_e_level": self.max_delta_e_level,
            "distinguishable_steps": self.distinguishable_steps,
            "distinguishable_levels": list(self.distinguishable_levels),
            "unreachable_levels": list(self.unreachable_levels),
            "max_monotone_excess_de00": self.max_monotone_excess_de00,
            "max_reversal_de00": self.max_reversal_de00, "resolution_mm": self.resolution_mm,
            "resolution_de00": self.resolution_de00, "segment_monotone": self.segment_monotone,
            "problems": list(self.problems), "lengths_mm": self.measured_lengths_mm.tolist(),
        }


def check_bits(bits: Any, name: str = "bits") -> int:
    """Bits per level, a whole number within :data:`BITS_RANGE`; :class:`InputError` naming ``name``.

    Examples
    --------
    >>> check_bits(8)
    8
    >>> check_bits(12, "--bits")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: --bits: 12 is not allowed; expected a whole number from 1 to 10 (2 to 1024 levels)
    """
    low, high = BITS_RANGE
    if isinstance(bits, bool) or not isinstance(bits, numbers.Integral) or not low <= bits <= high:
        raise InputError(f"{name}: {bits!r} is not allowed; expected a whole number from {low} to {high} "
                         f"({2 ** low} to {2 ** high} levels)")
    return int(bits)


def check_step(step_mm: Any, span_mm: float) -> float | None:
    """The actuator's step (mm) over a measured range of ``span_mm``, or None (the dense grid);
    :class:`InputError` naming ``step_mm`` for a step <= 0, longer than the range or finer than
    :data:`MAX_STEP_POSITIONS` allows.

    Examples
    --------
    >>> check_step(0.1, 15.0), check_step(None, 15.0)
    (0.1, None)
    """
    if step_mm is None:
        return None
    try:
        step = float(step_mm)
    except (TypeError, ValueError):
        raise InputError(f"step_mm: {step_mm!r} is not allowed; expected a number > 0 (mm)") from None
    if isinstance(step_mm, bool) or not math.isfinite(step) or step <= 0:
        raise InputError(f"step_mm: {step_mm!r} is not allowed; expected a number > 0 (mm)")
    if step > span_mm:
        raise InputError(f"step_mm: {step:g} is longer than the measured range ({span_mm:g} mm); "
                         "expected a step that gives the actuator at least two positions")
    if span_mm / step + 1 > MAX_STEP_POSITIONS:
        raise InputError(f"step_mm: {step:g} gives {math.floor(span_mm / step) + 1} positions over {span_mm:g} mm; "
                         f"at most {MAX_STEP_POSITIONS} allowed (leave it out for the dense grid)")
    return step


def _check_monotone(lengths: NDArray[np.float64], labs: NDArray[np.float64], tolerance: float) -> float:
    """The largest fall of ``dE00(G0, Lab(L))`` below its running maximum; :class:`NotMonotoneError`
    above ``tolerance`` or for ends of the same colour (the module docstring's "monotone enough")."""
    distance = delta_e00(labs[0], labs)
    if not distance[-1] > 0:
        raise NotMonotoneError(f"labs: the shortest ({lengths[0]:g} mm) and the longest length ({lengths[-1]:g} mm) "
                               "have the same colour (dE00 0); a control table needs ends of different colours")
    peak = np.maximum.accumulate(distance)
    fall = peak - distance
    j = int(np.argmax(fall))
    if fall[j] > tolerance:
        i = int(np.argmax(distance[:j + 1]))
        raise NotMonotoneError(
            f"labs: not monotone enough for a control table: dE00 from G0 falls from {distance[i]:.2f} at "
            f"{lengths[i]:g} mm to {distance[j]:.2f} at {lengths[j]:g} mm, by {fall[j]:.2f}; allowed: a fall of at "
            f"most the tolerance {tolerance:g} (a turn back a viewer cannot see)")
    return float(fall[j])


def candidate_lengths(lengths: NDArray[np.float64], levels: int, step_mm: float | None) -> NDArray[np.float64]:
    """The lengths a level may take (sorted ``lengths`` in, ascending out): the dense grid of the
    measured range with the measured lengths on it, or the actuator's positions ``shortest + k * step_mm``.

    Examples
    --------
    >>> candidate_lengths(np.array([0.0, 1.0, 2.0]), 4, 0.5).tolist()
    [0.0, 0.5, 1.0, 1.5, 2.0]
    >>> candidate_lengths(np.array([0.0, 7.5, 15.0]), 256, None).size
    4097
    """
    low, high = float(lengths[0]), float(lengths[-1])
    if step_mm is None:
        count = max(MIN_CANDIDATES, CANDIDATES_PER_LEVEL * (levels - 1) + 1)
        return np.union1d(np.linspace(low, high, count), lengths)
    steps = math.floor((high - low) / step_mm + 1e-9)
    positions = low + step_mm * np.arange(steps + 1)
    if abs(positions[-1] - high) <= 1e-9 * max(1.0, high):
        positions[-1] = high  # the longest length itself, not a rounding of it
    return np.round(positions, 12)  # 0.30000000000000004 is 0.3


def candidate_colours(lengths: NDArray[np.float64], labs: NDArray[np.float64],
                      candidates: NDArray[np.float64]) -> NDArray[np.float64]:
    """The Lab at each candidate length: the :data:`INTERPOLANT` of the sorted series, and at a
    measured length its measured Lab to the last bit (so the mapping's choices keep their colours).

    Examples
    --------
    >>> candidate_colours(np.array([0.0, 2.0, 4.0]), np.array([[60.0, 0, 40], [50, -10, 35], [40, -20, 30]]),
    ...                   np.array([2.0, 3.0]))[:, 0].tolist()
    [50.0, 45.0]
    """
    from scipy.interpolate import PchipInterpolator

    colours = PchipInterpolator(lengths, labs, axis=0)(candidates)
    on_grid = np.isin(candidates, lengths)
    colours[on_grid] = labs[np.searchsorted(lengths, candidates[on_grid])]
    return colours


def monotone_choice(colours: NDArray[np.float64], targets: NDArray[np.float64]
                    ) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """The non-decreasing candidate indices (level 0 at the first, the last level at the last)
    with the least sum of squared level errors, and each level's own smallest error.

    ``colours`` (count, 3) and ``targets`` (levels, 3) for one viewpoint; or stacked, (seats,
    count, 3) and (seats, levels, 3), for several that share one table: a level's error at a
    candidate is then the largest over the seats of the dE00 of the seat's colour there to the
    seat's target (a minimax per level, :mod:`grasspixel.mapping.audience`). One seat stacked gives
    the unstacked result exactly.

    Dynamic programming: ``cost_g(k) = error_g(k)**2 + min_{j <= k} cost_{g-1}(j)``;
    the running minimum keeps its first index, so ties go to the shorter length.
    """
    colours = colours if colours.ndim == 3 else colours[None]
    targets = targets if targets.ndim == 3 else targets[None]
    levels, count = targets.shape[1], colours.shape[1]
    block_levels = max(1, _BLOCK_LEVELS // colours.shape[0])  # memory of one block stays that of one seat
    back = np.zeros((levels, count), dtype=np.int32)
    own_best = np.zeros(levels)
    cost = np.full(count, np.inf)
    cost[0] = 0.0
    index = np.arange(count)
    for start in range(1, levels, block_levels):
        block = delta_e00(colours[:, None, :, :], targets[:, start:start + block_levels, None, :]).max(axis=0)
        for offset, distance in enumerate(block):
            running = np.minimum.accumulate(cost)
            fresh = np.concatenate(([True], running[1:] < running[:-1]))
            back[start + offset] = np.maximum.accumulate(np.where(fresh, index, 0))
            own_best[start + offset] = distance.min()
            cost = distance ** 2 + running
    chosen = np.empty(levels, dtype=np.intp)
    chosen[-1] = count - 1
    for g in range(levels - 1, 0, -1):
        chosen[g - 1] = back[g, chosen[g]]
    return chosen, own_best


def linearity_r_squared(values: NDArray[np.float64]) -> float:
    """R^2 of the least-squares line of ``values`` against their index (1.0 below three values or
    for constant values).

    Examples
    --------
    >>> linearity_r_squared(np.array([0.0, 1.0, 2.0, 3.0]))
    1.0
    """
    if values.size < 3:
        return 1.0
    x = np.arange(values.size, dtype=np.float64)
    slope, intercept = np.polyfit(x, values, 1)
    residual = float(np.sum((values - (slope * x + intercept)) ** 2))
    total = float(np.sum((values - values.mean()) ** 2))
    return 1.0 - residual / total if total > 0 else 1.0


def _distinguishable(colours: NDArray[np.float64], tolerance: float) -> tuple[int, ...]:
    """Level 0, then each first level more than ``tolerance`` (dE00) from the last one listed."""
    chain = [0]
    while True:
        later = delta_e00(colours[chain[-1]], colours[chain[-1] + 1:])
        beyond = np.flatnonzero(later > tolerance)
        if not beyond.size:
            return tuple(chain)
        chain.append(chain[-1] + 1 + int(beyond[0]))


def linear_control_lut(lengths_mm: ArrayLike, labs: ArrayLike, bits: int = 8, step_mm: float | None = None,
                       tolerance: float = TOLERANCE_DE00) -> LinearControlLut:
    """The control table of ``2**bits`` perceptually linear levels of a grass pixel (Eq. 4 per level).

    Parameters
    ----------
    lengths_mm
        Green-grass lengths in mm, shape (n,), n >= 3, distinct, any order.
    labs
        CIE L*a*b* at each length, shape (n, 3), in the order of ``lengths_mm``.
    bits
        Bits per level, 1 ... 10 (:data:`BITS_RANGE`): levels ``0 .. 2**bits - 1``.
    step_mm
        The actuator's resolution: lengths are ``shortest + k * step_mm`` (the top level takes the
        last position at or below the longest length). None: a dense grid (:data:`MIN_CANDIDATES`).
    tolerance
        dE00 a viewer needs to tell two colours apart (the mapping's tolerance, 3.0): sets the
        distinguishable steps and how far the series may turn back.

    Returns
    -------
    LinearControlLut

    Raises
    ------
    InputError
        A bad series (as :func:`~grasspixel.mapping.color_scale_mapping`), ``bits`` outside 1 ... 10,
        ``step_mm`` <= 0, longer than the range or finer than range / 16384, ``tolerance`` <= 0.
    NotMonotoneError
        The series is not monotone enough (module docstring) or its ends have the same colour.

    Examples
    --------
    A straight Lab line over 0 ... 15 mm: every level hits its target, the lengths are linear in
    dE00 and a viewer tells 8 steps apart at tolerance 3:

    >>> lut = linear_control_lut([0.0, 7.5, 15.0], [[60, 0, 40], [50, -10, 35], [40, -20, 30]], bits=8)
    >>> lut.levels, float(lut.lengths_mm[0]), float(lut.lengths_mm[-1]), round(lut.delta_e_ends, 2)
    (256, 0.0, 15.0, 25.09)
    >>> round(lut.r_squared, 6), lut.max_delta_e < 0.01, lut.distinguishable_steps, lut.unreachable_levels
    (1.0, True, 8, ())
    """
    bits = check_bits(bits)
    lengths, measured, levels, tolerance = check_series(lengths_mm, labs, 2 ** bits, tolerance)
    step = check_step(step_mm, float(lengths[-1] - lengths[0]))
    reversal = _check_monotone(lengths, measured, tolerance)
    targets, _, delta_e_ends, segment_monotone, problems = solve_references(measured[0], measured[-1], levels)

    candidates = candidate_lengths(lengths, levels, step)
    colours = candidate_colours(lengths, measured, candidates)
    chosen, own_best = monotone_choice(colours, targets)
    predicted = colours[chosen]
    error = delta_e00(predicted, targets)
    excess = error - own_best
    unreachable = np.flatnonzero(excess[1:-1] > 1e-12 * max(1.0, delta_e_ends)) + 1
    from_g0 = delta_e00(measured[0], predicted)
    worst = int(np.argmax(error))
    return LinearControlLut(
        bits=bits, levels=levels, tolerance=tolerance, step_mm=step, measured_lengths_mm=readonly_array(lengths),
        measured_labs=readonly_array(measured), lengths_mm=readonly_array(candidates[chosen]), target_labs=readonly_array(targets),
        predicted_labs=readonly_array(predicted), delta_e_target=readonly_array(error), delta_e_from_g0=readonly_array(from_g0),
        delta_e_ends=delta_e_ends, r_squared=linearity_r_squared(from_g0), max_delta_e=float(error[worst]),
        max_delta_e_level=worst, distinguishable_levels=_distinguishable(predicted, tolerance),
        unreachable_levels=tuple(int(g) for g in unreachable),
        max_monotone_excess_de00=float(excess[unreachable].max()) if unreachable.size else 0.0,
        max_reversal_de00=reversal, resolution_mm=float(np.diff(candidates).max()),
        resolution_de00=float(delta_e00(colours[1:], colours[:-1]).max()),
        segment_monotone=segment_monotone, problems=tuple(problems),
    )
