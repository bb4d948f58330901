"""Triangle meshes of the grass pixel: a small numpy container, checks and PLY / OBJ output.

A :class:`TriangleMesh` is a pair of arrays, vertices ``(N, 3)`` float64 in millimetres and faces
``(M, 3)`` int64, wound counter-clockwise seen from outside (outward normals by the right-hand
rule). The arrays of meshes built by :func:`grasspixel.pixel.build_pixel` are read-only, because
static parts are cached and shared between calls.

Output goes through :func:`grasspixel.fileio.atomic_path`, so a failed write never leaves a partial
file. PLY is written as binary little-endian (or ASCII) with float32 coordinates and optional
per-vertex colours, which MeshLab, Blender, Open3D and Mitsuba all read; OBJ has one ``o`` / ``g``
group per part.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError
from grasspixel.fileio import atomic_path

__all__ = [
    "TriangleMesh",
    "box_mesh",
    "write_ply_parts",
    "write_obj_parts",
]


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """An indexed triangle mesh in millimetres.

    Parameters
    ----------
    vertices
        Vertex positions, shape (N, 3), converted to float64.
    faces
        Vertex indices of each triangle, shape (M, 3), converted to int64; counter-clockwise seen
        from outside.

    Examples
    --------
    >>> mesh = box_mesh((0.0, 0.0, 0.0), (1.0, 2.0, 3.0))
    >>> mesh.vertices.shape, mesh.faces.shape
    ((8, 3), (12, 3))
    >>> round(mesh.volume(), 6), mesh.is_watertight()
    (6.0, True)
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]

    def __post_init__(self) -> None:
        vertices = np.asarray(self.vertices, dtype=np.float64)
        faces = np.asarray(self.faces, dtype=np.int64)
        if vertices.size == 0:
            vertices = vertices.reshape(0, 3)
        if faces.size == 0:
            faces = faces.reshape(0, 3)
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise InputError(f"vertices: expected shape (N, 3), got {vertices.shape}")
        if faces.ndim != 2 or faces.shape[1] != 3:
            raise InputError(f"faces: expected shape (M, 3), got {faces.shape}")
        if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
            raise InputError(
                f"faces: indices must lie in [0, {len(vertices) - 1}], "
                f"got [{faces.min()}, {faces.max()}]"
            )
        if not np.all(np.isfinite(vertices)):
            raise InputError("vertices: every coordinate must be finite")
        object.__setattr__(self, "vertices", vertices)
        object.__setattr__(self, "faces", faces)

    # ------------------------------------------------------------------ basic queries
    @property
    def vertex_count(self) -> int:
        """Number of vertices."""
        return int(len(self.vertices))

    @property
    def face_count(self) -> int:
        """Number of triangles."""
        return int(len(self.faces))

    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Axis-aligned bounding box ``(min (3,), max (3,))`` in mm."""
        if self.vertex_count == 0:
            raise InputError("bounds: the mesh has no vertices")
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def face_normals(self, normalize: bool = True) -> NDArray[np.float64]:
        """Normals of the faces by the right-hand rule (outward for a well-wound closed mesh)."""
        v = self.vertices[self.faces]
        normals = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        if normalize:
            lengths = np.linalg.norm(normals, axis=1, keepdims=True)
            normals = normals / np.where(lengths > 0.0, lengths, 1.0)
        return normals

    def face_areas(self) -> NDArray[np.float64]:
        """Area of each triangle in mm^2."""
        return 0.5 * np.linalg.norm(self.face_normals(normalize=False), axis=1)

    def area(self) -> float:
        """Total surface area in mm^2."""
        return float(self.face_areas().sum())

    def volume(self) -> float:
        """Signed enclosed volume in mm^3 (divergence theorem): positive for outward winding.

        Meaningful for closed meshes only (see :meth:`is_watertight`).
        """
        v = self.vertices[self.faces]
        return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)

    def edge_use_counts(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """Undirected edges ``(E, 2)`` with how often each is used forwards and backwards.

        In a closed, consistently wound (oriented 2-manifold) mesh every undirected edge is used
        exactly once in each direction.
        """
        directed = np.concatenate(
            [self.faces[:, [0, 1]], self.faces[:, [1, 2]], self.faces[:, [2, 0]]], axis=0
        )
        forward = directed[:, 0] < directed[:, 1]
        undirected = np.sort(directed, axis=1)
        edges, inverse = np.unique(undirected, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        n_forward = np.bincount(inverse[forward], minlength=len(edges))
        n_backward = np.bincount(inverse[~forward], minlength=len(edges))
        return edges, n_forward, n_backward

    def is_watertight(self) -> bool:
        """True when every edge is shared by exactly two faces with opposite directions."""
        if self.face_count == 0:
            return False
        _, n_forward, n_backward = self.edge_use_counts()
        return bool(np.all(n_forward == 1) and np.all(n_backward == 1))

    def degenerate_face_count(self, min_area_mm2: float = 1e-12) -> int:
        """Number of faces with a repeated vertex or an area below ``min_area_mm2``."""
        f = self.faces
        repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
        return int(np.count_nonzero(repeated | (self.face_areas() < min_area_mm2)))

    # ------------------------------------------------------------------ construction
    def translated(self, offset_mm: ArrayLike) -> "TriangleMesh":
        """A copy moved by ``offset_mm`` (3,)."""
        return TriangleMesh(self.vertices + np.asarray(offset_mm, dtype=np.float64), self.faces)

    def read_only(self) -> "TriangleMesh":
        """Mark both arrays read-only (used for cached, shared meshes) and return self."""
        self.vertices.flags.writeable = False
        self.faces.flags.writeable = False
        return self

    @staticmethod
    def merge(meshes: Iterable["TriangleMesh"]) -> "TriangleMesh":
        """Concatenate meshes into one, renumbering faces.

        Examples
        --------
        >>> a = box_mesh((0, 0, 0), (1, 1, 1)); b = box_mesh((2, 0, 0), (3, 1, 1))
        >>> m = TriangleMesh.merge([a, b]); m.vertex_count, m.face_count, round(m.volume(), 6)
        (16, 24, 2.0)
        """
        meshes = list(meshes)
        if not meshes:
            return TriangleMesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
        offsets = np.cumsum([0] + [m.vertex_count for m in meshes[:-1]])
        vertices = np.concatenate([m.vertices for m in meshes], axis=0)
        faces = np.concatenate([m.faces + o for m, o in zip(meshes, offsets)], axis=0)
        return TriangleMesh(vertices, faces)

    # ------------------------------------------------------------------ output
    def write_ply(
        self,
        path: str | os.PathLike,
        color: Sequence[int] | None = None,
        binary: bool = True,
    ) -> Path:
        """Write the mesh as PLY (binary little-endian by default), optionally with one RGB colour.

        Parameters
        ----------
        path
            Destination file, written atomically.
        color
            Optional display colour (three ints 0..255) stored per vertex.
        binary
            Binary little-endian (default) or ASCII.
        """
        return write_ply_parts(path, {"mesh": self}, None if color is None else {"mesh": color},
                               binary=binary)

    def write_obj(self, path: str | os.PathLike, name: str = "mesh") -> Path:
        """Write the mesh as Wavefront OBJ with one object/group ``name``."""
        return write_obj_parts(path, {name: self})


def box_mesh(lower_mm: ArrayLike, upper_mm: ArrayLike) -> TriangleMesh:
    """A closed axis-aligned box from corner ``lower_mm`` to ``upper_mm`` (12 outward triangles)."""
    lo = np.asarray(lower_mm, dtype=np.float64)
    hi = np.asarray(upper_mm, dtype=np.float64)
    if lo.shape != (3,) or hi.shape != (3,) or np.any(hi <= lo):
        raise InputError(f"box_mesh: need lower < upper in every axis, got {lo.tolist()} and {hi.tolist()}")
    # Vertex k has x from bit 0, y from bit 1, z from bit 2.
    bits = np.array([[(k >> 0) & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)], dtype=bool)
    vertices = np.where(bits, hi, lo)
    faces = np.array(
        [
            [0, 2, 1], [1, 2, 3],  # z = lo, normal -z
            [4, 5, 6], [5, 7, 6],  # z = hi, normal +z
            [0, 1, 4], [1, 5, 4],  # y = lo, normal -y
            [2, 6, 3], [3, 6, 7],  # y = hi, normal +y
            [0, 4, 2], [2, 4, 6],  # x = lo, normal -x
            [1, 3, 5], [3, 7, 5],  # x = hi, normal +x
        ],
        dtype=np.int64,
    )
    return TriangleMesh(vertices, faces)


def _check_color(name: str, color: Sequence[int]) -> tuple[int, int, int]:
    rgb = tuple(int(c) for c in color)
    if len(rgb) != 3 or any(c < 0 or c > 255 for c in rgb):
        raise InputError(f"color of part {name!r}: expected three integers 0..255, got {list(color)}")
    return rgb  # type: ignore[return-value]


def write_ply_parts(
    path: str | os.PathLike,
    parts: Mapping[str, TriangleMesh],
    colors: Mapping[str, Sequence[int]] | None = None,
    binary: bool = True,
) -> Path:
    """Write several meshes as one PLY file, each part's vertices carrying its display colour.

    Parameters
    ----------
    path
        Destination (written atomically).
    parts
        Meshes by part name; written in the mapping's order. The names go into ``comment part``
        header lines with the vertex and face ranges of each part.
    colors
        Display colour per part (ints 0..255), stored as per-vertex ``red green blue`` uchar
        properties (vertex colours are what most viewers show). Without it no colour is written.
    binary
        Binary little-endian (default) or ASCII.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    names = list(parts)
    mesh = TriangleMesh.merge(parts[n] for n in names)
    with_color = colors is not None
    header = ["ply", f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
              "comment grasspixel grass pixel mesh, units mm, z up"]
    v_start = f_start = 0
    for name in names:
        part = parts[name]
        header.append(
            f"comment part {name} vertices {v_start} {part.vertex_count} faces {f_start} {part.face_count}"
        )
        v_start += part.vertex_count
        f_start += part.face_count
    header += [f"element vertex {mesh.vertex_count}", "property float x", "property float y",
               "property float z"]
    if with_color:
        header += ["property uchar red", "property uchar green", "property uchar blue"]
    header += [f"element face {mesh.face_count}", "property list uchar int vertex_indices",
               "end_header"]
    header_bytes = ("\n".join(header) + "\n").encode("ascii")

    rgb = np.zeros((mesh.vertex_count, 3), dtype=np.uint8)
    if with_color:
        start = 0
        for name in names:
            if name not in colors:
                raise InputError(f"colors: no colour for part {name!r}; parts are {names}")
            rgb[start : start + parts[name].vertex_count] = _check_color(name, colors[name])
            start += parts[name].vertex_count

    final = Path(path)
    with atomic_path(final) as tmp:
        with open(tmp, "wb") as handle:
            handle.write(header_bytes)
            _write_ply_body(handle, mesh, rgb if with_color else None, binary)
    return final


def _write_ply_body(handle, mesh: TriangleMesh, rgb: NDArray | None, binary: bool) -> None:
    """The vertex and face records of :func:`write_ply_parts` (colours when ``rgb`` is given)."""
    if binary:
        fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
        if rgb is not None:
            fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
        vertex_records = np.empty(mesh.vertex_count, dtype=fields)
        vertex_records["x"], vertex_records["y"], vertex_records["z"] = mesh.vertices.T
        if rgb is not None:
            vertex_records["red"], vertex_records["green"], vertex_records["blue"] = rgb.T
        handle.write(vertex_records.tobytes())
        face_records = np.empty(mesh.face_count, dtype=[("n", "u1"), ("v", "<i4", (3,))])
        face_records["n"] = 3
        face_records["v"] = mesh.faces
        handle.write(face_records.tobytes())
    else:
        columns = [mesh.vertices.astype(np.float32).astype(np.float64)]
        fmt = "%.7g %.7g %.7g"
        if rgb is not None:
            columns.append(rgb.astype(np.float64))
            fmt += " %d %d %d"
        np.savetxt(handle, np.hstack(columns), fmt=fmt)
        np.savetxt(handle, np.hstack([np.full((mesh.face_count, 1), 3), mesh.faces]), fmt="%d")


def write_obj_parts(path: str | os.PathLike, parts: Mapping[str, TriangleMesh]) -> Path:
    """Write several meshes as one Wavefront OBJ file with one ``o`` and ``g`` group per part.

    Vertex indices in ``f`` lines are global and 1-based, as OBJ requires.
    """
    final = Path(path)
    with atomic_path(final) as tmp:
        with open(tmp, "w", encoding="ascii", newline="\n") as handle:
            handle.write("# grasspixel grass pixel mesh, units mm, z up\n")
            offset = 1
            for name, part in parts.items():
                if not name or any(c.isspace() for c in name):
                    raise InputError(f"part name: must be non-empty without spaces, got {name!r}")
                handle.write(f"o {name}\ng {name}\n")
                np.savetxt(handle, part.vertices, fmt="v %.6f %.6f %.6f")
                np.savetxt(handle, part.faces + offset, fmt="f %d %d %d")
                offset += part.vertex_count
    return final
