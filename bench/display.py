"""Benchmark: an 8 x 8 display frame at the measurement's draft quality against one pixel's window (issue 26).

Each case runs in a process of its own, so that its peak memory is its own: the resident set's peak
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``; tracemalloc sees only Python's allocations, not
Mitsuba's meshes, acceleration structures and kernels). Every process first prepares the viewpoint's
measurement (pilot renders, chart), which the first one renders into a render cache in a temporary
folder and the others read from it; that preparation is measured on its own (``prepare``) and the
case afterwards (``seconds``, its renders traced, never read from the cache; and the peak of the
whole process):

- ``baseline``: the preparation only (the peak of a process that renders nothing more);
- ``pixel``: one pixel's window at 7.5 mm, measured as a sweep measures a length (the estimator's parts);
- ``display``: the 8 x 8 display (4 x 1 modules of 2 x 8 pixels, 110 mm pitch) showing a four-level
  image (gray 0, 85, 170, 255 in 2 x 2 pixel blocks), one blade seed: four distinct lengths; its 64
  crops at the measurement's spp (``crops_seconds``) and its picture at
  :data:`grasspixel.display.render.PICTURE_SPP` (``picture_seconds``);
  ``window_over_crops_samples`` is what the whole window at the crops' spp would cost over the crops;
- ``display-seeds``: the same with ``blade_seed_per_pixel`` (64 distinct yellow and green meshes:
  what the display would hold without any sharing of the grass).

The table is the linear 8-bit table of a line between two colours (only its lengths matter here).

Usage::

    GRASSPIXEL_DRJIT_THREADS=1 python bench/display.py                  # every case, iso3664, 3 m, 0 deg
    GRASSPIXEL_DRJIT_THREADS=1 python bench/display.py --cases pixel display --json out.json

Prints one JSON document on stdout (and to ``--json``) and a readable line per case on stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = ("baseline", "pixel", "display", "display-seeds")


def _measurement(args):
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.render.cache import RenderCache
    from grasspixel.scene import Viewpoint

    settings = MeasurementSettings(quality=args.quality, seed=0)
    return ViewpointMeasurement(args.environment, Viewpoint(args.distance_m, args.angle_deg), settings,
                                cache=RenderCache(args.cache))


def _lut(measurement):
    import numpy as np

    from grasspixel.tables import LutTable

    levels = np.arange(256)
    lengths = levels * 15.0 / 255
    labs = np.outer(1 - levels / 255, [70.0, -8.0, 51.0]) + np.outer(levels / 255, [67.0, -19.0, 37.0])
    return LutTable(measurement.environment.name, measurement.viewpoint.distance_m, measurement.viewpoint.angle_deg,
                    lengths, labs, labs, np.zeros(256), np.zeros(256))


def _image():
    import numpy as np

    from grasspixel.display import GrayImage

    blocks = np.array([[0, 85, 170, 255], [255, 170, 85, 0], [85, 0, 255, 170], [170, 255, 0, 85]])
    return GrayImage(Path("four-levels"), np.kron(blocks, np.ones((2, 2), dtype=np.int64)), 255)


def _worker(case: str, args) -> dict:
    from grasspixel.experiment.distributed import apply_drjit_threads

    threads = apply_drjit_threads()
    start = time.perf_counter()
    measurement = _measurement(args)
    spp, _ = measurement.window_spp()
    measurement.corrections()
    from grasspixel.render.cache import RenderCache

    # the case's own renders are traced, not read from the cache of an earlier run
    measurement.service.cache = RenderCache(enabled=False, memory_entries=0)
    prepared = time.perf_counter() - start
    start = time.perf_counter()
    result = {"case": case, "prepare_seconds": round(prepared, 2), "spp": spp, "drjit_threads": threads}
    if case == "pixel":
        length = measurement.measure_length(7.5)
        x0, y0, x1, y1 = length.window_px
        result.update(window_px=list(length.window_px), pixels=(x1 - x0) * (y1 - y0),
                      vertices=sum(len(m.vertices) for m in measurement.scene(7.5).geometry.parts.values()))
    elif case.startswith("display"):
        from grasspixel.display import DisplaySpec, render_display

        spec = DisplaySpec((4, 1), (2, 8), 110.0, blade_seed_per_pixel=case == "display-seeds")
        done: list[float] = []
        frame = render_display([_image()], _lut(measurement), spec, measurement,
                               on_part=lambda: done.append(time.perf_counter()))[0]
        x0, y0, x1, y1 = frame.window_px
        crops = [(c[2] - c[0]) * (c[3] - c[1]) for c in frame.pixel_windows_px]
        result.update(crops_seconds=round(done[-2] - start, 2), picture_seconds=round(done[-1] - done[-2], 2),
                      picture_spp=frame.picture_spp, crop_pixels=sum(crops),
                      # what the whole window at the crops' spp would cost, in samples, over the crops'
                      window_over_crops_samples=round((x1 - x0) * (y1 - y0) / sum(crops), 1))
        result.update(window_px=list(frame.window_px), pixels=(x1 - x0) * (y1 - y0), vertices=frame.vertices,
                      triangles=frame.triangles, distinct_lengths=len(set(frame.length_mm.ravel().tolist())),
                      max_noise_de00=round(float(frame.noise_de00.max()), 3))
    result["seconds"] = round(time.perf_counter() - start, 2)
    result["peak_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)
    return result


def _line(r: dict) -> str:
    extra = f", {r['distinct_lengths']} lengths" if "distinct_lengths" in r else ""
    what = f"{r.get('pixels', 0)} px window, {r.get('vertices', 0)} vertices held{extra}"
    what = "preparation only" if r["case"] == "baseline" else what
    split = (f"; {r['crops_seconds']:.1f} s for the 64 crops, {r['picture_seconds']:.1f} s for the picture at "
             f"{r['picture_spp']} spp" if "crops_seconds" in r else "")
    return (f"{r['case']}: {r['seconds']:.1f} s ({what}) at {r['spp']} spp{split}, peak RSS {r['peak_rss_mb']:.0f} MB "
            f"(prepare {r['prepare_seconds']:.1f} s)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    parser.add_argument("--environment", default="iso3664")
    parser.add_argument("--distance-m", type=float, default=3.0)
    parser.add_argument("--angle-deg", type=float, default=0.0)
    parser.add_argument("--quality", default="draft")
    parser.add_argument("--cache", default=None, help="render cache folder (default: a temporary one)")
    parser.add_argument("--json", default=None)
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(_worker(args.worker, args)))
        return 0
    with tempfile.TemporaryDirectory(prefix="grasspixel-bench-display-") as folder:
        cache = args.cache or folder
        results = []
        for case in ["baseline"] + [c for c in args.cases if c != "baseline"]:
            command = [sys.executable, __file__, "--worker", case, "--environment", args.environment,
                       "--distance-m", str(args.distance_m), "--angle-deg", str(args.angle_deg),
                       "--quality", args.quality, "--cache", cache]
            done = subprocess.run(command, capture_output=True, text=True, env=dict(os.environ))
            if done.returncode != 0:
                print(done.stderr, file=sys.stderr)
                return done.returncode
            results.append(json.loads(done.stdout.strip().splitlines()[-1]))
            print(_line(results[-1]), file=sys.stderr, flush=True)
    document = {"benchmark": "display", "environment": args.environment, "distance_m": args.distance_m,
                "angle_deg": args.angle_deg, "quality": args.quality, "cases": results}
    text = json.dumps(document, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
