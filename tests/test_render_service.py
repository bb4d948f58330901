"""The one render service: engines by name, one cache key, one depth rule, the CLI's --engine."""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.cli import main
from grasspixel.errors import ConfigError, InputError
from grasspixel.render.cache import RenderCache
from grasspixel.render.service import ENGINES, RenderService, path_depth, validate_engine


def test_the_registry_is_the_only_list_of_engines_and_a_bad_name_is_one_line():
    assert tuple(ENGINES) == ("mitsuba", "cycles")
    with pytest.raises(InputError) as error:
        validate_engine("redshift")
    message = str(error.value)
    assert "\n" not in message and "'redshift'" in message and "mitsuba, cycles" in message


@pytest.mark.parametrize("command", [
    ["render", "--engine", "redshift"],
    ["sweep", "--engine", "redshift", "--lengths-mm", "0,15"],
    ["calibrate", "--engine", "redshift", "--measurements", "x.csv", "--chart", "y.csv", "--environment", "iso3664"],
    ["demo", "--quick", "--engine", "redshift"],
])
def test_a_bad_engine_on_the_command_line_is_refused_before_work(tmp_path, capsys, command):
    assert main(command + ["--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "redshift" in err[0] and "cycles" in err[0]
    assert not (tmp_path / "out").exists()


def test_an_experiment_names_its_engine_in_render(tmp_path):
    from grasspixel.experiment import parse_experiment

    base = {"environments": [{"preset": "iso3664"}], "viewpoints": {"distances_m": [1.0], "angles_deg": [0.0]}}
    assert parse_experiment(base, tmp_path, default_name="e").engine == "mitsuba"
    assert parse_experiment({**base, "render": {"engine": "cycles"}}, tmp_path, default_name="e").engine == "cycles"
    with pytest.raises(ConfigError, match="render.engine"):
        parse_experiment({**base, "render": {"engine": "redshift"}}, tmp_path, default_name="e")


def test_blend_is_for_the_cycles_engine_and_stays_inside_out(tmp_path, capsys):
    assert main(["render", "--blend", "twin.blend", "--out", str(tmp_path / "a")]) == 2
    assert "--engine cycles" in capsys.readouterr().err
    assert main(["render", "--engine", "cycles", "--blend", "../twin.blend", "--out", str(tmp_path / "b")]) == 2
    assert "file name ending in .blend" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_the_depth_rule_explicit_then_quality_then_the_scenes_own():
    class Scene:
        default_max_depth = 1024

    assert (path_depth(Scene()), path_depth(Scene(), quality_max_depth=64), path_depth(Scene(), 8, 64)) == (1024, 64, 8)
    assert path_depth(object()) == 64


def test_a_render_is_cached_under_a_key_that_names_its_engine(mitsuba, furnace_scene):
    """The same scene, window and sampling: a cache hit on the second call with the same engine, and
    another key for another engine (their noise differs)."""
    scene = furnace_scene(rho=(0.5, 0.5, 0.5))
    cache = RenderCache(enabled=False, memory_entries=8)
    service = RenderService("mitsuba", cache)
    window = (1219, 810, 1235, 818)
    first = service.render_window(scene, window, 4, 1, 8)
    again = service.render_window(scene, window, 4, 1, 8)
    assert np.array_equal(first, again) and cache.stats.hits == 1 and cache.stats.misses == 1
    mitsuba_key = service.key(scene.describe(), window, 4, 1, 8)
    assert mitsuba_key != _Tagged("cycles-5.0.1-CPU").key(scene.describe(), window, 4, 1, 8)
    assert first.shape == (8, 16, 3) and float(first.mean()) == pytest.approx(0.5, abs=0.05)


class _Tagged(RenderService):
    """A service whose engine tag is fixed (the key without importing the engine)."""

    def __init__(self, tag: str) -> None:
        super().__init__("cycles")
        self._tag = tag

    def engine_tag(self) -> str:
        return self._tag


def test_listed_pixels_need_an_engine_that_renders_them(furnace_scene):
    pytest.importorskip("bpy")
    with pytest.raises(InputError, match="cycles.*cannot render a list of pixels"):
        RenderService("cycles").render_pixels(furnace_scene(rho=(0.5, 0.5, 0.5)), (0, 0, 4, 4), [[1, 1]], 4, 0)


def test_the_measurement_renders_with_the_settings_engine():
    """MeasurementSettings(engine=...) reaches the one measurement's render service."""
    pytest.importorskip("bpy")
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.scene import GrassMaterials, Viewpoint

    settings = MeasurementSettings(spp=4, seed=1, estimator="tiff", engine="cycles")
    measurement = ViewpointMeasurement("iso3664", Viewpoint(3.0, 60.0), settings, materials=GrassMaterials(model="thin"))
    assert measurement.service.engine_name == "cycles" and measurement.renderer.name == "cycles"
    assert measurement.service.engine_tag().startswith("cycles-")
    parts = measurement.window_parts(0.0)
    x0, y0, x1, y1 = measurement.window_px()
    assert len(parts) == 2 and parts[0].shape == (y1 - y0, x1 - x0, 3) and np.all(np.isfinite(parts[0]))
    assert 0.02 < float(np.mean(parts)) < 1.0  # a lit pixel at the booth's exposure, not black, not blown


def test_cycles_renders_the_media_models_at_its_own_depth():
    """The depth rule knows the engine: Cycles' random walk needs no media depth of 1024 (an explicit
    depth and the quality's still win)."""
    from grasspixel.measure.measurement import MeasurementSettings
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import GrassMaterials, Viewpoint, build_scene, environment_from_name

    scene = build_scene(GrassPixelDesign(), 0.0, Viewpoint(3.0, 0.0), environment_from_name("iso3664"),
                        GrassMaterials(model="subsurface"))
    assert MeasurementSettings().depth_for(scene) == 1024
    assert MeasurementSettings(engine="cycles").depth_for(scene) == 64
    assert MeasurementSettings(engine="cycles", max_depth=200).depth_for(scene) == 200
    thin = scene.with_materials(GrassMaterials(model="thin"))
    assert MeasurementSettings(engine="cycles").depth_for(thin) == MeasurementSettings().depth_for(thin)
    assert MeasurementSettings(engine="cycles").depth_for(scene.chart_scene()) == 32
