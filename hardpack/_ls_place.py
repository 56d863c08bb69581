"""Random sequential addition of non-overlapping spheres (the LS start).

Spheres are placed largest first at uniformly random points of the periodic
box, rejecting any trial that overlaps an already placed sphere; a cell grid
of cell size ≥ the largest diameter keeps each trial O(1).  Random sequential
addition jams at φ ≈ 0.38 for equal spheres, so starting densities up to
about 0.35 are reached quickly.  The placer is :func:`hardpack.geometry.rsa_place`
(shared with the relaxer's starts); this module fixes LS's choices.
"""

from __future__ import annotations

import numpy as np

from .geometry import rsa_place as _rsa_place

#: LS's grid: at most 512 cells per axis, the "length" cell rule (that of the LS kernel)
MAX_CELLS_PER_AXIS = 512


def rsa_place(radii, box, seed, max_trials):
    """Place spheres of ``radii`` (N,) in the periodic ``box`` (3,), largest first.

    Parameters
    ----------
    radii : ndarray (N,)
        Length unit.
    box : ndarray (3,)
        Edge lengths, length unit.
    seed : int
        Seed of numba's generator (``0 <= seed < 2**31``); reproducible.
    max_trials : int
        Trials per sphere.

    Returns
    -------
    positions : ndarray (N, 3)
    placed : int
        ``placed < N`` means ``max_trials`` trials for one sphere did not find room.
    """
    radii = np.asarray(radii, dtype=np.float64)
    # a stable sort, so equal radii keep their index order (as numba's mergesort did here before)
    order = np.argsort(-radii, kind="mergesort")
    return _rsa_place(
        radii,
        box,
        seed=seed,
        order=order,
        max_trials=max_trials,
        rule="length",
        max_cells_per_axis=MAX_CELLS_PER_AXIS,
        all_images=True,
    )
