"""Quality presets: samples per pixel from a noise target, not from a habit.

The measured quantity is the mean colour of a window (Section 3.3: "spatial additive color
mixing"), so its Monte Carlo noise falls with the *total* number of samples in the window,
``spp * pixels`` (DESIGN.md, "Where speed comes from"). The noise is defined the way it matters
downstream: the CIEDE2000 difference between the measured window Lab of two renders that differ
only in their seed,

    noise_de00 = dE00(Lab(seed a), Lab(seed b)),

and it follows ``noise_de00 ~= K / sqrt(spp * pixels)`` with a noise constant ``K`` that depends
on the scene (materials, light, path depth), not on spp or window size. A preset therefore holds a
target ``noise_de00`` and turns it into spp for a window of a given size:

    spp = ceil((K / target) ** 2 / pixels), clamped to [min_spp, max_spp].

``K`` is measured, not assumed: ``bench/render.py`` renders the pixel window of the paper's 12
viewpoints in both rooms at two seeds and reports ``K`` for each;
:data:`NOISE_CONSTANT_DE00` is the largest of them, rounded up (so the target holds at the worst
viewpoint; see ``docs/rendering.md`` for the figures). :func:`measure_noise_de00` and
:func:`noise_constant` let a user measure ``K`` for another scene and pass it in.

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
    "Quality",
    "QUALITY_PRESETS",
    "get_quality",
    "window_pixels",
    "noise_constant",
    "measure_noise_de00",
    "chart_spp",
]

#: Noise constant K = dE00(two seeds) * sqrt(spp * window pixels), worst case of the paper's
#: viewpoints in both rooms at the default materials, measured by ``bench/render.py``.
NOISE_CONSTANT_DE00 = 60.0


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
    "draft": Quality("draft", 0.5, min_spp=1),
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


def measure_noise_de00(
    scene: Any,
    window_px: Sequence[int],
    spp: int,
    seeds: tuple[int, int] = (1, 2),
    correction: Any = None,
    max_depth: int = 64,
    renderer: Any = None,
) -> float:
    """Render ``window_px`` of ``scene`` with two seeds; dE00 between the two window Lab values.

    Parameters
    ----------
    scene
        A scene for :func:`grasspixel.render.engine.render_window`.
    window_px
        Full-frame window.
    spp
        Samples per pixel of both renders.
    seeds
        The two seeds.
    correction
        A colour correction applied before measuring (None: the uncorrected render).
    """
    from grasspixel.color import delta_e00
    from grasspixel.measure.window import image_to_lab
    from grasspixel.render.engine import render_window

    labs = [
        image_to_lab(render_window(scene, window_px, spp, seed, max_depth, renderer), correction)
        for seed in seeds
    ]
    return float(delta_e00(labs[0], labs[1]))


def chart_spp(window_spp: int, window_px: Sequence[int], patch_boxes_px: Any, inset: float = 0.25,
              max_spp: int = 65536) -> int:
    """Chart spp giving each sampled patch mean the noise of the window mean.

    ``spp_chart = spp_window * window_pixels / pixels_per_patch``, with the patch area after the
    ``inset`` trimmed from each side (as :func:`grasspixel.measure.window.patch_means` samples it);
    the smallest patch sets it.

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
