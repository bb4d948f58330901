"""Calibration of the grass scattering colors (Section 4.3), the paper's GA and a faster method."""
