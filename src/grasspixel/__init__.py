"""grasspixel: a physically rendered, calibrated digital twin of an artificial grass pixel.

The package follows the data flow of the paper (see ``docs/architecture.md``): ``color`` ->
``pixel`` -> ``scene`` -> ``render`` -> ``measure`` -> ``calibrate`` / ``mapping`` ->
``experiment`` -> ``report``. Each stage imports only the stages upstream of it.
"""

from grasspixel.errors import GrassPixelError

__version__ = "0.1.0"

__all__ = ["GrassPixelError", "__version__"]
