"""The paper's GA (PyGAD): settings as documented, Eq. 3 fitness, stopping rule, records."""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.calibrate.ga import PAPER_GA_SETTINGS, calibrate_ga
from grasspixel.calibrate.objective import AnalyticSimulator, Evaluator, paper_search_box
from grasspixel.calibrate.twin import TYPICAL_CAMERA, make_twin_target

LENGTHS = np.round(np.arange(21) * 0.75, 2)


def _evaluator():
    target = make_twin_target(AnalyticSimulator(), (1.2, 0.8, 0.3), (0.3, 1.3, 0.2), LENGTHS, TYPICAL_CAMERA)
    return Evaluator(AnalyticSimulator(), target)


def test_paper_settings():
    assert PAPER_GA_SETTINGS["sol_per_pop"] == 50 and PAPER_GA_SETTINGS["num_generations"] == 100
    assert PAPER_GA_SETTINGS["parent_selection_type"] == "sss"
    assert PAPER_GA_SETTINGS["crossover_type"] == "single_point"
    assert PAPER_GA_SETTINGS["mutation_type"] == "random"
    assert PAPER_GA_SETTINGS["mutation_percent_genes"] == "default"


def test_ga_records_generations_renders_and_stays_in_range():
    ev = _evaluator()
    result = calibrate_ga([ev], num_generations=4)
    assert result.method == "ga" and result.settings["generations_completed"] <= 4
    assert len(result.history) == result.settings["generations_completed"]
    # 50 initial individuals at 2 lengths, then about 49 new offspring per generation.
    assert 100 < result.renders <= 100 * (1 + 4)
    best = [h["best_max_delta_e"] for h in result.history]
    assert all(b2 <= b1 + 1e-12 for b1, b2 in zip(best, best[1:]))  # the elite is kept
    box = paper_search_box()
    x = np.array(result.yellow + result.green)
    assert np.all(x >= box.low) and np.all(x <= box.high)
    # Eq. 3 of the best individual matches its reported dE00.
    h = result.history[-1]
    assert h["best_fitness"] == pytest.approx(1.0 / (np.sum(np.square(h["best_delta_e"])) + 1e-7))
    label = next(iter(result.delta_e))
    assert result.max_delta_e == pytest.approx(max(result.delta_e[label]["0.00"], result.delta_e[label]["15.00"]))


def test_ga_stops_when_every_length_is_below_the_threshold():
    """With a loose threshold the GA stops at the first generation whose best meets it."""
    ev = _evaluator()
    result = calibrate_ga([ev], delta_e_stop=8.0)
    assert result.criterion_met and result.settings["generations_completed"] < 100
    assert result.history[-1]["best_max_delta_e"] < 8.0
    assert all(h["best_max_delta_e"] >= 8.0 for h in result.history[:-1])
