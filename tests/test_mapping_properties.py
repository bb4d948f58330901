"""Property tests of the colour-scale mapping (hypothesis).

What is tested, precisely:

- The references lie on the straight Lab segment G0 -> G(N-1) and are evenly spaced in dE00 from
  G0 (Eq. 4): |dE00(G0, Gn) - n/(N-1) dE00(G0, G(N-1))| < 1e-6, for every series whose segment does not
  pass through the neutral axis; for arbitrary Lab, either that holds or the mapping reports that Eq. 4
  has no solution for Gn (and is then infeasible).
- Every listed length is within the tolerance of its reference and every unlisted one is not; the
  end levels list the minimum and the maximum length only.
- The chosen length is in its level's list, with the smallest dE00 there; None exactly when empty.
- ``feasible`` is exactly "no reference within the tolerance of another, no empty level, Eq. 4 solved".
- More levels and feasibility. "More levels never become feasible where fewer were not" is *false*
  for arbitrary N < M (``test_more_levels_can_be_feasible_where_fewer_are_not`` shows a case: with 3
  levels the middle reference falls between two clusters of lengths, with 4 the two references fall on
  them). Two true statements are tested instead:
  (a) if dE00(G0, G(N-1)) <= (N-1) * tolerance, every M > N is infeasible (G1 of M is within the
      tolerance of G0, since dE00(G0, G1) = dE00(G0, G(M-1)) / (M-1) by Eq. 4);
  (b) if (M-1) is a multiple k of (N-1), the references of N are references k*n of M, so an N-level
      mapping that is infeasible stays infeasible with M levels (its colliding pair or empty level is
      still there).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from grasspixel.color import delta_e00
from grasspixel.mapping import color_scale_mapping
from grasspixel.mapping.scale import _RESIDUAL_LIMIT

SETTINGS = settings(max_examples=60, deadline=None)


@st.composite
def lengths_strategy(draw, max_size=21):
    steps = draw(st.lists(st.integers(0, 80), min_size=3, max_size=max_size, unique=True))
    return np.array(steps, dtype=float) * 0.25


@st.composite
def grass_like_series(draw):
    """Series from a yellowish to a greenish Lab with noise: b* > 0 keeps clear of the neutral axis."""
    lengths = np.sort(draw(lengths_strategy()))
    n = lengths.size
    start = np.array([draw(st.floats(45, 85)), draw(st.floats(-10, 20)), draw(st.floats(30, 70))])
    end = np.array([draw(st.floats(25, 70)), draw(st.floats(-45, 0)), draw(st.floats(15, 50))])
    progress = np.sort(np.array(draw(st.lists(st.floats(0, 1), min_size=n, max_size=n))))
    noise = np.array(draw(st.lists(st.floats(-2.5, 2.5), min_size=3 * n, max_size=3 * n))).reshape(n, 3)
    labs = start + progress[:, None] * (end - start) + noise
    labs[:, 2] = np.maximum(labs[:, 2], 5.0)
    return lengths, labs


@st.composite
def scattered_grass_series(draw):
    lengths = draw(lengths_strategy(max_size=12))
    n = lengths.size
    labs = np.column_stack(
        [
            draw(st.lists(st.floats(20, 90), min_size=n, max_size=n)),
            draw(st.lists(st.floats(-60, 60), min_size=n, max_size=n)),
            draw(st.lists(st.floats(5, 80), min_size=n, max_size=n)),
        ]
    )
    return lengths, labs


@st.composite
def any_lab_series(draw):
    lengths = draw(lengths_strategy(max_size=8))
    n = lengths.size
    labs = np.column_stack(
        [
            draw(st.lists(st.floats(0, 100), min_size=n, max_size=n)),
            draw(st.lists(st.floats(-100, 100), min_size=n, max_size=n)),
            draw(st.lists(st.floats(-100, 100), min_size=n, max_size=n)),
        ]
    )
    return lengths, labs


series = st.one_of(grass_like_series(), scattered_grass_series())
levels_st = st.integers(2, 8)
tolerance_st = st.floats(0.5, 6.0)


def check_references(mapping, unsolved_ok=False):
    g0, g_end = mapping.labs[0], mapping.labs[-1]
    assert np.array_equal(mapping.references[0], g0) and np.array_equal(mapping.references[-1], g_end)
    t = mapping.reference_t
    assert np.all((t >= 0) & (t <= 1))
    assert np.allclose(mapping.references, g0 + t[:, None] * (g_end - g0), rtol=0, atol=1e-9)
    achieved = delta_e00(g0, mapping.references)
    wanted = mapping.delta_e_ends * np.arange(mapping.levels) / (mapping.levels - 1)
    for n in range(1, mapping.levels - 1):
        # the mapping's own criterion: a residual above _RESIDUAL_LIMIT x max(1, dE00 of the ends) is
        # a root finder stopped at a discontinuity (1e-6 here once let a 1e-8 miss count as solved)
        solved = abs(achieved[n] - wanted[n]) <= _RESIDUAL_LIMIT * max(1.0, mapping.delta_e_ends)
        reported = any(p.startswith(f"Eq. 4 has no solution for G{n}:") for p in mapping.problems)
        if unsolved_ok:
            assert solved != reported
        else:
            assert solved and not reported
    if mapping.segment_monotone:
        assert np.all(np.diff(t) >= 0)


@SETTINGS
@given(series, levels_st, tolerance_st)
def test_references_are_collinear_and_evenly_spaced_in_de00(data, levels, tolerance):
    lengths, labs = data
    check_references(color_scale_mapping(lengths, labs, levels, tolerance))


@SETTINGS
@given(any_lab_series(), levels_st)
def test_any_lab_either_solves_eq4_or_says_why(data, levels):
    lengths, labs = data
    mapping = color_scale_mapping(lengths, labs, levels)
    check_references(mapping, unsolved_ok=True)
    if any(p.startswith("Eq. 4") for p in mapping.problems):
        assert not mapping.feasible


@SETTINGS
@given(series, levels_st, tolerance_st)
def test_lists_choices_and_feasibility_follow_the_definitions(data, levels, tolerance):
    lengths, labs = data
    mapping = color_scale_mapping(lengths, labs, levels, tolerance)
    order = np.argsort(lengths)
    lengths, labs = lengths[order], labs[order]
    assert mapping.candidates[0] == (lengths[0],) and mapping.candidates[-1] == (lengths[-1],)
    for n in range(1, levels - 1):
        # Each distance on its own, not through the mapping's matrix.
        distance = {float(x): float(delta_e00(lab, mapping.references[n])) for x, lab in zip(lengths, labs)}
        assert mapping.candidates[n] == tuple(x for x in map(float, lengths) if distance[x] <= tolerance)
        if mapping.candidates[n]:
            best = mapping.best_lengths[n]
            assert best in mapping.candidates[n]
            assert mapping.best_delta_e[n] == pytest.approx(min(distance[x] for x in mapping.candidates[n]), abs=1e-12)
        else:
            assert mapping.best_lengths[n] is None and mapping.best_delta_e[n] is None
    pairwise = delta_e00(mapping.references[:, None], mapping.references[None, :])
    off_diagonal = pairwise[~np.eye(levels, dtype=bool)]
    expected_feasible = bool(np.all(off_diagonal > tolerance)) and all(mapping.candidates)
    assert mapping.feasible == expected_feasible
    assert mapping.feasible == (mapping.problems == ())


@SETTINGS
@given(series, st.integers(2, 6), st.integers(1, 4), st.floats(1.000001, 3.0))
def test_ends_too_close_for_n_levels_are_too_close_for_more(data, levels, extra, factor):
    lengths, labs = data
    order = np.argsort(lengths)
    ends = float(delta_e00(labs[order[0]], labs[order[-1]]))
    assume(ends > 1e-6)
    # A tolerance at or above dE00(G0, G(N-1)) / (N-1): built, not filtered, so no input is wasted.
    tolerance = ends / (levels - 1) * factor
    fewer = color_scale_mapping(lengths, labs, levels, tolerance)
    assert not fewer.feasible
    more = color_scale_mapping(lengths, labs, levels + extra, tolerance)
    assert not more.feasible
    assert any(p.startswith("the tolerance of G1 holds G0") for p in more.problems)


@SETTINGS
@given(series, st.integers(2, 5), st.integers(2, 3), tolerance_st)
def test_refining_levels_keeps_the_references_and_infeasibility(data, levels, k, tolerance):
    lengths, labs = data
    fewer = color_scale_mapping(lengths, labs, levels, tolerance)
    more = color_scale_mapping(lengths, labs, k * (levels - 1) + 1, tolerance)
    assert np.allclose(fewer.references, more.references[::k], rtol=0, atol=1e-9)
    assert fewer.candidates == more.candidates[::k]
    if not fewer.feasible:
        assert not more.feasible


def test_more_levels_can_be_feasible_where_fewer_are_not():
    # Grays from L 38 to 62 (dE00 24, mean 50). The lengths sit on the two middle references of a
    # 4-level scale (8 and 16 from G0); the single middle reference of a 3-level scale (12 from G0)
    # is about 4 from both, so its list is empty.
    four = color_scale_mapping([0, 1, 2], [[38, 0, 0], [50, 0, 0], [62, 0, 0]], levels=4)
    refs = four.references
    labs = [refs[0], refs[1], refs[2], refs[3]]
    assert color_scale_mapping([0, 5, 10, 15], labs, levels=4).feasible
    three = color_scale_mapping([0, 5, 10, 15], labs, levels=3)
    assert not three.feasible and three.candidates[1] == ()
