"""One measurement for every command (issue 11): `run` and `sweep` agree to the last digit, the
calibrator's evaluator measures what the sweep measures, and one Mitsuba engine renders."""

import ast
from pathlib import Path

import numpy as np
import pytest

SOURCE = Path(__file__).resolve().parents[1] / "src" / "grasspixel"


def _calls(path: Path) -> set[str]:
    """Attribute names called as ``mi.<name>(...)`` / ``mitsuba.<name>(...)`` in a source file."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            owner = node.func.value
            if isinstance(owner, ast.Name) and owner.id in ("mi", "mitsuba"):
                names.add(node.func.attr)
    return names


def test_nothing_outside_the_render_stage_renders_or_loads_a_scene():
    offenders = []
    for path in SOURCE.rglob("*.py"):
        relative = path.relative_to(SOURCE).as_posix()
        if relative.startswith("render/"):
            continue
        calls = _calls(path)
        if "render" in calls:
            offenders.append(f"{relative}: mi.render")
        # the scene stage builds BSDF and medium objects for its in-memory meshes; loading and
        # rendering scenes is the render stage's
        if "load_dict" in calls and not relative.startswith("scene/"):
            offenders.append(f"{relative}: mi.load_dict")
    assert not offenders, offenders


def _experiment(tmp_path: Path) -> Path:
    path = tmp_path / "exp.toml"
    path.write_text(
        """
[experiment]
name = "one-path"
output = "out"
[[environments]]
preset = "iso3664"
[viewpoints]
distances_m = [3.0]
angles_deg = [60]
[lengths]
start_mm = 0
stop_mm = 15
step_mm = 7.5
[materials]
model = "thin"
[quality]
spp = 2
seed = 3
[mapping]
levels = 3
"""
    )
    return path


def test_run_and_sweep_measure_the_same_lab_to_the_last_digit(mitsuba, tmp_path):
    import json

    from grasspixel.cli import main
    from grasspixel.experiment import load_experiment
    from grasspixel.experiment.runner import run_experiment
    from grasspixel.tables import read_chart_table, read_lab_table

    cache = tmp_path / "cache"
    config = load_experiment(_experiment(tmp_path))
    run_experiment(config, out_dir=tmp_path / "run", cache_dir=cache, progress=False, report=False)
    code = main(["sweep", "--environment", "iso3664", "--distance-m", "3", "--angle-deg", "60", "--model", "thin",
                 "--lengths-mm", "0,7.5,15", "--spp", "2", "--seed", "3", "--no-progress", "--cache", str(cache),
                 "--out", str(tmp_path / "sweep")])
    assert code == 0
    (run_series,) = read_lab_table(tmp_path / "run" / "lab.csv")
    (sweep_series,) = read_lab_table(tmp_path / "sweep" / "lab.csv")
    assert np.array_equal(run_series.labs, sweep_series.labs)
    (run_chart,) = read_chart_table(tmp_path / "run" / "chart.csv")
    (sweep_chart,) = read_chart_table(tmp_path / "sweep" / "chart.csv")
    assert np.array_equal(run_chart.rgb, sweep_chart.rgb)
    # the sweep found every render of the run in the cache: it traced only its chart preview
    record = json.loads((tmp_path / "sweep" / "sweep.json").read_text())
    assert record["renders"] <= 1 and record["cache_hits"] > 0


@pytest.mark.parametrize("estimator", ["jackknife", "tiff"])
def test_the_evaluator_measures_what_the_sweep_measures(mitsuba, estimator):
    """The calibrator's Lab of the sweep's colours is the sweep's Lab, digit for digit."""
    from grasspixel.calibrate.objective import CalibrationTarget, Evaluator, MitsubaSimulator
    from grasspixel.color import delta_e00, get_chart
    from grasspixel.measure.sweep import sweep
    from grasspixel.render.cache import RenderCache
    from grasspixel.scene import GrassMaterials, Viewpoint
    from grasspixel.tables import ChartMeasurement

    cache = RenderCache(enabled=False, memory_entries=512)
    materials = GrassMaterials(model="thin", yellow_scattering_color=(1.1, 0.9, 0.1))
    spp = 4  # the jackknife's four parts of one sample
    result = sweep("iso3664", Viewpoint(3.0, 60.0), (0.0, 15.0), materials=materials, spp=spp, seed=1,
                   cache=cache, chart_image_spp=0, estimator=estimator)
    chart = get_chart("spydercheckr24")
    reference = ChartMeasurement("iso3664", 3.0, 60.0, tuple(chart.patch_ids), np.asarray(chart.reflectance_acescg))
    simulator = MitsubaSimulator("iso3664", 3.0, 60.0, spp=spp, seed=1, materials=materials, cache=cache,
                                 estimator=estimator)
    evaluator = Evaluator(simulator, CalibrationTarget(result.series, reference, (0.0, 15.0)))
    labs = evaluator.labs(materials.yellow_scattering_color, materials.green_scattering_color)
    assert np.array_equal(labs, result.series.labs)
    # the raw image the fast calibrator models is the mean of the same renders: measured by the tiff
    # rule it is the tiff Lab; the jackknife's differs by the drift it reports removing (calibrate.fast
    # adds that difference back to its surrogate)
    image = evaluator.image(materials.yellow_scattering_color, materials.green_scattering_color, 15.0)
    if estimator == "tiff":
        assert np.array_equal(evaluator.measure(image), result.series.labs[1])
    else:
        removed = result.noise_de00[1]["removed_de00"]
        assert removed > 0 and abs(float(delta_e00(evaluator.measure(image), result.series.labs[1])) - removed) < 1e-9
    assert cache.stats.misses == result.renders  # the evaluator traced nothing new


def test_settings_hold_one_rule_for_depth_and_reject_bad_values():
    from grasspixel.errors import InputError
    from grasspixel.measure.measurement import MeasurementSettings
    from grasspixel.render.quality import Quality

    class Scene:
        default_max_depth = 77

    assert MeasurementSettings().depth_for(Scene()) == 77
    assert MeasurementSettings(max_depth=9).depth_for(Scene()) == 9
    assert MeasurementSettings(quality=Quality("q", 0.2, max_depth=12)).depth_for(Scene()) == 12
    for bad in ({"spp": 0}, {"estimator": "mean"}, {"clip_level": -1.0}, {"seed": -1}, {"max_depth": 0}):
        with pytest.raises(InputError):
            MeasurementSettings(**bad)
