"""Benchmark: seconds per length at the default preset's noise target, both engines side by side (issue 22).

For every case of {engine} x {material model} x {room} x {viewpoint} (default: mitsuba and cycles,
thin and subsurface, the ISO booth and the classroom, (1 m, 0 deg) and (3 m, 60 deg)), at one green
length, through the render service as the measurement renders:

1. **Pilot.** Two renders of the pixel window at the preset's pilot spp (16 for ``default``) load the
   scene and give the pilot's noise constant K (``render.quality.pilot_spp``), which sets the spp
   measured next: ``min(ceil((K / target)^2 / pixels), --measure-spp)``.
2. **Measured.** Two renders (two seeds) at that spp and two at a quarter of it: render time is
   fitted as ``fixed + per_spp * spp`` (the fixed part, paid by every render of a sweep, is not
   scaled with spp), and the noise is the expected dE00 between the window Lab of two seeds from
   the pixel differences of the pair at the higher spp (``render.quality.estimate_noise_de00``), once
   with the pixels clipped to the 16-bit TIFF range as the measurement's estimators clip them, once
   unclipped (an engine with fireflies looks better clipped, and is biased by the clip instead).
3. **At the target.** The spp that meets the preset's target (0.1 dE00 for ``default``) from the
   measured noise (``spp * (noise / target)^2``: noise ~ 1 / sqrt(spp)), *not* clamped to the
   preset's 4096 and not from the pilot's K (at 16 spp the pilot's own noise is large where rare bright
   paths dominate: in a first run its spp for the classroom's thin model at (1 m, 0 deg) was 15 x
   too low, for Mitsuba's sub-surface model there 1.6 x too high), and its seconds along the fitted line; marked
   ``extrapolated`` where it is above the measured spp.
4. **Memory.** Each case runs in its own process; its peak resident set (``ru_maxrss``) is reported,
   Blender's or Dr.Jit's included.

The issue's target: Cycles' sub-surface model at most 2 x Mitsuba's thin model per length at the same
noise, per room and viewpoint; the last lines print that ratio.

The noise is that of the *uncorrected* window Lab (the chart correction scales every case's noise by
a similar factor, and is not the engines' doing).

Usage::

    GRASSPIXEL_DRJIT_THREADS=1 python bench/engines.py                     # the whole grid, 1 thread each
    python bench/engines.py --engines cycles --models subsurface --rooms classroom --json out.json

Prints one JSON document on stdout (and to ``--json``) and a readable line per case on stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

VIEWPOINTS = ((1.0, 0.0), (3.0, 60.0))


def _service(engine: str, threads: int):
    from grasspixel.render.service import RenderService

    if engine == "cycles":
        from grasspixel.render.cycles import CyclesRenderer

        return RenderService(CyclesRenderer(threads=threads))
    return RenderService("mitsuba")


def _pair(service, scene, window, spp: int, seeds: tuple[int, int]) -> tuple[list, float]:
    images, seconds = [], []
    for seed in seeds:
        start = time.perf_counter()
        images.append(service.render_window(scene, window, spp, seed))
        seconds.append(time.perf_counter() - start)
    return images, sum(seconds) / len(seconds)


def run_case(engine: str, model: str, room: str, distance_m: float, angle_deg: float, args) -> dict:
    """One case in this process (see the module docstring)."""
    import resource

    from grasspixel.measure.estimators import TIFF_CLIP
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.render.quality import estimate_noise_de00, get_quality, pilot_spp, window_pixels
    from grasspixel.scene import GrassMaterials, Viewpoint, build_scene, environment_from_name

    quality = get_quality(args.quality)
    target = quality.noise_target_de00
    scene = build_scene(GrassPixelDesign(), args.length_mm, Viewpoint(distance_m, angle_deg),
                        environment_from_name(room), GrassMaterials(model=model), chart=None)
    window = tuple(scene.pixel_window_px)
    service = _service(engine, args.threads)
    _, constant = pilot_spp([scene], window, quality, spp=quality.pilot_spp, service=service)  # loads the scene
    pilot_target_spp = max(1, math.ceil((constant / target) ** 2 / window_pixels(window) - 1e-9))
    high = int(min(pilot_target_spp, args.measure_spp))
    low = max(1, high // 4)
    _, low_seconds = _pair(service, scene, window, low, (21, 22))
    images, high_seconds = _pair(service, scene, window, high, (11, 12))
    # render time = fixed + per_spp * spp, fitted to the two levels: the fixed part (Cycles' sync of
    # the border and settings, Mitsuba's launch) is paid by every render of a sweep, so not scaled
    per_spp = max((high_seconds - low_seconds) / (high - low), 0.0) if high > low else high_seconds / high
    fixed = max(high_seconds - per_spp * high, 0.0)
    record = {
        "engine": engine, "model": model, "room": room, "distance_m": distance_m, "angle_deg": angle_deg,
        "length_mm": args.length_mm, "window_px": list(window), "pixels": window_pixels(window),
        "pilot_noise_constant_de00": round(constant, 2), "pilot_target_spp": pilot_target_spp,
        "measured_spp": [low, high], "seconds_per_render": [round(low_seconds, 3), round(high_seconds, 3)],
        "fixed_seconds_per_render": round(fixed, 3), "seconds_per_spp": round(per_spp, 5),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
    }
    for name, clip in (("clipped", TIFF_CLIP), ("unclipped", None)):
        noise = estimate_noise_de00(images[0], images[1], clip=clip)
        needed = max(1, math.ceil(high * (noise / target) ** 2))  # noise ~ 1 / sqrt(spp)
        record[name] = {"noise_de00": round(noise, 4), "target_spp": needed,
                        "seconds_at_target": round(fixed + per_spp * needed, 2), "extrapolated": needed > high}
    return record


def _in_subprocess(case: tuple, args) -> dict:
    engine, model, room, (distance_m, angle_deg) = case
    command = [sys.executable, __file__, "--case", engine, model, room, str(distance_m), str(angle_deg),
               "--length-mm", str(args.length_mm), "--quality", args.quality, "--threads", str(args.threads),
               "--measure-spp", str(args.measure_spp)]
    done = subprocess.run(command, capture_output=True, text=True, env=dict(os.environ))
    if done.returncode != 0:
        return {"engine": engine, "model": model, "room": room, "distance_m": distance_m, "angle_deg": angle_deg,
                "error": done.stderr.strip().splitlines()[-1:] or ["failed"]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def _line(case: dict) -> str:
    where = f"{case['engine']:8s} {case['model']:10s} {case['room']:9s} ({case['distance_m']:g} m, {case['angle_deg']:g} deg)"
    if "error" in case:
        return f"{where}: failed: {case['error'][0]}"
    clipped, unclipped = case["clipped"], case["unclipped"]
    return (f"{where}: {clipped['seconds_at_target']:.1f} s per length at the target clipped ({clipped['target_spp']} spp, "
            f"noise {clipped['noise_de00']:.3f} at {case['measured_spp'][1]} spp), {unclipped['seconds_at_target']:.1f} s "
            f"unclipped ({unclipped['target_spp']} spp, noise {unclipped['noise_de00']:.3f}); {case['seconds_per_render'][1]:.2f} s "
            f"per {case['measured_spp'][1]}-spp render, fixed {case['fixed_seconds_per_render']:.2f} s; peak {case['peak_rss_mib']:.0f} MiB")


def _ratios(cases: list[dict]) -> list[dict]:
    """Cycles sub-surface over Mitsuba thin, per room and viewpoint (the issue's target: <= 2)."""
    found = {(c["engine"], c["model"], c["room"], c["distance_m"], c["angle_deg"]): c for c in cases if "error" not in c}
    ratios = []
    for (engine, model, room, distance_m, angle_deg), case in found.items():
        thin = found.get(("mitsuba", "thin", room, distance_m, angle_deg))
        if engine == "cycles" and model == "subsurface" and thin is not None:
            ratios.append({"room": room, "distance_m": distance_m, "angle_deg": angle_deg, **{
                f"cycles_subsurface_over_mitsuba_thin_{name}":
                    round(case[name]["seconds_at_target"] / max(thin[name]["seconds_at_target"], 1e-9), 3)
                for name in ("clipped", "unclipped")}})
    return ratios


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engines", nargs="+", default=["mitsuba", "cycles"])
    parser.add_argument("--models", nargs="+", default=["thin", "subsurface"])
    parser.add_argument("--rooms", nargs="+", default=["iso3664", "classroom"])
    parser.add_argument("--viewpoints", nargs="+", default=[f"{d:g},{a:g}" for d, a in VIEWPOINTS],
                        help="DISTANCE_M,ANGLE_DEG pairs")
    parser.add_argument("--length-mm", type=float, default=7.5)
    parser.add_argument("--quality", default="default")
    parser.add_argument("--threads", type=int, default=1, help="Cycles' threads (Mitsuba: GRASSPIXEL_DRJIT_THREADS)")
    parser.add_argument("--measure-spp", type=int, default=128,
                        help="the most spp actually rendered per case (and a quarter of it, for the time's fit); "
                             "above it the seconds are extrapolated")
    parser.add_argument("--case", nargs=5, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    if args.case is not None:
        engine, model, room, distance_m, angle_deg = args.case
        print(json.dumps(run_case(engine, model, room, float(distance_m), float(angle_deg), args)))
        return 0
    viewpoints = [tuple(float(v) for v in text.split(",")) for text in args.viewpoints]
    cases = []
    for room in args.rooms:
        for viewpoint in viewpoints:
            for model in args.models:
                for engine in args.engines:
                    case = _in_subprocess((engine, model, room, viewpoint), args)
                    cases.append(case)
                    print(_line(case), file=sys.stderr, flush=True)
    ratios = _ratios(cases)
    for ratio in ratios:
        print(f"cycles subsurface / mitsuba thin, {ratio['room']} ({ratio['distance_m']:g} m, {ratio['angle_deg']:g} deg): "
              f"{ratio['cycles_subsurface_over_mitsuba_thin_clipped']:.2f} x clipped, "
              f"{ratio['cycles_subsurface_over_mitsuba_thin_unclipped']:.2f} x unclipped per length at equal noise "
              "(target <= 2)", file=sys.stderr, flush=True)
    settings = {k: v for k, v in vars(args).items() if k not in ("json", "case")}
    document = {"settings": settings, "cases": cases, "ratios": ratios}
    text = json.dumps(document, indent=2)
    print(text)
    if args.json:
        from grasspixel.fileio import write_text

        write_text(args.json, text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
