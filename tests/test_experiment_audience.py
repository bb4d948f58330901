"""``[display]`` (issue 26, item 3): the seating area is checked at load, every seat is swept once
through the runner's sweep step with the camera at its eye height, and the run writes audience.csv,
shared_lut.csv and audience.json, shown in the report.

The chain runs with a replaced sweep step (``ExperimentChain(config, sweep=...)``): a smooth
synthetic Lab series per camera position instead of renders, so the test sees exactly which views
the chain sweeps, from which camera, and can recompute the tables from the series it handed out.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grasspixel.errors import ConfigError, DataFileError
from grasspixel.experiment.config import parse_experiment
from grasspixel.experiment.records import SweepOutcome
from grasspixel.mapping import audience_lut
from grasspixel.tables import (AUDIENCE_COLUMNS, AudienceRow, ChartMeasurement, LabSeries, LutTable,
                               read_audience_table, read_lut_table, write_audience_table, write_lut_table)


def _data(display=None, **viewpoints):
    data = {"environments": [{"preset": "iso3664"}, {"preset": "classroom"}],
            "viewpoints": {"distances_m": [3.0], "angles_deg": [60.0], **viewpoints},
            "lengths": {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 1.5}, "materials": {"model": "thin"},
            "quality": {"spp": 2}, "mapping": {"levels": 3, "tolerance": 2.5}}
    if display is not None:
        data["display"] = display
    return data


def _parse(display=None, **viewpoints):
    return parse_experiment(_data(display, **viewpoints), Path("/tmp"), validate_design=False)


# ------------------------------------------------------------------------------------------ loading


@settings(max_examples=30, deadline=None)
@given(distances=st.lists(st.sampled_from([0.5, 1.0, 2.0, 3.5, 10.0]), min_size=1, max_size=3, unique=True),
       angles=st.lists(st.sampled_from([-30.0, 0.0, 45.0, 90.0]), min_size=1, max_size=3, unique=True),
       heights=st.lists(st.sampled_from([0.5, 1.1, 1.7, 3.0]), min_size=1, max_size=2, unique=True))
def test_a_grid_of_seats_is_every_combination_in_order(distances, angles, heights):
    spec = _parse({"distances_m": distances, "angles_deg": angles, "eye_heights_m": heights}).display
    assert [(s.distance_m, s.angle_deg, s.height_m) for s in spec.seats] == [
        (d, a, h) for d in distances for a in angles for h in heights]
    assert spec.environments == ("iso3664", "classroom") and spec.bits == 8 and spec.tolerance == 2.5
    assert spec.step_mm is None


@settings(max_examples=30, deadline=None)
@given(bad=st.one_of(st.floats(-5.0, 0.499), st.floats(3.001, 50.0), st.just("tall"), st.just(True)))
def test_a_bad_eye_height_names_the_key_the_value_and_the_rule(bad):
    with pytest.raises(ConfigError) as error:
        _parse({"distances_m": [2.0], "angles_deg": [0], "eye_heights_m": [1.2, bad]})
    assert str(error.value) == (f"display.eye_heights_m[1]: {bad!r} is not allowed; expected a number >= 0.5 "
                                "and <= 3 (m)")
    with pytest.raises(ConfigError, match=r"^display\.seats\[0\]\[2\]: .* is not allowed"):
        _parse({"seats": [[2.0, 0.0, bad]]})


@pytest.mark.parametrize("display, viewpoints, message", [
    ({"seats": [[2.0, 0.0, 0.9]]}, {"pixel_top_height_m": 1.0},
     "display.seats[0][2]: 0.9 is not allowed; expected an eye height above the pixel's foundation top at 1 m "
     "([viewpoints] pixel_top_height_m): the viewer looks down on it"),
    ({"distances_m": [2.0], "angles_deg": [0]}, {"camera_height_m": 5.0},
     "display.eye_heights_m: missing, and its default, viewpoints.camera_height_m = 5, is not allowed; expected a "
     "number >= 0.5 and <= 3 (m)"),
    ({"seats": [[2.0, 0.0, 1.2]], "distances_m": [2.0]}, {},
     "display.distances_m: not allowed together with display.seats; give the grid (distances_m, angles_deg, "
     "eye_heights_m) or the list of seats"),
    ({"angles_deg": [0]}, {}, "display.distances_m: missing; give the seats' distances (a grid) or display.seats"),
    ({"seats": [[2.0, 0.0]]}, {}, "display.seats[0]: [2.0, 0.0] is not allowed; expected [distance_m, angle_deg, "
     "eye_height_m]"),
    ({"seats": [[2.0, 0.0, 1.2], [2, 0, 1.2]]}, {},
     "display.seats: [2.0, 0.0, 1.2] is not allowed; expected each seat once"),
    ({"seats": [[0.0, 0.0, 1.2]]}, {}, "display.seats[0][0]: 0.0 is not allowed; expected a number > 0 and <= 100 (m)"),
    ({"seats": [[2.0, 0.0, 1.2]], "environments": ["park"]}, {},
     "display.environments: 'park' is not allowed; expected a name of [[environments]]: iso3664, classroom"),
    ({"seats": [[2.0, 0.0, 1.2]], "bits": 11}, {},
     "display.bits: 11 is not allowed; expected a whole number from 1 to 10 (2 to 1024 levels)"),
    ({"seats": [[2.0, 0.0, 1.2]], "step_mm": -0.1}, {}, "display.step_mm: -0.1 is not allowed; expected a number > 0 (mm)"),
    ({"seats": [[2.0, 0.0, 1.2]], "step_mm": 20}, {},
     "display.step_mm: 20 is longer than the measured range (15 mm); expected a step that gives the actuator at "
     "least two positions"),
    ({"seats": [[2.0, 0.0, 1.2]], "tolerance": 0}, {}, "display.tolerance: 0 is not allowed; expected a number > 0"),
    ({"seats": [[2.0, 0.0, 1.2]], "rows": 3}, {},
     "display.rows: unknown key; allowed keys in [display]: distances_m, angles_deg, eye_heights_m, seats, "
     "environments, bits, tolerance, step_mm"),
])
def test_bad_display_sections_are_one_line_naming_the_key(display, viewpoints, message):
    with pytest.raises(ConfigError) as error:
        _parse(display, **viewpoints)
    assert str(error.value) == message


def test_an_explicit_list_of_seats_keeps_its_order_and_settings():
    spec = _parse({"seats": [[3.0, 60.0, 1.2], [1.0, -30.0, 0.6]], "environments": ["classroom"], "bits": 6,
                   "tolerance": 1.5, "step_mm": 0.25}).display
    assert [(s.distance_m, s.angle_deg, s.height_m) for s in spec.seats] == [(3.0, 60.0, 1.2), (1.0, -30.0, 0.6)]
    assert (spec.environments, spec.bits, spec.tolerance, spec.step_mm) == (("classroom",), 6, 1.5, 0.25)
    assert _parse().display is None


# ------------------------------------------------------------------------------------------ the run


def synthetic_labs(lengths_mm, distance_m, angle_deg, height_m):
    """A grass-like Lab curve whose shape and ends depend smoothly on the camera position."""
    s = (np.asarray(lengths_mm) / 15.0) ** (1.0 + 0.3 * height_m + 0.05 * distance_m)
    g0 = np.array([62.0 + distance_m, 3.0, 50.0 - 2.0 * math.cos(math.radians(angle_deg))])
    g_end = np.array([46.0, -19.0 - height_m, 34.0])
    return g0 + s[:, None] * (g_end - g0)


class FakeSweep:
    """The sweep step's signature; records each view and the camera height of its evaluator."""

    def __init__(self):
        self.calls = []

    def __call__(self, state, view, evaluator, calibration):
        height = evaluator.simulator.viewpoint.height_m
        self.calls.append((view.key, view.height_m, height))
        lengths = np.asarray(state.lengths_mm, float)
        series = LabSeries(*view.key, lengths, synthetic_labs(lengths, view.distance_m, view.angle_deg, height))
        chart = evaluator.target.chart
        return SweepOutcome(view, series, ChartMeasurement(*view.key, tuple(chart.patch_ids), chart.rgb),
                            np.zeros(len(chart.patch_ids)), {}, [])


@pytest.fixture(scope="module")
def audience_run(tmp_path_factory):
    from grasspixel.experiment.runner import ExperimentChain

    root = tmp_path_factory.mktemp("audience")
    display = {"seats": [[3.0, 60.0, 1.7], [3.0, 60.0, 1.2], [2.0, 30.0, 1.0]], "environments": ["iso3664"],
               "bits": 5}
    data = _data(display)
    data["environments"] = [{"preset": "iso3664"}]
    config = parse_experiment(data, root, validate_design=False)
    sweep = FakeSweep()
    ExperimentChain(config, sweep=sweep).run(out_dir=root / "out", cache_dir=root / "cache", progress=False)
    return config, sweep, root / "out"


def test_each_seat_is_swept_once_with_the_camera_at_its_eyes(audience_run):
    _, sweep, _ = audience_run
    # the viewpoint (the run's camera height), then only the two seats that are no viewpoint
    assert sweep.calls == [(("iso3664", 3.0, 60.0), 1.7, 1.7), (("iso3664", 3.0, 60.0), 1.2, 1.2),
                           (("iso3664", 2.0, 30.0), 1.0, 1.0)]


def test_the_tables_are_those_of_the_seats_series(audience_run):
    config, _, out = audience_run
    lengths = np.asarray(config.lengths_mm)
    seats = [(3.0, 60.0, 1.7), (3.0, 60.0, 1.2), (2.0, 30.0, 1.0)]
    expected = audience_lut(lengths, [synthetic_labs(lengths, *seat) for seat in seats], bits=5, tolerance=2.5)
    rows = read_audience_table(out / "audience.csv")
    assert [r.key for r in rows] == [("iso3664", *seat) for seat in seats]
    for row, fit in zip(rows, expected.seats):
        assert (row.own_r_squared, row.own_max_delta_e) == (fit.own.r_squared, fit.own.max_delta_e)
        assert (row.shared_r_squared, row.shared_max_delta_e) == (fit.shared_r_squared, fit.shared_max_delta_e)
    (shared,) = read_lut_table(out / "shared_lut.csv")
    assert shared.shared and shared.environment == "iso3664" and shared.bits == 5
    assert np.array_equal(shared.lengths_mm, expected.lengths_mm)
    assert np.array_equal(shared.delta_e_to_target, expected.worst_delta_e)
    document = json.loads((out / "audience.json").read_text())
    (entry,) = document["environments"]
    assert entry["problem"] is None and entry["shared"]["max_delta_e"] == expected.max_delta_e
    assert [s["sweep_of"] for s in entry["seats"]] == [
        {"environment": "iso3664", "distance_m": 3.0, "angle_deg": 60.0}, None, None]
    assert all(s["materials_of"]["distance_m"] == 3.0 for s in entry["seats"])  # the only viewpoint


def test_the_report_shows_the_seat_map_and_the_table(audience_run):
    _, _, out = audience_run
    page = (out / "report.html").read_text()
    assert '<h2 id="audience">One setting for an audience</h2>' in page and 'href="#audience"' in page
    assert (out / "figures" / "seat_map_iso3664.png").is_file() and page.count("<td>1.2</td>") == 1


def test_without_display_nothing_of_it_is_written(tmp_path):
    from grasspixel.experiment.runner import ExperimentChain

    data = _data()
    data["environments"] = [{"preset": "iso3664"}]
    config = parse_experiment(data, tmp_path, validate_design=False)
    ExperimentChain(config, sweep=FakeSweep()).run(out_dir=tmp_path / "out", cache_dir=tmp_path / "cache",
                                                   progress=False)
    names = {p.name for p in (tmp_path / "out").iterdir()} | {p.name for p in (tmp_path / "out" / "figures").iterdir()}
    assert not {n for n in names if "audience" in n or "shared" in n or "seat" in n}
    assert 'id="audience"' not in (tmp_path / "out" / "report.html").read_text()


def test_the_plan_counts_one_sweep_per_new_seat(tmp_path):
    from grasspixel.experiment.plan import make_plan
    from grasspixel.experiment.progress import SilentProgress
    from grasspixel.experiment.runner import ExperimentChain

    def renders(display, name):
        state = ExperimentChain(_parse(display)).prepare(tmp_path / name, tmp_path / "cache", SilentProgress())
        return make_plan(state, calibrate=False).renders

    plain = renders(None, "plain")
    one = renders({"seats": [[3.0, 60.0, 1.7], [3.0, 60.0, 1.2]]}, "one")  # one new seat per environment
    two = renders({"seats": [[3.0, 60.0, 1.7], [3.0, 60.0, 1.2], [3.0, 60.0, 1.0]]}, "two")
    assert one > plain
    assert two - one == one - plain  # a sweep per new seat, the same at the same distance; 1.7 m is a viewpoint


# ------------------------------------------------------------------------------------------ tables


ROW = st.builds(AudienceRow, st.sampled_from(["iso3664", "my room"]), st.floats(0.01, 100.0),
                st.floats(-360.0, 360.0), st.floats(0.5, 3.0), st.floats(-10.0, 1.0), st.floats(0.0, 50.0),
                st.floats(-10.0, 1.0), st.floats(0.0, 50.0))


@settings(max_examples=40, deadline=None)
@given(rows=st.lists(ROW, min_size=1, max_size=5, unique_by=lambda r: r.key))
def test_audience_table_round_trips_exactly(tmp_path_factory, rows):
    path = tmp_path_factory.mktemp("table") / "audience.csv"
    write_audience_table(path, rows)
    assert read_audience_table(path) == rows


def test_audience_table_cells_are_checked(tmp_path):
    path = tmp_path / "audience.csv"
    path.write_text(",".join(AUDIENCE_COLUMNS) + "\nroom,3.0,0.0,7.0,0.99,0.5,0.98,0.7\n")
    with pytest.raises(DataFileError, match=r"row 2, column eye_height_m: 7.0 is out of range; expected a number "
                                            r">= 0.5 and <= 3 \(m\)"):
        read_audience_table(path)


def test_a_shared_table_round_trips_beside_viewpoint_tables(tmp_path):
    labs = [[60.0, 0, 40], [40, -20, 30]]
    tables = [LutTable("room", 3, 0, [0.0, 15.0], labs, labs, [0.0, 0.0], [0.0, 25.1]),
              LutTable("room", float("nan"), np.nan, [0.0, 14.0], labs, labs, [0.0, 0.5], [0.0, 24.0])]
    assert [t.shared for t in tables] == [False, True]
    write_lut_table(tmp_path / "lut.csv", tables)
    assert "room,nan,nan,1,14.0," in (tmp_path / "lut.csv").read_text()
    assert read_lut_table(tmp_path / "lut.csv") == tables
