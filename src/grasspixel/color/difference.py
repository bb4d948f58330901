"""Colour difference: CIEDE2000, the paper's measure of agreement (Sections 3.3, 4.3, 5).

One function per method and a dispatcher over a registry of methods by name, as in
colour-science's ``colour/difference/delta_e.py``; the computation itself is colour-science's.
"""

from __future__ import annotations

from typing import Callable

import colour
import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = ["delta_e00", "delta_e76", "DELTA_E_METHODS", "delta_e"]


def _pair(lab1: ArrayLike, lab2: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    a = np.asarray(lab1, dtype=np.float64)
    b = np.asarray(lab2, dtype=np.float64)
    if a.shape[-1:] != (3,) or b.shape[-1:] != (3,):
        raise InputError(
            f"lab1, lab2: expected arrays of shape (..., 3), got {a.shape} and {b.shape}"
        )
    return a, b


def delta_e00(lab1: ArrayLike, lab2: ArrayLike) -> NDArray[np.float64]:
    """CIEDE2000 colour difference with kL = kC = kH = 1.

    Parameters
    ----------
    lab1, lab2
        CIE L*a*b* arrays of shape (..., 3), broadcast against each other.

    Returns
    -------
    numpy.ndarray
        Delta E00, shape of the broadcast leading dimensions.

    References
    ----------
    G. Sharma, W. Wu, E. N. Dalal, "The CIEDE2000 color-difference formula: implementation notes,
    supplementary test data, and mathematical observations", Color Res. Appl. 30 (2005) 21-30.
    M. R. Luo, G. Cui, B. Rigg, "The development of the CIE 2000 colour-difference formula:
    CIEDE2000", Color Res. Appl. 26 (2001) 340-350 (the paper's [LCR01]).

    Examples
    --------
    >>> round(float(delta_e00([50.0, 2.6772, -79.7751], [50.0, 0.0, -82.7485])), 4)
    2.0425
    """
    a, b = _pair(lab1, lab2)
    return np.asarray(colour.delta_E(a, b, method="CIE 2000"), dtype=np.float64)


def delta_e76(lab1: ArrayLike, lab2: ArrayLike) -> NDArray[np.float64]:
    """CIE 1976 colour difference (Euclidean distance in L*a*b*).

    Examples
    --------
    >>> float(delta_e76([50.0, 0.0, 0.0], [53.0, 4.0, 0.0]))
    5.0
    """
    a, b = _pair(lab1, lab2)
    return np.asarray(colour.delta_E(a, b, method="CIE 1976"), dtype=np.float64)


#: Colour-difference methods by name.
DELTA_E_METHODS: dict[str, Callable[[ArrayLike, ArrayLike], NDArray[np.float64]]] = {
    "CIE 2000": delta_e00,
    "CIE 1976": delta_e76,
}


def delta_e(lab1: ArrayLike, lab2: ArrayLike, method: str = "CIE 2000") -> NDArray[np.float64]:
    """Colour difference by ``method``, one of :data:`DELTA_E_METHODS`.

    Examples
    --------
    >>> float(delta_e([50.0, 0.0, 0.0], [50.0, 0.0, 0.0]))
    0.0
    """
    try:
        function = DELTA_E_METHODS[method]
    except KeyError:
        raise InputError(
            f"method: unknown colour-difference method {method!r}; allowed: "
            + ", ".join(repr(name) for name in DELTA_E_METHODS)
        ) from None
    return function(lab1, lab2)
