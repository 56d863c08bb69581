"""The numba primitives of :mod:`hardpack.geometry` (wraps, cells, random sequential addition).

Import them from :mod:`hardpack.geometry`; its notes explain the two cell index rules
and the three wraps.  Arrays and scalars only.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._numba import JIT


# ====================================================================== numba side: wraps
@njit(**JIT, inline="always")
def wrap_floor(v, L):
    """``v - L floor(v / L)``, with a result that rounds to ``L`` mapped to 0 (relax's wrap)."""
    v = v - L * np.floor(v / L)
    if v >= L:
        v = 0.0
    return v


@njit(**JIT, inline="always")
def wrap_coord(v, L):
    """``v`` wrapped into ``[0, L)``: untouched if inside, else :func:`wrap_floor`, clamped (LS's wrap)."""
    if v < 0.0 or v >= L:
        v = wrap_floor(v, L)
        if v < 0.0:
            v = 0.0
    return v


@njit(**JIT)
def wrap_into(x, box, periodic, out):
    """Copy ``x`` (N, 3) into ``out`` (N, 3), :func:`wrap_floor` along periodic axes.

    Parameters
    ----------
    x : ndarray (N, 3), float64
        Positions, length unit.
    box : ndarray (3,), float64
    periodic : ndarray (3,), bool
    out : ndarray (N, 3), float64
        Written.
    """
    n = x.shape[0]
    for i in range(n):
        for d in range(3):
            v = x[i, d]
            if periodic[d]:
                v = wrap_floor(v, box[d])
            out[i, d] = v


@njit(**JIT, parallel=True)
def wrap_into_par(x, box, periodic, out):
    """:func:`wrap_into` on numba's threads (the same values)."""
    n = x.shape[0]
    for i in prange(n):
        for d in range(3):
            v = x[i, d]
            if periodic[d]:
                v = wrap_floor(v, box[d])
            out[i, d] = v


# ====================================================================== numba side: cells
@njit(**JIT)
def grid_counts(box, cell_min, max_per_axis):
    """Cells per axis (3,) int64: ``floor(L / cell_min)``, within ``[1, max_per_axis]``.

    The same counts as :func:`cell_counts` without ``max_cells``; pass :data:`hardpack.geometry.NO_CAP`
    for no limit per axis.
    """
    nc = np.empty(3, np.int64)
    for d in range(3):
        k = int(box[d] / cell_min)  # truncation is floor: the ratio is positive
        nc[d] = min(max(k, 1), max_per_axis)
    return nc


@njit(**JIT, inline="always")
def cell_of(v, L, n):
    """Cell index of coordinate ``v`` on ``n`` cells of box length ``L``, rule "fraction", clamped."""
    c = int(v / L * n)
    if c < 0:
        c = 0
    elif c >= n:
        c = n - 1
    return c


@njit(**JIT, inline="always")
def cell_of_length(v, clen, n):
    """Cell index of coordinate ``v`` on ``n`` cells of length ``clen``, rule "length", clamped."""
    c = int(v / clen)
    if c < 0:
        c = 0
    elif c >= n:
        c = n - 1
    return c


@njit(**JIT)
def cell_sort(positions, box, nc, length_rule):
    """The stable permutation of ``positions`` by cell (x slowest, z fastest): a counting sort.

    O(N + cells), one pass to count and one to place.  ``length_rule`` selects
    :func:`cell_of_length` (cells of length ``box / nc``), else :func:`cell_of`.  Ties keep the
    input order, so the result is :func:`numpy.argsort` (``kind="stable"``) of the cell keys.
    """
    n = positions.shape[0]
    clen = box / nc
    ncell = nc[0] * nc[1] * nc[2]
    key = np.empty(n, np.int64)
    start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        k = 0
        for d in range(3):
            if length_rule:
                c = cell_of_length(positions[i, d], clen[d], nc[d])
            else:
                c = cell_of(positions[i, d], box[d], nc[d])
            k = k * nc[d] + c
        key[i] = k
        start[k + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    order = np.empty(n, np.int64)
    for i in range(n):
        k = key[i]
        order[start[k]] = i
        start[k] += 1
    return order


@njit(**JIT)
def cell_list(x, box, nc):
    """Linked-list cells of positions ``x`` (N, 3) on ``nc`` cells per axis, rule "fraction".

    Returns
    -------
    head : ndarray (nc_x nc_y nc_z,), int64
        First particle of each cell (flat index ``(c_x nc_y + c_y) nc_z + c_z``), -1 if empty.
    nxt : ndarray (N,), int64
        Next particle of the same cell, -1 at the end.  A cell lists its particles
        from the highest index down.
    cidx : ndarray (N, 3), int64
        Cell coordinates of each particle.
    """
    n = x.shape[0]
    head = np.full(nc[0] * nc[1] * nc[2], -1, np.int64)
    nxt = np.empty(n, np.int64)
    cidx = np.empty((n, 3), np.int64)
    for i in range(n):
        for d in range(3):
            cidx[i, d] = cell_of(x[i, d], box[d], nc[d])
        c = (cidx[i, 0] * nc[1] + cidx[i, 1]) * nc[2] + cidx[i, 2]
        nxt[i] = head[c]
        head[c] = i
    return head, nxt, cidx


# ====================================================================== numba side: RSA
@njit(**JIT, inline="always")
def _touches(j, p, rp, pos, radii, box, periodic):
    """True if sphere j (placed) overlaps a sphere of radius ``rp`` at ``p`` (nearest image)."""
    d2 = 0.0
    for d in range(3):
        dd = pos[j, d] - p[d]
        if periodic[d]:
            dd -= box[d] * np.round(dd / box[d])
        d2 += dd * dd
    s = radii[j] + rp
    return d2 < s * s


@njit(**JIT)
def _free_in_cells(p, c, rp, pos, radii, box, periodic, nc, head, nxt):
    """No placed sphere in the 27 cells around cell ``c`` overlaps (beyond a wall: no cell)."""
    for a in range(-1, 2):
        ca = c[0] + a
        if not periodic[0] and (ca < 0 or ca >= nc[0]):
            continue
        ca %= nc[0]
        for b in range(-1, 2):
            cb = c[1] + b
            if not periodic[1] and (cb < 0 or cb >= nc[1]):
                continue
            cb %= nc[1]
            for e in range(-1, 2):
                ce = c[2] + e
                if not periodic[2] and (ce < 0 or ce >= nc[2]):
                    continue
                ce %= nc[2]
                j = head[(ca * nc[1] + cb) * nc[2] + ce]
                while j >= 0:
                    if _touches(j, p, rp, pos, radii, box, periodic):
                        return False
                    j = nxt[j]
    return True


@njit(**JIT)
def _free_all(p, rp, pos, radii, box, periodic, order, placed, all_images):
    """No placed sphere overlaps: every one tested (boxes under three cells wide)."""
    if not all_images:
        for q in range(placed):
            if _touches(order[q], p, rp, pos, radii, box, periodic):
                return False
        return True
    for q in range(placed):
        j = order[q]
        s = radii[j] + rp
        # every periodic image within reach
        for sx in range(-2, 3):
            for sy in range(-2, 3):
                for sz in range(-2, 3):
                    dx = pos[j, 0] + sx * box[0] - p[0]
                    dy = pos[j, 1] + sy * box[1] - p[1]
                    dz = pos[j, 2] + sz * box[2] - p[2]
                    if dx * dx + dy * dy + dz * dz < s * s:
                        return False
    # a sphere must not touch its own image either
    return not (2.0 * rp >= box.min())


@njit(**JIT)
def rsa_kernel(
    radii,
    order,
    box,
    periodic,
    lo,
    hi,
    seed,
    max_trials,
    max_attempts,
    length_rule,
    max_cells_per_axis,
    all_images,
    out,
):
    """The kernel of :func:`rsa_place` (same parameters; ``length_rule`` is ``rule == "length"``).

    Writes the centres into ``out`` (N, 3) and returns the number placed.  Each trial
    draws x, y, z in turn as ``lo + U (hi - lo)`` from numba's generator seeded with
    ``seed`` (three draws per trial, placed or not).
    """
    # numba's legacy generator (numba has no seeded Generator objects); its stream is the contract
    np.random.seed(seed)  # noqa: NPY002
    n = radii.shape[0]
    nc = grid_counts(box, 2.0 * radii.max(), max_cells_per_axis)
    clen = np.empty(3)
    for d in range(3):
        clen[d] = box[d] / nc[d]
    use_cells = nc[0] >= 3 and nc[1] >= 3 and nc[2] >= 3
    head = np.full(nc[0] * nc[1] * nc[2], -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    p = np.empty(3)
    c = np.empty(3, np.int64)
    attempts = 0
    for q in range(n):
        i = order[q]
        rp = radii[i]
        ok = False
        trials = 0
        while trials < max_trials and attempts < max_attempts:
            trials += 1
            attempts += 1
            for d in range(3):
                p[d] = lo[d] + np.random.random() * (hi[d] - lo[d])  # noqa: NPY002
                if length_rule:
                    c[d] = cell_of_length(p[d], clen[d], nc[d])
                else:
                    c[d] = cell_of(p[d], box[d], nc[d])
            if use_cells:
                ok = _free_in_cells(p, c, rp, out, radii, box, periodic, nc, head, nxt)
            else:
                ok = _free_all(p, rp, out, radii, box, periodic, order, q, all_images)
            if ok:
                for d in range(3):
                    out[i, d] = p[d]
                cell = (c[0] * nc[1] + c[1]) * nc[2] + c[2]
                nxt[i] = head[cell]
                head[cell] = i
                break
        if not ok:
            return q
    return n
