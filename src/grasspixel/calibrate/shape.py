"""The pixel's colour curve over green length, rendered and measured for the geometry fit.

:func:`measure_shape` renders one viewpoint's curve through the one measurement
(:func:`grasspixel.measure.sweep`) on a chosen crop and reports its shape against the paper's
Table 4 (:mod:`grasspixel.mapping.shape`): where it crosses a quarter, a half and three quarters of
dE00(0, 15 mm). ``bench/geometry_fit.py`` fits the free geometry with it (the geometry's
calibration against the real pixel; the scattering colours are calibrated elsewhere).

References
----------
Paper, Section 5.3.1 (Eq. 4), Section 5.3.2 and Table 4.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import InputError
from grasspixel.mapping.shape import level_crossings_mm, share_curve

__all__ = ["FIT_LENGTHS_MM", "ShapeMeasurement", "SHAPE_WINDOWS", "measure_shape"]

#: Lengths the fit renders: 0 and 15 (the ends) and every 1.5 mm where the real curve changes.
FIT_LENGTHS_MM: tuple[float, ...] = (0.0, 6.0, 7.5, 9.0, 10.5, 12.0, 13.5, 15.0)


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


#: Windows :func:`measure_shape` can measure, as crops of the one measurement
#: (:data:`grasspixel.measure.crop.CROP_METHODS`): its default (``measured``: the square inside the
#: pixel as it is seen), the box around the pixel as seen (``seen``, on which the geometry was
#: fitted) and the square inside the projected foundation top (``top``).
SHAPE_WINDOWS = {"measured": "pixel", "seen": "seen", "top": "top"}


def measure_shape(design: Any, materials: Any, environment: str = "classroom", distance_m: float = 3.0,
                  angle_deg: float = 0.0, lengths_mm: Sequence[float] = FIT_LENGTHS_MM, spp: int = 16,
                  seed: int = 0, window: str = "measured", **scene_options: Any) -> ShapeMeasurement:
    """Render and measure one viewpoint's colour curve with :func:`grasspixel.measure.sweep`.

    ``spp`` is fixed (no pilot, no top-up) so that two designs are compared with the same samples
    and seed; ``scene_options`` go to the scene (``pixel_top_height_m``, ``camera``). ``window``
    names the crop (:data:`SHAPE_WINDOWS`): the one measurement renders and measures that window.
    """
    import time

    from grasspixel.color import delta_e00
    from grasspixel.measure.measurement import MeasurementSettings
    from grasspixel.measure.sweep import sweep
    from grasspixel.scene import Viewpoint, environment_from_name

    if window not in SHAPE_WINDOWS:
        raise InputError(f"window: {window!r}; allowed: {', '.join(SHAPE_WINDOWS)}")
    started = time.perf_counter()
    if isinstance(environment, str):
        # the ISO booth is built around the pixel, at its height
        environment = environment_from_name(environment, scene_options.get("pixel_top_height_m", 0.30))
    viewpoint = Viewpoint(distance_m, angle_deg, **_camera_height(scene_options))
    settings = MeasurementSettings(spp=spp, seed=seed, top_up=False, crop=SHAPE_WINDOWS[window])
    result = sweep(environment, viewpoint, lengths_mm, materials=materials, design=design, chart_image_spp=0,
                   settings=settings, **scene_options)
    lengths = np.asarray(result.series.lengths_mm, dtype=float)
    labs = np.asarray(result.series.labs, dtype=float)
    share = share_curve(labs)
    return ShapeMeasurement(lengths, labs, float(delta_e00(labs[0], labs[-1])), share,
                            level_crossings_mm(lengths, share), time.perf_counter() - started)


def _camera_height(scene_options: dict) -> dict:
    """Pop ``camera_height_m`` (a Viewpoint field, not a scene option) from the options."""
    height = scene_options.pop("camera_height_m", None)
    return {} if height is None else {"height_m": float(height)}
