"""Rendering benchmark: seconds per length, noise between seeds, samples versus a full frame.

For the paper's 12 viewpoints (d in {1, 2, 3} m, theta in {0, 30, 60, 90} deg) in both rooms
(iso3664, classroom), at the default quality:

- ``seconds_per_length``: wall time of one pixel-window render (scene build excluded, reported
  apart), at the spp the quality chooses for the window;
- ``noise_de00``: dE00 between the corrected window Lab of two seeds (chart and window both
  re-rendered with the other seed: the whole measurement's noise), at 0 mm and at 15 mm;
- ``noise_constant``: K = noise * sqrt(spp * window pixels) (the quality model's constant);
- ``samples_ratio_full_frame``: samples of a full-frame render with the same noise in the window
  (same spp over 2470 x 1636 px, plus nothing for the chart, which is in the frame) divided by the
  samples spent here (window + this viewpoint's chart share over a 21-length sweep); and the same
  against the paper's 1024 spp full frames;
- once per run, a 21-length sweep of one viewpoint (``sweep_seconds``) and the speed-up of a
  material-only change through ``mi.traverse`` against reloading the scene.

Usage::

    python bench/render.py            # all 24 settings (long on 2 cores)
    python bench/render.py --quick    # 3 viewpoints in the ISO room, no full sweep
    python bench/render.py --rooms iso3664 --viewpoints 1:0,2:30 --sweep

Prints one JSON document and one readable line per setting plus a summary line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np


def _parse_viewpoints(text: str):
    pairs = []
    for item in text.split(","):
        distance, angle = item.split(":")
        pairs.append((float(distance), float(angle)))
    return pairs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="3 viewpoints, ISO room, no sweep")
    parser.add_argument("--rooms", default="iso3664,classroom")
    parser.add_argument("--viewpoints", default=None, help="d:theta,... (default: the paper's 12)")
    parser.add_argument("--quality", default="default")
    parser.add_argument("--spp", type=int, default=None, help="fixed spp instead of the quality's")
    parser.add_argument("--sweep", action="store_true", help="time a 21-length sweep (default unless --quick)")
    parser.add_argument("--no-sweep", action="store_true")
    parser.add_argument("--json", default=None, help="also write the JSON here")
    args = parser.parse_args(argv)

    from grasspixel.color import delta_e00, fit_correction, get_chart
    from grasspixel.measure.window import image_to_lab
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.render import active_variant, ensure_mitsuba
    from grasspixel.render.engine import FRAME_HEIGHT_PX, FRAME_WIDTH_PX, Renderer
    from grasspixel.render.quality import chart_spp, get_quality, noise_constant, window_pixels
    from grasspixel.render.sweep import DEFAULT_LENGTHS_MM, measure_chart, sweep
    from grasspixel.scene import PAPER_VIEWPOINTS, GrassMaterials, Viewpoint, build_chart_scene, build_scene, environment_from_name

    ensure_mitsuba()
    quality = get_quality(args.quality)
    rooms = ["iso3664"] if args.quick else [r.strip() for r in args.rooms.split(",") if r.strip()]
    if args.viewpoints:
        viewpoints = [Viewpoint(d, a) for d, a in _parse_viewpoints(args.viewpoints)]
    elif args.quick:
        viewpoints = [Viewpoint(1.0, 0.0), Viewpoint(2.0, 30.0), Viewpoint(3.0, 90.0)]
    else:
        viewpoints = list(PAPER_VIEWPOINTS)
    do_sweep = (args.sweep or not args.quick) and not args.no_sweep
    design = GrassPixelDesign()
    materials = GrassMaterials()
    depth = quality.max_depth if quality.max_depth is not None else materials.default_max_depth
    chart = get_chart("spydercheckr24")
    target = np.asarray(chart.reflectance_acescg, dtype=float)
    frame_pixels = FRAME_WIDTH_PX * FRAME_HEIGHT_PX
    renderer = Renderer()

    rows = []
    for room in rooms:
        environment = environment_from_name(room)
        for viewpoint in viewpoints:
            t0 = time.perf_counter()
            chart_scene = build_chart_scene(viewpoint, environment)
            scenes = {length: build_scene(design, length, viewpoint, environment, materials) for length in (0.0, 15.0)}
            build_seconds = (time.perf_counter() - t0) / 3
            window = tuple(int(v) for v in scenes[0.0].pixel_window_px)
            spp = args.spp or quality.spp_for(window)
            boxes = np.asarray(chart_scene.chart_patch_boxes_px, dtype=float)
            c_window = tuple(int(v) for v in chart_scene.chart_window_px)
            c_spp = chart_spp(spp, window, boxes)
            labs = {}
            seconds = []
            chart_seconds = []
            for seed in (1, 2):
                t0 = time.perf_counter()
                chart_image = renderer.render_window(chart_scene, c_window, c_spp, seed, chart_scene.default_max_depth)
                chart_seconds.append(time.perf_counter() - t0)
                correction = fit_correction(measure_chart(chart_image, c_window, boxes), target)
                for length, scene in scenes.items():
                    t0 = time.perf_counter()
                    image = renderer.render_window(scene, window, spp, seed, depth)
                    seconds.append(time.perf_counter() - t0)
                    labs[(seed, length)] = (image_to_lab(image, correction), image_to_lab(image, None))
            noise = {length: float(delta_e00(labs[(1, length)][0], labs[(2, length)][0])) for length in scenes}
            noise_raw = {length: float(delta_e00(labs[(1, length)][1], labs[(2, length)][1])) for length in scenes}
            window_samples = spp * window_pixels(window)
            chart_samples = c_spp * window_pixels(c_window)
            spent = window_samples + chart_samples / len(DEFAULT_LENGTHS_MM)
            row = {
                "room": room, "distance_m": viewpoint.distance_m, "angle_deg": viewpoint.angle_deg,
                "window_px": list(window), "window_pixels": window_pixels(window), "spp": spp,
                "chart_window_px": list(c_window), "chart_spp": c_spp,
                "seconds_per_length": float(np.median(seconds[1:])), "seconds_first_length": seconds[0],
                "chart_seconds": float(np.median(chart_seconds)), "build_scene_seconds": build_seconds,
                "noise_de00": {f"{k:g}mm": v for k, v in noise.items()},
                "noise_de00_uncorrected": {f"{k:g}mm": v for k, v in noise_raw.items()},
                "noise_constant": max(noise_constant(v, spp, window) for v in noise.values()),
                "noise_constant_uncorrected": max(noise_constant(v, spp, window) for v in noise_raw.values()),
                "dE00_0_to_15mm": float(delta_e00(labs[(1, 0.0)][0], labs[(1, 15.0)][0])),
                "samples_per_length": spent,
                "samples_ratio_full_frame": spp * frame_pixels / spent,
                "samples_ratio_paper_1024spp": 1024 * frame_pixels / spent,
            }
            rows.append(row)
            print(f"{room:9s} d={viewpoint.distance_m:g} theta={viewpoint.angle_deg:>4g}: window "
                  f"{row['window_pixels']} px x {spp} spp, {row['seconds_per_length']:.2f} s/length, "
                  f"noise dE00 {max(noise.values()):.3f} (K={row['noise_constant']:.0f}), "
                  f"{row['samples_ratio_full_frame']:.0f}x fewer samples than a full frame",
                  file=sys.stderr, flush=True)

    result = {"variant": active_variant(), "quality": quality.name,
              "noise_target_de00": quality.noise_target_de00, "max_depth": depth, "settings": rows}

    # Material-only change: traverse() update versus a fresh load (same geometry, same window).
    viewpoint = viewpoints[0]
    environment = environment_from_name(rooms[0])
    scene_a = build_scene(design, 15.0, viewpoint, environment, materials)
    window = tuple(int(v) for v in scene_a.pixel_window_px)
    other = materials.with_scattering_colors((1.2, 0.9, 0.1), (0.4, 1.1, 0.6))
    scene_b = build_scene(design, 15.0, viewpoint, environment, other)
    probe_spp = 1
    cached = Renderer()
    cached.render_window(scene_a, window, probe_spp, 1, depth)
    t0 = time.perf_counter()
    cached.render_window(scene_b, window, probe_spp, 1, depth)
    update_seconds = time.perf_counter() - t0
    t0 = time.perf_counter()
    Renderer().render_window(scene_b, window, probe_spp, 1, depth)
    reload_seconds = time.perf_counter() - t0
    result["material_update"] = {
        "spp": probe_spp, "update_seconds": update_seconds, "reload_seconds": reload_seconds,
        "prepare_update_seconds": cached.stats.update_seconds,
        "parameter_updates": cached.stats.parameter_updates, "loads": cached.stats.loads,
        "speedup": reload_seconds / update_seconds if update_seconds > 0 else math.inf,
    }

    if do_sweep:
        viewpoint = viewpoints[0]
        t0 = time.perf_counter()
        res = sweep(rooms[0], viewpoint, DEFAULT_LENGTHS_MM, quality=quality, seed=1, renderer=Renderer())
        result["sweep"] = {"room": rooms[0], "distance_m": viewpoint.distance_m, "angle_deg": viewpoint.angle_deg,
                           "lengths": len(DEFAULT_LENGTHS_MM), "spp": res.spp, "chart_spp": res.chart_spp,
                           "seconds": time.perf_counter() - t0,
                           "seconds_breakdown": {"build_scenes": res.seconds["build_scenes_and_pilot"], "chart": res.seconds["chart"],
                                                 "lengths_total": float(sum(res.seconds["lengths"]))},
                           "hue_deg": [float(np.degrees(np.arctan2(b, a)) % 360) for _, a, b in res.series.labs]}

    summary = {
        "max_seconds_per_length": max(r["seconds_per_length"] for r in rows),
        "max_noise_de00": max(max(r["noise_de00"].values()) for r in rows),
        "max_noise_constant": max(r["noise_constant"] for r in rows),
        "min_samples_ratio_full_frame": min(r["samples_ratio_full_frame"] for r in rows),
    }
    result["summary"] = summary
    text = json.dumps(result, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            handle.write(text + "\n")
    sweep_text = f", 21-length sweep {result['sweep']['seconds']:.1f} s" if "sweep" in result else ""
    print(f"render bench ({result['variant']}, {quality.name}): {len(rows)} settings, "
          f"<= {summary['max_seconds_per_length']:.2f} s/length, noise dE00 <= {summary['max_noise_de00']:.3f} "
          f"(K <= {summary['max_noise_constant']:.0f}), >= {summary['min_samples_ratio_full_frame']:.0f}x fewer "
          f"samples than a full frame, material update {result['material_update']['speedup']:.1f}x faster "
          f"than a reload{sweep_text}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
