"""Rendering benchmark: seconds per length, noise between seeds, samples versus a full frame.

For the paper's 12 viewpoints (d in {1, 2, 3} m, theta in {0, 30, 60, 90} deg) in both rooms
(iso3664, classroom), with the default materials (``--model``):

- a probe: the chart patches and the pixel window at 0 and 15 mm, rendered with two seeds at
  ``--probe-spp`` and measured as ``sweep`` measures (correction to the datasheet chart, 16-bit TIFF
  range): seconds per megasample, the noise between the two seeds (measured, and estimated from
  the pixel differences) and the noise constant K = noise * sqrt(spp * pixels). The probe spp
  matters: in the ISO booth K *grows* with spp (rare samples that see a lamp through or off a
  glossy blade are clipped by the TIFF range at low spp and counted at high spp; at (1 m, 0 deg)
  with the default materials K was 70 at 8 spp, 196 at 64 and about 260 at the 1600 spp a sweep's
  top-up needed), so the default probe is 256 spp;
- from K, the spp the quality needs for its noise target (``default``: dE00 0.1) and the seconds
  per length and per 21-length sweep that takes (predicted from the measured cost per sample);
- ``samples_ratio_full_frame_same_noise``: samples of a full 2470 x 1636 frame at that spp (the
  same noise in the window) over the samples spent here per length (the window plus a 21st of the
  chart patches); and the same against the paper's 1024 spp full frames;
- ``--verify``: the first setting rendered at the default spp, the noise reached and the time;
- once per run, a timed ``sweep`` of the first viewpoint over ``--sweep-lengths`` (default the 21;
  ``--sweep-spp`` or the quality's spp by pilot, with the sweep's measured-noise top-up), its
  measured noise and spp per length, and the speed-up of a material-only change through
  ``mi.traverse`` against reloading the scene.

Usage::

    python bench/render.py                  # all 24 settings, sub-surface model (long on 2 cores)
    python bench/render.py --quick          # 3 viewpoints in the ISO room, no sweep
    python bench/render.py --model thin --rooms iso3664 --viewpoints 1:0,2:30 --sweep --verify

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


def render_chart_patches(chart_scene, spp: int, seed: int, depth: int, renderer) -> np.ndarray:
    """Patch means (n, 3) of the chart from renders of the patches' sampled inner parts only (the
    measurement's crops, :func:`grasspixel.measure.parts.chart_patch_crops`), with this engine."""
    from grasspixel.measure.parts import chart_patch_crops

    means = []
    for crop, (x0, y0, x1, y1) in chart_patch_crops(chart_scene):
        image = renderer.render_window(chart_scene, crop, spp, seed, depth)
        means.append(image[y0 - crop[1]:y1 - crop[1], x0 - crop[0]:x1 - crop[0]].reshape(-1, 3).mean(axis=0))
    return np.array(means, dtype=np.float64)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="3 viewpoints, ISO room, no sweep")
    parser.add_argument("--rooms", default="iso3664,classroom")
    parser.add_argument("--viewpoints", default=None, help="d:theta,... (default: the paper's 12)")
    parser.add_argument("--quality", default="default")
    parser.add_argument("--probe-spp", type=int, default=256, help="spp of the two probe renders per setting")
    parser.add_argument("--model", default="subsurface", help="grass material model: subsurface | thin")
    parser.add_argument("--verify", action="store_true", help="render the first setting at the default spp")
    parser.add_argument("--sweep", action="store_true", help="time a 21-length sweep (default unless --quick)")
    parser.add_argument("--no-sweep", action="store_true")
    parser.add_argument("--sweep-spp", type=int, default=None, help="spp of the timed sweep (default: the quality's, by pilot)")
    parser.add_argument("--sweep-lengths", default="0:15:0.75", help="lengths of the timed sweep (default: the paper's 21)")
    parser.add_argument("--json", default=None, help="also write the JSON here")
    args = parser.parse_args(argv)

    from grasspixel.color import delta_e00, fit_correction, get_chart
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.render import active_variant, ensure_mitsuba
    from grasspixel.render.engine import FRAME_HEIGHT_PX, FRAME_WIDTH_PX, Renderer
    from grasspixel.render.quality import chart_spp, estimate_noise_de00, get_quality, noise_constant, window_pixels
    from grasspixel.measure.estimators import TIFF_CLIP, corrected_window_lab
    from grasspixel.measure.measurement import DEFAULT_LENGTHS_MM
    from grasspixel.measure.parts import patch_windows
    from grasspixel.measure.sweep import sweep
    from grasspixel.validation import read_lengths_mm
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
    materials = GrassMaterials(model=args.model)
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
            pixels = window_pixels(window)
            spp = args.probe_spp
            c_spp = chart_spp(spp, window, chart_scene.chart_patch_boxes_px)
            labs, images, seconds, chart_seconds, corrections = {}, {}, [], [], {}
            for seed in (1, 2):
                t0 = time.perf_counter()
                means = render_chart_patches(chart_scene, c_spp, seed, chart_scene.default_max_depth, renderer)
                chart_seconds.append(time.perf_counter() - t0)
                corrections[seed] = fit_correction(means, target)
                for length, scene in scenes.items():
                    t0 = time.perf_counter()
                    image = renderer.render_window(scene, window, spp, seed, depth)
                    seconds.append(time.perf_counter() - t0)
                    images[(seed, length)] = image
                    labs[(seed, length)] = corrected_window_lab([image], corrections[seed], "tiff")
            measured = {length: float(delta_e00(labs[(1, length)], labs[(2, length)])) for length in scenes}
            estimated = {length: estimate_noise_de00(images[(1, length)], images[(2, length)],
                                                     corrections[1], clip=TIFF_CLIP) for length in scenes}
            constant = max(noise_constant(v, spp, window) for v in estimated.values())
            # cost = fixed part (scene dict, sensor, kernel launch) + a part per sample: time a 1 spp
            # render of the same window and take the slope
            t0 = time.perf_counter()
            renderer.render_window(scenes[15.0], window, 1, 3, depth)
            one_spp_seconds = time.perf_counter() - t0
            probe_seconds = float(np.median(seconds[1:]))
            seconds_per_sample = max(probe_seconds - one_spp_seconds, 1e-9) / ((spp - 1) * pixels)
            overhead = max(one_spp_seconds - pixels * seconds_per_sample, 0.0)
            default_spp = quality.spp_for(window, constant)
            default_seconds = default_spp * pixels * seconds_per_sample + overhead
            chart_default = chart_spp(default_spp, window, chart_scene.chart_patch_boxes_px)
            patch_pixels = sum(window_pixels(w) for w in patch_windows(chart_scene.chart_patch_boxes_px))
            # per length: the window, plus this length's share of the chart rendered once per sweep
            spent = default_spp * pixels + chart_default * patch_pixels / len(DEFAULT_LENGTHS_MM)
            row = {
                "room": room, "distance_m": viewpoint.distance_m, "angle_deg": viewpoint.angle_deg,
                "window_px": list(window), "window_pixels": pixels, "probe_spp": spp,
                "probe_seconds_per_length": float(np.median(seconds[1:])), "probe_chart_seconds": float(np.median(chart_seconds)),
                "build_scene_seconds": build_seconds, "seconds_per_megasample": seconds_per_sample * 1e6,
                "seconds_fixed_per_render": overhead,
                "noise_de00_probe_measured": {f"{k:g}mm": v for k, v in measured.items()},
                "noise_de00_probe_estimated": {f"{k:g}mm": v for k, v in estimated.items()},
                "noise_constant": constant,
                "default_spp": default_spp, "default_seconds_per_length_predicted": default_seconds,
                "default_sweep_seconds_predicted": 21 * default_seconds + float(np.median(chart_seconds)) * chart_default / c_spp,
                "dE00_0_to_15mm": float(delta_e00(labs[(1, 0.0)], labs[(1, 15.0)])),
                "lab_seed1": {f"{k:g}mm": [float(v) for v in labs[(1, k)]] for k in scenes},
                "samples_ratio_full_frame_same_noise": default_spp * frame_pixels / spent,
                "samples_ratio_paper_1024spp": 1024 * frame_pixels / spent,
            }
            rows.append(row)
            print(f"{room:9s} d={viewpoint.distance_m:g} theta={viewpoint.angle_deg:>4g}: window {pixels} px; "
                  f"{row['seconds_per_megasample']:.1f} s/Msample; probe {spp} spp noise "
                  f"{max(estimated.values()):.3f} (K={constant:.0f}); default {default_spp} spp "
                  f"~{default_seconds:.1f} s/length; dE00(0,15)={row['dE00_0_to_15mm']:.1f}",
                  file=sys.stderr, flush=True)

    if args.verify:
        # one setting at the default spp, two seeds: the noise reached and the time it took
        viewpoint = viewpoints[0]
        environment = environment_from_name(rooms[0])
        row = rows[0]
        scene = build_scene(design, 15.0, viewpoint, environment, materials)
        window = tuple(int(v) for v in scene.pixel_window_px)
        chart_scene = build_chart_scene(viewpoint, environment)
        c_spp = chart_spp(row["default_spp"], window, chart_scene.chart_patch_boxes_px)
        verify_labs, verify_seconds = [], []
        for seed in (11, 12):
            correction = fit_correction(render_chart_patches(chart_scene, c_spp, seed, chart_scene.default_max_depth, renderer), target)
            t0 = time.perf_counter()
            image = renderer.render_window(scene, window, row["default_spp"], seed, depth)
            verify_seconds.append(time.perf_counter() - t0)
            verify_labs.append(corrected_window_lab([image], correction, "tiff"))
        verify = {"room": rooms[0], "distance_m": viewpoint.distance_m, "angle_deg": viewpoint.angle_deg,
                  "spp": row["default_spp"], "chart_spp": c_spp, "seconds_per_length": verify_seconds,
                  "noise_de00_measured": float(delta_e00(verify_labs[0], verify_labs[1]))}
        print(f"verify: {verify}", file=sys.stderr, flush=True)

    result = {"variant": active_variant(), "quality": quality.name, "model": materials.model,
              "noise_target_de00": quality.noise_target_de00, "max_depth": depth, "settings": rows}
    if args.verify:
        result["verify"] = verify

    # Material-only change: traverse() update versus a fresh load (same geometry, same window).
    viewpoint = viewpoints[0]
    environment = environment_from_name(rooms[0])
    scene_a = build_scene(design, 15.0, viewpoint, environment, materials)
    window = tuple(int(v) for v in scene_a.pixel_window_px)
    other = materials.with_scattering_colors((1.2, 0.9, 0.1), (0.4, 1.1, 0.6))
    scene_b = build_scene(design, 15.0, viewpoint, environment, other)
    # time the preparation only (scene dict, load or parameter update, sensor): the render is the same
    cached = Renderer()
    cached.render_window(scene_a, window, 1, 1, depth)
    cached.render_window(scene_b, window, 1, 1, depth)  # first update: checks the sensor-only path
    t0 = time.perf_counter()
    cached.prepare(scene_a, window, 1, 1, depth)  # steady state of a calibration: update only
    update_seconds = time.perf_counter() - t0
    fresh = Renderer()
    t0 = time.perf_counter()
    fresh.prepare(scene_b, window, 1, 1, depth)
    reload_seconds = time.perf_counter() - t0
    t0 = time.perf_counter()
    cached.render_window(scene_b, window, 1, 1, depth)
    render_1spp_seconds = time.perf_counter() - t0
    result["material_update"] = {
        "prepare_update_seconds": update_seconds, "prepare_reload_seconds": reload_seconds,
        "parameter_update_seconds": cached.stats.update_seconds, "load_seconds": fresh.stats.load_seconds,
        "render_1spp_seconds": render_1spp_seconds,
        "parameter_updates": cached.stats.parameter_updates, "loads": cached.stats.loads,
        "speedup": reload_seconds / update_seconds if update_seconds > 0 else math.inf,
    }

    if do_sweep:
        viewpoint = viewpoints[0]
        t0 = time.perf_counter()
        sweep_lengths = read_lengths_mm(args.sweep_lengths, "--sweep-lengths", max_length_mm=design.max_green_length_mm)
        res = sweep(rooms[0], viewpoint, sweep_lengths, materials=materials, quality=quality,
                    spp=args.sweep_spp, seed=1, chart_image_spp=0, renderer=Renderer())
        result["sweep"] = {"room": rooms[0], "distance_m": viewpoint.distance_m, "angle_deg": viewpoint.angle_deg,
                           "lengths": len(sweep_lengths), "spp": res.spp, "chart_spp": res.chart_spp,
                           "noise_constant_pilot": res.noise_constant,
                           "noise_de00_measured": res.noise_de00,
                           "seconds_per_length": [float(v) for v in res.seconds["lengths"]],
                           "seconds": time.perf_counter() - t0,
                           "seconds_breakdown": {"build_scenes": res.seconds["build_scenes_and_pilot"], "chart": res.seconds["chart"],
                                                 "lengths_total": float(sum(res.seconds["lengths"]))},
                           "hue_deg": [float(np.degrees(np.arctan2(b, a)) % 360) for _, a, b in res.series.labs]}

    summary = {
        "max_default_seconds_per_length_predicted": max(r["default_seconds_per_length_predicted"] for r in rows),
        "max_default_sweep_seconds_predicted": max(r["default_sweep_seconds_predicted"] for r in rows),
        "max_noise_constant": max(r["noise_constant"] for r in rows),
        "min_noise_constant": min(r["noise_constant"] for r in rows),
        "max_default_spp": max(r["default_spp"] for r in rows),
        "min_samples_ratio_full_frame_same_noise": min(r["samples_ratio_full_frame_same_noise"] for r in rows),
        "min_samples_ratio_paper_1024spp": min(r["samples_ratio_paper_1024spp"] for r in rows),
    }
    result["summary"] = summary
    text = json.dumps(result, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            handle.write(text + "\n")
    sweep_text = ""
    if "sweep" in result:
        done = result["sweep"]
        sweep_text = (f", {done['lengths']}-length sweep {done['seconds']:.1f} s "
                      f"(max {max(done['seconds_per_length']):.1f} s/length, measured noise <= "
                      f"{max(r['total'] for r in done['noise_de00_measured']):.3f})")
    print(f"render bench ({result['variant']}, {materials.model}, {quality.name} dE00 <= {quality.noise_target_de00}): "
          f"{len(rows)} settings, K {summary['min_noise_constant']:.0f}..{summary['max_noise_constant']:.0f}, "
          f"default spp <= {summary['max_default_spp']}, <= {summary['max_default_seconds_per_length_predicted']:.1f} s/length "
          f"and <= {summary['max_default_sweep_seconds_predicted']:.0f} s/sweep predicted, "
          f">= {summary['min_samples_ratio_full_frame_same_noise']:.0f}x fewer samples than a full frame at the same noise "
          f"(>= {summary['min_samples_ratio_paper_1024spp']:.0f}x than the paper's 1024 spp), material update "
          f"{result['material_update']['speedup']:.1f}x faster than a reload{sweep_text}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
