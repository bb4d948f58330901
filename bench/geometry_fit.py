"""Fit the pixel's free geometry to the paper's real data: Table 4's shape and dE00(0, 15) >= 12.

The objective (smaller is better) of a design, with the *calibrated* materials fixed (the demo's
hidden materials, which the demo's calibration recovers; the scattering colours are not fitted
here, that is calibration's job):

    J = sum_n ((L_n - c_n) / 0.75)^2  +  sum_views (max(0, 12 - dE00(0, 15)) / 1.0)^2

- ``L_n`` (n = 1, 2, 3): where the twin's curve dE00(0, L) / dE00(0, 15) reaches n / 4 at
  (classroom, 3 m, 0 deg), measured on the measurement path's default crop (``--window measured``:
  the largest centred square inside the pixel as it is seen with its grass, ``measure.crop``;
  ``seen`` its bounding box, on which the geometry was fitted; ``top`` the square inside the
  projected foundation top, which the green above the yellow tips leaves), interpolated
  between the rendered lengths
  (:data:`grasspixel.calibrate.shape.FIT_LENGTHS_MM`); ``c_n``: the middle of Table 4's real list of
  level n (9.00, 11.625, 13.125 mm); one mapping step (0.75 mm) is the unit.
- ``views``: the views where the mapping needs dE00(0, 15) >= 12; during the fit only the Table 4
  view (the flattest, 25 deg, and the least contrast of the six), ``--check`` renders all six.

Renders are the thin-translucent model at ``--spp`` (16) with one seed for every design (common
random numbers), so designs are compared with the same noise. The optimiser is Nelder-Mead on
the parameters scaled to their ranges, a few evaluations (``--evaluations``).

Usage::

    python bench/geometry_fit.py --evaluations 12            # fit, from the current defaults
    python bench/geometry_fit.py --evaluate '{"yellow_lean_mm": 2.0}'   # one design's objective
    python bench/geometry_fit.py --check                     # defaults: dE00(0,15) at the six views

Prints one JSON document (every evaluation: parameters, crossings, dE00, objective; the best) and
one readable line per evaluation.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

import numpy as np

#: The free geometry and its search range: (field, low, high). Every other field keeps its
#: default (Section 3.2's numbers among them).
PARAMETERS = (
    ("yellow_slit_overhang_mm", 0.0, 1.8),
    ("yellow_outer_lean_mm", 0.0, 3.0),
    ("yellow_tip_scale", 0.45, 0.9),
)

STEP_MM = 0.75

#: Parameters of the experiment rather than the design (the pixel's height above the floor).
SCENE_PARAMETERS = ("pixel_top_height_m",)


def calibrated_materials(model: str = "thin"):
    """The demo's hidden materials (what its calibration recovers), as GrassMaterials."""
    from grasspixel.commands.demo import demo_experiment
    from grasspixel.scene import GrassMaterials

    hidden = demo_experiment()["synthetic_reference"]
    return GrassMaterials(yellow_scattering_color=tuple(hidden["yellow"]),
                          green_scattering_color=tuple(hidden["green"]), model=model)


def targets_mm() -> np.ndarray:
    from grasspixel.mapping.shape import TABLE4_REAL_LISTS_MM

    return np.array([0.5 * (min(v) + max(v)) for _, v in sorted(TABLE4_REAL_LISTS_MM.items())])


def evaluate(changes: dict, spp: int, views=None, model: str = "thin", window: str = "measured") -> dict:
    """Objective and measurements of the default design with ``changes``."""
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.calibrate.shape import measure_shape
    from grasspixel.mapping.shape import MAPPABLE_DELTA_E, TABLE4_VIEW

    changes = dict(changes)
    scene = {k: changes.pop(k) for k in list(changes) if k in SCENE_PARAMETERS}
    design = dataclasses.replace(GrassPixelDesign(), **changes)
    changes.update(scene)
    materials = calibrated_materials(model)
    room, distance, angle = TABLE4_VIEW
    shape = measure_shape(design, materials, room, distance, angle, spp=spp, window=window, **scene)
    crossings = shape.crossings_mm
    shape_term = float(np.sum(((np.nan_to_num(crossings, nan=15.0) - targets_mm()) / STEP_MM) ** 2))
    contrasts = {f"{room}:{distance:g}:{angle:g}": shape.delta_e_ends}
    for view in views or ():
        if view == TABLE4_VIEW:
            continue
        other = measure_shape(design, materials, view[0], view[1], view[2], lengths_mm=(0.0, 15.0), spp=spp,
                              window=window, **scene)
        contrasts[f"{view[0]}:{view[1]:g}:{view[2]:g}"] = other.delta_e_ends
    contrast_term = float(sum(max(0.0, MAPPABLE_DELTA_E - v) ** 2 for v in contrasts.values()))
    return {"changes": changes, "objective": shape_term + contrast_term, "shape_term": shape_term,
            "contrast_term": contrast_term, "crossings_mm": np.round(crossings, 3).tolist(),
            "targets_mm": targets_mm().tolist(), "delta_e_ends": {k: round(v, 3) for k, v in contrasts.items()},
            "share": np.round(shape.share, 3).tolist(), "lengths_mm": shape.lengths_mm.tolist(),
            "seconds": round(shape.seconds, 1)}


def draw_curves(path: str, room: str, spp: int, model: str, window: str) -> int:
    """The curve dE00(0, L) / dE00(0, 15) of the default design at the paper's 12 viewpoints."""
    from pathlib import Path

    from grasspixel.fileio import atomic_path
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.calibrate.shape import measure_shape
    from grasspixel.mapping.shape import TABLE4_REAL_LISTS_MM, TABLE4_VIEW
    from grasspixel.report.figures import figure_share_curves, render_figure
    from grasspixel.scene.camera import PAPER_VIEWPOINTS
    from grasspixel.tables import LabSeries

    series, rows = {}, []
    for view in PAPER_VIEWPOINTS:
        shape = measure_shape(GrassPixelDesign(), calibrated_materials(model), room, view.distance_m,
                              view.angle_deg, spp=spp, window=window)
        key = (room, view.distance_m, view.angle_deg)
        series[key] = LabSeries(room, view.distance_m, view.angle_deg, shape.lengths_mm, shape.labs)
        rows.append({"viewpoint": list(key), **shape.to_dict()})
        print(f"{room} d={view.distance_m:g} theta={view.angle_deg:g}: levels {shape.to_dict()['crossings_mm']} mm, "
              f"dE00(0,15) {shape.delta_e_ends:.1f}", file=sys.stderr, flush=True)
    png, _ = render_figure(figure_share_curves(room, {"CG": series}, TABLE4_REAL_LISTS_MM, TABLE4_VIEW))
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(png)
    print(json.dumps({"bench": "geometry_fit --curves", "room": room, "spp": spp, "model": model,
                      "window": window, "viewpoints": rows}, indent=1))
    return 0


def _line(record: dict) -> str:
    changes = ", ".join(f"{k}={v:.3g}" for k, v in record["changes"].items()) or "defaults"
    ends = ", ".join(f"{k} {v:.1f}" for k, v in record["delta_e_ends"].items())
    return (f"J={record['objective']:.2f} (shape {record['shape_term']:.2f}, contrast {record['contrast_term']:.2f}) "
            f"levels {record['crossings_mm']} vs {record['targets_mm']} mm; dE00(0,15) {ends}; [{changes}]")


def main(argv=None) -> int:
    from grasspixel.calibrate.shape import SHAPE_WINDOWS

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--evaluations", type=int, default=12, help="Nelder-Mead evaluations (fit)")
    parser.add_argument("--evaluate", default=None, help="JSON of GrassPixelDesign changes: one evaluation")
    parser.add_argument("--check", action="store_true", help="the defaults at all six mappable views")
    parser.add_argument("--model", default="thin")
    parser.add_argument("--window", default="measured", choices=tuple(SHAPE_WINDOWS),
                        help="measured (default): the measurement path's default crop (the square inside "
                        "the pixel as seen); seen: its bounding box; top: the square inside the foundation top")
    parser.add_argument("--out", default=None, help="also write the JSON document here")
    parser.add_argument("--curves", default=None, metavar="PNG",
                        help="draw the curve at the 12 viewpoints of --room (with Table 4) to this PNG")
    parser.add_argument("--room", default="classroom", help="room of --curves (default classroom)")
    args = parser.parse_args(argv)

    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.mapping.shape import MAPPABLE_VIEWS

    started = time.perf_counter()
    records: list[dict] = []

    def run(changes: dict, views=None) -> dict:
        record = evaluate(changes, args.spp, views, args.model, args.window)
        records.append(record)
        print(_line(record), file=sys.stderr, flush=True)
        return record

    if args.curves:
        return draw_curves(args.curves, args.room, args.spp, args.model, args.window)
    if args.check or args.evaluate is not None:
        changes = json.loads(args.evaluate) if args.evaluate else {}
        run(changes, MAPPABLE_VIEWS if args.check else None)
    else:
        from scipy.optimize import minimize

        default = GrassPixelDesign()
        low = np.array([p[1] for p in PARAMETERS])
        high = np.array([p[2] for p in PARAMETERS])
        start = np.array([getattr(default, p[0]) for p in PARAMETERS])
        unit = (np.clip(start, low, high) - low) / (high - low)

        def objective(u):
            values = low + np.clip(u, 0.0, 1.0) * (high - low)
            changes = {name: round(float(v), 4) for (name, _, _), v in zip(PARAMETERS, values)}
            return run(changes)["objective"]

        # the first simplex steps a fifth of each range
        simplex = [unit] + [np.clip(unit + 0.2 * np.eye(len(unit))[i] * (1 if unit[i] < 0.8 else -1), 0, 1)
                            for i in range(len(unit))]
        minimize(objective, unit, method="Nelder-Mead",
                 options={"maxfev": args.evaluations, "initial_simplex": np.array(simplex),
                          "xatol": 0.02, "fatol": 0.05})
    best = min(records, key=lambda r: r["objective"])
    document = {"bench": "geometry_fit", "spp": args.spp, "model": args.model, "window": args.window,
                "parameters": [list(p) for p in PARAMETERS], "evaluations": records, "best": best,
                "seconds": round(time.perf_counter() - started, 1)}
    text = json.dumps(document, indent=1)
    print(text)
    if args.out:
        from grasspixel.fileio import write_json

        write_json(args.out, document)
    print("best: " + _line(best), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
