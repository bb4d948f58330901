"""A reference the model did not make: simulated photographs of the paper's experiment.

The twin (RGB transport, ACEScg materials, the design's blade placement) is calibrated against
photographs; this subpackage simulates those photographs the way a real camera would have taken them,
differing from the twin where a real photo does: spectral light transport (Mitsuba's spectral
variant), the booth LED's spectrum, spectral chart and grass reflectances, the pixel's own blade
placement, a real camera's spectral sensitivities, sensor noise and a raw development.

- :mod:`~grasspixel.reference.spectra`: light, grass and chart spectra;
- :mod:`~grasspixel.reference.camera`: sensitivities, exposure, noise, development;
- :mod:`~grasspixel.reference.spectral`: the spectral scene dictionary;
- :mod:`~grasspixel.reference.photograph`: render, develop, write TIFFs and the session file.

Every output made from it is a *synthetic reference, not real measurements* (kind "spectral").
"""

from grasspixel.reference.photograph import (REFERENCE_NOTICE, ReferenceSettings, default_spectra,
                                             photograph_views, spectral_reference)

__all__ = ["REFERENCE_NOTICE", "ReferenceSettings", "default_spectra", "photograph_views",
           "spectral_reference"]
