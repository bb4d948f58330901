"""What a display frame writes: the picture, the controller's lengths, the pixels' check, a dE00 map.

For frame ``NAME`` (``frame`` for one image; ``frame_0000``, ``frame_0001`` ... for an animation, the
number zero-padded to at least four digits, in the order of the image files):

- ``NAME.exr``: the display's picture (its window at the picture's spp), linear ACEScg float32
  (:func:`grasspixel.render.output.write_exr`; none when the picture's spp is 0);
- ``NAME.png``: the same through the package's display transform (sRGB, mean luminance to 18 %,
  :func:`grasspixel.render.output.write_png_preview`), for looking only;
- ``lengths_SUFFIX.csv`` (``lengths.csv`` for one image): row, col, gray, length_mm, the lengths a
  display controller sets (the table's, without the length error), :func:`grasspixel.tables.write_lengths_table`;
- ``pixels_SUFFIX.csv``: each pixel's level, rendered length, measured Lab, its level's target Lab and
  dE00 between them (:func:`grasspixel.tables.display_pixels_text`);
- ``delta_e_SUFFIX.png``: that dE00 as a heat map of the display (row 0 on top), each cell labelled.

Every file goes through the atomic writers of :mod:`grasspixel.fileio`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["frame_names", "write_delta_e_map", "write_target_picture", "write_frame", "TARGET_BLOCK_PX"]

#: Side of each display pixel's square in ``target.png`` (px): an 8 x 8 display is 192 px wide.
TARGET_BLOCK_PX = 24


def frame_names(count: int) -> list[tuple[str, str]]:
    """(picture stem, table suffix) of each of ``count`` frames.

    Examples
    --------
    >>> frame_names(1), frame_names(2)
    ([('frame', '')], [('frame_0000', '_0000'), ('frame_0001', '_0001')])
    """
    if count == 1:
        return [("frame", "")]
    width = max(4, len(str(count - 1)))
    return [(f"frame_{i:0{width}d}", f"_{i:0{width}d}") for i in range(count)]


def write_delta_e_map(path: str | os.PathLike, delta_e00: Any, title: str = "") -> Path:
    """A heat map (PNG) of each display pixel's dE00 to its target, row 0 on top, values written in."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from grasspixel.fileio import atomic_path

    values = np.asarray(delta_e00, dtype=np.float64)
    rows, cols = values.shape
    figure = Figure(figsize=(1.2 + 0.5 * cols, 0.8 + 0.5 * rows), dpi=100, layout="constrained")
    axes = figure.add_subplot()
    shown = axes.imshow(values, cmap="magma", vmin=0.0, vmax=max(1.0, float(np.nanmax(values))))
    for (r, c), value in np.ndenumerate(values):
        axes.text(c, r, f"{value:.1f}", ha="center", va="center", fontsize=7, color="tab:cyan")
    axes.set_xticks(range(cols))
    axes.set_yticks(range(rows))
    axes.set_xlabel("col")
    axes.set_ylabel("row")
    if title:
        axes.set_title(title, fontsize=8)
    figure.colorbar(shown, ax=axes, label="dE00 to target")
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png", metadata={"Software": None})
    return Path(path)


def write_target_picture(path: str | os.PathLike, target_lab: Any, block_px: int = TARGET_BLOCK_PX) -> Path:
    """``target.png``: each display pixel as a square of the colour its level should show (the control
    table's target Lab, D50, through ACEScg to sRGB at the exposure where L* = 100 is white), the
    picture the rendered frame is checked against, row 0 on top.

    Examples
    --------
    >>> import tempfile, pathlib, imageio.v3 as iio
    >>> path = write_target_picture(pathlib.Path(tempfile.mkdtemp()) / "t.png", [[[100.0, 0.0, 0.0]]], 2)
    >>> iio.imread(path).tolist()
    [[[255, 255, 255], [255, 255, 255]], [[255, 255, 255], [255, 255, 255]]]
    """
    from grasspixel.color import lab_to_acescg
    from grasspixel.render.output import write_png_preview

    linear = lab_to_acescg(np.asarray(target_lab, dtype=np.float64))
    blocks = np.repeat(np.repeat(linear, int(block_px), axis=0), int(block_px), axis=1)
    return write_png_preview(path, blocks, 0.0)


def write_frame(out: str | os.PathLike, frame: Any, stem: str, suffix: str) -> list[Path]:
    """Write one :class:`grasspixel.display.render.DisplayFrame`'s files (module docstring); returns them."""
    from grasspixel.render.output import write_exr, write_png_preview
    from grasspixel.tables import DisplayPixel, PixelLength, display_pixels_text, write_lengths_table
    from grasspixel.fileio import write_text

    folder = Path(out)
    rows, cols = frame.levels.shape
    cells = [(r, c) for r in range(rows) for c in range(cols)]
    gray = frame.image.codes
    lengths = [PixelLength(r, c, int(gray[r, c]), float(frame.commanded_mm[r, c])) for r, c in cells]
    pixels = [DisplayPixel(r, c, int(gray[r, c]), int(frame.levels[r, c]), float(frame.length_mm[r, c]),
                           tuple(frame.measured_lab[r, c]), tuple(frame.target_lab[r, c]),
                           float(frame.delta_e00[r, c])) for r, c in cells]
    pictures = [] if frame.picture is None else [write_exr(folder / f"{stem}.exr", frame.picture),
                                                 write_png_preview(folder / f"{stem}.png", frame.picture, None)]
    return pictures + [
            write_lengths_table(folder / f"lengths{suffix}.csv", lengths),
            write_text(folder / f"pixels{suffix}.csv", display_pixels_text(pixels)),
            write_target_picture(folder / f"target{suffix}.png", frame.target_lab),
            write_delta_e_map(folder / f"delta_e{suffix}.png", frame.delta_e00, f"{frame.image.path.name}: dE00 "
                              f"to target, largest {float(np.max(frame.delta_e00)):.2f}")]
