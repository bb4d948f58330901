"""grasspixel export-mesh: files a viewer can read, with every part; one-line errors, exit 2."""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.cli import main
from grasspixel.pixel import PART_DISPLAY_COLORS, GrassPixelDesign, TriangleMesh, build_pixel
from helpers import read_obj, read_ply


def test_export_ply_has_every_part_with_its_colour(tmp_path, capsys):
    out = tmp_path / "pixel.ply"
    assert main(["export-mesh", "--length-mm", "7.5", "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    xyz, faces, rgb, comments = read_ply(out)
    pixel = build_pixel(GrassPixelDesign(), 7.5)
    merged = pixel.merged()
    assert xyz.shape == merged.vertices.shape and faces.shape == merged.faces.shape
    np.testing.assert_allclose(xyz, merged.vertices, atol=1e-4)  # float32 in the file
    np.testing.assert_array_equal(faces, merged.faces)
    start = 0
    for name, mesh in pixel.parts.items():
        block = rgb[start : start + mesh.vertex_count]
        assert np.all(block == PART_DISPLAY_COLORS[name]), name
        assert any(line.startswith(f"comment part {name} vertices {start} ") for line in comments)
        start += mesh.vertex_count
    # The green grass read back from the file reaches 7.5 mm.
    green = rgb[:, 1] == PART_DISPLAY_COLORS["green"][1]
    assert xyz[green, 2].max() == pytest.approx(7.5, abs=0.01)


def test_export_obj_groups_and_seed(tmp_path):
    out = tmp_path / "pixel.obj"
    assert main(["export-mesh", "--length-mm", "15", "--out", str(out), "--seed", "4"]) == 0
    vertices, groups = read_obj(out)
    assert list(groups) == ["yellow", "green", "pin", "frame"]
    for name in ("yellow", "green", "pin", "frame"):
        assert TriangleMesh(vertices, groups[name]).is_watertight(), name
    green = vertices[np.unique(groups["green"])]
    assert green[:, 2].max() == pytest.approx(15.0, abs=0.01)
    seeded = build_pixel(GrassPixelDesign(seed=4), 15.0).parts["green"]
    np.testing.assert_allclose(green, seeded.vertices, atol=1e-5)


def test_export_ascii_ply_and_part_selection(tmp_path):
    out = tmp_path / "grass.ply"
    assert main(["export-mesh", "--length-mm", "3", "--out", str(out), "--ascii", "--parts", "green"]) == 0
    xyz, faces, rgb, _ = read_ply(out)
    assert TriangleMesh(xyz, faces).is_watertight()
    assert xyz[:, 2].max() == pytest.approx(3.0, abs=0.01)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--length-mm", "16", "--out", "x.ply"], "green_length_mm = 16.0"),
        (["--length-mm", "-1", "--out", "x.ply"], "green_length_mm = -1.0"),
        (["--length-mm", "5", "--out", "x.stl"], "must be .ply or .obj"),
        (["--length-mm", "5", "--out", "x.ply", "--parts", "roof"], "allowed parts"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_no_file(tmp_path, capsys, args, needle):
    args = [a if not a.startswith("x.") else str(tmp_path / a) for a in args]
    assert main(["export-mesh", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("grasspixel export-mesh: error:")
    assert needle in err
    assert list(tmp_path.iterdir()) == []
