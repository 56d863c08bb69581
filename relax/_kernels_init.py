"""Random dilute starting configurations (numba kernel; arrays and scalars only)."""

from __future__ import annotations

import numpy as np
from numba import njit

from hardpack._numba import JIT


@njit(**JIT, inline="always")
def _overlaps(j, placed, out, p, R, box, periodic):
    """True if placed sphere j overlaps the candidate centre ``p`` of sphere ``placed`` (minimum image)."""
    d2 = 0.0
    for d in range(3):
        dd = out[j, d] - p[d]
        if periodic[d]:
            dd -= box[d] * np.round(dd / box[d])
        d2 += dd * dd
    s = R[j] + R[placed]
    return d2 < s * s


@njit(**JIT)
def rsa_fill(R, box, periodic, zlo, zhi, seed, max_attempts, out):
    """Random sequential addition of spheres of radii ``R`` (placed largest first by the caller).

    Parameters
    ----------
    R : (N,) float64 radii.
    box : (3,) float64.
    periodic : (3,) bool.  Along a non-periodic axis centres lie in [zlo, zhi].
    zlo, zhi : float, range of centres along a non-periodic z.
    seed : int, seed of numba's generator.
    max_attempts : int, total trial budget.
    out : (N,3) float64, filled with centres.

    Returns
    -------
    int
        Number of spheres placed (< N when the budget ran out).
    """
    np.random.seed(seed)
    n = R.shape[0]
    rmax = R.max()
    cut = 2.0 * rmax
    nc = np.empty(3, np.int64)
    for d in range(3):
        nc[d] = max(1, int(box[d] / cut))
    head = np.full(nc[0] * nc[1] * nc[2], -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    placed = 0
    attempts = 0
    p = np.empty(3)
    c = np.empty(3, np.int64)
    while placed < n and attempts < max_attempts:
        attempts += 1
        for d in range(3):
            if periodic[d]:
                p[d] = np.random.random() * box[d]
            else:
                p[d] = zlo + np.random.random() * (zhi - zlo)
            c[d] = min(nc[d] - 1, max(0, int(p[d] / box[d] * nc[d])))
        ok = True
        for a in range(-1, 2):
            if not ok:
                break
            for b in range(-1, 2):
                if not ok:
                    break
                for e in range(-1, 2):
                    ca = c[0] + a
                    cb = c[1] + b
                    ce = c[2] + e
                    if (not periodic[2]) and (ce < 0 or ce >= nc[2]):
                        continue
                    if nc[0] < 3 and a != 0 or nc[1] < 3 and b != 0 or nc[2] < 3 and e != 0:
                        continue
                    ca %= nc[0]
                    cb %= nc[1]
                    ce %= nc[2]
                    j = head[(ca * nc[1] + cb) * nc[2] + ce]
                    while j >= 0:
                        if _overlaps(j, placed, out, p, R, box, periodic):
                            ok = False
                            break
                        j = nxt[j]
                    if not ok:
                        break
        if nc[0] < 3 or nc[1] < 3 or nc[2] < 3:
            # tiny boxes: brute force over everything placed
            ok = True
            for j in range(placed):
                if _overlaps(j, placed, out, p, R, box, periodic):
                    ok = False
                    break
        if ok:
            for d in range(3):
                out[placed, d] = p[d]
            cc = (c[0] * nc[1] + c[1]) * nc[2] + c[2]
            nxt[placed] = head[cc]
            head[cc] = placed
            placed += 1
    return placed
