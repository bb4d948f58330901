"""The sensitivity study on the closed-form stand-in, whose indices are known analytically (issue 24).

The stand-in's level lengths are linear in the parameters (scaled to [-1, 1] over their ranges) with
one interaction, so the Sobol indices are ratios of the terms' variances and Morris mu* is twice a
coefficient; the study must find them through the colour-scale mapping of the stand-in's Lab series.
The tolerance of an index is twice SALib's own bootstrap half-width (95 %) of that index, plus the
series' length grid (0.05 mm steps: a variance share of at most 0.005 / 0.1 here).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings as hypothesis_settings, strategies as st

from grasspixel.tables import (SENSITIVITY_STATISTICS, SensitivityRow, read_band_table, read_sensitivity_table,
                               write_band_table, write_sensitivity_table)
from grasspixel.uncertainty.parameters import parameter_range
from grasspixel.uncertainty.simulators import LinearStandIn
from grasspixel.uncertainty.study import (StudySettings, band_rows, output_names, sensitivity_rows, study_plan,
                                          study_viewpoint)

KEY = ("stand-in", 2.0, 0.0)
#: Three parameters that matter (one discrete), one that hardly does, one held at a single value.
COEFFICIENTS = {
    "yellow_slit_overhang_mm": (0.60, 0.20, 0.15),
    "yellow_outer_lean_mm": (0.30, 0.45, 0.08),
    "crop": (0.15, 0.10, 0.30),
    "crop_size": (0.03, 0.0, 0.0),
    "clip_level": (0.40, 0.40, 0.40),
}
BASE_MM = (7.5, 11.0, 13.5)
#: On level 1 only: levels 2 and 3 are additive, so their Morris mu* are exact.
INTERACTION = ("yellow_slit_overhang_mm", "yellow_outer_lean_mm", (0.25, 0.0, 0.0))
SETTINGS = StudySettings(morris_trajectories=8, sobol_base_samples=64, sobol_parameters=3, seed=7)


def _ranges(**held):
    ranges = {name: parameter_range(name) for name in COEFFICIENTS}
    ranges["clip_level"] = parameter_range("clip_level", 1.0, 1.0)  # held: its coefficient must not show
    for name, value in held.items():
        ranges[name] = parameter_range(name, levels=[value]) if ranges[name].discrete else parameter_range(name, value, value)
    return ranges


@pytest.fixture(scope="module")
def standin_study():
    standin = LinearStandIn(_ranges(), BASE_MM, COEFFICIENTS, INTERACTION)
    return standin, study_viewpoint(standin, KEY, standin.ranges, SETTINGS)


def test_sobol_indices_agree_with_the_analytic_ones(standin_study):
    standin, study = standin_study
    assert set(study.selected) == {"yellow_slit_overhang_mm", "yellow_outer_lean_mm", "crop"}
    for level in range(3):
        output = f"level_{level + 1}_mm"
        for name, (first, total) in standin.analytic_sobol(level).items():
            if name not in study.selected:
                continue
            for statistic, expected in (("S1", first), ("ST", total)):
                found = study.statistic("sobol", statistic, name, output)
                half_width = study.statistic("sobol", f"{statistic}_conf", name, output)
                assert abs(found - expected) <= 2 * half_width + 0.05, (output, name, statistic, found, expected)


def test_the_interaction_shows_in_the_total_index_only(standin_study):
    standin, study = standin_study
    first, total = standin.analytic_sobol(0)["yellow_slit_overhang_mm"]
    assert total - first > 0.03  # the design of the check: the interaction is visible
    found_gap = (study.statistic("sobol", "ST", "yellow_slit_overhang_mm", "level_1_mm")
                 - study.statistic("sobol", "S1", "yellow_slit_overhang_mm", "level_1_mm"))
    assert found_gap > 0.0


def test_morris_mu_star_ranks_the_parameters_as_the_analytic_values_do(standin_study):
    standin, study = standin_study
    grid = 0.05 / (2 / 3)  # a level length moves in 0.05 mm steps, a Morris step is 2/3 of the range
    for level in range(3):
        expected = standin.analytic_mu_star(level, SETTINGS.morris_levels)
        names = [n for n in study.screened if n != "clip_level"]
        found = {n: study.statistic("morris", "mu_star", n, f"level_{level + 1}_mm") for n in names}
        # the interaction moves an interacting parameter's elementary effects by up to 2 |gamma|
        slack = {n: grid + (2 * abs(INTERACTION[2][level]) if n in INTERACTION[:2] else 0.0) for n in names}
        for a in names:
            assert found[a] == pytest.approx(expected[a], abs=slack[a] + 1e-9), (level, a)
            for b in names:
                if expected[a] - expected[b] > slack[a] + slack[b]:
                    assert found[a] > found[b], (level, a, b, found, expected)
        if level > 0:  # additive levels: the whole ranking
            assert sorted(names, key=found.get) == sorted(names, key=expected.get)


def test_a_held_parameter_has_no_effect_and_a_band_held_everywhere_is_zero(standin_study):
    standin, study = standin_study
    assert "clip_level" not in study.screened
    for output in study.outputs:
        assert study.statistic("morris", "mu_star", "clip_level", output) == 0.0
    # delta_e_ends does not depend on any parameter of the stand-in: its band is one value
    low, high = study.band("delta_e_ends")
    assert low == high == study.nominal[-1]
    # every parameter held: no sample but the nominal, every band zero wide at the held values
    held = LinearStandIn(_ranges(yellow_slit_overhang_mm=1.3, yellow_outer_lean_mm=1.7, crop="top", crop_size=0.8),
                         BASE_MM, COEFFICIENTS, INTERACTION)
    still = study_viewpoint(held, KEY, held.ranges, SETTINGS)
    assert still.band_source == "nominal" and still.simulations == 1
    np.testing.assert_array_equal(still.band_low, still.band_high)
    expected = held.level_lengths_mm({"yellow_slit_overhang_mm": 1.3, "yellow_outer_lean_mm": 1.7, "crop": "top",
                                      "crop_size": 0.8, "clip_level": 1.0})
    np.testing.assert_allclose(still.nominal[:3], expected, atol=0.025 + 1e-9)


def test_the_bands_hold_the_nominal_and_widen_with_the_coefficients(standin_study):
    _, study = standin_study
    for i, output in enumerate(output_names(SETTINGS.levels)[:-1]):
        low, high = study.band(output)
        assert low <= study.nominal[i] <= high
    widths = study.band_high[:3] - study.band_low[:3]
    # level 1 has the largest coefficients (0.6 + 0.3 + 0.2 + interaction), level 3 the smallest but crop's
    assert widths[0] > widths[2]


def test_the_dominant_parameters_are_those_with_the_largest_effect(standin_study):
    from grasspixel.uncertainty.study import dominant_parameters

    _, study = standin_study
    ranked = dominant_parameters([study])
    assert ranked[0][0] == "yellow_slit_overhang_mm"  # analytic mu* 1.2 mm on level 1; the next 0.9
    assert "clip_level" not in dict(ranked) and len(ranked) == 4  # held: no effect, not listed
    assert ranked[0][1] == max(study.statistic("morris", "mu_star", "yellow_slit_overhang_mm", o)
                               for o in study.outputs[:-1])


def test_what_to_photograph_next_ranks_as_the_dominant_parameters_with_the_registry_s_text(standin_study):
    from grasspixel.uncertainty.parameters import get_parameter
    from grasspixel.uncertainty.study import dominant_parameters, next_measurements, sensitivity_rows

    _, study = standin_study
    ranked = next_measurements(sensitivity_rows(study))
    assert [(m.parameter, m.largest_mu_star_mm) for m in ranked] == dominant_parameters([study])
    assert [m.rank for m in ranked] == list(range(1, len(ranked) + 1))
    first = ranked[0]
    assert first.narrowed_by == get_parameter(first.parameter).narrowed_by and first.narrowed_by
    assert first.largest_mu_star_mm == study.statistic("morris", "mu_star", first.parameter, first.output)
    selected = {m.parameter: m.largest_total_index for m in ranked}
    for name in study.ranges:
        if name in selected:  # ST where it went on to Sobol, else none
            assert (selected[name] is None) == (name not in study.selected)
            if name in study.selected:
                assert selected[name] == max(study.statistic("sobol", "ST", name, o) for o in study.outputs[:-1])


def test_the_plan_counts_the_simulations(standin_study):
    _, study = standin_study
    plan = study_plan([study.ranges], SETTINGS)
    # one nominal, Morris r (k + 1) with k = 4 varied, Sobol N (3 + 2) on three selected
    assert plan.simulations_per_viewpoint == (1 + 8 * 5 + 64 * 5,)
    assert study.simulations <= plan.simulations  # repeated points are simulated once


def test_sensitivity_and_band_tables_round_trip(standin_study, tmp_path):
    _, study = standin_study
    rows = sensitivity_rows(study)
    assert {(r.method, r.statistic) for r in rows} == {(m, s) for m, ss in SENSITIVITY_STATISTICS.items() for s in ss}
    write_sensitivity_table(tmp_path / "sensitivity.csv", rows)
    assert read_sensitivity_table(tmp_path / "sensitivity.csv") == rows
    bands = band_rows(study)
    write_band_table(tmp_path / "bands.csv", bands)
    assert read_band_table(tmp_path / "bands.csv") == bands


_NAMES = st.text(alphabet=st.characters(whitelist_categories=("L", "N"), whitelist_characters="_-"), min_size=1,
                 max_size=12)
_FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)


@hypothesis_settings(max_examples=50, deadline=None)
@given(environment=_NAMES, parameter=_NAMES, value=st.one_of(st.none(), _FINITE), low=_FINITE, span=st.floats(0, 1e6),
       levels=st.lists(_NAMES, min_size=1, max_size=4), discrete=st.booleans(),
       method=st.sampled_from(sorted(SENSITIVITY_STATISTICS)), pick=st.integers(0, 3))
def test_any_sensitivity_row_reads_back_exactly(tmp_path_factory, environment, parameter, value, low, span, levels,
                                                discrete, method, pick):
    statistic = SENSITIVITY_STATISTICS[method][pick % len(SENSITIVITY_STATISTICS[method])]
    high = low + span
    if not np.isfinite(high):
        high = low
    row = SensitivityRow(environment, 3.0, -30.0, parameter, None if discrete else low, None if discrete else high,
                         tuple(levels) if discrete else (), "level_1_mm", method, statistic, value)
    path = tmp_path_factory.mktemp("rows") / "sensitivity.csv"
    write_sensitivity_table(path, [row])
    assert read_sensitivity_table(path) == [row]


def test_the_figures_draw_from_the_tables(standin_study):
    from grasspixel.report.uncertainty import figure_bands, figure_tornado

    _, study = standin_study
    tornado = figure_tornado(KEY, sensitivity_rows(study))
    bands = figure_bands(KEY, band_rows(study), {1: (7.5, 8.25)})
    for figure in (tornado, bands):
        assert figure.png[:4] == b"\x89PNG" and b"<svg" in figure.svg
    assert tornado.name.startswith("tornado_") and bands.name.startswith("bands_")


def test_a_study_at_the_default_seed_0_draws_the_same_design_every_time():
    """SALib 1.5 seeds its Morris sampler only ``if seed:``; the study seeds it itself, so a study
    started again asks for the same sweeps (the render cache has them) and gives the same numbers."""
    class Recording(LinearStandIn):
        def lab_series(self, values, key):
            self.asked = getattr(self, "asked", []) + [tuple(sorted((k, repr(v)) for k, v in values.items()))]
            return super().lab_series(values, key)

    settings = StudySettings(morris_trajectories=3, sobol_base_samples=4, sobol_parameters=2, seed=0)
    runs = []
    for _ in range(2):
        standin = Recording(_ranges(), BASE_MM, COEFFICIENTS, INTERACTION)
        study = study_viewpoint(standin, KEY, standin.ranges, settings)
        runs.append((standin.asked, study.morris["mu_star_conf"].tolist(), study.sobol["ST_conf"].tolist()))
    assert runs[0] == runs[1]
