"""The registry of the values the paper never gave (issue 24): nominal values read from the code,
ranges checked against each parameter's rule, values applied where the code reads them."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from hypothesis import given, settings as hypothesis_settings, strategies as st

from grasspixel.errors import InputError
from grasspixel.uncertainty.parameters import (PARAMETERS, STAGES, Configuration, apply_values, default_ranges,
                                               get_parameter, parameter_range, read_nominal, uncertainty_markdown,
                                               validate_ranges)

CONTINUOUS = sorted(n for n, p in PARAMETERS.items() if not p.discrete)
DISCRETE = sorted(n for n, p in PARAMETERS.items() if p.discrete)


@pytest.fixture(scope="module")
def booth():
    return Configuration.nominal("iso3664")


@pytest.fixture(scope="module")
def classroom():
    return Configuration.nominal("classroom")


@pytest.fixture(scope="module")
def thin():
    from grasspixel.scene import GrassMaterials

    return Configuration.nominal("iso3664", materials=GrassMaterials(model="thin"))


@pytest.fixture(scope="module")
def cycles():
    from grasspixel.measure.measurement import MeasurementSettings

    return Configuration.nominal("iso3664", settings=MeasurementSettings(engine="cycles"))


def _same(a: Configuration, b: Configuration) -> bool:
    """Equal configurations; environments by their description (an HDRI environment compares by
    identity, its radiance being an array)."""
    return (a.environment.describe() == b.environment.describe()
            and dataclasses.replace(a, environment=None) == dataclasses.replace(b, environment=None))


def test_the_committed_docs_are_what_the_registry_writes_now():
    docs = Path(__file__).parents[1] / "docs" / "uncertainty.md"
    assert docs.read_text(encoding="utf-8") == uncertainty_markdown(), (
        "regenerate: python -c 'from grasspixel.uncertainty.parameters import write_uncertainty_docs; "
        "write_uncertainty_docs()'")


def test_every_parameter_is_complete_and_its_nominal_obeys_its_rule():
    for name, p in PARAMETERS.items():
        assert p.reason.strip() and p.quantity.strip() and p.narrowed_by.strip() and p.stage in STAGES, name
        nominal = p.nominal
        if p.discrete:
            allowed = p.allowed_levels()
            assert nominal in allowed and all(level in allowed for level in p.levels), name
            assert nominal in p.levels, name  # the plausible levels include what the project uses
        else:
            assert p.rule.check(name, nominal) == nominal, name
            assert p.rule.check(name, p.low) <= p.high and p.rule.check(name, p.high) >= p.low, name
            assert p.low <= nominal <= p.high, name


def test_the_nominal_is_read_from_the_code_not_copied(booth):
    """A dataclass field's nominal is what a default instance of it holds, for every parameter whose
    value lives on a part of the configuration."""
    parts = {"GrassPixelDesign": booth.design, "GrassMaterials": booth.materials,
             "MeasurementSettings": booth.settings, "Iso3664Booth": booth.environment}
    checked = 0
    for name, p in PARAMETERS.items():
        owner, _, field = p.where.partition(":")[2].partition(".")
        if owner in parts and p.nominal_value is None:
            assert getattr(parts[owner], field) == p.nominal, name
            checked += 1
    assert checked >= 15
    assert read_nominal("grasspixel.scene.assemble:build_scene(pixel_top_height_m)") == booth.pixel_top_height_m


@pytest.mark.parametrize("name", sorted(n for n, p in PARAMETERS.items() if p.stage == "twin"))
def test_each_twin_parameter_reaches_its_part_of_the_configuration(name, booth, classroom, thin, cycles):
    p = get_parameter(name)
    base = next(c for c in (booth, classroom, thin, cycles) if p.applies(c))
    value = p.levels[-1] if p.discrete else p.high
    if value == p.nominal:
        value = p.levels[0] if p.discrete else p.low
    changed = p.apply(base, value)
    assert not _same(changed, base), name  # the value reaches the configuration ...
    assert _same(p.apply(base, p.nominal), base), name  # ... and the nominal is the base itself
    assert _same(apply_values(base, {name: value}), changed)


def test_the_booth_parameters_change_nothing_in_the_classroom(classroom):
    for name in ("lamp_size_m", "lamp_distance_m", "wall_reflectance", "lamp_azimuth_offset_deg"):
        assert not get_parameter(name).applies(classroom)
        assert get_parameter(name).apply(classroom, get_parameter(name).high) is classroom
    assert "hdri_rotation_deg" in default_ranges(classroom) and "lamp_size_m" not in default_ranges(classroom)


def test_the_pixel_height_carries_the_booth_lamps_with_it(booth):
    higher = get_parameter("pixel_top_height_m").apply(booth, 0.75)
    assert higher.pixel_top_height_m == 0.75 and higher.environment.pixel_top_height_m == 0.75
    assert higher.environment.lamp_centers_m()[0, 2] == pytest.approx(booth.environment.lamp_centers_m()[0, 2] + 0.45)


def test_the_default_ranges_apply_to_both_rooms(booth, classroom):
    for configuration in (booth, classroom):
        validate_ranges(configuration, default_ranges(configuration))
    validate_ranges(booth, default_ranges(stage="reference"))


def test_a_range_the_design_refuses_fails_before_anything_renders(booth):
    # 12 yellow columns in a 4.1 mm band cannot hold 0.9 mm blades
    with pytest.raises(InputError, match=r"^yellow_rows_per_band: 8 cannot be applied: GrassPixelDesign"):
        validate_ranges(booth, {"yellow_rows_per_band": parameter_range("yellow_rows_per_band", levels=[4, 8])})


def test_unknown_names_and_wrong_kinds_of_range_are_refused():
    with pytest.raises(InputError, match="is not a parameter of the registry; allowed: yellow_lean_mm"):
        get_parameter("yellow_lean")
    with pytest.raises(InputError, match="discrete parameter takes levels"):
        parameter_range("crop", 0.0, 1.0)
    with pytest.raises(InputError, match="continuous parameter takes low and high"):
        parameter_range("crop_size", levels=[0.5])
    with pytest.raises(InputError, match="level 'moon' is not allowed"):
        parameter_range("crop", levels=["pixel", "moon"])
    with pytest.raises(InputError, match="repeat a level"):
        parameter_range("crop", levels=["top", "top"])
    assert parameter_range("yellow_rows_per_band", levels=[3.0]).levels == (3,)


@hypothesis_settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(CONTINUOUS), low=st.floats(-1e10, 1e10), high=st.floats(-1e10, 1e10))
def test_a_continuous_range_is_accepted_exactly_when_both_ends_obey_the_rule(name, low, high):
    rule = get_parameter(name).rule

    def ok(value):
        above = rule.low is None or (value > rule.low if rule.low_open else value >= rule.low)
        return math.isfinite(value) and above and (rule.high is None or value <= rule.high)

    if ok(low) and ok(high) and low <= high:
        r = parameter_range(name, low, high)
        assert (r.low, r.high) == (low, high) and r.held == (low == high)
        assert r.value_at(0.0) == low and r.value_at(1.0) == pytest.approx(high)
    else:
        with pytest.raises(InputError, match=f"^{name}[ :]"):
            parameter_range(name, low, high)


@given(name=st.sampled_from(DISCRETE), unit=st.floats(0.0, 1.0))
def test_every_point_of_the_unit_interval_is_a_level(name, unit):
    r = parameter_range(name)
    assert r.value_at(unit) in r.levels
    assert r.value_at(0.0) == r.levels[0] and r.value_at(1.0) == r.levels[-1]


def test_configuration_replaces_parts_without_touching_the_base(booth):
    changed = apply_values(booth, {"yellow_lean_mm": 3.0, "crop": "top", "material_model": "thin"})
    assert (changed.design.yellow_lean_mm, changed.settings.crop, changed.materials.model) == (3.0, "top", "thin")
    assert dataclasses.replace(changed.design, yellow_lean_mm=booth.design.yellow_lean_mm) == booth.design
    assert booth.design.yellow_lean_mm == get_parameter("yellow_lean_mm").nominal
