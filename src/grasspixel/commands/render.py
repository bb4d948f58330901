"""``grasspixel render``: one view of the grass pixel, full frame or its measured windows.

Writes, for each rendered image (``frame``, or the ``pixel`` and ``chart`` windows), an OpenEXR
(float32 linear ACEScg), a 16-bit TIFF (linear ACEScg; the value stored as 65535 is a power of
two above the image's peak, recorded in the TIFF, the paper's format) and a PNG
preview (display sRGB, for looking only), plus ``render.json`` (what was rendered and how).
"""

from __future__ import annotations

from grasspixel.commands._options import add_renamed_option

import argparse
import time
from pathlib import Path

from grasspixel.errors import InputError
from grasspixel.render.quality import QUALITY_PRESETS
from grasspixel.render.service import DEFAULT_ENGINE, ENGINES
# the close-up camera lives in the scene stage (a run's close-ups use it too)
from grasspixel.scene.camera import (CLOSEUP_DISTANCE_M, CLOSEUP_ELEVATION_DEG,  # noqa: F401
                                     CLOSEUP_FOCAL_LENGTH_MM, closeup_view)
from grasspixel.scene.materials import MATERIAL_MODELS

__all__ = ["register", "run", "add_view_arguments", "add_sampling_arguments", "add_engine_argument",
           "materials_from_args", "closeup_view"]


def add_view_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments shared by ``render`` and ``sweep``: environment, viewpoint, materials."""
    parser.add_argument("--environment", default="iso3664",
                        help="iso3664 | classroom | park | PATH of an HDRI (default iso3664)")
    parser.add_argument("--distance-m", type=float, default=1.0, help="horizontal distance d in m (default 1)")
    parser.add_argument("--angle-deg", type=float, default=0.0,
                        help="azimuth theta in deg: 0 across the slits, 90 along them (default 0)")
    parser.add_argument("--yellow", default="1,1,0",
                        help="yellow grass scattering color R,G,B in [0, 2] (default 1,1,0)")
    parser.add_argument("--green", default="0.5,1,0.5",
                        help="green grass scattering color R,G,B in [0, 2] (default 0.5,1,0.5)")
    parser.add_argument("--model", default="subsurface", choices=MATERIAL_MODELS,
                        help="grass material model: subsurface (default, Table 2) | refractive | thin (cheaper)")


def add_engine_argument(parser: argparse.ArgumentParser, default: str | None = DEFAULT_ENGINE) -> None:
    """``--engine``: the render engine, a name of :data:`grasspixel.render.service.ENGINES`."""
    shown = f"default {default}" if default else "default: the experiment's [render] engine, else mitsuba"
    parser.add_argument("--engine", default=default, choices=tuple(ENGINES),
                        help=f"render engine: {' | '.join(ENGINES)} ({shown})")


def add_sampling_arguments(parser: argparse.ArgumentParser) -> None:
    """``--spp``, ``--quality``, ``--seed``, ``--max-depth``, ``--engine``."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--spp", type=int, default=None, help="samples per pixel (default: from --quality)")
    group.add_argument("--quality", default="default", choices=tuple(QUALITY_PRESETS),
                       help="noise target preset (default: default)")
    parser.add_argument("--seed", type=int, default=0, help="sampler seed (default 0)")
    parser.add_argument("--max-depth", type=int, default=None, help="path depth (default: the materials' own, deep for sub-surface scattering)")
    add_engine_argument(parser)


def materials_from_args(args: argparse.Namespace):
    """GrassMaterials from ``--yellow`` and ``--green`` (validated to [0, 2])."""
    from grasspixel.measure.sweep import parse_rgb
    from grasspixel.scene import GrassMaterials

    yellow = parse_rgb(args.yellow, "--yellow")
    green = parse_rgb(args.green, "--green")
    model = getattr(args, "model", "subsurface")
    if model not in MATERIAL_MODELS:
        raise InputError(f"--model: {model!r}; allowed: {', '.join(MATERIAL_MODELS)}")
    return GrassMaterials(yellow_scattering_color=yellow, green_scattering_color=green, model=model)


def check_viewpoint_args(args: argparse.Namespace):
    """A Viewpoint from ``--distance-m`` and ``--angle-deg``, by the one reader of viewpoints
    (:func:`grasspixel.scene.camera.read_viewpoint`: the rules of ``grasspixel.validation.RULES``)."""
    from grasspixel.scene.camera import read_viewpoint

    return read_viewpoint({"distance_m": args.distance_m, "angle_deg": args.angle_deg}, "options",
                          names={"distance_m": "--distance-m", "angle_deg": "--angle-deg"})


def check_sampling_args(args: argparse.Namespace):
    """The Quality, and checks of ``--spp``, ``--seed``, ``--max-depth``."""
    from grasspixel.render.quality import get_quality

    from grasspixel.validation import check_quantity

    quality = get_quality(args.quality)
    if args.spp is not None:
        check_quantity("spp", "--spp", args.spp)
    check_quantity("seed", "--seed", args.seed)
    if args.max_depth is not None and not (args.max_depth >= 1 or args.max_depth == -1):
        raise InputError(f"--max-depth: {args.max_depth!r} must be >= 1 (or -1 for unlimited)")
    return quality


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "render", help="render one view (full frame or the pixel and chart windows) to EXR, TIFF, PNG",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_view_arguments(parser)
    parser.add_argument("--length-mm", type=float, default=0.0, help="green grass length in mm (default 0)")
    parser.add_argument("--full-frame", action="store_true", help="render the whole 2470 x 1636 frame")
    parser.add_argument("--closeup", action="store_true",
                        help="a close oblique full-frame picture of the pixel (90 mm lens, 0.2 m away, "
                             "at --angle-deg and --closeup-elevation-deg; --distance-m is not used)")
    parser.add_argument("--closeup-elevation-deg", type=float, default=CLOSEUP_ELEVATION_DEG,
                        help="with --closeup: camera elevation above the pixel's horizon (default 35)")
    parser.add_argument("--windows", default="pixel,chart",
                        help="windows to render without --full-frame: pixel, chart or both (default pixel,chart)")
    add_sampling_arguments(parser)
    add_renamed_option(parser, "--exposure-stops", "--exposure", dest="exposure", default="auto",
                       help="PNG preview exposure in stops, or auto (mean luminance to 18 %%) (default auto)")
    parser.add_argument("--blend", default=None, metavar="NAME",
                        help="with --engine cycles: also write the exact Cycles scene as NAME.blend in --out")
    parser.add_argument("--out", required=True, help="output folder")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from grasspixel.fileio import check_writable_dir

    # Everything is validated and built before any rendering or writing.
    viewpoint = check_viewpoint_args(args)
    closeup = getattr(args, "closeup", False)
    camera = None
    if closeup:
        viewpoint, camera = closeup_view(args.angle_deg, args.closeup_elevation_deg, name="--closeup-elevation-deg")
    quality = check_sampling_args(args)
    materials = materials_from_args(args)
    _check_length(args)
    windows = [w.strip() for w in args.windows.split(",") if w.strip()]
    if not args.full_frame and (not windows or any(w not in ("pixel", "chart") for w in windows)):
        raise InputError(f"--windows: {args.windows!r}; allowed: pixel, chart, or pixel,chart")
    exposure = _preview_exposure(args.exposure)
    blend = _blend_path(args)
    check_writable_dir(args.out, "--out")
    scene = _scene_from_args(args, viewpoint, materials, camera)
    jobs = _jobs(scene, closeup, args.full_frame, windows)
    return _render_and_write(args, scene, quality, jobs, exposure, blend)


def _check_length(args: argparse.Namespace) -> None:
    from grasspixel.validation import check_quantity

    check_quantity("length_mm", "--length-mm", args.length_mm)


def _preview_exposure(text: str) -> float | None:
    if text == "auto":
        return None
    try:
        return float(text)
    except ValueError:
        raise InputError(f"--exposure-stops: {text!r} is not a number of stops or auto") from None


def _blend_path(args: argparse.Namespace) -> Path | None:
    """``--blend NAME``: only with the Cycles engine, a ``.blend`` file name written inside ``--out``."""
    if args.blend is None:
        return None
    if args.engine != "cycles":
        raise InputError(f"--blend: {args.blend!r} needs --engine cycles (the .blend is the Cycles scene), "
                         f"got --engine {args.engine}")
    path = Path(args.blend)
    if path.suffix.lower() != ".blend" or path.name != args.blend or path.name.startswith("."):
        raise InputError(f"--blend: {args.blend!r} must be a file name ending in .blend (it is written in --out)")
    return Path(args.out) / path.name


def _scene_from_args(args: argparse.Namespace, viewpoint, materials, camera):
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import build_scene, environment_from_name

    environment = environment_from_name(args.environment)
    if camera is not None:
        return build_scene(GrassPixelDesign(), args.length_mm, viewpoint, environment, materials, chart=None,
                           camera=camera)
    return build_scene(GrassPixelDesign(), args.length_mm, viewpoint, environment, materials)


def _jobs(scene, closeup: bool, full_frame: bool, windows: list[str]) -> list[tuple[str, tuple | None]]:
    """(name, window or None for the full frame) of every image to render."""
    if closeup:
        return [("closeup", None)]
    if full_frame:
        return [("frame", None)]
    jobs: list[tuple[str, tuple | None]] = []
    if "pixel" in windows:
        jobs.append(("pixel", tuple(int(v) for v in scene.pixel_window_px)))
    if "chart" in windows:
        jobs.append(("chart", tuple(int(v) for v in scene.chart_window_px)))
    return jobs


def _render_and_write(args: argparse.Namespace, scene, quality, jobs, exposure, blend) -> int:
    from grasspixel.fileio import write_json
    from grasspixel.render.output import auto_tiff_scale, write_exr, write_png_preview, write_tiff16
    from grasspixel.render.service import RenderService, path_depth

    service = RenderService(args.engine)
    depth = path_depth(scene, args.max_depth, quality.max_depth, args.engine)
    images, record = {}, []
    for name, window in jobs:
        size = window or service.frame_window(scene)
        spp = args.spp if args.spp is not None else quality.spp_for(size)
        start = time.perf_counter()
        images[name] = service.render_window(scene, window, spp, args.seed, depth)
        record.append({"name": name, "window_px": list(size), "spp": spp,
                       "seconds": round(time.perf_counter() - start, 3)})
    out = Path(args.out)
    for name, image in images.items():
        write_exr(out / f"{name}.exr", image)
        write_tiff16(out / f"{name}.tif", image)
        write_png_preview(out / f"{name}.png", image, exposure)
    if blend is not None:
        first_name, first_window = jobs[0]
        service.engine.write_blend(scene, blend, first_window, record[0]["spp"], args.seed, depth)
    write_json(out / "render.json", {
        "command": "render", "engine": service.engine_name, "variant": service.engine_tag(), "seed": args.seed,
        "max_depth": depth, "length_mm": args.length_mm, "images": record, "scene": scene.describe(),
        "tiff_scale": {name: auto_tiff_scale(image) for name, image in images.items()},
        "preview_exposure_stops": exposure if exposure is not None else "auto",
        "blend": None if blend is None else str(blend),
    })
    for item in record:
        print(f"{item['name']}: {item['window_px']} at {item['spp']} spp in {item['seconds']} s -> {out / item['name']}.exr")
    if blend is not None:
        print(f"Cycles scene -> {blend}")
    return 0
