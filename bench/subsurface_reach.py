"""Benchmark: how near a Cycles sub-surface reading comes to the spectral reference (issue 22 item 3).

The first viewpoint of an experiment file (its spectral reference, its chart correction, its crop;
the reference's photographs are made once and cached) measured at one green length for a list of
yellow scattering colours, the green at the centre of the paper's range, with the Cycles engine in
one reading of the scattering colour. For each colour: the measured Lab, the dE00 to the
reference's Lab at that length, the wall seconds. It answers "is the reference within the reading's
reach, or is the calibrator stopped by noise?" with a handful of renders instead of a calibration.

Usage (docs/cycles.md, "Which reading reaches the paper's data")::

    GRASSPIXEL_DRJIT_THREADS=1 python bench/subsurface_reach.py booth.toml --reading both \\
        --length-mm 0 --spp 16 --estimator tiff --yellow "1,0.85,0.05;1.5,0.85,0.05" --cache CACHE

The experiment file needs ``[materials] model = "subsurface"``, ``[render] engine = "cycles"`` and a
``[synthetic_reference]`` of kind ``spectral`` (``grasspixel demo --write-experiment`` gives one).
Prints one JSON document on stdout (and to ``--json``) and a readable line per colour on stderr.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time

#: The green scattering colour of every probe: the centre of the paper's range (Section 5.1.2).
GREEN_CENTRE = (0.5, 1.0, 0.5)


def main(argv: list[str] | None = None) -> int:
    from grasspixel.color import delta_e00
    from grasspixel.experiment.config import load_experiment
    from grasspixel.experiment.progress import SilentProgress
    from grasspixel.experiment.runner import ExperimentChain
    from grasspixel.render.cycles import DEFAULT_SUBSURFACE_READING, SUBSURFACE_READINGS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment")
    parser.add_argument("--reading", choices=tuple(SUBSURFACE_READINGS), default=DEFAULT_SUBSURFACE_READING)
    parser.add_argument("--length-mm", type=float, default=0.0)
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--estimator", default="tiff")
    parser.add_argument("--yellow", default="1,1,0;1,0.7,0", help="yellow colours r,g,b separated by ;")
    parser.add_argument("--cache", default=None, help="render cache folder (default: the package's)")
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)

    config = load_experiment(args.experiment)
    config = dataclasses.replace(config, subsurface_reading=args.reading, spp=args.spp, seed=args.seed,
                                 estimator=args.estimator)
    chain = ExperimentChain(config)
    state = chain.prepare(tempfile.mkdtemp(prefix="grasspixel-reach-"), args.cache, SilentProgress())
    reference = chain.reference(state)
    view = state.views[0]
    evaluator = chain.evaluator(state, view, reference)
    target = evaluator.target.labs_at([args.length_mm])[0]
    rows = []
    for text in args.yellow.split(";"):
        yellow = tuple(float(v) for v in text.split(","))
        start = time.perf_counter()
        lab = evaluator.labs(yellow, GREEN_CENTRE, [args.length_mm])[0]
        row = {"yellow": list(yellow), "lab": [float(v) for v in lab],
               "delta_e00": float(delta_e00(target, lab)), "seconds": time.perf_counter() - start}
        rows.append(row)
        print(f"{args.reading} {view.label} {args.length_mm:g} mm {args.spp} spp {args.estimator}: yellow {text} -> "
              f"Lab {lab[0]:.2f}, {lab[1]:.2f}, {lab[2]:.2f}, dE00 {row['delta_e00']:.2f} "
              f"({row['seconds']:.0f} s)", file=sys.stderr)
    document = {"viewpoint": list(view.key), "reading": args.reading, "length_mm": args.length_mm,
                "spp": args.spp, "seed": args.seed, "estimator": args.estimator, "green": list(GREEN_CENTRE),
                "reference_lab": [float(v) for v in target], "probes": rows}
    text = json.dumps(document, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            handle.write(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
