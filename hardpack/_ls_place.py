"""Random sequential addition of non-overlapping spheres (the LS start).

Spheres are placed largest first at uniformly random points of the periodic
box, rejecting any trial that overlaps an already placed sphere; a cell grid
of cell size ≥ the largest diameter keeps each trial O(1).  Random sequential
addition jams at φ ≈ 0.38 for equal spheres, so starting densities up to
about 0.35 are reached quickly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._numba import JIT


@njit(**JIT)
def rsa_place(radii, box, seed, max_trials):
    """Place spheres of ``radii`` (N,) in ``box`` (3,); return (positions (N,3), placed count).

    ``placed < N`` means ``max_trials`` trials per sphere did not find room.
    Uses numba's own generator seeded with ``seed`` (reproducible).
    """
    np.random.seed(seed)
    n = radii.shape[0]
    pos = np.zeros((n, 3))
    order = np.argsort(-radii, kind="mergesort")
    dmax = 2.0 * radii.max()
    nc = np.empty(3, np.int64)
    clen = np.empty(3)
    for d in range(3):
        k = int(math.floor(box[d] / dmax))
        if k < 1:
            k = 1
        if k > 512:
            k = 512
        nc[d] = k
        clen[d] = box[d] / k
    use_cells = nc[0] >= 3 and nc[1] >= 3 and nc[2] >= 3
    head = np.full(nc[0] * nc[1] * nc[2], -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    placed = 0
    for q in range(n):
        i = order[q]
        ri = radii[i]
        ok = False
        for trial in range(max_trials):
            px = np.random.random() * box[0]
            py = np.random.random() * box[1]
            pz = np.random.random() * box[2]
            free = True
            if use_cells:
                cx = min(int(px / clen[0]), nc[0] - 1)
                cy = min(int(py / clen[1]), nc[1] - 1)
                cz = min(int(pz / clen[2]), nc[2] - 1)
                for ddx in range(-1, 2):
                    if not free:
                        break
                    x = (cx + ddx) % nc[0]
                    for ddy in range(-1, 2):
                        if not free:
                            break
                        y = (cy + ddy) % nc[1]
                        for ddz in range(-1, 2):
                            z = (cz + ddz) % nc[2]
                            j = head[(x * nc[1] + y) * nc[2] + z]
                            while j >= 0:
                                dx = pos[j, 0] - px
                                dy = pos[j, 1] - py
                                dz = pos[j, 2] - pz
                                dx -= box[0] * round(dx / box[0])
                                dy -= box[1] * round(dy / box[1])
                                dz -= box[2] * round(dz / box[2])
                                s = radii[j] + ri
                                if dx * dx + dy * dy + dz * dz < s * s:
                                    free = False
                                    break
                                j = nxt[j]
                            if not free:
                                break
            else:
                for qq in range(q):
                    j = order[qq]
                    s = radii[j] + ri
                    # every periodic image within reach
                    for sx in range(-2, 3):
                        for sy in range(-2, 3):
                            for sz in range(-2, 3):
                                dx = pos[j, 0] + sx * box[0] - px
                                dy = pos[j, 1] + sy * box[1] - py
                                dz = pos[j, 2] + sz * box[2] - pz
                                if dx * dx + dy * dy + dz * dz < s * s:
                                    free = False
                    if not free:
                        break
                # a sphere must not touch its own image either
                if 2.0 * ri >= box.min():
                    free = False
            if free:
                ok = True
                pos[i, 0] = px
                pos[i, 1] = py
                pos[i, 2] = pz
                if use_cells:
                    cx = min(int(px / clen[0]), nc[0] - 1)
                    cy = min(int(py / clen[1]), nc[1] - 1)
                    cz = min(int(pz / clen[2]), nc[2] - 1)
                    cell = (cx * nc[1] + cy) * nc[2] + cz
                    nxt[i] = head[cell]
                    head[cell] = i
                break
        if not ok:
            return pos, placed
        placed += 1
    return pos, placed
