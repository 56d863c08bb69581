"""Geometry primitives of an orthorhombic box, shared by LS (hardpack) and the relaxer (relax).

The box is ``[0, L_x) x [0, L_y) x [0, L_z)`` (see :mod:`hardpack.box`); an axis is
either periodic or bounded by walls.  Lengths are in the caller's length unit.

Python side (numpy; any number of particles)
    :func:`wrap`, :func:`minimum_image`, :func:`cell_counts`, :func:`cell_coords`,
    :func:`spatial_order`, :func:`rsa_place`.
numba side (call from ``@njit`` code; arrays and scalars only; defined in
:mod:`hardpack._geometry_kernels`, importable from here, numba loaded on first use)
    :func:`wrap_floor`, :func:`wrap_coord`, :func:`wrap_into`, :func:`wrap_into_par`,
    :func:`grid_counts`, :func:`cell_of`, :func:`cell_of_length`, :func:`cell_list`,
    :func:`rsa_kernel`.

Cell index rules
----------------
Two floating-point formulas put a coordinate ``v`` into one of ``n`` cells of a box
length ``L``, and both are in use, so both are here under names:

- ``"fraction"``: ``int(v / L * n)`` -- the relaxer's neighbour list and starts;
- ``"length"``: ``int(v / (L / n))`` -- the LS kernel and LS start (cell length first).

They agree except when ``v`` lies within a rounding error of a cell boundary, and
there a different cell changes a particle order or a cell list, so each caller keeps
its rule (passed explicitly) and its results stay bit for bit what they were.
Either way the index is clamped into ``[0, n - 1]``.

Periodic wraps
--------------
Three wraps into the half-open ``[0, L)``, which differ in the last bit near the edges
(and for ``-0.0``) and are kept apart for the same reason:

- :func:`wrap` (numpy): ``np.mod`` (exact, as ``fmod``), a result equal to ``L`` mapped to 0;
- :func:`wrap_floor` / :func:`wrap_into` (numba, relax): ``v - L floor(v/L)`` always, a
  result equal to ``L`` mapped to 0; a residue one rounding step below 0 is left as it is
  (it bins into cell 0), and ``-0.0`` becomes ``0.0``;
- :func:`wrap_coord` (numba, LS): a coordinate already inside ``[0, L)`` is untouched
  (``-0.0`` included), others as :func:`wrap_floor`, with any residue outside mapped to 0.
"""

from __future__ import annotations

import numpy as np

#: rule names of :func:`cell_coords` / :func:`spatial_order` / :func:`rsa_place`
RULES = ("fraction", "length")
#: most cells for which :func:`spatial_order` counts per cell (8 bytes each) instead of sorting keys
MAX_SORT_CELLS = 1 << 26
#: no limit on the cells per axis or on trials (for :func:`grid_counts`, :func:`rsa_place`)
NO_CAP = 1 << 62
#: the numba primitives, defined in :mod:`hardpack._geometry_kernels` and importable from here
KERNELS = (
    "wrap_floor",
    "wrap_coord",
    "wrap_into",
    "wrap_into_par",
    "grid_counts",
    "cell_of",
    "cell_of_length",
    "cell_list",
    "cell_sort",
    "rsa_kernel",
)


# ====================================================================== numpy side
def wrap(positions, box) -> np.ndarray:
    """Wrap positions into ``[0, L)`` along every axis (all periodic).

    ``np.mod`` can return exactly ``L`` for tiny negative inputs (``-1e-17 % L == L``
    in floating point); those are mapped to 0 so the half-open convention holds exactly.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Length unit.
    box : ndarray, shape (3,)
        Edge lengths, length unit.

    Returns
    -------
    ndarray, shape (N, 3), float64, a new array.
    """
    p = np.mod(np.asarray(positions, dtype=np.float64), box)
    p[p >= box] = 0.0
    return p


def minimum_image(dr, box) -> np.ndarray:
    """Minimum-image separation vectors: ``dr - L round(dr / L)`` (round half to even).

    Parameters
    ----------
    dr : ndarray, shape (..., 3)
        Separations, length unit.
    box : ndarray, shape (3,)

    Returns
    -------
    ndarray, same shape as ``dr``; each component in ``[-L/2, L/2]``.
    """
    return dr - box * np.round(dr / box)


def cell_counts(box, cell_min: float, max_cells: int | None = None) -> np.ndarray:
    """Cells per axis of a grid whose cells are at least ``cell_min`` wide.

    Parameters
    ----------
    box : ndarray, shape (3,)
        Edge lengths, length unit.
    cell_min : float
        Smallest cell edge, length unit (an interaction reach, e.g. a diameter).
    max_cells : int, optional
        Limit on the total number of cells: while the grid has more, every count is
        halved (integer division, at least 1).  The cells only grow, so they stay at
        least ``cell_min`` wide.

    Returns
    -------
    ndarray, shape (3,), int64, each ≥ 1.  The cell lengths are ``box / nc``.
    """
    nc = np.maximum(np.floor(np.asarray(box, dtype=np.float64) / cell_min).astype(np.int64), 1)
    if max_cells is not None:
        while np.prod(nc) > max_cells:
            nc = np.maximum(nc // 2, 1)
    return nc


def cell_coords(positions, box, nc, rule: str = "fraction") -> np.ndarray:
    """Integer cell coordinates (N, 3) of positions on a grid of ``nc`` cells per axis.

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
        Length unit, in ``[0, L]`` (a coordinate at or beyond the edge is clamped
        into the edge cell).
    box : ndarray, shape (3,)
    nc : ndarray, shape (3,), int64
    rule : {"fraction", "length"}
        The floating-point formula (see the module notes): ``v / L * n`` or ``v / (L / n)``.

    Returns
    -------
    ndarray, shape (N, 3), int64, each in ``[0, nc - 1]``.
    """
    box = np.asarray(box, dtype=np.float64)
    if rule == "fraction":
        g = (positions / box * nc).astype(np.int64)
    elif rule == "length":
        g = (positions / (box / nc)).astype(np.int64)
    else:
        raise ValueError(f"rule: expected one of {RULES}, got {rule!r}")
    return np.clip(g, 0, nc - 1)


def spatial_order(positions, box, nc, rule: str = "fraction") -> np.ndarray:
    """A permutation that sorts particles by cell (x slowest, z fastest; stable).

    Neighbours then sit close together in memory, which speeds up the kernels from
    N ~ 10^4 on.  ``order[k]`` is the input index of the k-th particle.

    Parameters
    ----------
    positions, box, nc, rule
        As :func:`cell_coords`.

    Returns
    -------
    ndarray, shape (N,), int64.
    """
    if rule not in RULES:
        raise ValueError(f"rule: expected one of {RULES}, got {rule!r}")
    box = np.asarray(box, dtype=np.float64)
    nc = np.asarray(nc, dtype=np.int64)
    if np.prod(nc) <= MAX_SORT_CELLS:
        from ._geometry_kernels import cell_sort

        # a counting sort (one pass to count, one to place): 10^6 particles in ~20 ms, where
        # numpy's argsort of the keys took 0.1-0.3 s (docs/generator.md, "Large N")
        return cell_sort(np.ascontiguousarray(positions, dtype=np.float64), box, nc, rule == "length")
    g = cell_coords(positions, box, nc, rule)
    key = (g[:, 0] * nc[1] + g[:, 1]) * nc[2] + g[:, 2]
    return np.argsort(key, kind="stable").astype(np.int64)


def rsa_place(
    radii,
    box,
    *,
    seed: int,
    periodic=(True, True, True),
    lo=None,
    hi=None,
    order=None,
    max_trials: int = NO_CAP,
    max_attempts: int = NO_CAP,
    rule: str = "fraction",
    max_cells_per_axis: int = NO_CAP,
    all_images: bool = False,
):
    """Random sequential addition of non-overlapping spheres, periodic or between walls.

    Spheres are placed one by one, in ``order``, at uniformly random centres; a trial
    that overlaps an already placed sphere is rejected.  A cell grid (cells at least
    one largest diameter wide) keeps each trial O(1).  Equal spheres jam at φ ≈ 0.38.

    Parameters
    ----------
    radii : array_like, shape (N,)
        Length unit.
    box : ndarray, shape (3,)
        Edge lengths, length unit.
    seed : int
        Seed of numba's generator (``0 <= seed < 2**32``); the result is reproducible.
    periodic : array_like of 3 bool
        Periodic axes use the minimum image; the others are bounded by walls.
    lo, hi : array_like, shape (3,), optional
        Range of centres per axis (default ``[0, L)``); along a wall axis the caller
        keeps centres one radius inside, e.g. ``lo = r``, ``hi = L - r``.
    order : array_like of int, shape (N,), optional
        Placing order (default: as given).  Sphere ``order[q]`` is placed q-th.
    max_trials : int
        Trials per sphere; when one sphere finds no room, placing stops.
    max_attempts : int
        Trials in all.
    rule : {"fraction", "length"}
        Cell index rule (module notes).
    max_cells_per_axis : int
        Limit on the grid's cells per axis.
    all_images : bool
        Only used in a box less than three cells wide along some axis, where every
        placed sphere is tested: True tests every periodic image within two box
        lengths and rejects a sphere that would touch its own image; False tests the
        nearest image only.

    Returns
    -------
    positions : ndarray, shape (N, 3)
        Centres; zeros for spheres not placed.
    placed : int
        Spheres placed (< N when a budget ran out: the remaining spheres of ``order``).
    """
    r = np.ascontiguousarray(radii, dtype=np.float64)
    n = r.shape[0]
    L = np.asarray(box, dtype=np.float64)
    lo = np.zeros(3) if lo is None else np.asarray(lo, dtype=np.float64)
    hi = L.copy() if hi is None else np.asarray(hi, dtype=np.float64)
    order = np.arange(n, dtype=np.int64) if order is None else np.asarray(order, dtype=np.int64)
    if rule not in RULES:
        raise ValueError(f"rule: expected one of {RULES}, got {rule!r}")
    from ._geometry_kernels import rsa_kernel

    out = np.zeros((n, 3))
    placed = rsa_kernel(
        r,
        order,
        L,
        np.asarray(periodic, dtype=np.bool_),
        lo,
        hi,
        int(seed),
        int(max_trials),
        int(max_attempts),
        rule == "length",
        int(max_cells_per_axis),
        bool(all_images),
        out,
    )
    return out, int(placed)


def __getattr__(name):
    # numba is imported only when a kernel is asked for: ``import hardpack`` (the packing
    # file, the exports) stays free of it, as hardpack/__init__.py promises
    if name in KERNELS:
        from . import _geometry_kernels

        return getattr(_geometry_kernels, name)
    raise AttributeError(f"module 'hardpack.geometry' has no attribute {name!r}")
