"""Benchmark: seconds per window render and noise, Cycles beside Mitsuba (issue 22).

The pixel window (projected foundation top) at one viewpoint, one green length, for each material
model and engine: ``--seeds`` renders at ``--spp`` each. Reported per (engine, model):

- ``seconds``: wall seconds of each render (the first includes building / loading the scene);
- ``pixel_relative_noise``: RMS over pixels and channels of the difference of two seeds' images,
  over sqrt(2) and the window mean (the noise of one render's pixel, relative);
- ``window_de00_between_seeds``: dE00 between the window means of seeds 0 and 1 (the noise of a
  measurement from one render);
- ``lab``: the window mean of all seeds as CIE L*a*b* (no chart correction).

Usage::

    GRASSPIXEL_DRJIT_THREADS=1 python bench/render_cycles.py                       # booth, (1 m, 0), 7.5 mm, 64 spp
    python bench/render_cycles.py --models thin --engines cycles --spp 16 --json out.json

Cycles uses ``--threads`` threads (default 1); Mitsuba what ``GRASSPIXEL_DRJIT_THREADS`` says.
Prints one JSON document on stdout (and to ``--json``) and a readable line per case on stderr.
(Not ``bench/cycles.py``: run as a script, its folder comes first on ``sys.path`` and a module named
``cycles`` there would hide Blender's Cycles add-on from bpy.)
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def _scene(args, model: str):
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import GrassMaterials, Viewpoint, build_scene, environment_from_name

    return build_scene(GrassPixelDesign(), args.length_mm, Viewpoint(args.distance_m, args.angle_deg),
                       environment_from_name(args.environment), GrassMaterials(model=model), chart=None)


def _renderer(engine: str, args):
    if engine == "cycles":
        from grasspixel.render.cycles import CyclesRenderer

        return CyclesRenderer(threads=args.threads, reading=args.reading)
    from grasspixel.render.engine import Renderer

    return Renderer()


def _case(engine: str, model: str, args) -> dict:
    from grasspixel.color import acescg_to_lab, delta_e00

    scene = _scene(args, model)
    renderer = _renderer(engine, args)
    depth = args.max_depth or scene.default_max_depth
    images, seconds = [], []
    for seed in range(args.seeds):
        start = time.perf_counter()
        images.append(renderer.render_window(scene, scene.pixel_window_px, args.spp, seed, depth).astype(np.float64))
        seconds.append(time.perf_counter() - start)
    means = [image.reshape(-1, 3).mean(0) for image in images]
    noise = float(np.sqrt(np.mean((images[0] - images[1]) ** 2)) / np.sqrt(2.0) / np.mean(images[0]))
    clear = getattr(renderer, "clear", None)
    if callable(clear):
        clear()
    return {
        "engine": engine, "model": model, "spp": args.spp, "max_depth": depth,
        "window_px": list(scene.pixel_window_px), "seconds": [round(s, 3) for s in seconds],
        "pixel_relative_noise": round(noise, 4),
        "window_de00_between_seeds": round(float(delta_e00(acescg_to_lab(means[0]), acescg_to_lab(means[1]))), 4),
        "lab": np.round(acescg_to_lab(np.mean(means, axis=0)), 3).tolist(),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--environment", default="iso3664")
    parser.add_argument("--distance-m", type=float, default=1.0)
    parser.add_argument("--angle-deg", type=float, default=0.0)
    parser.add_argument("--length-mm", type=float, default=7.5)
    parser.add_argument("--spp", type=int, default=64)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--max-depth", type=int, default=None, help="default: the model's (Mitsuba's) depth")
    parser.add_argument("--reading", default="subsurface_color")
    parser.add_argument("--models", nargs="+", default=["thin", "subsurface"])
    parser.add_argument("--engines", nargs="+", default=["cycles", "mitsuba"])
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    if args.seeds < 2:
        parser.error("--seeds: at least 2 (the noise is measured between seeds)")
    cases = []
    for model in args.models:
        for engine in args.engines:
            case = _case(engine, model, args)
            cases.append(case)
            print(f"{engine:8s} {model:10s} {args.spp} spp: {np.mean(case['seconds'][1:]):.2f} s/render "
                  f"(first {case['seconds'][0]:.2f}), pixel noise {case['pixel_relative_noise']:.3f}, "
                  f"window dE00 between seeds {case['window_de00_between_seeds']:.3f}, Lab {case['lab']}",
                  file=sys.stderr, flush=True)
    document = {"settings": {k: v for k, v in vars(args).items() if k != "json"}, "cases": cases}
    text = json.dumps(document, indent=2)
    print(text)
    if args.json:
        from grasspixel.fileio import write_text

        write_text(args.json, text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
