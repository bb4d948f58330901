"""The cost of the sensitivity study for the demo's six 0 deg viewpoints (issue 24).

The demo's experiment (``grasspixel.commands.demo.demo_experiment``: thin model, 16 spp, the tiff
estimator, 21 lengths) at (1, 2, 3 m, 0 deg) in the ISO booth and the classroom, every parameter of
the twin that applies there at its plausible range, the study's default sampling (or the options):
the plan of ``grasspixel sensitivity`` (sweeps and renders at most, before the render cache), and,
with ``--measure``, the wall time of one nominal simulation at one viewpoint (an empty cache: the
chart included) to turn it into minutes.

``--calibrate`` studies the demo's procedure instead (``[uncertainty] calibrate = true``: the
spectral reference's camera and white balance included, every simulation calibrated to the
reference photographs first, :class:`grasspixel.uncertainty.simulators.CalibratingSimulator`). Its
``--measure`` times the parts of one simulation apart: the reference photographs (made once per
distinct reference and viewpoint, not per simulation), the calibration and the sweep, and estimates
the study as ``simulations x (calibration + sweep) + references x photographs``.

Usage::

    python bench/sensitivity.py
    GRASSPIXEL_DRJIT_THREADS=1 python bench/sensitivity.py --measure classroom,3,0
    GRASSPIXEL_DRJIT_THREADS=1 python bench/sensitivity.py --calibrate --measure classroom,3,0

Prints one JSON document and a readable line.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path


def _config(trajectories: int, base_samples: int, sobol_parameters: int, calibrate: bool):
    from grasspixel.commands.demo import demo_experiment
    from grasspixel.experiment.config import parse_experiment

    data = demo_experiment()
    data["viewpoints"]["angles_deg"] = [0.0]
    if not calibrate:  # the uncalibrated twin: no reference to make
        data.pop("synthetic_reference")
        data.pop("calibration")
    data["uncertainty"] = {"morris_trajectories": trajectories, "sobol_base_samples": base_samples,
                           "sobol_parameters": sobol_parameters, "calibrate": calibrate}
    return parse_experiment(data, Path("."))


def _measure(simulator, key, plan, ranges) -> dict:
    """One nominal simulation at ``key`` with an empty cache, its parts timed apart."""
    from grasspixel.render.cache import RenderCache

    with tempfile.TemporaryDirectory(prefix="grasspixel-bench-") as folder:
        simulator.cache = RenderCache(folder)
        start = time.perf_counter()
        simulator.lab_series({}, key)
        seconds = time.perf_counter() - start
    out = {"seconds_per_simulation": seconds, "renders_in_sweep": simulator.renders,
           "sweep_seconds": simulator.seconds}
    if not hasattr(simulator, "calibrations"):
        out["minutes"] = plan.minutes(seconds)
        return out
    calibration = simulator.calibrations[0]
    photographs = simulator.reference_seconds
    per_simulation = seconds - photographs
    references = sum(simulator.distinct_references(k, r) for k, r in ranges.items())
    out.update(reference_seconds=photographs, calibration_seconds=calibration["seconds"],
               calibration_renders=calibration["renders"], seconds_per_simulation_without_reference=per_simulation,
               references=references,
               minutes=(plan.simulations * per_simulation + references * photographs) / 60.0)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trajectories", type=int, default=10, help="Morris trajectories (default 10)")
    parser.add_argument("--base-samples", type=int, default=64, help="Saltelli's N (default 64)")
    parser.add_argument("--sobol-parameters", type=int, default=4, help="parameters going on to Sobol (default 4)")
    parser.add_argument("--calibrate", action="store_true",
                        help="the calibrating study: the reference's parameters included, each simulation calibrated")
    parser.add_argument("--measure", default=None, metavar="ENV,D,THETA",
                        help="time one nominal simulation at this viewpoint (e.g. classroom,3,0)")
    args = parser.parse_args()

    from grasspixel.commands.sensitivity import make_simulator, plan_of, study_ranges

    config = _config(args.trajectories, args.base_samples, args.sobol_parameters, args.calibrate)
    simulator = make_simulator(config)
    ranges = study_ranges(config, simulator)
    plan = plan_of(simulator, ranges, config.uncertainty.settings)
    result = {
        "viewpoints": [{"environment": k[0], "distance_m": k[1], "angle_deg": k[2],
                        "parameters": [n for n, r in v.items() if not r.held], "sweeps_at_most": n}
                       for (k, v), n in zip(ranges.items(), plan.simulations_per_viewpoint)],
        "calibrating": args.calibrate, "sweeps_at_most": plan.simulations,
        "renders_per_sweep": plan.renders_per_simulation,
        "calibration_renders_per_sweep": plan.calibration_renders_per_simulation,
        "reference_renders": plan.reference_renders, "renders_at_most": plan.renders, "settings": vars(args),
    }
    if args.measure:
        environment, distance, angle = args.measure.split(",")
        result.update(_measure(simulator, (environment, float(distance), float(angle)), plan, ranges))
    print(json.dumps(result, indent=2))
    line = (f"{plan.viewpoints} viewpoints{' (calibrating)' if args.calibrate else ''}: {plan.simulations} sweeps, "
            f"{plan.renders} renders at most ({plan.renders_per_simulation} per sweep")
    line += (f", {plan.calibration_renders_per_simulation} of them the calibration's; {plan.reference_renders} "
             "reference renders)" if args.calibrate else ")")
    if "minutes" in result:
        line += f"; {result['seconds_per_simulation']:.1f} s for one simulation -> {result['minutes']:.0f} min"
    print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
