"""Estimators: how a window's independent renders become one Lab, with its noise and its bias.

Every measurement of a rendered window (the sweep, the calibrator's evaluator, the synthetic
reference's photographs) renders the window as a few independent parts
(:mod:`grasspixel.measure.parts`) and hands them to one estimator of :data:`ESTIMATORS`, the only
list of their names (as colour-science's ``DELTA_E_METHODS``; :func:`validate_estimator`). An
estimator is an object with

- ``parts``: how many independent renders it needs;
- :meth:`Estimator.window_lab`: the Lab of the parts through a colour correction;
- :meth:`Estimator.noise`: the measured (window, chart) noise of that Lab, dE00 between two
  measurements with other seeds;
- :meth:`Estimator.bias`: its own estimate of its remaining bias (empty where it has none);
- :meth:`Estimator.extra_renders`: renders beyond the parts (the adaptive estimator's bright pixels).

The paper's measurement (Section 4.2: the renders are 16-bit TIFFs, every pixel is colour corrected,
then the window is averaged and converted, Eq. 1 and Eq. 2) is ``tiff``; a photograph is measured
the same way (:func:`grasspixel.measure.window.image_to_lab`, :mod:`grasspixel.photos.session`).

Examples
--------
>>> sorted(ESTIMATORS)
['adaptive', 'jackknife', 'per-pixel', 'tiff', 'unbiased']
>>> ESTIMATORS["jackknife"].parts, ESTIMATORS["tiff"].clipped
(4, True)
"""

from __future__ import annotations

import math
from itertools import combinations
from typing import Any, ClassVar, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError
import grasspixel.measure.adaptive as adaptive
import grasspixel.measure.jackknife as jackknife

__all__ = [
    "TIFF_CLIP",
    "Estimator",
    "ESTIMATORS",
    "CLIPPED",
    "validate_estimator",
    "corrected_window_lab",
    "window_noise_de00",
    "chart_noise_de00",
]

#: Largest value a 16-bit TIFF holds at the scene's exposure (a white diffuser on the pixel top = 1).
TIFF_CLIP = 1.0


def _mean_image(images: Sequence[ArrayLike]) -> NDArray[np.float64]:
    return np.stack([np.asarray(img, dtype=np.float64) for img in images]).mean(axis=0)


class Estimator:
    """One way a window's independent renders become one Lab (subclasses override what differs).

    The defaults are those of the plain estimators: two parts, noise from the per-pixel
    differences of the first two (:meth:`window_noise`), the chart's share from the corrections
    fitted to the chart's parts (:meth:`chart_noise`), no bias estimate, no extra renders.
    """

    #: The name in :data:`ESTIMATORS`.
    name: ClassVar[str] = ""
    #: Independent renders of a window.
    parts: ClassVar[int] = 2
    #: Whether it measures the pixels clipped to the TIFF range (its pilots then measure clipped noise).
    clipped: ClassVar[bool] = False
    #: Whether a preset renders a length again when its bias estimate is above its share of the target.
    tops_up_bias: ClassVar[bool] = False
    #: The single-image estimator whose Lab shows the chart's share of the noise (None: this one).
    chart_form: ClassVar[str | None] = None

    def window_lab(self, images: Sequence[ArrayLike], correction: Any,
                   clip: float | None) -> NDArray[np.float64]:
        """Lab (D50, shape (3,)) of the window from its parts."""
        raise NotImplementedError

    def window_noise(self, parts: Sequence[ArrayLike], correction: Any, clip: float | None) -> float:
        """Measured noise of the window Lab from its parts (see :func:`window_noise_de00`)."""
        from grasspixel.render.quality import estimate_noise_de00

        if len(parts) < 2:
            return math.nan
        pair = estimate_noise_de00(parts[0], parts[1], correction, clip=clip if self.clipped else None)
        return float(pair / math.sqrt(len(parts)))

    def chart_noise(self, image: ArrayLike, corrections: Sequence[Any], clip: float | None) -> float:
        """Measured share of the chart's noise in the window Lab (see :func:`chart_noise_de00`)."""
        from grasspixel.color import delta_e00

        single = ESTIMATORS[self.chart_form] if self.chart_form else self
        labs = [single.window_lab([image], c, clip) for c in corrections]
        pairs = [float(delta_e00(a, b)) for a, b in combinations(labs, 2)]
        return float(np.mean(pairs)) / math.sqrt(len(labs))

    def extra_renders(self, measurement: Any, scene: Any, window: tuple[int, int, int, int], spp: int) -> Any:
        """Renders this estimator needs beyond the parts (None: none)."""
        return None

    def noise(self, parts: Sequence[ArrayLike], extra: Any, correction: Any, part_corrections: Sequence[Any],
              clip: float | None) -> tuple[float, float]:
        """(window, chart) noise of the Lab of ``parts``, in dE00."""
        # the parts' mean in their own precision (float32 renders), as the chart share always was
        return (self.window_noise(parts, correction, clip),
                self.chart_noise(np.mean(parts, axis=0), part_corrections, clip))

    def bias(self, parts: Sequence[ArrayLike], extra: Any, correction: Any, clip: float | None) -> dict[str, Any]:
        """The estimator's estimate of its remaining bias (``bias_de00`` and friends; empty: none)."""
        return {}

    def measure(self, parts: Sequence[ArrayLike], extra: Any, correction: Any,
                clip: float | None) -> NDArray[np.float64]:
        """The Lab of a measurement's parts (and extra renders)."""
        return self.window_lab(parts, correction, clip)


class TiffEstimator(Estimator):
    """What the paper measured: its renders were 16-bit TIFFs (Section 5.1.2), so every pixel is
    clipped to [0, :data:`TIFF_CLIP`] (the scene's exposure puts a white diffuser on the pixel top at
    1.0, as the paper's gray-card exposure did for its camera), corrected per pixel and averaged
    (:func:`grasspixel.measure.window.image_to_lab`). On a noisy render it drifts with spp (a lamp
    sample is cut at low spp)."""

    name = "tiff"
    clipped = True

    def window_lab(self, images, correction, clip):
        from grasspixel.color import acescg_to_lab
        from grasspixel.measure.window import image_to_lab

        mean_image = _mean_image(images)
        if clip is not None:
            mean_image = np.clip(mean_image, 0.0, clip)
        if correction is None:
            return acescg_to_lab(mean_image.reshape(-1, 3).mean(axis=0))
        return image_to_lab(mean_image, correction)


class PerPixelEstimator(Estimator):
    """:func:`grasspixel.measure.window.image_to_lab` of the average image, unclipped (the paper's
    order; right for converged renders and real photos)."""

    name = "per-pixel"

    def window_lab(self, images, correction, clip):
        from grasspixel.color import acescg_to_lab
        from grasspixel.measure.window import image_to_lab

        mean_image = _mean_image(images)
        if correction is None:
            return acescg_to_lab(mean_image.reshape(-1, 3).mean(axis=0))
        return image_to_lab(mean_image, correction)


class UnbiasedEstimator(Estimator):
    """The per-pixel correction of the *converged* image without the bias of correcting noise.

    The PlantCV correction is a cubic polynomial per channel, and a Monte Carlo pixel is the true
    value plus noise, so correcting noisy pixels is biased, ``E[x^3] = mu^3 + 3 mu sigma^2 + ...``.
    From three independent renders ``a, b, c`` of the window: ``mu`` by ``(a + b + c) / 3``, ``mu^2``
    by ``(ab + bc + ca) / 3`` and ``mu^3`` by ``abc`` (products of independent estimates are
    unbiased for the products of their means), per pixel and channel, then averaged and multiplied
    by the correction's coefficients. For the ``linear`` and ``affine`` corrections this is the
    corrected mean of the images.
    """

    name = "unbiased"
    parts = 3
    chart_form = "per-pixel"

    def window_lab(self, images, correction, clip):
        from grasspixel.color import acescg_to_lab

        mean_image = _mean_image(images)
        method = getattr(correction, "method", None)
        if correction is None or method in ("linear", "affine"):
            mean = mean_image.reshape(-1, 3).mean(axis=0)
            return acescg_to_lab(mean if correction is None else correction.apply(mean))
        if method != "plantcv" or getattr(correction, "clip", False):
            raise InputError(
                f"estimator: 'unbiased' supports the plantcv, linear and affine corrections without "
                f"clipping, not {method!r}; use estimator='per-pixel'"
            )
        if len(images) != 3:
            raise InputError(f"images: the unbiased plantcv estimate needs 3 independent renders, got {len(images)}")
        a, b, c = (np.asarray(img, dtype=np.float64).reshape(-1, 3) for img in images)
        terms = np.concatenate([(a + b + c) / 3.0, (a * b + b * c + c * a) / 3.0, a * b * c], axis=-1).mean(axis=0)
        return acescg_to_lab(terms @ np.asarray(correction.coefficients, dtype=np.float64))


class JackknifeEstimator(Estimator):
    """The tiff measurement with its 1 / spp drift removed from the same samples, its remaining bias
    estimated (:mod:`grasspixel.measure.jackknife`; ``docs/rendering.md``). The default."""

    name = "jackknife"
    clipped = True
    tops_up_bias = True
    chart_form = "tiff"

    parts = jackknife.JACKKNIFE_PARTS

    def window_lab(self, images, correction, clip):
        return jackknife.jackknife_window_lab(images, correction, clip)

    def noise(self, parts, extra, correction, part_corrections, clip):
        return jackknife.jackknife_noise_de00(parts, correction, part_corrections, clip)

    def bias(self, parts, extra, correction, clip):
        return jackknife.jackknife_bias_de00(parts, correction, clip)


#: Seeds of the adaptive estimator's classification render and bright-pixel samples are the
#: measurement seed plus these offsets (apart from split_seeds and top_up_seeds of seeds < 2**30).
CLASSIFY_SEED_OFFSET = 2**30 + 17
BRIGHT_SEED_OFFSET = 2**30 + 4099


class AdaptiveEstimator(Estimator):
    """The converged render's measurement, pixel by pixel: the pixels that reach the clip are
    sampled again on their own (:mod:`grasspixel.measure.adaptive`), six parts (two triples) for the
    rest. Its extra renders are the bright pixels'; it needs an engine that renders listed pixels."""

    name = "adaptive"
    parts = 6
    clipped = True

    @staticmethod
    def _level(clip: float | None) -> float:
        return TIFF_CLIP if clip is None else clip

    def window_lab(self, images, correction, clip):
        raise InputError("estimator: 'adaptive' measures its parts with their bright pixels' renders "
                         "(ViewpointMeasurement.measure_length); use tiff or jackknife for images alone")

    def extra_renders(self, measurement, scene, window, spp):
        """(bright mask, bright pixels' means, their spp, the two halves) of the window."""
        clip = self._level(measurement.settings.clip_level)
        seed = measurement.settings.seed
        classification = measurement.render(scene, window, adaptive.classify_spp(spp), (seed + CLASSIFY_SEED_OFFSET) % 2**32)
        pixels = adaptive.bright_pixels(classification, window, clip)
        mask = np.zeros(classification.shape[:2], dtype=bool)
        mask[pixels[:, 1] - window[1], pixels[:, 0] - window[0]] = True
        # row-major order of the mask, as adaptive_corrected_mean reads it
        rows, columns = np.nonzero(mask)
        ordered = np.stack([columns + window[0], rows + window[1]], axis=1)
        count = adaptive.bright_spp(spp)
        # two halves (their difference estimates the clipped bright pixels' 1 / spp bias)
        halves = [measurement.render_bright(scene, window, ordered, count // 2, (seed + BRIGHT_SEED_OFFSET + i) % 2**32)
                  for i in (0, 1)]
        return mask, np.mean(np.asarray(halves, dtype=np.float64), axis=0), 2 * (count // 2), halves

    def noise(self, parts, extra, correction, part_corrections, clip):
        return adaptive.adaptive_noise_de00(parts, extra[0], extra[1], correction, part_corrections, self._level(clip))

    def bias(self, parts, extra, correction, clip):
        figures = {"bright_pixels": int(extra[0].sum()), "bright_spp": int(extra[2])}
        figures.update(adaptive.adaptive_bias_de00(parts, extra[0], extra[3], correction, self._level(clip)))
        return figures

    def measure(self, parts, extra, correction, clip):
        return adaptive.adaptive_window_lab(parts, extra[0], extra[1], correction, self._level(clip))


#: The estimators by name (the only list of their names; the first is not the default: see
#: ``MeasurementSettings.estimator``).
ESTIMATORS: dict[str, Estimator] = {
    cls.name: cls() for cls in (TiffEstimator, JackknifeEstimator, AdaptiveEstimator, UnbiasedEstimator,
                                PerPixelEstimator)
}
#: Estimators that measure the pixels clipped to the TIFF range (their pilots measure clipped noise).
CLIPPED = tuple(name for name, estimator in ESTIMATORS.items() if estimator.clipped)


def validate_estimator(name: Any, key: str = "estimator") -> Estimator:
    """The estimator registered under ``name``, else an InputError naming the allowed ones.

    Examples
    --------
    >>> validate_estimator("tiff").name
    'tiff'
    >>> validate_estimator("median")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: estimator: 'median'; allowed: tiff, jackknife, adaptive, unbiased, per-pixel
    """
    if not isinstance(name, str) or name not in ESTIMATORS:
        raise InputError(f"{key}: {name!r}; allowed: {', '.join(ESTIMATORS)}")
    return ESTIMATORS[name]


def corrected_window_lab(images: Sequence[ArrayLike], correction: Any = None,
                         estimator: str = "tiff", clip: float | None = TIFF_CLIP) -> NDArray[np.float64]:
    """Lab of the colour-corrected mean of a window from independent renders of it, by ``estimator``.

    The paper corrects every pixel, then averages (Section 4.2). ``"tiff"`` (the paper's 16-bit
    renders, clipped), ``"per-pixel"`` (unclipped), ``"unbiased"`` (three renders, the cubic
    correction's noise bias removed), ``"jackknife"`` (two or four renders, halves of equal spp; the
    tiff drift's 1 / spp term removed): see each class of :data:`ESTIMATORS`.

    Parameters
    ----------
    images
        One or more (h, w, 3) renders of the same window with different seeds.
    correction
        A :class:`grasspixel.color.ColorCorrection`, or None for the uncorrected mean.
    estimator
        A name of :data:`ESTIMATORS` (not ``adaptive``, which needs its bright pixels' renders).
    clip
        The clip level of the clipped estimators (None: not clipped).

    Returns
    -------
    numpy.ndarray
        L*a*b* (D50), shape (3,).

    Examples
    --------
    >>> flat = [np.full((2, 2, 3), 0.18)] * 3
    >>> corrected_window_lab(flat).round(2).tolist()
    [49.5, 0.0, -0.0]
    """
    return validate_estimator(estimator).window_lab(images, correction, clip)


def window_noise_de00(parts: Sequence[ArrayLike], correction: Any, estimator: str,
                      clip_level: float | None = TIFF_CLIP) -> float:
    """Measured noise of a window Lab from the independent renders it was averaged from.

    :func:`grasspixel.render.quality.estimate_noise_de00` of the first two renders (the expected dE00
    between the Lab of two such renders, from their per-pixel differences), scaled by
    ``1 / sqrt(len(parts))``: the measurement averages all of them, and the noise of an average of
    ``P`` independent renders between two seeds is that of one render over ``sqrt(P)``. NaN for a
    single render. The clip applies to the clipped estimators only.
    """
    return validate_estimator(estimator).window_noise(parts, correction, clip_level)


def chart_noise_de00(image: ArrayLike, corrections: Sequence[Any], estimator: str,
                     clip_level: float | None = TIFF_CLIP) -> float:
    """Measured share of the chart's noise in a window Lab.

    ``corrections`` are fitted to ``P`` independent parts of the chart render
    (:data:`grasspixel.measure.parts.CHART_PARTS`): the window measured through any two differs only
    by the chart's noise, ``sqrt(2)`` times that of one part, and the sweep's chart (all parts
    together) has ``1 / P`` of one part's variance, so the expected dE00 between two sweeps with
    other seeds is the mean pairwise dE00 over ``sqrt(P)``. A rough figure (``P (P - 1) / 2``
    correlated pairs). An estimator that needs several images shows its chart share through its
    single-image form (``chart_form``: the jackknife's is tiff, the unbiased one's per-pixel).
    """
    return validate_estimator(estimator).chart_noise(image, corrections, clip_level)
