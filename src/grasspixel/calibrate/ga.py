"""The paper's calibration: a genetic algorithm with PyGAD (Section 4.3, Section 5.1.2).

The paper gives: 50 individuals, at most 100 generations, genes M_Y and M_G (RGB), the fitness
of Eq. 3 with eps = 1e-7 over D = {0, 15} mm, termination when dE00 < 1.0 at every length of D,
and the ranges yellow (1, 1, 0) +- 0.5, green (0.5, 1, 0.5) +- 0.5 clipped to [0, 2]; it used
PyGAD 2.18.1 and names no operator. Everything else is therefore PyGAD 2.18.1's default, where
today's PyGAD (3.x) still offers it (:data:`PAPER_GA_SETTINGS`):

- ``parent_selection_type="sss"`` (steady-state selection), ``keep_elitism=1`` (new in 2.18.0
  and its default; it makes ``keep_parents`` (default -1) inactive), ``crossover_type=
  "single_point"`` with ``crossover_probability=None`` (every pair crosses),
  ``mutation_type="random"`` with ``mutation_percent_genes="default"`` (10 % of 6 genes,
  which PyGAD turns into 1 gene per offspring), ``mutation_by_replacement=False``,
  ``random_mutation_min_val=-1``, ``random_mutation_max_val=1``.
- The ranges are given as ``gene_space`` (one ``{"low", "high"}`` per gene): the initial
  population is drawn uniformly from them and random mutation draws the mutated gene's new value
  uniformly from its range (PyGAD's mutation "by space"), so genes never leave the paper's
  ranges and the +-1 random-mutation range is not used.
- ``num_parents_mating`` has no default in any PyGAD version and the paper does not give it:
  25 (half the population, the ratio of PyGAD's own examples, 4 of 8).
- ``random_seed`` is fixed (0) so that a run can be repeated.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Sequence

import numpy as np

from grasspixel.calibrate.objective import DELTA_E_STOP, EPSILON, Evaluator, SearchBox, fitness_eq3, paper_search_box
from grasspixel.calibrate.result import CalibrationResult, verified_delta_e
from grasspixel.errors import InputError

__all__ = ["PAPER_GA_SETTINGS", "calibrate_ga"]

#: The GA's settings (see the module docstring for where each comes from).
PAPER_GA_SETTINGS: dict[str, Any] = {
    "sol_per_pop": 50,
    "num_generations": 100,
    "num_parents_mating": 25,
    "parent_selection_type": "sss",
    "keep_elitism": 1,
    "keep_parents": -1,
    "crossover_type": "single_point",
    "crossover_probability": None,
    "mutation_type": "random",
    "mutation_percent_genes": "default",
    "mutation_by_replacement": False,
    "random_mutation_min_val": -1.0,
    "random_mutation_max_val": 1.0,
    "random_seed": 0,
}


def calibrate_ga(
    evaluators: Sequence[Evaluator],
    box: SearchBox | None = None,
    *,
    delta_e_stop: float = DELTA_E_STOP,
    epsilon: float = EPSILON,
    progress: Callable[[dict], None] | None = None,
    evaluate_all_lengths: bool = True,
    **overrides: Any,
) -> CalibrationResult:
    """Calibrate with the paper's GA (PyGAD).

    Parameters
    ----------
    evaluators
        One :class:`~grasspixel.calibrate.objective.Evaluator` per viewpoint (several for a joint
        calibration: the fitness sums the squared dE00 of every length of every viewpoint).
    box
        Gene ranges (default the paper's, :func:`paper_search_box`).
    delta_e_stop
        Termination threshold: dE00 below it at every length (1.0).
    epsilon
        Eq. 3's constant.
    progress
        Called after each generation with the history entry.
    evaluate_all_lengths
        Also render the answer at every other measured length for the report.
    **overrides
        Replace entries of :data:`PAPER_GA_SETTINGS` (for example ``num_generations``).

    Returns
    -------
    CalibrationResult
        The best individual found; ``criterion_met`` says whether it reached the threshold.
    """
    import pygad

    if not evaluators:
        raise InputError("evaluators: give at least one viewpoint to calibrate")
    box = box or paper_search_box()
    unknown = set(overrides) - set(PAPER_GA_SETTINGS)
    if unknown:
        raise InputError(f"GA settings: unknown {sorted(unknown)}; allowed: {sorted(PAPER_GA_SETTINGS)}")
    settings = {**PAPER_GA_SETTINGS, **overrides}
    objective = _Objective(evaluators, epsilon, delta_e_stop, progress)
    ga = _paper_ga(settings, box, objective)
    ga.run()

    best = objective.best()
    renders = objective.renders
    wall_s = time.perf_counter() - objective.start
    table, worst, report_renders = verified_delta_e(evaluators, best[:3], best[3:], evaluate_all_lengths)
    settings_out = {
        **{k: v for k, v in settings.items()},
        "pygad_version": pygad.__version__,
        "gene_space": box.as_dict(),
        "epsilon": epsilon,
        "delta_e_stop": delta_e_stop,
        "generations_completed": int(ga.generations_completed),
        "report_renders": int(report_renders),
    }
    return CalibrationResult.from_search(
        "ga", settings_out, evaluators, best,
        delta_e=table,
        max_delta_e=worst,
        renders=renders,
        wall_s=wall_s,
        history=objective.history,
        criterion_met=bool(worst < delta_e_stop),
    )


class _Objective:
    """Eq. 3 over every viewpoint and length, memoised (PyGAD evaluates its elite again), and the
    generation callback: it records the history and stops the GA once the best individual is below
    ``delta_e_stop`` at every length (Section 5.1.2's termination)."""

    def __init__(self, evaluators: Sequence[Evaluator], epsilon: float, delta_e_stop: float,
                 progress: Callable[[dict], None] | None) -> None:
        self.evaluators = list(evaluators)
        self.epsilon = epsilon
        self.delta_e_stop = delta_e_stop
        self.progress = progress
        self.start = time.perf_counter()
        self.memo: dict[tuple, np.ndarray] = {}
        self.history: list[dict] = []

    @property
    def renders(self) -> int:
        return int(sum(ev.renders for ev in self.evaluators))

    def delta_e_of(self, solution: np.ndarray) -> np.ndarray:
        """dE00 at every length of every viewpoint for the genes ``solution`` (M_Y, M_G)."""
        key = tuple(float(v) for v in solution)
        if key not in self.memo:
            yellow, green = solution[:3], solution[3:]
            self.memo[key] = np.concatenate([ev.delta_e(yellow, green) for ev in self.evaluators])
        return self.memo[key]

    def fitness(self, solution: np.ndarray) -> float:
        """Eq. 3's fitness of one individual."""
        return fitness_eq3(self.delta_e_of(np.asarray(solution, dtype=np.float64)), self.epsilon)

    def on_generation(self, ga: Any) -> str | None:
        """Record the generation's best; ``"stop"`` when it meets the criterion."""
        fitnesses = np.asarray(ga.last_generation_fitness, dtype=np.float64)
        best_index = int(np.argmax(fitnesses))
        best = np.asarray(ga.population[best_index], dtype=np.float64)
        values = self.delta_e_of(best)
        entry = {
            "generation": int(ga.generations_completed),
            "renders": self.renders,
            "best_fitness": float(fitnesses[best_index]),
            "best_max_delta_e": float(np.max(values)),
            "best_delta_e": [float(v) for v in values],
            "yellow": [float(v) for v in best[:3]],
            "green": [float(v) for v in best[3:]],
            "wall_s": time.perf_counter() - self.start,
        }
        self.history.append(entry)
        if self.progress is not None:
            self.progress(entry)
        if np.all(values < self.delta_e_stop):
            return "stop"
        return None

    def best(self) -> np.ndarray:
        """The best individual ever evaluated (the elite makes it the last generation's best)."""
        return np.array(min(self.memo, key=lambda k: float(np.sum(self.memo[k] ** 2))))


def _paper_ga(settings: dict[str, Any], box: SearchBox, objective: _Objective) -> Any:
    """The PyGAD GA of the paper's settings (:data:`PAPER_GA_SETTINGS`) over the gene ranges."""
    import pygad

    gene_space = [{"low": float(lo), "high": float(hi)} for lo, hi in zip(box.low, box.high)]
    return pygad.GA(
        num_generations=int(settings["num_generations"]),
        num_parents_mating=int(settings["num_parents_mating"]),
        # PyGAD checks the callbacks' argument counts: plain functions, not bound methods.
        fitness_func=lambda ga, solution, index: objective.fitness(solution),
        sol_per_pop=int(settings["sol_per_pop"]),
        num_genes=6,
        gene_type=float,
        gene_space=gene_space,
        parent_selection_type=settings["parent_selection_type"],
        keep_elitism=int(settings["keep_elitism"]),
        crossover_type=settings["crossover_type"],
        crossover_probability=settings["crossover_probability"],
        mutation_type=settings["mutation_type"],
        mutation_percent_genes=settings["mutation_percent_genes"],
        mutation_by_replacement=bool(settings["mutation_by_replacement"]),
        random_mutation_min_val=float(settings["random_mutation_min_val"]),
        random_mutation_max_val=float(settings["random_mutation_max_val"]),
        on_generation=lambda ga: objective.on_generation(ga),
        random_seed=settings["random_seed"],
        suppress_warnings=True,
    )
