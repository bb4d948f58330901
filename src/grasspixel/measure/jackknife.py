"""The jackknife estimator: the tiff measurement with its ``1 / spp`` drift removed, at no extra samples.

The paper's measurement of a render (Section 4.2) clips every pixel to the 16-bit TIFF range, corrects
it with the chart's cubic (PlantCV) correction ``f`` and averages, ``F(x) = mean_p f(clip(x_p))``.
Applied to a Monte Carlo render of ``n`` samples per pixel it is biased: a rare sample that sees a
lamp or a bright texel of the room (tens of clip levels) is cut at low ``n`` and counted at high
``n``, and the cube of a noisy pixel is biased high. Both terms fall as spp grows, and measured on
the renderer (``bench/measurement.py``, docs/rendering.md) the bias of ``F`` falls close to ``B / n``
above a few tens of samples per pixel (thin model, booth, (3 m, 60 deg): 0.36 dE00 at 64 spp, 0.11 at
256, 0.04 at 768), so the measured Lab moves with spp by far more than its noise.

The jackknife (Quenouille 1956; Efron & Tibshirani 1993, ch. 10) removes the ``1 / n`` term from the
same samples: with the window rendered as two independent halves ``h1, h2`` of ``n / 2`` samples and
their mean ``m``,

    J = 2 F(m) - (F(h1) + F(h2)) / 2,

exact when the bias is ``B / n`` (``2 B / n - 2 B / n = 0``) and never over-corrected while the bias
falls no faster than that (at very low spp, where a lamp sample is always cut, it removes less). It is
linear in ``F``, so it is computed per pixel. Each half is itself two renders (four in all,
:data:`JACKKNIFE_PARTS`), which give two independent jackknives ``J1, J2`` of ``n / 2`` samples:

- the **noise** is that of their difference, pixel by pixel (pixels are independent), halved in
  variance for the whole (:func:`jackknife_noise_de00`);
- the **remaining bias** is estimated by how far ``J`` still moves from ``n / 2`` to ``n``:
  ``dE00(J, (J1 + J2) / 2)`` (from the same samples, so little of it is noise), an upper estimate
  while the remaining bias falls at least as ``1 / n`` (:func:`jackknife_bias_de00`);
- the **removed** drift, ``dE00(F(m), J)``, is what the tiff measurement of the same renders would
  have been off by.

References
----------
Quenouille, M. H. (1956). Notes on bias in estimation. *Biometrika* 43, 353-360.
Efron, B., Tibshirani, R. J. (1993). *An Introduction to the Bootstrap*, chapter 10. Chapman & Hall.
"""

from __future__ import annotations

from itertools import combinations
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = ["JACKKNIFE_PARTS", "tiff_pixel_values", "jackknife_pixel_values", "jackknife_window_lab",
           "jackknife_noise_de00", "jackknife_bias_de00"]

#: Independent renders of a window for the jackknife: two halves of two renders each.
JACKKNIFE_PARTS = 4


def tiff_pixel_values(image: ArrayLike, correction: Any, clip_level: float | None) -> NDArray[np.float64]:
    """``f(clip(x))`` per pixel, (P, 3): the paper's per-pixel measurement of a render.

    Examples
    --------
    >>> tiff_pixel_values(np.full((1, 2, 3), 1.5), None, 1.0).tolist()
    [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]
    """
    pixels = np.asarray(image, dtype=np.float64).reshape(-1, 3)
    if clip_level is not None:
        pixels = np.clip(pixels, 0.0, float(clip_level))
    return pixels if correction is None else np.asarray(correction.apply(pixels), dtype=np.float64)


def _jackknife(halves: Sequence[NDArray[np.float64]], correction: Any, clip: float | None) -> NDArray[np.float64]:
    whole = tiff_pixel_values(np.mean(halves, axis=0), correction, clip)
    return 2.0 * whole - 0.5 * sum(tiff_pixel_values(h, correction, clip) for h in halves)


def _check(parts: Sequence[ArrayLike]) -> list[NDArray[np.float64]]:
    stack = [np.asarray(p, dtype=np.float64) for p in parts]
    if len(stack) not in (2, JACKKNIFE_PARTS):
        raise InputError(f"parts: the jackknife estimator needs 2 or {JACKKNIFE_PARTS} independent renders "
                         f"(halves of equal spp), got {len(stack)}")
    return stack


def jackknife_pixel_values(parts: Sequence[ArrayLike], correction: Any,
                           clip_level: float | None) -> tuple[NDArray[np.float64], list[NDArray[np.float64]]]:
    """(``J`` per pixel (P, 3), the two half-spp jackknives ``[J1, J2]`` or ``[]``) from 4 (or 2) parts.

    Parameters
    ----------
    parts
        Independent renders (h, w, 3) of one window at equal spp: four (halves ``(a, b)`` and
        ``(c, d)``) or two (the halves themselves; then no half-spp jackknives).
    correction
        The colour correction, or None.
    clip_level
        The clip level (the 16-bit TIFF range), or None.
    """
    stack = _check(parts)
    if len(stack) == 2:
        return _jackknife(stack, correction, clip_level), []
    halves = [0.5 * (stack[0] + stack[1]), 0.5 * (stack[2] + stack[3])]
    subs = [_jackknife(stack[:2], correction, clip_level), _jackknife(stack[2:], correction, clip_level)]
    return _jackknife(halves, correction, clip_level), subs


def jackknife_window_lab(parts: Sequence[ArrayLike], correction: Any, clip_level: float | None) -> NDArray[np.float64]:
    """L*a*b* of the jackknife's corrected window mean.

    Examples
    --------
    >>> flat = [np.full((2, 2, 3), 0.18)] * 4
    >>> jackknife_window_lab(flat, None, 1.0).round(2).tolist()
    [49.5, 0.0, -0.0]
    """
    from grasspixel.color import acescg_to_lab

    values, _ = jackknife_pixel_values(parts, correction, clip_level)
    return acescg_to_lab(values.mean(axis=0))


def jackknife_noise_de00(parts: Sequence[ArrayLike], correction: Any, part_corrections: Sequence[Any],
                         clip_level: float | None) -> tuple[float, float]:
    """(window, chart) noise of the jackknife Lab: the expected dE00 between two seeds' measurements.

    Window: :func:`grasspixel.render.quality.estimate_noise_de00` of the two half-spp jackknives
    (their per-pixel difference is pure noise) over ``sqrt(2)`` (the whole has twice their samples);
    NaN from two parts. Chart: the mean pairwise dE00 of the Lab measured through each chart part's
    correction over ``sqrt(len(part_corrections))``, as for the other estimators.
    """
    from grasspixel.color import delta_e00
    from grasspixel.render.quality import estimate_noise_de00

    _, subs = jackknife_pixel_values(parts, correction, clip_level)
    window = estimate_noise_de00(subs[0], subs[1]) / np.sqrt(2.0) if subs else float("nan")
    labs = [jackknife_window_lab(parts, c, clip_level) for c in part_corrections]
    pairs = [float(delta_e00(x, y)) for x, y in combinations(labs, 2)]
    chart = float(np.mean(pairs)) / np.sqrt(len(labs)) if pairs else float("nan")
    return float(window), chart


def jackknife_bias_de00(parts: Sequence[ArrayLike], correction: Any, clip_level: float | None) -> dict[str, float]:
    """The jackknife's remaining bias estimate and the drift it removed, in dE00 (module docstring).

    ``bias_de00``: ``dE00(J, (J1 + J2) / 2)``, how far the estimate still moves from half the
    samples to all of them; ``removed_de00``: ``dE00(F(m), J)``, the tiff measurement's drift on the
    same renders. Needs four parts (NaN bias from two).

    Examples
    --------
    >>> flat = [np.full((2, 2, 3), 0.3)] * 4
    >>> jackknife_bias_de00(flat, None, 1.0)
    {'bias_de00': 0.0, 'removed_de00': 0.0}
    """
    from grasspixel.color import acescg_to_lab, delta_e00

    stack = _check(parts)
    values, subs = jackknife_pixel_values(stack, correction, clip_level)
    lab = acescg_to_lab(values.mean(axis=0))
    tiff = acescg_to_lab(tiff_pixel_values(np.mean(stack, axis=0), correction, clip_level).mean(axis=0))
    bias = float(delta_e00(lab, acescg_to_lab(0.5 * (subs[0] + subs[1]).mean(axis=0)))) if subs else float("nan")
    return {"bias_de00": bias, "removed_de00": float(delta_e00(tiff, lab))}
