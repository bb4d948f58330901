"""`grasspixel map`, `compare` and `example`: file contents, error lines, nothing written on bad input."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from grasspixel.cli import main
from grasspixel.commands.example import EXAMPLE_LAB, EXAMPLE_LAB_CG, example_path
from grasspixel.mapping import color_scale_mapping, compare_mappings, compare_series
from grasspixel.tables import LabSeries, read_lab_table, write_lab_table

from helpers import LENGTHS_21, grays, table4_like_cg, table4_like_real

HEADER = "environment,distance_m,angle_deg,length_mm,L,a,b\n"
GRASSPIXEL = Path(sys.executable).with_name("grasspixel")


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def hand_written_table(tmp_path: Path) -> Path:
    """A Lab table typed by hand: the Table 4-like CG series, and a low-contrast second viewpoint."""
    _, _, ls = table4_like_cg()
    lines = [HEADER.strip()]
    lines += [f"room, 3.0, 0, {length:.2f}, {l:.6f}, 0, 0" for length, l in zip(LENGTHS_21, ls)]
    lines += [f"room,1,90,{length},{50 + 0.2 * i},0,0" for i, length in enumerate([0, 5, 10, 15])]
    path = tmp_path / "hand.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_map_on_a_hand_written_file_writes_the_table4_lists(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["map", str(hand_written_table(tmp_path)), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "9.00, 9.75, 10.50" in printed and "impossible" in printed and "1 of 2 viewpoint(s)" in printed

    rows = read_csv(out / "mapping.csv")
    assert len(rows) == 10
    room = [r for r in rows if r["distance_m"] == "3.0"]
    assert [(r["lengths_count"], r["lengths_low_mm"], r["lengths_high_mm"]) for r in room] == [
        ("1", "0.0", "0.0"), ("3", "9.0", "10.5"), ("1", "11.25", "11.25"), ("3", "12.0", "13.5"), ("1", "15.0", "15.0")]
    assert {(r["band_low_mm"], r["band_high_mm"], r["band_wider_than_two_steps"]) for r in rows} == {("", "", "")}
    assert [r["best_length_mm"] for r in room] == ["0.0", "9.75", "11.25", "12.75", "15.0"]
    assert [float(r["best_delta_e"]) for r in room] == pytest.approx([0.0, 0.4, 0.3, 0.2, 0.0], abs=1e-5)
    assert {r["feasible"] for r in room} == {"True"}
    assert {r["feasible"] for r in rows if r["distance_m"] == "1.0"} == {"False"}

    data = json.loads((out / "mapping.json").read_text())
    assert data["levels"] == 5 and data["tolerance"] == 3.0
    first, second = data["mappings"]
    for key in ("environment", "distance_m", "angle_deg", "levels", "tolerance", "feasible", "problems", "delta_e_ends", "levels_detail"):
        assert key in first
    assert (first["environment"], first["distance_m"], first["angle_deg"]) == ("room", 3.0, 0.0)
    assert first["delta_e_ends"] == pytest.approx(24.0, abs=1e-5)
    assert set(first["levels_detail"][0]) == {"level", "reference_lab", "lengths_mm", "best_length_mm", "best_delta_e"}
    assert first["levels_detail"][3]["lengths_mm"] == [12.0, 12.75, 13.5]
    assert second["feasible"] is False and second["problems"][0].startswith("dE00(G0, G4) = ")


def test_map_outputs_match_the_library_on_the_example(tmp_path):
    out = tmp_path / "out"
    assert main(["map", str(example_path(EXAMPLE_LAB)), "--levels", "4", "--tolerance-de00", "2.5", "--out", str(out)]) == 0
    series = read_lab_table(example_path(EXAMPLE_LAB))
    data = json.loads((out / "mapping.json").read_text())
    rows = read_csv(out / "mapping.csv")
    assert len(data["mappings"]) == len(series) and len(rows) == 4 * len(series)
    for s, record in zip(series, data["mappings"]):
        m = color_scale_mapping(s.lengths_mm, s.labs, 4, 2.5)
        assert record["feasible"] == m.feasible and record["levels"] == 4 and record["tolerance"] == 2.5
        for n, level in enumerate(record["levels_detail"]):
            assert level["reference_lab"] == m.references[n].tolist()  # exact: JSON keeps the digits
            assert level["lengths_mm"] == list(m.candidates[n])
            assert level["best_length_mm"] == m.best_lengths[n]
        mine = [r for r in rows if float(r["distance_m"]) == s.distance_m and float(r["angle_deg"]) == s.angle_deg]
        assert [float(r["reference_L"]) for r in mine] == m.references[:, 0].tolist()


def test_example_shows_both_outcomes():
    ends = {s.key: color_scale_mapping(s.lengths_mm, s.labs).delta_e_ends for s in read_lab_table(example_path(EXAMPLE_LAB))}
    assert all(key[0] == "example-illustration" for key in ends)
    assert max(ends.values()) > 12 and min(ends.values()) < 12
    assert len(next(iter(read_lab_table(example_path(EXAMPLE_LAB)))).lengths_mm) == 21


def test_compare_outputs_match_the_library(tmp_path, capsys):
    out = tmp_path / "out"
    cg_path, real_path = example_path(EXAMPLE_LAB_CG), example_path(EXAMPLE_LAB)
    assert main(["compare", str(cg_path), str(real_path), "--out", str(out)]) == 0
    assert "Table 3" in capsys.readouterr().out
    data = json.loads((out / "comparison.json").read_text())
    assert set(data) == {"grasspixel_version", "cg_source", "real_source", "levels", "tolerance", "summary", "comparisons"}
    cg_by_key = {s.key: s for s in read_lab_table(cg_path)}
    real_list = read_lab_table(real_path)
    assert len(data["comparisons"]) == len(real_list)
    for real, record in zip(real_list, data["comparisons"]):
        cg = cg_by_key[real.key]
        series = compare_series(cg.labs, real.labs, real.lengths_mm)
        assert record["delta_e"] == series.delta_e.tolist()
        assert record["mean_delta_e"] == series.mean_delta_e and record["max_delta_e"] == series.max_delta_e
        expected = compare_mappings(
            color_scale_mapping(real.lengths_mm, cg.labs), color_scale_mapping(real.lengths_mm, real.labs)
        )
        assert record["levels_detail"] == json.loads(json.dumps(expected.to_dict()["levels_detail"]))
        assert record["all_in_real_lists"] == expected.all_in_real_lists
        assert set(record["cg_mapping"]) >= {"levels_detail", "feasible", "problems"}
    assert data["summary"]["max_delta_e"] == max(c["max_delta_e"] for c in data["comparisons"])
    rows = read_csv(out / "comparison.csv")
    assert len(rows) == 5 * len(real_list)
    assert rows[0]["mean_delta_e"] == repr(data["comparisons"][0]["mean_delta_e"])
    listed = data["comparisons"][0]["levels_detail"][1]["cg_lengths_mm"]
    assert (rows[1]["cg_lengths_count"], rows[1]["cg_lengths_low_mm"], rows[1]["cg_lengths_high_mm"]) == \
        (str(len(listed)), repr(min(listed)), repr(max(listed)))


def test_compare_reports_a_cg_choice_outside_the_real_list(tmp_path):
    _, _, cg_ls = table4_like_cg()
    _, real_ls = table4_like_real(level3_miss=3.45)
    write_lab_table(tmp_path / "cg.csv", [LabSeries("room", 2.0, 0.0, LENGTHS_21, grays(cg_ls))])
    write_lab_table(tmp_path / "real.csv", [LabSeries("room", 2.0, 0.0, LENGTHS_21, grays(real_ls))])
    out = tmp_path / "out"
    assert main(["compare", str(tmp_path / "cg.csv"), str(tmp_path / "real.csv"), "--out", str(out)]) == 0
    level3 = read_csv(out / "comparison.csv")[3]
    assert level3["cg_best_length_mm"] == "12.75"
    assert (level3["real_lengths_count"], level3["real_lengths_low_mm"], level3["real_lengths_high_mm"]) == \
        ("1", "13.5", "13.5")
    assert level3["cg_in_real_list"] == "False"
    assert float(level3["real_delta_e_at_cg"]) == pytest.approx(3.45, abs=1e-9)
    assert json.loads((out / "comparison.json").read_text())["comparisons"][0]["all_in_real_lists"] is False


def bad_table(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "bad.csv"
    path.write_text(body, encoding="utf-8")
    return path


GOOD = "room,3,0,0,60,1,45\nroom,3,0,7.5,52,-8,40\nroom,3,0,15,40,-20,30\n"


@pytest.mark.parametrize(
    "body, extra, fragment",
    [
        ("environment,distance_m,length_mm,L,a,b\n" + GOOD.replace("room,3,0,", "room,3,"), [], "missing column(s) angle_deg"),
        (HEADER + GOOD.replace("52,", "fifty-two,"), [], "column L: 'fifty-two' is not a number"),
        (HEADER + GOOD.replace("52,", "nan,"), [], "column L: 'nan' is not finite"),
        (HEADER + GOOD.replace("room,3,0,7.5", "room,3,0,-7.5"), [], "column length_mm: -7.5 is out of range"),
        (HEADER + GOOD + "room,3,0,7.5,52,-8,40\n", [], "duplicate of row 3"),
        (HEADER + "room,3,0,0,60,1,45\nroom,3,0,15,40,-20,30\n", [], "at least 3 are needed"),
        (HEADER + GOOD, ["--levels", "1"], "--levels 1: too few"),
        (HEADER + GOOD, ["--tolerance-de00", "0"], "--tolerance-de00 0.0: not allowed"),
        (HEADER + GOOD, ["--tolerance-de00", "nan"], "--tolerance-de00 nan: not allowed"),
    ],
)
def test_map_errors_are_one_line_exit_2_and_write_nothing(tmp_path, capsys, body, extra, fragment):
    out = tmp_path / "out"
    code = main(["map", str(bad_table(tmp_path, body)), "--out", str(out), *extra])
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("grasspixel map: error: "), captured.err
    assert fragment in lines[0]
    assert not out.exists()


def test_map_refuses_an_out_that_is_a_file(tmp_path, capsys):
    out = tmp_path / "taken"
    out.write_text("x")
    assert main(["map", str(example_path(EXAMPLE_LAB)), "--out", str(out)]) == 2
    assert "--out" in capsys.readouterr().err and out.read_text() == "x"


def test_compare_errors_for_viewpoints_and_lengths_that_differ(tmp_path, capsys):
    base = [
        LabSeries("room", 3.0, 0.0, [0.0, 7.5, 15.0], [[60, 1, 45], [52, -8, 40], [40, -20, 30]]),
        LabSeries("room", 1.0, 90.0, [0.0, 7.5, 15.0], [[61, 1, 45], [55, -5, 42], [45, -15, 33]]),
    ]
    write_lab_table(tmp_path / "real.csv", base)
    write_lab_table(tmp_path / "cg_missing.csv", base[:1])
    write_lab_table(
        tmp_path / "cg_lengths.csv", [base[0], LabSeries("room", 1.0, 90.0, [0.0, 8.0, 15.0], base[1].labs)]
    )
    out = tmp_path / "out"
    assert main(["compare", str(tmp_path / "cg_missing.csv"), str(tmp_path / "real.csv"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("grasspixel compare: error: the two files must have the same viewpoints")
    assert "cg_missing.csv lacks environment 'room', distance_m 1, angle_deg 90" in err
    assert main(["compare", str(tmp_path / "cg_lengths.csv"), str(tmp_path / "real.csv"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "the lengths differ (only in CG: 8; only in real: 7.5)" in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_example_prints_the_notice_and_writes_both_results(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["example", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.count("illustration values, not the paper's data") >= 2
    assert str(out.resolve()) in printed.replace("\n", "")
    mappings = json.loads((out / "map" / "mapping.json").read_text())["mappings"]
    assert {m["feasible"] for m in mappings} == {True, False}
    comparisons = json.loads((out / "compare" / "comparison.json").read_text())["comparisons"]
    assert len(comparisons) == len(mappings)
    assert all(math.isfinite(c["mean_delta_e"]) for c in comparisons)


@pytest.mark.skipif(not GRASSPIXEL.exists(), reason="console script not installed next to this Python")
def test_console_script_end_to_end(tmp_path):
    out = tmp_path / "out"
    done = subprocess.run(
        [str(GRASSPIXEL), "map", str(example_path(EXAMPLE_LAB)), "--out", str(out)],
        capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 0, done.stderr
    data = json.loads((out / "mapping.json").read_text())
    assert [m["feasible"] for m in data["mappings"]].count(True) >= 1
    assert np.isclose(data["mappings"][0]["levels_detail"][4]["reference_lab"][0], read_lab_table(example_path(EXAMPLE_LAB))[0].labs[-1][0])
    bad = tmp_path / "bad.csv"
    bad.write_text(HEADER + GOOD.replace("52,", "nan,"))
    failed = subprocess.run([str(GRASSPIXEL), "map", str(bad), "--out", str(out / "x")], capture_output=True, text=True, timeout=120)
    assert failed.returncode == 2
    assert failed.stderr.count("\n") == 1 and failed.stderr.startswith("grasspixel map: error: ")
    assert "Traceback" not in failed.stderr and not (out / "x").exists()
