"""A display of M x N grass pixels (issue 26, item 2): its pixels show what the control table predicts,
its meshes are instanced in the engines, its images and tables are checked, its command refuses bad
input in one line before any render.

The physics test renders a 2 x 2 display in the uniform sky (light that is the same everywhere, so a
pixel away from the centre is lit as the centre pixel is) from 3 m, where a pixel 55 mm off the
centre is seen 0.4 deg steeper or shallower than the centre (at 1 m it is 1.5 deg, and the near pixels
differ from the centre's colour by 1.6 to 3.1 dE00: measured while writing this test), with the thin
grass model and a 105 mm lens on a 618 x 409 px frame (the same view, magnified, at a twentieth of the
pixels): the crops are about 22 x 22 px.
"""

from __future__ import annotations

import math
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grasspixel.cli import main
from grasspixel.errors import DataFileError, InputError

DISPLAY_DOC = Path(__file__).resolve().parents[1] / "docs" / "display.md"
LENGTHS_MM = [0.0, 15.0]  # a 1-bit table whose two levels are measured lengths (no interpolation)
CHECKER = [[0, 1], [1, 0]]


def _camera():
    from grasspixel.scene import Camera

    return Camera(focal_length_mm=105.0, width_px=618, height_px=409)


def _measurement(seed: int = 0, camera=None):
    from grasspixel.measure.measurement import MeasurementSettings, ViewpointMeasurement
    from grasspixel.scene import GrassMaterials, Viewpoint

    settings = MeasurementSettings(spp=16, seed=seed, estimator="tiff")
    return ViewpointMeasurement("uniform", Viewpoint(3.0, 0.0), settings, materials=GrassMaterials(model="thin"),
                                camera=camera or _camera())


@pytest.fixture(scope="module")
def rendered(mitsuba):
    """A 1-bit table from single-pixel measurements at 0 and 15 mm, and the 2 x 2 display rendered with it."""
    from grasspixel.display import DisplaySpec, GrayImage, render_display
    from grasspixel.tables import LutTable

    measurement = _measurement()
    singles = [measurement.measure_length(length) for length in LENGTHS_MM]
    labs = np.array([s.lab for s in singles])
    lut = LutTable("uniform", 3.0, 0.0, LENGTHS_MM, labs, labs, [0.0, 0.0], [0.0, 1.0])
    image = GrayImage(Path("checker.png"), np.array(CHECKER), 1)
    frame = render_display([image], lut, DisplaySpec((1, 1), (2, 2)), measurement)[0]
    return singles, lut, frame, measurement


def test_every_pixel_shows_the_tables_prediction_within_the_measured_noise(rendered):
    from grasspixel.color import delta_e00

    singles, lut, frame, _ = rendered
    assert frame.levels.tolist() == CHECKER
    assert frame.length_mm.tolist() == [[0.0, 15.0], [15.0, 0.0]]
    single_noise = np.array([s.noise["window"] for s in singles])[frame.levels]
    # two independent measurements (the chart correction is common): their expected dE00 is
    # hypot(noise, noise); a chi-like dE00 exceeds 3 times its mean with a probability below 1e-3
    tolerance = 3.0 * np.hypot(frame.noise_de00, single_noise)
    error = delta_e00(frame.measured_lab, frame.predicted_lab)
    assert np.all(np.isfinite(tolerance)) and np.all(tolerance < 2.0), tolerance
    assert np.all(error < tolerance), (error, tolerance)
    # and the check can fail: each pixel is far from the other level's prediction
    other = delta_e00(frame.measured_lab, lut.predicted_labs[1 - frame.levels])
    assert np.all(other > 3 * tolerance), (other, tolerance)
    # the target of a level is the table's; dE00 to it is written for every pixel
    assert np.allclose(frame.delta_e00, delta_e00(frame.measured_lab, frame.target_lab))


def test_each_pixel_is_measured_in_the_crop_a_single_pixel_would_have(rendered):
    singles, _, frame, _ = rendered
    x0, y0, x1, y1 = frame.window_px
    for (cx0, cy0, cx1, cy1) in frame.pixel_windows_px:
        assert x0 <= cx0 < cx1 <= x1 and y0 <= cy0 < cy1 <= y1
        assert cx1 - cx0 == cy1 - cy0  # the measurement's centred square
    side = singles[0].window_px[2] - singles[0].window_px[0]
    assert all(abs((w[2] - w[0]) - side) <= 2 for w in frame.pixel_windows_px)
    # pixels further from the camera (row 0) lie higher in the picture; column 0 on the left
    (a, b), (c, d) = np.array(frame.pixel_windows_px).reshape(2, 2, 4)
    assert a[1] < c[1] and a[0] < b[0]


def test_a_frames_files_say_what_was_rendered(rendered, tmp_path):
    from grasspixel.display import write_frame
    from grasspixel.render.output import read_exr
    from grasspixel.tables import read_lengths_table

    _, _, frame, _ = rendered
    written = write_frame(tmp_path, frame, "frame_0003", "_0003")
    assert [p.name for p in written] == ["frame_0003.exr", "frame_0003.png", "lengths_0003.csv", "pixels_0003.csv",
                                         "target_0003.png", "delta_e_0003.png"]
    import imageio.v3 as iio

    from grasspixel.display.output import TARGET_BLOCK_PX

    target = iio.imread(tmp_path / "target_0003.png")  # one square per pixel, the two levels' colours
    assert target.shape == (2 * TARGET_BLOCK_PX, 2 * TARGET_BLOCK_PX, 3)
    corners = target[::TARGET_BLOCK_PX, ::TARGET_BLOCK_PX].reshape(-1, 3)
    assert np.array_equal(corners[0], corners[3]) and np.array_equal(corners[1], corners[2])
    assert not np.array_equal(corners[0], corners[1])
    assert np.array_equal(read_exr(tmp_path / "frame_0003.exr"), frame.picture)
    lengths = read_lengths_table(tmp_path / "lengths_0003.csv")
    assert [(p.row, p.col, p.gray, p.length_mm) for p in lengths] == [(0, 0, 0, 0.0), (0, 1, 1, 15.0), (1, 0, 1, 15.0),
                                                                      (1, 1, 0, 0.0)]
    rows = [line.split(",") for line in (tmp_path / "pixels_0003.csv").read_text().splitlines()[1:]]
    assert np.allclose([[float(v) for v in r[5:8]] for r in rows], frame.measured_lab.reshape(-1, 3), rtol=0, atol=0)
    assert np.allclose([float(r[-1]) for r in rows], frame.delta_e00.ravel(), rtol=0, atol=0)


def test_an_animation_is_every_image_of_a_folder_in_name_order(tmp_path):
    import imageio.v3 as iio

    from grasspixel.display import frame_names, read_gray_images

    for name, value in (("b.png", 2), ("a.png", 1), ("c.tif", 3)):
        iio.imwrite(tmp_path / name, np.full((2, 2), value, dtype=np.uint8))
    (tmp_path / "notes.txt").write_text("not an image")
    images = read_gray_images(tmp_path, (2, 2))
    assert [i.path.name for i in images] == ["a.png", "b.png", "c.tif"] and [int(i.codes[0, 0]) for i in images] == [1, 2, 3]
    assert frame_names(3)[2] == ("frame_0002", "_0002") and frame_names(12345)[-1] == ("frame_12344", "_12344")


def test_length_errors_are_seeded_per_frame_and_clipped_to_the_pixels_range():
    from grasspixel.display import DisplaySpec
    from grasspixel.display.render import frame_lengths_mm
    from grasspixel.tables import LutTable

    labs = [[70, -8, 51], [69, -12, 46], [68, -15, 41], [67, -19, 37]]
    lut = LutTable("uniform", 3.0, 0.0, [0.0, 5.0, 7.5, 15.0], labs, labs, [0] * 4, [0, 3, 6, 10])
    levels = np.array([[0, 1, 2, 3] * 4] * 32)
    exact, same = frame_lengths_mm(levels, lut, DisplaySpec(), 15.0, 0)
    assert same is exact and np.array_equal(exact, lut.lengths_mm[levels])
    spec = DisplaySpec(length_sigma_mm=0.5, variation_seed=7)
    commanded, first = frame_lengths_mm(levels, lut, spec, 15.0, 0)
    _, again = frame_lengths_mm(levels, lut, spec, 15.0, 0)
    _, second = frame_lengths_mm(levels, lut, spec, 15.0, 1)
    assert np.array_equal(commanded, exact) and np.array_equal(first, again) and not np.array_equal(first, second)
    assert first[levels == 0].min() == 0.0 and first[levels == 3].max() == 15.0
    assert np.all((first >= 0.0) & (first <= 15.0))
    errors = (first - commanded)[(levels == 1) | (levels == 2)]  # 10 sigma from either end: never clipped
    assert abs(errors.mean()) < 4 * 0.5 / math.sqrt(errors.size)  # four standard errors
    assert abs(errors.std() - 0.5) < 4 * 0.5 / math.sqrt(2 * errors.size)


def _display_scene(lengths, seeds=((0, 0), (0, 0))):
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import (GrassMaterials, Viewpoint, build_display_scene, display_instances,
                                  environment_from_name)

    instances = display_instances(GrassPixelDesign(), lengths, seeds, 110.0)
    return build_display_scene(instances, Viewpoint(3.0, 0.0), environment_from_name("uniform"),
                               GrassMaterials(model="thin"), _camera())


def _held(pixels: int, lengths: list[float]) -> int:
    """Vertices of the distinct grasses at ``lengths`` and of ``pixels`` frame cells and pins."""
    from grasspixel.pixel import GrassPixelDesign, build_pixel

    parts = [build_pixel(GrassPixelDesign(), length).parts for length in lengths]
    return (sum(len(p["yellow"].vertices) + len(p["green"].vertices) for p in parts)
            + pixels * (len(parts[0]["frame"].vertices) + len(parts[0]["pin"].vertices)))


def test_mitsuba_holds_each_distinct_grass_once(mitsuba):
    """What the loaded Mitsuba scene holds: the vertex buffers of every shape it traverses (the grass
    meshes in its shape groups and the merged frame and pins; an instance holds a transform, no
    vertices) count each distinct grass once."""
    from grasspixel.render.engine import Renderer

    scene = _display_scene([[0.0, 15.0], [15.0, 0.0]])
    mi_scene, _, _ = Renderer(max_scenes=1).prepare(scene, scene.pixel_window_px, 1, 0, 8)
    params = mitsuba.traverse(mi_scene)
    held = sum(len(params[k]) // 3 for k in params.keys() if k.endswith("vertex_positions"))
    assert held == _held(4, [0.0, 15.0]) == scene.instances.vertex_count()
    assert held < 0.55 * _held(4, [0.0, 15.0, 15.0, 0.0])  # two pixels' grass, not four
    # the scene's own shapes: one instance per pixel, no mesh, and the merged frame cells and pins
    pixels = [s for s in mi_scene.shapes() if s.id().startswith("pixel_")]
    assert len(pixels) == 4 and not any(s.is_mesh() for s in pixels)
    assert sorted(s.id() for s in mi_scene.shapes() if s.id().startswith("display_")) == ["display_frame",
                                                                                         "display_pin"]


def test_blade_seed_per_pixel_builds_a_grass_per_seed(mitsuba):
    scene = _display_scene([[7.5, 7.5], [7.5, 7.5]], [[0, 1], [2, 3]])
    assert len(scene.instances.grass_groups) == 4
    assert len(_display_scene([[7.5, 7.5], [7.5, 7.5]]).instances.grass_groups) == 1


def test_materials_reach_every_instanced_grass(mitsuba):
    from grasspixel.scene import GrassMaterials

    scene = _display_scene([[0.0, 15.0], [15.0, 0.0]])
    other = GrassMaterials(model="thin", green_scattering_color=(0.1, 0.9, 0.1))
    values = scene.with_materials(other).material_parameters()
    assert {key.split(".")[0] for key in values} == set(scene.instances.grass_groups)
    assert {key.split(".")[1] for key in values} == {"pixel_yellow", "pixel_green"}


def test_a_colour_change_updates_the_loaded_display_as_a_fresh_load_renders_it(mitsuba):
    """The engine writes new grass colours into every shape group of the loaded display (no reload),
    and the image is the one a fresh load of the display with those colours gives, bit for bit."""
    from grasspixel.render.engine import Renderer
    from grasspixel.scene import GrassMaterials

    scene = _display_scene([[0.0, 15.0], [15.0, 0.0]])
    other = scene.with_materials(GrassMaterials(model="thin", green_scattering_color=(0.1, 0.9, 0.1)))
    x0, y0, x1, y1 = scene.pixel_window_px
    window = (x0, y0, x0 + 12, y0 + 12)
    renderer = Renderer(max_scenes=2)
    first = renderer.render_window(scene, window, 2, 3, 8)
    updated = renderer.render_window(other, window, 2, 3, 8)
    assert renderer.stats.loads == 1 and renderer.stats.parameter_updates == 1
    assert np.array_equal(updated, Renderer(max_scenes=1).render_window(other, window, 2, 3, 8))
    assert not np.array_equal(first, updated)


def test_a_single_pixel_scene_describes_itself_as_before():
    """The cache keys of single-pixel and chart scenes do not know displays exist."""
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import Viewpoint, build_scene, environment_from_name

    scene = build_scene(GrassPixelDesign(), 7.5, Viewpoint(3.0, 30.0), environment_from_name("iso3664"))
    assert scene.instances is None and scene.describe()["kind"] == "pixel"
    assert "display" not in scene.describe() and "display" not in scene.chart_scene().describe()
    assert scene.mesh_sha256() == scene._mesh_sha256  # the single pixel's own digest


def test_cycles_holds_each_distinct_grass_once():
    """Cycles renders linked duplicates: Blender's grass mesh datablocks are the distinct grasses, and
    the pixels' objects share them."""
    pytest.importorskip("bpy")
    from grasspixel.render.cycles import CyclesRenderer

    scene = _display_scene([[0.0, 15.0], [15.0, 0.0]])
    renderer = CyclesRenderer(threads=1)
    x0, y0, x1, y1 = scene.pixel_window_px
    image = renderer.render_window(scene, (x0, y0, x0 + 8, y0 + 8), 1, 0, 8)
    import bpy

    meshes = [m for m in bpy.data.meshes if m.name.startswith("display_")]
    assert sum(len(m.vertices) for m in meshes) == scene.instances.vertex_count() == _held(4, [0.0, 15.0])
    pixels = [o for o in bpy.data.objects if o.name.startswith("pixel_")]
    assert len(pixels) == 8 and len({o.data.name for o in pixels}) == 4  # two grasses, two parts each
    assert image.shape == (8, 8, 3) and np.all(np.isfinite(image))
    renderer.clear()


@settings(max_examples=60, deadline=None)
@given(bits=st.sampled_from([1, 8, 16]), levels_bits=st.integers(1, 10), data=st.data())
def test_gray_codes_map_to_levels_monotonically_and_end_to_end(bits, levels_bits, data):
    from grasspixel.display import gray_levels

    top, levels = 2 ** bits - 1, 2 ** levels_bits
    codes = np.array(sorted(data.draw(st.lists(st.integers(0, top), min_size=1, max_size=20))))
    mapped = gray_levels(np.concatenate([[0], codes, [top]]), top, levels)
    assert mapped[0] == 0 and mapped[-1] == levels - 1 and np.all(np.diff(mapped) >= 0)
    assert np.all(np.abs(mapped[1:-1] - codes * (levels - 1) / top) <= 0.5)
    if bits == 8 and levels_bits == 8:
        assert mapped[1:-1].tolist() == codes.tolist()


@settings(max_examples=40, deadline=None)
@given(rows=st.integers(1, 4), cols=st.integers(1, 4), data=st.data())
def test_lengths_csv_round_trip_is_exact(tmp_path_factory, rows, cols, data):
    from grasspixel.tables import PixelLength, read_lengths_table, write_lengths_table

    length = st.floats(0.0, 15.0, allow_nan=False)
    pixels = [PixelLength(r, c, data.draw(st.integers(0, 65535)), data.draw(length))
              for r in range(rows) for c in range(cols)]
    path = tmp_path_factory.mktemp("lengths") / "lengths.csv"
    write_lengths_table(path, list(reversed(pixels)))  # written row-major whatever the order given
    assert read_lengths_table(path) == pixels


@pytest.mark.parametrize("text, match", [
    ("row,col,gray,length_mm\n0,0,0,0.0\n0,0,1,1.0\n", "pixel (0, 0) appears twice"),
    ("row,col,gray,length_mm\n0,0,0,0.0\n1,1,1,1.0\n", "missing"),
    ("row,col,gray,length_mm\n0,0,0,16.0\n", "column length_mm"),
    ("row,col,gray,length_mm\n0,0.5,0,1.0\n", "column col"),
])
def test_lengths_csv_reader_names_the_problem(tmp_path, text, match):
    from grasspixel.tables import read_lengths_table

    path = tmp_path / "lengths.csv"
    path.write_text(text)
    with pytest.raises(DataFileError, match=re.escape(match)):
        read_lengths_table(path)


# --- the command: bad input is one line, exit 2, before any render, nothing written ----------------
def _inputs(tmp_path: Path) -> dict[str, str]:
    import imageio.v3 as iio

    from grasspixel.tables import LutTable, write_lut_table

    labs = [[70.0, -8.0, 51.0], [67.0, -19.0, 37.0]]
    write_lut_table(tmp_path / "lut.csv", [LutTable("uniform", 3.0, 0.0, LENGTHS_MM, labs, labs, [0, 0], [0, 10])])
    iio.imwrite(tmp_path / "gray.png", np.array([[0, 255], [255, 0]], dtype=np.uint8))
    iio.imwrite(tmp_path / "color.png", np.array([[[0, 0, 0], [255, 0, 0]], [[0, 0, 0], [0, 0, 0]]], dtype=np.uint8))
    iio.imwrite(tmp_path / "large.png", np.zeros((3, 2), dtype=np.uint8))
    (tmp_path / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("no image here")
    return {name: str(tmp_path / name) for name in ("lut.csv", "gray.png", "color.png", "large.png", "broken.png",
                                                     "empty", "missing.png")}


@pytest.mark.parametrize("image, extra, match", [
    ("color.png", [], "not a grayscale image"),
    ("large.png", [], "the image is 2 x 3 px (columns x rows); the display is 2 x 2 pixels"),
    ("broken.png", [], "cannot read image"),
    ("missing.png", [], "no such file or folder"),
    ("empty", [], "the folder holds no image"),
    ("gray.png", ["--distance-m", "2"], "has no table for environment 'uniform' at 2 m, 0 deg"),
    ("gray.png", ["--modules", "2"], "--modules: '2' is not COLUMNSxROWS"),
    ("gray.png", ["--pitch-mm", "30"], "pitch_mm: 30 mm leaves no room"),
    ("gray.png", ["--length-sigma-mm", "-1"], "length_sigma_mm"),
    ("gray.png", ["--modules", "1x2"], "the image is 2 x 2 px (columns x rows); the display is 2 x 4 pixels"),
    ("gray.png", ["--distance-m", "3", "--modules", "2x2", "--module-pixels", "1x1", "--spp", "0"], "--spp"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, image, extra, match):
    files = _inputs(tmp_path)
    out = tmp_path / "out"
    argv = ["display", files[image], "--lut", files["lut.csv"], "--modules", "1x1", "--module-pixels", "2x2",
            "--environment", "uniform", "--distance-m", "3", "--model", "thin", "--spp", "4",
            "--cache", str(tmp_path / "cache"), "--out", str(out), *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err, err
    assert not out.exists() and not (tmp_path / "cache").exists()


def test_a_display_the_camera_cannot_see_whole_or_the_room_cannot_hold_is_refused(mitsuba):
    from grasspixel.display import DisplaySpec, check_layout
    from grasspixel.measure.measurement import ViewpointMeasurement
    from grasspixel.scene import Viewpoint

    with pytest.raises(InputError, match=r"pixel \(row \d+, col \d+\) is outside the camera's frame"):
        check_layout(DisplaySpec((4, 1), (2, 8)), _measurement())
    with pytest.raises(InputError, match="outside the room of environment 'iso3664'"):
        check_layout(DisplaySpec((40, 40), (1, 1)), ViewpointMeasurement("iso3664", Viewpoint(1.0, 0.0)))


def test_the_command_module_imports_no_heavy_module():
    import subprocess
    import sys

    # numpy comes with the options shared with render and sweep (grasspixel.commands.render), as there
    code = ("import sys, grasspixel.commands.display; "
            "print([m for m in ('scipy', 'colour', 'matplotlib', 'mitsuba', 'imageio') if m in sys.modules])")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


@pytest.mark.slow
def test_worked_example_of_docs_display_md(tmp_path, capsys, monkeypatch):
    """The commands of "Rendering a display" run (a minute or two at draft quality) and write what they say."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))  # nothing reaches the user's render cache
    text = DISPLAY_DOC.read_text(encoding="utf-8")
    section = text[text.index("## Rendering a display"):]
    block = re.search(r"```console\n(.*?)```", section, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    for command in re.split(r"^\$ ", block, flags=re.M)[1:]:
        line, *shown = command.rstrip("\n").split("\n")
        argv = shlex.split(line)
        if argv[0] == "python":
            exec(argv[2], {})  # the image, written as the page says
            continue
        assert argv[0] == "grasspixel" and main(argv[1:]) == 0, line
        printed = capsys.readouterr().out.splitlines()
        assert [p for p in printed if p.startswith("wrote")] == [s for s in shown if s.startswith("wrote")], line
        for path in [s.split(" ", 1)[1] for s in shown if s.startswith("wrote")]:
            assert (tmp_path / path).exists(), path
    pixels = (tmp_path / "display-out" / "pixels.csv").read_text().splitlines()
    assert len(pixels) == 1 + 4 and math.isfinite(float(pixels[1].split(",")[-1]))
