"""Spectral reference benchmark: seconds to photograph viewpoints, and to find them again.

Photographs the given viewpoints (default: the ISO booth at (1 m, 0 deg) and (3 m, 0 deg), the
demo --quick's, 11 lengths) with :func:`grasspixel.reference.spectral_reference` into a fresh
render cache (a child process renders them spectrally), then asks again (found in the cache:
measuring only).

Usage::

    python bench/reference.py
    python bench/reference.py --viewpoints 1:0,2:30 --lengths 21 --spp 32
    python bench/reference.py --environment classroom --viewpoints 1:0,2:0,3:0 --lengths 3 --spp 16

Also reports the photographed pixel's contrast dE00(0, 15 mm) at each viewpoint (the reference's
own: is it mappable, >= 12, as the paper's real pixel was at (d, 0 deg)?).

Prints one JSON document and a readable line.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--viewpoints", default="1:0,3:0", help="d:theta pairs (m:deg)")
    parser.add_argument("--environment", default="iso3664")
    parser.add_argument("--lengths", type=int, default=11, help="lengths from 0 to 15 mm")
    parser.add_argument("--spp", type=int, default=32, help="pixel-window samples per pixel")
    parser.add_argument("--model", default="thin", help="material model")
    args = parser.parse_args()

    import numpy as np

    from grasspixel.color import delta_e00
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.reference import ReferenceSettings, spectral_reference
    from grasspixel.scene import GrassMaterials, environment_from_name
    from grasspixel.scene.camera import read_viewpoint

    environment = environment_from_name(args.environment)
    views = [read_viewpoint(pair, "--viewpoints", room=args.environment) for pair in args.viewpoints.split(",")]
    lengths = list(np.linspace(0.0, 15.0, args.lengths).round(4))
    settings = ReferenceSettings(pixel_spp=args.spp)
    windows = []
    with tempfile.TemporaryDirectory() as cache:
        start = time.perf_counter()
        series, _, info = spectral_reference(views, lengths, GrassPixelDesign(), GrassMaterials(model=args.model),
                                             settings=settings, cache_dir=cache, progress=windows.append,
                                             environments={args.environment: environment})
        first = time.perf_counter() - start
        start = time.perf_counter()
        _, _, again = spectral_reference(views, lengths, GrassPixelDesign(), GrassMaterials(model=args.model),
                                         settings=settings, cache_dir=cache,
                                         environments={args.environment: environment})
        second = time.perf_counter() - start
    result = {"viewpoints": args.viewpoints, "environment": args.environment, "lengths": len(lengths),
              "pixel_spp": args.spp, "windows_rendered": sum(windows), "photograph_s": round(first, 2),
              "s_per_window": round(first / max(1, sum(windows)), 3), "cached_s": round(second, 2),
              "cached": again["cached"], "variant": info["direct"]["variant"],
              "delta_e_0_15": {f"{s.distance_m:g}:{s.angle_deg:g}": round(float(delta_e00(s.labs[0], s.labs[-1])), 2)
                               for s in series}}
    print(json.dumps(result, indent=2))
    print(f"{len(views)} viewpoints x {len(lengths)} lengths: photographed in {first:.1f} s "
          f"({result['s_per_window']} s per window, {info['direct']['variant']}), found again in {second:.1f} s; "
          f"dE00(0, 15) {result['delta_e_0_15']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
