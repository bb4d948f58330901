"""The cost of the sensitivity study for the demo's six 0 deg viewpoints (issue 24).

The demo's experiment (``grasspixel.commands.demo.demo_experiment``: thin model, 16 spp, the tiff
estimator, 21 lengths) at (1, 2, 3 m, 0 deg) in the ISO booth and the classroom, every parameter of
the twin that applies there at its plausible range, the study's default sampling (or the options):
the plan of ``grasspixel sensitivity`` (sweeps and renders at most, before the render cache), and,
with ``--measure``, the wall time of one nominal sweep at one viewpoint (an empty cache: the chart
included) to turn it into minutes.

Usage::

    python bench/sensitivity.py
    GRASSPIXEL_DRJIT_THREADS=1 python bench/sensitivity.py --measure classroom,3,0

Prints one JSON document and a readable line.
"""

from __future__ import annotations

import argparse
import json
import time


def _config(trajectories: int, base_samples: int, sobol_parameters: int):
    from pathlib import Path

    from grasspixel.commands.demo import demo_experiment
    from grasspixel.experiment.config import parse_experiment

    data = demo_experiment()
    data["viewpoints"]["angles_deg"] = [0.0]
    data.pop("synthetic_reference")
    data.pop("calibration")
    data["uncertainty"] = {"morris_trajectories": trajectories, "sobol_base_samples": base_samples,
                           "sobol_parameters": sobol_parameters}
    return parse_experiment(data, Path("."))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trajectories", type=int, default=10, help="Morris trajectories (default 10)")
    parser.add_argument("--base-samples", type=int, default=64, help="Saltelli's N (default 64)")
    parser.add_argument("--sobol-parameters", type=int, default=4, help="parameters going on to Sobol (default 4)")
    parser.add_argument("--measure", default=None, metavar="ENV,D,THETA",
                        help="time one nominal sweep at this viewpoint (e.g. classroom,3,0)")
    args = parser.parse_args()

    from grasspixel.commands.sensitivity import baselines, study_ranges
    from grasspixel.uncertainty.simulators import SweepSimulator
    from grasspixel.uncertainty.study import study_plan

    config = _config(args.trajectories, args.base_samples, args.sobol_parameters)
    simulator = SweepSimulator(baselines(config), config.lengths_mm)
    ranges = study_ranges(config, simulator)
    first = next(iter(ranges))
    plan = study_plan(list(ranges.values()), config.uncertainty.settings, simulator.renders_per_simulation(first))
    result = {
        "viewpoints": [{"environment": k[0], "distance_m": k[1], "angle_deg": k[2],
                        "parameters": [n for n, r in v.items() if not r.held], "sweeps_at_most": n}
                       for (k, v), n in zip(ranges.items(), plan.simulations_per_viewpoint)],
        "sweeps_at_most": plan.simulations, "renders_per_sweep": plan.renders_per_simulation,
        "renders_at_most": plan.renders, "settings": vars(args),
    }
    if args.measure:
        environment, distance, angle = args.measure.split(",")
        key = (environment, float(distance), float(angle))
        start = time.perf_counter()
        simulator.lab_series({}, key)
        seconds = time.perf_counter() - start
        result.update(seconds_per_sweep=seconds, renders_in_sweep=simulator.renders, minutes=plan.minutes(seconds))
    print(json.dumps(result, indent=2))
    line = (f"{plan.viewpoints} viewpoints: {plan.simulations} sweeps, {plan.renders} renders at most "
            f"({plan.renders_per_simulation} per sweep)")
    if "minutes" in result:
        line += f"; {result['seconds_per_sweep']:.1f} s per sweep -> {result['minutes']:.0f} min"
    print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
