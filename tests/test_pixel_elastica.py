"""The self-weight elastica against analytic cases and an independent BVP solver."""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.errors import InputError
from grasspixel.pixel import cantilever_tip_deflection_mm, solve_elastica, solve_elastica_bvp

EI = 0.15  # N mm^2: the default blade, 1.5 GPa * 1.2 x 0.1^3 / 12 mm^4
Q = 1.065e-6  # N/mm: 905 kg/m^3 * 9.81 m/s^2 * 0.12 mm^2


@pytest.mark.parametrize("length_mm", [5.0, 10.0, 20.0])
def test_small_deflection_limit_matches_wl4_over_8ei(length_mm):
    # Horizontal cantilever (clamp at 90 degrees from the vertical), real blade stiffness and
    # weight: the deflection is below 1 % of the length, where w L^4 / (8 EI) is the exact limit.
    s = np.linspace(0.0, length_mm, 41)
    solution = solve_elastica(s, EI, Q, clamp_angle_rad=np.pi / 2)
    drop = -solution.z_mm[0, -1]
    expected = cantilever_tip_deflection_mm(length_mm, EI, Q)
    assert drop / length_mm < 0.01
    assert drop == pytest.approx(expected, rel=0.01)
    # The full small-deflection curve too: w x^2 (6 L^2 - 4 L x + x^2) / (24 EI).
    x = s
    curve = Q * x**2 * (6 * length_mm**2 - 4 * length_mm * x + x**2) / (24 * EI)
    np.testing.assert_allclose(-solution.z_mm[0], curve, rtol=0.01, atol=1e-9)
    # Root moment of a horizontal cantilever: q L^2 / 2.
    assert solution.moment_n_mm[0, 0] == pytest.approx(Q * length_mm**2 / 2, rel=0.01)
    assert abs(solution.moment_n_mm[0, -1]) < 1e-12


def test_deflection_scales_as_length_to_the_fourth():
    drops = []
    for length in (8.0, 16.0):
        s = np.linspace(0.0, length, 33)
        drops.append(-solve_elastica(s, EI, Q, clamp_angle_rad=np.pi / 2).z_mm[0, -1])
    assert drops[1] / drops[0] == pytest.approx(16.0, rel=0.01)


@pytest.mark.parametrize("load_parameter", [1.0, 5.0, 20.0])
def test_large_deflection_agrees_with_solve_bvp(load_parameter):
    # Far beyond the linear regime (the tip drops by a large part of the length).
    length = 20.0
    q = load_parameter * EI / length**3
    s = np.linspace(0.0, length, 101)
    ours = solve_elastica(s, EI, q, clamp_angle_rad=np.pi / 2)
    reference = solve_elastica_bvp(length, EI, q, clamp_angle_rad=np.pi / 2, nodes=101, tolerance=1e-10)
    np.testing.assert_allclose(ours.x_mm[0], reference.x_mm[0], atol=1e-5)
    np.testing.assert_allclose(ours.z_mm[0], reference.z_mm[0], atol=1e-5)
    if load_parameter >= 5.0:
        assert -ours.z_mm[0, -1] > 0.3 * length  # really large deflection
        # and clearly less than the linear theory predicts (it overestimates large deflections)
        assert -ours.z_mm[0, -1] < 0.9 * cantilever_tip_deflection_mm(length, EI, q)


def test_natural_shape_without_weight_is_exact():
    # q = 0: theta(s) = phi (1 - exp(-s/ell)) + kappa s; kappa alone gives a circular arc.
    length, kappa = 15.0, 0.04
    s = np.linspace(0.0, length, 31)
    arc = solve_elastica(s, EI, 0.0, curvature_per_mm=kappa)
    assert arc.x_mm[0, -1] == pytest.approx((1 - np.cos(kappa * length)) / kappa, rel=1e-7)
    assert arc.z_mm[0, -1] == pytest.approx(np.sin(kappa * length) / kappa, rel=1e-7)
    lean = solve_elastica(s, EI, 0.0, lean_rad=0.3, lean_length_mm=2.0)
    np.testing.assert_allclose(lean.theta_rad[0], 0.3 * (1 - np.exp(-s / 2.0)), atol=1e-6)  # RK4 error
    assert np.all(arc.moment_n_mm == 0.0)


def test_upright_straight_blade_stays_straight():
    s = np.linspace(0.0, 15.0, 21)
    solution = solve_elastica(s, EI, Q)
    np.testing.assert_allclose(solution.x_mm, 0.0, atol=1e-15)
    np.testing.assert_allclose(solution.z_mm[0], s, rtol=1e-12)


def test_weight_bends_a_leaning_blade_further_the_longer_it_is():
    lean = np.deg2rad(20.0)
    sags = []
    for length in (5.0, 10.0, 15.0, 20.0):
        s = np.linspace(0.0, length, 41)
        loaded = solve_elastica(s, EI, Q, lean_rad=lean, lean_length_mm=2.0)
        unloaded = solve_elastica(s, EI, 0.0, lean_rad=lean, lean_length_mm=2.0)
        assert loaded.z_mm[0, -1] < unloaded.z_mm[0, -1]  # weight lowers the tip
        sags.append(np.hypot(loaded.x_mm[0, -1] - unloaded.x_mm[0, -1], loaded.z_mm[0, -1] - unloaded.z_mm[0, -1]))
    assert np.all(np.diff(sags) > 0.0)


def test_batch_solution_equals_single_solutions():
    s = np.linspace(0.0, 12.0, 25)
    leans = np.array([0.0, 0.1, 0.25])
    curvatures = np.array([0.02, -0.01, 0.0])
    batch = solve_elastica(s, EI, 20 * Q, lean_rad=leans, lean_length_mm=1.5, curvature_per_mm=curvatures)
    for b in range(3):
        single = solve_elastica(s, EI, 20 * Q, lean_rad=leans[b], lean_length_mm=1.5, curvature_per_mm=curvatures[b])
        np.testing.assert_allclose(batch.z_mm[b], single.z_mm[0], atol=1e-12)


def test_bad_inputs():
    with pytest.raises(InputError, match="s_mm"):
        solve_elastica([0.0, 2.0, 1.0], EI, Q)
    with pytest.raises(InputError, match="bending_stiffness_n_mm2"):
        solve_elastica([0.0, 1.0], 0.0, Q)
    with pytest.raises(InputError, match="load parameter"):
        solve_elastica(np.linspace(0, 100.0, 11), EI, 1e-3)
