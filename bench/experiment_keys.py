"""Experiment keys benchmark: how much ``[measurement]`` and ``pixel_top_height_m`` move the Lab.

The tiny run of ``tests/test_experiment_keys.py`` (thin model, 2 spp, seed 3, the ISO booth at
3 m / 60 deg, lengths 0 / 7.5 / 15 mm, prediction mode) with the keys absent, another crop than the
default, the pixel on a 1 m table, and the adaptive estimator, into a temporary folder and a render
cache of its own: per run the Lab, its dE00 against the default run, the measured noise and bias
per length (``noise.csv``) and the renders it made.

Usage::

    python bench/experiment_keys.py

Prints one JSON line per run and a readable summary line.
"""

import json
import sys
import tempfile
from pathlib import Path

from grasspixel.color import delta_e
from grasspixel.experiment.config import parse_experiment
from grasspixel.measure.measurement import setting_default
from grasspixel.experiment.runner import run_experiment
from grasspixel.measure.crop import CROPS
from grasspixel.tables import read_lab_table, read_noise_table

def _config(base: Path, extra: dict) -> object:
    data = {"environments": [{"preset": "iso3664"}], "viewpoints": {"distances_m": [3.0], "angles_deg": [60.0]},
            "lengths": {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 7.5}, "materials": {"model": "thin"},
            "quality": {"spp": 2, "seed": 3}, "mapping": {"levels": 3}}
    for key, value in extra.items():
        data[key] = {**data.get(key, {}), **value}
    return parse_experiment(data, base)


def main(argv: list[str]) -> int:
    base = Path(argv[0]) if argv else Path(tempfile.mkdtemp(prefix="grasspixel-bench-keys-"))
    other = next(c for c in CROPS if c != setting_default("crop"))
    runs = {"default": {}, f"crop={other}": {"measurement": {"crop": other}},
            "pixel_top_height_m=1.0": {"viewpoints": {"pixel_top_height_m": 1.0}},
            "estimator=adaptive": {"measurement": {"estimator": "adaptive"}}}
    labs = {}
    for i, (name, extra) in enumerate(runs.items()):
        out = base / f"r{i}"
        summary = run_experiment(_config(base, extra), out_dir=out, cache_dir=base / "cache", progress=False,
                                 report=False)
        (series,) = read_lab_table(out / "lab.csv")
        labs[name] = series.labs
        noise = read_noise_table(out / "noise.csv")
        print(json.dumps({"run": name, "renders": summary.renders, "lab": series.labs.round(2).tolist(),
                          "dE00_vs_default": delta_e(series.labs, labs["default"]).round(2).tolist(),
                          "noise_total": [round(r.total_noise_de00, 3) for r in noise],
                          "bias": [None if r.bias_de00 is None else round(r.bias_de00, 3) for r in noise],
                          "spp": [r.spp for r in noise]}))
    print("; ".join(f"{name}: max dE00 {float(delta_e(labs[name], labs['default']).max()):.2f} vs default"
                    for name in labs if name != "default"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
