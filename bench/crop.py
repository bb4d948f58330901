"""Where each crop looks: its window and where Mitsuba's camera rays through it land, at the 12 viewpoints.

For every crop of :data:`grasspixel.measure.crop.CROP_METHODS` and each of the paper's 12 viewpoints
(the ISO booth; the geometry is the same in the classroom), at the shortest and the longest green,
traces ``--rays`` camera rays per pixel of the crop (:func:`grasspixel.measure.crop.trace_window`)
and reports the fraction that looks into the pixel (its grass or its top, or down a slit), the
fraction that sees the frame's top plate behind it (over the far yellow tips) and the rest (the
plate or the booth beside or before it).

Usage::

    python bench/crop.py
    python bench/crop.py --crops pixel,top --rays 8

Prints one JSON document and a readable line per crop.
"""

from __future__ import annotations

import argparse
import json


def main() -> int:
    from grasspixel.measure.crop import CROPS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--crops", default=",".join(CROPS), help="comma list of crop names")
    parser.add_argument("--rays", type=int, default=4, help="rays per pixel")
    parser.add_argument("--environment", default="iso3664")
    args = parser.parse_args()

    from grasspixel.measure.crop import pixel_crop, trace_window
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import PAPER_VIEWPOINTS, build_scene, environment_from_name

    design, room = GrassPixelDesign(), environment_from_name(args.environment)
    rows = []
    for crop in args.crops.split(","):
        for viewpoint in PAPER_VIEWPOINTS:
            for length_mm in (0.0, design.max_green_length_mm):
                scene = build_scene(design, length_mm, viewpoint, room)
                window = pixel_crop(scene, crop)
                into, behind = trace_window(scene, window, args.rays)
                rows.append({"crop": crop, "distance_m": viewpoint.distance_m, "angle_deg": viewpoint.angle_deg,
                             "green_length_mm": length_mm, "window_px": list(window),
                             "pixels": (window[2] - window[0]) * (window[3] - window[1]),
                             "into_pixel": round(into, 4), "plate_behind": round(behind, 4),
                             "beside": round(1.0 - into - behind, 4)})
    print(json.dumps({"environment": args.environment, "rays_per_pixel": args.rays, "rows": rows}, indent=1))
    for crop in args.crops.split(","):
        mine = [r for r in rows if r["crop"] == crop]
        print(f"{crop}: into the pixel {min(r['into_pixel'] for r in mine):.3f} - {max(r['into_pixel'] for r in mine):.3f}, "
              f"plate behind up to {max(r['plate_behind'] for r in mine):.3f}, beside up to "
              f"{max(r['beside'] for r in mine):.3f}; {min(r['pixels'] for r in mine)} - "
              f"{max(r['pixels'] for r in mine)} px")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
