"""Close-up benchmark: seconds of a run's close-up step (``[report] closeups``) at a size and spp.

The step as the full demo runs it (``grasspixel.commands.demo.demo_experiment()``: the ISO booth
first, the thin model, four lengths 0 / 7.5 / 10 / 15 mm, the default materials of a prediction
run) at ``--width-px`` and ``--spp``, into an empty render cache of its own (a temporary folder), so
every close-up is rendered. docs/experiment.md quotes it for the demo's choice.

Usage::

    python bench/closeups.py                         # the demo's 618 px at 16 spp
    python bench/closeups.py --width-px 618 --spp 8

Prints one JSON document and one readable line.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from grasspixel.commands.demo import DEMO_CLOSEUP_SPP, DEMO_CLOSEUP_WIDTH_PX, demo_experiment
    from grasspixel.experiment import parse_experiment
    from grasspixel.experiment.records import Calibration
    from grasspixel.experiment.runner import ExperimentChain

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width-px", type=int, default=DEMO_CLOSEUP_WIDTH_PX)
    parser.add_argument("--spp", type=int, default=DEMO_CLOSEUP_SPP)
    args = parser.parse_args(argv)

    data = demo_experiment()
    data["report"] = {"closeups": True, "closeup_width_px": args.width_px, "closeup_spp": args.spp}
    config = parse_experiment(data, Path.cwd())

    class Quiet:
        def describe(self, text: str) -> None:
            pass

        def advance(self, steps: float = 1.0) -> None:
            pass

    with tempfile.TemporaryDirectory(prefix="grasspixel-bench-closeups-") as folder:
        chain = ExperimentChain(config)
        state = chain.prepare(Path(folder) / "out", Path(folder) / "cache", Quiet())
        start = time.perf_counter()
        images = chain.closeups(state, Calibration())
        seconds = time.perf_counter() - start
        renders = state.cache.stats.misses
    shape = next(iter(images.values())).shape
    print(json.dumps({"bench": "closeups", "environment": state.views[0].environment,
                      "material_model": config.material_model, "lengths_mm": list(images),
                      "width_px": shape[1], "height_px": shape[0], "spp": config.closeup_spp,
                      "renders": renders, "seconds": round(seconds, 1)}))
    print(f"{len(images)} close-ups of {shape[1]} x {shape[0]} px at {config.closeup_spp} spp "
          f"({config.material_model} model, {state.views[0].environment}): {seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
