"""Planar Euler elastica of a green blade: a large-deflection cantilever under its own weight.

Section 4.1 of the paper applies "physical simulation" to the green grass. We model each blade's
free part (above the slit exit) as an inextensible elastic strip bending through its thickness
(the weak axis) in a vertical plane. With arc length ``s`` from the clamp (0) to the free tip
(``L``), ``theta(s)`` the angle of the tangent from the vertical (positive towards the bending
direction), horizontal ``x`` and height ``z``:

.. math::

    EI\\,(\\theta'(s) - \\kappa_0(s)) = m(s), \\qquad
    m'(s) = -q\\,(L - s)\\sin\\theta(s), \\qquad
    x' = \\sin\\theta, \\quad z' = \\cos\\theta,

with the clamp ``theta(0) = theta_c`` and the free tip ``m(L) = 0``. ``m`` is the bending moment of
the weight ``q = rho g A`` of the blade beyond ``s``; ``kappa_0(s)`` is the curvature of the
stress-free (natural) shape. Each blade's natural shape is an individual lean ``phi`` that develops
over a short length ``ell`` above the clamp plus a constant natural curvature ``kappa``:

.. math::

    \\kappa_0(s) = \\frac{\\phi}{\\ell} e^{-s/\\ell} + \\kappa.

So a blade just out of the slit stands straight; a longer free part shows its lean and curl and
sags more under its weight (the deflection grows as ``q L^4 / (8 EI)`` in the small-deflection
limit).

:func:`solve_elastica` solves the two-point problem by shooting on the root moment ``m(0)`` with
classical fourth-order Runge-Kutta on a given grid of arc lengths and Newton's method (the
sensitivity comes from the variational equations), vectorised over many blades at once. The
natural shape enters in closed form (``theta = theta_natural + psi``), so only the smooth elastic
part ``psi`` is integrated.
:func:`solve_elastica_bvp` solves the same problem with :func:`scipy.integrate.solve_bvp`; it is
slower and serves as an independent check. Shooting is reliable for load parameters
``q L^3 / EI`` up to :data:`MAX_LOAD_PARAMETER` (a default blade at 20 mm free length has 0.06). :func:`cantilever_tip_deflection_mm` is the classical
small-deflection result for a horizontal cantilever under a uniform load.

Units: mm, N (so ``EI`` in N mm^2 and ``q`` in N/mm), radians.

References
----------
Paper, Section 4.1. L. Euler, *Methodus inveniendi lineas curvas* (1744), Additamentum I;
S. P. Timoshenko and J. M. Gere, *Theory of Elastic Stability* (1961), Section 2.7.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = [
    "ElasticaSolution",
    "solve_elastica",
    "solve_elastica_bvp",
    "cantilever_tip_deflection_mm",
    "MAX_LOAD_PARAMETER",
]

#: Largest load parameter q L^3 / EI accepted by :func:`solve_elastica`. Shooting agrees with
#: solve_bvp to 1e-8 relative up to about 25 (tests check 20); beyond, the shooting problem is
#: ill-conditioned. The default grass pixel stays below 0.1.
MAX_LOAD_PARAMETER = 25.0


@dataclass(frozen=True)
class ElasticaSolution:
    """Shapes of a batch of blades on a common arc-length grid.

    Attributes
    ----------
    s_mm
        Arc length of the nodes, shape (K,), from 0 (clamp) to the free length (tip).
    theta_rad
        Tangent angle from the vertical at each node, shape (B, K).
    x_mm, z_mm
        Horizontal offset (in the bending direction) and height above the clamp, shape (B, K).
    moment_n_mm
        Bending moment at each node, shape (B, K); zero at the tip.
    iterations
        Newton iterations used.
    """

    s_mm: NDArray[np.float64]
    theta_rad: NDArray[np.float64]
    x_mm: NDArray[np.float64]
    z_mm: NDArray[np.float64]
    moment_n_mm: NDArray[np.float64]
    iterations: int


def _natural_curvature(s, lean_rad, lean_length_mm, curvature_per_mm):
    return lean_rad / lean_length_mm * np.exp(-s / lean_length_mm) + curvature_per_mm


def solve_elastica(
    s_mm: ArrayLike,
    bending_stiffness_n_mm2: float,
    weight_n_per_mm: float,
    clamp_angle_rad: ArrayLike = 0.0,
    lean_rad: ArrayLike = 0.0,
    lean_length_mm: float = 1.0,
    curvature_per_mm: ArrayLike = 0.0,
    tolerance: float = 1e-12,
    max_iterations: int = 30,
    initial_moment_n_mm: ArrayLike | None = None,
) -> ElasticaSolution:
    """Solve the self-weight elastica of a batch of cantilevered blades by RK4 shooting.

    Parameters
    ----------
    s_mm
        Increasing arc lengths of the output nodes, shape (K,), starting at 0; the last one is the
        free length ``L``. The RK4 steps are the intervals between nodes.
    bending_stiffness_n_mm2
        ``EI`` in N mm^2 (Young's modulus times the second moment of area).
    weight_n_per_mm
        Distributed self-weight ``q = rho g A`` in N/mm, acting downwards (-z).
    clamp_angle_rad
        Tangent angle at the clamp from the vertical, scalar or (B,). 0 is upright; pi/2 is a
        horizontal cantilever.
    lean_rad, lean_length_mm, curvature_per_mm
        Natural shape per blade (scalars or (B,)): lean ``phi`` reached over ``ell`` and constant
        natural curvature ``kappa`` (module docstring).
    tolerance
        Convergence on the tip moment, relative to ``q L^2 + EI / L``-scaled moments.
    max_iterations
        Newton iterations before giving up.
    initial_moment_n_mm
        Starting guess of the root moment per blade (e.g. from a nearby free length).

    Returns
    -------
    ElasticaSolution

    Raises
    ------
    InputError
        For a bad grid or non-positive stiffness, or when Newton does not converge.

    Examples
    --------
    Horizontal cantilever, light load: tip drop against q L^4 / (8 EI).

    >>> s = np.linspace(0.0, 20.0, 41)
    >>> sol = solve_elastica(s, 0.15, 1e-6, clamp_angle_rad=np.pi / 2)
    >>> drop = -sol.z_mm[0, -1]
    >>> round(float(drop / cantilever_tip_deflection_mm(20.0, 0.15, 1e-6)), 4)
    1.0
    """
    s = _check_elastica_inputs(s_mm, bending_stiffness_n_mm2, weight_n_per_mm, lean_length_mm)
    clamp, lean, kappa = np.broadcast_arrays(
        np.atleast_1d(np.asarray(clamp_angle_rad, dtype=np.float64)),
        np.atleast_1d(np.asarray(lean_rad, dtype=np.float64)),
        np.atleast_1d(np.asarray(curvature_per_mm, dtype=np.float64)),
    )
    batch = clamp.shape[0]
    EI, q, ell = float(bending_stiffness_n_mm2), float(weight_n_per_mm), float(lean_length_mm)
    L = float(s[-1])
    if initial_moment_n_mm is None:
        # Moment of the weight of the natural (unloaded) shape about the clamp: exact for q -> 0.
        m0 = _rest_root_moment(s, q, clamp, lean, ell, kappa)
    else:
        m0 = np.broadcast_to(np.asarray(initial_moment_n_mm, dtype=np.float64), (batch,)).copy()
    scale = q * L * L + EI / max(L, 1e-12) * 1e-6 + 1e-300
    solved = _newton_root_moment(lambda m: _shoot(m, s, (clamp, lean, ell, kappa), EI, q), m0, tolerance * scale,
                                 max_iterations)
    if solved is not None:
        out, iteration = solved
        return ElasticaSolution(s, out[0], out[2], out[3], out[1], iteration)
    raise InputError(
        f"elastica: no convergence after {max_iterations} Newton steps for free length {L:g} mm "
        f"(load parameter q L^3 / EI = {q * L**3 / EI:.3g}); the blade is too long or too soft"
    )


def _check_elastica_inputs(s_mm: ArrayLike, bending_stiffness_n_mm2: float, weight_n_per_mm: float,
                           lean_length_mm: float) -> NDArray[np.float64]:
    """The grid of :func:`solve_elastica` after checking it, the stiffness, the load and its regime."""
    s = np.asarray(s_mm, dtype=np.float64)
    if s.ndim != 1 or len(s) < 2 or s[0] != 0.0 or np.any(np.diff(s) <= 0.0):
        raise InputError("s_mm: expected an increasing 1-D grid of at least 2 nodes starting at 0")
    if not bending_stiffness_n_mm2 > 0.0:
        raise InputError(f"bending_stiffness_n_mm2 = {bending_stiffness_n_mm2!r}: must be > 0")
    if not weight_n_per_mm >= 0.0:
        raise InputError(f"weight_n_per_mm = {weight_n_per_mm!r}: must be >= 0")
    if not lean_length_mm > 0.0:
        raise InputError(f"lean_length_mm = {lean_length_mm!r}: must be > 0")
    load_parameter = weight_n_per_mm * float(s[-1]) ** 3 / bending_stiffness_n_mm2
    if load_parameter > MAX_LOAD_PARAMETER:
        raise InputError(
            f"elastica: load parameter q L^3 / EI = {load_parameter:.3g} exceeds "
            f"{MAX_LOAD_PARAMETER:g}, where shooting is no longer reliable; use solve_elastica_bvp"
        )
    return s


def _shoot(m0, s, shape, EI, q):
    """Integrate every blade from the clamp with root moment ``m0`` (RK4 on the grid ``s``).

    Returns the (angle, moment, x, z) nodes, the tip moments and their derivatives by ``m0``.
    ``shape`` is (clamp, lean, ell, kappa): theta = natural shape (closed form) + elastic part psi,
    so RK4 integrates only the smooth elastic part even when the lean develops over less than a
    step.
    """
    clamp, lean, ell, kappa = shape
    batch = clamp.shape[0]
    L = float(s[-1])

    def natural(si):
        return clamp + lean * (1.0 - np.exp(-si / ell)) + kappa * si

    def rates(si, psi, moment, dpsi, dmoment):
        arm = q * (L - si)
        theta = natural(si) + psi
        sin_t, cos_t = np.sin(theta), np.cos(theta)
        return (
            moment / EI,
            -arm * sin_t,
            sin_t,
            cos_t,
            dmoment / EI,
            -arm * cos_t * dpsi,
        )

    psi = np.zeros(batch)
    moment = m0.copy()
    x = np.zeros(batch)
    z = np.zeros(batch)
    dpsi = np.zeros(batch)
    dmoment = np.ones(batch)
    out = np.empty((4, batch, len(s)))
    out[:, :, 0] = natural(0.0), moment, x, z
    state = [psi, moment, x, z, dpsi, dmoment]
    for k, h in enumerate(np.diff(s)):
        sk = s[k]
        k1 = rates(sk, *_pick(state))
        k2 = rates(sk + 0.5 * h, *_pick([a + 0.5 * h * b for a, b in zip(state, k1)]))
        k3 = rates(sk + 0.5 * h, *_pick([a + 0.5 * h * b for a, b in zip(state, k2)]))
        k4 = rates(sk + h, *_pick([a + h * b for a, b in zip(state, k3)]))
        state = [a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                 for a, b1, b2, b3, b4 in zip(state, k1, k2, k3, k4)]
        out[:, :, k + 1] = natural(s[k + 1]) + state[0], state[1], state[2], state[3]
    return out, state[1], state[5]


def _newton_root_moment(shoot, m0, tolerance_n_mm: float, max_iterations: int):
    """Damped Newton on the root moment until every tip moment is within ``tolerance_n_mm``.

    Returns the converged nodes and the iteration count, or None when it does not converge.
    """
    batch = m0.shape[0]
    out, tip_moment, sensitivity = shoot(m0)
    for iteration in range(1, max_iterations + 1):
        residual = np.abs(tip_moment)
        if np.all(residual <= tolerance_n_mm):
            return out, iteration
        if np.any(sensitivity == 0.0) or not np.all(np.isfinite(sensitivity)):
            return None
        # Damped Newton: halve the step of any blade whose tip moment grew (heavy, soft blades).
        step = -tip_moment / sensitivity
        factor = np.ones(batch)
        for _ in range(12):
            trial, trial_moment, trial_sensitivity = shoot(m0 + factor * step)
            worse = ~(np.abs(trial_moment) < residual) & (residual > tolerance_n_mm)
            if not np.any(worse):
                break
            factor = np.where(worse, 0.5 * factor, factor)
        m0 = m0 + factor * step
        out, tip_moment, sensitivity = trial, trial_moment, trial_sensitivity
    return None


def _pick(state):
    return state[0], state[1], state[4], state[5]


def _rest_root_moment(s, q, clamp, lean, ell, kappa):
    # theta of the natural shape integrated in closed form, x by the trapezoid rule.
    theta = clamp[:, None] + lean[:, None] * (1.0 - np.exp(-s[None, :] / ell)) + kappa[:, None] * s[None, :]
    sin_t = np.sin(theta)
    dx = 0.5 * (sin_t[:, 1:] + sin_t[:, :-1]) * np.diff(s)
    x = np.concatenate([np.zeros((len(clamp), 1)), np.cumsum(dx, axis=1)], axis=1)
    return q * np.sum(0.5 * (x[:, 1:] + x[:, :-1]) * np.diff(s), axis=1)


def solve_elastica_bvp(
    length_mm: float,
    bending_stiffness_n_mm2: float,
    weight_n_per_mm: float,
    clamp_angle_rad: float = 0.0,
    lean_rad: float = 0.0,
    lean_length_mm: float = 1.0,
    curvature_per_mm: float = 0.0,
    nodes: int = 101,
    tolerance: float = 1e-9,
) -> ElasticaSolution:
    """Solve one blade's elastica with :func:`scipy.integrate.solve_bvp` (reference solver).

    Same model and arguments as :func:`solve_elastica` (scalars, one blade); the output grid is
    ``nodes`` evenly spaced arc lengths.
    """
    from scipy.integrate import solve_bvp

    EI, q, L, ell = bending_stiffness_n_mm2, weight_n_per_mm, float(length_mm), lean_length_mm
    if not L > 0.0:
        raise InputError(f"length_mm = {length_mm!r}: must be > 0")

    def rhs(si, y):
        theta, moment, x, z = y
        return np.vstack([
            _natural_curvature(si, lean_rad, ell, curvature_per_mm) + moment / EI,
            -q * (L - si) * np.sin(theta),
            np.sin(theta),
            np.cos(theta),
        ])

    def bc(ya, yb):
        return np.array([ya[0] - clamp_angle_rad, yb[1], ya[2], ya[3]])

    s = np.linspace(0.0, L, nodes)
    guess = np.zeros((4, nodes))
    guess[0] = clamp_angle_rad + lean_rad * (1 - np.exp(-s / ell)) + curvature_per_mm * s
    guess[2] = np.cumsum(np.r_[0.0, 0.5 * (np.sin(guess[0][1:]) + np.sin(guess[0][:-1])) * np.diff(s)])
    guess[3] = np.cumsum(np.r_[0.0, 0.5 * (np.cos(guess[0][1:]) + np.cos(guess[0][:-1])) * np.diff(s)])
    result = solve_bvp(rhs, bc, s, guess, tol=tolerance, max_nodes=100000)
    if not result.success:
        raise InputError(f"elastica (solve_bvp): {result.message}")
    y = result.sol(s)
    return ElasticaSolution(s, y[0][None], y[2][None], y[3][None], y[1][None], int(result.niter))


def cantilever_tip_deflection_mm(
    length_mm: float, bending_stiffness_n_mm2: float, weight_n_per_mm: float
) -> float:
    """Small-deflection tip deflection of a cantilever under a uniform load, ``w L^4 / (8 EI)``.

    Examples
    --------
    >>> round(cantilever_tip_deflection_mm(10.0, 1.0, 8e-4), 6)
    1.0
    """
    return weight_n_per_mm * length_mm**4 / (8.0 * bending_stiffness_n_mm2)
