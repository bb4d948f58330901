"""Colour-scale mapping of a grass pixel (Section 5.3.1 of the paper, Eq. 4), for N levels.

Given the Lab of the pixel at green-grass lengths from the minimum to the maximum, the mapping
finds which lengths show each of N perceptually even colour levels:

1. The references: ``G0`` is the Lab at the minimum length, ``G(N-1)`` the Lab at the maximum. For
   ``0 < n < N-1``, ``Gn = G0 + t_n (G(N-1) - G0)`` lies on the straight Lab segment between them
   and satisfies Eq. 4 generalised to N levels,
   ``dE00(G0, Gn) = n / (N-1) * dE00(G0, G(N-1))``.
2. The lists: level ``n`` (``0 < n < N-1``) lists every length whose Lab lies within the tolerance of
   ``Gn`` (``dE00 <= tolerance``, inclusive; 3.0 by default, the CGATS tolerance for commercial
   print); levels 0 and N-1 list the minimum and the maximum length only.
3. Feasibility: the mapping is impossible when the tolerance of one reference holds another
   (``dE00(Gi, Gn) <= tolerance`` for some ``i != n``) or when a level's list is empty. For five
   levels the first happens whenever ``dE00(G0, G4) < 12``, because ``dE00(G0, G1)`` is then below 3.
4. The choice: the length of each level whose Lab has the smallest dE00 to ``Gn`` (the paper's
   ``L_cg_n``); ties go to the shorter length.

Choices where the paper is silent
---------------------------------
- Eq. 4 is solved for ``t_n`` with a bracketed root finder (:func:`scipy.optimize.brentq`). dE00 along
  the segment from ``G0`` is monotone in practice (it is for every grass-like series), but CIEDE2000
  does not guarantee it; the profile is therefore sampled at 1025 points first and the root is taken
  in the first bracket where it reaches the target, i.e. ``Gn`` is the *first* point along the segment
  from ``G0`` that satisfies Eq. 4. :attr:`ColorScaleMapping.segment_monotone` says whether the
  sampled profile was monotone.
- CIEDE2000 is discontinuous where the hue difference reaches 180 degrees (Sharma et al. 2005). A
  point of the straight segment from ``G0`` has the hue opposite to ``G0``'s only beyond a crossing of
  the neutral axis, so this happens only for a segment through the neutral axis. Where dE00 jumps
  over the target, Eq. 4 has no solution; the reference is put at the jump and the mapping is
  reported impossible with that reason.
- The same length may be listed in two levels (tolerances that overlap without holding each other's
  reference); the paper does not forbid it and neither does this function.

References
----------
Section 5.3.1 and Eq. (4) of the paper (Tanaka et al., ``docs/index.md``) (five levels, tolerance 3.0 after CGATS
[Com14]); G. Sharma, W. Wu, E. N. Dalal, Color Res. Appl. 30 (2005) 21-30 (CIEDE2000 and its
discontinuity).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from grasspixel.color import delta_e00
from grasspixel.errors import InputError
from grasspixel.validation import readonly_array

__all__ = ["ColorScaleMapping", "color_scale_mapping", "check_series", "solve_references", "TOLERANCE_DE00",
           "PROFILE_SAMPLES", "MAX_LISTED_PROBLEMS"]

#: The tolerance of a level, dE00 (inclusive): 3.0, the CGATS tolerance for commercial print that the
#: paper uses (Section 5.3.1, [Com14]). The default of every mapping of this stage (the N-level
#: mapping, the N-bit control table of :mod:`grasspixel.mapping.lut`).
TOLERANCE_DE00 = 3.0

#: Points at which dE00 along the segment G0 -> G(N-1) is sampled to bracket the roots of Eq. 4.
PROFILE_SAMPLES = 1025

#: At most this many reasons of one kind (overlapping pairs, empty levels) are spelled out in
#: ``problems``; the rest are counted in one closing sentence (many levels can give thousands).
MAX_LISTED_PROBLEMS = 20

# Relative residual of Eq. 4 above which the root finder has landed on a discontinuity.
_RESIDUAL_LIMIT = 1e-9



@dataclass(frozen=True, eq=False)
class ColorScaleMapping:
    """The result of :func:`color_scale_mapping`.

    Attributes
    ----------
    lengths_mm
        The green-grass lengths, sorted, shape (n,).
    labs
        Lab per length, in the order of ``lengths_mm``, shape (n, 3).
    levels
        Number of levels N.
    tolerance
        The dE00 tolerance of a reference (inclusive).
    references
        The reference Lab ``G0 ... G(N-1)``, shape (N, 3).
    reference_t
        Position of each reference on the segment ``G0 -> G(N-1)`` (0 ... 1), shape (N,).
    delta_e
        dE00 from each length's Lab to each reference, shape (n, N).
    reference_delta_e
        dE00 between the references, shape (N, N).
    candidates
        Per level, the tuple of lengths in mm that show it (level 0: the minimum length only,
        level N-1: the maximum only).
    best_lengths
        Per level, the listed length with the smallest dE00 to its reference; None for an empty level.
    best_delta_e
        Per level, that smallest dE00; None for an empty level.
    delta_e_ends
        ``dE00(G0, G(N-1))``.
    segment_monotone
        Whether dE00 from ``G0`` grows monotonically along the segment (sampled).
    feasible
        True when no reference's tolerance holds another and no level is empty.
    problems
        Why the mapping is impossible, one human-readable sentence each (empty when feasible).
    """

    lengths_mm: NDArray[np.float64]
    labs: NDArray[np.float64]
    levels: int
    tolerance: float
    references: NDArray[np.float64]
    reference_t: NDArray[np.float64]
    delta_e: NDArray[np.float64]
    reference_delta_e: NDArray[np.float64]
    candidates: tuple[tuple[float, ...], ...]
    best_lengths: tuple[float | None, ...]
    best_delta_e: tuple[float | None, ...]
    delta_e_ends: float
    segment_monotone: bool
    feasible: bool
    problems: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary: the keys of ``mapping.json`` (without the viewpoint).

        Keys: ``levels``, ``tolerance``, ``feasible``, ``problems``, ``delta_e_ends``,
        ``segment_monotone``, ``lengths_mm`` and ``levels_detail``, a list of ``{level,
        reference_lab, lengths_mm, best_length_mm, best_delta_e}`` (None for an empty level).
        """
        return {
            "levels": self.levels,
            "tolerance": self.tolerance,
            "feasible": self.feasible,
            "problems": list(self.problems),
            "delta_e_ends": self.delta_e_ends,
            "segment_monotone": self.segment_monotone,
            "lengths_mm": self.lengths_mm.tolist(),
            "levels_detail": [
                {
                    "level": n,
                    "reference_lab": self.references[n].tolist(),
                    "lengths_mm": list(self.candidates[n]),
                    "best_length_mm": self.best_lengths[n],
                    "best_delta_e": self.best_delta_e[n],
                }
                for n in range(self.levels)
            ],
        }


def check_series(
    lengths_mm: ArrayLike, labs: ArrayLike, levels: int, tolerance: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], int, float]:
    """The checked series, sorted by length, with ``levels`` and ``tolerance``; :class:`InputError`
    naming the argument otherwise (the checks of :func:`color_scale_mapping`)."""
    if isinstance(levels, bool) or not isinstance(levels, numbers.Integral):
        raise InputError(f"levels: expected a whole number >= 2, got {levels!r}")
    if levels < 2:
        raise InputError(f"levels: {levels} is too few; allowed: a whole number >= 2")
    try:
        tolerance = float(tolerance)
    except (TypeError, ValueError):
        raise InputError(f"tolerance: expected a number > 0, got {tolerance!r}") from None
    if not math.isfinite(tolerance) or tolerance <= 0:
        raise InputError(f"tolerance: {tolerance!r} is not allowed; expected a finite dE00 > 0")
    lengths = np.asarray(lengths_mm, dtype=np.float64)
    labs_array = np.asarray(labs, dtype=np.float64)
    if lengths.ndim != 1:
        raise InputError(f"lengths_mm: expected a 1-D sequence of lengths, got shape {lengths.shape}")
    if labs_array.ndim != 2 or labs_array.shape[1] != 3:
        raise InputError(f"labs: expected shape (n, 3), got {labs_array.shape}")
    if labs_array.shape[0] != lengths.size:
        raise InputError(
            f"labs: {labs_array.shape[0]} Lab values for {lengths.size} lengths; expected one per length"
        )
    if lengths.size < 3:
        raise InputError(
            f"lengths_mm: {lengths.size} length(s) given; the mapping needs at least 3 "
            "(the two ends and one between)"
        )
    if not np.all(np.isfinite(lengths)):
        bad = lengths[~np.isfinite(lengths)][0]
        raise InputError(f"lengths_mm: {bad!r} is not allowed; every length must be a finite number")
    bad_rows = np.flatnonzero(~np.all(np.isfinite(labs_array), axis=1))
    if bad_rows.size:
        i = int(bad_rows[0])
        raise InputError(
            f"labs: the Lab at length {lengths[i]:g} mm is {labs_array[i].tolist()}; every value must be finite"
        )
    order = np.argsort(lengths, kind="stable")
    lengths, labs_array = lengths[order], labs_array[order]
    repeated = lengths[1:][np.diff(lengths) == 0]
    if repeated.size:
        raise InputError(f"lengths_mm: {repeated[0]:g} mm appears more than once; lengths must be distinct")
    return lengths, labs_array, int(levels), tolerance


def solve_references(
    g0: NDArray[np.float64], g_end: NDArray[np.float64], levels: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, bool, list[str]]:
    """Eq. 4 on the segment for N levels: the references ``G0 ... G(N-1)`` (N x 3), their positions t
    on the segment, dE00(G0, G(N-1)), whether dE00 along the segment is monotone (sampled), and one
    sentence per reference that Eq. 4 cannot place (see the module docstring)."""
    direction = g_end - g0
    delta_e_ends = float(delta_e00(g0, g_end))
    grid = np.linspace(0.0, 1.0, PROFILE_SAMPLES)
    profile = delta_e00(g0, g0 + grid[:, None] * direction)
    scale = max(1.0, delta_e_ends)
    monotone = bool(np.all(np.diff(profile) >= -_RESIDUAL_LIMIT * scale))
    positions = np.zeros(levels)
    positions[-1] = 1.0
    problems: list[str] = []

    def excess(t: float, target: float) -> float:
        return float(delta_e00(g0, g0 + t * direction)) - target

    for n in range(1, levels - 1):
        target = delta_e_ends * n / (levels - 1)
        # profile[-1] is dE00(G0, G(N-1)) >= target, so a first index at or above it exists.
        k = int(np.argmax(profile >= target))
        if k == 0:
            t = 0.0
        else:
            t = brentq(excess, grid[k - 1], grid[k], args=(target,), xtol=1e-15, rtol=4 * np.finfo(float).eps)
        positions[n] = t
        residual = excess(t, target)
        if abs(residual) > _RESIDUAL_LIMIT * scale:
            problems.append(
                f"Eq. 4 has no solution for G{n}: dE00 from G0 along the segment jumps past the target "
                f"{target:.3f} near t = {t:.6f} (missing it by {abs(residual):.3g}); CIEDE2000 is "
                "discontinuous where the hue difference reaches 180 degrees, as on a segment through "
                "the neutral axis"
            )
    references = g0 + positions[:, None] * direction
    references[-1] = g_end  # exactly the measured end, not g0 + (g_end - g0)
    return references, positions, delta_e_ends, monotone, problems


def _level_lists(lengths: NDArray[np.float64], delta_e: NDArray[np.float64], levels: int, tolerance: float
                 ) -> tuple[list[tuple[float, ...]], list[float | None], list[float | None], list[str]]:
    """Per level: the lengths within the tolerance of its reference, the best of them (the smallest
    dE00; a tie goes to the shorter length) and its dE00; one sentence per empty level. Levels 0 and
    N-1 are the shortest and the longest length (Section 5.3.1)."""
    candidates: list[tuple[float, ...]] = []
    best_lengths: list[float | None] = []
    best_delta_e: list[float | None] = []
    empty: list[str] = []
    for n in range(levels):
        if n == 0 or n == levels - 1:
            index = 0 if n == 0 else lengths.size - 1
            candidates.append((float(lengths[index]),))
            best_lengths.append(float(lengths[index]))
            best_delta_e.append(float(delta_e[index, n]))
            continue
        listed = np.flatnonzero(delta_e[:, n] <= tolerance)
        candidates.append(tuple(float(x) for x in lengths[listed]))
        if listed.size:
            best = int(listed[np.argmin(delta_e[listed, n])])  # argmin keeps the first: the shorter
            best_lengths.append(float(lengths[best]))
            best_delta_e.append(float(delta_e[best, n]))
        else:
            nearest = int(np.argmin(delta_e[:, n]))
            best_lengths.append(None)
            best_delta_e.append(None)
            empty.append(
                f"level {n} has no length within dE00 {tolerance:g} of G{n}; the nearest is "
                f"{lengths[nearest]:g} mm at dE00 {delta_e[nearest, n]:.2f}"
            )
    return candidates, best_lengths, best_delta_e, empty


def _overlap_problems(reference_delta_e: NDArray[np.float64], delta_e_ends: float, levels: int,
                      tolerance: float) -> list[str]:
    """One sentence per pair of references within the tolerance of each other (the mapping is then
    impossible), led by the reason when the ends are closer than (N-1) tolerances."""
    closest = np.minimum(reference_delta_e, reference_delta_e.T)
    pairs = np.argwhere(np.triu(closest <= tolerance, k=1))  # (i, n), i < n, in row-major order
    overlaps = [
        f"the tolerance of G{n} holds G{i}: dE00(G{i}, G{n}) = {closest[i, n]:.2f} <= {tolerance:g}"
        for i, n in pairs[:MAX_LISTED_PROBLEMS]
    ]
    if len(pairs) > MAX_LISTED_PROBLEMS:
        overlaps.append(f"... and {len(pairs) - MAX_LISTED_PROBLEMS} more pairs of references within the tolerance")
    if overlaps and delta_e_ends < (levels - 1) * tolerance:
        overlaps.insert(
            0,
            f"dE00(G0, G{levels - 1}) = {delta_e_ends:.2f} is below {levels - 1} x tolerance = "
            f"{(levels - 1) * tolerance:g}, so neighbouring references are closer than the tolerance",
        )
    return overlaps


def color_scale_mapping(
    lengths_mm: ArrayLike, labs: ArrayLike, levels: int = 5, tolerance: float = TOLERANCE_DE00
) -> ColorScaleMapping:
    """Map the green-grass lengths of a pixel onto N perceptually even colour levels.

    Parameters
    ----------
    lengths_mm
        Green-grass lengths in mm, shape (n,), n >= 3, distinct, in any order.
    labs
        CIE L*a*b* measured at each length, shape (n, 3), in the order of ``lengths_mm``.
    levels
        Number of levels N >= 2 (the paper uses 5).
    tolerance
        dE00 within which a length shows a reference's colour (inclusive; the paper uses 3.0).

    Returns
    -------
    ColorScaleMapping
        References, per-level lists of lengths, chosen lengths, feasibility and its reasons.

    Raises
    ------
    InputError
        Fewer than 3 lengths, repeated lengths, a NaN or infinite value, ``labs`` not of shape
        (n, 3), ``levels`` < 2 or ``tolerance`` <= 0.

    Notes
    -----
    The references solve Eq. 4 generalised to N levels,
    ``dE00(G0, Gn) = n / (N-1) * dE00(G0, G(N-1))``, on the straight Lab segment from ``G0`` (the
    minimum length) to ``G(N-1)`` (the maximum); see the module docstring for the choices the paper
    leaves open.

    References
    ----------
    Section 5.3.1 and Eq. (4) of the paper (Tanaka et al., ``docs/index.md``).

    Examples
    --------
    A pixel going from yellowish to green over five lengths. Its ends are 26.2 apart in dE00, so
    the three middle references lie 6.55, 13.1 and 19.7 from ``G0``, each within 3.0 of one length:

    >>> lengths = [0.0, 3.75, 7.5, 11.25, 15.0]
    >>> labs = [[62, 2, 46], [58, -4, 43], [53, -10, 40], [48, -17, 35], [44, -24, 30]]
    >>> m = color_scale_mapping(lengths, labs, levels=5, tolerance=3.0)
    >>> round(m.delta_e_ends, 2)
    26.21
    >>> m.feasible, m.candidates, m.best_lengths
    (True, ((0.0,), (3.75,), (7.5,), (11.25,), (15.0,)), (0.0, 3.75, 7.5, 11.25, 15.0))
    >>> [round(float(e), 2) for e in m.best_delta_e]
    [0.0, 0.97, 1.34, 0.8, 0.0]

    Nine levels are too many for five measured lengths:

    >>> color_scale_mapping(lengths, labs, levels=9).problems[0]
    'level 5 has no length within dE00 3 of G5; the nearest is 11.25 mm at dE00 3.19'
    """
    lengths, labs_array, levels, tolerance = check_series(lengths_mm, labs, levels, tolerance)
    g0, g_end = labs_array[0], labs_array[-1]
    references, positions, delta_e_ends, monotone, problems = solve_references(g0, g_end, levels)

    delta_e = delta_e00(labs_array[:, None, :], references[None, :, :])  # (n, N)
    reference_delta_e = delta_e00(references[:, None, :], references[None, :, :])  # (N, N)

    candidates, best_lengths, best_delta_e, empty = _level_lists(lengths, delta_e, levels, tolerance)
    overlaps = _overlap_problems(reference_delta_e, delta_e_ends, levels, tolerance)
    if len(empty) > MAX_LISTED_PROBLEMS:
        empty = empty[:MAX_LISTED_PROBLEMS] + [f"... and {len(empty) - MAX_LISTED_PROBLEMS} more empty levels"]
    problems = overlaps + empty + problems

    return ColorScaleMapping(
        lengths_mm=readonly_array(lengths), labs=readonly_array(labs_array), levels=levels, tolerance=tolerance,
        references=readonly_array(references), reference_t=readonly_array(positions), delta_e=readonly_array(delta_e),
        reference_delta_e=readonly_array(reference_delta_e), candidates=tuple(candidates),
        best_lengths=tuple(best_lengths), best_delta_e=tuple(best_delta_e), delta_e_ends=delta_e_ends,
        segment_monotone=monotone, feasible=not problems, problems=tuple(problems),
    )
