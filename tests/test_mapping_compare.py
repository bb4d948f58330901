"""CG against real (Table 3, Section 5.3.2): worked gray-axis examples shaped like Table 4."""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.errors import InputError
from grasspixel.mapping import color_scale_mapping, compare_mappings, compare_series

from helpers import LENGTHS_21, gray_at, gray_de, gray_references, grays, table4_like_cg, table4_like_real


def test_table4_like_real_lists():
    _, ls = table4_like_real()
    real = color_scale_mapping(LENGTHS_21, grays(ls))
    assert real.candidates == (
        (0.0,), (7.5, 8.25, 9.0, 9.75, 10.5), (11.25, 12.0), (12.75, 13.5), (15.0,)
    )
    assert real.feasible


def test_cg_choices_inside_the_real_lists_as_in_table4():
    _, _, cg_ls = table4_like_cg()
    _, real_ls = table4_like_real()
    cg = color_scale_mapping(LENGTHS_21, grays(cg_ls))
    real = color_scale_mapping(LENGTHS_21, grays(real_ls))
    result = compare_mappings(cg, real, grays(real_ls), LENGTHS_21)
    assert [d.cg_best_length_mm for d in result.levels_detail] == [0.0, 9.75, 11.25, 12.75, 15.0]
    assert [d.cg_in_real_list for d in result.levels_detail] == [True] * 5
    assert result.all_in_real_lists and result.cg_feasible and result.real_feasible
    # The real lengths at the CG choices were placed 1.0, 1.0 and 1.2 from the real G1, G2, G3.
    deltas = [d.real_delta_e_at_cg for d in result.levels_detail]
    assert deltas == pytest.approx([0.0, 1.0, 1.0, 1.2, 0.0], abs=1e-9)
    assert result.max_real_delta_e_at_cg == pytest.approx(1.2, abs=1e-9)
    assert result.levels_detail[1].real_lengths_mm == (7.5, 8.25, 9.0, 9.75, 10.5)
    assert result.levels_detail[1].real_best_length_mm == 9.0  # placed 0.5 from G1
    # Real data defaults to the real mapping's own.
    assert compare_mappings(cg, real) == result


def test_a_cg_choice_outside_the_real_list_as_at_2m_0deg_in_the_classroom():
    # The paper's miss: the real Lab at L_cg_3 = 12.75 mm is 3.45 from the real G3.
    _, _, cg_ls = table4_like_cg()
    _, real_ls = table4_like_real(level3_miss=3.45)
    cg = color_scale_mapping(LENGTHS_21, grays(cg_ls))
    real = color_scale_mapping(LENGTHS_21, grays(real_ls))
    result = compare_mappings(cg, real)
    level3 = result.levels_detail[3]
    assert level3.cg_best_length_mm == 12.75 and level3.real_lengths_mm == (13.5,)
    assert level3.cg_in_real_list is False and level3.within_tolerance is False
    assert level3.real_delta_e_at_cg == pytest.approx(3.45, abs=1e-9)
    assert not result.all_in_real_lists
    data = result.to_dict()
    assert data["levels_detail"][3]["cg_in_real_list"] is False
    assert data["all_in_real_lists"] is False and data["levels"] == 5


def test_an_empty_cg_level_is_not_in_the_real_list():
    refs = gray_references(38.0, 62.0, 5)
    cg_ls = [38.0, gray_at(38.0, 1.0), refs[2], refs[3], 62.0]
    real_ls = [38.0, refs[1], refs[2], refs[3], 62.0]
    lengths = [0.0, 4.0, 8.0, 12.0, 15.0]
    result = compare_mappings(color_scale_mapping(lengths, grays(cg_ls)), color_scale_mapping(lengths, grays(real_ls)))
    level1 = result.levels_detail[1]
    assert level1.cg_best_length_mm is None and level1.cg_in_real_list is None
    assert level1.real_delta_e_at_cg is None
    assert not result.all_in_real_lists and not result.cg_feasible and result.real_feasible


def test_compare_series_per_length_with_mean_and_max():
    real = np.array([40.0, 45.0, 49.0, 55.0, 60.0])
    shift = np.array([0.5, -1.0, 2.0, 0.0, -0.25])
    expected = [gray_de(r, r + s) for r, s in zip(real, shift)]
    result = compare_series(grays(real + shift), grays(real), [0.0, 3.75, 7.5, 11.25, 15.0])
    assert result.delta_e.tolist() == pytest.approx(expected, abs=1e-12)
    assert result.mean_delta_e == pytest.approx(np.mean(expected), abs=1e-12)
    assert result.max_delta_e == pytest.approx(2.0, abs=1e-12)  # 49 -> 51: mean 50, S_L = 1 exactly
    assert result.max_length_mm == 7.5
    # Rows in any order come back sorted by length.
    shuffled = compare_series(grays(real + shift)[::-1], grays(real)[::-1], [15.0, 11.25, 7.5, 3.75, 0.0])
    assert shuffled.delta_e.tolist() == result.delta_e.tolist()
    assert compare_series(grays(real + shift), grays(real)).lengths_mm is None


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: compare_series(grays([1, 2]), grays([1, 2, 3])), "shapes (2, 3) and (3, 3) differ"),
        (lambda: compare_series(grays([1, 2]), [[1, 0, np.nan], [2, 0, 0]]), "real_labs: every Lab value must be finite"),
        (lambda: compare_series(grays([1, 2]), grays([1, 2]), [0.0, 0.0]), "lengths must be distinct"),
        (lambda: compare_series(grays([1, 2]), grays([1, 2]), [0.0]), "expected 2 lengths"),
    ],
)
def test_compare_series_errors(call, message):
    with pytest.raises(InputError) as info:
        call()
    assert message in str(info.value)


def test_compare_mappings_errors():
    lengths = [0.0, 7.5, 15.0]
    a = color_scale_mapping(lengths, grays([38, 50, 62]))
    with pytest.raises(InputError, match="5 levels and real_mapping 3"):
        compare_mappings(a, color_scale_mapping(lengths, grays([38, 50, 62]), levels=3))
    with pytest.raises(InputError, match="tolerance 3 and real_mapping 2"):
        compare_mappings(a, color_scale_mapping(lengths, grays([38, 50, 62]), tolerance=2.0))
    other = color_scale_mapping([0.0, 5.0, 15.0], grays([38, 50, 62]))
    cg3 = color_scale_mapping([0.0, 7.5, 15.0], grays([38, 50, 62]), levels=3)
    assert cg3.best_lengths[1] == 7.5
    with pytest.raises(InputError, match="CG choice 7.5 mm for level 1 is not a length of the real series"):
        compare_mappings(cg3, color_scale_mapping([0.0, 5.0, 15.0], grays([38, 50, 62]), levels=3))
    with pytest.raises(InputError, match="not the Lab values"):
        compare_mappings(a, a, grays([38, 51, 62]), lengths)
    with pytest.raises(InputError, match="give both or neither"):
        compare_mappings(a, other, grays([38, 50, 62]))
