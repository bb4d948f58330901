"""Colour-scale mapping (Section 5.3.1, Eq. 4) and its comparison of CG with real data (5.2, 5.3.2).

- :func:`color_scale_mapping`: which green-grass lengths show each of N perceptually even levels.
- :func:`linear_control_lut`: the N-bit linear control table (Eq. 4 for every gray level, issue 26).
- :func:`audience_lut`: every seat's own table and one table shared by an audience (issue 26).
- :func:`compare_series`: dE00 of CG against real Lab per length (Table 3).
- :func:`compare_mappings`: whether the CG choices fall in the real lists (Table 4, Section 5.3.2).
"""

from grasspixel.mapping.audience import AudienceLut, SeatFit, audience_lut
from grasspixel.mapping.compare import (
    LevelComparison,
    MappingComparison,
    SeriesComparison,
    compare_mappings,
    compare_series,
)
from grasspixel.mapping.lut import LinearControlLut, linear_control_lut
from grasspixel.mapping.scale import ColorScaleMapping, color_scale_mapping

__all__ = [
    "ColorScaleMapping",
    "color_scale_mapping",
    "LinearControlLut",
    "linear_control_lut",
    "AudienceLut",
    "SeatFit",
    "audience_lut",
    "SeriesComparison",
    "LevelComparison",
    "MappingComparison",
    "compare_series",
    "compare_mappings",
]
