"""Where a window's brightest samples come from: the largest single samples by path depth.

A measurement's drift with spp comes from rare bright samples that the clip cuts at a few spp and
counts at many (``bench/measurement.py``). This renders the window of one setting (room, model,
viewpoint, length) as ``--renders`` independent 1-spp images through the one measurement's render,
at the scene's full path depth and at depths 2 (the lamps seen directly or in one reflection) and 3
(one bounce more), and reports per depth: the mean pixel value, the share of pixels with at least
one sample above the clip level (any channel), the largest sample in clip levels, and the share of
the window's mean that the samples above the clip carry. Samples that are bright only at the full
depth are light that reaches a lamp after three or more bounces (caustics through the blades'
specular interfaces), which next-event estimation cannot sample.

Usage::

    python bench/fireflies.py --room classroom --viewpoint 1:0
    python bench/fireflies.py --room iso3664 --viewpoint 1:0 --model thin --renders 256

Prints one JSON document and a readable line per depth.
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def depth_record(measurement, scene, window, depth, renders: int, clip: float) -> dict:
    """The samples of ``renders`` 1-spp images at ``depth`` (None: the scene's own)."""
    samples = np.array([measurement.render(scene, window, 1, 7 * 2**20 + index, max_depth=depth)
                        for index in range(renders)], dtype=np.float64)
    brightest = samples.max(axis=-1).reshape(renders, -1)  # (renders, pixels), the brightest channel
    hot = brightest > clip
    return {"max_depth": measurement.settings.depth_for(scene) if depth is None else int(depth),
            "mean_pixel": float(brightest.mean()),
            "pixels_with_a_sample_above_clip": float(hot.any(axis=0).mean()),
            "largest_sample_clip_levels": float(brightest.max() / clip),
            "share_of_mean_above_clip": float((brightest * hot).sum() / brightest.sum())}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--room", default="classroom")
    parser.add_argument("--model", default="thin")
    parser.add_argument("--viewpoint", default="1:0", help="d:theta")
    parser.add_argument("--length", type=float, default=0.0, help="green length, mm")
    parser.add_argument("--renders", type=int, default=128, help="1-spp renders per depth")
    args = parser.parse_args()

    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.render.cache import RenderCache
    from grasspixel.scene import GrassMaterials, Viewpoint

    distance, angle = (float(v) for v in args.viewpoint.split(":"))
    measurement = ViewpointMeasurement(args.room, Viewpoint(distance, angle), MeasurementSettings(),
                                       materials=GrassMaterials(model=args.model),
                                       cache=RenderCache(enabled=False, memory_entries=1))
    scene = measurement.scene(args.length)
    window = measurement.measured_window(scene)
    clip = float(measurement.settings.clip_level)
    rows = [depth_record(measurement, scene, window, depth, args.renders, clip) for depth in (None, 2, 3)]
    print(json.dumps({"room": args.room, "model": args.model, "distance_m": distance, "angle_deg": angle,
                      "length_mm": args.length, "window_px": list(window), "renders": args.renders,
                      "clip_level": clip, "depths": rows}, indent=1))
    for row in rows:
        print(f"depth {row['max_depth']:3d}: mean {row['mean_pixel']:.3f}, pixels with a sample above the clip "
              f"{row['pixels_with_a_sample_above_clip']:.3f}, largest sample {row['largest_sample_clip_levels']:.1f} "
              f"clip levels, share of the mean above the clip {row['share_of_mean_above_clip']:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
