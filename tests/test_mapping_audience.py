"""One setting for an audience (issue 26, item 3): the shared control table against a brute force.

Independent means: the targets come from scipy's root finder on colour-science's CIEDE2000 along
each seat's own segment (not the mapping's solver), the errors from colour-science, and the shared
table from trying every non-decreasing sequence of candidate lengths (not a dynamic programme).
"""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import colour
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from grasspixel.commands.example import EXAMPLE_LAB, example_path
from grasspixel.errors import InputError, NotMonotoneError
from grasspixel.mapping import linear_control_lut
from grasspixel.mapping.audience import audience_lut
from grasspixel.mapping.lut import candidate_colours
from grasspixel.tables import read_lab_table

SMALL_LENGTHS = np.array([0.0, 1.0, 2.0, 3.0, 4.0])  # step_mm = 1: the candidates are the measured lengths


def de00(a, b):
    return np.asarray(colour.delta_E(np.asarray(a, float), np.asarray(b, float), method="CIE 2000"), float)


def independent_targets(g0, g_end, levels):
    """Level g's target: the point of the segment G0 -> G_end at dE00 g / (levels - 1) of the ends'."""
    g0, g_end = np.asarray(g0, float), np.asarray(g_end, float)
    total = float(de00(g0, g_end))
    ts = [0.0]
    for g in range(1, levels - 1):
        wanted = total * g / (levels - 1)
        ts.append(brentq(lambda t: float(de00(g0, g0 + t * (g_end - g0))) - wanted, 0.0, 1.0, xtol=1e-14))
    ts.append(1.0)
    return g0 + np.array(ts)[:, None] * (g_end - g0)


def brute_force_shared(seat_labs, levels):
    """Every non-decreasing index sequence from the first to the last measured length; the one
    with the least sum of squared worst-seat errors (ties: the first in lexicographic order, the
    shorter lengths) and its objective."""
    count = seat_labs.shape[1]
    targets = [independent_targets(labs[0], labs[-1], levels) for labs in seat_labs]
    # error[s, g, k]: seat s, level g, candidate k
    error = np.array([[de00(np.broadcast_to(t, labs.shape), labs) for t in seat_targets]
                      for labs, seat_targets in zip(seat_labs, targets)])
    worst = error.max(axis=0)
    best, best_cost = None, np.inf
    for middle in itertools.combinations_with_replacement(range(count), levels - 2):
        path = (0, *middle, count - 1)
        cost = float(sum(worst[g, k] ** 2 for g, k in enumerate(path)))
        if cost < best_cost - 1e-12:
            best, best_cost = path, cost
    return np.array(best), best_cost, worst, targets


def seat_series(fractions, g0, g_end, wobble):
    """Lab at SMALL_LENGTHS: on the segment G0 -> G_end at ``fractions`` (0 ... 1, rising), moved
    off it in a* by ``wobble``."""
    s = np.concatenate(([0.0], np.sort(fractions), [1.0]))
    labs = g0 + s[:, None] * (g_end - g0)
    labs[1:-1, 1] += wobble
    return labs


SEAT = st.builds(
    seat_series,
    st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3),
    st.tuples(st.floats(58.0, 66.0), st.floats(0.0, 5.0), st.floats(45.0, 55.0)).map(np.array),
    st.tuples(st.floats(40.0, 50.0), st.floats(-24.0, -15.0), st.floats(28.0, 38.0)).map(np.array),
    st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array),
)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # PCHIP at two equal colours
@settings(max_examples=40, deadline=None)
@given(seats=st.lists(SEAT, min_size=1, max_size=3), bits=st.sampled_from([2, 3]))
def test_shared_table_agrees_with_a_brute_force(seats, bits):
    seat_labs = np.stack(seats)
    audience = audience_lut(SMALL_LENGTHS, seat_labs, bits=bits, step_mm=1.0)
    path, cost, worst, targets = brute_force_shared(seat_labs, 2 ** bits)
    chosen = np.searchsorted(SMALL_LENGTHS, audience.lengths_mm)
    assert np.array_equal(SMALL_LENGTHS[chosen], audience.lengths_mm)  # on the measured lengths
    ours = float(sum(worst[g, k] ** 2 for g, k in enumerate(chosen)))
    assert ours == pytest.approx(cost, rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(audience.worst_delta_e, worst[np.arange(2 ** bits), chosen], rtol=1e-9, atol=1e-9)
    for fit, labs, seat_targets in zip(audience.seats, seat_labs, targets):
        np.testing.assert_allclose(fit.own.target_labs, seat_targets, atol=1e-9)
        np.testing.assert_allclose(fit.shared_delta_e_target, de00(labs[chosen], seat_targets), atol=1e-9)
        assert fit.shared_max_delta_e == pytest.approx(float(de00(labs[chosen], seat_targets).max()), abs=1e-9)


def example_series():
    return {s.key: s for s in read_lab_table(example_path(EXAMPLE_LAB))}


def test_one_seat_shares_its_own_table():
    """The 2 m series of the example turns back in its plateau (levels not reachable monotonically):
    even there the shared table of that seat alone is its own table, bit for bit."""
    series = example_series()[("example-illustration", 2.0, 0.0)]
    own = linear_control_lut(series.lengths_mm, series.labs, bits=8)
    assert own.unreachable_levels  # the monotone constraint binds: a real test of the equality
    audience = audience_lut(series.lengths_mm, [series.labs], bits=8)
    assert np.array_equal(audience.lengths_mm, own.lengths_mm)
    (fit,) = audience.seats
    assert np.array_equal(fit.shared_delta_e_target, own.delta_e_target)
    assert fit.shared_r_squared == own.r_squared and fit.shared_max_delta_e == own.max_delta_e
    assert audience.unreachable_levels == own.unreachable_levels


def under_table(audience, table_mm):
    """Per seat and level, dE00 to the seat's own target when ``table_mm`` drives the display."""
    return np.array([de00(candidate_colours(f.own.measured_lengths_mm, f.own.measured_labs, table_mm),
                          f.own.target_labs) for f in audience.seats])


@pytest.mark.parametrize("pair", [(3.0, 2.0), (3.0, 1.0), (2.0, 1.0)])
def test_two_seats_do_no_worse_than_either_seats_table(pair):
    """Each seat's own table is a monotone table of the same grid, so the shared one has the least
    sum of squared worst-seat errors of the three; level by level (where no level is held back by
    the order), and so at its worst, it is no worse than the worst seat under either own table."""
    series = example_series()
    keys = [k for d in pair for k in series if k[1] == d]
    lengths = series[keys[0]].lengths_mm
    seat_labs = np.stack([series[k].labs for k in keys])
    audience = audience_lut(lengths, seat_labs, bits=6)
    shared_cost = float(np.sum(audience.worst_delta_e ** 2))
    free = np.setdiff1d(np.arange(audience.levels), audience.unreachable_levels)
    for fit in audience.seats:
        worst_there = under_table(audience, fit.own.lengths_mm).max(axis=0)
        assert shared_cost <= float(np.sum(worst_there ** 2)) * (1 + 1e-12)
        assert np.all(audience.worst_delta_e[free] <= worst_there[free] + 1e-12)
        if not audience.unreachable_levels:
            assert audience.max_delta_e <= worst_there.max() + 1e-12
    assert any(fit.shared_max_delta_e > fit.own.max_delta_e for fit in audience.seats)  # sharing costs someone


@pytest.mark.parametrize("step_mm", [None, 0.7])
def test_levels_zero_and_max_at_the_end_lengths(step_mm):
    series = example_series()
    seat_labs = np.stack([s.labs for s in series.values()])
    lengths = next(iter(series.values())).lengths_mm
    audience = audience_lut(lengths, seat_labs, bits=6, step_mm=step_mm)
    top = 15.0 if step_mm is None else 0.7 * 21  # 15 / 0.7 is not whole: the last position below 15 mm
    assert audience.lengths_mm[0] == 0.0 and audience.lengths_mm[-1] == pytest.approx(top)
    assert np.all(np.diff(audience.lengths_mm) >= 0)
    assert audience.worst_delta_e[0] == 0.0  # every seat's G0 is its own colour at the shortest length
    assert audience.max_delta_e == audience.worst_delta_e.max()
    assert audience.seats[audience.max_delta_e_seat].shared_max_delta_e == audience.max_delta_e


def test_bad_inputs_name_the_seat():
    series = example_series()[("example-illustration", 3.0, 0.0)]
    with pytest.raises(InputError, match=r"seat_labs: shape \(21, 3\)"):
        audience_lut(series.lengths_mm, series.labs)
    turned = series.labs.copy()
    turned[-1] = turned[0] + [0.5, 0, 0]  # back to yellow at the longest length
    with pytest.raises(NotMonotoneError, match=r"^seat 1: labs: not monotone enough"):
        audience_lut(series.lengths_mm, [series.labs, turned])
    with pytest.raises(InputError, match=r"^seat 0: bits: 12"):
        audience_lut(series.lengths_mm, [series.labs], bits=12)


DISPLAY_DOC = Path(__file__).resolve().parents[1] / "docs" / "display.md"


def test_the_worked_example_of_the_docs():
    """docs/display.md, "One setting for an audience": the example table's three viewpoints as the
    seats of one audience, at 8 bits; each seat's table used everywhere, for comparison."""
    text = DISPLAY_DOC.read_text().split("## One setting for an audience", 1)[1]
    rows = re.findall(r"^\| (\d) m, (\d+) deg \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|$", text, re.M)
    series = example_series()
    keys = [("example-illustration", float(d), float(a)) for d, a, *_ in rows]
    assert keys == list(series)
    audience = audience_lut(series[keys[0]].lengths_mm, [series[k].labs for k in keys], bits=8)
    for (_, _, *shown), fit in zip(rows, audience.seats):
        assert shown == [f"{fit.own.r_squared:.4f}", f"{fit.own.max_delta_e:.2f}", f"{fit.shared_r_squared:.4f}",
                         f"{fit.shared_max_delta_e:.2f}"]
    assert f"{audience.max_delta_e:.2f} dE00 from its target with the shared table (level " \
           f"{audience.max_delta_e_level})" in " ".join(text.split())
    everywhere = [f"{under_table(audience, fit.own.lengths_mm).max():.2f}" for fit in audience.seats]
    assert re.findall(r"seat used everywhere would leave the worst seat ([\d.]+) from its target, the 2 m seat's "
                      r"([\d.]+) and the\s+1 m, 90 deg seat's ([\d.]+)", text) == [tuple(everywhere)]
    assert audience.max_delta_e <= min(float(v) for v in everywhere)
