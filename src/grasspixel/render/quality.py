"""Quality presets: samples per pixel from a noise target, not from a habit.

The measured quantity is the mean colour of a window (Section 3.3: "spatial additive color
mixing"), so its Monte Carlo noise falls with the *total* number of samples in the window,
``spp * pixels`` (docs/architecture.md, "Where speed comes from"). The noise is defined the way it matters
downstream: the CIEDE2000 difference between the measured window Lab of two renders that differ
only in their seed,

    noise_de00 = dE00(Lab(seed a), Lab(seed b)),

and it follows ``noise_de00 ~= K / sqrt(spp * pixels)`` with a noise constant ``K`` that depends
on the scene (materials, light, path depth), not on spp or window size. A preset therefore holds a
target ``noise_de00`` and turns it into spp for a window of a given size:

    spp = ceil((K / target) ** 2 / pixels), clamped to [min_spp, max_spp].

``K`` is measured, not assumed, because it varies by a factor of 30 between material models and
rooms (``docs/rendering.md``): :func:`pilot_spp` renders the window twice at ``pilot_spp`` and
estimates the noise from the pixel differences (:func:`estimate_noise_de00`, far steadier than a
single dE00 between two seeds), and :func:`grasspixel.measure.sweep.sweep` does that for the
shortest and the longest length before choosing spp. :data:`NOISE_CONSTANT_DE00` is only the
fallback of :meth:`Quality.spp_for` when no measurement is at hand (the worst case measured by
``bench/render.py``). :func:`grasspixel.measure.sweep.measure_noise_de00` measures the noise directly
(two renders, one dE00).

The chart is rendered once per viewpoint and its patch means feed the colour correction of every
length, so it is given the same noise per patch mean as the window: :func:`chart_spp` scales spp by
the ratio of window pixels to sampled pixels per patch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from grasspixel.errors import InputError

__all__ = [
    "NOISE_CONSTANT_DE00",
    "CHART_MAX_SPP",
    "Quality",
    "QUALITY_PRESETS",
    "get_quality",
    "window_pixels",
    "noise_constant",
    "estimate_noise_de00",
    "pilot_spp",
    "chart_spp",
]

#: Noise constant K = dE00(two seeds) * sqrt(spp * window pixels) of the corrected window Lab, the
#: worst case of the paper's 24 settings (12 viewpoints, ISO booth and classroom) with the default
#: materials, measured by ``bench/render.py`` at 256 spp (429 at (3 m, 90 deg) in the booth; the
#: classroom's worst is 87, the thin model's 246). Only a fallback: :func:`pilot_spp` measures K per
#: scene, and :func:`grasspixel.measure.sweep.sweep` measures each length's noise.
NOISE_CONSTANT_DE00 = 430.0
#: Largest spp of a chart render (its patches are small, so high spp stays cheap).
CHART_MAX_SPP = 65536


def window_pixels(window_px: Sequence[int]) -> int:
    """Number of pixels of a half-open window ``(x0, y0, x1, y1)``.

    Examples
    --------
    >>> window_pixels((10, 20, 74, 68))
    3072
    """
    x0, y0, x1, y1 = (int(v) for v in window_px)
    if x1 <= x0 or y1 <= y0:
        raise InputError(f"window_px: {tuple(window_px)!r} is empty")
    return (x1 - x0) * (y1 - y0)


@dataclass(frozen=True)
class Quality:
    """A render quality: a noise target in dE00 between two seeds, turned into spp per window.

    Parameters
    ----------
    name
        Preset name.
    noise_target_de00
        Largest accepted dE00 between the window Lab of two seeds.
    min_spp, max_spp
        Bounds of the chosen spp.
    pilot_spp
        spp of the two pilot renders with which :func:`pilot_spp` measures the noise constant of
        a scene when no spp is given (the default in :func:`grasspixel.measure.sweep.sweep`). Not
        lower: with the TIFF clip, rare bright samples are cut more at low spp, so a 4 spp pilot
        measured K = 57 where 16 spp measured 106 (thin model, booth, 1 m, 0 deg).
    max_depth
        Path depth used with this quality; None (default) takes the materials' own
        (``GrassMaterials.default_max_depth``: deep for the sub-surface model, whose light
        scatters hundreds of times inside a blade).
    """

    name: str
    noise_target_de00: float
    min_spp: int = 4
    max_spp: int = 4096
    max_depth: int | None = None
    pilot_spp: int = 16

    def __post_init__(self) -> None:
        if not (math.isfinite(self.noise_target_de00) and self.noise_target_de00 > 0):
            raise InputError(f"noise_target_de00: must be > 0, got {self.noise_target_de00!r}")
        if not (1 <= self.min_spp <= self.max_spp):
            raise InputError(f"spp bounds: need 1 <= min_spp <= max_spp, got {self.min_spp}, {self.max_spp}")

    def spp_for(self, window_px: Sequence[int], noise_constant_de00: float = NOISE_CONSTANT_DE00) -> int:
        """Samples per pixel that bring a window of this size to the noise target.

        Examples
        --------
        >>> Quality("q", 0.1).spp_for((0, 0, 60, 60), noise_constant_de00=60.0)
        100
        """
        pixels = window_pixels(window_px)
        spp = math.ceil((float(noise_constant_de00) / self.noise_target_de00) ** 2 / pixels - 1e-9)
        return int(min(max(spp, self.min_spp), self.max_spp))

    def expected_noise_de00(self, window_px: Sequence[int], spp: int,
                            noise_constant_de00: float = NOISE_CONSTANT_DE00) -> float:
        """The noise model's dE00 between two seeds for ``spp`` in this window."""
        return float(noise_constant_de00) / math.sqrt(int(spp) * window_pixels(window_px))


#: The presets: ``draft`` for looking, ``default`` for measurements and calibration (the target of
#: the issue: dE00 <= 0.1 between seeds, a tenth of the GA's stopping tolerance of 1.0 and a
#: thirtieth of the mapping tolerance of 3.0), ``final`` for published figures.
QUALITY_PRESETS: dict[str, Quality] = {
    "draft": Quality("draft", 0.5, min_spp=1, pilot_spp=8),
    "default": Quality("default", 0.1),
    "final": Quality("final", 0.03, max_spp=65536),
}


def get_quality(name_or_quality: str | Quality) -> Quality:
    """A preset by name (``draft``, ``default``, ``final``), or a :class:`Quality` unchanged."""
    if isinstance(name_or_quality, Quality):
        return name_or_quality
    try:
        return QUALITY_PRESETS[str(name_or_quality)]
    except KeyError:
        raise InputError(
            f"quality: unknown preset {name_or_quality!r}; allowed: {', '.join(QUALITY_PRESETS)}"
        ) from None


def noise_constant(noise_de00: float, spp: int, window_px: Sequence[int]) -> float:
    """K = noise_de00 * sqrt(spp * pixels), from one measured noise (see the module docstring).

    Examples
    --------
    >>> noise_constant(0.2, 16, (0, 0, 30, 30))
    24.0
    """
    return float(noise_de00) * math.sqrt(int(spp) * window_pixels(window_px))


def estimate_noise_de00(
    image_a: Any,
    image_b: Any,
    correction: Any = None,
    draws: int = 512,
    rng: int | np.random.Generator = 0,
    clip: float | None = None,
) -> float:
    """Expected dE00 between the window Lab of two independent renders, from one pair of them.

    A single dE00 between two seeds is one draw of a skewed variable (its spread is about half its
    mean); the pixels say much more. Two renders ``a`` and ``b`` of the same window with different
    seeds differ per pixel only by noise, and pixels are independent, so the covariance of the
    difference of their window means is ``cov(a - b) / pixels`` (3 x 3: an RGB renderer uses the
    same random numbers for all channels, so channel noises are correlated). The noise is then the
    mean dE00 between ``Lab(m)`` and ``Lab(m + delta)`` over ``draws`` normal draws of ``delta``
    with that covariance, where ``m`` is the mean of both renders: what
    :func:`grasspixel.measure.sweep.measure_noise_de00` measures on average, with a relative error of about
    ``1 / sqrt(pixels)`` instead of about 1/2.

    Parameters
    ----------
    image_a, image_b
        (h, w, 3) renders of the same window with different seeds.
    correction
        Colour correction applied per pixel before measuring (None: uncorrected).
    draws
        Normal draws of the mean difference.
    rng
        Seed or generator of the draws.
    clip
        Clip pixels to [0, clip] first (the 16-bit TIFF range the measurement uses), or None.

    Returns
    -------
    float
        Expected dE00 between the window Lab of two seeds.
    """
    from grasspixel.color import acescg_to_lab, delta_e00

    a = np.asarray(image_a, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(image_b, dtype=np.float64).reshape(-1, 3)
    if a.shape != b.shape or a.shape[0] < 2:
        raise InputError(f"images: need two renders of one window, got {np.shape(image_a)} and {np.shape(image_b)}")
    if clip is not None:
        a, b = np.clip(a, 0.0, clip), np.clip(b, 0.0, clip)
    if correction is not None:
        a, b = correction.apply(a), correction.apply(b)
    n = a.shape[0]
    covariance = np.cov((a - b).T) / n
    generator = np.random.default_rng(rng)
    mean = 0.5 * (a.mean(axis=0) + b.mean(axis=0))
    deltas = generator.multivariate_normal(np.zeros(3), covariance, size=int(draws), method="eigh")
    lab = acescg_to_lab(mean)
    return float(np.mean(delta_e00(np.broadcast_to(lab, (int(draws), 3)), acescg_to_lab(mean + deltas))))


def pilot_spp(
    scenes: Sequence[Any],
    window_px: Sequence[int],
    quality: "Quality",
    spp: int = 4,
    correction: Any = None,
    max_depth: int | None = None,
    service: Any = None,
    seeds: tuple[int, int] = (1_000_001, 1_000_002),
    clip: float | None = None,
    render: Any = None,
) -> tuple[int, float]:
    """Measure the noise constant on pilot renders and return (spp for the target, K).

    Each scene (for example the shortest and the longest green length of a sweep) is rendered
    twice at ``spp`` with ``seeds`` (kept apart from the seeds of real renders); K is the largest
    ``estimate_noise_de00 * sqrt(spp * pixels)`` among them. ``render(scene, window, spp, seed,
    max_depth)`` renders (default: ``service.render_window``, a new
    :class:`grasspixel.render.service.RenderService` when None; the measurement passes its own).
    """
    from grasspixel.render.service import RenderService, path_depth

    if render is None:
        render = (service if service is not None else RenderService()).render_window

    constants = []
    for scene in scenes:
        depth = path_depth(scene, max_depth)
        pair = [render(scene, window_px, spp, seed, depth) for seed in seeds]
        noise = estimate_noise_de00(pair[0], pair[1], correction, clip=clip)
        constants.append(noise_constant(noise, spp, window_px))
    constant = max(constants)
    return quality.spp_for(window_px, constant), constant


def chart_spp(window_spp: int, window_px: Sequence[int], patch_boxes_px: Any, inset: float = 0.25,
              max_spp: int = CHART_MAX_SPP) -> int:
    """Chart spp giving each sampled patch mean the noise of the window mean.

    ``spp_chart = spp_window * window_pixels / pixels_per_patch``, with the patch area after the
    ``inset`` trimmed from each side (as :func:`grasspixel.measure.window.patch_means` samples it);
    the smallest patch sets it. This is conservative: the correction fits 9 coefficients to 24
    patches, which averages the patch noise down further.

    Examples
    --------
    >>> chart_spp(16, (0, 0, 40, 40), [[0, 0, 40, 40], [50, 0, 90, 40]])
    64
    """
    boxes = np.asarray(patch_boxes_px, dtype=float).reshape(-1, 4)
    sides = (boxes[:, 2:] - boxes[:, :2]) * (1.0 - 2.0 * inset)
    pixels = max(float(np.min(sides[:, 0] * sides[:, 1])), 1.0)
    spp = math.ceil(int(window_spp) * window_pixels(window_px) / pixels - 1e-9)
    return int(min(max(spp, int(window_spp)), max_spp))
