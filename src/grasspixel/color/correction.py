"""Colour correction with a colour checker (Sections 3.3 and 4.2 of the paper).

The paper corrects every real photograph to the chart of the 0 mm photograph (drift correction) and
every render to the real chart, with PlantCV 3.14's ``correct_color``. That method fits, per output
channel, a linear combination of the nine terms R, G, B, R^2, G^2, B^2, R^3, G^3, B^3 of the source
colour (no constant term) to the target, by Moore-Penrose least squares over the 24 patches, and
applies the same expansion to every pixel.

Methods live in :data:`CORRECTION_METHODS` and are reached through :func:`fit_correction`:

- ``"plantcv"`` (default): the paper's 9-term expansion. Unlike PlantCV, which assumes 8-bit images
  and clips to [0, 1], this works on float images of any range and does not clip (``clip=True``
  restores PlantCV's clipping).
- ``"linear"``: a 3 x 3 matrix (no constant).
- ``"affine"``: a 3 x 3 matrix and an offset (PlantCV's ``affine_color_correction``).
- ``"root-polynomial"``: Finlayson, Mackiewicz and Hurlbert (2015), degree 2 by default, via
  colour-science; exposure-invariant.

References
----------
PlantCV 3.14 documentation, ``plantcv.transform.correct_color`` and its helpers ``get_matrix_m``,
``calc_transformation_matrix``, ``apply_transformation_matrix``.
G. D. Finlayson, M. Mackiewicz, A. Hurlbert, "Color correction using root-polynomial regression",
IEEE Trans. Image Process. 24 (2015) 1460-1470.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasspixel.errors import InputError

__all__ = [
    "ColorCorrection",
    "CORRECTION_METHODS",
    "fit_correction",
    "expand_plantcv",
    "expand_linear",
    "expand_affine",
]


def expand_plantcv(rgb: NDArray[np.float64]) -> NDArray[np.float64]:
    """PlantCV's 9-term expansion R, G, B, R^2, G^2, B^2, R^3, G^3, B^3 of shape (..., 9).

    Examples
    --------
    >>> expand_plantcv(np.array([1.0, 2.0, 3.0])).tolist()
    [1.0, 2.0, 3.0, 1.0, 4.0, 9.0, 1.0, 8.0, 27.0]
    """
    return np.concatenate([rgb, rgb**2, rgb**3], axis=-1)


def expand_linear(rgb: NDArray[np.float64]) -> NDArray[np.float64]:
    """The identity expansion R, G, B."""
    return rgb


def expand_affine(rgb: NDArray[np.float64]) -> NDArray[np.float64]:
    """R, G, B and a constant 1."""
    return np.concatenate([rgb, np.ones(rgb.shape[:-1] + (1,))], axis=-1)


def _expand_root_polynomial(degree: int) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    def expand(rgb: NDArray[np.float64]) -> NDArray[np.float64]:
        import colour  # here, not at the top: the CLI lists the method names without colour-science

        # Root terms of negative values (noise around black) are undefined: clamp them at zero.
        return np.asarray(
            colour.characterisation.polynomial_expansion_Finlayson2015(
                np.maximum(rgb, 0.0), degree, root_polynomial_expansion=True
            ),
            dtype=np.float64,
        )

    return expand


#: Correction methods by name: a function building the term expansion from keyword options.
CORRECTION_METHODS: dict[str, Callable[..., Callable[[NDArray[np.float64]], NDArray[np.float64]]]] = {
    "plantcv": lambda: expand_plantcv,
    "linear": lambda: expand_linear,
    "affine": lambda: expand_affine,
    "root-polynomial": lambda degree=2: _expand_root_polynomial(degree),
}


@dataclass(frozen=True, eq=False)
class ColorCorrection:
    """A fitted colour correction: ``corrected = expand(rgb) @ coefficients``.

    Attributes
    ----------
    method
        Name in :data:`CORRECTION_METHODS`.
    coefficients
        (terms, 3) least-squares coefficients; column k gives output channel k.
    source_rgb, target_rgb
        The patch colours the fit used (all patches, including excluded ones).
    used
        Boolean mask of the patches the fit used.
    clip
        Whether :meth:`apply` clips to [0, 1] as PlantCV does for 8-bit images.
    """

    method: str
    coefficients: NDArray[np.float64]
    source_rgb: NDArray[np.float64]
    target_rgb: NDArray[np.float64]
    used: NDArray[np.bool_]
    clip: bool = False
    _expand: Callable[[NDArray[np.float64]], NDArray[np.float64]] = field(repr=False, default=expand_plantcv)

    def apply(self, values: ArrayLike) -> NDArray[np.float64]:
        """Correct colours of shape (..., 3): an image (h, w, 3) or a list of colours (n, 3)."""
        rgb = np.asarray(values, dtype=np.float64)
        if rgb.shape[-1:] != (3,):
            raise InputError(f"values: expected shape (..., 3), got {rgb.shape}")
        corrected = self._expand(rgb) @ self.coefficients
        return np.clip(corrected, 0.0, 1.0) if self.clip else corrected

    @property
    def corrected_source(self) -> NDArray[np.float64]:
        """The source patches after correction, (n, 3)."""
        return self.apply(self.source_rgb)

    @property
    def residual_rgb(self) -> NDArray[np.float64]:
        """Per patch, target minus corrected source, (n, 3)."""
        return self.target_rgb - self.corrected_source

    @property
    def residual_delta_e(self) -> NDArray[np.float64]:
        """Per patch, dE00 between target and corrected source, both read as linear ACEScg."""
        from grasspixel.color.difference import delta_e00
        from grasspixel.color.spaces import acescg_to_lab

        return delta_e00(acescg_to_lab(self.target_rgb), acescg_to_lab(self.corrected_source))


def fit_correction(
    source_rgb: ArrayLike,
    target_rgb: ArrayLike,
    method: str = "plantcv",
    exclude: ArrayLike | None = None,
    clip: bool = False,
    **options: int,
) -> ColorCorrection:
    """Fit a colour correction mapping ``source_rgb`` patches onto ``target_rgb`` patches.

    Parameters
    ----------
    source_rgb
        Measured patch means, shape (n, 3) (for example a render's or a photo's chart).
    target_rgb
        Reference patch colours, shape (n, 3) (the real chart, the 0 mm photo's chart or the
        datasheet reflectances).
    method
        One of :data:`CORRECTION_METHODS`; ``"plantcv"`` is the paper's.
    exclude
        Patches to leave out of the fit: a boolean mask of length n or a list of indices (for
        example patches flagged as clipped or shadowed).
    clip
        Clip corrected values to [0, 1] as PlantCV does for 8-bit images.
    **options
        Method options (``degree`` for ``"root-polynomial"``).

    Returns
    -------
    ColorCorrection

    References
    ----------
    Paper, Sections 3.3 and 4.2; PlantCV 3.14 ``correct_color``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> source = rng.uniform(0.05, 0.9, (24, 3))
    >>> correction = fit_correction(source, source)
    >>> bool(np.allclose(correction.apply(source), source))
    True
    """
    source = np.asarray(source_rgb, dtype=np.float64)
    target = np.asarray(target_rgb, dtype=np.float64)
    if source.ndim != 2 or source.shape[1] != 3 or source.shape != target.shape:
        raise InputError(
            f"source_rgb, target_rgb: expected two (n, 3) arrays of the same shape, got "
            f"{source.shape} and {target.shape}"
        )
    if not (np.all(np.isfinite(source)) and np.all(np.isfinite(target))):
        raise InputError("source_rgb, target_rgb: patch colours must be finite (found NaN or inf)")
    try:
        factory = CORRECTION_METHODS[method]
    except KeyError:
        raise InputError(
            f"method: unknown correction method {method!r}; allowed: "
            + ", ".join(repr(name) for name in CORRECTION_METHODS)
        ) from None
    expand = factory(**options)
    used = _used_patches(len(source), exclude)
    design = expand(source[used])
    if design.shape[0] < design.shape[1]:
        raise InputError(
            f"exclude: {int(used.sum())} patches left for a {method!r} fit of {design.shape[1]} "
            f"terms per channel; at least {design.shape[1]} are needed"
        )
    # Moore-Penrose least squares, as PlantCV (its normal equations are the same solution when
    # the expansion has full column rank, which 24 distinct patches give).
    coefficients = np.linalg.pinv(design) @ target[used]
    return ColorCorrection(
        method=method,
        coefficients=coefficients,
        source_rgb=source,
        target_rgb=target,
        used=used,
        clip=clip,
        _expand=expand,
    )


def _used_patches(count: int, exclude: ArrayLike | None) -> NDArray[np.bool_]:
    """The mask of patches a fit uses: all ``count`` but ``exclude`` (a boolean mask or indices)."""
    used = np.ones(count, dtype=bool)
    if exclude is not None:
        excluded = np.asarray(exclude)
        if excluded.dtype == bool:
            if excluded.shape != used.shape:
                raise InputError(f"exclude: mask of length {excluded.size}, expected {used.size}")
            used &= ~excluded
        else:
            used[excluded.astype(int)] = False
    return used
