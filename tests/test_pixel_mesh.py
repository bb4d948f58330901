"""TriangleMesh: geometry queries, watertightness, PLY and OBJ files read back by our own parsers."""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.errors import InputError
from grasspixel.pixel import TriangleMesh, box_mesh, write_obj_parts, write_ply_parts

from helpers import read_obj, read_ply


def test_box_is_closed_outward_and_exact():
    box = box_mesh((-1.0, -2.0, -3.0), (1.0, 2.0, 3.0))
    assert box.is_watertight()
    assert box.volume() == pytest.approx(2 * 4 * 6)
    assert box.area() == pytest.approx(2 * (2 * 4 + 2 * 6 + 4 * 6))
    centroids = box.vertices[box.faces].mean(axis=1)
    # Outward: each face normal points away from the centre.
    assert np.all(np.einsum("ij,ij->i", box.face_normals(), centroids) > 0)
    lo, hi = box.bounds()
    assert lo.tolist() == [-1, -2, -3] and hi.tolist() == [1, 2, 3]


def test_watertight_check_detects_holes_and_flipped_faces():
    box = box_mesh((0, 0, 0), (1, 1, 1))
    holed = TriangleMesh(box.vertices, box.faces[1:])
    assert not holed.is_watertight()
    flipped = box.faces.copy()
    flipped[0] = flipped[0, ::-1]
    assert not TriangleMesh(box.vertices, flipped).is_watertight()


def test_merge_renumbers_and_keeps_volume():
    a, b = box_mesh((0, 0, 0), (1, 1, 1)), box_mesh((5, 0, 0), (7, 1, 1))
    m = TriangleMesh.merge([a, b])
    assert m.vertex_count == 16 and m.face_count == 24
    assert m.volume() == pytest.approx(3.0)
    assert m.is_watertight()
    np.testing.assert_array_equal(m.vertices[m.faces[12:]], b.vertices[b.faces])


def test_degenerate_faces_are_counted():
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]], float)
    m = TriangleMesh(v, [[0, 1, 3], [0, 1, 2], [0, 0, 3]])
    assert m.degenerate_face_count() == 2


def test_bad_arrays_are_rejected():
    with pytest.raises(InputError, match="faces"):
        TriangleMesh(np.zeros((3, 3)), [[0, 1, 3]])
    with pytest.raises(InputError, match="vertices"):
        TriangleMesh(np.zeros((3, 2)), [[0, 1, 2]])


@pytest.mark.parametrize("binary", [True, False])
def test_ply_round_trip_with_colors(tmp_path, binary):
    parts = {"a": box_mesh((0, 0, 0), (1, 1, 1)), "b": box_mesh((2, 0, 0), (3.25, 1, 1))}
    colors = {"a": (255, 0, 10), "b": (1, 2, 3)}
    path = write_ply_parts(tmp_path / "two.ply", parts, colors, binary=binary)
    xyz, faces, rgb, comments = read_ply(path)
    merged = TriangleMesh.merge(parts.values())
    np.testing.assert_allclose(xyz, merged.vertices, atol=1e-6)
    np.testing.assert_array_equal(faces, merged.faces)
    assert rgb[:8].tolist() == [[255, 0, 10]] * 8 and rgb[8:].tolist() == [[1, 2, 3]] * 8
    assert "comment part b vertices 8 8 faces 12 12" in comments
    # Nothing else left in the folder (atomic write).
    assert [p.name for p in tmp_path.iterdir()] == ["two.ply"]


def test_single_mesh_writers(tmp_path):
    box = box_mesh((0, 0, 0), (1, 2, 3))
    xyz, faces, rgb, _ = read_ply(box.write_ply(tmp_path / "box.ply"))
    assert rgb is None and TriangleMesh(xyz, faces).volume() == pytest.approx(6.0)
    vertices, groups = read_obj(box.write_obj(tmp_path / "box.obj", name="box"))
    assert list(groups) == ["box"] and TriangleMesh(vertices, groups["box"]).volume() == pytest.approx(6.0)


def test_obj_groups(tmp_path):
    parts = {"a": box_mesh((0, 0, 0), (1, 1, 1)), "b": box_mesh((2, 0, 0), (3, 1, 2))}
    vertices, groups = read_obj(write_obj_parts(tmp_path / "two.obj", parts))
    assert list(groups) == ["a", "b"]
    assert TriangleMesh(vertices, groups["b"]).volume() == pytest.approx(2.0)
    assert groups["b"].min() == 8


def test_bad_colour_leaves_no_file(tmp_path):
    with pytest.raises(InputError, match="color of part 'a'"):
        write_ply_parts(tmp_path / "x.ply", {"a": box_mesh((0, 0, 0), (1, 1, 1))}, {"a": (300, 0, 0)})
    assert list(tmp_path.iterdir()) == []
