"""Comparing CG with real measurements (Section 5.2, Table 3, and Section 5.3.2 of the paper).

- :func:`compare_series`: dE00 between the CG and the real Lab at each green-grass length, with its
  mean and maximum over the lengths (one cell pair of Table 3).
- :func:`compare_mappings`: for each level of the colour scale, whether the length the CG mapping
  chooses (``L_cg_n``) is in the real mapping's list for that level, and the dE00 between the real
  Lab at that length and the real reference ``Gn`` (the paper reports 3.45 for the one miss, at
  (2.0 m, 0 deg) in the classroom).

References
----------
Sections 5.2 and 5.3.2, Tables 3 and 4 of the paper (Tanaka et al., ``docs/index.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color import delta_e00
from grasspixel.errors import InputError
from grasspixel.validation import readonly_array
from grasspixel.mapping.scale import ColorScaleMapping

__all__ = [
    "SeriesComparison",
    "LevelComparison",
    "MappingComparison",
    "compare_series",
    "compare_mappings",
    "LENGTH_MATCH_MM",
]

#: Two lengths closer than this (mm) are the same length (absorbs decimal spelling in files).
LENGTH_MATCH_MM = 1e-9



def _labs(values: ArrayLike, name: str) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3 or array.shape[0] == 0:
        raise InputError(f"{name}: expected Lab values of shape (n, 3), n >= 1, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name}: every Lab value must be finite (found NaN or inf)")
    return array


def _lengths(values: ArrayLike, n: int, name: str = "lengths_mm") -> NDArray[np.float64]:
    lengths = np.asarray(values, dtype=np.float64)
    if lengths.shape != (n,):
        raise InputError(f"{name}: expected {n} lengths (one per Lab value), got shape {lengths.shape}")
    if not np.all(np.isfinite(lengths)):
        raise InputError(f"{name}: every length must be finite (found NaN or inf)")
    ordered = np.sort(lengths)
    if np.any(np.diff(ordered) <= LENGTH_MATCH_MM):
        raise InputError(f"{name}: lengths must be distinct, got {lengths.tolist()}")
    return lengths


@dataclass(frozen=True, eq=False)
class SeriesComparison:
    """CG against real Lab per length (Table 3).

    Attributes
    ----------
    delta_e
        dE00(CG, real) per length, shape (n,), sorted by length when lengths were given.
    lengths_mm
        The lengths, sorted, or None when none were given.
    mean_delta_e, max_delta_e
        Mean and maximum of ``delta_e``.
    max_length_mm
        The length with the maximum dE00 (None without lengths).
    """

    delta_e: NDArray[np.float64]
    lengths_mm: NDArray[np.float64] | None
    mean_delta_e: float
    max_delta_e: float
    max_length_mm: float | None

    def to_dict(self) -> dict[str, Any]:
        """Keys: ``lengths_mm``, ``delta_e``, ``mean_delta_e``, ``max_delta_e``, ``max_length_mm``."""
        return {
            "lengths_mm": None if self.lengths_mm is None else self.lengths_mm.tolist(),
            "delta_e": self.delta_e.tolist(),
            "mean_delta_e": self.mean_delta_e,
            "max_delta_e": self.max_delta_e,
            "max_length_mm": self.max_length_mm,
        }


def compare_series(
    cg_labs: ArrayLike, real_labs: ArrayLike, lengths_mm: ArrayLike | None = None
) -> SeriesComparison:
    """dE00 between CG and real Lab at each length, and its mean and maximum (Table 3).

    Parameters
    ----------
    cg_labs, real_labs
        Lab per length, shape (n, 3), row i of each at the same length.
    lengths_mm
        The lengths of the rows, shape (n,), distinct; the result is sorted by them. Optional.

    Returns
    -------
    SeriesComparison

    References
    ----------
    Section 5.2 and Table 3 of the paper (Tanaka et al., ``docs/index.md``).

    Examples
    --------
    For two grays dE00 is ``|dL*| / S_L`` with ``S_L = 1 + 0.015 (L - 50)^2 / sqrt(20 + (L - 50)^2)``
    at the mean ``L = 51``: ``2 / 1.003273 = 1.993``.

    >>> c = compare_series([[50, 0, 0], [60, 10, 40]], [[52, 0, 0], [60, 10, 40]], [15.0, 0.0])
    >>> c.delta_e.round(3).tolist(), round(c.mean_delta_e, 3), c.max_length_mm
    ([0.0, 1.993], 0.997, 15.0)
    """
    cg = _labs(cg_labs, "cg_labs")
    real = _labs(real_labs, "real_labs")
    if cg.shape != real.shape:
        raise InputError(f"cg_labs and real_labs: shapes {cg.shape} and {real.shape} differ; one Lab per length each")
    lengths = None
    if lengths_mm is not None:
        lengths = _lengths(lengths_mm, cg.shape[0])
        order = np.argsort(lengths, kind="stable")
        lengths, cg, real = lengths[order], cg[order], real[order]
    delta_e = delta_e00(cg, real)
    worst = int(np.argmax(delta_e))
    return SeriesComparison(
        delta_e=readonly_array(delta_e),
        lengths_mm=None if lengths is None else readonly_array(lengths),
        mean_delta_e=float(np.mean(delta_e)),
        max_delta_e=float(delta_e[worst]),
        max_length_mm=None if lengths is None else float(lengths[worst]),
    )


@dataclass(frozen=True)
class LevelComparison:
    """One level of :class:`MappingComparison`.

    Attributes
    ----------
    level
        The level n.
    cg_lengths_mm, real_lengths_mm
        The lists of lengths of the CG and of the real mapping for this level.
    cg_best_length_mm, real_best_length_mm
        The lengths each mapping chooses (None for an empty level).
    cg_in_real_list
        Whether the CG choice is in the real list (None when the CG level is empty).
    real_delta_e_at_cg
        dE00 between the real Lab at the CG choice and the real reference Gn (None when the CG
        level is empty).
    within_tolerance
        ``real_delta_e_at_cg <= tolerance`` (None when the CG level is empty). Equal to
        ``cg_in_real_list`` for the middle levels; the two end levels list one length only, so there
        a CG choice can lie within the tolerance without being listed.
    """

    level: int
    cg_lengths_mm: tuple[float, ...]
    real_lengths_mm: tuple[float, ...]
    cg_best_length_mm: float | None
    real_best_length_mm: float | None
    cg_in_real_list: bool | None
    real_delta_e_at_cg: float | None
    within_tolerance: bool | None

    def to_dict(self) -> dict[str, Any]:
        """Keys: the attribute names."""
        return {
            "level": self.level,
            "cg_lengths_mm": list(self.cg_lengths_mm),
            "real_lengths_mm": list(self.real_lengths_mm),
            "cg_best_length_mm": self.cg_best_length_mm,
            "real_best_length_mm": self.real_best_length_mm,
            "cg_in_real_list": self.cg_in_real_list,
            "real_delta_e_at_cg": self.real_delta_e_at_cg,
            "within_tolerance": self.within_tolerance,
        }


@dataclass(frozen=True)
class MappingComparison:
    """CG mapping against real mapping, level by level (Section 5.3.2).

    Attributes
    ----------
    levels_detail
        One :class:`LevelComparison` per level.
    tolerance
        The tolerance both mappings used.
    cg_feasible, real_feasible
        Feasibility of each mapping.
    all_in_real_lists
        True when every level's CG choice is in the real list (the paper's criterion of success).
    max_real_delta_e_at_cg
        The largest ``real_delta_e_at_cg`` over the levels with a CG choice (None if there is none).
    """

    levels_detail: tuple[LevelComparison, ...]
    tolerance: float
    cg_feasible: bool
    real_feasible: bool
    all_in_real_lists: bool
    max_real_delta_e_at_cg: float | None

    @property
    def levels(self) -> int:
        """Number of levels."""
        return len(self.levels_detail)

    def to_dict(self) -> dict[str, Any]:
        """Keys: ``levels``, ``tolerance``, ``cg_feasible``, ``real_feasible``, ``all_in_real_lists``,
        ``max_real_delta_e_at_cg`` and ``levels_detail`` (a list of :meth:`LevelComparison.to_dict`)."""
        return {
            "levels": self.levels,
            "tolerance": self.tolerance,
            "cg_feasible": self.cg_feasible,
            "real_feasible": self.real_feasible,
            "all_in_real_lists": self.all_in_real_lists,
            "max_real_delta_e_at_cg": self.max_real_delta_e_at_cg,
            "levels_detail": [level.to_dict() for level in self.levels_detail],
        }


def _index_of(length: float, lengths: NDArray[np.float64]) -> int | None:
    matches = np.flatnonzero(np.abs(lengths - length) <= LENGTH_MATCH_MM)
    return int(matches[0]) if matches.size else None


def compare_mappings(
    cg_mapping: ColorScaleMapping,
    real_mapping: ColorScaleMapping,
    real_labs: ArrayLike | None = None,
    lengths_mm: ArrayLike | None = None,
) -> MappingComparison:
    """Check the lengths the CG mapping chooses against the real mapping (Section 5.3.2).

    Parameters
    ----------
    cg_mapping, real_mapping
        Results of :func:`~grasspixel.mapping.color_scale_mapping` on the CG and on the real Lab of
        one viewpoint, with the same number of levels and the same tolerance.
    real_labs, lengths_mm
        The real Lab per length and the lengths, shape (n, 3) and (n,), in any (matching) order;
        by default those ``real_mapping`` was computed from. When given they must be those values.

    Returns
    -------
    MappingComparison

    Raises
    ------
    InputError
        Different levels or tolerances, real data that is not the real mapping's, or a CG choice
        that is not a length of the real series.

    References
    ----------
    Section 5.3.2 and Table 4 of the paper (Tanaka et al., ``docs/index.md``).

    Examples
    --------
    >>> from grasspixel.mapping import color_scale_mapping
    >>> lengths = [0.0, 3.75, 7.5, 11.25, 15.0]
    >>> real = [[62, 2, 46], [58, -4, 43], [53, -10, 40], [48, -17, 35], [44, -24, 30]]
    >>> cg = [[62, 1, 46], [57, -5, 43], [52, -11, 40], [48, -17, 36], [44, -23, 30]]
    >>> c = compare_mappings(color_scale_mapping(lengths, cg), color_scale_mapping(lengths, real))
    >>> c.all_in_real_lists, [d.cg_best_length_mm for d in c.levels_detail]
    (True, [0.0, 3.75, 7.5, 11.25, 15.0])
    """
    if not isinstance(cg_mapping, ColorScaleMapping) or not isinstance(real_mapping, ColorScaleMapping):
        raise InputError("cg_mapping and real_mapping must be results of color_scale_mapping")
    if cg_mapping.levels != real_mapping.levels:
        raise InputError(
            f"cg_mapping has {cg_mapping.levels} levels and real_mapping {real_mapping.levels}; they must match"
        )
    if cg_mapping.tolerance != real_mapping.tolerance:
        raise InputError(
            f"cg_mapping has tolerance {cg_mapping.tolerance:g} and real_mapping {real_mapping.tolerance:g}; "
            "they must match"
        )
    lengths, real = _real_series(real_mapping, real_labs, lengths_mm)
    details = [_compare_level(n, cg_mapping, real_mapping, lengths, real) for n in range(cg_mapping.levels)]
    deltas = [d.real_delta_e_at_cg for d in details if d.real_delta_e_at_cg is not None]
    return MappingComparison(
        levels_detail=tuple(details),
        tolerance=real_mapping.tolerance,
        cg_feasible=cg_mapping.feasible,
        real_feasible=real_mapping.feasible,
        all_in_real_lists=all(d.cg_in_real_list is True for d in details),
        max_real_delta_e_at_cg=max(deltas) if deltas else None,
    )


def _real_series(real_mapping: ColorScaleMapping, real_labs: ArrayLike | None,
                 lengths_mm: ArrayLike | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The real lengths and Lab of :func:`compare_mappings`: the mapping's, or the given ones (checked)."""
    lengths = real_mapping.lengths_mm
    real = real_mapping.labs
    if real_labs is None and lengths_mm is None:
        return lengths, real
    if real_labs is None or lengths_mm is None:
        raise InputError("real_labs and lengths_mm go together: give both or neither")
    given = _labs(real_labs, "real_labs")
    given_lengths = _lengths(lengths_mm, given.shape[0])
    order = np.argsort(given_lengths, kind="stable")
    given_lengths, given = given_lengths[order], given[order]
    if given_lengths.shape != lengths.shape or not np.allclose(given_lengths, lengths, rtol=0, atol=LENGTH_MATCH_MM):
        raise InputError(
            f"lengths_mm {given_lengths.tolist()} are not the lengths real_mapping was computed from "
            f"({lengths.tolist()})"
        )
    if not np.allclose(given, real, rtol=0, atol=1e-9):
        raise InputError("real_labs are not the Lab values real_mapping was computed from")
    return given_lengths, given


def _compare_level(n: int, cg_mapping: ColorScaleMapping, real_mapping: ColorScaleMapping,
                   lengths: NDArray[np.float64], real: NDArray[np.float64]) -> LevelComparison:
    """Level ``n`` of :func:`compare_mappings`: is the CG choice in the real list, its real dE00."""
    cg_choice = cg_mapping.best_lengths[n]
    real_list = real_mapping.candidates[n]
    if cg_choice is None:
        in_list = delta = within = None
    else:
        index = _index_of(cg_choice, lengths)
        if index is None:
            raise InputError(
                f"the CG choice {cg_choice:g} mm for level {n} is not a length of the real series "
                f"({', '.join(f'{x:g}' for x in lengths)}); CG and real must share their lengths"
            )
        in_list = _index_of(cg_choice, np.asarray(real_list)) is not None if real_list else False
        delta = float(delta_e00(real[index], real_mapping.references[n]))
        within = delta <= real_mapping.tolerance
    return LevelComparison(
        level=n,
        cg_lengths_mm=cg_mapping.candidates[n],
        real_lengths_mm=real_list,
        cg_best_length_mm=cg_choice,
        real_best_length_mm=real_mapping.best_lengths[n],
        cg_in_real_list=in_list,
        real_delta_e_at_cg=delta,
        within_tolerance=within,
    )
