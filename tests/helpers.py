"""Helpers shared by several test modules (no test module imports another one).

- grays on the neutral axis, where CIEDE2000 has a closed form, and series built like the CG and
  real columns of Table 4 of the paper (Section 5.3.2), for the mapping and comparison tests;
- minimal independent PLY and OBJ readers for the mesh writers;
- heavy-tailed Monte Carlo pixels simulated sample by sample (a rare sample sees a lamp at tens of
  clip levels, as in the ISO booth), whose converged measurement is known exactly, for the
  estimator tests.

Fixtures, and ``assert_same_as_a_fresh_load`` of the render tests, are in ``conftest.py``.
"""

from __future__ import annotations

import math

import numpy as np

LENGTHS_21 = tuple(0.75 * i for i in range(21))  # 0 ... 15 mm, the paper's sweep


def s_l(mean_l: float) -> float:
    return 1.0 + 0.015 * (mean_l - 50.0) ** 2 / math.sqrt(20.0 + (mean_l - 50.0) ** 2)


def gray_de(l1: float, l2: float) -> float:
    """CIEDE2000 between two neutral grays, in closed form."""
    return abs(l2 - l1) / s_l(0.5 * (l1 + l2))


def gray_at(l_from: float, signed_de: float, lo: float = 0.0, hi: float = 100.0) -> float:
    """The gray L with dE00 ``|signed_de|`` from ``l_from``, above it if positive (bisection)."""
    if signed_de == 0:
        return l_from
    a, b = (l_from, hi) if signed_de > 0 else (lo, l_from)
    target = abs(signed_de)
    for _ in range(200):
        mid = 0.5 * (a + b)
        if (gray_de(l_from, mid) < target) == (signed_de > 0):
            a = mid
        else:
            b = mid
    return 0.5 * (a + b)


def gray_references(l0: float, l_end: float, levels: int) -> list[float]:
    """Eq. 4 on the gray axis: dE00(G0, Gn) = n/(N-1) dE00(G0, G(N-1)), solved by bisection."""
    total = gray_de(l0, l_end)
    return [l0] + [gray_at(l0, total * n / (levels - 1)) for n in range(1, levels - 1)] + [l_end]


def grays(ls) -> np.ndarray:
    return np.column_stack([np.asarray(ls, dtype=float), np.zeros(len(ls)), np.zeros(len(ls))])


def table4_like_cg():
    """21 gray lengths built like the CG column of Table 4.

    dE00(G0, G4) = 24 (ends 38 and 62, mean 50), so the references are 6 apart from G0. Each length
    is placed at a chosen signed dE00 from one reference; a length within 3 of a reference is at least
    ~3.4 from its neighbours, so by construction the lists are those of Table 4's CG column:
    level 1: 9.00, 9.75, 10.50; level 2: 11.25; level 3: 12.00, 12.75, 13.50.
    """
    refs = gray_references(38.0, 62.0, 5)
    placement = {i: (0, 0.125 * i) for i in range(12)}  # 0 ... 8.25 mm creep 0 -> 1.375 above G0
    placement.update({12: (1, -1.8), 13: (1, 0.4), 14: (1, 1.9), 15: (2, -0.3)})
    placement.update({16: (3, -1.5), 17: (3, 0.2), 18: (3, 2.5), 19: (3, 3.6), 20: (4, 0.0)})
    ls = [gray_at(refs[level], offset) for level, offset in (placement[i] for i in range(21))]
    return refs, placement, ls


def table4_like_real(level3_miss: float | None = None):
    """21 gray lengths built like the real column of Table 4 (ends 38.5 and 61.5: dE00 23).

    Lists by construction: level 1: 7.50 ... 10.50; level 2: 11.25, 12.00; level 3: 12.75, 13.50.
    With ``level3_miss`` the 12.75 mm length is moved that far below G3, out of its list.
    """
    refs = gray_references(38.5, 61.5, 5)
    placement = {i: (0, 0.2 * i) for i in range(10)}  # 0 ... 6.75 mm: up to 1.8 above G0
    placement.update({10: (1, -2.6), 11: (1, -1.5), 12: (1, -0.5), 13: (1, 1.0), 14: (1, 2.4)})
    placement.update({15: (2, -1.0), 16: (2, 1.5), 17: (3, -1.2), 18: (3, 0.8), 19: (3, 3.4), 20: (4, 0.0)})
    if level3_miss is not None:
        placement[17] = (3, -level3_miss)
    ls = [gray_at(refs[level], offset) for level, offset in (placement[i] for i in range(21))]
    return refs, ls


def read_ply(path):
    """A minimal independent PLY reader (binary little-endian or ASCII, triangles)."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    assert header[0] == "ply"
    fmt = header[1].split()[1]
    elements, comments = [], []
    for line in header[2:]:
        words = line.split()
        if words[0] == "element":
            elements.append([words[1], int(words[2]), []])
        elif words[0] == "property":
            elements[-1][2].append(words[1:])
        elif words[0] == "comment":
            comments.append(line)
    (vname, nv, vprops), (fname, nf, fprops) = elements
    assert (vname, fname) == ("vertex", "face")
    assert fprops == [["list", "uchar", "int", "vertex_indices"]]
    names = [p[-1] for p in vprops]
    if fmt == "binary_little_endian":
        types = {"float": "<f4", "double": "<f8", "uchar": "u1", "int": "<i4"}
        vdtype = np.dtype([(p[1], types[p[0]]) for p in vprops])
        vertices = np.frombuffer(data, dtype=vdtype, count=nv, offset=end)
        fdtype = np.dtype([("n", "u1"), ("v", "<i4", (3,))])
        faces = np.frombuffer(data, dtype=fdtype, count=nf, offset=end + nv * vdtype.itemsize)
        assert end + nv * vdtype.itemsize + nf * fdtype.itemsize == len(data)
        assert np.all(faces["n"] == 3)
        xyz = np.column_stack([vertices["x"], vertices["y"], vertices["z"]]).astype(np.float64)
        rgb = np.column_stack([vertices[c] for c in ("red", "green", "blue")]) if "red" in names else None
        return xyz, faces["v"].astype(np.int64), rgb, comments
    assert fmt == "ascii"
    lines = data[end:].decode("ascii").split("\n")
    table = np.array([line.split() for line in lines[:nv]], dtype=np.float64)
    face_table = np.array([line.split() for line in lines[nv : nv + nf]], dtype=np.int64)
    assert np.all(face_table[:, 0] == 3)
    rgb = table[:, 3:6].astype(np.uint8) if "red" in names else None
    return table[:, :3], face_table[:, 1:], rgb, comments


def read_obj(path):
    """A minimal independent OBJ reader: vertices, faces (0-based) and the faces of each group."""
    vertices, groups, current = [], {}, None
    for line in path.read_text().splitlines():
        words = line.split()
        if not words or words[0] == "#":
            continue
        if words[0] in ("o", "g"):
            current = words[1]
            groups.setdefault(current, [])
        elif words[0] == "v":
            vertices.append([float(w) for w in words[1:4]])
        elif words[0] == "f":
            groups[current].append([int(w.split("/")[0]) - 1 for w in words[1:]])
    return np.array(vertices), {k: np.array(v, dtype=np.int64) for k, v in groups.items()}


# --- heavy-tailed pixels, sample by sample (the estimator tests) ---------------------------------

LAMP_TINT = np.array([1.0, 0.95, 0.8])  # the lamp's colour


def lamp_pixels(rng, pixels=600, glint_range=(60.0, 60.0)):
    """Per-pixel diffuse values, lamp-sample probabilities and the range of a lamp sample's value
    (clip levels; log-uniform between the two): most pixels rarely see a lamp, a few often (those
    converge above the clip)."""
    diffuse = rng.uniform(0.05, 0.45, size=(pixels, 3))
    rate = np.where(rng.random(pixels) < 0.05, rng.uniform(0.02, 0.2, pixels), rng.uniform(0.0, 2e-3, pixels))
    return diffuse, rate, glint_range


def render_lamp_pixels(rng, scene, spp):
    """Per-pixel means (pixels, 1, 3) of ``spp`` samples of :func:`lamp_pixels`' ``scene``."""
    diffuse, rate, (low, high) = scene
    hits = rng.binomial(spp, rate)
    if low == high:
        glints = hits * low
    else:
        glints = np.array([np.exp(rng.uniform(np.log(low), np.log(high), k)).sum() for k in hits])
    return (((spp - hits)[:, None] * diffuse + glints[:, None] * LAMP_TINT) / spp)[:, None, :]


def converged_lamp_pixels(scene, correction, clip=1.0):
    """The converged measurement ``mean_p f(clip(mu_p))`` (3,) of :func:`lamp_pixels`' ``scene``."""
    diffuse, rate, (low, high) = scene
    glint = low if low == high else (high - low) / math.log(high / low)
    mu = (1 - rate)[:, None] * diffuse + rate[:, None] * glint * LAMP_TINT
    return correction.apply(np.clip(mu, 0.0, clip)).mean(axis=0)


def nonlinear_camera_correction():
    """A PlantCV correction fitted to a chart seen by a non-linear camera (its cubic terms matter)."""
    from grasspixel.color import fit_correction, get_chart

    chart = np.asarray(get_chart("spydercheckr24").reflectance_acescg, float)
    rendered = chart * np.array([0.9, 1.0, 1.1]) + 0.15 * chart**2
    return fit_correction(rendered, chart, method="plantcv")
