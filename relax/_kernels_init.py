"""Random dilute starting configurations: :func:`hardpack.geometry.rsa_place` with the relaxer's choices."""

from __future__ import annotations

import numpy as np

from hardpack.geometry import rsa_place


def rsa_fill(R, box, periodic, zlo, zhi, seed, max_attempts, out):
    """Random sequential addition of spheres of radii ``R`` (placed largest first by the caller).

    Parameters
    ----------
    R : (N,) float64 radii, length unit.
    box : (3,) float64, length unit.
    periodic : (3,) bool.  Along a non-periodic axis centres lie in [zlo, zhi].
    zlo, zhi : float, range of centres along a non-periodic axis (z), length unit.
    seed : int, seed of numba's generator.
    max_attempts : int, total trial budget.
    out : (N,3) float64, filled with centres (in the order of ``R``).

    Returns
    -------
    int
        Number of spheres placed (< N when the budget ran out).
    """
    box = np.asarray(box, dtype=np.float64)
    periodic = np.asarray(periodic, dtype=np.bool_)
    lo = np.where(periodic, 0.0, zlo)
    hi = np.where(periodic, box, zhi)
    # the "fraction" cell rule of the relaxer's neighbour list; no cap on the cells per axis;
    # in a box under three cells wide the nearest image of every placed grain is tested
    pos, placed = rsa_place(
        R, box, seed=seed, periodic=periodic, lo=lo, hi=hi, max_attempts=max_attempts, rule="fraction", all_images=False
    )
    out[:placed] = pos[:placed]
    return placed
