"""The adaptive estimator: a window Lab that estimates the converged render's, not the spp's.

What a measurement should estimate is what a *converged* render measures (the paper rendered 1024 spp
full frames): every pixel's converged radiance ``mu_p`` clipped to the 16-bit TIFF range, corrected
by the chart's cubic (PlantCV) correction ``f`` and averaged,

    T = Lab( mean_p f(clip(mu_p)) ).

The ``tiff`` estimator, ``mean_p f(clip(x_p))`` of the rendered pixel means ``x_p``, does not: a
pixel's samples are heavy-tailed (a sample that sees one of the booth's lamps through or off a
glossy blade is about 60 times a white diffuser), so at low spp one such sample lifts the pixel
mean far above the clip and is cut, and as spp grows the same sample is diluted below the clip and
counted: the measured Lab drifts with spp (3.4 dE00 between 10 and 80 spp at (1 m, 0 deg)), and
the cube of noisy pixels adds its own bias, ``E[x^3] = mu^3 + 3 mu sigma^2 + ...``.

The adaptive estimator removes both, pixel by pixel:

1. **classify** with a render of its own (seeds apart from the measurement's): a pixel is *bright*
   when a channel of its classification mean exceeds :data:`BRIGHT_FRACTION` (0.9) of the clip level.
   Only a bright pixel can have a converged value above the clip; because the classification's
   samples are used for nothing else, the classes are independent of the samples that estimate;
2. **dim pixels** (the vast majority): their converged value is below the clip, so
   ``f(clip(mu)) = f(mu)``, a cubic polynomial per channel, and products of independent estimates
   estimate the products of their means without bias: from three independent renders ``a, b, c``
   (the measurement renders two such triples, whose difference gives its noise),
   ``mu`` by ``(a + b + c) / 3``, ``mu^2`` by ``(ab + bc + ca) / 3``, ``mu^3`` by ``abc``. No clip,
   no bias, whatever the tail of the samples;
3. **bright pixels** (lamp glints, a few per cent) are sampled again, alone (Mitsuba driven from
   Python over exactly those pixels, :func:`grasspixel.render.engine.render_pixels`), at
   :func:`bright_spp` samples, until one lamp sample moves the pixel mean by little; their
   clipped, corrected means are added as they are (the ``tiff`` rule, whose bias falls as
   ``1 / spp`` and is small at thousands of samples).

Its remaining bias: a pixel whose converged value is above the clip but whose classification
render stayed below :data:`BRIGHT_FRACTION` (measured as part of the benchmark, ``bench/measurement.py``),
and the ``1 / spp`` bias of the bright pixels. Its cost: the classification render (an eighth of the
window's samples, at least 256) and the bright pixels' samples.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = ["BRIGHT_FRACTION", "MIN_BRIGHT_SPP", "MIN_CLASSIFY_SPP", "classify_spp", "bright_pixels", "bright_spp",
           "adaptive_pixel_values", "adaptive_corrected_mean", "adaptive_window_lab", "adaptive_noise_de00"]

#: A pixel is *bright* (re-sampled alone) when a channel of its classification mean exceeds this
#: fraction of the clip level. Bright diffuse grass reads 0.5 - 0.8 (the default model at (3 m, 60 deg):
#: 95 of 196 pixels above 0.5, none above 0.9, at 384 spp), and re-sampling those would cost five times
#: the window; they converge below the clip and the unbiased products measure them. A converged pixel
#: above the clip reads below 0.9 of it in at least 256 classification samples only when noise took more
#: than a tenth of its value: with the booth's lamp tail (about 60 clip levels a sample) a pixel at 1.2
#: (0.7 diffuse, a lamp in 1 sample in 120) stays below in e^-2 = 14 % of classifications, costing
#: f(1.2) - f(1); one further above is missed far less often (see MIN_CLASSIFY_SPP).
BRIGHT_FRACTION = 0.9
#: Fewest samples of a bright pixel: one lamp sample (about 60 clip levels in the ISO booth) then
#: moves the pixel mean by 60 / 4096 = 1.5 % of the clip level.
MIN_BRIGHT_SPP = 4096


#: Fewest samples of the classification render. A converged pixel above the clip sees a lamp (about
#: 60 clip levels) in at least one sample in 75; the worst miss, a pixel of converged value ``q G``
#: whose ``n`` classification samples all missed the lamp (probability ``exp(-q n)``), costs about
#: ``(q G)^3 exp(-q n)`` through the cubic correction, largest at ``q = 3 / n``: with ``n >= 3 G``
#: (180) that worst case is a pixel at the clip, where a miss costs nothing.
MIN_CLASSIFY_SPP = 256


def classify_spp(window_spp: int) -> int:
    """Samples per pixel of the classification render for a window measured at ``window_spp``.

    Examples
    --------
    >>> classify_spp(30), classify_spp(8000)
    (256, 1000)
    """
    return int(max(MIN_CLASSIFY_SPP, int(window_spp) // 8))


def bright_spp(window_spp: int) -> int:
    """Samples per bright pixel for a window measured at ``window_spp`` (all its parts together).

    Examples
    --------
    >>> bright_spp(30), bright_spp(8000)
    (4096, 8000)
    """
    return int(max(MIN_BRIGHT_SPP, int(window_spp)))


def bright_pixels(classification: ArrayLike, window_px: Sequence[int], clip_level: float) -> NDArray[np.int64]:
    """Full-frame (column, row) of the pixels whose classification mean exceeds the bright level.

    Examples
    --------
    >>> image = np.zeros((2, 3, 3)); image[1, 2, 0] = 0.95; image[0, 0, 1] = 0.85
    >>> bright_pixels(image, (10, 20, 13, 22), 1.0).tolist()  # BRIGHT_FRACTION 0.9 of the clip
    [[12, 21]]
    """
    image = np.asarray(classification, dtype=np.float64)
    rows, columns = np.nonzero(image.max(axis=-1) > BRIGHT_FRACTION * float(clip_level))
    return np.stack([columns + int(window_px[0]), rows + int(window_px[1])], axis=1).astype(np.int64)


def _polynomial_terms(correction: Any) -> str:
    method = getattr(correction, "method", None)
    if correction is None:
        return "none"
    if method in ("linear", "affine"):
        return "linear"
    if method == "plantcv" and not getattr(correction, "clip", False):
        return "cubic"
    raise InputError(f"estimator: 'adaptive' supports the plantcv, linear and affine corrections without "
                     f"clipping, not {method!r}")


def adaptive_pixel_values(parts: Sequence[ArrayLike], bright_mask: ArrayLike, bright_values: ArrayLike,
                          correction: Any, clip_level: float) -> NDArray[np.float64]:
    """Each pixel's estimate (P, 3) of its converged corrected value ``f(clip(mu))``, from three parts.

    Dim pixels: the unbiased products of the three independent renders (see the module docstring);
    bright pixels: the correction of their clipped re-sampled means. The window's corrected mean is
    the mean of these rows; the rows of two independent triples differ only by noise, which gives
    the measurement's noise (:func:`adaptive_noise_de00`).

    Parameters
    ----------
    parts
        Three independent renders (h, w, 3) of the window.
    bright_mask
        (h, w) bool: the bright pixels (from a render independent of ``parts``).
    bright_values
        (n, 3) per-pixel means of the bright pixels, in the mask's row-major order.
    correction
        The colour correction (``plantcv``, ``linear``, ``affine``) or None.
    clip_level
        The clip level of the bright pixels.
    """
    stack = [np.asarray(p, dtype=np.float64) for p in parts]
    if len(stack) != 3:
        raise InputError(f"parts: the adaptive estimator needs 3 independent renders, got {len(stack)}")
    mask = np.asarray(bright_mask, dtype=bool)
    values = np.asarray(bright_values, dtype=np.float64).reshape(-1, 3)
    if int(mask.sum()) != len(values):
        raise InputError(f"bright_values: {len(values)} rows for {int(mask.sum())} bright pixels")
    a, b, c = (p[~mask].reshape(-1, 3) for p in stack)
    kind = _polynomial_terms(correction)
    bright = np.clip(values, 0.0, float(clip_level))
    out = np.empty((mask.size, 3))
    flat = mask.reshape(-1)
    if kind == "cubic":
        terms = np.concatenate([(a + b + c) / 3.0, (a * b + b * c + c * a) / 3.0, a * b * c], axis=-1)
        out[~flat] = terms @ np.asarray(correction.coefficients, dtype=np.float64)
        out[flat] = correction.apply(bright) if len(bright) else bright
    else:
        out[~flat] = (a + b + c) / 3.0
        out[flat] = bright
        if kind == "linear":
            out = np.asarray(correction.apply(out), dtype=np.float64)
    return out


def _triples(parts: Sequence[ArrayLike]) -> list[Sequence[ArrayLike]]:
    if len(parts) not in (3, 6):
        raise InputError(f"parts: the adaptive estimator needs 3 or 6 independent renders, got {len(parts)}")
    return [parts[:3]] if len(parts) == 3 else [parts[:3], parts[3:]]


def adaptive_corrected_mean(parts: Sequence[ArrayLike], bright_mask: ArrayLike, bright_values: ArrayLike,
                            correction: Any, clip_level: float) -> NDArray[np.float64]:
    """The corrected window mean (3,) of the adaptive estimator: the mean of
    :func:`adaptive_pixel_values` over the pixels and over the triples of ``parts`` (3 or 6 renders)."""
    rows = [adaptive_pixel_values(t, bright_mask, bright_values, correction, clip_level) for t in _triples(parts)]
    return np.mean([r.mean(axis=0) for r in rows], axis=0)


def adaptive_window_lab(parts: Sequence[ArrayLike], bright_mask: ArrayLike, bright_values: ArrayLike,
                        correction: Any, clip_level: float) -> NDArray[np.float64]:
    """L*a*b* of :func:`adaptive_corrected_mean`.

    Examples
    --------
    >>> flat = [np.full((2, 2, 3), 0.18)] * 3
    >>> adaptive_window_lab(flat, np.zeros((2, 2), bool), np.zeros((0, 3)), None, 1.0).round(2).tolist()
    [49.5, 0.0, -0.0]
    """
    from grasspixel.color import acescg_to_lab

    return acescg_to_lab(adaptive_corrected_mean(parts, bright_mask, bright_values, correction, clip_level))


def adaptive_noise_de00(parts: Sequence[ArrayLike], bright_mask: ArrayLike, bright_values: ArrayLike,
                        correction: Any, part_corrections: Sequence[Any], clip_level: float) -> tuple[float, float]:
    """(window, chart) noise of the adaptive Lab from six parts (two independent triples).

    Window: :func:`grasspixel.render.quality.estimate_noise_de00` of the two triples' per-pixel
    estimates (their differences are pure noise; pixels are independent), over ``sqrt(2)`` (the
    measurement averages both). Chart: the mean pairwise dE00 between the adaptive Lab measured
    through each chart part's correction, over ``sqrt(len(part_corrections))``, as
    :func:`grasspixel.measure.estimators.chart_noise_de00` does for the other estimators.
    """
    from itertools import combinations

    from grasspixel.color import delta_e00
    from grasspixel.render.quality import estimate_noise_de00

    triples = _triples(parts)
    window = float("nan")
    if len(triples) == 2:
        rows = [adaptive_pixel_values(t, bright_mask, bright_values, correction, clip_level) for t in triples]
        window = estimate_noise_de00(rows[0], rows[1]) / np.sqrt(2.0)
    labs = [adaptive_window_lab(parts, bright_mask, bright_values, c, clip_level) for c in part_corrections]
    pairs = [float(delta_e00(x, y)) for x, y in combinations(labs, 2)]
    chart = float(np.mean(pairs)) / np.sqrt(len(labs)) if pairs else float("nan")
    return float(window), chart


def adaptive_bias_de00(parts: Sequence[ArrayLike], bright_mask: ArrayLike, bright_halves: Sequence[ArrayLike],
                       correction: Any, clip_level: float) -> dict[str, float]:
    """Estimates of the adaptive Lab's two remaining biases (see the module docstring), in dE00.

    - ``bright``: the clipped bright pixels' bias, which falls as ``1 / spp``: with their samples
      in two halves ``h1, h2``, ``b(M) ~ mean_i f(clip(h_i)) - f(clip((h1 + h2) / 2))`` per pixel
      (Richardson), summed over the window; ``bias_de00`` is the dE00 it moves the Lab;
    - ``suspect``: dim pixels whose own three-part mean is above the clip (either a missed bright
      pixel or, at low spp, one lamp sample of a pixel that converges below the clip): the dE00 the
      Lab would move if every one of them were clipped, a bound on the misclassification bias, and
      ``suspect_pixels`` their count.
    """
    from grasspixel.color import acescg_to_lab, delta_e00

    mask = np.asarray(bright_mask, dtype=bool)
    halves = [np.clip(np.asarray(h, dtype=np.float64).reshape(-1, 3), 0.0, float(clip_level)) for h in bright_halves]
    apply = (lambda x: x) if correction is None else correction.apply
    values = np.mean(halves, axis=0) if len(halves) else np.zeros((0, 3))
    mean = adaptive_corrected_mean(parts, mask, values, correction, clip_level)
    pixels = mask.size
    bright = np.zeros(3)
    if len(values):
        bright = (np.mean([apply(h) for h in halves], axis=0) - apply(np.clip(values, 0.0, clip_level))).sum(axis=0)
    lab = acescg_to_lab(mean)
    triple = [np.asarray(p, dtype=np.float64) for p in _triples(parts)[0]]
    dim_mean = np.mean(triple, axis=0)[~mask].reshape(-1, 3)
    rows = adaptive_pixel_values(triple, mask, values, correction, clip_level)[~mask.reshape(-1)]
    suspect = np.any(dim_mean > float(clip_level), axis=1)
    shift = (rows[suspect] - apply(np.clip(dim_mean[suspect], 0.0, clip_level))).sum(axis=0) if suspect.any() else np.zeros(3)
    return {"bias_de00": float(delta_e00(lab, acescg_to_lab(mean - bright / pixels))),
            "suspect_de00": float(delta_e00(lab, acescg_to_lab(mean - shift / pixels))),
            "suspect_pixels": int(suspect.sum())}

