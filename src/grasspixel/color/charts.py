"""Colour checker charts: datasheet L*a*b*, printed geometry and reference ACEScg reflectances.

Two charts are supported, each with 24 patches in a 4 x 6 grid (card held landscape, row 0 at the
top):

- ``"spydercheckr24"``: Datacolor SpyderCheckr 24 (SCK200, 2018 and later print), the chart of the
  paper (Section 5.1.1). L*a*b* (D50, 2 degree) from Datacolor's data sheet as recorded in
  darktable's chart definitions; 26 mm patches, 5 mm gutters, 8 mm border (197 x 135 mm printed area).
- ``"colorchecker-classic"``: X-Rite ColorChecker Classic 24, colour-science's
  "ColorChecker24 - After November 2014" values. Its geometry (40 mm patches, 5 mm gutters on a
  279.4 x 215.9 mm card) is approximate: measurements only use patch centres and an inset of each
  patch, which tolerate it.

The renderer's chart texture and the colour-correction target both use
:attr:`Chart.reflectance_acescg`, the linear ACEScg of the datasheet Lab through
:func:`grasspixel.color.spaces.lab_to_acescg` (the inverse of the paper's Section 3.3 chain), so a
chart rendered under an ACES-white light and measured without correction reads back its datasheet Lab.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources

import colour
import numpy as np
from numpy.typing import NDArray

from grasspixel.color.spaces import lab_to_acescg
from grasspixel.errors import InputError

__all__ = [
    "Chart",
    "CHARTS",
    "get_chart",
    "CHART_NAMES",
    "CHART_RGB_MAX",
    "PATCH_OVER_WHITE_MAX",
    "NEUTRAL_CHROMA_MAX",
    "chart_measurement_problems",
]

#: Largest linear ACEScg value a measured chart patch mean may have. Photos read 0..1 (16-bit TIFFs
#: times their recorded scale) and the renders' exposure puts a white diffuser near 1, so a mean of
#: 100 would be an exposure error of more than 6.6 stops: a unit or a typing mistake (R = 1e6 gave
#: L* = -1.5e7 through the colour correction).
CHART_RGB_MAX = 100.0
#: A patch may be at most this many times the chart's white (its brightest neutral patch) in any
#: channel: every patch of a printed chart reflects less than its white card; twice allows glare and
#: uneven light across the card, but not a patch from another photo or a swapped column.
PATCH_OVER_WHITE_MAX = 2.0
#: Datasheet chroma C*ab below which a patch counts as a neutral of the gray ramp (the SpyderCheckr's
#: and the ColorChecker's six grays have C*ab <= 3.4; the least chromatic colour patch has 15).
NEUTRAL_CHROMA_MAX = 6.0


@dataclass(frozen=True, eq=False)
class Chart:
    """A 24-patch colour checker: identity, datasheet colour and printed geometry.

    Attributes
    ----------
    name
        Registry name (``"spydercheckr24"`` or ``"colorchecker-classic"``).
    patch_ids, patch_names
        Per patch, in the chart's patch order (row by row from the top-left).
    lab
        Datasheet CIE L*a*b* under D50, shape (24, 3).
    rows, columns
        Grid size.
    grid
        (row, column) of each patch, shape (24, 2).
    patch_size_mm, gutter_mm
        Printed patch edge and the gap between patches.
    border_mm
        Margin (x, y) from the card edge to the outer edge of the patch grid.
    """

    name: str
    title: str
    patch_ids: tuple[str, ...]
    patch_names: tuple[str, ...]
    lab: NDArray[np.float64]
    rows: int
    columns: int
    grid: NDArray[np.int64]
    patch_size_mm: float
    gutter_mm: float
    border_mm: tuple[float, float]
    reflectance_acescg: NDArray[np.float64] = field(init=False)

    def __post_init__(self) -> None:
        lab = np.asarray(self.lab, dtype=np.float64)
        if lab.shape != (len(self.patch_ids), 3) or not np.all(np.isfinite(lab)) or not (
                np.all((lab[:, 0] >= 0) & (lab[:, 0] <= 100)) and np.all(np.abs(lab[:, 1:]) <= 128)):
            from grasspixel.errors import DataFileError

            raise DataFileError(f"chart {self.name!r}: its datasheet L*a*b* must be finite, L* in [0, 100] and "
                                f"|a*|, |b*| <= 128 for each of its {len(self.patch_ids)} patches")
        object.__setattr__(self, "reflectance_acescg", lab_to_acescg(self.lab))
        for array in (self.lab, self.grid, self.reflectance_acescg):
            array.setflags(write=False)

    @property
    def patch_count(self) -> int:
        """Number of patches."""
        return len(self.patch_ids)

    @property
    def pitch_mm(self) -> float:
        """Distance between neighbouring patch centres."""
        return self.patch_size_mm + self.gutter_mm

    @property
    def grid_width_mm(self) -> float:
        """Width of the patch grid, outer patch edge to outer patch edge."""
        return self.columns * self.patch_size_mm + (self.columns - 1) * self.gutter_mm

    @property
    def grid_height_mm(self) -> float:
        """Height of the patch grid, outer patch edge to outer patch edge."""
        return self.rows * self.patch_size_mm + (self.rows - 1) * self.gutter_mm

    @property
    def width_mm(self) -> float:
        """Card width (landscape)."""
        return self.grid_width_mm + 2.0 * self.border_mm[0]

    @property
    def height_mm(self) -> float:
        """Card height."""
        return self.grid_height_mm + 2.0 * self.border_mm[1]

    def patch_rect_mm(self, index: int) -> tuple[float, float, float, float]:
        """Rectangle ``(x0, y0, x1, y1)`` of patch ``index`` in mm from the card's top-left corner.

        x runs right, y runs down; row 0 is at the top.

        Examples
        --------
        >>> get_chart("spydercheckr24").patch_rect_mm(0)
        (8.0, 8.0, 34.0, 34.0)
        """
        if not 0 <= index < self.patch_count:
            raise InputError(
                f"index: patch {index} does not exist; allowed 0 to {self.patch_count - 1}"
            )
        row, column = (int(v) for v in self.grid[index])
        x0 = self.border_mm[0] + column * self.pitch_mm
        y0 = self.border_mm[1] + row * self.pitch_mm
        return (x0, y0, x0 + self.patch_size_mm, y0 + self.patch_size_mm)

    def patch_centers_mm(self) -> NDArray[np.float64]:
        """Patch centres in mm from the card's top-left corner, shape (24, 2) as (x, y)."""
        rects = np.array([self.patch_rect_mm(i) for i in range(self.patch_count)])
        return np.stack([(rects[:, 0] + rects[:, 2]) / 2, (rects[:, 1] + rects[:, 3]) / 2], axis=1)

    def patch_index(self, patch_id: str) -> int:
        """Index of the patch with id ``patch_id``."""
        try:
            return self.patch_ids.index(patch_id)
        except ValueError:
            raise InputError(
                f"patch_id: {patch_id!r} is not a patch of {self.name}; allowed: "
                + ", ".join(self.patch_ids)
            ) from None


def _spydercheckr24() -> Chart:
    text = resources.files("grasspixel.color").joinpath("data/spydercheckr24.csv").read_text()
    rows = list(csv.DictReader(text.splitlines()))
    return Chart(
        name="spydercheckr24",
        title="Datacolor SpyderCheckr 24",
        patch_ids=tuple(r["id"] for r in rows),
        patch_names=tuple(r["name"] for r in rows),
        lab=np.array([[float(r["L"]), float(r["a"]), float(r["b"])] for r in rows]),
        rows=4,
        columns=6,
        grid=np.array([[int(r["row"]), int(r["col"])] for r in rows], dtype=np.int64),
        patch_size_mm=26.0,
        gutter_mm=5.0,
        border_mm=(8.0, 8.0),
    )


def _colorchecker_classic() -> Chart:
    data = colour.CCS_COLOURCHECKERS["ColorChecker24 - After November 2014"]
    names = tuple(data.data.keys())
    xyy = np.array(list(data.data.values()))
    lab = colour.XYZ_to_Lab(colour.xyY_to_XYZ(xyy), data.illuminant)
    grid = np.array([[i // 6, i % 6] for i in range(24)], dtype=np.int64)
    width_mm, height_mm, patch_mm, gutter_mm = 279.4, 215.9, 40.0, 5.0
    return Chart(
        name="colorchecker-classic",
        title="X-Rite ColorChecker Classic 24",
        patch_ids=tuple(f"{'ABCD'[r]}{c + 1}" for r, c in grid),
        patch_names=names,
        lab=np.asarray(lab, dtype=np.float64),
        rows=4,
        columns=6,
        grid=grid,
        patch_size_mm=patch_mm,
        gutter_mm=gutter_mm,
        border_mm=(
            (width_mm - (6 * patch_mm + 5 * gutter_mm)) / 2,
            (height_mm - (4 * patch_mm + 3 * gutter_mm)) / 2,
        ),
    )


def _luminance_acescg(rgb: NDArray[np.float64]) -> NDArray[np.float64]:
    # Y of the ACEScg (AP1) primaries, D60 white: the second row of the AP1 -> XYZ matrix
    return np.asarray(rgb, dtype=np.float64) @ np.array([0.2722287168, 0.6740817658, 0.0536895174])


def chart_measurement_problems(rgb, patch_ids, chart: "Chart | str | None" = None) -> list[tuple[int, str]]:
    """What makes a measured chart (patch means, linear ACEScg) implausible, one entry per bad patch.

    Checks, in order, for every patch: finite values, no negative value, not zero in every channel,
    no value above :data:`CHART_RGB_MAX`; then, when ``chart`` (or the patch ids) names a known
    chart: no channel above :data:`PATCH_OVER_WHITE_MAX` times the chart's white (its brightest
    datasheet neutral) and a gray ramp that darkens in the datasheet's order (each neutral's
    luminance below the previous one's).

    Parameters
    ----------
    rgb
        (n, 3) patch means.
    patch_ids
        The n patch ids, in the order of ``rgb``.
    chart
        A :class:`Chart`, its name, or None: the chart is recognised when ``patch_ids`` are a known
        chart's ids (then the ramp is checked); otherwise only the per-patch checks run.

    Returns
    -------
    list of (int, str)
        ``(patch index, what is wrong)``, at most one per patch; empty when the chart is plausible.

    Examples
    --------
    >>> c = get_chart("spydercheckr24")
    >>> chart_measurement_problems(c.reflectance_acescg, c.patch_ids, c)
    []
    >>> bad = c.reflectance_acescg.copy(); bad[0, 0] = 1e6; bad[5] = 0.0
    >>> [(c.patch_ids[i], text.split(":")[0]) for i, text in chart_measurement_problems(bad, c.patch_ids, c)]
    [('A1', 'R = 1e+06 is above 100'), ('A6', 'zero in every channel')]
    """
    values = np.asarray(rgb, dtype=np.float64).reshape(-1, 3)
    ids = tuple(str(p) for p in patch_ids)
    problems = _patch_value_problems(values)
    if isinstance(chart, str):
        chart = get_chart(chart)
    if chart is None:
        chart = next((get_chart(name) for name in CHARTS if set(get_chart(name).patch_ids) == set(ids)), None)
    if chart is None or set(chart.patch_ids) != set(ids):
        return sorted(problems.items())
    order = [ids.index(p) for p in chart.patch_ids]
    chroma = np.hypot(chart.lab[:, 1], chart.lab[:, 2])
    neutrals = sorted((i for i in range(chart.patch_count) if chroma[i] < NEUTRAL_CHROMA_MAX),
                      key=lambda i: -chart.lab[i, 0])
    if not neutrals or order[neutrals[0]] in problems:
        return sorted(problems.items())
    white = values[order[neutrals[0]]]
    luminance = _luminance_acescg(values)
    for i in range(chart.patch_count):
        index = order[i]
        over = [c for c, v, w in zip("RGB", values[index], white) if v > PATCH_OVER_WHITE_MAX * w]
        if over and i != neutrals[0] and index not in problems:
            c = over[0]
            k = "RGB".index(c)
            problems[index] = (f"{c} = {values[index][k]:.6g} is more than {PATCH_OVER_WHITE_MAX:g} times the "
                               f"white patch {chart.patch_ids[neutrals[0]]}'s {white[k]:.6g}: no patch of a "
                               "printed chart reflects more than its white")
    ramp = [n for n in neutrals if order[n] not in problems]
    for previous, current in zip(ramp, ramp[1:]):
        a, b = order[previous], order[current]
        if not luminance[b] < luminance[a]:
            problems[b] = (f"luminance {luminance[b]:.6g} is not below {chart.patch_ids[previous]}'s "
                           f"{luminance[a]:.6g}: the gray ramp "
                           f"{', '.join(chart.patch_ids[n] for n in neutrals)} must darken in that order "
                           "(patches swapped or from another photo?)")
    return sorted(problems.items())


def _patch_value_problems(values: np.ndarray) -> dict[int, str]:
    """The per-patch checks of :func:`chart_measurement_problems`: finite, >= 0, not all zero, not huge."""
    problems: dict[int, str] = {}
    for i, patch in enumerate(values):
        for channel, value in zip("RGB", patch):
            if not np.isfinite(value):
                problems[i] = f"{channel} = {value!r} is not a finite number"
            elif value < 0:
                problems[i] = f"{channel} = {value:.6g} is negative; a patch mean is >= 0"
            elif value > CHART_RGB_MAX:
                problems[i] = (f"{channel} = {value:.6g} is above {CHART_RGB_MAX:g}: not a linear ACEScg patch "
                               "mean (a white diffuser reads about 1)")
            if i in problems:
                break
        else:
            if not np.any(patch > 0):
                problems[i] = "zero in every channel: not a measured patch (even the black patch reflects light)"
    return problems


CHARTS = {"spydercheckr24": _spydercheckr24, "colorchecker-classic": _colorchecker_classic}
CHART_NAMES = tuple(CHARTS)


@lru_cache(maxsize=None)
def get_chart(name: str = "spydercheckr24") -> Chart:
    """The chart registered as ``name``: ``"spydercheckr24"`` or ``"colorchecker-classic"``.

    Examples
    --------
    >>> chart = get_chart("spydercheckr24")
    >>> chart.patch_count, chart.width_mm, chart.height_mm
    (24, 197.0, 135.0)
    >>> chart.patch_names[0], chart.lab[0].tolist()
    ('Card White', [96.04, 2.16, 2.6])
    """
    try:
        factory = CHARTS[name]
    except KeyError:
        raise InputError(
            f"chart: unknown chart {name!r}; allowed: " + ", ".join(repr(n) for n in CHARTS)
        ) from None
    return factory()
