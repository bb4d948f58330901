"""The refractive model's colour contrast at (1 m, 0 deg) in the ISO booth (figures of docs/scene.md).

Renders the pixel window at 0 and 15 mm with the ``refractive`` material model (a rough dielectric
boundary around the grass media) at ``--spp`` samples per pixel, measured as ``sweep`` measures
(chart once, correction to the datasheet chart, the paper's 16-bit TIFF range), and prints the hue
angle h = atan2(b*, a*) at both lengths and dE00(0, 15 mm). The paper's five-level mapping needs
dE00 >= 12 between the ends (Section 5.3.1); the refractive model falls short of it, which is why the
sub-surface model is the default.

Usage::

    python bench/refractive_contrast.py            # 24 spp, a few minutes on 2 cores
    python bench/refractive_contrast.py --spp 48

Prints one JSON document and one readable line.
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spp", type=int, default=24, help="samples per pixel (default 24)")
    parser.add_argument("--seed", type=int, default=3, help="render seed (default 3)")
    args = parser.parse_args()

    from grasspixel.color import delta_e00
    from grasspixel.measure.sweep import sweep
    from grasspixel.scene import GrassMaterials, Viewpoint

    lengths = (0.0, 15.0)
    result = sweep("iso3664", Viewpoint(1.0, 0.0), lengths, materials=GrassMaterials(model="refractive"),
                   spp=args.spp, seed=args.seed, chart_image_spp=0)
    labs = result.series.labs
    hue = np.degrees(np.arctan2(labs[:, 2], labs[:, 1])) % 360.0
    contrast = float(delta_e00(labs[0], labs[-1]))
    print(json.dumps({"model": "refractive", "environment": "iso3664", "distance_m": 1.0, "angle_deg": 0.0,
                      "spp": args.spp, "seed": args.seed, "lengths_mm": list(lengths),
                      "labs": labs.round(4).tolist(), "hue_deg": hue.round(2).tolist(),
                      "delta_e00_ends": round(contrast, 3)}))
    print(f"refractive model at 1 m, 0 deg: hue {hue[0]:.1f} -> {hue[1]:.1f} deg, dE00(0, 15 mm) {contrast:.1f} "
          f"({'meets' if contrast >= 12 else 'misses'} the 12 of a five-level mapping)")


if __name__ == "__main__":
    main()
