"""The shape of the pixel's colour curve over green length, against the paper's Table 4.

The colour-scale mapping (Section 5.3) depends on the *shape* of ``dE00(0, L) / dE00(0, 15 mm)``
over the green length ``L``: where the curve crosses 1/4, 1/2 and 3/4 are the lengths of levels 1 to
3. The only real data on that shape is Table 4 (the real pixel in the classroom, d = 3 m,
theta = 0): level 1 at 7.50 - 10.50 mm, level 2 at 11.25 - 12.00 mm, level 3 at 12.75 - 13.50 mm.
And the real pixel was mappable, ``dE00(0, 15 mm) >= 12``, at (1, 2, 3 m, 0 deg) in both rooms
(Section 5.3.2 evaluates all six).

This module holds those data and the pure measures of a curve's shape; the geometry fit
(``bench/geometry_fit.py``) and the shape tests render the curve with
:func:`grasspixel.calibrate.shape.measure_shape` (the one measurement path).

References
----------
Paper, Section 5.3.1 (Eq. 4), Section 5.3.2 and Table 4.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = [
    "TABLE4_REAL_LISTS_MM",
    "TABLE4_VIEW",
    "PAPER_CG_CHOICES_MM",
    "MAPPABLE_DELTA_E",
    "MAPPABLE_VIEWS",
    "share_curve",
    "level_crossings_mm",
]

#: Table 4, real space, classroom (3 m, 0 deg): the lengths (mm) mapped to levels 1, 2, 3.
TABLE4_REAL_LISTS_MM: dict[int, tuple[float, ...]] = {
    1: (7.50, 8.25, 9.00, 9.75, 10.50),
    2: (11.25, 12.00),
    3: (12.75, 13.50),
}

#: (environment, distance_m, angle_deg) of Table 4.
TABLE4_VIEW = ("classroom", 3.0, 0.0)

#: Section 5.3.2: the paper's own CG choices L_cg_n (n = 0 .. 4, mm) where its text gives them:
#: (2 m, 0 deg) in the ISO booth (Fig. 10a, every one in the real list) and in the classroom (12.75 mm
#: of level 3 outside the real list, dE00 3.45 to G3).
PAPER_CG_CHOICES_MM: dict[tuple[str, float, float], tuple[float, ...]] = {
    ("iso3664", 2.0, 0.0): (0.0, 6.75, 10.50, 12.75, 15.0),
    ("classroom", 2.0, 0.0): (0.0, 9.00, 11.25, 12.75, 15.0),
}

#: Section 5.3.1: with a tolerance of 3.0 the mapping needs dE00(G0, G4) >= 12.
MAPPABLE_DELTA_E = 12.0

#: Section 5.3.2: the six viewpoints where the real pixel was mapped.
MAPPABLE_VIEWS: tuple[tuple[str, float, float], ...] = tuple(
    (room, d, 0.0) for room in ("iso3664", "classroom") for d in (1.0, 2.0, 3.0)
)

def share_curve(labs: ArrayLike) -> NDArray[np.float64]:
    """``dE00(lab[0], lab[i]) / dE00(lab[0], lab[-1])`` for Lab values ordered by length.

    Examples
    --------
    >>> share_curve([[60, 0, 40], [58, -4, 38], [55, -10, 35]]).round(3).tolist()
    [0.0, 0.395, 1.0]
    """
    from grasspixel.color import delta_e00

    labs = np.asarray(labs, dtype=float)
    if labs.ndim != 2 or labs.shape[1] != 3 or len(labs) < 2:
        raise InputError(f"labs: expected shape (n >= 2, 3), got {labs.shape}")
    distance = np.asarray(delta_e00(labs[0], labs), dtype=float)
    if not distance[-1] > 0:
        raise InputError("labs: the first and the last colour are the same; no share can be formed")
    return distance / distance[-1]


def level_crossings_mm(lengths_mm: ArrayLike, share: ArrayLike, levels: int = 5) -> NDArray[np.float64]:
    """The first length where the share curve reaches ``n / (levels - 1)``, n = 1 .. levels - 2.

    Linear interpolation between the measured lengths (a continuous measure of where the levels
    fall, for fitting; the mapping's own list comes from :func:`grasspixel.mapping.color_scale_mapping`).

    Examples
    --------
    >>> level_crossings_mm([0, 5, 10, 15], [0.0, 0.1, 0.6, 1.0]).round(3).tolist()
    [6.5, 9.0, 11.875]
    """
    lengths = np.asarray(lengths_mm, dtype=float)
    share = np.asarray(share, dtype=float)
    out = []
    for n in range(1, levels - 1):
        goal = n / (levels - 1)
        above = np.flatnonzero(share >= goal)
        if len(above) == 0:
            out.append(math.nan)
            continue
        i = int(above[0])
        if i == 0:
            out.append(float(lengths[0]))
            continue
        s0, s1 = share[i - 1], share[i]
        out.append(float(lengths[i - 1] + (goal - s0) / (s1 - s0) * (lengths[i] - lengths[i - 1])))
    return np.array(out)
