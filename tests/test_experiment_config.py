"""Experiment files: validated before anything renders, errors name key, value and what is allowed."""

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grasspixel.errors import ConfigError
from grasspixel.experiment.config import load_experiment, parse_experiment


#: What every experiment must state (there are no defaults for what to render).
PAPER_VIEWS = {"environments": [{"preset": "iso3664"}],
               "viewpoints": {"distances_m": [1.0, 2.0, 3.0], "angles_deg": [0, 30, 60, 90]}}


def parse(data, tmp_path=Path("/tmp")):
    full = {k: v for k, v in PAPER_VIEWS.items() if k not in data}
    if "viewpoints" in data:
        full["viewpoints"] = dict(PAPER_VIEWS["viewpoints"], **data["viewpoints"])
    return parse_experiment({**data, **full}, tmp_path, validate_design=False)


@pytest.mark.parametrize("data, message", [
    ({}, r"environments: missing; an experiment must say what to render"),
    ({"environments": [{"preset": "iso3664"}]}, r"viewpoints: missing"),
    ({"environments": [{"preset": "iso3664"}], "viewpoints": {"distances_m": [1.0]}}, r"viewpoints\.angles_deg: missing"),
])
def test_an_experiment_without_environments_or_viewpoints_is_an_error(data, message):
    with pytest.raises(ConfigError, match=message):
        parse_experiment(data, Path("/tmp"), validate_design=False)


def test_defaults_are_the_papers_experiment():
    config = parse({})
    assert config.distances_m == (1.0, 2.0, 3.0) and config.angles_deg == (0.0, 30.0, 60.0, 90.0)
    assert config.camera_height_m == 1.7
    assert len(config.lengths_mm) == 21 and config.lengths_mm[1] == 0.75 and config.lengths_mm[-1] == 15.0
    assert config.calibration_lengths_mm == (0.0, 15.0)
    assert (config.levels, config.tolerance) == (5, 3.0)
    assert config.mode == "prediction" and len(config.viewpoints) == 12


def test_measurement_and_pixel_height_default_to_the_one_measurement_and_the_scene():
    import dataclasses
    import inspect

    from grasspixel.measure.crop import CROPS
    from grasspixel.measure.measurement import MeasurementSettings
    from grasspixel.scene import build_scene

    config, defaults = parse({}), MeasurementSettings()
    assert (config.estimator, config.crop, config.crop_size) == (defaults.estimator, defaults.crop, defaults.crop_size)
    assert config.pixel_top_height_m == inspect.signature(build_scene).parameters["pixel_top_height_m"].default
    other = next(c for c in CROPS if c != defaults.crop)
    given = parse({"measurement": {"estimator": "adaptive", "crop": other, "crop_size": 0.5},
                   "viewpoints": {"pixel_top_height_m": 1.0}})
    assert (given.estimator, given.crop, given.crop_size, given.pixel_top_height_m) == ("adaptive", other, 0.5, 1.0)
    assert dataclasses.replace(given, source={}) != dataclasses.replace(config, source={})


def test_full_file(tmp_path):
    (tmp_path / "lab.csv").write_text("x")
    (tmp_path / "chart.csv").write_text("x")
    (tmp_path / "room.exr").write_bytes(b"x")
    (tmp_path / "exp.toml").write_text(
        """
[experiment]
name = "booth"
output = "out/booth"
[[environments]]
preset = "iso3664"
[[environments]]
hdri = "room.exr"
rotation_deg = 45
scale = 2.5
[viewpoints]
distances_m = [1.5]
angles_deg = [10, 20]
[lengths]
start_mm = 0
stop_mm = 6
step_mm = 1.5
[quality]
spp = 32
seed = 7
[measurements]
lab = "lab.csv"
chart = "chart.csv"
[calibration]
method = "ga"
mode = "joint"
lengths_mm = [0, 6]
holdout = [[1.5, 20]]
[mapping]
levels = 4
tolerance = 2.0
"""
    )
    config = load_experiment(tmp_path / "exp.toml")
    assert config.name == "booth" and config.output == tmp_path / "out/booth"
    assert [e.name for e in config.environments] == ["iso3664", "room"]
    assert config.environments[1].rotation_deg == 45.0 and config.environments[1].scale == 2.5
    assert config.lengths_mm == (0.0, 1.5, 3.0, 4.5, 6.0)
    assert config.spp == 32 and config.seed == 7 and config.mode == "calibrated"
    assert config.holdout == ((1.5, 20.0),) and config.levels == 4


@pytest.mark.parametrize(
    "data, message",
    [
        ({"colour": {}}, r"\(top level\)\.colour: unknown key"),
        ({"viewpoints": {"distance_m": [1]}}, r"viewpoints\.distance_m: unknown key; allowed keys in \[viewpoints\]: distances_m"),
        ({"viewpoints": {"distances_m": [-1.0]}}, r"viewpoints\.distances_m\[0\]: -1\.0 is not allowed; expected a number > 0"),
        ({"viewpoints": {"distances_m": [1.0, 1.0]}}, "without duplicates"),
        ({"lengths": {"step_mm": 0}}, r"lengths\.step_mm: 0 is not allowed"),
        ({"lengths": {"step_mm": 0.7}}, r"step 0\.7 does not divide 15 - 0 = 15 mm \(the last length would be 14\.7"),
        ({"lengths": {"stop_mm": 99.0}}, r"lengths\.stop_mm: 99\.0 is not allowed; expected a number >= 0 and <= 15 \(mm\)"),
        ({"viewpoints": {"angles_deg": [400]}}, r"viewpoints\.angles_deg\[0\]: 400 is not allowed; expected a number >= -360 and <= 360"),
        ({"lengths": {"stop_mm": 1.0, "step_mm": 1.0}}, "at least 3 lengths"),
        ({"environments": [{"preset": "office"}]}, r"environments\[0\]\.preset: 'office' is not allowed; expected one of 'iso3664'"),
        ({"environments": [{"preset": "park", "hdri": "x.exr"}]}, "exactly one of 'preset' or 'hdri'"),
        ({"environments": [{"preset": "park", "scale": 2}]}, "only allowed with 'hdri'"),
        ({"environments": [{"hdri": "missing.exr"}]}, "does not exist"),
        ({"environments": [{"preset": "park"}, {"preset": "park"}]}, "distinct names"),
        ({"quality": {"preset": "ultra"}}, r"quality\.preset: 'ultra'"),
        ({"quality": {"spp": 0}}, r"quality\.spp: 0 is not allowed; expected an integer >= 1"),
        ({"measurements": {"lab": "a.csv"}}, "give both 'lab'"),
        ({"calibration": {"method": "bfgs"}}, r"calibration\.method: 'bfgs'"),
        ({"calibration": {"lengths_mm": [0, 14.9]}}, "lengths of the"),
        ({"calibration": {"holdout": [[1, 0]]}}, "need mode = 'joint'"),
        ({"calibration": {"mode": "joint", "holdout": [[5, 0]]}}, "a viewpoint of"),
        ({"mapping": {"levels": 1}}, r"mapping\.levels: 1 is not allowed; expected a whole number from 2 to 21"),
        ({"mapping": {"levels": 22}}, r"mapping\.levels: 22 is not allowed; expected a whole number from 2 to 21, the number of lengths"),
        ({"mapping": {"tolerance": -3}}, r"mapping\.tolerance: -3"),
        ({"synthetic_reference": {"yellow": [1, 1]}}, "a list of 3 numbers"),
        ({"synthetic_reference": {"green": [0.5, 2.5, 0.5]}}, r"green\[1\]: 2\.5"),
        ({"synthetic_reference": {"gain": 2}}, "unknown key"),
        ({"measurement": {"estimator": "median"}}, r"measurement\.estimator: 'median' is not allowed; expected one of 'tiff'"),
        ({"measurement": {"crop": "circle"}}, r"measurement\.crop: 'circle' is not allowed; expected one of 'pixel', 'top'"),
        ({"measurement": {"crop_size": 0}}, r"measurement\.crop_size: 0 is not allowed; expected a number >= 0\.1 and <= 1"),
        ({"measurement": {"crop_size": 1.5}}, r"measurement\.crop_size: 1\.5 is not allowed; expected a number >= 0\.1 and <= 1"),
        ({"measurement": {"spp": 8}}, r"measurement\.spp: unknown key; allowed keys in \[measurement\]: estimator, crop, crop_size"),
        ({"measurement": "square"}, r"measurement: 'square' is not allowed; expected a table"),
        ({"viewpoints": {"pixel_top_height_m": 2.5}},
         r"viewpoints\.pixel_top_height_m: 2\.5 is not allowed; expected a number >= 0 and <= 2 \(m\)"),
        ({"viewpoints": {"pixel_top_height_m": -0.1}}, r"viewpoints\.pixel_top_height_m: -0\.1 is not allowed"),
        ({"viewpoints": {"pixel_top_height_m": "table"}}, r"viewpoints\.pixel_top_height_m: 'table' is not allowed"),
        ({"viewpoints": {"pixel_top_height_m": 1.8}},
         r"viewpoints\.pixel_top_height_m: 1\.8 is not allowed; expected a height below camera_height_m = 1\.7 m"),
        ({"viewpoints": {"camera_height_m": 0.2}},
         r"viewpoints\.pixel_top_height_m: 0\.3 is not allowed; expected a height below camera_height_m = 0\.2 m"),
        ({"report": {"closeups": "yes"}}, r"report\.closeups: 'yes' is not allowed; expected true or false"),
        ({"report": {"closeup_lengths_mm": [0, 16]}}, r"report\.closeup_lengths_mm\[1\]: 16 is not allowed; expected a number >= 0 and <= 15"),
        ({"report": {"closeup_lengths_mm": []}}, r"report\.closeup_lengths_mm: \[\] is not allowed"),
        ({"report": {"closeup_width_px": 4000}}, r"report\.closeup_width_px: 4000 is not allowed; expected a whole number from 16 to 2470"),
        ({"report": {"closeup_width_px": 8}}, r"report\.closeup_width_px: 8 is not allowed; expected an integer >= 16"),
        ({"report": {"closeup_spp": 0}}, r"report\.closeup_spp: 0 is not allowed; expected an integer >= 1"),
        ({"report": {"figures": True}}, r"report\.figures: unknown key; allowed keys in \[report\]: closeups"),
    ],
)
def test_errors_name_key_value_and_allowed(data, message):
    with pytest.raises(ConfigError, match=message):
        parse(data)


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[viewpoints\n")
    with pytest.raises(ConfigError, match=r"bad\.toml: not valid TOML"):
        load_experiment(bad)
    with pytest.raises(ConfigError, match="cannot read"):
        load_experiment(tmp_path / "absent.toml")
    bad.write_text("[[environments]]\npreset = 'iso3664'\n[viewpoints]\ndistances_m = [1.0]\nangles_deg = [0]\n"
                   "[mapping]\nlevels = 'five'\n")
    with pytest.raises(ConfigError, match=r"bad\.toml: mapping\.levels: 'five'"):
        load_experiment(bad)


@settings(max_examples=60, deadline=None)
@given(
    start=st.integers(0, 10), count=st.integers(2, 20), step=st.sampled_from([0.25, 0.5, 0.75, 1.0, 1.5])
)
def test_length_sweeps_are_exact_and_evenly_spaced(start, count, step):
    from hypothesis import assume

    stop = start + count * step
    assume(stop <= 15.0)  # the length rule: 0 to 15 mm
    config = parse({"lengths": {"start_mm": start, "stop_mm": stop, "step_mm": step}, "mapping": {"levels": 3}})
    assert len(config.lengths_mm) == count + 1
    assert config.lengths_mm[0] == start and config.lengths_mm[-1] == pytest.approx(stop)


def test_docs_reference_every_key_and_the_example_parses(tmp_path):
    import re

    from grasspixel.experiment.config import SCHEMA

    docs = (Path(__file__).parents[1] / "docs" / "experiment.md").read_text()
    for section, keys in SCHEMA.items():
        assert f"[{section}]" in docs
        for key in keys:
            assert f"| `{key}` |" in docs, (section, key)
    example = re.search(r"A complete example:\n\n```toml\n(.*?)```", docs, re.S).group(1)
    (tmp_path / "my_room.exr").write_bytes(b"x")
    (tmp_path / "lab.csv").write_text("x")
    (tmp_path / "chart.csv").write_text("x")
    (tmp_path / "exp.toml").write_text(example)
    config = load_experiment(tmp_path / "exp.toml")
    assert [e.name for e in config.environments] == ["iso3664", "lab"]
    assert config.design_overrides == {"slit_width_mm": 5.7} and config.mode == "calibrated"


def test_design_overrides_are_checked_by_the_pixel_stage():
    with pytest.raises(ConfigError, match=r"design\.slit_widht_mm: unknown key"):
        parse_experiment({"design": {"slit_widht_mm": 5.0}}, Path("/tmp"))
    with pytest.raises(ConfigError, match="slit_width_mm"):
        parse_experiment({"design": {"slit_width_mm": 40.0}}, Path("/tmp"))
