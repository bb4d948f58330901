"""The fast calibrator (``method="fast"``): a per-channel image surrogate, verified by renders.

Why it can be cheap (docs/architecture.md, "Where speed comes from"). In an RGB renderer the expected
value of channel k of *every pixel* of a window depends only on the channel-k scattering colors
(y_k, g_k) of the two grasses: light transport in one channel never sees the other channels'
inputs. So the six-dimensional problem hides three two-dimensional response surfaces per pixel,
and **one render samples all three at once**: a render at (M_Y, M_G) is a sample of channel r
at (y_r, g_r), of channel g at (y_g, g_g) and of channel b at (y_b, g_b).

The method, per viewpoint and calibration length l:

1. *Design*: render at 5 points: the centre of the paper's ranges and the 4 corners of each
   channel's (y_k, g_k) square (the same unit point for the three channels of a render). 5
   renders give every channel a 5-point design over its whole square.
2. *Surrogate*: per channel and pixel, a thin-plate-spline interpolant with a linear tail in
   (y_k, g_k) through the rendered values (developed: clipped to the 16-bit TIFF range, as the
   evaluator measures them; clipping is per pixel and per channel, so it keeps channels apart). It is linear in the data, so its weights are solved
   once for all pixels; a candidate's window image costs one small matrix product per channel.
3. *Optimise the exact pipeline on the surrogate*: predicted raw window -> the per-pixel colour
   correction to the real chart -> mean -> Lab -> dE00 to the measured Lab, summed in squares
   over D (Eq. 3's denominator), minimised globally over the paper's six-dimensional box with
   SciPy's differential evolution (vectorised, seeded, L-BFGS-B polish). It renders nothing.
4. *Verify*: render at the optimum. The verified dE00 is what counts: success when it is below
   1.0 at every length of D. Otherwise the render joins the surrogate's data (exactly where the
   search goes, so the surrogate sharpens there) and steps 3-4 repeat.

Common random numbers: every render uses the same seed, so the surrogate's data are smooth in
the materials and a verification is exactly a sample of the same function.

Out of reach. When a measured Lab cannot be produced by any scattering color in the ranges, the
surrogate's optimum sits on the edge of the box with a large residual; once a verification render
at that optimum confirms the surrogate (verified and predicted dE00 agree) in two consecutive
iterations, or the budget is spent, the calibrator raises
:class:`~grasspixel.errors.CalibrationError` naming the viewpoint, the lengths, the best verified
dE00 and the genes pinned at the bounds, instead of returning a wrong answer.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import differential_evolution

from grasspixel.calibrate.objective import DELTA_E_STOP, Evaluator, SearchBox, paper_search_box
from grasspixel.calibrate.result import CalibrationResult, verified_delta_e
from grasspixel.color import acescg_to_lab, delta_e00
from grasspixel.errors import CalibrationError, InputError

__all__ = ["FastSettings", "ChannelSurrogate", "calibrate_fast", "GENE_NAMES"]

GENE_NAMES = ("yellow_r", "yellow_g", "yellow_b", "green_r", "green_g", "green_b")


@dataclass(frozen=True)
class FastSettings:
    """Settings of :func:`calibrate_fast`.

    Attributes
    ----------
    max_iterations
        Verification renders (per viewpoint and length) after the design.
    optimizer_popsize, optimizer_maxiter, optimizer_seed
        Differential evolution on the surrogate (it renders nothing; seeded for repeatability).
    edge_tolerance
        A gene within this fraction of its range from a bound counts as pinned at the bound.
    unreachable_factor
        The surrogate's best max dE00 must exceed ``unreachable_factor * delta_e_stop`` to call
        the target out of reach.
    agreement_delta_e
        Verified and predicted max dE00 within this are said to agree.
    smoothing
        Relative regularisation of the thin-plate spline (tiny: the data are common-random-number
        renders, nearly a smooth function).
    """

    max_iterations: int = 12
    optimizer_popsize: int = 12
    optimizer_maxiter: int = 150
    optimizer_seed: int = 0
    edge_tolerance: float = 0.02
    unreachable_factor: float = 2.0
    agreement_delta_e: float = 0.5
    smoothing: float = 1e-9
    initial_design: str = "center+corners"

    @property
    def points_at_most(self) -> int:
        """Points rendered at most (the design, then one verification per iteration), each at
        every calibration length of every viewpoint: the calibration's render budget.

        >>> FastSettings().points_at_most
        17
        """
        return len(_design(self.initial_design)) + int(self.max_iterations)


def _tps(r: NDArray[np.float64]) -> NDArray[np.float64]:
    with np.errstate(divide="ignore", invalid="ignore"):
        value = r * r * np.log(r)
    return np.where(r > 0, value, 0.0)


class ChannelSurrogate:
    """Per-pixel, per-channel interpolant of raw window images in (y_k, g_k).

    Parameters
    ----------
    box
        The search box; points are stored in its unit coordinates.
    smoothing
        Added to the kernel diagonal (relative to its scale).

    Examples
    --------
    >>> from grasspixel.calibrate.objective import AnalyticSimulator
    >>> sim, box = AnalyticSimulator(noise_relative=0.0), paper_search_box()
    >>> s = ChannelSurrogate(box)
    >>> for u in _design("center+corners"):
    ...     x = box.from_unit(u)
    ...     s.add(x, sim.window_image(x[:3], x[3:], 15.0))
    >>> x = box.from_unit([0.3, 0.6, 0.2, 0.7, 0.4, 0.5])
    >>> truth = sim.window_image(x[:3], x[3:], 15.0).mean(axis=(0, 1))
    >>> error = np.abs(s.predict(x[None])[0].mean(axis=0) / truth - 1)
    >>> bool(error.max() < 0.06)
    True
    """

    def __init__(self, box: SearchBox, smoothing: float = 1e-9) -> None:
        self.box = box
        self.smoothing = float(smoothing)
        self._units: list[NDArray[np.float64]] = []
        self._images: list[NDArray[np.float64]] = []
        self._fitted: list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]] | None = None
        self.shape: tuple[int, int] | None = None

    def __len__(self) -> int:
        return len(self._units)

    def add(self, x: Sequence[float], image: NDArray) -> None:
        """Add a rendered window image at materials ``x`` (6 genes)."""
        array = np.asarray(image, dtype=np.float64)
        if self.shape is None:
            self.shape = array.shape[:2]
        elif array.shape[:2] != self.shape:
            raise InputError(f"surrogate: image of shape {array.shape} differs from {self.shape}")
        self._units.append(self.box.to_unit(x))
        self._images.append(array.reshape(-1, 3))
        self._fitted = None
        self._moments = {}

    def _channel_data(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        points = np.array([[u[k], u[3 + k]] for u in self._units])
        values = np.array([img[:, k] for img in self._images])
        # Merge repeated (y_k, g_k): the channel saw the same inputs; average its samples.
        unique: list[NDArray[np.float64]] = []
        sums: list[NDArray[np.float64]] = []
        counts: list[int] = []
        for p, v in zip(points, values):
            for i, q in enumerate(unique):
                if np.max(np.abs(p - q)) < 1e-7:
                    sums[i] = sums[i] + v
                    counts[i] += 1
                    break
            else:
                unique.append(p)
                sums.append(v.copy())
                counts.append(1)
        return np.array(unique), np.array([s / c for s, c in zip(sums, counts)])

    def _fit(self) -> None:
        fitted = []
        for k in range(3):
            points, values = self._channel_data(k)
            n = len(points)
            if n < 3:
                raise CalibrationError(f"surrogate: channel {k} has {n} distinct points; at least 3 are needed")
            r = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
            kernel = _tps(r) + self.smoothing * np.eye(n)
            poly = np.hstack([np.ones((n, 1)), points])
            system = np.zeros((n + 3, n + 3))
            system[:n, :n] = kernel
            system[:n, n:] = poly
            system[n:, :n] = poly.T
            inverse = np.linalg.pinv(system)[:, :n]  # maps data rows to kernel and tail coefficients
            fitted.append((points, inverse, values))
        self._fitted = fitted

    def weights(self, k: int, queries: NDArray[np.float64]) -> NDArray[np.float64]:
        """Interpolation weights (m, n) of channel k at unit points ``queries`` (m, 2)."""
        if self._fitted is None:
            self._fit()
        points, inverse, _ = self._fitted[k]  # type: ignore[index]
        r = np.linalg.norm(queries[:, None, :] - points[None, :, :], axis=-1)
        basis = np.hstack([_tps(r), np.ones((len(queries), 1)), queries])
        return basis @ inverse

    def _moment_tensors(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        if self._fitted is None:
            self._fit()
        cached = self._moments.get(k)
        if cached is None:
            _, _, values = self._fitted[k]  # type: ignore[index]
            npix = values.shape[1]
            first = values.mean(axis=1)
            second = values @ values.T / npix
            third = np.einsum("ip,jp,lp->ijl", values, values, values, optimize=True) / npix
            cached = (first, second, third)
            self._moments[k] = cached
        return cached

    def pixel_moments(self, x: NDArray[np.float64], unit: bool = False) -> NDArray[np.float64]:
        """Window means of p, p^2 and p^3 per channel, shape (m, 3 powers, 3 channels).

        Exact for the interpolant: a predicted pixel is w . F, so the mean of its square is the
        quadratic form w^T (F F^T / n_px) w and the mean of its cube a cubic form; the cost no
        longer grows with the window's pixel count.
        """
        units = np.atleast_2d(np.asarray(x, dtype=np.float64))
        if not unit:
            units = self.box.to_unit(units)
        out = np.empty((len(units), 3, 3))
        for k in range(3):
            first, second, third = self._moment_tensors(k)
            w = self.weights(k, units[:, [k, 3 + k]])
            n = w.shape[1]
            out[:, 0, k] = w @ first
            out[:, 1, k] = np.einsum("mi,ij,mj->m", w, second, w)
            folded = (w @ third.reshape(n, n * n)).reshape(len(w), n, n)
            out[:, 2, k] = np.einsum("mi,mij,mj->m", w, folded, w)
        return out

    def predict(self, x: NDArray[np.float64], unit: bool = False) -> NDArray[np.float64]:
        """Predicted raw window pixels (m, h*w, 3) at materials ``x`` (m, 6)."""
        if self._fitted is None:
            self._fit()
        units = np.atleast_2d(np.asarray(x, dtype=np.float64))
        if not unit:
            units = self.box.to_unit(units)
        out = np.empty((len(units), self._images[0].shape[0], 3))
        for k in range(3):
            _, _, values = self._fitted[k]  # type: ignore[index]
            out[:, :, k] = self.weights(k, units[:, [k, 3 + k]]) @ values
        return out


def _design(kind: str) -> list[NDArray[np.float64]]:
    if kind != "center+corners":
        raise InputError(f"initial_design: {kind!r} is not known; allowed: 'center+corners'")
    corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
    design = [np.full(6, 0.5)]
    for cy, cg in corners:
        design.append(np.array([cy, cy, cy, cg, cg, cg]))
    return design


#: Expansions of the corrections whose terms are per-channel powers: from pixel moments
#: (m, power, channel) to the window mean of the expansion (m, terms).
_MOMENT_EXPANSIONS: dict[str | None, Callable[[NDArray[np.float64]], NDArray[np.float64]]] = {
    None: lambda m: m[:, 0, :],
    "linear": lambda m: m[:, 0, :],
    "affine": lambda m: np.concatenate([m[:, 0, :], np.ones((len(m), 1))], axis=1),
    "plantcv": lambda m: np.concatenate([m[:, 0, :], m[:, 1, :], m[:, 2, :]], axis=1),
}


class _Problem:
    """The surrogate objective over every (viewpoint, length)."""

    def __init__(self, evaluators: Sequence[Evaluator], box: SearchBox, smoothing: float) -> None:
        self.evaluators = list(evaluators)
        self.box = box
        self.terms = []  # (evaluator, length, surrogate, measured Lab)
        for ev in self.evaluators:
            for length in ev.target.lengths_mm:
                self.terms.append((ev, length, ChannelSurrogate(box, smoothing), ev.target.lab_at(length)))
        # per term, the evaluator's Lab minus the Lab of the developed image at the last render: zero for
        # the tiff estimator, the drift the jackknife removes for it (smooth in the colours), added to
        # the surrogate's predictions so that they predict the evaluator's own measurement
        self.offsets = [np.zeros(3) for _ in self.terms]

    def render(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Render at x for every term, add to the surrogates; return the verified dE00 per term."""
        values = []
        for j, (ev, length, surrogate, lab) in enumerate(self.terms):
            image = ev.develop(ev.image(x[:3], x[3:], length))
            surrogate.add(x, image)
            measured = ev.labs(x[:3], x[3:], (length,))[0]  # the same renders, measured by the evaluator
            self.offsets[j] = measured - ev.measure(image)
            values.append(float(delta_e00(lab, measured)))
        return np.array(values)

    def predict_delta_e(self, units: NDArray[np.float64]) -> NDArray[np.float64]:
        """Surrogate dE00, shape (m, terms), at unit points (m, 6)."""
        result = np.empty((len(units), len(self.terms)))
        for j, (ev, _length, surrogate, lab) in enumerate(self.terms):
            correction = ev.correction
            method = None if correction is None else correction.method
            if method in _MOMENT_EXPANSIONS and not getattr(correction, "clip", False):
                # Polynomial corrections are linear in per-channel powers of the pixel: the
                # corrected window mean is the expansion of the pixel moments times the matrix.
                moments = surrogate.pixel_moments(units, unit=True)
                expanded = _MOMENT_EXPANSIONS[method](moments)
                mean_rgb = expanded if correction is None else expanded @ correction.coefficients
            else:
                pixels = surrogate.predict(units, unit=True)
                if correction is not None:
                    pixels = correction.apply(pixels)
                mean_rgb = pixels.mean(axis=1)
            labs = acescg_to_lab(mean_rgb) + self.offsets[j]
            result[:, j] = delta_e00(np.broadcast_to(lab, labs.shape), labs)
        return result

    def objective(self, u: NDArray[np.float64]) -> NDArray[np.float64] | float:
        # differential_evolution(vectorized=True) passes (6, S); its polish passes (6,).
        array = np.asarray(u, dtype=np.float64)
        single = array.ndim == 1
        units = array[None, :] if single else array.T
        values = np.sum(self.predict_delta_e(np.clip(units, 0.0, 1.0)) ** 2, axis=1)
        return float(values[0]) if single else values


def calibrate_fast(
    evaluators: Sequence[Evaluator],
    box: SearchBox | None = None,
    *,
    delta_e_stop: float = DELTA_E_STOP,
    settings: FastSettings | None = None,
    require_criterion: bool = True,
    progress: Callable[[dict], None] | None = None,
    evaluate_all_lengths: bool = True,
) -> CalibrationResult:
    """Calibrate M_Y, M_G with the per-channel image surrogate (see the module docstring).

    Parameters
    ----------
    evaluators
        One :class:`~grasspixel.calibrate.objective.Evaluator` per viewpoint (several: a joint
        calibration, minimising the sum of squared dE00 over every viewpoint and length).
    box
        Search ranges (default the paper's).
    delta_e_stop
        Success when the verified dE00 is below it at every length of D of every viewpoint.
    settings
        :class:`FastSettings`.
    require_criterion
        True: raise :class:`CalibrationError` when the criterion is not met (out of reach, or
        the budget spent). False (joint calibrations, where one material need not fit every
        viewpoint within 1.0): return the best verified answer with ``criterion_met=False``
        once the verified objective stops improving.
    progress
        Called after each verification with its history entry.
    evaluate_all_lengths
        Also render the answer at every other measured length for the report.

    Returns
    -------
    CalibrationResult
        At the best *verified* point; its dE00 come from renders, never from the surrogate.

    Raises
    ------
    CalibrationError
        When the target is out of reach of the ranges (or not reached within the budget) and
        ``require_criterion`` is True.
    """
    if not evaluators:
        raise InputError("evaluators: give at least one viewpoint to calibrate")
    settings = settings or FastSettings()
    box = box or paper_search_box()
    problem = _Problem(evaluators, box, settings.smoothing)
    search = _Search(evaluators, progress)
    for u in _design(settings.initial_design):
        search.try_point("design", box.from_unit(u), u, problem, None)
    reason = _refine(problem, box, search, settings, delta_e_stop, require_criterion)
    return _result(problem, box, search, settings, delta_e_stop, require_criterion, reason, evaluate_all_lengths)


class _Search:
    """The verified points of a fast calibration: the best so far and the history of every render."""

    def __init__(self, evaluators: Sequence[Evaluator], progress: Callable[[dict], None] | None) -> None:
        self.evaluators = list(evaluators)
        self.progress = progress
        self.start = time.perf_counter()
        self.history: list[dict] = []
        self.tried: list[NDArray[np.float64]] = []
        self.best_x: NDArray[np.float64] | None = None
        self.best_values: NDArray[np.float64] | None = None

    @property
    def renders(self) -> int:
        return int(sum(ev.renders for ev in self.evaluators))

    def best_sum(self) -> float:
        return float(np.sum(self.best_values**2))  # type: ignore[operator]

    def met(self, delta_e_stop: float) -> bool:
        return self.best_values is not None and bool(np.all(self.best_values < delta_e_stop))

    def try_point(self, step: str, x: NDArray[np.float64], u: NDArray[np.float64], problem: "_Problem",
                  predicted: float | None) -> NDArray[np.float64]:
        """Render at ``x`` (unit point ``u``) for every term, keep it if best, record it; return the
        verified dE00 per term."""
        self.tried.append(u)
        values = problem.render(x)
        if self.best_values is None or np.sum(values**2) < np.sum(self.best_values**2):
            self.best_x, self.best_values = x.copy(), values.copy()
        entry = {
            "iteration": len(self.history),
            "step": step,
            "renders": self.renders,
            "yellow": [float(v) for v in x[:3]],
            "green": [float(v) for v in x[3:]],
            "verified_max_delta_e": float(np.max(values)),
            "verified_delta_e": [float(v) for v in values],
            "predicted_max_delta_e": None if predicted is None else float(predicted),
            "best_max_delta_e": float(np.max(self.best_values)),
            "wall_s": time.perf_counter() - self.start,
        }
        self.history.append(entry)
        if self.progress is not None:
            self.progress(entry)
        return values


def _propose(problem: _Problem, box: SearchBox, search: _Search, settings: FastSettings,
             iteration: int) -> NDArray[np.float64]:
    """The surrogate's minimum near the best verified point (a unit point), stepped aside when it
    repeats a rendered point (the surrogate is exact there: a repeat teaches nothing)."""
    found = differential_evolution(
        problem.objective, bounds=[(0.0, 1.0)] * 6, x0=box.to_unit(search.best_x), popsize=settings.optimizer_popsize,
        maxiter=settings.optimizer_maxiter, tol=1e-10, atol=1e-12, seed=settings.optimizer_seed + iteration,
        vectorized=True, updating="deferred", polish=True, init="sobol",
    )
    u = np.clip(found.x, 0.0, 1.0)
    if min(np.max(np.abs(u - t)) for t in search.tried) < 1e-6:
        rng = np.random.default_rng(settings.optimizer_seed + 100 + iteration)
        u = np.clip(u + rng.uniform(-0.03, 0.03, 6), 0.0, 1.0)
    return u


def _refine(problem: _Problem, box: SearchBox, search: _Search, settings: FastSettings, delta_e_stop: float,
            require_criterion: bool) -> str:
    """Propose and verify until the criterion is met, the target is out of reach, the objective
    stops improving (``require_criterion`` False) or the budget is spent; returns why it stopped."""
    edge_streak = 0
    stall = 0
    for iteration in range(settings.max_iterations):
        if search.met(delta_e_stop):
            return "met"
        u = _propose(problem, box, search, settings, iteration)
        predicted = problem.predict_delta_e(u[None])[0]
        previous_best = search.best_sum()
        values = search.try_point("verify", box.from_unit(u), u, problem, float(np.max(predicted)))
        if np.all(values < delta_e_stop):
            return "met"
        # Out of reach: the surrogate's best is on the edge with a large residual and the render
        # there agrees with it.
        pinned = (u < settings.edge_tolerance) | (u > 1.0 - settings.edge_tolerance)
        large = float(np.max(predicted)) > settings.unreachable_factor * delta_e_stop
        agrees = abs(float(np.max(values)) - float(np.max(predicted))) < settings.agreement_delta_e
        edge_streak = edge_streak + 1 if (pinned.any() and large and agrees) else 0
        if edge_streak >= 2:
            return "unreachable"
        improved = search.best_sum() < previous_best * 0.98
        stall = 0 if improved else stall + 1
        if not require_criterion and stall >= 2:
            return "converged"
    return "met" if search.met(delta_e_stop) else "budget"


def _result(problem: _Problem, box: SearchBox, search: _Search, settings: FastSettings, delta_e_stop: float,
            require_criterion: bool, reason: str, evaluate_all_lengths: bool) -> CalibrationResult:
    """The result at the best verified point, its dE00 from renders (or the error when the criterion
    is required and not met)."""
    renders = search.renders
    wall_s = time.perf_counter() - search.start
    best_x, best_values = search.best_x, search.best_values
    assert best_x is not None and best_values is not None
    met = bool(np.all(best_values < delta_e_stop))
    if not met and require_criterion:
        raise CalibrationError(_failure_message(problem, box, best_x, best_values, delta_e_stop, reason, renders,
                                                settings))
    evaluators = search.evaluators
    table, worst, report_renders = verified_delta_e(evaluators, best_x[:3], best_x[3:], evaluate_all_lengths)
    settings_out = {
        **asdict(settings),
        "design": "per viewpoint and length: 5 renders (centre and the 4 corners of every channel's "
                  "(y_k, g_k) square), then one verification render per iteration",
        "surrogate": "per pixel and channel: thin-plate spline with linear tail in (y_k, g_k)",
        "optimizer": "scipy.optimize.differential_evolution (vectorized, sobol init, L-BFGS-B polish)",
        "search_box": box.as_dict(),
        "delta_e_stop": delta_e_stop,
        "stop_reason": reason,
        "report_renders": int(report_renders),
    }
    return CalibrationResult.from_search(
        "fast", settings_out, evaluators, best_x,
        delta_e=table,
        max_delta_e=worst,
        renders=renders,
        wall_s=wall_s,
        history=search.history,
        criterion_met=met,
    )


def _failure_message(problem: _Problem, box: SearchBox, x: NDArray[np.float64], values: NDArray[np.float64],
                     delta_e_stop: float, reason: str, renders: int, settings: FastSettings) -> str:
    worst = int(np.argmax(values))
    ev, length, _, lab = problem.terms[worst]
    u = box.to_unit(x)
    pinned = [
        f"{GENE_NAMES[i]}={x[i]:.3f} at its {'lower' if u[i] < 0.5 else 'upper'} bound"
        for i in range(6)
        if u[i] < settings.edge_tolerance or u[i] > 1.0 - settings.edge_tolerance
    ]
    where = ev.target.describe_viewpoint()
    lab_text = "(" + ", ".join(f"{v:.1f}" for v in lab) + ")"
    if reason == "unreachable" or pinned:
        return (
            f"calibration: the measured Lab {lab_text} at {length:g} mm ({where}) is out of reach of the "
            f"search ranges: the best scattering colors in range give dE00 {values[worst]:.2f} "
            f"(need < {delta_e_stop:g}) with {', '.join(pinned) or 'genes near the bounds'}; check the "
            f"measurement and the reference chart, or widen the ranges"
        )
    return (
        f"calibration: not reached within {renders} renders: best verified dE00 {values[worst]:.2f} at "
        f"{length:g} mm ({where}), need < {delta_e_stop:g}; raise max_iterations or check the inputs"
    )
