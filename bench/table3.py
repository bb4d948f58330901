"""Table 3 of the demo on some of its viewpoints, next to the paper's: the twin against its spectral reference.

Runs ``grasspixel demo``'s own experiment (:func:`grasspixel.commands.demo.demo_experiment`: its
lengths, spp, material model, calibration and synthetic reference) restricted to ``--rooms`` and
the viewpoints ``--distances`` x ``--angles`` (default: the six views (1, 2, 3 m, 0 deg) in both
rooms, where the paper evaluated the mapping, Section 5.3.2), and prints per viewpoint the mean and
maximum dE00 between the calibrated twin and the reference over the lengths (Table 3), the paper's
values at the same viewpoint, dE00(0, 15) of both series and whether every level's chosen length of
the twin lies in the reference's list (the mapping agreement). The full demo (24 viewpoints) takes
about an hour on 2 cores; this is the part a session can afford.

Usage::

    python bench/table3.py --out /tmp/table3
    python bench/table3.py --rooms iso3664 --distances 1,3 --angles 0 --reference rgb --out /tmp/t3
    python bench/table3.py --angles 30,60,90 --step-mm 15 --out /tmp/t3-oblique   # every view calibrates
    python bench/table3.py --rooms iso3664 --angles 0,90 --step-mm 3 --holdout 2:0,1:90,2:90,3:0 --out /tmp/t3-joint

Prints one JSON document and one readable line per viewpoint.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rooms", default="iso3664,classroom")
    parser.add_argument("--distances", default="1,2,3", help="comma list, m")
    parser.add_argument("--angles", default="0", help="comma list, deg")
    parser.add_argument("--reference", default="spectral", choices=("spectral", "rgb"))
    parser.add_argument("--step-mm", type=float, default=None,
                        help="length step (default the demo's, 0.75 mm); 15 renders only the calibration's "
                        "0 and 15 mm: a check that every viewpoint calibrates")
    parser.add_argument("--spp", type=int, default=None, help="the twin's spp (default the demo's)")
    parser.add_argument("--holdout", default=None,
                        help="d:theta pairs held out of a joint calibration on the other viewpoints (joint mode); "
                        "the figure a user needs to decide how many viewpoints to photograph")
    parser.add_argument("--out", required=True, help="results directory (written as by grasspixel run)")
    parser.add_argument("--cache", default=None, help="render cache (default: the user cache)")
    args = parser.parse_args()

    from grasspixel.commands.demo import demo_experiment
    from grasspixel.experiment import parse_experiment
    from grasspixel.experiment.runner import run_experiment
    from grasspixel.report.html import PAPER_TABLE3

    experiment = demo_experiment(reference=args.reference)
    experiment["experiment"]["name"] = "table3"
    experiment["environments"] = [{"preset": room} for room in args.rooms.split(",")]
    experiment["viewpoints"] = dict(experiment["viewpoints"], distances_m=[float(v) for v in args.distances.split(",")],
                                    angles_deg=[float(v) for v in args.angles.split(",")])
    experiment["report"] = {"closeups": False}
    if args.spp is not None:
        experiment["quality"] = dict(experiment["quality"], spp=int(args.spp))
    if args.holdout is not None:
        held = [[float(v) for v in pair.split(":")] for pair in args.holdout.split(",")]
        experiment["calibration"] = dict(experiment["calibration"], mode="joint", holdout=held)
    if args.step_mm is not None:
        experiment["lengths"] = dict(experiment["lengths"], step_mm=float(args.step_mm))
        experiment["mapping"] = dict(experiment["mapping"], levels=min(5, int(round(15.0 / args.step_mm)) + 1))
    out = Path(args.out)
    config = parse_experiment(experiment, out.parent)
    run_experiment(config, out, args.cache, progress=False, command_hint="python bench/table3.py")

    comparison = json.loads((out / "comparison.json").read_text())
    rows = []
    for entry in comparison["comparisons"]:
        key = (entry["environment"], float(entry["distance_m"]), float(entry["angle_deg"]))
        paper = PAPER_TABLE3.get(key)
        rows.append({"environment": key[0], "distance_m": key[1], "angle_deg": key[2],
                     "mean_delta_e": round(entry["mean_delta_e"], 3), "max_delta_e": round(entry["max_delta_e"], 3),
                     "paper_mean": None if paper is None else paper[0], "paper_max": None if paper is None else paper[1],
                     "twin_delta_e_0_15": round(entry["cg_mapping"]["delta_e_ends"], 2),
                     "reference_delta_e_0_15": round(entry["real_mapping"]["delta_e_ends"], 2),
                     "mapping_agrees": bool(entry["all_in_real_lists"]),
                     "held_out": args.holdout is not None and [key[1], key[2]] in held})
    print(json.dumps({"reference": args.reference, "out": str(out), "rows": rows}, indent=1))
    for r in rows:
        paper = "" if r["paper_mean"] is None else f" (paper {r['paper_mean']:.2f} / {r['paper_max']:.2f})"
        print(f"{r['environment']} {r['distance_m']:g} m {r['angle_deg']:g} deg{' (held out)' if r['held_out'] else ''}: mean {r['mean_delta_e']:.2f}, max "
              f"{r['max_delta_e']:.2f}{paper}; dE00(0,15) twin {r['twin_delta_e_0_15']:.1f}, reference "
              f"{r['reference_delta_e_0_15']:.1f}; mapping agrees: {r['mapping_agrees']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
