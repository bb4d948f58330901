"""Same inputs, same numbers: across loads, processes and whatever was rendered before (issue 12).

Mitsuba's scene optimisation (mesh merging) ordered the shapes and the two booth lamps by memory
address, so a fresh load picked lamp 0 or lamp 1 for the same random number: 2 of 8 processes
rendered another image of the same scene and seed, and two identical sweeps differed by up to
0.5 dE00 (:func:`grasspixel.render.backend.load_scene_dict`). These tests would fail with it back.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from grasspixel.render.engine import Renderer


def _booth_scene(length_mm: float, distance_m: float = 2.0, angle_deg: float = 30.0):
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import GrassMaterials, Viewpoint, build_scene, environment_from_name

    return build_scene(GrassPixelDesign(), length_mm, Viewpoint(distance_m, angle_deg),
                       environment_from_name("iso3664"), GrassMaterials(model="thin"))


def _corner(scene) -> tuple[int, int, int, int]:
    x0, y0, _, _ = (int(v) for v in scene.pixel_window_px)
    return (x0, y0, x0 + 24, y0 + 16)


def test_loaded_scene_keeps_the_dictionary_order_of_shapes_and_lamps(mitsuba):
    """The order that decides which lamp a light sample picks is the scene dictionary's, every load."""
    from grasspixel.render.backend import load_scene_dict
    from grasspixel.render.engine import _split

    scene = _booth_scene(0.0)
    _, rest, _ = _split(scene.to_mitsuba(window_px=_corner(scene), spp=1, seed=0, max_depth=8))
    orders = set()
    for _ in range(6):
        loaded = load_scene_dict(rest)
        lamps = [e.get_shape().id() for e in loaded.emitters() if e.get_shape() is not None]
        assert lamps == ["booth_lamp_0", "booth_lamp_1"], lamps
        orders.add(tuple(s.id() for s in loaded.shapes()))
    assert len(orders) == 1, orders


def test_fresh_loads_of_the_booth_scene_give_one_image(mitsuba):
    """Eight fresh loads, 1 spp: with the merged scene 1 in 4 loads rendered another image."""
    scene = _booth_scene(0.0)
    window = _corner(scene)
    first = Renderer().render_window(scene, window, 1, 0, 8)
    for _ in range(7):
        assert np.array_equal(first, Renderer().render_window(scene, window, 1, 0, 8))


_FRESH_PROCESS = """
import sys, numpy as np
from grasspixel.pixel import GrassPixelDesign
from grasspixel.render.engine import Renderer
from grasspixel.scene import GrassMaterials, Viewpoint, build_scene, environment_from_name
scene = build_scene(GrassPixelDesign(), 15.0, Viewpoint(2.0, 30.0), environment_from_name("iso3664"),
                    GrassMaterials(model="thin"))
x0, y0, _, _ = (int(v) for v in scene.pixel_window_px)
np.save(sys.argv[1], Renderer().render_window(scene, (x0, y0, x0 + 24, y0 + 16), 2, 3, 8))
"""


def test_a_render_after_unrelated_renders_equals_a_fresh_process(mitsuba, tmp_path):
    from grasspixel.scene import build_chart_scene, environment_from_name, Viewpoint

    renderer = Renderer()
    # unrelated work first: another length and viewpoint, the chart, another seed, the same window size
    other = _booth_scene(7.5, 3.0, 90.0)
    renderer.render_window(other, _corner(other), 2, 9, 8)
    chart = build_chart_scene(viewpoint=Viewpoint(2.0, 30.0), environment=environment_from_name("iso3664"))
    cx0, cy0, _, _ = (int(v) for v in chart.chart_window_px)
    renderer.render_window(chart, (cx0, cy0, cx0 + 24, cy0 + 16), 2, 3, 8)
    scene = _booth_scene(15.0)
    renderer.render_window(scene, _corner(scene), 2, 4, 8)
    after = renderer.render_window(scene, _corner(scene), 2, 3, 8)
    path = tmp_path / "fresh.npy"
    subprocess.run([sys.executable, "-c", _FRESH_PROCESS, str(path)], check=True, capture_output=True)
    assert np.array_equal(after, np.load(path))


def _sweep(out) -> None:
    subprocess.run([sys.executable, "-m", "grasspixel", "sweep", "--lengths-mm", "0,15", "--spp", "1",
                    "--model", "thin", "--distance-m", "2", "--angle-deg", "30", "--max-depth", "8",
                    "--out", str(out), "--no-progress"], check=True, capture_output=True)


#: Dr.Jit adds a pixel's samples with parallel atomic adds: with 3 or more samples per pixel the
#: float32 sums may differ in their last bits between two runs (chart patch means measured 1e-10
#: apart). The issue's bound: the same numbers to 1e-6 dE00.
SUMMATION_ORDER_DE00 = 1e-6


def assert_same_tables(first, second) -> None:
    """Lab tables equal to SUMMATION_ORDER_DE00, chart tables to 1e-6 relative, same viewpoints."""
    from grasspixel.color import delta_e00
    from grasspixel.tables import read_chart_table, read_lab_table

    for name in ("lab.csv", "lab_real.csv"):
        if not (first / name).exists():
            continue
        a, b = read_lab_table(first / name, min_lengths=1), read_lab_table(second / name, min_lengths=1)
        assert [s.key for s in a] == [s.key for s in b]
        for x, y in zip(a, b):
            assert np.array_equal(x.lengths_mm, y.lengths_mm)
            assert float(np.max(delta_e00(x.labs, y.labs))) <= SUMMATION_ORDER_DE00, (name, x.key)
    for name in ("chart.csv", "chart_real.csv"):
        if not (first / name).exists():
            continue
        a, b = read_chart_table(first / name), read_chart_table(second / name)
        assert [c.key for c in a] == [c.key for c in b]
        for x, y in zip(a, b):
            np.testing.assert_allclose(x.rgb, y.rgb, rtol=1e-6, atol=1e-9)


def test_sweep_twice_in_two_processes_gives_the_same_tables(tmp_path):
    _sweep(tmp_path / "a")
    _sweep(tmp_path / "b")
    assert_same_tables(tmp_path / "a", tmp_path / "b")


@pytest.mark.slow
def test_quick_demo_twice_with_empty_caches_gives_the_same_results(tmp_path):
    def demo(name):
        out = tmp_path / name
        subprocess.run([sys.executable, "-m", "grasspixel", "demo", "--quick", "--out", str(out / "results"),
                        "--cache", str(out / "cache"), "--no-progress"], check=True, capture_output=True)
        return out / "results"

    first, second = demo("a"), demo("b")
    assert_same_tables(first, second)
    # the same lengths chosen for every level (they differed at 3 m)
    mappings = [json.loads((d / "mapping.json").read_text())["mappings"] for d in (first, second)]
    assert [[lv["lengths_mm"] for lv in m["levels_detail"]] for m in mappings[0]] == \
        [[lv["lengths_mm"] for lv in m["levels_detail"]] for m in mappings[1]]
    calibrations = [json.loads((d / "calibration.json").read_text())["calibrations"] for d in (first, second)]
    for a, b in zip(*calibrations):
        np.testing.assert_allclose(a["yellow"] + a["green"], b["yellow"] + b["green"], rtol=1e-6)
