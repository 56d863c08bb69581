"""Numba kernels for Eq. (vor1) and Eq. (vor2): ray lengths to the Voronoi boundary.

Every kernel takes arrays and scalars only.  The neighbour geometry of each
particle ``i`` is given in CSR form: rows ``start[i]:start[i+1]`` of ``unit``
(M, 3) hold the unit vectors r̂_ij of its candidate neighbours and ``offset``
(M,) the distance from particle i to the plane that separates it from j
along r̂_ij (r_ij / 2 for the Voronoi bisector of Eq. (vor1)).  Along a
direction ŝ the cell boundary lies at

    ρ_i(ŝ) = min_{j : ŝ·r̂_ij > 0} offset_ij / (ŝ·r̂_ij),

which is Eq. (vor1)'s ``r_ij / (2 ŝ·r̂_ij)`` for the bisector offset.

Parallel kernels (``prange`` over cells: :func:`cell_volumes`, :func:`ray_lengths`,
:func:`halfspace_volumes_both`, :func:`face_vectors`, :func:`plane_rows`) do per cell or
row exactly the arithmetic of their serial counterparts (:func:`naive_cell_volumes`,
:func:`halfspace_volumes`, the numpy expressions named in the docstrings), so the results are
the same bits for any thread count; tests/compare_tests/test_compare_kernels_voronoi.py checks it.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from hardpack._numba import JIT, JIT_FAST

#: Parallel variants (numba ``prange`` over cells: each cell's arithmetic is that of the serial
#: kernel, so results do not depend on the thread count).
JIT_PAR = dict(JIT, parallel=True)
JIT_FAST_PAR = dict(JIT_FAST, parallel=True)


@njit(**JIT_FAST)
def _ray(start, unit, offset, i, sx, sy, sz):
    best = np.inf
    for m in range(start[i], start[i + 1]):
        c = sx * unit[m, 0] + sy * unit[m, 1] + sz * unit[m, 2]
        if c > 0.0:
            t = offset[m] / c
            if t < best:
                best = t
    return best


@njit(**JIT_FAST_PAR)
def cell_volumes(start, unit, offset, dirs, weights):
    """Quadrature of Eq. (vor1): V_i = (1/3) Σ_k w_k ρ_i(ŝ_k)³ with Σ_k w_k = 4π.

    Parallel over cells; per cell the loop over planes is outside the loop over
    directions (vectorised over ŝ_k).  Every ρ_i(ŝ_k) is the minimum of the same
    ``offset/(ŝ·r̂)`` values as in :func:`naive_cell_volumes` (the serial reference)
    and the sum over k runs in the same order, so the results are the same bits
    (checked by tests/compare_tests/test_compare_kernels_voronoi.py).  Parameters and returns as there.
    """
    n = start.shape[0] - 1
    k = dirs.shape[0]
    sx = np.ascontiguousarray(dirs[:, 0])
    sy = np.ascontiguousarray(dirs[:, 1])
    sz = np.ascontiguousarray(dirs[:, 2])
    vol = np.empty(n)
    reach = np.empty(n)
    nblk = (n + 63) // 64
    for blk in prange(nblk):
        best = np.empty(k)
        for i in range(blk * 64, min(n, blk * 64 + 64)):
            best[:] = np.inf
            for m in range(start[i], start[i + 1]):
                u0, u1, u2, off = unit[m, 0], unit[m, 1], unit[m, 2], offset[m]
                for q in range(k):
                    c = sx[q] * u0 + sy[q] * u1 + sz[q] * u2
                    t = off / c if c > 0.0 else np.inf
                    if t < best[q]:
                        best[q] = t
            acc = 0.0
            far = 0.0
            for q in range(k):
                r = best[q]
                acc += weights[q] * r * r * r
                if r > far:
                    far = r
            vol[i] = acc / 3.0
            reach[i] = far
    return vol, reach


@njit(**JIT_FAST)
def naive_cell_volumes(start, unit, offset, dirs, weights):
    """Quadrature of Eq. (vor1): V_i = (1/3) Σ_k w_k ρ_i(ŝ_k)³ with Σ_k w_k = 4π (serial reference).

    Parameters
    ----------
    start : int64 (N + 1,)
    unit : float64 (M, 3)
    offset : float64 (M,)
    dirs : float64 (K, 3)
        Unit directions ŝ_k.
    weights : float64 (K,)
        Solid-angle weights, summing to 4π.

    Returns
    -------
    vol : float64 (N,)
        Cell volumes, length unit cubed.  ``inf`` when some direction has no
        bounding plane (the candidate list is incomplete).
    reach : float64 (N,)
        Largest ray length max_k ρ_i(ŝ_k): with candidates limited to centre
        distances below r_c the result is exact only if reach ≤ r_c / 2.
    """
    n = start.shape[0] - 1
    k = dirs.shape[0]
    vol = np.empty(n)
    reach = np.empty(n)
    for i in range(n):
        acc = 0.0
        far = 0.0
        for q in range(k):
            r = _ray(start, unit, offset, i, dirs[q, 0], dirs[q, 1], dirs[q, 2])
            acc += weights[q] * r * r * r
            if r > far:
                far = r
        vol[i] = acc / 3.0
        reach[i] = far
    return vol, reach


@njit(**JIT_FAST_PAR)
def ray_lengths(start, unit, offset, dirs):
    """ρ_i(ŝ) for one direction per particle: ``dirs`` has shape (N, 3).

    Returns
    -------
    float64 (N,)
        Distance from particle i to its Voronoi boundary along ``dirs[i]``,
        the radius of the sphere of Eq. (vor2)'s orientational volume W_i^s.
    """
    n = start.shape[0] - 1
    out = np.empty(n)
    for i in prange(n):
        out[i] = _ray(start, unit, offset, i, dirs[i, 0], dirs[i, 1], dirs[i, 2])
    return out


@njit(**JIT)
def halfspace_volumes(start, unit, offset, tol):
    """Exact volume of each cell {x : x·û_m ≤ d_m for its planes m}, in float64.

    Edges are the lines where two planes meet, clipped by every other plane;
    the volume is the sum of pyramids (1/3) d_m A_m with the face areas summed
    edge by edge (see :func:`_halfspace_cell`).  Degenerate vertices (more
    than three planes, as in FCC) add zero-length edges only.  A plane
    identical to an earlier one (same û within 1e-12 and d within ``tol``) is
    skipped.
    Serial; the analysis calls its parallel form :func:`halfspace_volumes_both`.

    Parameters
    ----------
    start : int64 (N + 1,)
    unit : float64 (M, 3)
    offset : float64 (M,)
        d_m > 0: the centre lies strictly inside every half-space.
    tol : float
        Length tolerance of "vertex on plane" and "vertex inside".

    Returns
    -------
    vol : float64 (N,)
        Cell volumes; ``nan`` when a cell has fewer than 4 planes or is unbounded
        (its vertices do not close a polytope).
    """
    n = start.shape[0] - 1
    vol = np.empty(n)
    for i in range(n):
        vol[i] = _halfspace_cell(unit[start[i] : start[i + 1]], offset[start[i] : start[i + 1]], tol)
    return vol


@njit(**JIT_PAR)
def halfspace_volumes_both(start, unit, offset, rstart, rrow, tol):
    """:func:`halfspace_volumes` with each face listed from both sides.

    The planes of cell i are its own rows ``start[i]:start[i+1]`` followed by the
    rows ``rrow[rstart[i]:rstart[i+1]]`` of the faces listed by the other cell,
    with the unit vector reversed (the cell of i seen from j's face list).  The
    same planes in the same order as the CSR of the concatenated lists, without
    storing it.
    """
    n = start.shape[0] - 1
    vol = np.empty(n)
    for i in prange(n):
        a, b = start[i], start[i + 1]
        ra, rb = rstart[i], rstart[i + 1]
        m = (b - a) + (rb - ra)
        u = np.empty((m, 3))
        d = np.empty(m)
        for t in range(b - a):
            u[t, 0] = unit[a + t, 0]
            u[t, 1] = unit[a + t, 1]
            u[t, 2] = unit[a + t, 2]
            d[t] = offset[a + t]
        for t in range(rb - ra):
            row = rrow[ra + t]
            w = (b - a) + t
            u[w, 0] = -unit[row, 0]
            u[w, 1] = -unit[row, 1]
            u[w, 2] = -unit[row, 2]
            d[w] = offset[row]
        vol[i] = _halfspace_cell(u, d, tol)
    return vol


@njit(**JIT)
def _halfspace_cell(u, d, tol):
    """Volume of one cell {x : x·u_m ≤ d_m} (see :func:`halfspace_volumes`); nan if degenerate.

    Edge by edge: the line where planes p and q meet, ``x0 + t (u_p × u_q)``,
    is clipped by every other plane to ``[lo, hi]``; a non-empty interval is an
    edge of both faces, with end points a and b.  Seen from outside face p the
    edge runs anticlockwise from a to b (and clockwise around face q), so the
    face area vectors are sums of (a × b)/2 and the volume is the sum of pyramids
    (1/3) d_m A_m = (1/6) Σ_edges [d_p (a × b)·u_p − d_q (a × b)·u_q].  Degenerate
    vertices (more than three planes, as in FCC) give edges of zero length,
    which add nothing.  The clipping is branch-free over the planes (the
    compiler vectorises it; 3.6× faster than the vertex enumeration it replaced,
    same volumes to 2e-15).
    """
    m = u.shape[0]
    if m < 4:
        return np.nan
    # the distinct planes, as rows (u_x, u_y, u_z, d) of w[:k]
    w = np.empty((m, 4))
    k = 0
    for p in range(m):
        dup = False
        for q in range(k):
            if (
                abs(u[p, 0] - w[q, 0]) < 1e-12
                and abs(u[p, 1] - w[q, 1]) < 1e-12
                and abs(u[p, 2] - w[q, 2]) < 1e-12
                and abs(d[p] - w[q, 3]) < tol
            ):
                dup = True
                break
        if not dup:
            w[k, 0] = u[p, 0]
            w[k, 1] = u[p, 1]
            w[k, 2] = u[p, 2]
            w[k, 3] = d[p]
            k += 1
    if k < 4:
        return np.nan
    total = 0.0
    nedge = 0
    for p in range(k):
        px, py, pz, dp = w[p, 0], w[p, 1], w[p, 2], w[p, 3]
        for q in range(p + 1, k):
            qx, qy, qz, dq = w[q, 0], w[q, 1], w[q, 2], w[q, 3]
            cx = py * qz - pz * qy
            cy = pz * qx - px * qz
            cz = px * qy - py * qx
            cc = cx * cx + cy * cy + cz * cz
            if cc < 1e-24:
                continue  # parallel planes
            # the point of both planes nearest the centre: (d_p (u_q × c) + d_q (c × u_p)) / |c|²
            x0 = (dp * (qy * cz - qz * cy) + dq * (cy * pz - cz * py)) / cc
            y0 = (dp * (qz * cx - qx * cz) + dq * (cz * px - cx * pz)) / cc
            z0 = (dp * (qx * cy - qy * cx) + dq * (cx * py - cy * px)) / cc
            # plane s: t g ≤ h bounds t above (g > 0) or below (g < 0); a plane parallel to the
            # line (|g| ≤ 1e-12) empties it if the line lies outside (h < −tol)
            lo = -np.inf
            hi = np.inf
            bad = 0.0
            for s in range(k):
                g = cx * w[s, 0] + cy * w[s, 1] + cz * w[s, 2]
                h = w[s, 3] - (x0 * w[s, 0] + y0 * w[s, 1] + z0 * w[s, 2])
                other = (s != p) & (s != q)
                t = h / g
                hi = min(hi, t if (g > 1e-12) & other else np.inf)
                lo = max(lo, t if (g < -1e-12) & other else -np.inf)
                bad = min(bad, h + tol if (abs(g) <= 1e-12) & other else 0.0)
            if lo >= hi or bad < 0.0:
                continue
            if lo == -np.inf or hi == np.inf:
                return np.nan  # unbounded cell
            ax, ay, az = x0 + lo * cx, y0 + lo * cy, z0 + lo * cz
            bx, by, bz = x0 + hi * cx, y0 + hi * cy, z0 + hi * cz
            ex = ay * bz - az * by
            ey = az * bx - ax * bz
            ez = ax * by - ay * bx
            total += dp * (ex * px + ey * py + ez * pz) - dq * (ex * qx + ey * qy + ez * qz)
            nedge += 1
    if nedge < 6:
        return np.nan
    return total / 6.0


@njit(**JIT_PAR)
def face_vectors(pos, box, i, j, vec, scale):
    """float64 image vectors of freud's faces: ``d0 + L·rint((scale·v − d0)/L)``, ``d0 = x_j − x_i``.

    Parameters
    ----------
    pos : float64 (N, 3)
        Centres (length unit).
    box : float64 (3,)
    i, j : int64 (M,)
        Face pairs.
    vec : (M, 3), float32 or float64
        freud's vectors from i to the image of j, in freud's units.
    scale : float
        freud's length unit in the packing's (ℓ of ``compare.voronoi._freud_box_points``).

    Returns
    -------
    float64 (M, 3)
        The vector from x_i to the same periodic image of x_j, from the float64 positions
        (the same operations as the numpy expression it replaces, so the same bits).
    """
    m = i.shape[0]
    out = np.empty((m, 3))
    for t in prange(m):
        for c in range(3):
            d0 = pos[j[t], c] - pos[i[t], c]
            v = np.float64(vec[t, c]) * scale
            out[t, c] = d0 + box[c] * np.rint((v - d0) / box[c])
    return out


@njit(**JIT)
def csr_order(n, keys):
    """Stable counting sort of row keys: ``start`` (n + 1,) and ``perm`` (M,) with keys[perm] sorted.

    ``perm`` equals ``np.argsort(keys, kind="stable")``.
    """
    m = keys.shape[0]
    start = np.zeros(n + 1, dtype=np.int64)
    for t in range(m):
        start[keys[t] + 1] += 1
    for a in range(n):
        start[a + 1] += start[a]
    nxt = start[:n].copy()
    perm = np.empty(m, dtype=np.int64)
    for t in range(m):
        w = nxt[keys[t]]
        nxt[keys[t]] = w + 1
        perm[w] = t
    return start, perm


@njit(**JIT_PAR)
def plane_rows(vec, perm):
    """Unit normals and bisector offsets of the rows ``vec[perm]``: û = v/|v|, d = |v|/2.

    |v| = sqrt((x² + z²) + y²), the order of numpy's ``einsum("ij,ij->i")`` on this
    path, so the bits equal those of ``vec / dist[:, None]`` and ``0.5 * dist``.
    """
    m = perm.shape[0]
    unit = np.empty((m, 3))
    offset = np.empty(m)
    for r in prange(m):
        t = perm[r]
        x, y, z = vec[t, 0], vec[t, 1], vec[t, 2]
        dist = np.sqrt((x * x + z * z) + y * y)
        unit[r, 0] = x / dist
        unit[r, 1] = y / dist
        unit[r, 2] = z / dist
        offset[r] = 0.5 * dist
    return unit, offset
