"""Contact sheet of a photo session: what was measured, drawn on every photo.

One thumbnail per photo (rows: viewpoints, columns: green lengths), with

- the pixel's crop window as a white rectangle, and the crop enlarged in the top-right corner;
- the sampled (inset) area of every chart patch: green when the patch is usable, red when it is
  flagged (clipped, dark or nonuniform), so that a misplaced corner or a shadow is seen at once;
- a title with the length, the exposure of the gray patch in stops and the drift correction's mean
  residual dE00.

Thumbnails are display-referred sRGB, exposed so that the chart's middle gray lands at 18 %; they
are for looking only and never measured.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import colour
import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color import acescg_to_srgb_linear
from grasspixel.errors import InputError
from grasspixel.fileio import atomic_path

__all__ = ["SheetEntry", "display_srgb8", "downscale", "sheet_entry", "write_contact_sheet"]


def downscale(image: ArrayLike, max_width: int = 480) -> tuple[NDArray[np.float32], int]:
    """Box-average ``image`` by the smallest integer factor that makes it at most ``max_width`` wide.

    Returns the small image and the factor (image px per thumbnail px).

    Examples
    --------
    >>> small, factor = downscale(np.ones((100, 1000, 3)), 480)
    >>> small.shape, factor
    ((33, 333, 3), 3)
    """
    array = np.asarray(image, dtype=np.float32)
    factor = max(1, int(np.ceil(array.shape[1] / max_width)))
    height, width = (array.shape[0] // factor) * factor, (array.shape[1] // factor) * factor
    if factor == 1:
        return array, 1
    blocks = array[:height, :width].reshape(height // factor, factor, width // factor, factor, 3)
    return blocks.mean(axis=(1, 3)), factor


def display_srgb8(image: ArrayLike, gain: float = 1.0) -> NDArray[np.uint8]:
    """8-bit sRGB for display of a linear ACEScg image times ``gain`` (clipped to [0, 1])."""
    linear = acescg_to_srgb_linear(np.asarray(image, dtype=np.float64)) * gain
    encoded = colour.models.eotf_inverse_sRGB(np.clip(linear, 0.0, 1.0))
    return np.round(np.asarray(encoded) * 255.0).astype(np.uint8)


@dataclass(frozen=True, eq=False)
class SheetEntry:
    """One thumbnail of the sheet and what to draw on it (coordinates in thumbnail pixels)."""

    title: str
    thumbnail: NDArray[np.uint8]
    crop_px: tuple[float, float, float, float]
    crop_zoom: NDArray[np.uint8]
    sample_polygons_px: NDArray[np.float64]
    flagged: NDArray[np.bool_]


def sheet_entry(
    title: str,
    image: ArrayLike,
    crop: Sequence[int],
    sample_polygons_px: ArrayLike,
    flagged: ArrayLike,
    gain: float = 1.0,
    max_width: int = 480,
) -> SheetEntry:
    """Make a :class:`SheetEntry` from a full-resolution image and what was measured on it.

    Parameters
    ----------
    title
        Text above the thumbnail.
    image
        (h, w, 3) linear ACEScg photo.
    crop
        The pixel's window ``(x0, y0, x1, y1)`` in image pixels.
    sample_polygons_px
        (n, 4, 2) sampled patch areas in image pixels.
    flagged
        (n,) mask of flagged patches.
    gain
        Display exposure (linear factor).
    max_width
        Thumbnail width limit in pixels.
    """
    small, factor = downscale(image, max_width)
    x0, y0, x1, y1 = (int(v) for v in crop)
    full = np.asarray(image)
    zoom = full[y0:y1, x0:x1]
    if zoom.size == 0:
        raise InputError(f"crop: {tuple(crop)} is empty in an image of shape {full.shape}")
    zoom_small, _ = downscale(zoom, 160)
    return SheetEntry(
        title=title,
        thumbnail=display_srgb8(small, gain),
        crop_px=(x0 / factor, y0 / factor, x1 / factor, y1 / factor),
        crop_zoom=display_srgb8(zoom_small, gain),
        sample_polygons_px=np.asarray(sample_polygons_px, dtype=np.float64) / factor,
        flagged=np.asarray(flagged, dtype=bool),
    )


def write_contact_sheet(
    path: str | os.PathLike,
    rows: Sequence[Sequence[SheetEntry]],
    row_titles: Sequence[str] | None = None,
    title: str = "",
) -> Path:
    """Draw the entries as a grid (one row per viewpoint) and write a PNG atomically.

    Parameters
    ----------
    path
        Destination PNG.
    rows
        Entries per row; rows may differ in length.
    row_titles
        Label at the left of each row.
    title
        Sheet title.

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> image = np.full((40, 60, 3), 0.18, dtype=np.float32)
    >>> polygons = np.array([[[5, 5], [15, 5], [15, 15], [5, 15]]], dtype=float)
    >>> entry = sheet_entry("0 mm", image, (20, 10, 40, 30), polygons, [False])
    >>> out = write_contact_sheet(pathlib.Path(tempfile.mkdtemp()) / "sheet.png", [[entry]])
    >>> out.stat().st_size > 0
    True
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    if not rows or not any(rows):
        raise InputError("rows: a contact sheet needs at least one photo")
    n_rows = len(rows)
    n_cols = max(len(r) for r in rows)
    dpi = 100
    # One thumbnail pixel per output pixel: cell size in inches from the thumbnail size.
    cell_w = max(e.thumbnail.shape[1] for r in rows for e in r) / dpi
    cell_h = max(e.thumbnail.shape[0] for r in rows for e in r) / dpi
    gap_w, title_h, left, top = 0.06, 0.22, 0.3, 0.45 if title else 0.1
    width = left + n_cols * (cell_w + gap_w)
    height = top + n_rows * (cell_h + title_h) + 0.05
    figure = Figure(figsize=(width, height), dpi=dpi)
    if title:
        figure.suptitle(title, fontsize=11)
    for r, entries in enumerate(rows):
        for c in range(n_cols):
            axes = figure.add_subplot(n_rows, n_cols, r * n_cols + c + 1)
            axes.set_axis_off()
            if c == 0 and row_titles is not None:
                axes.text(-0.04, 0.5, row_titles[r], transform=axes.transAxes, rotation=90,
                          ha="right", va="center", fontsize=8)
            if c >= len(entries):
                continue
            _draw_entry(axes, entries[c])
    figure.subplots_adjust(
        left=left / width, right=1.0 - gap_w / 2 / width, bottom=0.05 / height,
        top=1.0 - (top + title_h) / height + title_h / height,
        wspace=gap_w / cell_w, hspace=title_h / cell_h,
    )
    with atomic_path(path, suffix=".png") as tmp:
        figure.savefig(tmp, format="png")
    return Path(path)


def _draw_entry(axes, entry: SheetEntry) -> None:
    """One cell of the sheet: the thumbnail, its patch samples (red: flagged), the crop and its zoom."""
    from matplotlib.patches import Polygon, Rectangle

    axes.imshow(entry.thumbnail, interpolation="nearest")
    for polygon, bad in zip(entry.sample_polygons_px, entry.flagged):
        axes.add_patch(Polygon(polygon - 0.5, closed=True, fill=False, linewidth=0.6,
                               edgecolor="#ff3030" if bad else "#30ff60"))
    x0, y0, x1, y1 = entry.crop_px
    axes.add_patch(Rectangle((x0 - 0.5, y0 - 0.5), x1 - x0, y1 - y0, fill=False,
                             linewidth=0.9, edgecolor="white"))
    zoom = axes.inset_axes((0.72, 0.62, 0.27, 0.36))
    zoom.imshow(entry.crop_zoom, interpolation="nearest")
    zoom.set_xticks([])
    zoom.set_yticks([])
    for spine in zoom.spines.values():
        spine.set_edgecolor("white")
    axes.set_title(entry.title, fontsize=8, pad=2)
