"""Properties of a rendered view: whether it is mostly one flat surface (a "blank" goal view).

A goal image taken close to a wall or facing a bare stretch of it shows little that locates the
goal (the paper's "blank goal views"). `flat_fraction` measures it from the picture alone: the
share of pixels whose colour lies within `tol` (per channel, 0..255) of the image's median colour;
`blank_view` flags a view where that share reaches `fraction`. Plain numpy, no simulator state, so
it applies to any RGB image.
"""

from __future__ import annotations

import numpy as np

from ignav.errors import IgnavError

BLANK_TOL = 12  # per-channel distance (0..255) from the median colour that still counts as "flat"
BLANK_FRACTION = 0.75  # share of flat pixels from which a view is blank


def flat_fraction(rgb: np.ndarray, tol: float = BLANK_TOL) -> float:
    """Share of pixels of `rgb` [H, W, 3] within `tol` of the median colour in every channel."""
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[-1] != 3 or img.size == 0:
        raise IgnavError(f"expected an RGB image [H, W, 3], got shape {img.shape}")
    px = img.reshape(-1, 3).astype(np.int16)
    median = np.median(px, axis=0)
    return float((np.abs(px - median) <= tol).all(axis=1).mean())


def blank_view(rgb: np.ndarray, fraction: float = BLANK_FRACTION, tol: float = BLANK_TOL) -> bool:
    """True when at least `fraction` of the view is one flat colour (see `flat_fraction`)."""
    return flat_fraction(rgb, tol) >= fraction
