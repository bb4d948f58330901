"""The shape of the pixel's colour curve over green length, against the paper's Table 4.

The colour-scale mapping (Section 5.3) depends on the *shape* of ``dE00(0, L) / dE00(0, 15 mm)``
over the green length ``L``: where the curve crosses 1/4, 1/2 and 3/4 are the lengths of levels 1 to
3. The only real data on that shape is Table 4 (the real pixel in the classroom, d = 3 m,
theta = 0): level 1 at 7.50 - 10.50 mm, level 2 at 11.25 - 12.00 mm, level 3 at 12.75 - 13.50 mm.
And the real pixel was mappable, ``dE00(0, 15 mm) >= 12``, at (1, 2, 3 m, 0 deg) in both rooms
(Section 5.3.2 evaluates all six).

This module holds those data and the measures the geometry fit (``bench/geometry_fit.py``) and
the shape tests use; :func:`measure_shape` renders through :func:`grasspixel.measure.sweep` (the
one measurement path).

References
----------
Paper, Section 5.3.1 (Eq. 4), Section 5.3.2 and Table 4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = [
    "TABLE4_REAL_LISTS_MM",
    "TABLE4_VIEW",
    "MAPPABLE_DELTA_E",
    "MAPPABLE_VIEWS",
    "FIT_LENGTHS_MM",
    "share_curve",
    "level_crossings_mm",
    "ShapeMeasurement",
    "measure_shape",
    "seen_pixel_window_px",
    "SHAPE_WINDOWS",
]

#: Table 4, real space, classroom (3 m, 0 deg): the lengths (mm) mapped to levels 1, 2, 3.
TABLE4_REAL_LISTS_MM: dict[int, tuple[float, ...]] = {
    1: (7.50, 8.25, 9.00, 9.75, 10.50),
    2: (11.25, 12.00),
    3: (12.75, 13.50),
}

#: (environment, distance_m, angle_deg) of Table 4.
TABLE4_VIEW = ("classroom", 3.0, 0.0)

#: Section 5.3.1: with a tolerance of 3.0 the mapping needs dE00(G0, G4) >= 12.
MAPPABLE_DELTA_E = 12.0

#: Section 5.3.2: the six viewpoints where the real pixel was mapped.
MAPPABLE_VIEWS: tuple[tuple[str, float, float], ...] = tuple(
    (room, d, 0.0) for room in ("iso3664", "classroom") for d in (1.0, 2.0, 3.0)
)

#: Lengths the fit renders: 0 and 15 (the ends) and every 1.5 mm where the real curve changes.
FIT_LENGTHS_MM: tuple[float, ...] = (0.0, 6.0, 7.5, 9.0, 10.5, 12.0, 13.5, 15.0)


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


@dataclass(frozen=True)
class ShapeMeasurement:
    """One viewpoint's colour curve over length (what :func:`measure_shape` returns).

    Attributes
    ----------
    lengths_mm, labs
        The rendered lengths and their measured (corrected) Lab.
    delta_e_ends
        dE00 between the first and the last length (0 and 15 mm).
    share
        :func:`share_curve` of ``labs``.
    crossings_mm
        :func:`level_crossings_mm`: where the curve reaches 1/4, 1/2 and 3/4.
    seconds
        Wall time of the sweep.
    """

    lengths_mm: NDArray[np.float64]
    labs: NDArray[np.float64]
    delta_e_ends: float
    share: NDArray[np.float64]
    crossings_mm: NDArray[np.float64]
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {"lengths_mm": self.lengths_mm.tolist(), "labs": np.round(self.labs, 4).tolist(),
                "delta_e_ends": round(self.delta_e_ends, 4), "share": np.round(self.share, 4).tolist(),
                "crossings_mm": np.round(self.crossings_mm, 3).tolist(), "seconds": round(self.seconds, 1)}


#: Windows :func:`measure_shape` can measure: the measurement path's own (``measured``) or the
#: pixel as it is seen with its grass (``seen``, :func:`seen_pixel_window_px`).
SHAPE_WINDOWS = ("measured", "seen")


def seen_pixel_window_px(scene: Any, height_mm: float | None = None) -> tuple[int, int, int, int]:
    """The full-frame box around the pixel as it is seen: its foundation top and everything above
    it up to ``height_mm`` (default: the longest green length), i.e. the yellow grass and the green
    grass at any length.

    The measurement window of the scene bounds the projected foundation top only; seen from 25 deg
    (3 m) the 10 mm yellow blades of the front band fill three quarters of it and the green that
    stands above the yellow tips leaves it from the top, so the last millimetres of green change
    nothing there (docs/pixel.md, "What the camera sees").
    """
    from grasspixel.scene.camera import bounding_window

    design = scene.design
    height = design.max_green_length_mm if height_mm is None else float(height_mm)
    hx, hy = design.foundation_width_mm / 2e3, design.foundation_depth_mm / 2e3
    top = np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])
    corners = np.concatenate([top, top + [0.0, 0.0, height * 1e-3]]) + scene.target_m
    return bounding_window(scene.camera.project(corners, scene.viewpoint, scene.target_m), scene.camera,
                           "pixel as seen")


def measure_shape(design: Any, materials: Any, environment: str = "classroom", distance_m: float = 3.0,
                  angle_deg: float = 0.0, lengths_mm: Sequence[float] = FIT_LENGTHS_MM, spp: int = 16,
                  seed: int = 0, window: str = "measured", **scene_options: Any) -> ShapeMeasurement:
    """Render and measure one viewpoint's colour curve with :func:`grasspixel.measure.sweep`.

    ``spp`` is fixed (no pilot, no top-up) so that two designs are compared with the same samples
    and seed; ``scene_options`` go to the scene (``pixel_top_height_m``, ``camera``). With
    ``window="seen"`` every length is measured on :func:`seen_pixel_window_px` instead, with the
    same renderer, chart correction (the sweep's), estimator (16-bit TIFF range) and seeds.
    """
    import time

    from grasspixel.measure.sweep import corrected_window_lab, split_seeds, sweep
    from grasspixel.render.engine import default_renderer
    from grasspixel.scene import Viewpoint, build_scene, environment_from_name

    if window not in SHAPE_WINDOWS:
        raise InputError(f"window: {window!r}; allowed: {', '.join(SHAPE_WINDOWS)}")
    started = time.perf_counter()
    if isinstance(environment, str):
        # the ISO booth is built around the pixel, at its height
        environment = environment_from_name(environment, scene_options.get("pixel_top_height_m", 0.30))
    viewpoint = Viewpoint(distance_m, angle_deg, **_camera_height(scene_options))
    result = sweep(environment, viewpoint, lengths_mm if window == "measured" else lengths_mm[:1],
                   materials=materials, design=design, spp=spp, seed=seed, top_up=False,
                   chart_image_spp=0, **scene_options)
    if window == "measured":
        lengths = np.asarray(result.series.lengths_mm, dtype=float)
        labs = np.asarray(result.series.labs, dtype=float)
    else:
        renderer = default_renderer()
        lengths = np.asarray(lengths_mm, dtype=float)
        labs = np.zeros((len(lengths), 3))
        for i, length in enumerate(lengths):
            scene = build_scene(design, float(length), viewpoint, environment, materials, **scene_options)
            box = seen_pixel_window_px(scene)
            parts = [renderer.render_window(scene, box, max(1, spp // 2), s, result.max_depth)
                     for s in split_seeds(seed, 2)]
            labs[i] = corrected_window_lab(parts, result.correction, "tiff")
    share = share_curve(labs)
    from grasspixel.color import delta_e00

    return ShapeMeasurement(lengths, labs, float(delta_e00(labs[0], labs[-1])), share,
                            level_crossings_mm(lengths, share), time.perf_counter() - started)


def _camera_height(scene_options: dict) -> dict:
    """Pop ``camera_height_m`` (a Viewpoint field, not a scene option) from the options."""
    height = scene_options.pop("camera_height_m", None)
    return {} if height is None else {"height_m": float(height)}
