"""Benchmark: seconds per length at the default preset's noise target, both engines side by side (issue 22).

For every case of {engine} x {material model} x {room} x {viewpoint} (default: mitsuba and cycles,
thin and subsurface, the ISO booth and the classroom, (1 m, 0 deg) and (3 m, 60 deg)), at one green
length, through the render service as the measurement renders:

1. **Pilot.** Two renders of the pixel window at the preset's pilot spp (16 for ``default``) give
   the scene's noise constant K (``render.quality.pilot_spp``: the expected dE00 between the window
   Lab of two seeds, from the pixel differences, times sqrt(spp * pixels)).
2. **Target spp.** ``ceil((K / target)^2 / pixels)``, the spp at which the window meets the preset's
   noise target (0.1 dE00 for ``default``), *not* clamped to the preset's 4096 (a clamp would hide
   how far a model is from its target).
3. **Measured.** Two renders at ``min(target spp, --measure-spp)``: their wall seconds (the scene is
   already loaded by the pilot) and their achieved noise. When the measured spp is below the target
   spp, the seconds at the target are extrapolated along ``fixed + per_spp * spp``, fitted to the
   pilot's second render and the measured ones (render time is linear in spp; the fixed part, paid
   by every render, is not scaled). The achieved noise, scaled by ``sqrt(measured / target)``, checks
   that the noise model holds: it is printed beside the target.
4. **Memory.** Each case runs in its own process; its peak resident set (``ru_maxrss``) is reported,
   Blender's or Dr.Jit's included.

The issue's target: Cycles' sub-surface model at most 2 x Mitsuba's thin model per length at the same
noise, per room and viewpoint; the last lines print that ratio.

The noise is that of the *uncorrected* window Lab without the TIFF clip (the chart correction scales
every case's noise by a similar factor; the clip would favour the engines with fireflies).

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


def run_case(engine: str, model: str, room: str, distance_m: float, angle_deg: float, args) -> dict:
    """One case in this process (see the module docstring)."""
    import resource

    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.render.quality import estimate_noise_de00, get_quality, pilot_spp, window_pixels
    from grasspixel.scene import GrassMaterials, Viewpoint, build_scene, environment_from_name

    quality = get_quality(args.quality)
    scene = build_scene(GrassPixelDesign(), args.length_mm, Viewpoint(distance_m, angle_deg),
                        environment_from_name(room), GrassMaterials(model=model), chart=None)
    window = tuple(scene.pixel_window_px)
    service = _service(engine, args.threads)
    pilot_seconds: list[float] = []

    def timed(*render_args):
        start = time.perf_counter()
        image = service.render_window(*render_args)
        pilot_seconds.append(time.perf_counter() - start)
        return image

    _, constant = pilot_spp([scene], window, quality, spp=quality.pilot_spp, render=timed)
    pixels = window_pixels(window)
    target_spp = max(1, math.ceil((constant / quality.noise_target_de00) ** 2 / pixels - 1e-9))
    spp = int(min(target_spp, args.measure_spp))
    images, seconds = [], []
    for seed in (11, 12):
        start = time.perf_counter()
        images.append(service.render_window(scene, window, spp, seed))
        seconds.append(time.perf_counter() - start)
    noise = estimate_noise_de00(images[0], images[1])
    per_render = sum(seconds) / len(seconds)
    # Render time = fixed + per_spp * spp: the fixed part (Cycles' sync of the border and settings,
    # Mitsuba's kernel launch) is paid by every length of a sweep too, so it is fitted from the
    # pilot's second render (the first loads the scene) and the measured renders, not scaled with spp.
    per_spp = max((per_render - pilot_seconds[1]) / (spp - quality.pilot_spp), 0.0) if spp > quality.pilot_spp else None
    fixed = per_render - per_spp * spp if per_spp is not None else 0.0
    at_target = fixed + per_spp * target_spp if per_spp is not None else per_render * target_spp / spp
    return {
        "engine": engine, "model": model, "room": room, "distance_m": distance_m, "angle_deg": angle_deg,
        "length_mm": args.length_mm, "window_px": list(window), "pixels": pixels,
        "noise_constant_de00": round(constant, 2), "pilot_seconds": [round(v, 3) for v in pilot_seconds],
        "fixed_seconds_per_render": round(fixed, 3),
        "target_spp": target_spp, "measured_spp": spp, "seconds_per_render": round(per_render, 3),
        "achieved_noise_de00": round(noise, 4),
        "noise_at_target_de00": round(noise * math.sqrt(spp / target_spp), 4),
        "seconds_at_target": round(at_target, 2),
        "extrapolated": spp < target_spp,
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
    }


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
    how = "extrapolated from" if case["extrapolated"] else "measured at"
    return (f"{where}: {case['seconds_at_target']:.1f} s per length at the target ({case['target_spp']} spp; "
            f"{how} {case['measured_spp']} spp: {case['seconds_per_render']:.2f} s, noise "
            f"{case['achieved_noise_de00']:.3f} -> {case['noise_at_target_de00']:.3f} dE00), K {case['noise_constant_de00']}, "
            f"peak {case['peak_rss_mib']:.0f} MiB")


def _ratios(cases: list[dict]) -> list[dict]:
    """Cycles sub-surface over Mitsuba thin, per room and viewpoint (the issue's target: <= 2)."""
    found = {(c["engine"], c["model"], c["room"], c["distance_m"], c["angle_deg"]): c for c in cases if "error" not in c}
    ratios = []
    for (engine, model, room, distance_m, angle_deg), case in found.items():
        thin = found.get(("mitsuba", "thin", room, distance_m, angle_deg))
        if engine == "cycles" and model == "subsurface" and thin is not None:
            ratios.append({"room": room, "distance_m": distance_m, "angle_deg": angle_deg,
                           "cycles_subsurface_over_mitsuba_thin": round(case["seconds_at_target"] / thin["seconds_at_target"], 3)})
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
    parser.add_argument("--measure-spp", type=int, default=64,
                        help="the most spp actually rendered per case; above it the seconds are extrapolated")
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
              f"{ratio['cycles_subsurface_over_mitsuba_thin']:.2f} x per length at equal noise (target <= 2)",
              file=sys.stderr, flush=True)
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
