"""Draw docs/figures/flow.png: the flow of a grasspixel run (docs/architecture.md).

Run ``python docs/figures/flow.py`` from the repository root after changing the flow; the figure is
drawn from the boxes and arrows listed here, nothing else.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyBboxPatch  # noqa: E402

#: (key, label, x, y, colour): the stages and the objects between them, in axes units (0..10, 0..7).
BOXES = [
    ("design", "design\npixel/ (Section 3.2)", 1.4, 6.2, "#e8f0d8"),
    ("room", "room, viewpoint, materials\nscene/ (Table 2)", 5.4, 6.2, "#e8f0d8"),
    ("photo", "real photos\nphotos/session.py", 8.9, 6.2, "#f6e7c8"),
    ("scene", "SceneDescription\nscene/assemble.py", 2.6, 5.0, "#e8f0d8"),
    ("service", "RenderService\nrender/service.py\ncache key, depth, frame", 2.6, 3.75, "#d8e4f0"),
    ("mitsuba", "mitsuba\nrender/engine.py", 1.3, 2.3, "#d8e4f0"),
    ("cycles", "cycles\nrender/cycles.py", 3.9, 2.3, "#d8e4f0"),
    ("measure", "measurement\nchart fit, correction, crop,\nestimator -> Lab, noise, bias", 8.0, 3.75, "#f0dcd8"),
    ("calibrate", "calibrate/\n(Eq. 3, GA, fast)", 5.4, 1.2, "#eadcf0"),
    ("mapping", "mapping/\n(Eq. 4, LUT, Table 3)", 8.0, 1.2, "#eadcf0"),
    ("report", "report/\nCSV, JSON, HTML", 9.6, 2.45, "#f2f2f2"),
]
#: (from, to, label) arrows; a label stands at the arrow's middle, the feedback's lower down.
ARROWS = [
    ("design", "scene", ""), ("room", "scene", ""), ("scene", "service", "window, spp, seed"),
    ("service", "mitsuba", ""), ("service", "cycles", ""), ("service", "measure", "linear ACEScg images"),
    ("photo", "measure", "developed image"), ("measure", "calibrate", "Lab per length"),
    ("measure", "mapping", ""), ("calibrate", "room", "scattering colours"), ("mapping", "report", ""),
]
BOX_W, BOX_H = 2.3, 0.85


def _edge(centre: tuple[float, float], towards: tuple[float, float]) -> tuple[float, float]:
    """Where the line from a box's centre towards another point leaves the box."""
    dx, dy = towards[0] - centre[0], towards[1] - centre[1]
    scale = min((BOX_W / 2 + 0.08) / abs(dx) if dx else float("inf"),
                (BOX_H / 2 + 0.08) / abs(dy) if dy else float("inf"))
    return centre[0] + dx * scale, centre[1] + dy * scale


def draw(path: Path) -> Path:
    """Draw the figure into ``path`` (PNG) and return it."""
    figure, axes = plt.subplots(figsize=(9.0, 6.0))
    axes.set_xlim(0, 10.9)
    axes.set_ylim(0.5, 6.9)
    axes.axis("off")
    centres = {}
    for key, label, x, y, colour in BOXES:
        axes.add_patch(FancyBboxPatch((x - BOX_W / 2, y - BOX_H / 2), BOX_W, BOX_H,
                                      boxstyle="round,pad=0.05", facecolor=colour, edgecolor="#555555"))
        axes.text(x, y, label, ha="center", va="center", fontsize=8)
        centres[key] = (x, y)
    for start, end, label in ARROWS:
        (x0, y0), (x1, y1) = _edge(centres[start], centres[end]), _edge(centres[end], centres[start])
        axes.annotate("", xy=(x1, y1), xytext=(x0, y0), arrowprops=dict(arrowstyle="->", color="#333333"))
        if label:
            at = 0.25 if start == "calibrate" else 0.5
            axes.text(x0 + at * (x1 - x0) + 0.08, y0 + at * (y1 - y0) + 0.08, label, ha="left" if x0 == x1 else "center",
                      fontsize=7, color="#333333")
    axes.set_title("grasspixel: one render service, one measurement", fontsize=10)
    figure.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(figure)
    return path


if __name__ == "__main__":
    print(draw(Path(__file__).with_name("flow.png")))
