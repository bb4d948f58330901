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
from pathlib import Path

import numpy as np
import pytest

from grasspixel.experiment.config import DEFAULT_PIXEL_TOP_HEIGHT_M, parse_experiment
from grasspixel.measure.measurement import setting_default

#: The one measurement's defaults, read and never written here (the default crop may change).
DEFAULT_CROP = setting_default("crop")


def _other_crop() -> str:
    from grasspixel.measure.crop import CROPS

    return next(c for c in CROPS if c != DEFAULT_CROP)


def _config(tmp_path, measurement=None, pixel_top_height_m=None, reference=False, report=None):
    viewpoints = {"distances_m": [3.0], "angles_deg": [60.0]}
    if pixel_top_height_m is not None:
        viewpoints["pixel_top_height_m"] = pixel_top_height_m
    data = {"environments": [{"preset": "iso3664"}], "viewpoints": viewpoints,
            "lengths": {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 7.5}, "materials": {"model": "thin"},
            "quality": {"spp": 2, "seed": 3}, "mapping": {"levels": 3}}
    if measurement is not None:
        data["measurement"] = measurement
    if report is not None:
        data["report"] = report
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
    spelled = {"estimator": setting_default("estimator"), "crop": DEFAULT_CROP,
               "crop_size": setting_default("crop_size")}
    configs = {
        "default": _config(base),
        "spelled": _config(base, measurement=spelled, pixel_top_height_m=DEFAULT_PIXEL_TOP_HEIGHT_M),
        "crop": _config(base, measurement={"crop": _other_crop()}),
        "table": _config(base, pixel_top_height_m=1.0),
        "adaptive": _config(base, measurement={"estimator": "adaptive"}),
        # the default run's renders again (cache hits) and two tiny close-ups
        "closeups": _config(base, report={"closeups": True, "closeup_lengths_mm": [15.0, 0.0],
                                          "closeup_width_px": 64, "closeup_spp": 4}),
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

    from grasspixel.tables import read_noise_table

    _, default, _, _ = runs["default"]
    config, labs, summary, manifest = runs[name]
    assert summary.renders > 0  # other windows or another scene: other cache keys
    # another window of the pixel, or the pixel seen 12 deg flatter (25 -> 13 deg from 3 m): beyond
    # 1.5 x the dE00 two independent measurements of these 2-spp windows differ by (the two runs'
    # measured noise in quadrature; measured: 8.3 dE00 against 2.6 for the crop, 8.8 against 4.7
    # for the table)
    noise = [max(r.total_noise_de00 for r in read_noise_table(runs["base"] / n / "noise.csv")) for n in ("default", name)]
    assert float(np.max(delta_e(labs, default))) > 1.5 * float(np.hypot(*noise))
    assert manifest["measurement"]["crop"] == config.crop
    assert manifest["geometry"]["pixel_top_height_m"] == config.pixel_top_height_m


def test_the_pixel_height_moves_the_scene_and_the_booth_lamps(runs):
    from grasspixel.experiment.records import Reference
    from grasspixel.experiment.runner import ExperimentChain

    config = runs["table"][0]
    state = ExperimentChain(config).prepare(runs["base"] / "unused", runs["cache"], None)
    booth = state.environments["iso3664"]
    assert booth.pixel_top_height_m == 1.0
    evaluator = ExperimentChain(config).evaluator(state, state.views[0], Reference())
    scene = evaluator.simulator.measurement.scene(0.0)
    assert scene.pixel_top_height_m == 1.0 and evaluator.simulator.measurement.chart_scene.pixel_top_height_m == 1.0


def test_a_viewpoint_task_pickled_as_dask_sends_it_gives_the_serial_numbers(runs):
    from grasspixel.experiment.runner import ExperimentChain
    from grasspixel.experiment.tasks import ViewTask, run_view_task
    from grasspixel.scene import Viewpoint

    config = dataclasses.replace(runs["table"][0], crop=_other_crop())
    serial, _, _ = _run(config, runs["base"] / "serial-both", runs["cache"])
    view = Viewpoint(3.0, 60.0, config.camera_height_m, room="iso3664")
    task = ViewTask(ExperimentChain(config), view, str(runs["base"] / "task"), str(runs["cache"]))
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


@pytest.mark.parametrize("name", ["default", "adaptive"])
def test_noise_csv_holds_the_noise_and_bias_of_every_measured_length(runs, name):
    from grasspixel.tables import read_noise_table

    config, labs, _, _ = runs[name]
    rows = read_noise_table(runs["base"] / name / "noise.csv")
    assert [r.length_mm for r in rows] == list(config.lengths_mm) and len(rows) == len(labs)
    assert {r.key for r in rows} == {("iso3664", 3.0, 60.0)} and {r.estimator for r in rows} == {config.estimator}
    for row in rows:
        assert row.total_noise_de00 == pytest.approx(np.hypot(row.window_noise_de00, row.chart_noise_de00), rel=1e-12)
        assert row.spp >= 2 and row.window_noise_de00 > 0.0
        if config.estimator == "adaptive":  # the adaptive estimator estimates its bias and bounds it
            assert row.bias_de00 is not None and row.bias_de00 >= 0.0 and row.bias_bound_de00 is not None
        elif config.estimator == "jackknife":  # the default: its remaining bias, no bound
            assert row.bias_de00 is not None and row.bias_de00 >= 0.0 and row.bias_bound_de00 is None
        else:
            assert row.bias_de00 is None and row.bias_bound_de00 is None


def test_the_spectral_photographs_take_the_runs_crop_and_pixel_height(tmp_path, monkeypatch):
    """What the runner's spectral reference step hands to the photographing process (which renders
    the scenes at ``pixel_top_height_m`` and writes the session's crop with ``crop``, ``crop_size``)."""
    import grasspixel.reference.photograph as photograph
    from grasspixel.experiment.runner import ExperimentChain

    rgb = _config(tmp_path, measurement={"crop": _other_crop(), "crop_size": 0.5}, pixel_top_height_m=1.0,
                  reference=True)
    config = parse_experiment({**rgb.source, "synthetic_reference": {"kind": "spectral"}}, tmp_path)
    state = ExperimentChain(config).prepare(tmp_path / "out", tmp_path / "cache", None)
    given = {}

    def photographs(job, progress=None, on_view=None):
        given.update(views=job.views, settings=job.settings, environments=job.environments)
        return [], [], {"key": "k", "cached": False, "warnings": [], "direct": {"design_seed": 1, "variant": "v"}}

    monkeypatch.setattr(photograph, "photographed_reference", photographs)
    monkeypatch.setattr(photograph, "copy_photographs", lambda info, out_dir: out_dir)
    photograph.experiment_reference(config, state.views, state.environments, state.design, state.cache, tmp_path)
    settings = given["settings"]
    assert (settings.crop, settings.crop_size, settings.pixel_top_height_m) == (_other_crop(), 0.5, 1.0)
    # the booth's lamps above the raised pixel
    assert given["environments"][given["views"][0].room].pixel_top_height_m == 1.0
    # the photographs of another crop or height are other photographs: their reference key differs
    default = photograph.ReferenceSettings()
    assert (default.crop, default.pixel_top_height_m) == (DEFAULT_CROP, DEFAULT_PIXEL_TOP_HEIGHT_M)
    assert given["views"][0].height_m == config.camera_height_m
    key = photograph.reference_key(given["views"], [0.0], state.design, state.simulator.materials, "spydercheckr24",
                                   settings)
    assert key != photograph.reference_key(given["views"], [0.0], state.design, state.simulator.materials,
                                           "spydercheckr24", dataclasses.replace(settings, crop=DEFAULT_CROP))


def test_closeups_are_rendered_into_the_results_and_shown_in_the_report(runs):
    import imageio.v3 as iio

    from grasspixel.render.output import read_exr
    from grasspixel.report import build_report

    config, labs, summary, _ = runs["closeups"]
    out = runs["base"] / "closeups"
    assert np.array_equal(labs, runs["default"][1])  # close-ups change no measurement
    assert summary.renders == 2  # the sweep's renders were the default run's: only the close-ups are new
    pictures = {length: read_exr(out / "closeups" / f"closeup_{length:05.2f}mm.exr") for length in (0.0, 15.0)}
    for length, image in pictures.items():
        assert image.shape == (42, 64, 3)  # 64 px wide, the frame's aspect ratio (2470 x 1636)
        assert iio.imread(out / "closeups" / f"closeup_{length:05.2f}mm.png").shape == (42, 64, 3)
    # the close camera frames the pixel: at 15 mm the green grass fills its middle, greener than the
    # bare slits at 0 mm (the default materials' green (0.5, 1, 0.5) against yellow (1, 1, 0))
    def green_share(image):
        middle = np.asarray(image[10:32, 16:48], dtype=np.float64).reshape(-1, 3).mean(axis=0)
        return middle[1] / middle.sum()

    assert green_share(pictures[15.0]) > green_share(pictures[0.0])
    assert not (runs["base"] / "default" / "closeups").exists()  # off by default
    page = build_report(out, max_levels=3).read_text(encoding="utf-8")
    assert "Close-ups of the pixel" in page


def test_the_spectral_session_crop_is_the_twins_window_at_the_runs_crop_and_height(tmp_path):
    """Photographed for real (a spectral child process): the session file's crop, in canvas pixels,
    is the window the twin measures with the same crop, size and pixel height."""
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.photos.session import load_session
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.reference import ReferenceSettings, spectral_reference
    from grasspixel.reference.camera import SensorSettings
    from grasspixel.scene import GrassMaterials, Viewpoint, environment_from_name

    booth = environment_from_name("iso3664", 1.0)
    settings = ReferenceSettings(pixel_spp=1, chart_spp=1, sensor=SensorSettings(noise=False), crop=_other_crop(),
                                 crop_size=0.5, pixel_top_height_m=1.0, design_seed_offset=0)
    _, _, info = spectral_reference([Viewpoint(3.0, 60.0, room="iso3664")], [0.0], GrassPixelDesign(),
                                    GrassMaterials(model="thin"), settings=settings, cache_dir=tmp_path / "cache")
    session = load_session(Path(info["folder"]) / "session.toml")
    canvas = info["direct"]["viewpoints"][0]["canvas_px"]
    twin = ViewpointMeasurement(booth, Viewpoint(3.0, 60.0), MeasurementSettings(crop=_other_crop(), crop_size=0.5),
                                materials=GrassMaterials(model="thin"), pixel_top_height_m=1.0)
    x0, y0, x1, y1 = twin.window_px()
    assert tuple(session.viewpoints[0].crop) == (x0 - canvas[0], y0 - canvas[1], x1 - canvas[0], y1 - canvas[1])
    assert f"crop {_other_crop()!r}, size 0.5" in (Path(info["folder"]) / "session.toml").read_text()


@pytest.mark.slow
def test_two_dask_workers_give_the_serial_numbers_at_another_crop_and_pixel_height(tmp_path):
    """The keys travel to real Dask workers (a LocalCluster of two) as to the serial run."""
    import subprocess
    import sys

    pytest.importorskip("distributed")
    experiment = tmp_path / "exp.toml"
    experiment.write_text(f"""
[[environments]]
preset = "iso3664"
[viewpoints]
distances_m = [1.0, 3.0]
angles_deg = [60.0]
pixel_top_height_m = 1.0
[measurement]
crop = "{_other_crop()}"
crop_size = 0.5
[lengths]
start_mm = 0.0
stop_mm = 15.0
step_mm = 7.5
[materials]
model = "thin"
[quality]
spp = 2
seed = 3
[mapping]
levels = 3
""")
    from grasspixel.tables import read_lab_table

    labs = {}
    for name, extra in (("serial", []), ("cluster", ["--workers", "2"])):
        subprocess.run([sys.executable, "-m", "grasspixel", "run", str(experiment), "--out", str(tmp_path / name),
                        "--cache", str(tmp_path / f"cache-{name}"), "--no-progress", *extra],
                       check=True, capture_output=True, text=True, timeout=1800)
        labs[name] = {s.key: s.labs for s in read_lab_table(tmp_path / name / "lab.csv")}
        manifest = json.loads((tmp_path / name / "manifest.json").read_text())
        assert manifest["geometry"]["pixel_top_height_m"] == 1.0 and manifest["measurement"]["crop"] == _other_crop()
    assert labs["serial"].keys() == labs["cluster"].keys()
    for key in labs["serial"]:
        # Dr.Jit sums samples in another order with another number of threads (1e-9 relative seen)
        np.testing.assert_allclose(labs["cluster"][key], labs["serial"][key], rtol=0, atol=1e-6)
