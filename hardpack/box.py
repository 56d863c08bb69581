"""Periodic orthorhombic box conventions.

The box is the half-open region ``[0, L_x) x [0, L_y) x [0, L_z)`` with its
origin at zero; all three directions are periodic.  Lengths are in the same
length unit as positions and radii (the unit is the user's: hard-sphere
packings made by :func:`hardpack.generate` use the mean diameter as unit when
``diameter=1``).  A cube is a box with three equal lengths.
"""

from __future__ import annotations

import numpy as np

# the wraps and the minimum image live with the other geometry primitives; importable from here as before
from .geometry import minimum_image, wrap  # noqa: F401

__all__ = ["as_box", "minimum_image", "wrap"]


def as_box(lengths) -> np.ndarray:
    """Validate box lengths and return them as a float64 array of shape (3,).

    Parameters
    ----------
    lengths : float or array_like of shape (3,)
        Edge lengths; a scalar means a cube.

    Raises
    ------
    ValueError
        If a length is not finite or not positive, or the shape is wrong.
    """
    arr = np.asarray(lengths, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise ValueError(f"box: expected a scalar or 3 edge lengths, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"box: edge lengths must be finite and > 0, got {arr.tolist()}")
    return arr
