"""Numba kernels of the fused pair scan behind g_z (Eq. (dgz)) and the coordination numbers.

One cell-list pass over all pairs whose relative gap ``h_ij = (r_ij − σ_ij)/σ_ij``
(σ_ij = R_i + R_j) is at most ``max_gap``, in parallel over fixed chunks of
cell-ordered particles:

- the gaps are *counted* into the Δr grid of g_z (two histograms, one per
  bound of the pair condition Δr − 1 ≤ h_ij ≤ Δr + contact_tol), never stored;
- only the near pairs (h_ij ≤ ``near_gap``, a few per sphere) are written out.

Each gap is computed with the same floating-point operations, in the same
order, as :func:`hardpack.near_pairs` (minimum image ``d − L·rint(d/L)``,
round half to even like ``numpy.round``; ``r² = (x² + z²) + y²``, the order of
numpy's SIMD ``einsum`` on this path; ``(r − σ)/σ``), without fused
multiply-add, so gaps, counts and therefore g_z are bit-identical to the
sorted-gap evaluation of :func:`compare.gz.gz_from_gaps`.  Results do not
depend on the number of threads: each chunk's work is fixed, counts are
integers, and the near pairs are put in (i, j) order at the end.

Every kernel takes arrays and scalars only; :func:`compare.gz.scan_pairs`
builds the cell list, validates and calls them.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from hardpack._numba import JIT

#: ``JIT`` (IEEE semantics, no contraction) with numba's parallel loops.
JIT_PAR = dict(JIT, parallel=True)


@njit(**JIT)
def _first_at_least(thr, g):
    """Smallest k with thr[k] ≥ g (len(thr) if none); ``thr`` non-decreasing."""
    lo = 0
    hi = thr.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if thr[mid] >= g:
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit(**JIT)
def _first_above(thr, g):
    """Smallest k with thr[k] > g (len(thr) if none); ``thr`` non-decreasing."""
    lo = 0
    hi = thr.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if thr[mid] > g:
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit(**JIT_PAR)
def scan_cells(
    pos,
    rad,
    orig,
    cell,
    cstart,
    ncell,
    box,
    reach2,
    max_gap,
    near_gap,
    thr_hi,
    thr_lo,
    bounds,
    fill,
    near_start,
    out_i,
    out_j,
    out_g,
):
    """Count the gaps of all pairs into the g_z grid; count or write the near pairs.

    Parameters
    ----------
    pos : float64 (N, 3)
        Centres in cell order (a permutation of the packing's, values unchanged).
    rad : float64 (N,)
        Radii in cell order.
    orig : int64 (N,)
        Index in the packing of each cell-ordered particle.
    cell : int64 (N,)
        Flat cell index ``(cx·ny + cy)·nz + cz`` of each particle (non-decreasing).
    cstart : int64 (n_cells + 1,)
        Particles of cell c are rows ``cstart[c]:cstart[c+1]``.
    ncell : int64 (3,)
        Cells per direction; every cell edge is at least the search reach.
    box : float64 (3,)
    reach2 : float
        Squared centre-distance bound (with a margin): pairs beyond it are skipped
        before their gap is computed.  With ``fill`` the bound of the near pairs.
    max_gap : float
        Pairs with h_ij ≤ max_gap are counted.
    near_gap : float
        Pairs with h_ij ≤ near_gap are near pairs.
    thr_hi, thr_lo : float64 (K,)
        Non-decreasing grid thresholds ``dr + contact_tol`` and ``dr − 1``.
    bounds : int64 (C + 1,)
        Chunk c is cell-ordered particles ``bounds[c]:bounds[c+1]``.
    fill : bool
        False: count near pairs per particle; True: write them at ``near_start``.
    near_start : int64 (N + 1,)
        (fill) first output row of each cell-ordered particle's near pairs.
    out_i, out_j, out_g : (M_near,) int64, int64, float64
        (fill) near pairs, i < j in packing indices, rows grouped by particle.

    Returns
    -------
    hist_hi, hist_lo : int64 (C, K + 1)
        Per chunk: pairs whose first threshold with thr_hi[k] ≥ h (resp. thr_lo[k] > h) is k.
    n_near : int64 (N,)
        Near pairs owned by each cell-ordered particle (pairs with a later particle).
    n_pairs : int64 (C,)
        Pairs with h ≤ max_gap per chunk.
    min_gap : float64 (C,)
        Smallest gap per chunk (inf if none).
    """
    n = pos.shape[0]
    nchunk = bounds.shape[0] - 1
    k = thr_hi.shape[0]
    ny, nz = ncell[1], ncell[2]
    lx, ly, lz = box[0], box[1], box[2]
    hist_hi = np.zeros((nchunk, k + 1), dtype=np.int64)
    hist_lo = np.zeros((nchunk, k + 1), dtype=np.int64)
    n_near = np.zeros(n, dtype=np.int64)
    n_pairs = np.zeros(nchunk, dtype=np.int64)
    min_gap = np.full(nchunk, np.inf)
    for c in prange(nchunk):
        offs = np.empty((3, 3), dtype=np.int64)
        nof = np.empty(3, dtype=np.int64)
        npairs = 0
        gmin = np.inf
        for a in range(bounds[c], bounds[c + 1]):
            ca = cell[a]
            cz = ca % nz
            cy = (ca // nz) % ny
            cx = ca // (nz * ny)
            for dim in range(3):
                m = ncell[dim]
                cc = cx if dim == 0 else (cy if dim == 1 else cz)
                if m >= 3:
                    nof[dim] = 3
                    offs[dim, 0] = (cc + m - 1) % m
                    offs[dim, 1] = cc
                    offs[dim, 2] = (cc + 1) % m
                else:
                    nof[dim] = m
                    for q in range(m):
                        offs[dim, q] = q
            xa, ya, za = pos[a, 0], pos[a, 1], pos[a, 2]
            ra = rad[a]
            oa = orig[a]
            mine = 0
            w = near_start[a] if fill else 0
            for p in range(nof[0]):
                for q in range(nof[1]):
                    for r in range(nof[2]):
                        cb = (offs[0, p] * ny + offs[1, q]) * nz + offs[2, r]
                        b0 = cstart[cb]
                        if b0 <= a:
                            b0 = a + 1
                        for b in range(b0, cstart[cb + 1]):
                            dx = pos[b, 0] - xa
                            dy = pos[b, 1] - ya
                            dz = pos[b, 2] - za
                            dx = dx - lx * np.rint(dx / lx)
                            dy = dy - ly * np.rint(dy / ly)
                            dz = dz - lz * np.rint(dz / lz)
                            d2 = (dx * dx + dz * dz) + dy * dy
                            if d2 > reach2:
                                continue
                            sig = ra + rad[b]
                            g = (np.sqrt(d2) - sig) / sig
                            if not g <= max_gap:
                                continue
                            if g <= near_gap:
                                if fill:
                                    ob = orig[b]
                                    out_i[w] = min(oa, ob)
                                    out_j[w] = max(oa, ob)
                                    out_g[w] = g
                                    w += 1
                                else:
                                    mine += 1
                            if not fill:
                                npairs += 1
                                if g < gmin:
                                    gmin = g
                                hist_hi[c, _first_at_least(thr_hi, g)] += 1
                                hist_lo[c, _first_above(thr_lo, g)] += 1
            if not fill:
                n_near[a] = mine
        n_pairs[c] = npairs
        min_gap[c] = gmin
    return hist_hi, hist_lo, n_near, n_pairs, min_gap


@njit(**JIT)
def order_pairs(n, pi, pj, pg):
    """Near pairs in lexicographic (i, j) order: counting sort by i, insertion sort by j.

    Parameters
    ----------
    n : int
        Number of particles.
    pi, pj : int64 (M,)
        Pair indices, i < j, in any order.
    pg : float64 (M,)

    Returns
    -------
    i, j : int64 (M,), gap : float64 (M,)
        The same pairs sorted by (i, j) (pairs are distinct, so the order is unique).
    """
    m = pi.shape[0]
    start = np.zeros(n + 1, dtype=np.int64)
    for t in range(m):
        start[pi[t] + 1] += 1
    for a in range(n):
        start[a + 1] += start[a]
    fillp = start[:n].copy()
    i = np.empty(m, dtype=np.int64)
    j = np.empty(m, dtype=np.int64)
    g = np.empty(m)
    for t in range(m):
        w = fillp[pi[t]]
        fillp[pi[t]] = w + 1
        i[w] = pi[t]
        j[w] = pj[t]
        g[w] = pg[t]
    for a in range(n):
        for t in range(start[a] + 1, start[a + 1]):
            jj = j[t]
            gg = g[t]
            s = t - 1
            while s >= start[a] and j[s] > jj:
                j[s + 1] = j[s]
                g[s + 1] = g[s]
                s -= 1
            j[s + 1] = jj
            g[s + 1] = gg
    return i, j, g
