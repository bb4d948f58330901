"""``grasspixel display IMAGE --lut LUT.csv --out DIR``: a display of grass pixels showing an image.

The display is ``--modules`` (COLUMNSxROWS) modules of ``--module-pixels`` (COLUMNSxROWS) pixels at
``--pitch-mm``; each pixel's green grass stands at the length the control table gives for the
image's gray value (the rows of LUT.csv for the viewpoint of ``--environment``, ``--distance-m`` and
``--angle-deg``), its meshes instanced. The display is rendered as a viewer at that viewpoint sees it
and every pixel is measured in the render, as a single pixel is measured (crop, chart correction,
estimator: its crop rendered at the measurement's spp), against the table's target for its level.
IMAGE may be a folder of images: an animation, one frame each. Writes into DIR, per frame: the picture
(the display's window at ``--picture-spp``, for looking: EXR, linear ACEScg; PNG), ``lengths.csv``
(row, col, gray, length_mm: what a display controller loads), ``pixels.csv`` (measured against
target Lab, dE00) and ``delta_e.png`` (the dE00 map); and ``display.json``. Every input is read and
checked before the first render. See ``docs/display.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from grasspixel.commands._options import add_progress_option
from grasspixel.errors import InputError
from grasspixel.commands.render import add_sampling_arguments, add_view_arguments

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "display", help="render a display of M x N grass pixels showing an image (or a folder: an animation)",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("image", metavar="IMAGE", help="gray image (PNG, TIFF, PGM, BMP), or a folder of them")
    parser.add_argument("--lut", required=True, metavar="LUT.csv", help="control table (grasspixel lut)")
    parser.add_argument("--modules", default="4x1", help="modules, COLUMNSxROWS (default 4x1)")
    parser.add_argument("--module-pixels", default="2x8", help="pixels of one module, COLUMNSxROWS (default 2x8)")
    parser.add_argument("--pitch-mm", type=float, default=110.0,
                        help="pixel centre-to-centre spacing in mm (default 110: the paper's frame)")
    parser.add_argument("--blade-seed-per-pixel", action="store_true",
                        help="each pixel its own random blade placement (default: one for every pixel)")
    parser.add_argument("--length-sigma-mm", type=float, default=0.0,
                        help="standard deviation of a Gaussian error of each pixel's length, mm (default 0)")
    parser.add_argument("--variation-seed", type=int, default=0, help="seed of the length errors (default 0)")
    parser.add_argument("--picture-spp", type=int, default=4,
                        help="spp of the display's picture, for looking (default 4; 0: none; each pixel is measured "
                        "in renders of its own crop at the measurement's spp)")
    add_view_arguments(parser)
    add_sampling_arguments(parser)
    parser.add_argument("--cache", default=None,
                        help="render cache folder (default: $XDG_CACHE_HOME/grasspixel/renders)")
    parser.add_argument("--out", required=True, help="output folder")
    add_progress_option(parser)
    parser.set_defaults(func=run)


def _prepare(args: argparse.Namespace):
    """Every input read and checked: (images, table, spec, measurement). Nothing is rendered."""
    from grasspixel.commands.render import check_sampling_args, check_viewpoint_args, materials_from_args
    from grasspixel.display import DisplaySpec, check_layout, parse_grid, read_gray_images, select_lut
    from grasspixel.fileio import check_writable_dir
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.render.cache import RenderCache, default_cache_dir
    from grasspixel.scene import environment_from_name
    from grasspixel.tables import read_lut_table

    viewpoint = check_viewpoint_args(args)
    quality = check_sampling_args(args)
    if args.picture_spp < 0:
        raise InputError(f"--picture-spp: {args.picture_spp!r} must be a whole number >= 0 (0: no picture)")
    materials = materials_from_args(args)
    spec = DisplaySpec(parse_grid(args.modules, "--modules"), parse_grid(args.module_pixels, "--module-pixels"),
                       args.pitch_mm, args.blade_seed_per_pixel, args.length_sigma_mm, args.variation_seed)
    check_writable_dir(args.out, "--out")
    check_writable_dir(args.cache if args.cache is not None else default_cache_dir(), "--cache")
    environment = environment_from_name(args.environment)
    lut = select_lut(read_lut_table(args.lut), environment.name, viewpoint.distance_m, viewpoint.angle_deg, args.lut)
    images = read_gray_images(args.image, spec.shape)
    settings = MeasurementSettings(quality=quality, spp=args.spp, seed=args.seed, max_depth=args.max_depth,
                                   engine=args.engine)
    measurement = ViewpointMeasurement(environment, viewpoint, settings, materials=materials,
                                       cache=RenderCache(args.cache))
    check_layout(spec, measurement)
    return images, lut, spec, measurement


def run(args: argparse.Namespace) -> int:
    from grasspixel.display import frame_names, render_display, write_frame

    images, lut, spec, measurement = _prepare(args)
    out = Path(args.out)
    names = frame_names(len(images))
    frames, written = [], []
    renders = spec.rows * spec.cols * measurement.settings.part_count + (args.picture_spp > 0)
    with _progress(not args.no_progress, len(images) * renders) as bar:
        for index, ((stem, suffix), image) in enumerate(zip(names, images)):
            bar.frame(f"{stem} ({index + 1} of {len(images)})")
            frame = render_display([image], lut, spec, measurement, on_part=bar.advance, start_frame=index,
                                   picture_spp=args.picture_spp)[0]
            written += write_frame(out, frame, stem, suffix)
            frames.append((stem, frame))
            print(_summary_line(stem, frame), flush=True)
    written.append(_write_record(out, args, lut, spec, measurement, frames))
    for path in written:
        print(f"wrote {path}")
    return 0


class _Bar:
    """A rich progress bar of the frames' renders (a part each), its text naming the frame; or nothing."""

    def __init__(self, progress=None, total: int = 0) -> None:
        self.progress = progress
        self.task = progress.add_task("display", total=total) if progress is not None else None

    def frame(self, text: str) -> None:
        if self.progress is not None:
            self.progress.update(self.task, description=text)

    def advance(self) -> None:
        if self.progress is not None:
            self.progress.advance(self.task)


def _progress(enabled: bool, total: int):
    """A context giving the :class:`_Bar` of ``total`` renders (nothing shown unless ``enabled``)."""
    from contextlib import contextmanager

    @contextmanager
    def bar():
        if not enabled:
            yield _Bar()
            return
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      transient=False) as progress:
            yield _Bar(progress, total)

    return bar()


def _summary_line(stem: str, frame) -> str:
    import numpy as np

    worst = np.unravel_index(int(np.argmax(frame.delta_e00)), frame.delta_e00.shape)
    rows, cols = frame.levels.shape
    return (f"{stem} ({frame.image.path.name}): {cols} x {rows} pixels, {len(np.unique(frame.length_mm))} "
            f"length(s), {frame.vertices} vertices held; dE00 to target mean {float(np.mean(frame.delta_e00)):.2f}, "
            f"largest {float(frame.delta_e00[worst]):.2f} at (row {worst[0]}, col {worst[1]}); measured noise <= "
            f"{float(np.max(frame.noise_de00)):.2f}; {frame.spp} spp, {frame.seconds:.1f} s")


def _write_record(out: Path, args: argparse.Namespace, lut, spec, measurement, frames) -> Path:
    import dataclasses

    import numpy as np

    from grasspixel import __version__
    from grasspixel.fileio import write_json

    correction, _ = measurement.corrections()
    return write_json(out / "display.json", {
        "command": "display", "grasspixel_version": __version__, "engine": measurement.settings.engine,
        "variant": measurement.service.engine_tag(), "lut": str(args.lut), "lut_levels": int(lut.lengths_mm.size),
        "environment": measurement.environment.describe(), "distance_m": measurement.viewpoint.distance_m,
        "angle_deg": measurement.viewpoint.angle_deg, "display": dataclasses.asdict(spec),
        "rows": spec.rows, "cols": spec.cols, "settings": measurement.settings.as_dict(),
        "correction": {"method": correction.method, "residual_delta_e_mean": float(correction.residual_delta_e.mean())},
        "frames": [{"name": stem, "image": str(frame.image.path), "window_px": list(frame.window_px),
                    "spp": frame.spp, "picture_spp": frame.picture_spp, "seconds": round(frame.seconds, 3),
                    "vertices": frame.vertices,
                    "triangles": frame.triangles, "distinct_lengths": int(len(np.unique(frame.length_mm))),
                    "mean_delta_e00": float(np.mean(frame.delta_e00)), "max_delta_e00": float(np.max(frame.delta_e00)),
                    "max_noise_de00": float(np.max(frame.noise_de00)),
                    "noise_de00": np.round(frame.noise_de00, 4).tolist(),
                    "pixel_windows_px": [list(w) for w in frame.pixel_windows_px]} for stem, frame in frames],
        "scene": frames[0][1].scene_description if frames else None,
    })
