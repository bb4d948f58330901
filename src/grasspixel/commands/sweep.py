"""``grasspixel sweep``: Lab of the grass pixel over green lengths at one viewpoint (Section 4.2).

Renders the chart once and the pixel window for every length, corrects each window with the
chart (to the datasheet chart, or to the reference chart of ``--chart``), and writes ``lab.csv``
(the Lab table), ``chart.csv`` (the rendered chart's patch means), the window images
(``windows/pixel_<length>mm.exr`` and ``.png``; ``windows/chart.exr`` and ``.png``, a 4 spp
picture of the chart for looking: its means come from separate renders of the patches) and
``sweep.json`` (settings, spp, noise per length, renders traced and cache hits).

Every render goes through the content-hash render cache (``--cache``, default the user cache
folder), so a sweep killed at any moment and started again redoes no finished render.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from grasspixel.measure.crop import CROPS, DEFAULT_CROP, check_crop_size
from grasspixel.measure.measurement import ESTIMATORS, setting_default

from grasspixel.commands._options import add_progress_option, add_renamed_option
from grasspixel.commands.render import (
    add_sampling_arguments,
    add_view_arguments,
    check_sampling_args,
    check_viewpoint_args,
    materials_from_args,
)

__all__ = ["register", "run", "CHART_PREVIEW_SPP"]

#: spp of the chart image written for looking (the chart means come from renders of the patches).
CHART_PREVIEW_SPP = 4


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sweep", help="render and measure one viewpoint over green lengths -> lab.csv, chart.csv",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_view_arguments(parser)
    add_renamed_option(parser, "--lengths-mm", "--lengths", default="0:15:0.75",
                       help="green lengths in mm: START:STOP:STEP (inclusive) or a comma list (default 0:15:0.75)")
    add_sampling_arguments(parser)
    parser.add_argument("--chart", default=None,
                        help="reference chart table (CSV) to correct to; default: the datasheet chart")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--estimator", default=setting_default("estimator"), choices=ESTIMATORS,
                        help="window estimator: jackknife (the default: the tiff measurement with its 1 / spp "
                        "drift removed, and the remaining bias reported), tiff (clipped pixel means, as a 16-bit "
                        "TIFF), adaptive (the converged render's measurement pixel by pixel; docs/rendering.md)")
    parser.add_argument("--crop", default=DEFAULT_CROP, choices=CROPS,
                        help="measured window: the largest centred square inside the pixel as it is seen "
                        "with its grass (pixel, the default: the paper's square about the pixel's centre), "
                        "the same inside the projected foundation top (top), or the bounding box of the "
                        "top (bbox) or of the pixel as seen (seen); docs/rendering.md")
    parser.add_argument("--crop-size", type=float, default=1.0,
                        help="fraction in [0.1, 1] of the square's side (default 1: the largest)")
    parser.add_argument("--cache", default=None,
                        help="render cache folder (default: $XDG_CACHE_HOME/grasspixel/renders)")
    add_progress_option(parser)
    from grasspixel.commands.run import add_yes_option

    add_yes_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from grasspixel.fileio import check_writable_dir, write_json
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.render.output import write_exr, write_png_preview
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.measure.sweep import reference_chart_rgb
    from grasspixel.render.cache import RenderCache, default_cache_dir
    from grasspixel.scene import environment_from_name
    from grasspixel.tables import write_chart_table, write_lab_table
    from grasspixel.validation import read_lengths_mm

    viewpoint = check_viewpoint_args(args)
    quality = check_sampling_args(args)
    materials = materials_from_args(args)
    design = GrassPixelDesign()
    lengths = read_lengths_mm(args.lengths_mm, "--lengths-mm", max_length_mm=design.max_green_length_mm)
    check_crop_size(args.crop_size, "--crop-size")
    if args.spp is not None:  # a quality preset's spp is bounded by the preset
        from grasspixel.experiment.plan import check_command_limit

        check_command_limit(len(lengths) + 1, args.spp, viewpoint.distance_m, f"{args.engine}:{materials.model}",
                            args.cache, args.yes, "sweep")
    check_writable_dir(args.out, "--out")
    check_writable_dir(args.cache if args.cache is not None else default_cache_dir(), "--cache")
    environment = environment_from_name(args.environment)
    target = None
    if args.chart is not None:
        target = reference_chart_rgb(args.chart, environment.name, viewpoint.distance_m, viewpoint.angle_deg)

    settings = MeasurementSettings(quality=quality, spp=args.spp, seed=args.seed, max_depth=args.max_depth,
                                   crop=args.crop, crop_size=args.crop_size, estimator=args.estimator,
                                   engine=args.engine)
    measurement = ViewpointMeasurement(environment, viewpoint, settings, design=design, materials=materials,
                                       target_chart_rgb=target, cache=RenderCache(args.cache))
    result = measurement.sweep(lengths, chart_image_spp=CHART_PREVIEW_SPP, progress=not args.no_progress)

    out = Path(args.out)
    write_lab_table(out / "lab.csv", [result.series])
    write_chart_table(out / "chart.csv", [result.chart])
    for length, image in zip(lengths, result.windows):
        stem = f"pixel_{length:05.2f}mm"
        write_exr(out / "windows" / f"{stem}.exr", image)
        write_png_preview(out / "windows" / f"{stem}.png", image, None)
    if result.chart_image is not None:
        write_exr(out / "windows" / "chart.exr", result.chart_image)
        write_png_preview(out / "windows" / "chart.png", result.chart_image, None)
    write_json(out / "sweep.json", {
        "command": "sweep", "engine": settings.engine, "variant": measurement.service.engine_tag(), "environment": environment.describe(),
        "distance_m": viewpoint.distance_m, "angle_deg": viewpoint.angle_deg,
        "lengths_mm": list(lengths), "spp": result.spp, "chart_spp": result.chart_spp,
        "seed": result.seed, "max_depth": result.max_depth, "quality": quality.name,
        "noise_constant": result.noise_constant, "estimator": settings.estimator,
        "settings": settings.as_dict(), "renders": result.renders, "cache_hits": result.cache_hits,
        "noise_target_de00": quality.noise_target_de00,
        "noise_de00_measured": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}
                                for row in result.noise_de00],
        "window_px": [list(w) for w in result.window_px], "chart_window_px": list(result.chart_window_px),
        "correction": {"method": result.correction.method, "target": args.chart or "datasheet",
                       "residual_delta_e_mean": float(result.correction.residual_delta_e.mean())},
        "seconds": {k: (round(v, 3) if isinstance(v, float) else [round(x, 3) for x in v])
                    for k, v in result.seconds.items()},
    })
    total = result.seconds["total"]
    print(f"{environment.name} d={viewpoint.distance_m:g} m theta={viewpoint.angle_deg:g} deg: "
          f"{len(lengths)} lengths at {result.spp} spp in {total:.1f} s, measured noise dE00 <= "
          f"{result.max_noise_de00:.3f} (target {quality.noise_target_de00:g}); {result.renders} renders, "
          f"{result.cache_hits} cache hits -> {out / 'lab.csv'}")
    return 0
