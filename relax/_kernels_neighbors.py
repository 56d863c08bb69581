"""Neighbour lists for the relaxer (numba kernels; arrays and scalars only).

A half list in CSR form: for particle i the entries ``start[i]:start[i+1]``
hold neighbours j > i, each with the integer periodic image ``shift`` such
that ``x[j] + shift * L - x[i]`` is the minimum-image separation at build
time.  Positions are wrapped into the box at build time and then move freely
(unwrapped) until the next build, so the shift stays valid.  A pair is listed
if its centre distance is below ``R_i + R_j + skin``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

# the wraps (re-exported for the step kernels) and the cell grid are hardpack's shared primitives
from hardpack._numba import JIT
from hardpack.geometry import NO_CAP, cell_list, grid_counts, wrap_into, wrap_into_par  # noqa: F401


@njit(**JIT, inline="always")
def _add_if_near(i, j, x, R, box, periodic, skin, nbj, nbs, k):
    """List pair (i, j) as entry ``k`` if closer than ``R_i + R_j + skin``; return the new count.

    The minimum-image shift of j is stored with the entry.  Entries beyond the
    buffer capacity are counted but not written (the caller grows the buffers).
    """
    d2 = 0.0
    s0 = 0
    s1 = 0
    s2 = 0
    for d in range(3):
        dd = x[j, d] - x[i, d]
        s = 0
        if periodic[d]:
            s = -int(np.round(dd / box[d]))
            dd += s * box[d]
        d2 += dd * dd
        if d == 0:
            s0 = s
        elif d == 1:
            s1 = s
        else:
            s2 = s
    c = R[i] + R[j] + skin
    if d2 < c * c:
        if k < nbj.shape[0]:
            nbj[k] = j
            nbs[k, 0] = s0
            nbs[k, 1] = s1
            nbs[k, 2] = s2
        k += 1
    return k


@njit(**JIT, inline="always")
def _neighbour_cell(c, nc, periodic):
    """A neighbour cell coordinate c ∈ [−1, nc] along one axis: wrapped if the axis is
    periodic, −1 if it lies beyond a wall."""
    if c < 0 or c >= nc:
        if not periodic:
            return -1
        return c % nc
    return c


@njit(**JIT)
def build_half_list(x, R, box, periodic, skin, start, nbj, nbs):
    """Fill a half neighbour list.

    Parameters
    ----------
    x : (N,3) float64, wrapped positions.
    R : (N,) float64 radii.
    box : (3,) float64.
    periodic : (3,) bool.
    skin : float, extra distance beyond contact, length unit.
    start : (N+1,) int64, out.
    nbj : (cap,) int64, out.
    nbs : (cap,3) int32, out.

    Returns
    -------
    int
        Number of entries needed.  If it exceeds ``cap`` the list is
        incomplete and the caller must grow the buffers and call again.
    """
    n = x.shape[0]
    rmax = 0.0
    for i in range(n):
        if R[i] > rmax:
            rmax = R[i]
    cut = 2.0 * rmax + skin
    nc = grid_counts(box, cut, NO_CAP)
    brute = False
    for d in range(3):
        if periodic[d] and nc[d] < 3:
            brute = True
    k = 0
    if brute:
        for i in range(n):
            start[i] = k
            for j in range(i + 1, n):
                k = _add_if_near(i, j, x, R, box, periodic, skin, nbj, nbs, k)
        start[n] = k
        return k
    head, nxt, cidx = cell_list(x, box, nc)
    for i in range(n):
        start[i] = k
        for a in range(-1, 2):
            ca = _neighbour_cell(cidx[i, 0] + a, nc[0], periodic[0])
            if ca < 0:
                continue
            for b in range(-1, 2):
                cb = _neighbour_cell(cidx[i, 1] + b, nc[1], periodic[1])
                if cb < 0:
                    continue
                for e in range(-1, 2):
                    ce = _neighbour_cell(cidx[i, 2] + e, nc[2], periodic[2])
                    if ce < 0:
                        continue
                    if nc[0] == 1 and a != 0 or nc[1] == 1 and b != 0 or nc[2] == 1 and e != 0:
                        continue
                    j = head[(ca * nc[1] + cb) * nc[2] + ce]
                    while j >= 0:
                        if j > i:
                            k = _add_if_near(i, j, x, R, box, periodic, skin, nbj, nbs, k)
                        j = nxt[j]
    start[n] = k
    return k


@njit(**JIT)
def remap_history(start_old, nbj_old, hist_old, start_new, nbj_new, hist_new):
    """Carry per-pair history (M, w) from an old list to a new one (w = 3: the Mindlin spring; 6: and
    the rolling spring).

    Pairs are matched by (i, j); a pair absent from the old list starts at zero.
    Unique because the box exceeds twice the list cutoff (one image per pair).
    """
    n = start_new.shape[0] - 1
    w = hist_new.shape[1]
    for i in range(n):
        a0 = start_old[i]
        a1 = start_old[i + 1]
        for k in range(start_new[i], start_new[i + 1]):
            j = nbj_new[k]
            for c in range(w):
                hist_new[k, c] = 0.0
            for q in range(a0, a1):
                if nbj_old[q] == j:
                    for c in range(w):
                        hist_new[k, c] = hist_old[q, c]
                    break


# ------------------------------------------------------------------ multi-threaded versions
# The same lists, entry for entry (each row is searched exactly as build_half_list does it), built
# on numba's threads: a count pass and a fill pass over the rows, in parallel, around a prefix sum.


@njit(**JIT, inline="always")
def _search_row(i, x, R, box, periodic, skin, nc, cidx, head, nxt, nbj, nbs, k):
    """Row i of the half list from the cell list, in build_half_list's order; returns the new count."""
    for a in range(-1, 2):
        ca = _neighbour_cell(cidx[i, 0] + a, nc[0], periodic[0])
        if ca < 0:
            continue
        for b in range(-1, 2):
            cb = _neighbour_cell(cidx[i, 1] + b, nc[1], periodic[1])
            if cb < 0:
                continue
            for e in range(-1, 2):
                ce = _neighbour_cell(cidx[i, 2] + e, nc[2], periodic[2])
                if ce < 0:
                    continue
                if nc[0] == 1 and a != 0 or nc[1] == 1 and b != 0 or nc[2] == 1 and e != 0:
                    continue
                j = head[(ca * nc[1] + cb) * nc[2] + ce]
                while j >= 0:
                    if j > i:
                        k = _add_if_near(i, j, x, R, box, periodic, skin, nbj, nbs, k)
                    j = nxt[j]
    return k


@njit(**JIT, parallel=True)
def build_half_list_par(x, R, box, periodic, skin, start, nbj, nbs):
    """:func:`build_half_list` on numba's threads: the same list, entry for entry.

    The cell list is built serially (as there); the rows are searched twice in
    parallel, to count and, after a prefix sum, to fill.  When the count exceeds the
    capacity nothing is filled and the count is returned (the caller grows the buffers).
    """
    n = x.shape[0]
    rmax = 0.0
    for i in range(n):
        if R[i] > rmax:
            rmax = R[i]
    cut = 2.0 * rmax + skin
    nc = grid_counts(box, cut, NO_CAP)
    for d in range(3):
        if periodic[d] and nc[d] < 3:
            return build_half_list(x, R, box, periodic, skin, start, nbj, nbs)
    head, nxt, cidx = cell_list(x, box, nc)
    count = np.empty(n, np.int64)
    nbj0 = nbj[:0]
    nbs0 = nbs[:0]
    for i in prange(n):
        count[i] = _search_row(i, x, R, box, periodic, skin, nc, cidx, head, nxt, nbj0, nbs0, 0)
    start[0] = 0
    for i in range(n):
        start[i + 1] = start[i] + count[i]
    need = start[n]
    if need > nbj.shape[0]:
        return need
    for i in prange(n):
        _search_row(i, x, R, box, periodic, skin, nc, cidx, head, nxt, nbj, nbs, start[i])
    return need


@njit(**JIT, parallel=True)
def remap_history_par(start_old, nbj_old, hist_old, start_new, nbj_new, hist_new):
    """:func:`remap_history` on numba's threads (rows are independent)."""
    n = start_new.shape[0] - 1
    w = hist_new.shape[1]
    for i in prange(n):
        a0 = start_old[i]
        a1 = start_old[i + 1]
        for k in range(start_new[i], start_new[i + 1]):
            j = nbj_new[k]
            for c in range(w):
                hist_new[k, c] = 0.0
            for q in range(a0, a1):
                if nbj_old[q] == j:
                    for c in range(w):
                        hist_new[k, c] = hist_old[q, c]
                    break
