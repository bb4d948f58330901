"""Measurement files (grasspixel.tables): validation messages and exact write -> read round trips."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grasspixel.errors import DataFileError, InputError
from grasspixel.tables import (
    ChartMeasurement,
    LabSeries,
    read_chart_table,
    read_lab_table,
    write_chart_table,
    write_lab_table,
)

HEADER = "environment,distance_m,angle_deg,length_mm,L,a,b\n"
GOOD_ROWS = ["room,3,0,0,60,1,45", "room,3,0,7.5,52,-8,40", "room,3,0,15,40,-20,30"]


def write(tmp_path: Path, text: str, name: str = "lab.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def lab_file(tmp_path: Path, rows: list[str], header: str = HEADER) -> Path:
    return write(tmp_path, header + "\n".join(rows) + "\n")


def test_reads_groups_sorts_and_matches_viewpoints_by_number(tmp_path):
    rows = [
        "room,3.0,0,15,40,-20,30",
        "room,3,0,0,60,1,45",
        "booth,1,90,0,61,0,44",
        "room,3.00,0.0,7.5,52,-8,40",
        "booth,1,90,5,55,-5,41",
        "booth,1,90,15,45,-15,33",
    ]
    series = read_lab_table(lab_file(tmp_path, rows))
    assert [s.key for s in series] == [("room", 3.0, 0.0), ("booth", 1.0, 90.0)]
    room = series[0]
    assert room.lengths_mm.tolist() == [0.0, 7.5, 15.0]
    assert room.labs.tolist() == [[60.0, 1.0, 45.0], [52.0, -8.0, 40.0], [40.0, -20.0, 30.0]]
    assert not room.labs.flags.writeable


def test_column_order_extra_columns_blank_lines_and_bom(tmp_path):
    text = "\ufeffL,a,b,notes,length_mm,environment,angle_deg,distance_m\n\n"
    text += "60,1,45,flush,0,room,0,3\n52,-8,40,,7.5,room,0,3\n\n40,-20,30,tips up,15,room,0,3\n"
    [s] = read_lab_table(write(tmp_path, text))
    assert s.lengths_mm.tolist() == [0.0, 7.5, 15.0]
    assert s.labs[:, 0].tolist() == [60.0, 52.0, 40.0]


@pytest.mark.parametrize(
    "rows, header, fragments",
    [
        (GOOD_ROWS, "environment,distance_m,length_mm,L,b\n", ["row 1", "missing column(s) angle_deg, a"]),
        (["room,3,0,0,sixty,1,45"] + GOOD_ROWS[1:], HEADER, ["row 2", "column L", "'sixty' is not a number"]),
        (GOOD_ROWS[:1] + ["room,3,0,7.5,nan,-8,40"] + GOOD_ROWS[2:], HEADER, ["row 3", "column L", "not finite"]),
        (GOOD_ROWS[:2] + ["room,3,0,15,40,inf,30"], HEADER, ["row 4", "column a", "not finite"]),
        (["room,3,0,-0.75,60,1,45"] + GOOD_ROWS[1:], HEADER, ["row 2", "column length_mm", "out of range", ">= 0"]),
        (["room,-3,0,0,60,1,45"] + GOOD_ROWS[1:], HEADER, ["row 2", "column distance_m", "> 0"]),
        (["room,0,0,0,60,1,45"] + GOOD_ROWS[1:], HEADER, ["row 2", "column distance_m", "> 0"]),
        (GOOD_ROWS + ["room,3.0,0,7.50,50,-8,40"], HEADER, ["row 5", "column length_mm", "duplicate of row 3"]),
        (GOOD_ROWS[:2], HEADER, ["row 2", "column length_mm", "has 2 length(s)", "at least 3"]),
        (["room,3,0,0,130,1,45"] + GOOD_ROWS[1:], HEADER, ["row 2", "column L", "out of range", "[0, 120]"]),
        (["room,3,0,0,-1,1,45"] + GOOD_ROWS[1:], HEADER, ["row 2", "column L", "out of range"]),
        ([",3,0,0,60,1,45"] + GOOD_ROWS[1:], HEADER, ["row 2", "column environment", "empty"]),
        (["room,3,0,0,60,1"] + GOOD_ROWS[1:], HEADER, ["row 2", "has 6 values", "7 columns"]),
        ([], HEADER, ["no data rows"]),
    ],
)
def test_bad_lab_files_give_one_line_naming_file_row_and_column(tmp_path, rows, header, fragments):
    path = lab_file(tmp_path, rows, header)
    with pytest.raises(DataFileError) as info:
        read_lab_table(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    for fragment in fragments:
        assert fragment in message, message


def test_missing_empty_and_folder_paths(tmp_path):
    with pytest.raises(DataFileError, match="no such file"):
        read_lab_table(tmp_path / "absent.csv")
    with pytest.raises(DataFileError, match="empty file"):
        read_lab_table(write(tmp_path, ""))
    with pytest.raises(DataFileError, match="folder"):
        read_lab_table(tmp_path)


def test_min_lengths_admits_partial_files(tmp_path):
    [s] = read_lab_table(lab_file(tmp_path, GOOD_ROWS[:1]), min_lengths=1)
    assert s.lengths_mm.tolist() == [0.0]


def test_lab_series_validates_and_sorts():
    s = LabSeries(" room ", "3", 0, [15.0, 0.0, 7.5], [[1, 0, 0], [2, 0, 0], [3, 0, 0]])
    assert s.environment == "room" and s.distance_m == 3.0
    assert s.lengths_mm.tolist() == [0.0, 7.5, 15.0] and s.labs[:, 0].tolist() == [2.0, 3.0, 1.0]
    with pytest.raises(InputError, match="distinct"):
        LabSeries("room", 3.0, 0.0, [0.0, 0.0, 1.0], np.zeros((3, 3)))
    with pytest.raises(InputError, match=r"shape \(3, 3\)"):
        LabSeries("room", 3.0, 0.0, [0.0, 1.0, 2.0], np.zeros((2, 3)))
    with pytest.raises(InputError, match="finite"):
        LabSeries("room", 3.0, 0.0, [0.0, 1.0, 2.0], [[math.nan, 0, 0], [0, 0, 0], [0, 0, 0]])
    with pytest.raises(InputError, match="distance_m"):
        LabSeries("room", 0.0, 0.0, [0.0], [[0, 0, 0]])


def test_writer_refuses_two_series_for_one_viewpoint_and_writes_nothing(tmp_path):
    s = LabSeries("room", 3.0, 0.0, [0.0, 1.0, 2.0], np.zeros((3, 3)))
    target = tmp_path / "out.csv"
    with pytest.raises(InputError, match="two entries"):
        write_lab_table(target, [s, s])
    assert not target.exists() and list(tmp_path.iterdir()) == []


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
names = st.text(
    alphabet=st.characters(blacklist_categories=("Cs", "Cc")), min_size=1, max_size=12
).filter(lambda t: t.strip() == t and t)


@st.composite
def lab_series(draw):
    environment = draw(names)
    distance = draw(st.floats(min_value=1e-3, max_value=100.0))
    angle = draw(st.floats(min_value=-360.0, max_value=360.0))
    lengths = draw(st.lists(st.floats(min_value=0.0, max_value=15.0), min_size=3, max_size=25, unique=True))
    n = len(lengths)
    labs = np.column_stack(
        [
            draw(st.lists(st.floats(min_value=0.0, max_value=120.0), min_size=n, max_size=n)),
            draw(st.lists(st.floats(min_value=-200.0, max_value=200.0), min_size=n, max_size=n)),
            draw(st.lists(st.floats(min_value=-200.0, max_value=200.0), min_size=n, max_size=n)),
        ]
    )
    return LabSeries(environment, distance, angle, np.array(lengths), labs)


@settings(max_examples=60, deadline=None)
@given(st.lists(lab_series(), min_size=1, max_size=4, unique_by=lambda s: s.key))
def test_lab_table_round_trip_is_exact(tmp_path_factory, series_list):
    path = tmp_path_factory.mktemp("rt") / "lab.csv"
    write_lab_table(path, series_list)
    back = read_lab_table(path)
    assert back == series_list
    # -0.0 and 0.0 compare equal; the bits of every other number survive exactly.
    for a, b in zip(back, series_list):
        assert a.lengths_mm.tobytes() == b.lengths_mm.tobytes() or np.array_equal(a.lengths_mm, b.lengths_mm)


CHART_HEADER = "environment,distance_m,angle_deg,patch_id,R,G,B\n"
SPYDER_IDS = [f"{row}{col}" for row in "ABCD" for col in range(1, 7)]


def _spyder_rgb():
    from grasspixel.color import get_chart

    chart = get_chart("spydercheckr24")
    return dict(zip(chart.patch_ids, chart.reflectance_acescg.tolist()))


def chart_rows(ids, environment="room", distance="3", angle="0"):
    """Rows of a plausible chart: the datasheet's values for SpyderCheckr ids, small ones otherwise."""
    known = _spyder_rgb()
    rows = []
    for i, p in enumerate(ids):
        r, g, b = known.get(p, (0.1 + 0.01 * i, 0.2 + 0.01 * i, 0.3 + 0.01 * i))
        rows.append(f"{environment},{distance},{angle},{p},{r!r},{g!r},{b!r}")
    return rows


def _with_value(rows, index, column, text):
    cells = rows[index].split(",")
    cells[column] = text
    return rows[:index] + [",".join(cells)] + rows[index + 1:]


def test_chart_table_reads_all_patches_in_chart_order(tmp_path):
    rows = chart_rows(list(reversed(SPYDER_IDS))) + chart_rows(SPYDER_IDS, distance="1")
    charts = read_chart_table(write(tmp_path, CHART_HEADER + "\n".join(rows) + "\n", "chart.csv"))
    assert [c.key for c in charts] == [("room", 3.0, 0.0), ("room", 1.0, 0.0)]
    assert charts[0].patch_ids == tuple(SPYDER_IDS)
    # The file listed the patches in reverse: D6 (its first row) must come last, A1 first.
    known = _spyder_rgb()
    assert charts[0].rgb[-1].tolist() == known["D6"]
    assert charts[0].rgb[0].tolist() == known["A1"]


@pytest.mark.parametrize(
    "rows, fragments",
    [
        (chart_rows(SPYDER_IDS[:-1]), ["row 2", "column patch_id", "lacks patch(es) D6", "all 24"]),
        (chart_rows(SPYDER_IDS) + chart_rows(["A1"]), ["row 26", "column patch_id", "duplicate of row 2"]),
        (chart_rows(SPYDER_IDS[:-1] + ["Z9"]), ["row 25", "'Z9' is not a patch"]),
        (_with_value(chart_rows(SPYDER_IDS), 0, 5, "x"), ["row 2", "column G", "'x'"]),
    ],
)
def test_bad_chart_files(tmp_path, rows, fragments):
    path = write(tmp_path, CHART_HEADER + "\n".join(rows) + "\n", "chart.csv")
    with pytest.raises(DataFileError) as info:
        read_chart_table(path)
    for fragment in fragments:
        assert fragment in str(info.value), str(info.value)


def test_chart_table_with_requested_patches_and_round_trip(tmp_path):
    ids = ("w", "k", "g")
    chart = ChartMeasurement("booth", 2.0, 30.0, ids, [[0.9, 0.9, 0.9], [0.01, 0.02, 0.03], [0.2, 0.2, 0.2]])
    path = write_chart_table(tmp_path / "chart.csv", [chart])
    assert read_chart_table(path) == [chart]
    assert read_chart_table(path, patch_ids=("g", "w", "k"))[0].patch_ids == ("g", "w", "k")
    with pytest.raises(DataFileError, match="lacks patch"):
        read_chart_table(path, patch_ids=("w", "k", "g", "extra"))


def test_custom_chart_needs_the_same_patches_at_every_viewpoint(tmp_path):
    rows = chart_rows(["w", "k", "g"]) + chart_rows(["w", "k"], distance="1")
    path = write(tmp_path, CHART_HEADER + "\n".join(rows) + "\n", "chart.csv")
    with pytest.raises(DataFileError, match=r"row 5, column patch_id: .*distance_m 1.* lacks patch\(es\) g"):
        read_chart_table(path)


def test_star_headers_and_the_decimal_comma_hint(tmp_path):
    text = "environment,distance_m,angle_deg,length_mm,L*,a*,b*\n" + "\n".join(GOOD_ROWS) + "\n"
    [s] = read_lab_table(write(tmp_path, text))
    assert s.labs[0].tolist() == [60.0, 1.0, 45.0]
    bad = lab_file(tmp_path, GOOD_ROWS[:1] + ["room,3,0,7.5,52,5,-8,40"] + GOOD_ROWS[2:])
    with pytest.raises(DataFileError, match=r"row 3: has 8 values, the header has 7 columns \(a decimal comma\?"):
        read_lab_table(bad)


# --- the result tables: one writer, one schema ------------------------------------------------------


def _mapping_rows(text):
    import csv
    import io

    return list(csv.DictReader(io.StringIO(text)))


def test_mapping_table_reads_back_the_mapping_exactly():
    from grasspixel.mapping import color_scale_mapping
    from grasspixel.tables import MAPPING_COLUMNS, ViewpointMapping, mapping_rows, mapping_table_text

    lengths = np.linspace(0.0, 15.0, 11)
    labs = np.column_stack([np.linspace(70, 45, 11), np.linspace(-2, -30, 11), np.linspace(55, 30, 11)])
    m = color_scale_mapping(lengths, labs, levels=5, tolerance=3.0)
    rows = _mapping_rows(mapping_table_text(mapping_rows([ViewpointMapping("cg", "room", 3.0, 0.0, m)])))
    assert tuple(rows[0]) == MAPPING_COLUMNS and len(rows) == 5
    for n, row in enumerate(rows):
        assert [float(row[c]) for c in ("reference_L", "reference_a", "reference_b")] == m.references[n].tolist()
        listed = m.candidates[n]
        assert (int(row["lengths_count"]), float(row["lengths_low_mm"]), float(row["lengths_high_mm"])) == \
            (len(listed), min(listed), max(listed))
        assert not any(";" in value for value in row.values())  # long form: one value per cell
        assert float(row["best_delta_e"]) == m.best_delta_e[n] and float(row["delta_e_ends"]) == m.delta_e_ends
        assert float(row["length_step_mm"]) == 1.5 and row["band_low_mm"] == row["band_high_mm"] == ""


def test_map_and_compare_commands_write_the_tables_of_the_one_writer(tmp_path):
    from grasspixel.commands.compare import run_compare
    from grasspixel.commands.map import run_map
    from grasspixel.tables import COMPARISON_COLUMNS, MAPPING_COLUMNS

    lengths = np.linspace(0.0, 15.0, 11)
    cg_labs = np.column_stack([np.linspace(70, 45, 11), np.linspace(-2, -30, 11), np.linspace(55, 30, 11)])
    write_lab_table(tmp_path / "cg.csv", [LabSeries("room", 3.0, 0.0, lengths, cg_labs)])
    write_lab_table(tmp_path / "real.csv", [LabSeries("room", 3.0, 0.0, lengths, cg_labs + [0.5, 0.2, -0.3])])
    quiet = _quiet_console()
    run_map(tmp_path / "cg.csv", 5, 3.0, tmp_path / "map", console=quiet)
    run_compare(tmp_path / "cg.csv", tmp_path / "real.csv", 5, 3.0, tmp_path / "compare", console=quiet)
    rows = _mapping_rows((tmp_path / "map" / "mapping.csv").read_text())
    assert tuple(rows[0]) == MAPPING_COLUMNS and {r["source"] for r in rows} == {"table"}
    rows = _mapping_rows((tmp_path / "compare" / "comparison.csv").read_text())
    assert tuple(rows[0]) == COMPARISON_COLUMNS and len(rows) == 5


def _quiet_console():
    import io

    from rich.console import Console

    return Console(file=io.StringIO())


def test_a_mapping_source_outside_the_vocabulary_is_refused():
    from grasspixel.tables import ViewpointMapping

    with pytest.raises(InputError, match="source 'photos': not allowed; expected one of cg, real, table"):
        ViewpointMapping("photos", "room", 3.0, 0.0, None)


def test_chart_check_passes_below_the_papers_limit():
    from grasspixel.tables import ChartCheck

    assert ChartCheck("room", 1.0, 0.0, 2.99, 5.0).passed and not ChartCheck("room", 1.0, 0.0, 3.0, 3.1).passed
