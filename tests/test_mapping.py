"""Colour-scale mapping (Section 5.3.1, Eq. 4): worked examples derived by hand.

Most examples use neutral grays (a* = b* = 0). For two grays CIEDE2000 reduces to a closed form,
``dE00 = |L2 - L1| / S_L`` with ``S_L = 1 + 0.015 (Lm - 50)^2 / sqrt(20 + (Lm - 50)^2)`` at the mean
``Lm = (L1 + L2) / 2`` (chroma 0 makes the chroma, hue and rotation terms vanish), so the tests compute
the references and every distance independently of colour-science and of the code under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.color import delta_e00
from grasspixel.errors import InputError
from grasspixel.mapping import color_scale_mapping

from helpers import LENGTHS_21, gray_at, gray_de, gray_references, grays, table4_like_cg


def test_closed_form_matches_ciede2000_on_grays():
    pairs = [(40.0, 60.0), (20.0, 23.5), (75.0, 68.0), (50.0, 50.5)]
    for l1, l2 in pairs:
        assert float(delta_e00([l1, 0, 0], [l2, 0, 0])) == pytest.approx(gray_de(l1, l2), abs=1e-12)


def test_references_on_the_gray_axis_solve_eq4():
    # Ends 40 and 60: the mean is 50, where S_L = 1, so dE00(G0, G4) is exactly 20 and the three
    # middle references lie 5, 10, 15 from G0. By hand for G2: L2 = 50.51 gives Lm = 45.255,
    # S_L = 1 + 0.015 * 22.51 / sqrt(42.51) = 1.0518, and (50.51 - 40) / 1.0518 = 9.99.
    mapping = color_scale_mapping([0.0, 7.5, 15.0], grays([40.0, 50.0, 60.0]), levels=5)
    assert mapping.delta_e_ends == pytest.approx(20.0, abs=1e-12)
    expected = gray_references(40.0, 60.0, 5)
    assert mapping.references[:, 0].tolist() == pytest.approx(expected, abs=1e-9)
    assert expected[2] == pytest.approx(50.51, abs=0.01)
    assert np.all(mapping.references[:, 1:] == 0.0)
    assert mapping.reference_t.tolist() == pytest.approx([(x - 40.0) / 20.0 for x in expected], abs=1e-11)
    assert mapping.segment_monotone


def test_table4_like_case_lists_choices_and_distances():
    refs, placement, ls = table4_like_cg()
    mapping = color_scale_mapping(LENGTHS_21, grays(ls), levels=5, tolerance=3.0)
    # Check the construction itself with the closed form: no length is near a tolerance boundary.
    oracle = np.array([[gray_de(x, r) for r in refs] for x in ls])
    assert np.min(np.abs(oracle[:, 1:4] - 3.0)) > 0.3
    expected_lists = [(0.0,)] + [
        tuple(LENGTHS_21[i] for i in range(21) if oracle[i, n] <= 3.0) for n in (1, 2, 3)
    ] + [(15.0,)]
    assert expected_lists == [(0.0,), (9.0, 9.75, 10.5), (11.25,), (12.0, 12.75, 13.5), (15.0,)]
    assert list(mapping.candidates) == expected_lists
    assert mapping.best_lengths == (0.0, 9.75, 11.25, 12.75, 15.0)
    # The chosen lengths were placed at 0.4, 0.3 and 0.2 from their references.
    assert mapping.best_delta_e == pytest.approx((0.0, 0.4, 0.3, 0.2, 0.0), abs=1e-9)
    assert mapping.feasible and mapping.problems == ()
    assert mapping.delta_e_ends == pytest.approx(24.0, abs=1e-12)
    assert mapping.delta_e[:, 1:4] == pytest.approx(oracle[:, 1:4], abs=1e-9)


def test_unsorted_input_gives_the_sorted_answer():
    _, _, ls = table4_like_cg()
    order = np.random.default_rng(7).permutation(21)
    shuffled = color_scale_mapping(np.array(LENGTHS_21)[order], grays(ls)[order])
    sorted_ = color_scale_mapping(LENGTHS_21, grays(ls))
    assert shuffled.lengths_mm.tolist() == list(LENGTHS_21)
    assert shuffled.candidates == sorted_.candidates
    assert shuffled.best_lengths == sorted_.best_lengths
    assert np.array_equal(shuffled.references, sorted_.references)


def test_ends_closer_than_12_make_five_levels_impossible():
    # Ends 44 and 55.5: dE00 = 11.5 / S_L(49.75) < 12, so dE00(G0, G1) = dE00(G0, G4) / 4 < 3.
    l0, l_end = 44.0, 55.5
    total = gray_de(l0, l_end)
    assert total < 12.0
    ls = np.linspace(l0, l_end, 21)
    mapping = color_scale_mapping(LENGTHS_21, grays(ls))
    assert not mapping.feasible
    assert mapping.delta_e_ends == pytest.approx(total, abs=1e-12)
    assert mapping.problems[0].startswith(f"dE00(G0, G4) = {total:.2f} is below 4 x tolerance = 12")
    assert f"the tolerance of G1 holds G0: dE00(G0, G1) = {total / 4:.2f} <= 3" in mapping.problems
    # Every middle level still has lengths: the failure is the overlap, not a gap.
    assert all(mapping.candidates[n] for n in (1, 2, 3))


def test_ends_well_above_12_on_even_samples_are_feasible():
    l0, l_end = 43.25, 56.75  # mean 50: dE00(G0, G4) = 13.5 exactly
    refs = gray_references(l0, l_end, 5)
    assert min(gray_de(refs[i], refs[i + 1]) for i in range(4)) > 3.0
    mapping = color_scale_mapping(LENGTHS_21, grays(np.linspace(l0, l_end, 21)))
    assert mapping.delta_e_ends == pytest.approx(13.5, abs=1e-12)
    assert mapping.feasible, mapping.problems


def test_ends_above_12_are_necessary_not_sufficient():
    # Ends 43 and 56: dE00(G0, G4) = 12.99 >= 12, but dE00 is not additive along the segment: the
    # grays near L = 56 weigh less (S_L grows away from 50), so G3 and G4 end up only 2.99 apart.
    refs = gray_references(43.0, 56.0, 5)
    assert gray_de(43.0, 56.0) > 12.0
    assert gray_de(refs[3], refs[4]) < 3.0
    mapping = color_scale_mapping(LENGTHS_21, grays(np.linspace(43.0, 56.0, 21)))
    assert not mapping.feasible
    assert mapping.problems == (f"the tolerance of G4 holds G3: dE00(G3, G4) = {gray_de(refs[3], refs[4]):.2f} <= 3",)


def test_empty_levels_are_reported_with_the_nearest_length():
    # Ends 38 and 62 (dE00 24) with every other length crowded within 1.5 of an end.
    ls = [38.0, gray_at(38.0, 0.5), gray_at(38.0, 1.5), gray_at(62.0, -1.0), 62.0]
    lengths = [0.0, 1.0, 2.0, 14.0, 15.0]
    mapping = color_scale_mapping(lengths, grays(ls))
    refs = gray_references(38.0, 62.0, 5)
    assert not mapping.feasible
    assert mapping.candidates[1:4] == ((), (), ())
    assert mapping.best_lengths == (0.0, None, None, None, 15.0)
    assert mapping.best_delta_e[1:4] == (None, None, None)
    nearest_g1 = gray_de(ls[2], refs[1])  # 2.0 mm sits about 6 - 1.5 from G1 (dE00 is not additive)
    assert nearest_g1 == pytest.approx(4.5, abs=0.01)
    assert mapping.problems[0] == f"level 1 has no length within dE00 3 of G1; the nearest is 2 mm at dE00 {nearest_g1:.2f}"
    assert len(mapping.problems) == 3
    assert mapping.to_dict()["levels_detail"][2]["best_length_mm"] is None


def test_overlapping_tolerances_list_a_length_twice_and_stay_feasible():
    # dE00(G0, G4) = 16: references 4 apart. A length 2 above G1 is ~2 below G2, within both
    # tolerances; the references themselves are more than 3 apart, so the scale can be set.
    refs = gray_references(42.0, 58.0, 5)
    between = gray_at(refs[1], 2.0)
    ls = [42.0, refs[1], between, refs[2], refs[3], 58.0]
    lengths = [0.0, 5.0, 6.0, 7.0, 10.0, 15.0]
    mapping = color_scale_mapping(lengths, grays(ls))
    assert 1.5 < gray_de(between, refs[2]) < 2.5
    assert mapping.candidates[1] == (5.0, 6.0) and mapping.candidates[2] == (6.0, 7.0)
    assert mapping.best_lengths == (0.0, 5.0, 7.0, 10.0, 15.0)
    assert mapping.feasible
    # With a tolerance of 4.5 each tolerance holds the neighbouring reference: impossible.
    wide = color_scale_mapping(lengths, grays(ls), tolerance=4.5)
    assert not wide.feasible
    assert "the tolerance of G2 holds G1" in " ".join(wide.problems)


def test_tolerance_is_inclusive():
    # Two grays around 50: a length exactly at the tolerance is listed (a stricter tolerance drops it).
    refs = gray_references(38.0, 62.0, 3)
    probe = gray_at(refs[1], 2.0)
    exact = float(delta_e00([probe, 0, 0], [refs[1], 0, 0]))
    mapping = color_scale_mapping([0, 1, 2], grays([38.0, probe, 62.0]), levels=3, tolerance=exact)
    assert mapping.delta_e[1, 1] == exact
    assert mapping.candidates[1] == (1.0,)
    stricter = color_scale_mapping([0, 1, 2], grays([38.0, probe, 62.0]), levels=3, tolerance=np.nextafter(exact, 0))
    assert stricter.candidates[1] == ()


def test_ties_go_to_the_shorter_length():
    refs = gray_references(38.0, 62.0, 3)
    ls = [38.0, gray_at(refs[1], -1.0), gray_at(refs[1], 1.0), 62.0]
    mapping = color_scale_mapping([0.0, 6.0, 9.0, 15.0], grays(ls), levels=3)
    assert mapping.delta_e[1, 1] == pytest.approx(mapping.delta_e[2, 1], abs=1e-12)
    # Make the tie exact by giving both lengths the same Lab.
    same = color_scale_mapping([0.0, 6.0, 9.0, 15.0], grays([38.0, ls[1], ls[1], 62.0]), levels=3)
    assert same.best_lengths[1] == 6.0


def test_two_levels_are_the_ends_only():
    mapping = color_scale_mapping([0, 7.5, 15], grays([40.0, 50.0, 60.0]), levels=2)
    assert mapping.candidates == ((0.0,), (15.0,)) and mapping.feasible
    close = color_scale_mapping([0, 7.5, 15], grays([49.0, 50.0, 51.0]), levels=2)
    assert not close.feasible and "holds G0" in close.problems[-1]


def test_identical_ends_are_impossible():
    mapping = color_scale_mapping([0, 7.5, 15], [[60, 0, 40], [55, -10, 35], [60, 0, 40]], levels=5)
    assert mapping.delta_e_ends == 0.0
    assert np.allclose(mapping.references, [60, 0, 40])
    assert not mapping.feasible


def test_realistic_yellow_to_green_series_lists_are_what_ciede2000_says():
    # A chromatic series: check the lists against colour-science directly.
    import colour

    t = np.linspace(0.0, 1.0, 21) ** 2.5
    labs = np.column_stack([62 - 18 * t, 2 - 26 * t, 46 - 16 * t])
    mapping = color_scale_mapping(LENGTHS_21, labs)
    assert mapping.segment_monotone
    ends = colour.delta_E(labs[0], labs[-1], method="CIE 2000")
    for n in range(1, 4):
        gn = mapping.references[n]
        assert colour.delta_E(labs[0], gn, method="CIE 2000") == pytest.approx(n / 4 * ends, abs=1e-9)
        within = [LENGTHS_21[i] for i in range(21) if colour.delta_E(labs[i], gn, method="CIE 2000") <= 3.0]
        assert mapping.candidates[n] == tuple(within)


def test_segment_through_the_neutral_axis_reports_where_eq4_has_no_solution():
    # From (50, 30, 1) to (50, -30, -1) the segment passes through neutral gray at t = 0.5; beyond it
    # every point has exactly the opposite hue of G0, where CIEDE2000 is discontinuous.
    g0, g_end = np.array([50.0, 30.0, 1.0]), np.array([50.0, -30.0, -1.0])
    labs = [g0, 0.5 * (g0 + g_end), g_end]
    reported = 0
    for levels in range(3, 30):
        mapping = color_scale_mapping([0, 1, 2], labs, levels=levels)
        achieved = delta_e00(g0, mapping.references)
        wanted = mapping.delta_e_ends * np.arange(levels) / (levels - 1)
        for n in range(1, levels - 1):
            unsolved = any(p.startswith(f"Eq. 4 has no solution for G{n}:") for p in mapping.problems)
            assert unsolved == (abs(achieved[n] - wanted[n]) > 1e-6), (levels, n)
            reported += unsolved
        if any(p.startswith("Eq. 4") for p in mapping.problems):
            assert not mapping.feasible and not mapping.segment_monotone
    assert reported > 0


@pytest.mark.parametrize(
    "lengths, labs, kwargs, message",
    [
        ([0, 7.5, 7.5], grays([40, 50, 60]), {}, "7.5 mm appears more than once"),
        ([0, float("nan"), 15], grays([40, 50, 60]), {}, "lengths_mm: nan is not allowed"),
        ([0, 7.5, 15], [[40, 0, 0], [float("nan"), 0, 0], [60, 0, 0]], {}, "the Lab at length 7.5 mm"),
        ([0, 15], grays([40, 60]), {}, "2 length(s) given; the mapping needs at least 3"),
        ([0, 7.5, 15], grays([40, 50]), {}, "2 Lab values for 3 lengths"),
        ([0, 7.5, 15], [[40, 0], [50, 0], [60, 0]], {}, "labs: expected shape (n, 3)"),
        ([[0, 7.5, 15]], grays([40, 50, 60]), {}, "lengths_mm: expected a 1-D sequence"),
        ([0, 7.5, 15], grays([40, 50, 60]), {"levels": 1}, "levels: 1 is too few"),
        ([0, 7.5, 15], grays([40, 50, 60]), {"levels": 2.5}, "levels: expected a whole number"),
        ([0, 7.5, 15], grays([40, 50, 60]), {"levels": True}, "levels: expected a whole number"),
        ([0, 7.5, 15], grays([40, 50, 60]), {"tolerance": 0}, "tolerance: 0.0 is not allowed"),
        ([0, 7.5, 15], grays([40, 50, 60]), {"tolerance": -3}, "tolerance: -3.0 is not allowed"),
        ([0, 7.5, 15], grays([40, 50, 60]), {"tolerance": float("inf")}, "tolerance: inf is not allowed"),
    ],
)
def test_bad_input_gives_a_clear_error(lengths, labs, kwargs, message):
    with pytest.raises(InputError) as info:
        color_scale_mapping(lengths, labs, **kwargs)
    assert message in str(info.value)


def test_to_dict_is_json_ready():
    import json

    _, _, ls = table4_like_cg()
    data = color_scale_mapping(LENGTHS_21, grays(ls)).to_dict()
    assert set(data) == {
        "levels", "tolerance", "feasible", "problems", "delta_e_ends", "segment_monotone", "lengths_mm", "levels_detail"
    }
    assert data["levels_detail"][1] == {
        "level": 1,
        "reference_lab": data["levels_detail"][1]["reference_lab"],
        "lengths_mm": [9.0, 9.75, 10.5],
        "best_length_mm": 9.75,
        "best_delta_e": pytest.approx(0.4, abs=1e-9),
    }
    assert json.loads(json.dumps(data, allow_nan=False))["levels_detail"][2]["lengths_mm"] == [11.25]


def test_many_levels_count_the_reasons_beyond_the_first_twenty():
    from grasspixel.mapping.scale import MAX_LISTED_PROBLEMS

    mapping = color_scale_mapping(LENGTHS_21, grays(np.linspace(40.0, 60.0, 21)), levels=40)
    pairs = int(np.sum(np.triu(np.minimum(mapping.reference_delta_e, mapping.reference_delta_e.T) <= 3.0, k=1)))
    assert pairs > MAX_LISTED_PROBLEMS
    held = [p for p in mapping.problems if p.startswith("the tolerance of")]
    assert len(held) == MAX_LISTED_PROBLEMS and held[0].startswith("the tolerance of G1 holds G0")
    assert f"... and {pairs - MAX_LISTED_PROBLEMS} more pairs of references within the tolerance" in mapping.problems
