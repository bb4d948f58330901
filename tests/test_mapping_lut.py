"""The N-bit linear control table (issue 26): against an independent computation, against the 5-level
mapping, its tables, its command and the worked example of docs/display.md.

Independent means: the targets come from a brute-force dense search along the segment with
colour-science's CIEDE2000 (not the mapping's root finder), the lengths from inverting the
synthetic curve by hand on the segment, and off it from a brute-force search over the true curve
(not a search over the interpolant).
"""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import colour
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import grasspixel
from grasspixel.cli import main
from grasspixel.commands.example import EXAMPLE_LAB, example_path
from grasspixel.errors import InputError, NotMonotoneError
from grasspixel.mapping import color_scale_mapping, linear_control_lut
from grasspixel.tables import LUT_COLUMNS, LutTable, lut_table_text, read_lab_table, read_lut_table, write_lut_table

from helpers import LENGTHS_21

G0 = np.array([62.8, 2.8, 50.9])  # yellow grass (the example's 0 mm colour, rounded)
G_END = np.array([46.5, -19.4, 34.0])  # green grass at 15 mm
LENGTHS = np.array(LENGTHS_21)
DISPLAY_DOC = Path(__file__).resolve().parents[1] / "docs" / "display.md"


def dense_targets(g0, g_end, levels, samples=400_001):
    """t_g of each level by a dense search: the first t on the segment where dE00 from G0 reaches
    g / (levels - 1) of the ends' (colour-science's CIEDE2000, not grasspixel's root finder)."""
    t = np.linspace(0.0, 1.0, samples)
    profile = colour.delta_E(np.broadcast_to(g0, (samples, 3)), g0 + t[:, None] * (g_end - g0), method="CIE 2000")
    assert np.all(np.diff(profile) >= 0)  # these segments do not cross the neutral axis
    wanted = profile[-1] * np.arange(levels) / (levels - 1)
    return t[np.minimum(np.searchsorted(profile, wanted), samples - 1)], t[1] - t[0]


def on_segment(s):
    """Lab of a curve on the segment G0 -> G_END at fractions ``s``."""
    return G0 + np.asarray(s, dtype=float)[:, None] * (G_END - G0)


# Synthetic curves on the segment: s(L) and its inverse, the true length of a fraction t.
CURVES = {
    "linear": (lambda x: x / 15.0, lambda t: 15.0 * t),
    "convex": (lambda x: (x / 15.0) ** 2, lambda t: 15.0 * np.sqrt(t)),
    "plateaued": (lambda x: np.clip((x - 4.5) / 7.5, 0.0, 1.0), lambda t: 4.5 + 7.5 * t),
}


def measured_interval(true_length):
    """The measured lengths either side of ``true_length`` (PCHIP stays between two measurements)."""
    i = int(np.clip(np.searchsorted(LENGTHS, true_length) - 1, 0, LENGTHS.size - 2))
    return LENGTHS[i], LENGTHS[i + 1]


@pytest.mark.parametrize("name", sorted(CURVES))
def test_lengths_agree_with_an_independent_computation(name):
    s, inverse = CURVES[name]
    lut = linear_control_lut(LENGTHS, on_segment(s(LENGTHS)), bits=8)
    t, dt = dense_targets(G0, G_END, 256)
    true = inverse(t)
    assert lut.lengths_mm[0] == 0.0 and lut.lengths_mm[-1] == 15.0
    assert lut.unreachable_levels == () and np.all(np.diff(lut.lengths_mm) >= 0)
    # On the segment every target is on the curve: the grid's colour step bounds the error.
    assert lut.max_delta_e <= lut.resolution_de00
    slack = lut.resolution_mm + 15.0 * dt * 2  # the grid, and the dense search's step in t (dL/dt <= 15 where exact)
    for g in range(1, 255):
        if name == "linear" or (name == "plateaued" and 5.25 <= true[g] <= 11.25):
            # PCHIP is exact on straight data (and inside a straight run between two plateaus).
            assert abs(lut.lengths_mm[g] - true[g]) <= slack, g
        else:
            low, high = measured_interval(true[g])
            assert low - slack <= lut.lengths_mm[g] <= high + slack, (g, true[g], lut.lengths_mm[g])
    if name == "plateaued":
        assert lut.lengths_mm[1] > 4.5 and lut.lengths_mm[254] < 12.0  # no level on the plateaus
    # dE00 from G0 grows linearly with the level: the targets' own profile
    assert lut.r_squared > 0.9999
    # the steps a viewer tells apart, counted along the true targets (a level hits its target)
    chain = [0]
    for g in range(1, 256):
        if colour.delta_E(on_segment([t[g]])[0], on_segment([t[chain[-1]]])[0], method="CIE 2000") > 3.0:
            chain.append(g)
    # (the predicted colours are within the grid's step of the targets: a level of the chain may move by one)
    assert lut.distinguishable_steps == len(chain)
    assert np.abs(np.array(lut.distinguishable_levels) - chain).max() <= 1


def l_path(x):
    """Off the segment: first a* and half of L* (0 ... 7.5 mm), then b* and the other half of L*.
    Each channel is straight or constant on either side of 7.5 mm, so PCHIP is exact everywhere
    but in the two intervals at the corner."""
    x = np.asarray(x, dtype=float)
    corner = np.array([0.5 * (G0[0] + G_END[0]), G_END[1], G0[2]])
    u, v = np.clip(x / 7.5, 0, 1), np.clip((x - 7.5) / 7.5, 0, 1)
    return G0 + u[:, None] * (corner - G0) + v[:, None] * (G_END - corner)


def test_off_the_segment_each_level_is_as_close_as_a_brute_force_search_finds():
    lut = linear_control_lut(LENGTHS, l_path(LENGTHS), bits=8)
    dense = np.linspace(0.0, 15.0, 7501)
    colours = l_path(dense)
    nearest = np.array([colour.delta_E(colours, target, method="CIE 2000") for target in lut.target_labs])
    dense_step = colour.delta_E(colours[1:], colours[:-1], method="CIE 2000").max()
    best, where = nearest.min(axis=1), dense[nearest.argmin(axis=1)]
    exact = (np.abs(where - 7.5) > 0.75) & (np.abs(lut.lengths_mm - 7.5) > 0.75)  # off the corner's intervals
    assert exact.sum() >= 250 and lut.unreachable_levels == ()
    # the table can neither beat the true nearest colour nor miss it by more than its grid's step
    assert np.all(lut.delta_e_target[exact] >= best[exact] - dense_step)
    assert np.all(lut.delta_e_target[exact] <= best[exact] + lut.resolution_de00)
    assert lut.max_delta_e > 3.0 and lut.r_squared < 0.999  # the corner is far from the segment


def test_the_five_level_mapping_reappears_at_levels_0_64_128_192_255():
    five_level = {0: 0, 1: 64, 2: 128, 3: 192, 4: 255}
    for series in read_lab_table(example_path(EXAMPLE_LAB))[:2]:  # the two viewpoints that show 5 levels
        mapping = color_scale_mapping(series.lengths_mm, series.labs, levels=5)
        lut = linear_control_lut(series.lengths_mm, series.labs, bits=8)
        assert mapping.feasible
        for n, level in five_level.items():
            # the interpolation's resolution: the measured grid, 0.75 mm
            assert abs(lut.lengths_mm[level] - mapping.best_lengths[n]) <= 0.75 + 1e-12, (series.key, n)
            # the interpolant holds every measured length, so the table is at least as close as the
            # mapping's best, up to the 0.1 to 0.3 % the level's target lies beyond the reference (a
            # triangle inequality: dE00 is not a metric, but it behaves as one over such distances)
            shift = colour.delta_E(lut.target_labs[level], mapping.references[n], method="CIE 2000")
            closeness = colour.delta_E(lut.predicted_labs[level], mapping.references[n], method="CIE 2000")
            assert closeness <= mapping.best_delta_e[n] + shift + 1e-9, (series.key, n)


@pytest.mark.parametrize("name", [EXAMPLE_LAB, "example_lab_cg.csv"])
def test_the_shipped_tables_give_monotone_linear_tables(name):
    """Realistic, noisy series: the plateau's noise makes some levels' own best lengths go back
    (the 2 m viewpoint of example_lab.csv), and the table stays monotone all the same."""
    for series in read_lab_table(example_path(name)):
        lut = linear_control_lut(series.lengths_mm, series.labs, bits=8)
        assert np.all(np.diff(lut.lengths_mm) >= 0), series.key
        assert lut.lengths_mm[0] == series.lengths_mm[0] and lut.lengths_mm[-1] == series.lengths_mm[-1]
        assert 0 < lut.max_reversal_de00 <= 1.0  # noise of 0.25 per Lab coordinate, a few times over
        assert lut.r_squared > 0.99 and lut.max_delta_e < lut.tolerance
        if name == EXAMPLE_LAB and series.distance_m == 2.0:
            assert lut.unreachable_levels and 0 < lut.max_monotone_excess_de00 < 0.1
            assert all(lut.delta_e_target[g] > 0 for g in lut.unreachable_levels)


def test_ends_sorting_and_the_actuators_step():
    shuffled = np.random.default_rng(3).permutation(21)
    s, _ = CURVES["convex"]
    labs = on_segment(s(LENGTHS))
    lut = linear_control_lut(LENGTHS[shuffled], labs[shuffled], bits=6, step_mm=0.4)
    steps = lut.lengths_mm / 0.4
    assert np.allclose(steps, np.round(steps), atol=1e-9)  # every length is an actuator position
    assert lut.lengths_mm[0] == 0.0 and lut.lengths_mm[-1] == pytest.approx(14.8)  # 15 is not a position
    assert lut.resolution_mm == pytest.approx(0.4)
    assert np.array_equal(lut.measured_lengths_mm, LENGTHS)
    assert lut.delta_e_target[-1] > 0 and lut.max_delta_e <= lut.resolution_de00  # the step's own cost
    two = linear_control_lut(LENGTHS, labs, bits=1)
    assert two.lengths_mm.tolist() == [0.0, 15.0] and two.r_squared == 1.0


def test_a_series_that_turns_back_is_refused_in_one_line():
    s = np.concatenate([np.linspace(0, 1, 15), np.linspace(0.7, 1, 6)])  # back 30 % of ~23 dE00 at 11.25 mm
    with pytest.raises(NotMonotoneError) as info:
        linear_control_lut(LENGTHS, on_segment(s), bits=8)
    message = str(info.value)
    assert "\n" not in message and "not monotone enough" in message and "at 10.5 mm" in message
    assert "at 11.25 mm" in message and "tolerance 3" in message
    assert isinstance(info.value, InputError)
    # The same turn back, smaller than the tolerance, is noise: accepted, its cost listed.
    gentle = np.concatenate([np.linspace(0, 1, 15), np.linspace(0.95, 1, 6)])
    lut = linear_control_lut(LENGTHS, on_segment(gentle), bits=8)
    assert 0 < lut.max_reversal_de00 <= 3.0 and np.all(np.diff(lut.lengths_mm) >= 0)
    with pytest.raises(NotMonotoneError, match="same colour"):
        linear_control_lut([0, 5, 10], [G0, G_END, G0], bits=8, tolerance=30)


@pytest.mark.parametrize("kwargs, match", [
    ({"bits": 0}, "bits: 0 is not allowed"), ({"bits": 11}, "bits: 11 is not allowed"),
    ({"bits": True}, "bits: True"), ({"step_mm": 0.0}, "step_mm: 0.0 is not allowed"),
    ({"step_mm": -1}, "step_mm: -1"), ({"step_mm": 16.0}, "longer than the measured range"),
    ({"step_mm": 1e-4}, "positions over 15 mm"), ({"tolerance": 0}, "tolerance"),
])
def test_bad_arguments_name_themselves(kwargs, match):
    with pytest.raises(InputError, match=match):
        linear_control_lut(LENGTHS, on_segment(LENGTHS / 15), **kwargs)


# ------------------------------------------------------------------------------------------------
# Properties

@st.composite
def monotone_segment_series(draw):
    """A random colour path along a random segment (not through the neutral axis) that never turns
    back: non-negative increments of s, some zero (plateaus)."""
    g0 = np.array([draw(st.floats(50, 70)), draw(st.floats(-5, 10)), draw(st.floats(35, 60))])
    g_end = np.array([draw(st.floats(30, 50)), draw(st.floats(-35, -15)), draw(st.floats(20, 35))])
    count = draw(st.integers(3, 12))
    steps = np.array(draw(st.lists(st.sampled_from([0.0, 0.2, 0.5, 1.0, 3.0]), min_size=count - 1,
                                   max_size=count - 1)))
    steps[-1] = max(steps[-1], 0.5)
    s = np.concatenate([[0.0], np.cumsum(steps)]) / np.sum(steps)
    lengths = np.linspace(0, 15, count)
    return lengths, g0 + s[:, None] * (g_end - g0)


@settings(max_examples=25, deadline=None)
@given(monotone_segment_series(), st.integers(2, 6))
def test_monotone_series_give_monotone_tables_that_hit_every_target(data, bits):
    lengths, labs = data
    lut = linear_control_lut(lengths, labs, bits=bits)
    assert np.all(np.diff(lut.lengths_mm) >= 0)
    assert lut.lengths_mm[0] == lengths[0] and lut.lengths_mm[-1] == lengths[-1]
    assert lut.unreachable_levels == () and lut.max_reversal_de00 <= 1e-9
    assert lut.max_delta_e <= lut.resolution_de00


@settings(max_examples=20, deadline=None)
@given(st.integers(2, 5), st.data())
def test_any_accepted_series_gives_a_monotone_table(bits, data):
    lengths = np.linspace(0, 15, data.draw(st.integers(3, 10)))
    noise = np.array(data.draw(st.lists(st.floats(-1.5, 1.5), min_size=3 * lengths.size, max_size=3 * lengths.size)))
    labs = on_segment(lengths / 15) + noise.reshape(-1, 3)
    try:
        lut = linear_control_lut(lengths, labs, bits=bits)
    except NotMonotoneError:
        return
    assert np.all(np.diff(lut.lengths_mm) >= 0)
    own = [colour.delta_E(lut.predicted_labs[g], lut.target_labs[g], method="CIE 2000") for g in range(lut.levels)]
    assert np.allclose(own, lut.delta_e_target, atol=1e-9)
    assert set(lut.unreachable_levels) <= set(range(1, lut.levels - 1))


names = st.text(st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")), min_size=1, max_size=12).filter(
    lambda x: x.strip())


@st.composite
def lut_tables(draw):
    levels = 2 ** draw(st.integers(1, 4))

    def column(low, high, shape):
        values = draw(st.lists(st.floats(low, high), min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))
        return np.array(values).reshape(shape)

    def labs():
        return np.hstack([column(0, 120, (levels, 1)), column(-200, 200, (levels, 2))])

    return LutTable(draw(names), draw(st.floats(0.01, 100)), draw(st.floats(-360, 360)),
                    np.sort(column(0, 15, (levels,))), labs(), labs(), column(0, 50, (levels,)),
                    column(0, 50, (levels,)))


@settings(max_examples=40, deadline=None)
@given(st.lists(lut_tables(), min_size=1, max_size=3, unique_by=lambda t: t.key))
def test_lut_csv_round_trip_is_exact(tmp_path_factory, tables):
    path = tmp_path_factory.mktemp("lut") / "lut.csv"
    write_lut_table(path, tables)
    assert read_lut_table(path) == tables
    assert path.read_text(encoding="utf-8").splitlines()[0] == ",".join(LUT_COLUMNS)


def test_lut_csv_reader_names_the_row_and_column(tmp_path):
    table = LutTable("room", 3, 0, [0.0, 7.0, 9.0, 15.0], [[60, 0, 40]] * 4, [[60, 0, 40]] * 4, [0.0] * 4, [0.0] * 4)
    text = lut_table_text([table])
    path = tmp_path / "lut.csv"
    path.write_text(text.replace("\nroom,3.0,0.0,2,", "\nroom,3.0,0.0,1,"), encoding="utf-8")
    with pytest.raises(Exception, match=r"row 4, column level: duplicate of row 3"):
        read_lut_table(path)
    path.write_text("\n".join(text.splitlines()[:-1]) + "\n", encoding="utf-8")
    with pytest.raises(Exception, match=r"has 3 level\(s\); expected every level"):
        read_lut_table(path)


# ------------------------------------------------------------------------------------------------
# The command

def test_lut_command_writes_both_files(tmp_path, capsys):
    out = tmp_path / "out"
    lab = example_path(EXAMPLE_LAB)
    assert main(["lut", str(lab), "--bits", "6", "--distance-m", "3", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("example-illustration, 3 m, 0 deg: 64 levels") and len(printed) == 3
    [series] = [s for s in read_lab_table(lab) if s.distance_m == 3.0]
    lut = linear_control_lut(series.lengths_mm, series.labs, bits=6)
    [table] = read_lut_table(out / "lut.csv")
    assert table == LutTable.from_lut(*series.key, lut) and table.bits == 6
    document = json.loads((out / "lut.json").read_text())
    [entry] = document["luts"]
    assert entry["distance_m"] == 3.0 and entry["bits"] == 6 and entry["r_squared"] == lut.r_squared
    assert entry["distinguishable_steps"] == lut.distinguishable_steps and document["lab_table"] == str(lab)


def test_viewpoint_options_pick_and_the_step_and_tolerance_reach_the_table(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["lut", str(example_path(EXAMPLE_LAB)), "--bits", "4", "--environment", " example-illustration ",
            "--angle-deg", "90", "--step-mm", "0.5", "--tolerance-de00", "1.5", "--out", str(out)]
    assert main(argv) == 0
    assert "example-illustration, 1 m, 90 deg: 16 levels" in capsys.readouterr().out
    [table] = read_lut_table(out / "lut.csv")
    assert table.key == ("example-illustration", 1.0, 90.0)
    assert np.allclose(table.lengths_mm / 0.5, np.round(table.lengths_mm / 0.5), atol=1e-12)
    [entry] = json.loads((out / "lut.json").read_text())["luts"]
    assert entry["step_mm"] == 0.5 and entry["tolerance"] == 1.5 and entry["levels"] == 16


def _bad_table(tmp_path):
    s = np.concatenate([np.linspace(0, 1, 15), np.linspace(0.7, 1, 6)])
    labs = on_segment(s)
    path = tmp_path / "back.csv"
    path.write_text("environment,distance_m,angle_deg,length_mm,L,a,b\n" + "".join(
        f"room,3,0,{x},{lab[0]},{lab[1]},{lab[2]}\n" for x, lab in zip(LENGTHS, labs)), encoding="utf-8")
    return path


@pytest.mark.parametrize("argv, match", [
    (["BAD"], "room, 3 m, 0 deg: labs: not monotone enough"),
    (["GOOD", "--bits", "0"], "--bits: 0 is not allowed"),
    (["GOOD", "--bits", "11"], "--bits: 11 is not allowed"),
    (["GOOD", "--step-mm", "0"], "--step-mm 0: not allowed"),
    (["GOOD", "--step-mm", "-0.1"], "--step-mm -0.1: not allowed"),
    (["MISSING"], "missing.csv: no such file"),
    (["GOOD", "--angle-deg", "45"], "--angle-deg 45: no such viewpoint"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, argv, match):
    files = {"BAD": str(_bad_table(tmp_path)), "GOOD": str(example_path(EXAMPLE_LAB)),
             "MISSING": str(tmp_path / "missing.csv")}
    out = tmp_path / "out"
    assert main(["lut", files[argv[0]], *argv[1:], "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("grasspixel lut: error: ") and match in err
    assert not out.exists()


def test_the_command_module_imports_no_heavy_module():
    code = ("import sys, grasspixel.commands.lut; "
            "print([m for m in ('numpy', 'scipy', 'colour', 'matplotlib') if m in sys.modules])")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "[]"


def test_root_and_stage_export_the_function():
    assert grasspixel.linear_control_lut is linear_control_lut
    assert grasspixel.LinearControlLut.__name__ == "LinearControlLut"


def test_worked_example_of_docs_display_md(tmp_path, capsys, monkeypatch):
    """Every ``$ grasspixel lut`` command of the worked example prints what the page shows."""
    text = DISPLAY_DOC.read_text(encoding="utf-8")
    block = re.search(r"## Worked example.*?```console\n(.*?)```", text, re.S).group(1)
    commands = re.split(r"^\$ ", block, flags=re.M)[1:]
    assert len(commands) >= 2
    monkeypatch.chdir(tmp_path)
    for command in commands:
        line, *shown = command.rstrip("\n").split("\n")
        argv = shlex.split(line)
        assert argv[:2] == ["grasspixel", "lut"] and argv[2] == "src/grasspixel/data/example_lab.csv"
        argv[2] = str(example_path(EXAMPLE_LAB))  # the shipped table, wherever the package is
        assert main(argv[1:]) == 0
        assert capsys.readouterr().out.splitlines() == shown, line
    assert (tmp_path / "lut-out" / "lut.csv").exists()
