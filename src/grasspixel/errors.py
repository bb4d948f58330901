"""One exception family for every mistake a user can make.

Every message names the input, the bad value and what is allowed, so that the command line can
print it as one line (exit code 2) without a traceback.
"""

from __future__ import annotations

__all__ = [
    "GrassPixelError",
    "InputError",
    "NotMonotoneError",
    "DataFileError",
    "ConfigError",
    "RenderError",
    "CalibrationError",
]


class GrassPixelError(Exception):
    """Base class of every error grasspixel raises for bad input or an impossible request."""


class InputError(GrassPixelError, ValueError):
    """A function argument or command-line value is outside what is allowed."""


class NotMonotoneError(InputError):
    """A Lab series whose colour turns back towards its start by more than a viewer can see, so that
    no control table can drive it monotonically (:func:`grasspixel.mapping.lut.linear_control_lut`)."""


class DataFileError(GrassPixelError):
    """A data file (CSV table, image, mesh) is missing, unreadable or has bad content."""


class ConfigError(GrassPixelError):
    """An experiment or photo-session file has an unknown key or a bad value."""


class RenderError(GrassPixelError):
    """The renderer cannot be used as asked (no variant, bad scene parameter)."""


class CalibrationError(GrassPixelError):
    """A calibration cannot reach its target (for example a measured Lab out of reach)."""
