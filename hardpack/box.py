"""Periodic orthorhombic box conventions.

The box is the half-open region ``[0, L_x) x [0, L_y) x [0, L_z)`` with its
origin at zero; all three directions are periodic.  Lengths are in the same
length unit as positions and radii (the unit is the user's: hard-sphere
packings made by :func:`hardpack.generate` use the mean diameter as unit when
``diameter=1``).  A cube is a box with three equal lengths.
"""

from __future__ import annotations

import numpy as np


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


def wrap(positions: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Wrap positions into ``[0, L)`` in each direction.

    ``np.mod`` can return exactly ``L`` for tiny negative inputs (``-1e-17 % L
    == L`` in floating point); those are mapped to 0 so the half-open
    convention holds exactly.

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
    box : ndarray, shape (3,)

    Returns
    -------
    ndarray, shape (N, 3), float64, a new array.
    """
    p = np.mod(np.asarray(positions, dtype=np.float64), box)
    p[p >= box] = 0.0
    return p


def minimum_image(dr: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Apply the minimum-image convention to separation vectors ``dr`` (..., 3)."""
    return dr - box * np.round(dr / box)
