"""Cell grid of neighbour-shell centres and the per-particle neighbour lists.

Every particle i owns a *neighbour shell*: a sphere of radius ``rs[i]``
centred at ``c[i]`` (its position when the shell was built) that contains
the growing sphere until the shell-escape event.  Two spheres can only touch
if their shells overlap, so particle i's neighbour list holds every (j, s)
with ``|c_j + s∘L − c_i| < rs_i + rs_j``; ``s`` is the periodic image (an
integer triple, int8) of j seen from i.  Lists are symmetric: (j, s) is in
i's list exactly when (i, −s) is in j's.

Shell centres live in a cell grid (doubly linked lists per cell, so moving a
particle is O(1)).  With at least 3 cells per direction only the 27
surrounding cells are scanned; smaller boxes fall back to a scan of every
particle and every periodic image in range (used for N of a few dozen).

Arrays
------
c : float64 (N, 3)  shell centres, wrapped into [0, L).
rs : float64 (N,)   shell radii.
nb : int32 (N, cap), nb_n : int32 (N,)  neighbour lists, one packed entry per
    neighbour: ``j << sb | code`` with the image ``s`` as ``code`` (see
    :func:`image_code`), so a list row is one short run of int32.
head : int32 (ncell,), nxt, prv, cell_of : int32 (N,)  the cell lists.
:func:`cell_scan` gives one particle's packed entries (shell escapes);
:func:`image_scan` reports (j, s) unpacked (``out_j``, ``out_s``) in boxes too
small for the grid; :func:`build_lists` builds every list at once at a window's
start, testing each pair of shells once (2.2× faster than a search per particle).
"""

from __future__ import annotations

from numba import njit

from ._numba import JIT_HELPER


@njit(**JIT_HELPER)
def _coord(x, clen, nc):
    """Cell coordinate of x ∈ [0, L) along one axis, kept in [0, nc) against round-off."""
    k = int(x / clen)
    if k >= nc:
        k = nc - 1
    if k < 0:
        k = 0
    return k


@njit(**JIT_HELPER)
def _wrap_cell(k, nc):
    """A neighbour cell coordinate k ∈ [−1, nc] wrapped into [0, nc), and its image shift."""
    if k < 0:
        return k + nc, -1
    if k >= nc:
        return k - nc, 1
    return k, 0


@njit(**JIT_HELPER)
def cell_index(c, i, nc, clen):
    """Linear index of the cell holding shell centre ``c[i]``."""
    ix = _coord(c[i, 0], clen[0], nc[0])
    iy = _coord(c[i, 1], clen[1], nc[1])
    iz = _coord(c[i, 2], clen[2], nc[2])
    return (ix * nc[1] + iy) * nc[2] + iz


@njit(**JIT_HELPER)
def cell_insert(i, cell, head, nxt, prv, cell_of):
    h = head[cell]
    nxt[i] = h
    prv[i] = -1
    if h >= 0:
        prv[h] = i
    head[cell] = i
    cell_of[i] = cell


@njit(**JIT_HELPER)
def cell_remove(i, head, nxt, prv, cell_of):
    cell = cell_of[i]
    p = prv[i]
    n = nxt[i]
    if p >= 0:
        nxt[p] = n
    else:
        head[cell] = n
    if n >= 0:
        prv[n] = p
    cell_of[i] = -1


@njit(**JIT_HELPER)
def shells_overlap(i, j, ox, oy, oz, ci0, ci1, ci2, cj0, cj1, cj2, ri, rj):
    """Whether shell j, seen shifted by the image offset (ox, oy, oz) from i, overlaps shell i.

    Computed in a canonical order (lower index first) so that the answer for
    (i, j, s) and (j, i, -s) is bit-for-bit the same: lists stay symmetric.
    """
    if i <= j:
        dx = cj0 + ox - ci0
        dy = cj1 + oy - ci1
        dz = cj2 + oz - ci2
        cut = ri + rj
    else:
        dx = ci0 - ox - cj0
        dy = ci1 - oy - cj1
        dz = ci2 - oz - cj2
        cut = rj + ri
    return dx * dx + dy * dy + dz * dz < cut * cut


@njit(inline="always", **JIT_HELPER)
def _emit(out_j, out_s, m, j, sx, sy, sz):
    """Write neighbour (j, s) as entry m; the new count, or −1 if the buffers are full."""
    if m >= out_j.shape[0]:
        return -1
    out_j[m] = j
    out_s[m, 0] = sx
    out_s[m, 1] = sy
    out_s[m, 2] = sz
    return m + 1


@njit(**JIT_HELPER)
def cell_scan(i, c, rs, box, nc, clen, head, nxt, sb, mimg, out_e):
    """Packed entries ``j << sb | code`` of every (j, s) whose shell overlaps shell i (cell mode).

    Scans the 27 cells around shell i.  Returns the count, or −1 if
    ``out_e`` is too small (the caller grows it).  The distance test is
    written from i's side only, without a branch on the particle order: the
    kernel keeps lists symmetric by updating the other side from i's answer,
    so the two directions need not round alike (the canonical order of
    :func:`shells_overlap` cost a mispredicted branch per candidate, 5 % of
    the fluid at N = 10^4).
    """
    cap = out_e.shape[0]
    m = 0
    ci0 = c[i, 0]
    ci1 = c[i, 1]
    ci2 = c[i, 2]
    ri = rs[i]
    cx = _coord(ci0, clen[0], nc[0])
    cy = _coord(ci1, clen[1], nc[1])
    cz = _coord(ci2, clen[2], nc[2])
    for ddx in range(-1, 2):
        x, sx = _wrap_cell(cx + ddx, nc[0])
        ex = sx * box[0] - ci0
        for ddy in range(-1, 2):
            y, sy = _wrap_cell(cy + ddy, nc[1])
            ey = sy * box[1] - ci1
            for ddz in range(-1, 2):
                z, sz = _wrap_cell(cz + ddz, nc[2])
                ez = sz * box[2] - ci2
                code = image_code(sx, sy, sz, mimg)
                j = head[(x * nc[1] + y) * nc[2] + z]
                while j >= 0:
                    dx = c[j, 0] + ex
                    dy = c[j, 1] + ey
                    dz = c[j, 2] + ez
                    cut = ri + rs[j]
                    if dx * dx + dy * dy + dz * dz < cut * cut and j != i:
                        if m >= cap:
                            return -1
                        out_e[m] = (j << sb) | code
                        m += 1
                    j = nxt[j]
    return m


@njit(**JIT_HELPER)
def image_scan(i, c, rs, box, nimg, out_j, out_s):
    """Every (j, s) whose shell overlaps shell i, by a scan of all particles and images.

    For boxes too small for the cell grid (N of a few dozen).  ``nimg`` is
    the largest |s| component to try.  Returns the count, or −1 if ``out_j``
    is too small (the caller grows it).
    """
    m = 0
    n = c.shape[0]
    for j in range(n):
        for sx in range(-nimg[0], nimg[0] + 1):
            for sy in range(-nimg[1], nimg[1] + 1):
                for sz in range(-nimg[2], nimg[2] + 1):
                    if j == i and sx == 0 and sy == 0 and sz == 0:
                        continue
                    if shells_overlap(
                        i,
                        j,
                        sx * box[0],
                        sy * box[1],
                        sz * box[2],
                        c[i, 0],
                        c[i, 1],
                        c[i, 2],
                        c[j, 0],
                        c[j, 1],
                        c[j, 2],
                        rs[i],
                        rs[j],
                    ):
                        m = _emit(out_j, out_s, m, j, sx, sy, sz)
                        if m < 0:
                            return -1
    return m


@njit(**JIT_HELPER)
def image_code(sx, sy, sz, m):
    """Code of the image (sx, sy, sz), |s_d| ≤ m, in [0, (2m+1)³).

    The reversed image −s has code (2m+1)³ − 1 − code.
    """
    b = 2 * m + 1
    return ((sx + m) * b + (sy + m)) * b + (sz + m)


@njit(**JIT_HELPER)
def list_has(buf, m, e):
    """Whether the packed entry ``e`` is among ``buf[:m]``."""
    for k in range(m):
        if buf[k] == e:
            return True
    return False


@njit(**JIT_HELPER)
def list_remove(j, e, nb, nb_n):
    """Remove the packed entry ``e`` from j's list (its last entry takes the place)."""
    last = nb_n[j] - 1
    for k in range(last + 1):
        if nb[j, k] == e:
            nb[j, k] = nb[j, last]
            nb_n[j] = last
            return


@njit(**JIT_HELPER)
def list_append(j, e, nb, nb_n):
    """Append the packed entry ``e`` to j's list; False if the list is full."""
    k = nb_n[j]
    if k >= nb.shape[1]:
        return False
    nb[j, k] = e
    nb_n[j] = k + 1
    return True


@njit(**JIT_HELPER)
def build_lists(c, rs, box, nc, clen, head, nxt, nb, nb_n, sb, mimg):
    """Every particle's neighbour list from scratch, each pair of shells tested once.

    Sweeps the cells and, for each, itself and the 13 neighbour cells "after" it
    (offsets lexicographically > 0); a pair found with image s goes into both
    lists, (j, s) for i and (i, −s) for j.  Needs ≥ 3 cells per direction.
    Returns False if a list is full (the caller grows ``nb``).
    """
    n = c.shape[0]
    cap = nb.shape[1]
    ncode = (2 * mimg + 1) ** 3
    for i in range(n):
        nb_n[i] = 0
    for cx in range(nc[0]):
        for cy in range(nc[1]):
            for cz in range(nc[2]):
                ca = (cx * nc[1] + cy) * nc[2] + cz
                for ddx in range(0, 2):
                    for ddy in range(-1, 2):
                        for ddz in range(-1, 2):
                            if ddx == 0 and (ddy < 0 or (ddy == 0 and ddz < 0)):
                                continue
                            x, sx = _wrap_cell(cx + ddx, nc[0])
                            y, sy = _wrap_cell(cy + ddy, nc[1])
                            z, sz = _wrap_cell(cz + ddz, nc[2])
                            ox = sx * box[0]
                            oy = sy * box[1]
                            oz = sz * box[2]
                            cb = (x * nc[1] + y) * nc[2] + z
                            same = ddx == 0 and ddy == 0 and ddz == 0
                            code = image_code(sx, sy, sz, mimg)
                            rcode = ncode - 1 - code  # the reversed image −s
                            i = head[ca]
                            while i >= 0:
                                j = nxt[i] if same else head[cb]
                                while j >= 0:
                                    if shells_overlap(
                                        i,
                                        j,
                                        ox,
                                        oy,
                                        oz,
                                        c[i, 0],
                                        c[i, 1],
                                        c[i, 2],
                                        c[j, 0],
                                        c[j, 1],
                                        c[j, 2],
                                        rs[i],
                                        rs[j],
                                    ):
                                        ki = nb_n[i]
                                        kj = nb_n[j]
                                        if ki >= cap or kj >= cap:
                                            return False
                                        nb[i, ki] = (j << sb) | code
                                        nb_n[i] = ki + 1
                                        nb[j, kj] = (i << sb) | rcode
                                        nb_n[j] = kj + 1
                                    j = nxt[j]
                                i = nxt[i]
    return True
