"""The colour checker in the scene: a fully diffuse textured card beside the pixel.

Section 4.1: "a texture is developed by referring to a datasheet of color checker L*a*b* values ...
applied to a fully diffuse reflective flat object", placed "at the same height as the top of the
grass pixel". The card here is a Mitsuba ``rectangle`` with a ``diffuse`` BSDF whose reflectance
is a ``bitmap`` texture built in memory from :attr:`grasspixel.color.Chart.reflectance_acescg`
(patches) and a neutral border of reflectance ``border_reflectance``, with nearest-neighbour
filtering so that patch edges stay crisp. The card's geometry (patch grid, gutters, border) is
that of :func:`grasspixel.color.get_chart`.

Placement (an assumption; the paper only says "near the grass pixel"): the card's centre is at the
height of the pixel top, at azimuth ``azimuth_deg = 45`` (the middle of the camera arc theta in
[0, 90] deg), on the camera side of the pixel, just clear of the aluminium frame, and tilted by
``tilt_deg = 20`` toward the camera arc about its horizontal long axis; its top row is the edge
nearest the pixel, so the card appears upright in every view. Because the card lies in front of
the pixel at the pixel-top height, it is never hidden by the pixel or the frame, it stays below every
line of sight to the pixel top, and the pixel casts no shadow on it from the ISO booth's lamps
(which stand at azimuths 135 and 315 deg). ``tests/test_scene_chart.py`` checks, for the 12
viewpoints of the paper, that all 24 projected patches are inside the frame, away from the pixel
window, and that camera rays to every patch corner hit the card first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.color import Chart, get_chart
from grasspixel.errors import InputError
from grasspixel.scene._mitsuba import IDENTITY_FRAME, SceneFrame, require_mitsuba, transform

__all__ = ["ChartPlacement", "ChartBoard", "chart_board"]


@dataclass(frozen=True)
class ChartPlacement:
    """Where the card stands relative to the pixel (see the module docstring).

    Parameters
    ----------
    azimuth_deg
        Direction from the pixel axis to the card centre (0 = +x, 90 = +y).
    tilt_deg
        Tilt of the card toward ``azimuth_deg`` (0 = lying flat, face up).
    clearance_m
        Horizontal gap between the frame's footprint and the card's nearest edge.
    distance_m
        Horizontal distance of the card centre from the pixel axis; None chooses the smallest that
        keeps ``clearance_m`` from the frame.
    height_offset_m
        Card centre height above the pixel top.
    """

    azimuth_deg: float = 45.0
    tilt_deg: float = 20.0
    clearance_m: float = 0.04
    distance_m: float | None = None
    height_offset_m: float = 0.0

    def __post_init__(self) -> None:
        if not (0.0 <= self.tilt_deg < 90.0):
            raise InputError(f"tilt_deg: {self.tilt_deg!r} must lie in [0, 90)")
        if self.clearance_m < 0:
            raise InputError(f"clearance_m: {self.clearance_m!r} must be >= 0")
        if self.distance_m is not None and self.distance_m <= 0:
            raise InputError(f"distance_m: {self.distance_m!r} must be > 0")

    def describe(self) -> dict:
        return {
            "azimuth_deg": self.azimuth_deg,
            "tilt_deg": self.tilt_deg,
            "clearance_m": self.clearance_m,
            "distance_m": self.distance_m,
            "height_offset_m": self.height_offset_m,
        }


@dataclass(frozen=True, eq=False)
class ChartBoard:
    """A chart card placed in the world (metres). Create with :func:`chart_board`.

    Attributes
    ----------
    chart
        The chart (datasheet colours and printed geometry).
    center_m, right, down, normal
        Card centre and unit vectors of its x (right), y (down, from row 0 to the last row) and
        front-face normal, world frame. ``right x down = -normal``.
    """

    chart: Chart
    placement: ChartPlacement
    center_m: NDArray[np.float64]
    right: NDArray[np.float64]
    down: NDArray[np.float64]
    normal: NDArray[np.float64]
    border_reflectance: float = 0.05
    texels_per_mm: int = 4

    @property
    def width_m(self) -> float:
        return self.chart.width_mm * 1e-3

    @property
    def height_m(self) -> float:
        return self.chart.height_mm * 1e-3

    def card_to_world(self, xy_mm: ArrayLike) -> NDArray[np.float64]:
        """World points of card coordinates (mm from the top-left corner, x right, y down)."""
        xy = np.asarray(xy_mm, dtype=np.float64).reshape(-1, 2) * 1e-3
        offset_x = xy[:, :1] - self.width_m / 2.0
        offset_y = xy[:, 1:] - self.height_m / 2.0
        return self.center_m + offset_x * self.right + offset_y * self.down

    def card_corners_m(self) -> NDArray[np.float64]:
        """The card's four corners, (4, 3): top-left, top-right, bottom-right, bottom-left."""
        w, h = self.chart.width_mm, self.chart.height_mm
        return self.card_to_world([(0, 0), (w, 0), (w, h), (0, h)])

    def patch_quads_m(self) -> NDArray[np.float64]:
        """Corners of every patch (printed patch rectangle), (24, 4, 3), in patch order."""
        quads = []
        for i in range(self.chart.patch_count):
            x0, y0, x1, y1 = self.chart.patch_rect_mm(i)
            quads.append(self.card_to_world([(x0, y0), (x1, y0), (x1, y1), (x0, y1)]))
        return np.stack(quads)

    def texture(self) -> NDArray[np.float32]:
        """Reflectance image (rows top to bottom, ACEScg), ``texels_per_mm`` texels per mm."""
        k = self.texels_per_mm
        height = int(round(self.chart.height_mm * k))
        width = int(round(self.chart.width_mm * k))
        image = np.full((height, width, 3), self.border_reflectance, dtype=np.float32)
        for i, rgb in enumerate(self.chart.reflectance_acescg):
            x0, y0, x1, y1 = (int(round(v * k)) for v in self.chart.patch_rect_mm(i))
            image[y0:y1, x0:x1] = rgb
        return image

    def to_mitsuba(self, frame: SceneFrame | None = None) -> dict[str, dict]:
        """``{"chart": rectangle}`` with the textured diffuse BSDF (``frame``: scene coordinates)."""
        mi = require_mitsuba()
        frame = frame or IDENTITY_FRAME
        matrix = np.eye(4)
        # Mitsuba's rectangle spans [-1, 1]^2 with normal +z; its local +y is the card's top.
        matrix[:3, 0] = self.right * self.width_m / 2.0
        matrix[:3, 1] = -self.down * self.height_m / 2.0
        matrix[:3, 2] = self.normal
        matrix[:3, 3] = self.center_m
        # The rectangle's uv has v = 1 at local +y (the card top); Mitsuba's bitmap puts image row 0
        # at v = 0, so the texture is stored bottom row first.
        bitmap = mi.Bitmap(np.ascontiguousarray(self.texture()[::-1]))
        return {
            "chart": {
                "type": "rectangle",
                "to_world": transform(frame.matrix(matrix)),
                "bsdf": {
                    "type": "diffuse",
                    "reflectance": {
                        "type": "bitmap",
                        "bitmap": bitmap,
                        "filter_type": "nearest",
                        "wrap_mode": "clamp",
                        "raw": True,
                    },
                },
            }
        }

    def describe(self) -> dict:
        return {
            "name": self.chart.name,
            "reflectance_acescg": np.asarray(self.chart.reflectance_acescg).round(8).tolist(),
            "width_mm": self.chart.width_mm,
            "height_mm": self.chart.height_mm,
            "placement": self.placement.describe(),
            "center_m": self.center_m.round(9).tolist(),
            "normal": self.normal.round(9).tolist(),
            "border_reflectance": self.border_reflectance,
            "texels_per_mm": self.texels_per_mm,
        }


def chart_board(
    chart: str | Chart = "spydercheckr24",
    pixel_top_height_m: float = 0.30,
    frame_half_size_m: tuple[float, float] = (0.055, 0.055),
    placement: ChartPlacement | None = None,
    border_reflectance: float = 0.05,
) -> ChartBoard:
    """Place a chart card beside the pixel (see the module docstring).

    Parameters
    ----------
    chart
        A chart name for :func:`grasspixel.color.get_chart`, or a :class:`~grasspixel.color.Chart`.
    pixel_top_height_m
        World height of the pixel top (the card centre's height).
    frame_half_size_m
        Half width and half depth of the frame's footprint (x, y), which the card keeps clear of.
    placement
        :class:`ChartPlacement` (default: azimuth 45 deg, tilt 20 deg, 4 cm clearance).
    border_reflectance
        Neutral reflectance of the card outside the patches.
    """
    card = get_chart(chart) if isinstance(chart, str) else chart
    placement = placement or ChartPlacement()
    if not 0.0 <= border_reflectance <= 1.0:
        raise InputError(f"border_reflectance: {border_reflectance!r} must lie in [0, 1]")
    azimuth = math.radians(placement.azimuth_deg)
    tilt = math.radians(placement.tilt_deg)
    outward = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    right = np.array([-math.sin(azimuth), math.cos(azimuth), 0.0])  # seen from the camera side
    down = outward * math.cos(tilt) - np.array([0.0, 0.0, math.sin(tilt)])
    normal = np.cross(down, right)  # right x down = -normal
    half_depth = card.height_mm * 1e-3 / 2.0 * math.cos(tilt)
    if placement.distance_m is None:
        # Nearest card edge (a line perpendicular to `outward`) clears the frame's corners.
        fx, fy = frame_half_size_m
        corner_reach = max(abs(fx * outward[0]) + abs(fy * outward[1]), 0.0)
        distance = corner_reach + placement.clearance_m + half_depth
    else:
        distance = placement.distance_m
    center = outward * distance + np.array([0.0, 0.0, pixel_top_height_m + placement.height_offset_m])
    return ChartBoard(
        chart=card,
        placement=placement,
        center_m=center,
        right=right,
        down=down,
        normal=normal,
        border_reflectance=float(border_reflectance),
    )
