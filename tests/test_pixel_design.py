"""GrassPixelDesign: the paper's numbers as defaults, derived layout, validation messages."""

from __future__ import annotations

import dataclasses

import pytest

from grasspixel.errors import InputError
from grasspixel.pixel import GrassPixelDesign


def test_defaults_are_the_papers_numbers():
    d = GrassPixelDesign()
    # Section 3.2.
    assert (d.foundation_width_mm, d.foundation_depth_mm, d.foundation_thickness_mm) == (33.5, 33.5, 15.0)
    assert d.slit_count == 3 and d.slit_width_mm == 5.70
    assert d.yellow_height_mm == 10.0
    assert (d.pin_width_mm, d.pin_depth_mm, d.pin_height_mm) == (24.0, 24.0, 65.0)
    assert (d.frame_width_mm, d.frame_depth_mm, d.frame_height_mm) == (110.0, 110.0, 300.0)
    assert d.max_green_length_mm == 15.0
    assert d.green_youngs_modulus_pa == 1.5e9 and d.green_density_kg_m3 == 905.0


def test_even_slit_layout_gives_equal_bands():
    d = GrassPixelDesign()
    bands = [x1 - x0 for x0, x1 in d.band_bounds_x_mm]
    assert bands == pytest.approx([(33.5 - 3 * 5.7) / 4] * 4, abs=1e-12)
    slits = [x1 - x0 for x0, x1 in d.slit_bounds_x_mm]
    assert slits == pytest.approx([5.7] * 3, abs=1e-12)
    assert d.slit_centers_x_mm == pytest.approx((-9.8, 0.0, 9.8), abs=1e-12)
    # Bands and slits tile the foundation width exactly.
    assert sum(bands) + sum(slits) == pytest.approx(33.5, abs=1e-12)


def test_explicit_pitch_moves_the_slits():
    # Narrower middle bands (3.45 mm) hold three columns of yellow blades.
    d = GrassPixelDesign(slit_pitch_mm=9.15, yellow_rows_per_band=3)
    assert d.slit_centers_x_mm == pytest.approx((-9.15, 0.0, 9.15))
    assert d.slit_bounds_x_mm[-1][1] == pytest.approx(12.0)


def test_blade_mechanics_from_width_and_thickness():
    d = GrassPixelDesign(green_blade_width_mm=1.5, green_blade_thickness_mm=0.2)
    assert d.green_second_moment_mm4 == pytest.approx(1.5 * 0.2**3 / 12)
    # E [N/mm^2] * I [mm^4]
    assert d.green_bending_stiffness_n_mm2 == pytest.approx(1500.0 * 1.5 * 0.008 / 12)
    # rho g A in N/mm: 905 kg/m^3 * 9.81 m/s^2 * 0.3e-6 m^2 = 2.663e-3 N/m
    assert d.green_weight_n_per_mm == pytest.approx(905 * 9.81 * 0.3e-6 / 1000)


def test_counts():
    d = GrassPixelDesign(green_columns_per_slit=3, green_rows_per_slit=10)
    assert d.green_blades_per_slit == 30 and d.green_blade_count == 90
    # 4 bands x 4 columns x (24 along the slits + 2 x 4 in the end rims) + 3 slits x 4 columns x 2 x 4.
    assert GrassPixelDesign().yellow_blade_count == 4 * 4 * 32 + 3 * 4 * 8


def test_hashable_and_immutable():
    d = GrassPixelDesign()
    assert hash(d) == hash(GrassPixelDesign())
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.slit_width_mm = 4.0  # type: ignore[misc]


@pytest.mark.parametrize(
    "changes, field, allowed",
    [
        ({"slit_width_mm": 40.0}, "slit_width_mm", "smaller than foundation_width_mm"),
        ({"slit_count": 6}, "slit_count", "do not fit"),
        ({"slit_pitch_mm": 5.0}, "slit_pitch_mm", "must exceed slit_width_mm"),
        ({"slit_pitch_mm": 15.0}, "slit_pitch_mm", "span"),
        ({"slit_length_mm": 33.5}, "slit_length_mm", "smaller than foundation_depth_mm"),
        ({"foundation_thickness_mm": -1.0}, "foundation_thickness_mm", "> 0"),
        ({"green_blade_width_mm": 0.0}, "green_blade_width_mm", "> 0"),
        ({"yellow_jitter_mm": -0.1}, "yellow_jitter_mm", ">= 0"),
        ({"yellow_jitter_mm": 0.6}, "yellow_jitter_mm", "half the smallest yellow cell"),
        ({"yellow_semi_minor_mm": 0.5}, "yellow_semi_minor_mm", "must not exceed yellow_semi_major_mm"),
        ({"yellow_tip_scale": 1.5}, "yellow_tip_scale", "(0, 1]"),
        ({"slit_count": 2.5}, "slit_count", "integer"),
        ({"green_rows_per_slit": True}, "green_rows_per_slit", "integer"),
        ({"green_rows_per_slit": 0}, "green_rows_per_slit", ">= 1"),
        ({"green_rows_per_slit": 30}, "green_rows_per_slit", "needs a cell"),
        ({"green_blade_thickness_mm": 2.0}, "green_blade_thickness_mm", "must not exceed green_blade_width_mm"),
        ({"green_lean_max_deg": 85.0}, "green_lean_max_deg", "[0, 80)"),
        ({"green_confined_height_mm": 10.5}, "green_confined_height_mm", "must not exceed yellow_height_mm"),
        ({"yellow_slit_overhang_mm": -0.5}, "yellow_slit_overhang_mm", ">= 0"),
        ({"yellow_slit_overhang_mm": 3.5}, "yellow_slit_overhang_mm", "leave the green"),
        ({"max_green_length_mm": 40.0}, "max_green_length_mm", "green_blade_length_mm - foundation_thickness_mm"),
        ({"frame_width_mm": 70.0}, "frame_width_mm", "wider than the foundation"),
        ({"frame_height_mm": 100.0}, "frame_height_mm", "lowest pin"),
        ({"pin_width_mm": 1.0}, "pin_width_mm", "does not lie over the pin"),
        ({"green_youngs_modulus_pa": float("nan")}, "green_youngs_modulus_pa", "finite"),
        ({"seed": -3}, "seed", ">= 0"),
        ({"foundation_width_mm": "wide"}, "foundation_width_mm", "number"),
    ],
)
def test_validation_names_field_value_and_rule(changes, field, allowed):
    with pytest.raises(InputError) as info:
        GrassPixelDesign(**changes)
    message = str(info.value)
    assert f"GrassPixelDesign.{field} = " in message
    if field in changes:
        assert f"= {changes[field]!r}:" in message
    assert allowed in message
