"""Figures of the report (Section 5 of the paper), drawn with matplotlib's Agg renderer.

Four kinds of figure, each built from a :class:`~grasspixel.report.load.Results`:

- **Fig. 8-like** (:func:`figure_lab_3d`): per environment, one 3D L*a*b* panel per viewpoint
  (rows: angle, columns: distance) with the CG series in red and the reference series in blue, the
  end lengths written beside the ends.
- **Fig. 10a-like** (:func:`figure_mapping`): per viewpoint, the series, the references Gn (crosses),
  their colour tolerance regions and the chosen lengths (red dots). The tolerance region of Gn is the
  set of colours within dE00 = tolerance of Gn, a closed surface in L*a*b* that CIEDE2000's
  weighting functions (S_L, S_C, S_H, R_T) make far from a sphere. It is drawn *as computed*
  (:func:`tolerance_section`): its section with a plane through Gn, found ray by ray as the radius
  where dE00 reaches the tolerance. Two planes are shown: the a*b* plane at L* = L*(Gn) (the paper's
  "ellipse"), and the plane that contains the segment G0-G(N-1) and the L* direction, in which all
  references lie.
- **Fig. 10b/c-like** (:func:`figure_image_strip`): the rendered window images at the chosen
  length of each level.
- **Viewpoint map** (:func:`figure_viewpoint_map`): over distance and angle, dE00 between the
  shortest and longest length and the number of levels achievable at the tolerance
  (:func:`levels_achievable`).

Figures are made with :class:`matplotlib.figure.Figure` (no pyplot, so no global backend is
changed) and rendered by :func:`render_figure` to PNG and SVG bytes deterministically: a fixed
``svg.hashsalt``, text as paths and no dates or software strings in the metadata, so that the same
results give byte-identical files.

References
----------
Section 5.2 (Fig. 8), Section 5.3 (Eq. 4, Fig. 10, Table 4) of the paper (Tanaka et al., ``docs/index.md``).
"""

from __future__ import annotations

import hashlib
import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from grasspixel.color import acescg_to_srgb_linear, delta_e00, lab_to_acescg
from grasspixel.errors import GrassPixelError, InputError
from grasspixel.fileio import atomic_path
from grasspixel.tables import LabSeries, viewpoint_stem

__all__ = [
    "AB_PLANE",
    "segment_plane_basis",
    "tolerance_section",
    "levels_achievable",
    "viewpoint_map_rows",
    "figure_lab_3d",
    "figure_mapping",
    "figure_image_strip",
    "figure_viewpoint_map",
    "figure_share_curves",
    "figure_closeups",
    "read_closeups",
    "render_figure",
    "RenderedFigure",
    "write_figure",
    "MAX_LEVELS",
    "FigureSet",
    "build_figures",
    "chosen_lengths",
    "safe_name",
    "slug",
    "lab_3d_caption",
    "share_curves_caption",
    "table4_drawn",
    "PAPER_LEVELS",
    "CG_COLOR",
    "REAL_COLOR",
]

#: Largest number of levels the viewpoint map searches (N = 2 .. MAX_LEVELS).
MAX_LEVELS = 12
#: The paper's colours in Fig. 8: CG in red, real in blue.
CG_COLOR = "#d62728"
REAL_COLOR = "#1f4fbf"

#: Orthonormal basis (2, 3) of the a*b* plane (directions of a* and b* in L*a*b*).
AB_PLANE = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])

_RC = {
    "svg.hashsalt": "grasspixel",
    "svg.fonttype": "path",
    "font.size": 8.0,
    "axes.titlesize": 8.5,
    "axes.labelsize": 8.0,
    "legend.fontsize": 7.0,
}


# --------------------------------------------------------------------------------------------------
# Computations behind the figures


def segment_plane_basis(g0: ArrayLike, g_end: ArrayLike) -> NDArray[np.float64]:
    """Orthonormal basis (2, 3) of the plane containing the segment G0-G(N-1) and the L* direction.

    The first vector points from G0 to G(N-1); the second is the L* axis with its component along
    the segment removed (the a* axis when the segment is parallel to L*). Every reference Gn lies
    on the line through G0 along the first vector.

    Examples
    --------
    >>> segment_plane_basis([50, 0, 0], [50, 3, 4]).round(6).tolist()
    [[0.0, 0.6, 0.8], [1.0, 0.0, 0.0]]
    """
    g0 = np.asarray(g0, dtype=np.float64)
    direction = np.asarray(g_end, dtype=np.float64) - g0
    norm = float(np.linalg.norm(direction))
    if norm == 0.0:
        raise InputError("segment_plane_basis: G0 and G(N-1) coincide; the segment has no direction")
    s = direction / norm
    for axis in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        v = axis - (axis @ s) * s
        if np.linalg.norm(v) > 1e-9:
            return np.array([s, v / np.linalg.norm(v)])
    raise AssertionError("unreachable: L* and a* cannot both be parallel to one direction")


def tolerance_section(
    center_lab: ArrayLike,
    tolerance: float = 3.0,
    basis: ArrayLike = AB_PLANE,
    n_angles: int = 180,
    xtol: float = 1e-12,
) -> NDArray[np.float64]:
    """Section of the surface dE00(center, x) = tolerance with a plane through the centre.

    For each direction ``u = cos(phi) e1 + sin(phi) e2`` of the plane (``phi`` evenly spaced over a
    full turn) the radius r with dE00(center, center + r u) = tolerance is found in the first
    bracket where dE00 crosses the tolerance going outwards (a coarse scan, then regula falsi with
    the Illinois modification run on all directions at once), so the curve bounds the region of
    colours that are seen as the centre's colour, even where CIEDE2000 is not monotonic along a ray.

    Parameters
    ----------
    center_lab
        The reference colour Gn, L*a*b* (3,).
    tolerance
        dE00 of the boundary (> 0); 3.0 in the paper (CGATS).
    basis
        Two orthonormal directions (2, 3) spanning the plane; :data:`AB_PLANE` (a*, b* at
        L* = L*(Gn)) by default, or :func:`segment_plane_basis`.
    n_angles
        Number of vertices of the closed curve (the first is not repeated at the end).
    xtol
        Absolute tolerance on the radius.

    Returns
    -------
    numpy.ndarray
        Vertices in L*a*b*, shape (n_angles, 3).

    Examples
    --------
    >>> g = [50.0, -30.0, 40.0]
    >>> curve = tolerance_section(g, 3.0, n_angles=8)
    >>> [round(float(v), 9) for v in delta_e00(g, curve)][:3]
    [3.0, 3.0, 3.0]
    >>> radii = np.linalg.norm(curve - g, axis=1)
    >>> bool(radii.max() / radii.min() > 1.5)  # not a circle: stretched along the chroma direction
    True
    """
    center = np.asarray(center_lab, dtype=np.float64)
    basis = np.asarray(basis, dtype=np.float64)
    if center.shape != (3,) or not np.all(np.isfinite(center)):
        raise InputError(f"tolerance_section: center_lab must be 3 finite numbers, got {center.tolist()}")
    if basis.shape != (2, 3):
        raise InputError(f"tolerance_section: basis must have shape (2, 3), got {basis.shape}")
    if not (tolerance > 0 and math.isfinite(tolerance)):
        raise InputError(f"tolerance_section: tolerance must be a finite number > 0, got {tolerance!r}")
    if n_angles < 3:
        raise InputError(f"tolerance_section: n_angles must be >= 3, got {n_angles}")
    phi = np.linspace(0.0, 2.0 * math.pi, int(n_angles), endpoint=False)
    directions = np.cos(phi)[:, None] * basis[0] + np.sin(phi)[:, None] * basis[1]
    low, high = _first_crossing_brackets(center, directions, tolerance)
    radius = _illinois_radii(center, directions, tolerance, low, high, xtol)
    return center + radius[:, None] * directions


def _first_crossing_brackets(center: NDArray[np.float64], directions: NDArray[np.float64],
                             tolerance: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Radii ``low < high`` along every direction bracketing where dE00 first reaches ``tolerance``.

    A coarse scan outwards in steps of tolerance/8, a chunk of radii at a time, until every
    direction has crossed the tolerance. dE00 per unit Lab distance is at least ~1/6 for real
    colours, so radii stay below ~6x the tolerance; give up at 40x.
    """
    step = tolerance / 8.0
    chunk = 48
    low = np.full(len(directions), np.nan)
    high = np.full(len(directions), np.nan)
    start = 0
    while np.isnan(high).any():
        if start * step >= 40.0 * tolerance:
            raise InputError(
                f"tolerance_section: dE00 {tolerance:g} is not reached within {40 * tolerance:g} Lab units of "
                f"{center.tolist()}"
            )
        todo = np.flatnonzero(np.isnan(high))
        radii_scan = step * np.arange(start + 1, start + chunk + 1)
        points = center + radii_scan[None, :, None] * directions[todo, None, :]
        crossed = delta_e00(center, points) >= tolerance
        hit = crossed.any(axis=1)
        k = np.argmax(crossed, axis=1)
        high[todo[hit]] = radii_scan[k[hit]]
        low[todo[hit]] = radii_scan[k[hit]] - step
        start += chunk
    return low, high


def _illinois_radii(center: NDArray[np.float64], directions: NDArray[np.float64], tolerance: float,
                    low: NDArray[np.float64], high: NDArray[np.float64], xtol: float) -> NDArray[np.float64]:
    """The radius of the crossing in every bracket ``[low, high]``.

    Regula falsi with the Illinois modification, on every direction at once: the bracket holds the
    first crossing and shrinks around it superlinearly (about ten evaluations instead of one
    brentq per direction, or ~40 halvings).
    """
    def excess(radius: NDArray[np.float64]) -> NDArray[np.float64]:
        return delta_e00(center, center + radius[:, None] * directions) - tolerance

    f_low, f_high = excess(low), excess(high)
    side = np.zeros(len(directions))
    radius = high.copy()
    for _ in range(200):
        span = f_high - f_low
        secant = high - f_high * (high - low) / np.where(span == 0.0, 1.0, span)
        radius = np.where((span == 0.0) | ~((secant >= low) & (secant <= high)), 0.5 * (low + high), secant)
        f_radius = excess(radius)
        if np.all(np.abs(f_radius) <= 1e-13 * tolerance) or np.all(high - low <= xtol):
            break
        upper = f_radius >= 0.0
        f_low = np.where(upper & (side == -1), 0.5 * f_low, f_low)  # Illinois: halve the stale end
        f_high = np.where(~upper & (side == 1), 0.5 * f_high, f_high)
        high, f_high = np.where(upper, radius, high), np.where(upper, f_radius, f_high)
        low, f_low = np.where(upper, low, radius), np.where(upper, f_low, f_radius)
        side = np.where(upper, -1, 1)
    return radius


def _feasible(lengths_mm: NDArray[np.float64], labs: NDArray[np.float64], levels: int, tolerance: float) -> bool:
    from grasspixel.mapping import color_scale_mapping

    try:
        return bool(color_scale_mapping(lengths_mm, labs, levels=levels, tolerance=tolerance).feasible)
    except GrassPixelError:
        return False  # e.g. more levels than the series can hold: not achievable


def levels_achievable(
    lengths_mm: ArrayLike, labs: ArrayLike, tolerance: float = 3.0, max_levels: int = MAX_LEVELS
) -> int:
    """Largest number of levels N (2 <= N <= max_levels) whose colour-scale mapping is feasible.

    Runs :func:`grasspixel.mapping.color_scale_mapping` for N = 2, ..., ``max_levels`` and returns
    the largest feasible N (feasibility need not be monotonic in N: a level's list can be empty for
    one N and not for a larger one, so every N is tried). Returns 1 when not even two levels can be
    told apart (dE00 between the ends within the tolerance): the pixel then shows one colour.

    Parameters
    ----------
    lengths_mm
        Green-grass lengths (n,), n >= 3.
    labs
        L*a*b* per length (n, 3).
    tolerance
        Colour tolerance dE00 (3.0 in the paper).
    max_levels
        Largest N tried (>= 2).

    Returns
    -------
    int

    Examples
    --------
    >>> lengths = np.linspace(0.0, 15.0, 61)
    >>> labs = np.stack([np.linspace(40.0, 60.0, 61), np.zeros(61), np.zeros(61)], axis=1)
    >>> levels_achievable(lengths, labs, 3.0)   # dE00(ends) = 20, but S_L shrinks the steps near the ends
    6
    """
    lengths = np.asarray(lengths_mm, dtype=np.float64)
    labs = np.asarray(labs, dtype=np.float64)
    if int(max_levels) < 2:
        raise InputError(f"levels_achievable: max_levels must be >= 2, got {max_levels!r}")
    best = 1
    for levels in range(2, int(max_levels) + 1):
        if _feasible(lengths, labs, levels, float(tolerance)):
            best = levels
    return best


def viewpoint_map_rows(
    series: Mapping[tuple[str, float, float], LabSeries], tolerance: float = 3.0, max_levels: int = MAX_LEVELS
) -> list[dict]:
    """Per viewpoint: dE00 between the shortest and longest length and the levels achievable.

    Returns a list of ``{"environment", "distance_m", "angle_deg", "delta_e_ends",
    "levels_achievable"}`` in the order of ``series``; series with fewer than 3 lengths get
    ``levels_achievable`` None.
    """
    rows = []
    for key, s in series.items():
        ends = float(delta_e00(s.labs[0], s.labs[-1]))
        levels = levels_achievable(s.lengths_mm, s.labs, tolerance, max_levels) if s.lengths_mm.size >= 3 else None
        rows.append({"environment": key[0], "distance_m": key[1], "angle_deg": key[2],
                     "delta_e_ends": ends, "levels_achievable": levels})
    return rows


# --------------------------------------------------------------------------------------------------
# Rendering


@dataclass(frozen=True)
class RenderedFigure:
    """A figure rendered to bytes, ready to be written and embedded.

    Attributes
    ----------
    name
        File stem under ``figures/`` (``fig8_iso3664``, ...).
    title, caption
        For the report.
    png, svg
        The encoded images.
    """

    name: str
    title: str
    caption: str
    png: bytes
    svg: bytes


def render_figure(fig: Figure, dpi: int = 110) -> tuple[bytes, bytes]:
    """Render a figure to (PNG bytes, SVG bytes), deterministically.

    Examples
    --------
    >>> fig = Figure(figsize=(2, 1)); _ = fig.add_subplot().plot([0, 1], [0, 1])
    >>> a, b = render_figure(fig), render_figure(fig)
    >>> a == b, a[0][:4] == b"\\x89PNG", b"<svg" in a[1]
    (True, True, True)
    """
    with matplotlib.rc_context(_RC):
        png, svg = io.BytesIO(), io.BytesIO()
        fig.savefig(png, format="png", dpi=dpi, metadata={"Software": None})
        # The layout computed for the PNG holds for the SVG (same size in inches): freeze it
        # rather than solve the constrained layout a second time.
        engine = fig.get_layout_engine()
        fig.set_layout_engine("none")
        fig.savefig(svg, format="svg", metadata={"Date": None, "Creator": None})
        fig.set_layout_engine(engine)
    return png.getvalue(), svg.getvalue()


def write_figure(figure: RenderedFigure, folder: str | os.PathLike) -> tuple[Path, Path]:
    """Write ``figure`` as ``folder/<name>.png`` and ``.svg``, each atomically."""
    paths = []
    for suffix, data in ((".png", figure.png), (".svg", figure.svg)):
        path = Path(folder) / f"{figure.name}{suffix}"
        with atomic_path(path) as tmp:
            tmp.write_bytes(data)
        paths.append(path)
    return paths[0], paths[1]


def new_figure(width_in: float, height_in: float, layout: str | None = "constrained") -> Figure:
    """A figure; ``layout=None`` for figures laid out by hand (constrained layout is the main cost
    of rendering the many small per-viewpoint figures)."""
    with matplotlib.rc_context(_RC):
        return Figure(figsize=(width_in, height_in), layout=layout)


def _lab_display_rgb(labs: NDArray[np.float64]) -> NDArray[np.float64]:
    """sRGB-encoded display colours of Lab values (clipped), for patches beside the data."""
    linear = np.clip(acescg_to_srgb_linear(lab_to_acescg(labs)), 0.0, 1.0)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * np.power(linear, 1 / 2.4) - 0.055)


# --------------------------------------------------------------------------------------------------
# Fig. 8


def _grid(keys: Iterable[tuple[str, float, float]]) -> tuple[list[float], list[float]]:
    keys = list(keys)
    return sorted({k[1] for k in keys}), sorted({k[2] for k in keys})


#: Size of one Fig. 8 panel (inches): at the report's fonts (``_RC``), four ticks per axis and the
#: end lengths as markers, no text in one panel reaches another's (tests/test_report_outputs.py).
LAB_PANEL_WIDTH_IN = 3.4
LAB_PANEL_HEIGHT_IN = 3.2
#: Ticks per axis of a Fig. 8 panel: more crowd the short a* and b* axes of a 3-D panel.
LAB_TICKS_PER_AXIS = 4


def lab_3d_size_in(n_distances: int, n_angles: int) -> tuple[float, float]:
    """Width and height (inches) of Fig. 8 for a grid of panels: a fixed size per panel, plus the
    title and the legend row, so that labels keep their room however many panels there are.

    Examples
    --------
    >>> lab_3d_size_in(3, 4)
    (10.4, 13.7)
    """
    columns, rows = max(int(n_distances), 1), max(int(n_angles), 1)
    return round(LAB_PANEL_WIDTH_IN * columns + 0.2, 2), round(LAB_PANEL_HEIGHT_IN * rows + 0.9, 2)


def figure_lab_3d(
    environment: str,
    cg: Mapping[tuple[str, float, float], LabSeries],
    real: Mapping[tuple[str, float, float], LabSeries],
) -> Figure:
    """Fig. 8-like: 3D L*a*b* plots of the CG (red) and reference (blue) series of one environment.

    One panel per viewpoint, rows by angle and columns by distance; axes a*, b*, L* (L* up); the
    shortest length marked with a square, the longest with a triangle (the legend and the caption
    give the lengths: text beside a point in 3-D lands on the tick labels). The size comes from the
    number of panels (:func:`lab_3d_size_in`).
    """
    from matplotlib.ticker import MaxNLocator

    keys = [k for k in [*cg, *real] if k[0] == environment]
    distances, angles = _grid(keys)
    has_real = any(k[0] == environment for k in real)
    with matplotlib.rc_context(_RC):
        fig = new_figure(*lab_3d_size_in(len(distances), len(angles)))
        for row, angle in enumerate(angles):
            for col, distance in enumerate(distances):
                key = (environment, distance, angle)
                ax = fig.add_subplot(len(angles), len(distances), row * len(distances) + col + 1, projection="3d")
                ax.set_title(f"d = {distance:g} m, theta = {angle:g} deg")
                if cg.get(key) is None and real.get(key) is None:
                    ax.set_axis_off()
                    ax.text2D(0.5, 0.5, "no data", transform=ax.transAxes, ha="center")
                    continue
                for series_map, color, label in ((cg, CG_COLOR, "CG"), (real, REAL_COLOR, "reference")):
                    s = series_map.get(key)
                    if s is None:
                        continue
                    L, a, b = s.labs[:, 0], s.labs[:, 1], s.labs[:, 2]
                    ax.plot(a, b, L, "-o", color=color, markersize=2.5, linewidth=1.0, label=label)
                    for index, marker, end in ((0, "s", "shortest"), (-1, "^", "longest")):
                        ax.plot([a[index]], [b[index]], [L[index]], marker, color=color, markersize=5.5,
                                markeredgecolor="black", markeredgewidth=0.5,
                                label=f"{end} ({s.lengths_mm[index]:.2f} mm)" if label == "CG" or cg.get(key) is None
                                else None)
                for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
                    axis.set_major_locator(MaxNLocator(LAB_TICKS_PER_AXIS))
                ax.set_xlabel("a*")
                ax.set_ylabel("b*")
                ax.set_zlabel("L*", labelpad=-1)
                ax.set_box_aspect(None, zoom=0.86)  # keeps the L* label inside the panel
                ax.tick_params(labelsize=6)
        _lab_legend(fig)
        drawn = "CG (red), reference (blue)" if has_real else "CG (red); no reference"
        fig.suptitle(f"L*a*b* of the grass pixel per green-grass length, {environment}: {drawn}")
    return fig


def _lab_legend(fig: Figure) -> None:
    """One legend below the panels: each series and end marker once (the end lengths of the first
    panel that draws them; the caption gives their range over the panels)."""
    handles, labels, kinds = [], [], set()
    for ax in fig.axes:
        for handle, text in zip(*ax.get_legend_handles_labels()):
            kind = text.split(" (")[0]
            if kind not in kinds:
                kinds.add(kind)
                handles.append(handle)
                labels.append(text)
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=len(labels))


# --------------------------------------------------------------------------------------------------
# Fig. 10a


def level_color(level: int, levels: int) -> tuple[float, float, float, float]:
    """The colour of level ``level`` of ``levels`` in every figure (viridis)."""
    return matplotlib.colormaps["viridis"](level / max(levels - 1, 1))


def figure_mapping(
    title: str,
    series: LabSeries,
    mapping: Mapping,
    chosen_lengths_mm: Sequence[float | None],
    tolerance: float,
    series_label: str = "reference",
    n_angles: int = 120,
) -> Figure:
    """Fig. 10a-like: a series with its references Gn, tolerance regions and the chosen lengths.

    Parameters
    ----------
    title
        Panel title (the viewpoint).
    series
        The series the mapping was made on (the reference series when there is one, as in the
        paper; otherwise the CG series).
    mapping
        That series' mapping in the ``grasspixel map`` JSON format (``levels_detail`` with
        ``reference_lab`` and ``lengths_mm`` per level).
    chosen_lengths_mm
        Per level, the length chosen by the CG mapping (None where it has none); drawn as red dots
        at the series' Lab at that length.
    tolerance
        dE00 of the tolerance regions.

    Left: the a*b* plane, with each region's section at L* = L*(Gn). Right: the plane containing
    G0-G(N-1) and the L* direction (coordinates relative to G0), with each region's section in that
    plane. Series points are projected orthogonally onto each plane; candidates of level n (lengths
    within the tolerance of Gn) are ringed in level n's colour.
    """
    details = sorted(mapping["levels_detail"], key=lambda d: int(d["level"]))
    references = np.array([d["reference_lab"] for d in details], dtype=np.float64)
    levels = len(details)
    # A series whose ends have one colour (a crop the green never reaches) has no segment: its
    # second panel falls back to the a*-L* plane instead of failing the report.
    moving = bool(np.linalg.norm(references[-1] - references[0]) > 0.0)
    basis_segment = segment_plane_basis(references[0], references[-1]) if moving else np.array(
        [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    labs = series.labs
    lengths = series.lengths_mm

    def lab_at(length: float) -> NDArray[np.float64] | None:
        match = np.flatnonzero(np.isclose(lengths, length, atol=1e-6))
        return labs[match[0]] if match.size else None

    planes = (
        ("a*b* plane (section at L* of each Gn)", AB_PLANE, np.zeros(3), ("a*", "b*")),
        ("plane of G0-G(N-1) and L*", basis_segment, references[0],
         ("along G0 -> G(N-1) [Lab units]", "across, toward +L* [Lab units]")) if moving else
        ("a*-L* plane (G0 = G(N-1): no colour change)", basis_segment, references[0],
         ("a* - a*(G0)", "L* - L*(G0)")),
    )
    with matplotlib.rc_context(_RC):
        fig = new_figure(9.0, 4.2, layout=None)
        fig.subplots_adjust(left=0.065, right=0.985, bottom=0.11, top=0.87, wspace=0.2)
        for index, (plane_title, basis, origin, (xlabel, ylabel)) in enumerate(planes):
            ax = fig.add_subplot(1, 2, index + 1)

            def project(points: NDArray[np.float64], basis=basis, origin=origin) -> NDArray[np.float64]:
                return (np.atleast_2d(points) - origin) @ basis.T

            xy = project(labs)
            ax.plot(xy[:, 0], xy[:, 1], "-", color="0.6", linewidth=0.8, zorder=1)
            ax.scatter(xy[:, 0], xy[:, 1], s=14, c=_lab_display_rgb(labs), edgecolors="0.3", linewidths=0.5,
                       zorder=3, label=f"{series_label} Lab per length")
            _draw_levels(ax, project, details, references, lab_at, tolerance, basis, n_angles)
            _draw_chosen(ax, project, chosen_lengths_mm, lab_at)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.set_title(plane_title)
            ax.grid(True, linewidth=0.3)
            if index == 0:
                ax.legend(loc="best")
        verdict = "" if mapping.get("feasible", True) else " (mapping impossible)"
        fig.suptitle(f"Colour-scale mapping, {title}: {series_label} series, {levels} levels, "
                     f"tolerance dE00 {tolerance:g}{verdict}")
    return fig


def _draw_levels(ax, project, details: Sequence[Mapping], references: NDArray[np.float64], lab_at,
                 tolerance: float, basis: NDArray[np.float64], n_angles: int) -> None:
    """Each level's tolerance section, its reference Gn and its candidates (ringed in its colour)."""
    levels = len(details)
    for n, detail in enumerate(details):
        color = level_color(n, levels)
        curve = project(tolerance_section(references[n], tolerance, basis, n_angles=n_angles))
        closed = np.vstack([curve, curve[:1]])
        ax.plot(closed[:, 0], closed[:, 1], "-", color=REAL_COLOR, linewidth=0.9, zorder=2,
                label=f"dE00 = {tolerance:g} around Gn" if n == 0 else None)
        ref_xy = project(references[n])[0]
        ax.plot(ref_xy[0], ref_xy[1], "x", color="black", markersize=7, mew=1.5, zorder=5,
                label="references Gn" if n == 0 else None)
        ax.annotate(f"G{n}", ref_xy, textcoords="offset points", xytext=(5, 5), fontsize=7)
        candidates = [lab_at(float(v)) for v in detail.get("lengths_mm", [])]
        candidates = [c for c in candidates if c is not None]
        if candidates:
            cxy = project(np.array(candidates))
            ax.scatter(cxy[:, 0], cxy[:, 1], s=70, facecolors="none", edgecolors=[color], linewidths=1.1,
                       zorder=4, label="candidates of a level" if n == 0 else None)


def _draw_chosen(ax, project, chosen_lengths_mm: Sequence[float | None], lab_at) -> None:
    """The lengths the CG mapping chose, as red dots at the series' Lab at those lengths."""
    chosen = [(n, lab_at(float(v))) for n, v in enumerate(chosen_lengths_mm) if v is not None]
    chosen = [(n, c) for n, c in chosen if c is not None]
    if chosen:
        cxy = project(np.array([c for _, c in chosen]))
        ax.scatter(cxy[:, 0], cxy[:, 1], s=22, c=CG_COLOR, zorder=6, label="chosen length (CG)")
        for (n, _), point in zip(chosen, cxy):
            ax.annotate(f"{chosen_lengths_mm[n]:.2f} mm", point, textcoords="offset points",
                        xytext=(5, -9), fontsize=6, color=CG_COLOR)


# --------------------------------------------------------------------------------------------------
# Fig. 10b/c


def figure_image_strip(title: str, images: Sequence[tuple[int, float, NDArray]]) -> Figure:
    """Fig. 10b/c-like: the window images at the chosen length of each level, side by side.

    Parameters
    ----------
    title
        The viewpoint.
    images
        ``(level, length_mm, image)`` per level, images as arrays (h, w, 3 or 4) in display values.
    """
    with matplotlib.rc_context(_RC):
        fig = new_figure(1.7 * max(len(images), 1) + 0.3, 2.2, layout=None)
        fig.subplots_adjust(left=0.02, right=0.98, bottom=0.04, top=0.7, wspace=0.08)
        for i, (level, length, image) in enumerate(images):
            ax = fig.add_subplot(1, len(images), i + 1)
            ax.imshow(image, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"level {level}\n{length:.2f} mm")
        fig.suptitle(f"Rendered pixel at the chosen lengths, {title}")
    return fig


# --------------------------------------------------------------------------------------------------
# Viewpoint map


def figure_viewpoint_map(environment: str, rows_by_source: Mapping[str, Sequence[dict]], tolerance: float) -> Figure:
    """Viewpoint map of one environment: dE00 between the ends and the levels achievable.

    Parameters
    ----------
    environment
        The environment.
    rows_by_source
        ``{"CG": rows, "reference": rows}`` (any labels) with rows of :func:`viewpoint_map_rows`.
    tolerance
        The tolerance the levels were counted at.

    One row of two annotated heatmaps per source: rows of each map are angles, columns distances
    (as in Table 3).
    """
    sources = [(label, [r for r in rows if r["environment"] == environment]) for label, rows in rows_by_source.items()]
    sources = [(label, rows) for label, rows in sources if rows]
    # One colour scale per quantity for every source, so that CG and reference maps compare.
    ends = [r["delta_e_ends"] for _, rows in sources for r in rows]
    counts = [r["levels_achievable"] for _, rows in sources for r in rows if r["levels_achievable"] is not None]
    limits = {
        "delta_e_ends": (min(ends, default=0.0), max(max(ends, default=1.0), min(ends, default=0.0) + 1e-9)),
        "levels_achievable": (1, max(max(counts, default=2), 2)),
    }
    with matplotlib.rc_context(_RC):
        fig = new_figure(8.0, 2.6 * max(len(sources), 1) + 0.4)
        for s, (label, rows) in enumerate(sources):
            distances = sorted({r["distance_m"] for r in rows})
            angles = sorted({r["angle_deg"] for r in rows})
            for c, (column, name, cmap, fmt) in enumerate((
                ("delta_e_ends", "dE00 between shortest and longest length", "viridis", "{:.1f}"),
                ("levels_achievable", f"levels achievable at dE00 {tolerance:g}", "cividis", "{:d}"),
            )):
                grid = np.full((len(angles), len(distances)), np.nan)
                for r in rows:
                    if r[column] is not None:
                        grid[angles.index(r["angle_deg"]), distances.index(r["distance_m"])] = r[column]
                ax = fig.add_subplot(len(sources), 2, 2 * s + c + 1)
                vmin, vmax = limits[column]
                image = ax.imshow(grid, cmap=cmap, aspect="auto", vmin=vmin, vmax=vmax)
                for i in range(len(angles)):
                    for j in range(len(distances)):
                        value = grid[i, j]
                        text = "-" if not np.isfinite(value) else fmt.format(int(value) if fmt == "{:d}" else value)
                        dark = np.isfinite(value) and value < (vmin + vmax) / 2
                        ax.text(j, i, text, ha="center", va="center", fontsize=8, color="white" if dark else "black")
                ax.set_xticks(range(len(distances)), [f"{d:g}" for d in distances])
                ax.set_yticks(range(len(angles)), [f"{a:g}" for a in angles])
                ax.set_xlabel("distance d [m]")
                ax.set_ylabel("angle theta [deg]")
                ax.set_title(f"{label}: {name}")
                fig.colorbar(image, ax=ax, shrink=0.85)
        fig.suptitle(f"Viewpoint map, {environment}")
    return fig


def figure_seat_map(environment: str, rows: Sequence[Any], shared_max_delta_e: float | None = None) -> Figure:
    """Seat map of one environment's audience: a plan view, the pixel (display) at the origin.

    Parameters
    ----------
    environment
        The environment (the title).
    rows
        Its seats, :class:`grasspixel.tables.AudienceRow` (``distance_m``, ``angle_deg``,
        ``eye_height_m``, ``shared_max_delta_e``).
    shared_max_delta_e
        The shared table's worst error over all seats, for the title (None: left out).

    Each seat is a marker at ``(d cos theta, d sin theta)`` (theta 0 on +x, across the slits; 90 on
    +y, along them, as the camera), coloured by the largest dE00 of the shared table there; seats
    that differ only in eye height share a place and are drawn as concentric markers, the lowest
    eyes largest, each labelled with its eye height.
    """
    with matplotlib.rc_context(_RC):
        fig = new_figure(6.4, 5.4)
        ax = fig.add_subplot(1, 1, 1)
        errors = [r.shared_max_delta_e for r in rows]
        low, high = min(errors, default=0.0), max(errors, default=1.0)
        heights = sorted({r.eye_height_m for r in rows})
        order = sorted(rows, key=lambda r: r.eye_height_m)  # the lowest eyes first, so the largest below
        x = [r.distance_m * math.cos(math.radians(r.angle_deg)) for r in order]
        y = [r.distance_m * math.sin(math.radians(r.angle_deg)) for r in order]
        sizes = [60 + 160 * (len(heights) - 1 - heights.index(r.eye_height_m)) / max(1, len(heights) - 1) for r in order]
        points = ax.scatter(x, y, c=[r.shared_max_delta_e for r in order], s=sizes, cmap="magma_r", vmin=low,
                            vmax=max(high, low + 1e-9), edgecolors="black", linewidths=0.6, zorder=3)
        if len(heights) > 1:
            for xi, yi, r in zip(x, y, order):
                ax.annotate(f"{r.eye_height_m:g} m", (xi, yi), textcoords="offset points",
                            xytext=(7, 4 + 9 * heights.index(r.eye_height_m)), fontsize=7)
        ax.scatter([0.0], [0.0], marker="s", s=80, color="#2ca02c", edgecolors="black", zorder=4)
        ax.annotate("display", (0.0, 0.0), textcoords="offset points", xytext=(6, -12), fontsize=8)
        reach = max([abs(v) for v in x + y] + [1.0]) * 1.15
        ax.set_xlim(-0.1 * reach if min(x + [0.0]) >= 0 else -reach, reach)
        ax.set_ylim(-0.1 * reach if min(y + [0.0]) >= 0 else -reach, reach)
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x [m] (theta = 0: across the slits)")
        ax.set_ylabel("y [m] (theta = 90: along the slits)")
        fig.colorbar(points, ax=ax, shrink=0.85, label="largest dE00 with the shared table")
        title = f"Seat map, {environment}"
        if shared_max_delta_e is not None:
            title += f" (worst seat {shared_max_delta_e:.2f})"
        ax.set_title(title)
    return fig


# --------------------------------------------------------------------------------------------------
# All figures of a results directory


@dataclass
class FigureSet:
    """The report's figures (rendered) and the data behind the viewpoint map.

    Attributes
    ----------
    lab_3d, mapping, strips, viewpoint_map
        Rendered figures per section, in report order.
    viewpoint_rows
        ``{"CG": rows, "reference": rows}`` of :func:`viewpoint_map_rows` (reference only when
        there are reference series).
    notes
        Sentences per section about figures that could not be drawn (missing images, ...).
    """

    lab_3d: list[RenderedFigure]
    mapping: list[RenderedFigure]
    strips: list[RenderedFigure]
    viewpoint_map: list[RenderedFigure]
    viewpoint_rows: dict[str, list[dict]]
    notes: dict[str, list[str]]
    shape: list[RenderedFigure] = field(default_factory=list)
    audience: list[RenderedFigure] = field(default_factory=list)

    def all(self) -> list[RenderedFigure]:
        """Every figure, in report order."""
        return [*self.lab_3d, *self.mapping, *self.strips, *self.viewpoint_map, *self.audience, *self.shape]


def slug(key: tuple[str, float, float]) -> str:
    """The file-name stem of a viewpoint's figures, ``<environment>_d<DD.DD>_t<TT.TT>``, zero-padded
    as the images are (:func:`grasspixel.tables.viewpoint_stem`), with a file-name-safe environment.

    Examples
    --------
    >>> slug(("iso3664", 1.0, 30.0))
    'iso3664_d01.00_t30.00'
    """
    environment, distance, angle = key
    return viewpoint_stem(_safe_name(environment), distance, angle)


def figure_label(key: tuple[str, float, float]) -> str:
    """A viewpoint's title in the figures."""
    return f"{key[0]}, d = {key[1]:g} m, theta = {key[2]:g} deg"


def safe_name(text: str) -> str:
    """A file-name-safe form of an environment name; names that had to change get a short hash of
    the original so that two names never share a figure file ("a&b" vs "a<b")."""
    safe = "".join(ch if (ch.isascii() and ch.isalnum()) or ch in "-_." else "-" for ch in text)
    if safe != text:
        safe += "-" + hashlib.sha1(text.encode("utf-8")).hexdigest()[:6]
    return safe


_safe_name = safe_name  # the name the figure builders use


def chosen_lengths(mapping: Mapping | None) -> list[float | None]:
    """Per level, the chosen length (``best_length_mm``) of a mapping entry (None when empty)."""
    if not mapping:
        return []
    details = sorted(mapping["levels_detail"], key=lambda d: int(d["level"]))
    return [None if d.get("best_length_mm") is None else float(d["best_length_mm"]) for d in details]


def _read_image(path: Path) -> NDArray:
    import imageio.v3 as iio

    image = np.asarray(iio.imread(path))
    if image.ndim == 2:
        image = np.stack([image] * 3, axis=-1)
    if image.dtype.kind in "ui":
        image = image.astype(np.float64) / np.iinfo(image.dtype).max
    return np.clip(image[..., :3], 0.0, 1.0)


# --------------------------------------------------------------------------------------------------
# The colour curve's shape and close-ups (issue 10)


def figure_share_curves(environment: str, series_by_source: Mapping[str, Mapping[tuple[str, float, float], LabSeries]],
                        table4_lists: Mapping[int, Sequence[float]] | None = None,
                        table4_key: tuple[str, float, float] = ("classroom", 3.0, 0.0),
                        levels: int = 5) -> Figure:
    """The curve dE00(0, L) / dE00(0, L_max) over the green length L at every viewpoint of a room.

    One panel per viewpoint (rows: angle, columns: distance); dashed lines at the level shares
    n / (levels - 1). On the ``table4_key`` panel the paper's real lists of Table 4 are drawn as
    bars at their level's share, spanning the listed lengths (dots at each listed length).

    Parameters
    ----------
    environment
        The room whose viewpoints are drawn.
    series_by_source
        ``{"CG": {key: LabSeries}, "reference": {...}}``; a source may be empty.
    table4_lists
        ``{level: lengths}`` (e.g. :data:`grasspixel.mapping.shape.TABLE4_REAL_LISTS_MM`), or None.
    """
    from grasspixel.mapping.shape import share_curve

    colors = {"CG": CG_COLOR, "reference": REAL_COLOR}
    keys = sorted({k for series in series_by_source.values() for k in series if k[0] == environment})
    distances, angles = _grid(keys)
    with matplotlib.rc_context(_RC):
        fig = new_figure(1.9 * max(len(distances), 1) + 0.6, 1.55 * max(len(angles), 1) + 0.6)
        axes = fig.subplots(max(len(angles), 1), max(len(distances), 1), squeeze=False, sharex=True, sharey=True)
        for r, angle in enumerate(angles):
            for c, distance in enumerate(distances):
                ax = axes[r][c]
                key = (environment, distance, angle)
                for n in range(1, levels - 1):
                    ax.axhline(n / (levels - 1), color="0.8", lw=0.6, ls="--")
                for source, series in series_by_source.items():
                    if key not in series:
                        continue
                    s = series[key]
                    try:
                        share = share_curve(s.labs)
                    except InputError:
                        continue
                    ax.plot(s.lengths_mm, share, "-o", ms=2.0, lw=1.0, color=colors.get(source, "k"), label=source)
                if table4_lists and table4_drawn(key, table4_key, levels):
                    for level, lengths in table4_lists.items():
                        y = level / (levels - 1)
                        ax.plot([min(lengths), max(lengths)], [y, y], color="#2ca02c", lw=3.0, alpha=0.6,
                                solid_capstyle="butt", label="Table 4 (real)" if level == 1 else None)
                        ax.plot(list(lengths), [y] * len(lengths), "|", color="#2ca02c", ms=6)
                ax.set_title(f"d={distance:g} m, {angle:g} deg")
                ax.set_ylim(-0.1, 1.15)
                if r == len(angles) - 1:
                    ax.set_xlabel("green length L (mm)")
                if c == 0:
                    ax.set_ylabel("dE00(0,L)/dE00(0,max)")
        handles, labels = [], []
        for ax in np.ravel(axes):
            for h, lab in zip(*ax.get_legend_handles_labels()):
                if lab not in labels:
                    handles.append(h)
                    labels.append(lab)
        if handles:
            fig.legend(handles, labels, loc="outside lower center", ncols=len(labels))
        fig.suptitle(f"Share of the colour change over length, {environment}")
    return fig


def read_closeups(folder: str | os.PathLike) -> list[tuple[float, NDArray]]:
    """``(length_mm, image)`` of every ``closeup_<length>mm.png`` in ``folder``, by length: the
    zero-padded names (:func:`grasspixel.tables.closeup_stem`) and those of older runs (``7.5``)."""
    folder = Path(folder)
    found = []
    if not folder.is_dir():
        return found
    for path in folder.glob("closeup_*mm.png"):
        try:
            length = float(path.stem[len("closeup_"):-2])
        except ValueError:
            continue
        found.append((length, _read_image(path)))
    return sorted(found, key=lambda item: item[0])


def figure_closeups(title: str, images: Sequence[tuple[float, NDArray]]) -> Figure:
    """Close oblique pictures of the pixel (``grasspixel render --closeup``) side by side, by length."""
    with matplotlib.rc_context(_RC):
        fig = new_figure(3.2 * max(len(images), 1) + 0.2, 2.6, layout=None)
        fig.subplots_adjust(left=0.01, right=0.99, bottom=0.02, top=0.8, wspace=0.04)
        for i, (length, image) in enumerate(images):
            ax = fig.add_subplot(1, len(images), i + 1)
            ax.imshow(image, interpolation="lanczos")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{length:g} mm")
        fig.suptitle(title)
    return fig


def build_figures(results, max_levels: int = MAX_LEVELS, dpi: int = 110,
                  progress: Callable[[int, int, str], None] | None = None) -> FigureSet:
    """Draw every figure of the report from a :class:`~grasspixel.report.load.Results`.

    Nothing is written: the figures come back as bytes (see :func:`write_figure`).

    Parameters
    ----------
    results
        The results directory's contents.
    max_levels
        Largest N the viewpoint map tries.
    dpi
        Resolution of the PNG versions.
    progress
        Called as ``progress(done, total, what)`` after each step (figure or viewpoint-map count).
    """
    seated = sorted({r.environment for r in getattr(results, "audience", [])})
    drawing = _Drawing(dpi, progress, total=3 * len(results.environments) + len(results.keys) + 2 + len(seated))
    notes: dict[str, list[str]] = {}
    lab_3d = _lab_figures(results, drawing)
    mapping_figures, strips = _mapping_figures(results, drawing, notes)
    viewpoint_rows, viewpoint_figures = _viewpoint_figures(results, drawing, max_levels)
    shape = _shape_figures(results, drawing)
    return FigureSet(lab_3d, mapping_figures, strips, viewpoint_figures, viewpoint_rows, notes, shape,
                     _audience_figures(results, drawing))


def _audience_figures(results, drawing: "_Drawing") -> list[RenderedFigure]:
    """The seat map of each environment with an audience (``audience.csv``)."""
    rows = list(getattr(results, "audience", []))
    figures = []
    for environment in dict.fromkeys(r.environment for r in rows):
        seats = [r for r in rows if r.environment == environment]
        figures.append(drawing.rendered(
            figure_seat_map(environment, seats, max(r.shared_max_delta_e for r in seats)),
            f"seat_map_{_safe_name(environment)}", f"Seat map, {environment}",
            "Plan view of the seating area ([display]), the display at the origin: each seat coloured by the "
            "largest dE00 to its own targets when the one shared control table drives the display "
            "(shared_lut.csv); concentric markers are seats at one place with different eye heights.",
        ))
        drawing.step(f"seat map, {environment}")
    return figures


class _Drawing:
    """Renders figures to PNG and SVG at one resolution and counts the steps for the progress."""

    def __init__(self, dpi: int, progress: Callable[[int, int, str], None] | None, total: int) -> None:
        self.dpi = dpi
        self.progress = progress
        self.total = total
        self.done = 0

    def step(self, what: str) -> None:
        self.done += 1
        if self.progress is not None:
            self.progress(self.done, self.total, what)

    def rendered(self, fig: Figure, name: str, title: str, caption: str) -> RenderedFigure:
        png, svg = render_figure(fig, dpi=self.dpi)
        return RenderedFigure(name, title, caption, png, svg)


def _lab_figures(results, drawing: _Drawing) -> list[RenderedFigure]:
    """Fig. 8: the CG and reference Lab series of each environment in 3-D."""
    figures = []
    for environment in results.environments:
        fig = figure_lab_3d(environment, results.cg, results.real)
        figures.append(drawing.rendered(
            fig, f"fig8_{_safe_name(environment)}", f"L*a*b* series, {environment}",
            lab_3d_caption(environment, results.cg, results.real),
        ))
        drawing.step(f"Fig. 8, {environment}")
    return figures


def _series_sources(environment: str, cg: Mapping, real: Mapping) -> tuple[bool, bool]:
    """Whether the CG and the reference series have a viewpoint in ``environment``."""
    return any(k[0] == environment for k in cg), any(k[0] == environment for k in real)


def lab_3d_caption(environment: str, cg: Mapping, real: Mapping) -> str:
    """The caption of Fig. 8 of one room, from what its panels draw: the series present (a run
    without a reference has no blue curve) and the end lengths marked.

    Examples
    --------
    >>> s = LabSeries("iso3664", 1.0, 0.0, [0.0, 15.0], [[60.0, 0.0, 40.0], [45.0, -20.0, 30.0]])
    >>> lab_3d_caption("iso3664", {s.key: s}, {})
    'Each panel is one camera position. Red: CG (rendered) Lab per green-grass length; there are no reference measurements. Square: the shortest length (0.00 mm); triangle: the longest (15.00 mm).'
    """
    has_cg, has_real = _series_sources(environment, cg, real)
    drawn = []
    if has_cg:
        drawn.append("Red: CG (rendered) Lab per green-grass length")
    if has_real:
        drawn.append("blue: the reference measurements" if has_cg else "Blue: the reference measurements")
    if not has_real:
        drawn.append("there are no reference measurements")
    text = "Each panel is one camera position. " + "; ".join(drawn) + "."
    ends = _end_lengths(environment, cg, real)
    if ends is not None:
        text += f" Square: the shortest length ({ends[0]}); triangle: the longest ({ends[1]})."
    return text


def _end_lengths(environment: str, cg: Mapping, real: Mapping) -> tuple[str, str] | None:
    """The shortest and longest length of the room's series as text (ranges when they differ)."""
    series = [s for source in (cg, real) for k, s in source.items() if k[0] == environment and s.lengths_mm.size]
    if not series:
        return None

    def span(values: list[float]) -> str:
        low, high = min(values), max(values)
        return f"{low:.2f} mm" if high - low <= 1e-9 else f"{low:.2f} to {high:.2f} mm"

    return (span([float(s.lengths_mm.min()) for s in series]), span([float(s.lengths_mm.max()) for s in series]))


def _mapping_figures(results, drawing: _Drawing,
                     notes: dict[str, list[str]]) -> tuple[list[RenderedFigure], list[RenderedFigure]]:
    """Fig. 10a (the mapping of each viewpoint) and Figs. 10b-c (the rendered pixel at the length the
    CG mapping chose for each level); a note for chosen lengths without an image."""
    from grasspixel.report.load import image_path

    tolerance = results.tolerance
    mapping_figures, strips = [], []
    missing_images: list[str] = []
    for key in results.keys:
        drawing.step(f"mapping, {figure_label(key)}")
        cg_map = results.mappings["cg"].get(key)
        real_map = results.mappings["real"].get(key)
        if real_map is not None and key in results.real:
            basis_series, basis_map, label = results.real[key], real_map, "reference"
        elif cg_map is not None and key in results.cg:
            basis_series, basis_map, label = results.cg[key], cg_map, "CG"
        else:
            continue
        chosen = chosen_lengths(cg_map) if cg_map is not None else chosen_lengths(basis_map)
        chooser = "CG" if cg_map is not None else label
        fig = figure_mapping(figure_label(key), basis_series, basis_map, chosen, tolerance, series_label=label)
        mapping_figures.append(drawing.rendered(
            fig, f"fig10a_{slug(key)}", f"Colour-scale mapping, {figure_label(key)}",
            f"Dots: {label} Lab per length (filled with its colour); crosses: references Gn on the segment "
            f"G0-G(N-1) (Eq. 4); blue curves: where dE00 to Gn equals {tolerance:g}, computed, in each plane "
            "(left: the a*b* plane at the L* of Gn; right: the plane of the segment and L*). Rings: the "
            f"lengths listed for a level; red dots: the lengths the {chooser} mapping chose.",
        ))
        if cg_map is None:
            continue
        images, absent = [], []
        for level, length in enumerate(chosen_lengths(cg_map)):
            if length is None:
                continue
            path = image_path(results.directory, key[0], key[1], key[2], length)
            if path.is_file():
                images.append((level, length, _read_image(path)))
            else:
                absent.append(path.name)
        if absent:
            missing_images.extend(absent)
        if images:
            strips.append(drawing.rendered(
                figure_image_strip(figure_label(key), images), f"fig10bc_{slug(key)}",
                f"Rendered pixel per level, {figure_label(key)}",
                "The rendered window around the pixel at the length the CG mapping chose for each level "
                "(PNG previews of the linear ACEScg renders).",
            ))
    if missing_images:
        shown = ", ".join(missing_images[:6]) + (" ..." if len(missing_images) > 6 else "")
        notes.setdefault("strips", []).append(
            f"{len(missing_images)} image(s) at chosen lengths are not in images/ ({shown}); "
            "those levels are left out of the strips."
        )
    return mapping_figures, strips


def _viewpoint_figures(results, drawing: _Drawing, max_levels: int) -> tuple[dict, list[RenderedFigure]]:
    """The levels achievable per viewpoint (CG, and reference when there is one) and their maps."""
    tolerance = results.tolerance
    viewpoint_rows = {"CG": viewpoint_map_rows(results.cg, tolerance, max_levels)}
    if results.real:
        viewpoint_rows["reference"] = viewpoint_map_rows(results.real, tolerance, max_levels)
    drawing.step("levels achievable per viewpoint")
    viewpoint_figures = []
    for environment in results.environments:
        drawing.step(f"viewpoint map, {environment}")
        if not any(r["environment"] == environment for rows in viewpoint_rows.values() for r in rows):
            continue
        drawn = [label for label, rows in viewpoint_rows.items() if any(r["environment"] == environment for r in rows)]
        viewpoint_figures.append(drawing.rendered(
            figure_viewpoint_map(environment, viewpoint_rows, tolerance), f"viewpoint_map_{_safe_name(environment)}",
            f"Viewpoint map, {environment}",
            f"One row of maps per series ({' and '.join(drawn)}). In each map, rows: camera angle; columns: "
            "distance. Left: dE00 between the Lab at the shortest and the longest length (the range of colours "
            f"the pixel can show). Right: the largest number of levels N (2..{max_levels}) for which the "
            f"colour-scale mapping is feasible at tolerance {tolerance:g}.",
        ))
    return viewpoint_rows, viewpoint_figures


def _shape_figures(results, drawing: "_Drawing") -> list[RenderedFigure]:
    """The colour curve's shape per environment against Table 4, and the close-ups if any."""
    from grasspixel.mapping.shape import TABLE4_REAL_LISTS_MM, TABLE4_VIEW

    shape_figures = []
    sources = {"CG": results.cg, "reference": results.real}
    for environment in results.environments:
        shape_figures.append(drawing.rendered(
            figure_share_curves(environment, sources, TABLE4_REAL_LISTS_MM, TABLE4_VIEW, levels=results.levels),
            f"shape_{_safe_name(environment)}", f"Colour change over length, {environment}",
            share_curves_caption(environment, sources, TABLE4_VIEW, results.levels),
        ))
    closeups = read_closeups(Path(results.directory) / "closeups")
    if closeups:
        lengths = ", ".join(f"{length:g}" for length, _ in closeups)
        shape_figures.append(drawing.rendered(
            figure_closeups("Close-ups of the pixel", closeups), "closeups", "Close-ups of the pixel",
            "Close oblique renders of the pixel (grasspixel render --closeup, or a run's [report] closeups) at "
            f"the green lengths {lengths} mm.",
        ))
    return shape_figures


def share_curves_caption(environment: str, sources: Mapping[str, Mapping], table4_key: tuple[str, float, float],
                         levels: int) -> str:
    """The caption of the colour-change figure of one room, from what it draws: the series present,
    the dashed level lines, and the paper's Table 4 bars only where their panel is in this room.

    Examples
    --------
    >>> s = LabSeries("iso3664", 1.0, 0.0, [0.0, 7.5, 15.0], [[60, 0, 40], [52, -9, 35], [45, -20, 30]])
    >>> text = share_curves_caption("iso3664", {"CG": {s.key: s}, "reference": {}}, ("classroom", 3.0, 0.0), 5)
    >>> "Table 4" in text, "CG" in text, "reference" in text
    (False, True, False)
    """
    drawn = [name for name, series in sources.items() if any(k[0] == environment for k in series)]
    text = (f"dE00(0, L) / dE00(0, longest) per viewpoint ({' and '.join(drawn) or 'no'} series): where a curve "
            f"crosses the dashed lines are the lengths of levels 1 to {levels - 2}.")
    keys = {k for series in sources.values() for k in series if k[0] == environment}
    if any(table4_drawn(k, table4_key, levels) for k in keys):
        text += (f" Green bars ({table4_key[0]}, {table4_key[1]:g} m, {table4_key[2]:g} deg): the real pixel's "
                 "lists of Table 4 of the paper (the only real data on the curve's shape).")
    return text


#: Levels of the paper's colour scale (Section 5.3.1): Table 4's lists are shares n / 4 of it.
PAPER_LEVELS = 5


def table4_drawn(key: tuple[str, float, float], table4_key: tuple[str, float, float], levels: int) -> bool:
    """Whether the paper's Table 4 bars go on the panel of ``key``: its viewpoint, at the paper's
    number of levels (the lists are of levels 1 to 3 of 5; at another N their shares differ)."""
    return (int(levels) == PAPER_LEVELS and key[0] == table4_key[0] and abs(key[1] - table4_key[1]) <= 1e-9
            and abs(key[2] - table4_key[2]) <= 1e-9)
