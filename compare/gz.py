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

import math
from typing import NamedTuple

import numpy as np

from ._checks import check_positive, need


def _pair_gaps(packing, max_gap):
    from hardpack import near_pairs

    i, j, gap, _ = near_pairs(packing.positions, packing.radii, packing.box, max_gap, relative=True)
    return i, j, gap


class PairScan(NamedTuple):
    """Result of :func:`scan_pairs` (arrays in the units of the relative gap)."""

    hi: np.ndarray  #: int64 (K,): pairs with h ≤ thr_hi[k]
    lo: np.ndarray  #: int64 (K,): pairs with h < thr_lo[k]
    i: np.ndarray  #: int64 (M,): near pairs, i < j, sorted by (i, j)
    j: np.ndarray  #: int64 (M,)
    gap: np.ndarray  #: float64 (M,): their relative gaps
    n_pairs: int  #: pairs with h ≤ max_gap
    min_gap: float  #: smallest relative gap of all pairs (inf if none)


#: Fixed number of work chunks of the pair scan (results do not depend on the thread count).
SCAN_CHUNKS = 256


def scan_pairs(positions, radii, box, max_gap: float, near_gap: float, thr_hi, thr_lo) -> PairScan:
    """Count all pairs with relative gap ≤ ``max_gap`` into a g_z grid; return the near pairs.

    One parallel cell-list pass (numba kernel :func:`compare._kernels_pairs.scan_cells`)
    replaces :func:`hardpack.near_pairs` + sorting when only counts per Δr are needed:
    the gaps are never stored, the pairs with h_ij ≤ ``near_gap`` are.  The gap of each
    pair is computed with the same floating-point operations as ``hardpack.near_pairs``
    (relative gap h_ij = (r_ij − σ_ij)/σ_ij), so ``hi``/``lo`` equal
    ``np.searchsorted(sorted_gaps, thr_hi, "right")`` / ``(…, thr_lo, "left")`` and the
    near pairs equal ``near_pairs(…, near_gap)`` element for element.

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
        Centres, wrapped into ``[0, L)``.
    radii : ndarray, shape (N,)
    box : ndarray, shape (3,)
    max_gap : float
        Largest relative gap counted.
    near_gap : float
        Largest relative gap of the returned pairs (≤ max_gap).
    thr_hi, thr_lo : array_like, shape (K,)
        Non-decreasing thresholds (for g_z: ``dr + contact_tol`` and ``dr − 1``).

    Returns
    -------
    PairScan

    Raises
    ------
    ValueError
        If a box length is not more than twice the search radius 2 R_max (1 + max_gap)
        (the message of ``hardpack.near_pairs``), or a threshold array is not non-decreasing.
    """
    from ._kernels_pairs import order_pairs, scan_cells

    positions = np.ascontiguousarray(positions, dtype=np.float64)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    box = np.ascontiguousarray(box, dtype=np.float64)
    thr_hi = np.ascontiguousarray(thr_hi, dtype=np.float64)
    thr_lo = np.ascontiguousarray(thr_lo, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] != 3 or radii.shape != (positions.shape[0],) or box.shape != (3,):
        raise ValueError(
            f"scan_pairs: expected positions (N, 3), radii (N,), box (3,), got "
            f"{positions.shape}, {radii.shape}, {box.shape}"
        )
    if thr_hi.ndim != 1 or thr_hi.shape != thr_lo.shape:
        raise ValueError(f"scan_pairs: thr_hi and thr_lo must be 1-d of one length, got {thr_hi.shape}, {thr_lo.shape}")
    if np.any(np.diff(thr_hi) < 0) or np.any(np.diff(thr_lo) < 0):
        raise ValueError("scan_pairs: thr_hi and thr_lo must be non-decreasing")
    if near_gap > max_gap:
        raise ValueError(f"scan_pairs: near_gap={near_gap} exceeds max_gap={max_gap}")
    n = positions.shape[0]
    k = thr_hi.shape[0]
    none = np.zeros(0, np.int64)
    if n < 2:
        return PairScan(np.zeros(k, np.int64), np.zeros(k, np.int64), none, none.copy(), np.zeros(0), 0, math.inf)
    reach = max(2.0 * float(radii.max()) * (1.0 + max_gap), 0.0)
    if reach * 2.0 >= box.min():
        raise ValueError(
            f"near_pairs: search radius {reach:.4g} is more than half the smallest box length "
            f"{box.min():.4g}; use a larger box (more particles) or a smaller max_gap"
        )
    side = reach * (1.0 + 1e-9)
    cap = max(1, int(math.ceil(2.0 * n ** (1.0 / 3.0))))
    ncell = np.array([max(1, min(cap, int(L // side))) if side > 0 else cap for L in box], dtype=np.int64)
    cidx = np.minimum((positions * (ncell / box)).astype(np.int64), ncell - 1)
    cid = (cidx[:, 0] * ncell[1] + cidx[:, 1]) * ncell[2] + cidx[:, 2]
    orig = np.argsort(cid, kind="stable")
    cell = cid[orig]
    cstart = np.zeros(int(ncell.prod()) + 1, dtype=np.int64)
    np.cumsum(np.bincount(cell, minlength=cstart.size - 1), out=cstart[1:])
    pos = positions[orig]
    rad = radii[orig]
    chunks = min(n, SCAN_CHUNKS)
    bounds = (np.arange(chunks + 1, dtype=np.int64) * n) // chunks
    reach2 = (reach * (1.0 + 1e-9)) ** 2
    args = (pos, rad, orig, cell, cstart, ncell, box, reach2, float(max_gap), float(near_gap), thr_hi, thr_lo, bounds)
    empty_i, empty_g = np.zeros(0, np.int64), np.zeros(0)
    hist_hi, hist_lo, n_near, n_pairs, min_gap = scan_cells(
        *args, False, np.zeros(n + 1, np.int64), empty_i, empty_i, empty_g
    )
    near_start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(n_near, out=near_start[1:])
    m = int(near_start[-1])
    pi, pj, pg = np.empty(m, np.int64), np.empty(m, np.int64), np.empty(m)
    if m:
        near_reach2 = (max(2.0 * float(radii.max()) * (1.0 + near_gap), 0.0) * (1.0 + 1e-9)) ** 2
        scan_cells(*args[:7], min(reach2, near_reach2), *args[8:], True, near_start, pi, pj, pg)
    i, j, g = order_pairs(n, pi, pj, pg)
    hi = np.cumsum(hist_hi.sum(axis=0))[:k]
    lo = np.cumsum(hist_lo.sum(axis=0))[:k]
    return PairScan(hi, lo, i, j, g, int(n_pairs.sum()), float(min_gap.min()))


def gz_from_counts(hi, lo, n: int, dr):
    """Eq. (dgz) from pair counts: ``hi[k]`` pairs with h ≤ dr_k + contact_tol, ``lo[k]`` with h < dr_k − 1.

    The same arithmetic as :func:`gz_from_gaps` (which takes the counts from sorted gaps).
    """
    dr = np.asarray(dr, dtype=np.float64)
    return 2.0 * (hi - lo) / n / (1.0 + 2.0 * dr) ** 2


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
    return gz_from_counts(hi, lo, n, dr)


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

    def compute(self, packing, gaps=None, counts=None) -> GZ:
        """Compute g_z on the grid.

        Parameters
        ----------
        packing : hardpack.Packing
        gaps : ndarray, optional
            Sorted relative gaps of all pairs up to at least ``dr_max + contact_tol``
            (to share one neighbour search with other measurements).
        counts : tuple (hi, lo) of int64 (n_points,), optional
            Instead of ``gaps``: the pair counts of :func:`scan_pairs` on this grid
            (thresholds ``dr + contact_tol`` and ``dr − 1``); :meth:`at` then
            recomputes the gaps when first asked.
        """
        self._dr = np.linspace(0.0, self.dr_max, self.n_points)
        self._n = packing.n
        if counts is not None:
            if gaps is not None:
                raise ValueError("GZ.compute: pass gaps or counts, not both")
            hi, lo = counts
            if np.shape(hi) != self._dr.shape or np.shape(lo) != self._dr.shape:
                raise ValueError(
                    f"counts: expected two arrays of shape ({self.n_points},), got {np.shape(hi)} and {np.shape(lo)}"
                )
            self._gaps, self._packing = None, packing
            self._gz = gz_from_counts(hi, lo, packing.n, self._dr)
            return self
        if gaps is None:
            _, _, gaps = _pair_gaps(packing, self.dr_max + self.contact_tol)
            gaps = np.sort(gaps)
        self._gaps = gaps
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
        if self._gaps is None:  # computed from counts: the sorted gaps once, on demand
            self._gaps = np.sort(_pair_gaps(self._packing, self.dr_max + self.contact_tol)[2])
            self._packing = None
        out = gz_from_gaps(self._gaps, self._n, d, self.contact_tol)
        return float(out) if out.ndim == 0 else out
