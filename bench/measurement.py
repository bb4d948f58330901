"""Measurement benchmark: Lab against spp, bias and noise of each estimator, seconds per length.

For each setting (room, model, viewpoint; default (1 m, 0), (2 m, 30), (3 m, 60) in both rooms for
the default and the thin model) and length (``--lengths``, default 0 mm), the one measurement
(:class:`grasspixel.measure.measurement.ViewpointMeasurement`, correction to the datasheet chart,
the paper's crop) is run at each spp of ``--spp`` with ``--seeds`` seeds, with each estimator of
``--estimators`` (``tiff``: today's, clipped pixel means; ``adaptive``: the converged render's):

- ``lab``: the mean Lab over the seeds at each spp, and each seed's;
- ``noise``: the mean dE00 between two seeds' Lab (mean over the seed pairs);
- ``bias``: dE00 between the mean Lab at that spp and the *converged* Lab;
- ``seconds``: wall time per length (renders included, nothing cached between spp levels).

"Converged" is the issue's rule: spp is doubled (the ``adaptive`` estimator, mean over the seeds)
from ``--converge-from`` until two successive doublings agree within ``--converge-tolerance`` dE00
(a tenth of the default preset's target, 0.01), or ``--converge-max`` is reached (then the record
says ``converged: false`` and the last difference). Then, for each preset (draft 0.5, default 0.1
dE00), the spp its noise target alone needs by each estimator's measured noise (noise ~ 1 / sqrt(spp)
from the largest spp measured), and the bias there.

Usage::

    python bench/measurement.py --quick            # thin model, (3 m, 60 deg), booth, 8..512 spp
    python bench/measurement.py --models thin --rooms iso3664,classroom --viewpoints 3:60 \
        --spp 8,32,128,512 --seeds 3 --plot docs/figures/measurement_bias.png

Prints one JSON document and one readable line per setting.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time

import numpy as np


def _pairs(text: str) -> list[tuple[float, float]]:
    return [tuple(float(v) for v in item.split(":")) for item in text.split(",")]  # type: ignore[misc]


def _measure(environment, viewpoint, model, estimator, spp, seed, length, renderer):
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.scene import GrassMaterials

    settings = MeasurementSettings(spp=spp, seed=seed, estimator=estimator)
    measurement = ViewpointMeasurement(environment, viewpoint, settings, materials=GrassMaterials(model=model),
                                       renderer=renderer)
    start = time.perf_counter()
    result = measurement.measure_length(length, top_up=False)
    return result, time.perf_counter() - start


def _level(environment, viewpoint, model, estimator, spp, seeds, length, renderer):
    from grasspixel.color import delta_e00

    labs, seconds, rows = [], [], []
    for seed in seeds:
        result, wall = _measure(environment, viewpoint, model, estimator, spp, seed, length, renderer)
        labs.append(result.lab)
        seconds.append(wall)
        rows.append(result.noise)
    labs = np.array(labs)
    pair = [float(delta_e00(a, b)) for a, b in itertools.combinations(labs, 2)]
    return {"spp": int(spp), "lab_mean": labs.mean(axis=0).round(4).tolist(), "labs": labs.round(4).tolist(),
            "noise_between_seeds": float(np.mean(pair)) if pair else math.nan,
            "noise_reported": float(np.mean([r["total"] for r in rows])),
            "bright_pixels": rows[0].get("bright_pixels"), "bright_spp": rows[0].get("bright_spp"),
            "seconds_per_length": float(np.mean(seconds))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="thin model, booth, (3 m, 60 deg), 8..512 spp, 2 seeds")
    parser.add_argument("--rooms", default="iso3664,classroom")
    parser.add_argument("--models", default="subsurface,thin")
    parser.add_argument("--viewpoints", default="1:0,2:30,3:60", help="d:theta,...")
    parser.add_argument("--lengths", default="0", help="comma list of mm")
    parser.add_argument("--spp", default="8,16,32,64,128,256,512,1024,2048,4096,8192")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--estimators", default="tiff,adaptive")
    parser.add_argument("--converge-from", type=int, default=1024)
    parser.add_argument("--converge-max", type=int, default=16384)
    parser.add_argument("--converge-tolerance", type=float, default=0.01)
    parser.add_argument("--json", default=None, help="also write the JSON here")
    parser.add_argument("--plot", default=None, help="write a PNG of Lab and bias against spp")
    args = parser.parse_args(argv)
    if args.quick:
        args.rooms, args.models, args.viewpoints = "iso3664", "thin", "3:60"
        args.spp, args.seeds, args.converge_from, args.converge_max = "8,32,128,512", 2, 512, 2048

    from grasspixel.color import delta_e00
    from grasspixel.render.backend import active_variant, ensure_mitsuba
    from grasspixel.render.engine import Renderer
    from grasspixel.render.quality import QUALITY_PRESETS
    from grasspixel.scene import Viewpoint, environment_from_name

    ensure_mitsuba()
    renderer = Renderer(max_scenes=2)
    spps = [int(v) for v in args.spp.split(",")]
    seeds = list(range(1, args.seeds + 1))
    estimators = args.estimators.split(",")
    settings_out = []
    for room, model, (distance, angle), length in itertools.product(
            args.rooms.split(","), args.models.split(","), _pairs(args.viewpoints),
            [float(v) for v in args.lengths.split(",")]):
        environment, viewpoint = environment_from_name(room), Viewpoint(distance, angle)
        record = {"room": room, "model": model, "distance_m": distance, "angle_deg": angle, "length_mm": length}
        # the converged Lab: doubling spp until two doublings agree
        spp, previous, history = args.converge_from, None, []
        while True:
            level = _level(environment, viewpoint, model, "adaptive", spp, seeds, length, renderer)
            history.append(level)
            print(f"  converge {room} {model} ({distance:g}, {angle:g}) {spp} spp: {level['lab_mean']}",
                  file=sys.stderr, flush=True)
            if previous is not None:
                change = float(delta_e00(previous["lab_mean"], level["lab_mean"]))
                level["change_from_half"] = change
                if change <= args.converge_tolerance or spp * 2 > args.converge_max:
                    break
            previous, spp = level, spp * 2
        converged = np.array(history[-1]["lab_mean"])
        record["converged"] = {"lab": converged.round(4).tolist(), "spp": history[-1]["spp"],
                               "agreed": bool(history[-1].get("change_from_half", math.inf) <= args.converge_tolerance),
                               "last_change_de00": history[-1].get("change_from_half"), "levels": history}
        for estimator in estimators:
            levels = []
            for spp in spps:
                level = _level(environment, viewpoint, model, estimator, spp, seeds, length, renderer)
                level["bias_de00"] = float(delta_e00(level["lab_mean"], converged))
                # the bias is known to within the mean's noise (noise between two seeds / sqrt(2 n))
                level["bias_uncertainty_de00"] = level["noise_between_seeds"] / math.sqrt(2 * len(seeds))
                levels.append(level)
                print(f"  {estimator:8s} {spp:5d} spp: Lab {level['lab_mean']} bias {level['bias_de00']:.3f} "
                      f"noise {level['noise_between_seeds']:.3f} {level['seconds_per_length']:.1f} s",
                      file=sys.stderr, flush=True)
            top = levels[-1]
            presets = {}
            for name in ("draft", "default"):
                goal = QUALITY_PRESETS[name].noise_target_de00
                need = top["spp"] * (top["noise_between_seeds"] / goal) ** 2
                near = min(levels, key=lambda row: abs(math.log(row["spp"] / max(need, 1.0))))
                presets[name] = {"noise_target_de00": goal, "spp_for_noise": math.ceil(need),
                                 "nearest_spp_measured": near["spp"], "bias_there_de00": near["bias_de00"],
                                 "meets_target": bool(near["bias_de00"] <= goal)}
            record[estimator] = {"levels": levels, "presets": presets}
        settings_out.append(record)
        line = "; ".join(f"{e}: bias at {spps[0]}/{spps[-1]} spp {record[e]['levels'][0]['bias_de00']:.2f}/"
                         f"{record[e]['levels'][-1]['bias_de00']:.2f}" for e in estimators)
        print(f"{room} {model} d={distance:g} theta={angle:g} L={length:g}: converged {converged.round(2).tolist()} "
              f"({record['converged']['spp']} spp, agreed {record['converged']['agreed']}); {line}", flush=True)
    result = {"variant": active_variant(), "command": " ".join(["python", "bench/measurement.py", *(argv or sys.argv[1:])]),
              "seeds": seeds, "spp": spps, "settings": settings_out}
    text = json.dumps(result, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w") as handle:
            handle.write(text)
    if args.plot:
        _plot(result, args.plot)
    return 0


def _plot(result: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    settings = result["settings"]
    figure, axes = plt.subplots(1, len(settings), figsize=(4.2 * len(settings), 3.4), squeeze=False)
    for axis, record in zip(axes[0], settings):
        for estimator, style in (("tiff", "o-"), ("adaptive", "s-")):
            if estimator not in record:
                continue
            levels = record[estimator]["levels"]
            axis.errorbar([row["spp"] for row in levels], [row["bias_de00"] for row in levels],
                          yerr=[row["bias_uncertainty_de00"] for row in levels], fmt=style, label=estimator, capsize=2)
        for name, goal in (("draft", 0.5), ("default", 0.1)):
            axis.axhline(goal, color="grey", lw=0.8, ls="--")
            axis.text(axis.get_xlim()[0] if False else 8, goal * 1.05, name, fontsize=7, color="grey")
        axis.set_xscale("log", base=2)
        axis.set_yscale("log")
        axis.set_xlabel("spp")
        axis.set_ylabel("|Lab - converged| dE00")
        axis.set_title(f"{record['room']} {record['model']} ({record['distance_m']:g} m, {record['angle_deg']:g} deg)",
                       fontsize=8)
        axis.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=120)


if __name__ == "__main__":
    raise SystemExit(main())
