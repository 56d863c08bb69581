"""The modified radial distribution g_z(Δr) of Eq. (dgz).

Eq. (dgz) (Song, Wang & Makse) for equal radii R:

    g_z(r) = (1/N) (R²/r²) Σ_i Σ_{j≠i} Θ(r_ij/(r − R) − 1) Θ((r + R)/r_ij − 1),   r > R,

the number of grains whose volume cuts the surface of a virtual sphere of
radius r around a grain, divided by the area ratio r²/R².  With
Δr = (r − R)/(2R), i.e. r = R(1 + 2Δr), a pair counts when

    2RΔr ≤ r_ij ≤ 2R(1 + Δr)   ⇔   Δr − 1 ≤ h_ij ≤ Δr,   h_ij = (r_ij − 2R)/(2R),

and the weight is 1/(1 + 2Δr)².  g_z(0) is the mechanical coordination Z of
contacting pairs, g_z(0.04) the geometrical coordination z of the paper.

Polydisperse generalisation (used here for all packings): the gap of a pair
is measured relative to its own contact distance σ_ij = R_i + R_j,
h_ij = (r_ij − σ_ij)/σ_ij, and the pair counts when Δr − 1 ≤ h_ij ≤ Δr.
This is "inflate every sphere by the same factor (1 + Δr) and count
contacts", it is symmetric in i and j, and for equal radii it is exactly
Eq. (dgz).  The normalisation 1/(1 + 2Δr)² is the same for every particle
because each virtual sphere is its grain scaled by 1 + 2Δr.

A contact tolerance ``contact_tol`` is added to the upper bound
(h_ij ≤ Δr + contact_tol): hard-sphere packings from event-driven jamming
touch only to within a small gap set by the final pressure.
"""

from __future__ import annotations

import numpy as np

from ._checks import check_positive, need


def _pair_gaps(packing, max_gap):
    from hardpack import near_pairs

    i, j, gap, _ = near_pairs(packing.positions, packing.radii, packing.box, max_gap, relative=True)
    return i, j, gap


def gz_from_gaps(gaps, n: int, dr, contact_tol: float = 0.0):
    """Evaluate Eq. (dgz) from the sorted relative gaps of all pairs.

    Parameters
    ----------
    gaps : ndarray, shape (M,)
        Relative gaps h_ij of every pair with h_ij ≤ max(dr) + contact_tol,
        each pair once, sorted ascending.
    n : int
        Number of particles N.
    dr : array_like
        Δr values (dimensionless, in contact distances), each ≥ 0.
    contact_tol : float
        Added to the upper bound of the pair condition.

    Returns
    -------
    ndarray, same shape as ``dr``
        g_z(Δr); each pair counts for both partners (hence the factor 2).
    """
    dr = np.asarray(dr, dtype=np.float64)
    hi = np.searchsorted(gaps, dr + contact_tol, side="right")
    lo = np.searchsorted(gaps, dr - 1.0, side="left")
    return 2.0 * (hi - lo) / n / (1.0 + 2.0 * dr) ** 2


class GZ:
    """g_z(Δr) of Eq. (dgz) on a grid of Δr (polydisperse generalisation in the module notes).

    Parameters
    ----------
    dr_max : float
        Largest Δr of the grid (dimensionless, in contact distances R_i + R_j;
        the paper plots up to ≈ 1.2).
    n_points : int
        Number of grid points from 0 to ``dr_max`` (inclusive).
    contact_tol : float
        Relative gap below which a hard-sphere pair counts as touching
        (default 1e-6; effect measured in ``docs/analysis.md``).

    Attributes (after :meth:`compute`)
    ----------------------------------
    dr : ndarray (n_points,)
    gz : ndarray (n_points,)
    """

    def __init__(self, dr_max: float = 1.2, n_points: int = 601, contact_tol: float = 1e-6):
        self.dr_max = check_positive("dr_max", dr_max)
        if int(n_points) != n_points or n_points < 2:
            raise ValueError(f"n_points: expected an integer >= 2, got {n_points!r}")
        self.n_points = int(n_points)
        self.contact_tol = check_positive("contact_tol", contact_tol, allow_zero=True)
        self._gz = None

    def __repr__(self) -> str:
        return f"GZ(dr_max={self.dr_max!r}, n_points={self.n_points}, contact_tol={self.contact_tol!r})"

    def compute(self, packing, gaps=None) -> "GZ":
        """Compute g_z on the grid.

        Parameters
        ----------
        packing : hardpack.Packing
        gaps : ndarray, optional
            Sorted relative gaps of all pairs up to at least ``dr_max + contact_tol``
            (to share one neighbour search with other measurements).
        """
        if gaps is None:
            _, _, gaps = _pair_gaps(packing, self.dr_max + self.contact_tol)
            gaps = np.sort(gaps)
        self._n = packing.n
        self._gaps = gaps
        self._dr = np.linspace(0.0, self.dr_max, self.n_points)
        self._gz = gz_from_gaps(gaps, packing.n, self._dr, self.contact_tol)
        return self

    dr = property(lambda self: (need(self, "_gz"), self._dr)[1], doc="Grid of Δr (dimensionless).")
    gz = property(lambda self: need(self, "_gz"), doc="g_z(Δr) on the grid (contacts per particle).")

    def at(self, dr):
        """g_z at arbitrary Δr in [0, dr_max] (exact, not interpolated)."""
        need(self, "_gz")
        d = np.asarray(dr, dtype=np.float64)
        if np.any(d < 0) or np.any(d > self.dr_max):
            raise ValueError(f"dr: must lie in [0, dr_max={self.dr_max}], got {dr!r}")
        out = gz_from_gaps(self._gaps, self._n, d, self.contact_tol)
        return float(out) if out.ndim == 0 else out
