"""``[measurement]`` and ``[viewpoints] pixel_top_height_m`` reach every measurement of a run (issues 10, 11).

A tiny run (the thin model at 2 spp, one viewpoint of the booth, three lengths) is made with the
keys absent, spelled out at their defaults, and at other values: the defaults give the same Lab
from the same renders, another crop or pixel height gives other numbers, a viewpoint's task as a
Dask worker runs it (pickled, in this process) gives the serial numbers, and the synthetic RGB
reference is measured in the run's crop and at its pixel height.
"""

from __future__ import annotations

import dataclasses
import json
import pickle

import numpy as np
import pytest

from grasspixel.experiment.config import DEFAULT_PIXEL_TOP_HEIGHT_M, measurement_default, parse_experiment

#: The one measurement's defaults, read and never written here (the default crop may change).
DEFAULT_CROP = measurement_default("crop")


def _other_crop() -> str:
    from grasspixel.measure.crop import CROPS

    return next(c for c in CROPS if c != DEFAULT_CROP)


def _config(tmp_path, measurement=None, pixel_top_height_m=None, reference=False):
    viewpoints = {"distances_m": [3.0], "angles_deg": [60.0]}
    if pixel_top_height_m is not None:
        viewpoints["pixel_top_height_m"] = pixel_top_height_m
    data = {"environments": [{"preset": "iso3664"}], "viewpoints": viewpoints,
            "lengths": {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 7.5}, "materials": {"model": "thin"},
            "quality": {"spp": 2, "seed": 3}, "mapping": {"levels": 3}}
    if measurement is not None:
        data["measurement"] = measurement
    if reference:
        data["synthetic_reference"] = {"kind": "rgb", "yellow": [1.0, 0.7, 0.0], "green": [0.0, 1.2, 1.0],
                                       "noise": 0.0}
        data["calibration"] = {"method": "fast"}
    return parse_experiment(data, tmp_path)


def _run(config, out, cache):
    from grasspixel.experiment.runner import run_experiment
    from grasspixel.tables import read_lab_table

    summary = run_experiment(config, out_dir=out, cache_dir=cache, progress=False, report=False)
    (series,) = read_lab_table(out / "lab.csv")
    return series.labs, summary, json.loads((out / "manifest.json").read_text())


@pytest.fixture(scope="module")
def runs(tmp_path_factory, mitsuba):
    base = tmp_path_factory.mktemp("keys")
    cache = base / "cache"
    spelled = {"estimator": measurement_default("estimator"), "crop": DEFAULT_CROP,
               "crop_size": measurement_default("crop_size")}
    configs = {
        "default": _config(base),
        "spelled": _config(base, measurement=spelled, pixel_top_height_m=DEFAULT_PIXEL_TOP_HEIGHT_M),
        "crop": _config(base, measurement={"crop": _other_crop()}),
        "table": _config(base, pixel_top_height_m=1.0),
    }
    return {name: (config, *_run(config, base / name, cache)) for name, config in configs.items()} | {
        "cache": cache, "base": base}


def test_keys_at_their_defaults_give_the_same_numbers_from_the_same_renders(runs):
    _, default, _, _ = runs["default"]
    _, spelled, summary, manifest = runs["spelled"]
    assert np.array_equal(default, spelled)
    assert summary.renders == 0 and summary.cache_hits > 0  # one cache key for one render
    assert manifest["measurement"]["crop"] == DEFAULT_CROP
    assert manifest["geometry"]["pixel_top_height_m"] == DEFAULT_PIXEL_TOP_HEIGHT_M


@pytest.mark.parametrize("name", ["crop", "table"])
def test_another_crop_or_pixel_height_gives_other_numbers(runs, name):
    from grasspixel.color import delta_e

    _, default, _, _ = runs["default"]
    config, labs, summary, manifest = runs[name]
    assert summary.renders > 0  # other windows or another scene: other cache keys
    # far beyond the seed-to-seed noise of these 2-spp windows (a few dE00 at most, and the same
    # seed here): another window of the pixel, or the pixel seen 12 to 22 deg flatter
    assert float(np.max(delta_e(labs, default))) > 1.0
    assert manifest["measurement"]["crop"] == config.crop
    assert manifest["geometry"]["pixel_top_height_m"] == config.pixel_top_height_m


def test_the_pixel_height_moves_the_scene_and_the_booth_lamps(runs):
    from grasspixel.experiment.runner import ExperimentChain, Reference

    config = runs["table"][0]
    state = ExperimentChain(config).prepare(runs["base"] / "unused", runs["cache"], None)
    booth = state.environments["iso3664"]
    assert booth.pixel_top_height_m == 1.0
    evaluator = ExperimentChain(config).evaluator(state, state.views[0], Reference())
    scene = evaluator.simulator.measurement.scene(0.0)
    assert scene.pixel_top_height_m == 1.0 and evaluator.simulator.measurement.chart_scene.pixel_top_height_m == 1.0


def test_a_viewpoint_task_pickled_as_dask_sends_it_gives_the_serial_numbers(runs):
    from grasspixel.experiment.runner import ExperimentChain, View, ViewTask, run_view_task

    config = dataclasses.replace(runs["table"][0], crop=_other_crop())
    serial, _, _ = _run(config, runs["base"] / "serial-both", runs["cache"])
    task = ViewTask(ExperimentChain(config), View("iso3664", 3.0, 60.0), str(runs["base"] / "task"),
                    str(runs["cache"]))
    result = run_view_task(pickle.loads(pickle.dumps(task)))
    assert np.array_equal(result.sweeps[0].series.labs, serial)
    assert result.cache_stats["misses"] == 0  # the task's renders are the serial run's


def test_the_rgb_reference_is_measured_in_the_runs_crop_and_at_its_pixel_height(runs, monkeypatch):
    """The twin's photos go through the run's crop and pixel height (the evaluator's window)."""
    import grasspixel.calibrate.objective as objective

    seen = []
    original = objective.MitsubaSimulator.__init__

    def spy(self, *args, **kwargs):
        original(self, *args, **kwargs)
        seen.append((self.settings.crop, self.measurement.scene_options.get("pixel_top_height_m"),
                     self.measurement.window_px(), float(self.viewpoint.height_m)))

    monkeypatch.setattr(objective.MitsubaSimulator, "__init__", spy)
    from grasspixel.experiment.runner import ExperimentChain

    config = _config(runs["base"], measurement={"crop": _other_crop()}, pixel_top_height_m=1.0, reference=True)
    chain = ExperimentChain(config)
    state = chain.prepare(runs["base"] / "unused", runs["cache"], None)

    class Quiet:
        def describe(self, text):
            pass

        def advance(self, steps=1.0):
            pass

    state.progress = Quiet()
    reference = chain.reference(state)
    evaluator = chain.evaluator(state, state.views[0], reference)
    (twin, ours) = seen
    assert twin[:2] == (_other_crop(), 1.0) and twin == ours  # same crop, height, window and camera
    default = _config(runs["base"], reference=True)
    default_state = ExperimentChain(default).prepare(runs["base"] / "unused", runs["cache"], None)
    default_state.progress = Quiet()
    other = ExperimentChain(default).reference(default_state)
    assert not np.allclose(reference.series[state.views[0].key].labs, other.series[state.views[0].key].labs)
    assert evaluator.simulator.settings.crop == _other_crop()
