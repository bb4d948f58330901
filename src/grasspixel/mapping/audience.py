"""One setting for an audience: every seat's own control table, and one table shared by all seats.

A grass display in a room is seen from many seats at once, and each seat sees its own colours
(issue 26, item 3). :func:`audience_lut` takes one Lab series over length per seat (one sweep per
seat, at the same lengths) and gives

(a) per seat its own N-bit linear control table, :func:`grasspixel.mapping.linear_control_lut`
    itself, with its linearity R^2 and largest error;
(b) one **shared** table for all seats: each seat keeps its own Eq. 4 targets (the straight Lab
    segment from its own ``G0`` to its own ``Gmax``), and a level's error at a candidate length
    is the *worst seat's* dE00 to its target there (a minimax per level). The table is the
    non-decreasing sequence of candidate lengths with the least sum of squared worst-seat errors,
    the dynamic programme of the one-seat table (:func:`grasspixel.mapping.lut.monotone_choice`)
    over the same candidate grid (:func:`~grasspixel.mapping.lut.candidate_lengths`) and the same
    interpolant (:func:`~grasspixel.mapping.lut.candidate_colours`). Where the worst-seat error
    has its minimum in order, each level takes the length that minimizes its worst seat; levels 0
    and max take the shortest and the longest candidate. With one seat it is that seat's own table;
(c) per seat its errors and linearity when the shared table drives the display there.

References
----------
Issue 26 (one setting for an audience); Section 5.3.1 and Eq. (4) of the paper (Tanaka et al.,
``docs/index.md``); ``docs/display.md`` ("One setting for an audience").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color import delta_e00
from grasspixel.errors import InputError
from grasspixel.validation import readonly_array
from grasspixel.mapping.lut import (LinearControlLut, candidate_colours, candidate_lengths, linear_control_lut,
                                    linearity_r_squared, monotone_choice)
from grasspixel.mapping.scale import TOLERANCE_DE00

__all__ = ["SeatFit", "AudienceLut", "audience_lut"]



@dataclass(frozen=True, eq=False)
class SeatFit:
    """One seat: its own table, and how the shared table serves it.

    Attributes
    ----------
    own
        The seat's own :class:`~grasspixel.mapping.LinearControlLut` (its R^2, largest error, targets).
    shared_predicted_labs
        The Lab the seat sees at each level of the shared table, shape (levels, 3).
    shared_delta_e_target
        dE00 of that Lab to the seat's own target, shape (levels,).
    shared_delta_e_from_g0
        dE00 from the seat's ``G0`` to that Lab, shape (levels,).
    shared_r_squared
        Linearity of the shared table at this seat (R^2 of ``shared_delta_e_from_g0`` against level).
    shared_max_delta_e, shared_max_delta_e_level
        The largest ``shared_delta_e_target`` and its (lowest) level.
    """

    own: LinearControlLut
    shared_predicted_labs: NDArray[np.float64]
    shared_delta_e_target: NDArray[np.float64]
    shared_delta_e_from_g0: NDArray[np.float64]
    shared_r_squared: float
    shared_max_delta_e: float
    shared_max_delta_e_level: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (keys in ``docs/display.md``)."""
        return {"own_r_squared": self.own.r_squared, "own_max_delta_e": self.own.max_delta_e,
                "own_max_delta_e_level": self.own.max_delta_e_level, "delta_e_ends": self.own.delta_e_ends,
                "shared_r_squared": self.shared_r_squared, "shared_max_delta_e": self.shared_max_delta_e,
                "shared_max_delta_e_level": self.shared_max_delta_e_level}


@dataclass(frozen=True, eq=False)
class AudienceLut:
    """The result of :func:`audience_lut`.

    Attributes
    ----------
    bits, levels, tolerance, step_mm
        As in :class:`~grasspixel.mapping.LinearControlLut` (the same for every seat).
    lengths_mm
        The shared table: the length of each level, non-decreasing, shape (levels,).
    seats
        One :class:`SeatFit` per seat, in the order given.
    worst_delta_e, worst_seat
        Per level, the worst seat's dE00 to its target under the shared table, and that seat's index.
    max_delta_e, max_delta_e_level, max_delta_e_seat
        The largest ``worst_delta_e``, its (lowest) level and its seat.
    unreachable_levels, max_monotone_excess_de00
        Levels whose own minimax length would make the shared table go back, and the most that
        monotonicity costs one of them (dE00, the worst seat's).
    """

    bits: int
    levels: int
    tolerance: float
    step_mm: float | None
    lengths_mm: NDArray[np.float64]
    seats: tuple[SeatFit, ...]
    worst_delta_e: NDArray[np.float64]
    worst_seat: NDArray[np.intp]
    max_delta_e: float
    max_delta_e_level: int
    max_delta_e_seat: int
    unreachable_levels: tuple[int, ...]
    max_monotone_excess_de00: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary without the per-level columns (those are in ``shared_lut.csv``)."""
        return {"bits": self.bits, "levels": self.levels, "tolerance": self.tolerance, "step_mm": self.step_mm,
                "seats": len(self.seats), "max_delta_e": self.max_delta_e,
                "max_delta_e_level": self.max_delta_e_level, "max_delta_e_seat": self.max_delta_e_seat,
                "unreachable_levels": list(self.unreachable_levels),
                "max_monotone_excess_de00": self.max_monotone_excess_de00}


def _seat_fit(own: LinearControlLut, colours: NDArray[np.float64], chosen: NDArray[np.intp]) -> SeatFit:
    """How the shared table (``chosen`` candidates) serves one seat whose candidate colours are ``colours``."""
    predicted = colours[chosen]
    error = delta_e00(predicted, own.target_labs)
    from_g0 = delta_e00(own.measured_labs[0], predicted)
    worst = int(np.argmax(error))
    return SeatFit(own=own, shared_predicted_labs=readonly_array(predicted), shared_delta_e_target=readonly_array(error),
                   shared_delta_e_from_g0=readonly_array(from_g0), shared_r_squared=linearity_r_squared(from_g0),
                   shared_max_delta_e=float(error[worst]), shared_max_delta_e_level=worst)


def audience_lut(lengths_mm: ArrayLike, seat_labs: ArrayLike, bits: int = 8, step_mm: float | None = None,
                 tolerance: float = TOLERANCE_DE00) -> AudienceLut:
    """Every seat's own control table and one shared table minimizing the worst seat per level.

    Parameters
    ----------
    lengths_mm
        Green-grass lengths in mm, shape (n,), the same for every seat (one sweep per seat).
    seat_labs
        CIE L*a*b* of each seat at each length, shape (seats, n, 3), seats >= 1.
    bits, step_mm, tolerance
        As in :func:`~grasspixel.mapping.linear_control_lut`, for every seat and the shared table.

    Returns
    -------
    AudienceLut

    Raises
    ------
    InputError
        ``seat_labs`` not of shape (seats, n, 3), and every error of
        :func:`~grasspixel.mapping.linear_control_lut` for any seat (its message says which seat).
    NotMonotoneError
        A seat's series is not monotone enough for a control table.

    Examples
    --------
    Two seats on straight Lab lines, one a little lighter: each seat's own table is all but
    perfect, and so is the shared one, which ends at the longest length:

    >>> seat = np.array([[60.0, 0, 40], [50, -10, 35], [40, -20, 30]])
    >>> audience = audience_lut([0.0, 7.5, 15.0], [seat, seat + [2.0, 0, 0]], bits=4)
    >>> [s.own.max_delta_e < 0.01 for s in audience.seats], float(audience.lengths_mm[-1])
    ([True, True], 15.0)
    >>> round(audience.max_delta_e, 2), [round(s.shared_r_squared, 3) for s in audience.seats]
    (0.09, [1.0, 1.0])
    """
    labs = np.asarray(seat_labs, dtype=np.float64)
    if labs.ndim != 3 or labs.shape[0] < 1 or labs.shape[2] != 3:
        raise InputError(f"seat_labs: shape {labs.shape} is not allowed; expected (seats, lengths, 3) with at "
                         "least one seat")
    owns = []
    for index, seat in enumerate(labs):
        try:
            owns.append(linear_control_lut(lengths_mm, seat, bits, step_mm, tolerance))
        except InputError as error:
            raise type(error)(f"seat {index}: {error}") from None
    first = owns[0]
    candidates = candidate_lengths(first.measured_lengths_mm, first.levels, first.step_mm)
    colours = np.stack([candidate_colours(o.measured_lengths_mm, o.measured_labs, candidates) for o in owns])
    targets = np.stack([o.target_labs for o in owns])
    chosen, own_best = monotone_choice(colours, targets)
    seats = tuple(_seat_fit(o, c, chosen) for o, c in zip(owns, colours))
    errors = np.stack([s.shared_delta_e_target for s in seats])
    worst_delta_e, worst_seat = errors.max(axis=0), errors.argmax(axis=0)
    excess = worst_delta_e - own_best
    unreachable = np.flatnonzero(excess[1:-1] > 1e-12 * max(1.0, max(o.delta_e_ends for o in owns))) + 1
    level = int(np.argmax(worst_delta_e))
    return AudienceLut(
        bits=first.bits, levels=first.levels, tolerance=first.tolerance, step_mm=first.step_mm,
        lengths_mm=readonly_array(candidates[chosen]), seats=seats, worst_delta_e=readonly_array(worst_delta_e),
        worst_seat=readonly_array(worst_seat, np.intp), max_delta_e=float(worst_delta_e[level]), max_delta_e_level=level,
        max_delta_e_seat=int(worst_seat[level]), unreachable_levels=tuple(int(g) for g in unreachable),
        max_monotone_excess_de00=float(excess[unreachable].max()) if unreachable.size else 0.0)
