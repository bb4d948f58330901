"""The long-form mapping.csv and comparison.csv, the bands of a sensitivity study carried into them,
and next_measurements.csv (issues 24 and 25): round trips, the matching rules, the refusals."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grasspixel.errors import DataFileError, InputError
from grasspixel.tables import (
    BandRow,
    ComparisonRow,
    LabSeries,
    MappingRow,
    NextMeasurement,
    ViewpointMapping,
    band_index,
    comparison_table_text,
    mapping_rows,
    mapping_table_text,
    next_measurements_table_text,
    read_comparison_table,
    read_mapping_table,
    read_next_measurements_table,
    write_band_table,
    write_lab_table,
)

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
length = st.floats(0.0, 1000.0, allow_nan=False, width=64)
dE = st.floats(0.0, 500.0, allow_nan=False, width=64)
name = st.text(st.characters(min_codepoint=33, max_codepoint=126, blacklist_characters='";'), min_size=1,
               max_size=12)
viewpoint = st.tuples(name, st.floats(0.01, 100.0, width=64), st.floats(-180.0, 180.0, width=64))


@st.composite
def length_list(draw):
    """(count, low, high) of a list of lengths: empty, or low <= high."""
    count = draw(st.integers(0, 30))
    if count == 0:
        return (0, None, None)
    low, high = sorted(draw(st.tuples(length, length)))
    return (count, low, high)


@st.composite
def mapping_row(draw):
    levels = draw(st.integers(2, 12))
    band = draw(st.none() | st.tuples(length, length, st.booleans()))
    band = (None, None, None) if band is None else (*sorted(band[:2]), band[2])
    return MappingRow(draw(st.sampled_from(["cg", "real", "table"])), *draw(viewpoint), levels,
                      draw(st.floats(0.001, 50.0, width=64)), draw(st.integers(0, levels - 1)),
                      draw(finite), draw(finite), draw(finite), *draw(length_list()), draw(st.none() | length),
                      draw(st.none() | dE), draw(st.booleans()), draw(dE), draw(length), *band)


@st.composite
def comparison_row(draw):
    return ComparisonRow(*draw(viewpoint), draw(dE), draw(dE), draw(st.none() | length), draw(st.integers(0, 20)),
                         *draw(length_list()), *draw(length_list()), draw(st.none() | length),
                         draw(st.none() | length), draw(st.none() | st.booleans()), draw(st.none() | dE),
                         draw(st.booleans()), draw(st.booleans()))


@settings(max_examples=60, deadline=None)
@given(st.lists(mapping_row(), min_size=1, max_size=6))
def test_mapping_table_round_trips_exactly(tmp_path_factory, rows):
    path = tmp_path_factory.mktemp("m") / "mapping.csv"
    path.write_text(mapping_table_text(rows))
    assert read_mapping_table(path) == rows
    assert ";" not in path.read_text()  # long form: one value per cell


@settings(max_examples=60, deadline=None)
@given(st.lists(comparison_row(), min_size=1, max_size=6))
def test_comparison_table_round_trips_exactly(tmp_path_factory, rows):
    path = tmp_path_factory.mktemp("c") / "comparison.csv"
    path.write_text(comparison_table_text(rows))
    assert read_comparison_table(path) == rows
    assert ";" not in path.read_text()


prose = st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=40).map(str.strip)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.builds(NextMeasurement, st.integers(1, 50), name, prose, length, *[st.just(v) for v in ()],
                          environment=name, distance_m=st.floats(0.01, 100.0, width=64),
                          angle_deg=st.floats(-180.0, 180.0, width=64), output=name,
                          largest_total_index=st.none() | finite, narrowed_by=prose), min_size=1, max_size=5))
def test_next_measurements_table_round_trips_exactly(tmp_path_factory, rows):
    path = tmp_path_factory.mktemp("n") / "next_measurements.csv"
    path.write_text(next_measurements_table_text(rows))
    assert read_next_measurements_table(path) == rows


@pytest.mark.parametrize("cells, column", [
    ({"lengths_count": "0"}, "lengths_count/low_mm/high_mm"),  # a count of 0 with ends
    ({"lengths_low_mm": "9.0", "lengths_high_mm": "8.25"}, "lengths_count/low_mm/high_mm"),
    ({"band_wider_than_two_steps": ""}, "band_low_mm/band_high_mm"),  # a band without its flag
    ({"band_wider_than_two_steps": "yes"}, "band_wider_than_two_steps"),
    ({"level": "5"}, "column level"),
    ({"source": "photo"}, "column source"),
])
def test_mapping_table_reader_names_the_bad_cell(tmp_path, cells, column):
    row = MappingRow("cg", "room", 3.0, 0.0, 5, 3.0, 1, 50.0, -10.0, 30.0, 3, 9.0, 10.5, 9.75, 0.4, True, 24.0, 0.75,
                     9.0, 10.5, False)
    header, line = mapping_table_text([row]).splitlines()
    values = dict(zip(header.split(","), line.split(",")))
    values.update(cells)
    path = tmp_path / "mapping.csv"
    path.write_text(header + "\n" + ",".join(values[c] for c in header.split(",")) + "\n")
    with pytest.raises(DataFileError, match=rf"mapping.csv: row 2, .*{column}"):
        read_mapping_table(path)


def _mapping(ls, lengths=None):
    from grasspixel.mapping import color_scale_mapping

    lengths = np.arange(21) * 0.75 if lengths is None else lengths
    return color_scale_mapping(lengths, np.column_stack([ls, np.zeros_like(ls), np.zeros_like(ls)]), 5, 3.0)


def _bands(key, lows, highs, output_levels=(1, 2, 3)):
    return [BandRow(*key, f"level_{n}_mm", (lo + hi) / 2, lo, hi, 5.0, 95.0, 20, "sobol")
            for n, lo, hi in zip(output_levels, lows, highs)] + \
        [BandRow(*key, "delta_e_ends", 24.0, 22.0, 26.0, 5.0, 95.0, 20, "sobol")]


def test_bands_go_to_the_twin_s_rows_by_viewpoint_and_level_and_are_flagged_past_two_steps():
    m = _mapping(np.linspace(70.0, 40.0, 21))
    bands = _bands(("room", 3.0, 0.0), [9.0, 10.5, 12.0], [10.5, 12.75, 12.0])  # 2 steps, 3 steps, 0
    entries = [ViewpointMapping("cg", "room", 3, 0, m), ViewpointMapping("real", "room", 3, 0, m),
               ViewpointMapping("cg", "room", 2, 0, m)]
    rows = mapping_rows(entries, bands)
    cg = [(r.band_low_mm, r.band_high_mm, r.band_wider_than_two_steps) for r in rows[:5]]
    assert cg == [(0.0, 0.0, False), (9.0, 10.5, False), (10.5, 12.75, True), (12.0, 12.0, False), (15.0, 15.0, False)]
    assert all(r.band_low_mm is None and r.band_wider_than_two_steps is None for r in rows[5:])  # real; no band at 2 m
    assert {r.length_step_mm for r in rows} == {0.75}


def test_bands_of_another_number_of_levels_or_twice_given_are_refused():
    key = ("room", 3.0, 0.0)
    with pytest.raises(InputError, match=r"bands of levels \[1, 2\]; a mapping of 5 levels needs levels \[1, 2, 3\]"):
        band_index(_bands(key, [9.0, 10.5], [10.0, 11.0], (1, 2)), 5)
    with pytest.raises(InputError, match="level_1_mm is given twice"):
        band_index(_bands(key, [9.0, 9.0, 10.5, 12.0], [10.0, 10.0, 11.0, 13.0], (1, 1, 2, 3)), 5)


def test_map_with_bands_writes_them_and_says_where_there_is_none(tmp_path, capsys):
    from grasspixel.cli import main

    ls = np.linspace(70.0, 40.0, 21)
    lengths = np.arange(21) * 0.75
    write_lab_table(tmp_path / "lab.csv", [LabSeries("room", 3.0, 0.0, lengths, np.column_stack([ls, 0 * ls, 0 * ls])),
                                           LabSeries("room", 1.0, 0.0, lengths, np.column_stack([ls, 0 * ls, 0 * ls]))])
    write_band_table(tmp_path / "bands.csv", _bands(("room", 3.0, 0.0), [9.0, 10.5, 12.0], [10.5, 12.75, 12.0]))
    out = tmp_path / "out"
    assert main(["map", str(tmp_path / "lab.csv"), "--bands", str(tmp_path / "bands.csv"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "10.50 - 12.75 (wider than two steps)" in printed and printed.count("no band:") == 1
    rows = read_mapping_table(out / "mapping.csv")
    assert [r.band_high_mm for r in rows if r.distance_m == 3.0] == [0.0, 10.5, 12.75, 12.0, 15.0]
    assert {r.band_low_mm for r in rows if r.distance_m == 1.0} == {None}

    write_band_table(tmp_path / "bands4.csv", _bands(("room", 3.0, 0.0), [9.0, 10.5], [10.0, 11.0], (1, 2)))
    fresh = tmp_path / "fresh"
    assert main(["map", str(tmp_path / "lab.csv"), "--bands", str(tmp_path / "bands4.csv"), "--out", str(fresh)]) == 2
    assert "bands4.csv" in capsys.readouterr().err and not fresh.exists()
