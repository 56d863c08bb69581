"""The named steps of the LS event loop: collision update, shell escape, next-event prediction,
and the prefetch that warms the caches for a prediction.

Each step works on the named tuples of :mod:`hardpack._ls_table` and is
inlined into the event loop of :func:`hardpack._ls_kernel.run_window`
(``inline="always"``: numba copies its body into the loop, so the split costs
no call and the compiled loop is the same as one written out).  The physics
and units are those of :mod:`hardpack._ls_collide`: lengths in the
generator's internal unit, unit masses, ``σ(t) = sigma0 + gamma t``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._intrinsics import prefetch
from ._ls_cells import (
    cell_index,
    cell_insert,
    cell_remove,
    cell_scan,
    image_code,
    image_scan,
    list_append,
    list_has,
    list_remove,
)
from ._ls_collide import escape_time, pair_time
from ._ls_table import COL_A, COL_RS, COL_V, COL_X
from ._numba import JIT
from .geometry import wrap_coord

INF = math.inf
STEP = dict(JIT, inline="always")


# ------------------------------------------------------------------ prefetch
#: Calendar levels, the leaf's and those above it, whose sibling groups :func:`warm` prefetches:
#: at N = 10^6 the tree has 10 levels, and the upper ones stay cached.
WARM_LEVELS = 4


@njit(**STEP)
def _warm_path(p, cal):
    """Prefetch the lowest :data:`WARM_LEVELS` sibling groups of p's calendar path."""
    pos = np.uint64(cal.base) + np.uint64(p)
    for _ in range(WARM_LEVELS):
        prefetch(cal.tkey, pos)
        prefetch(cal.tid, pos)
        pos = (pos >> np.uint64(2)) + np.uint64(2)


@njit(**STEP)
def warm(p, pt, nl, cal):
    """Prefetch what predicting particle p will read: its neighbours' table rows and counters,
    and the lowest :data:`WARM_LEVELS` sibling groups of its calendar path.

    Called as soon as the event loop knows which particles it will predict, before it
    processes the event, so that the cache misses of up to 2 × 12 neighbour rows overlap the
    collision and the other particle's prediction instead of following each other.  Changes
    no value.  Past the 2 MB L2 (N ≳ 2·10^4) it makes the φ = 0.5 fluid 1.4–1.8× faster
    (docs/generator.md, "Large N"); below, it costs nothing measurable.
    """
    usb = np.uint64(nl.sb)
    for k in range(nl.nb_n[p]):
        jn = np.uint64(np.uint32(nl.nb[p, k])) >> usb
        prefetch(pt.P, jn)
        prefetch(pt.cnt, jn)
    _warm_path(p, cal)


@njit(**STEP)
def ahead(r, pt, nl, cal):
    """Prefetch what the next event reads first if it is particle r's: r's event record,
    list count and list, table row and counter, and the lowest calendar levels of its path.

    The event loop calls it with the runner-up that :func:`hardpack._ls_events.calendar_set`
    returns when it moves i, so that the next event's first misses overlap this event's last
    prediction.  The guess is right for 81 % of events on the φ = 0.5 fluid at N = 10^4–10^6;
    the wrong ones are j's old event, the same collision, which is dropped right after.  A wrong
    guess costs a few useless prefetches.  Changes no value; +6–23 % (median +8 % and +10 %) at
    N = 10^5 and 10^6 in alternating runs (docs/generator.md, "Large N").
    """
    prefetch(pt.ev, r)
    prefetch(nl.nb_n, r)
    prefetch(nl.nb, r)
    prefetch(pt.P, r)
    prefetch(pt.cnt, r)
    _warm_path(r, cal)


# ------------------------------------------------------------------ collision update
@njit(**STEP)
def collide(P, i, j, code, offs, t, sigma0, gamma):
    """Carry out the collision of i with the image ``code`` of j at time ``t``.

    Reflects the normal velocity in the frame of the growing surfaces and
    rewrites both trajectories so that x(t) = x0 + v t stays continuous.
    Returns ``(bounced, w)``: whether the velocities changed, and the pair's
    virial term r · J (impulse J with unit masses).
    """
    xi0 = P[i, COL_X] + P[i, COL_V] * t
    xi1 = P[i, COL_X + 1] + P[i, COL_V + 1] * t
    xi2 = P[i, COL_X + 2] + P[i, COL_V + 2] * t
    xj0 = P[j, COL_X] + P[j, COL_V] * t
    xj1 = P[j, COL_X + 1] + P[j, COL_V + 1] * t
    xj2 = P[j, COL_X + 2] + P[j, COL_V + 2] * t
    dx = xj0 + offs[code, 0] - xi0
    dy = xj1 + offs[code, 1] - xi1
    dz = xj2 + offs[code, 2] - xi2
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    nx = dx / r
    ny = dy / r
    nz = dz / r
    un = (
        (P[j, COL_V] - P[i, COL_V]) * nx
        + (P[j, COL_V + 1] - P[i, COL_V + 1]) * ny
        + (P[j, COL_V + 2] - P[i, COL_V + 2]) * nz
    )
    hs = 0.5 * (P[i, COL_A] + P[j, COL_A])
    g = hs * gamma
    S = hs * (sigma0 + gamma * t)
    # Reflect the normal velocity in the frame of the growing surfaces:
    # u_n' = 2 g − u_n, so the pair separates at g − u_n > 0 faster than it grows.
    # A pair overlapping by round-off (r < S) must separate at least at g S / r
    # so that its overlap shrinks; the floor guarantees that.
    un_new = 2.0 * g - un
    floor = g * (S / r) * (1.0 + 1e-10) + 1e-300
    if un_new < floor:
        un_new = floor
    dl = un_new - un
    if not dl > 0.0:
        return False, 0.0
    h = 0.5 * dl
    P[i, COL_V] -= h * nx
    P[i, COL_V + 1] -= h * ny
    P[i, COL_V + 2] -= h * nz
    P[j, COL_V] += h * nx
    P[j, COL_V + 1] += h * ny
    P[j, COL_V + 2] += h * nz
    # keep x(t) = x0 + v t continuous
    P[i, COL_X] = xi0 - P[i, COL_V] * t
    P[i, COL_X + 1] = xi1 - P[i, COL_V + 1] * t
    P[i, COL_X + 2] = xi2 - P[i, COL_V + 2] * t
    P[j, COL_X] = xj0 - P[j, COL_V] * t
    P[j, COL_X + 1] = xj1 - P[j, COL_V + 1] * t
    P[j, COL_X + 2] = xj2 - P[j, COL_V + 2] * t
    return True, r * h


# ------------------------------------------------------------------ shell escape
@njit(**STEP)
def _recentre(i, t, P, c, box):
    """Centre i's new shell at its position at ``t``, wrapped into the box.

    i's trajectory (x0) is rewritten only if it left the box; returns whether it did.
    """
    wrapped = False
    for d in range(3):
        L = box[d]
        xd = P[i, COL_X + d] + P[i, COL_V + d] * t
        if xd < 0.0 or xd >= L:
            xd = wrap_coord(xd, L)
            P[i, COL_X + d] = xd - P[i, COL_V + d] * t
            wrapped = True
        c[i, d] = xd
    return wrapped


@njit(**STEP)
def _relist_cells(i, m_old, pt, nl, cells, scr, box, nc, clen):
    """New list of i by the cell scan; the neighbours that left or came update theirs.

    In the cell mode a neighbour appears at most once (cells ≥ the largest
    shell pair reach, ≥ 3 per direction), so a per-particle mark finds
    old ∩ new in O(m) instead of O(m²).  Returns the new count, or −1 if a
    list overflowed.
    """
    nb = nl.nb
    nb_n = nl.nb_n
    sb = nl.sb
    cmask = nl.cmask
    ncode = nl.ncode
    old_e = scr.old_e
    new_e = scr.new_e
    new_kept = scr.new_kept
    mark = scr.mark
    cell_remove(i, cells.head, cells.nxt, cells.prv, cells.cell_of)
    cell_insert(i, cell_index(pt.c, i, nc, clen), cells.head, cells.nxt, cells.prv, cells.cell_of)
    m = cell_scan(i, pt.c, pt.rs, box, nc, clen, cells.head, cells.nxt, sb, nl.mimg, new_e)
    if m < 0:
        return -1
    for k in range(m_old):
        e = old_e[k]
        mark[e >> sb] = e
    for k in range(m):
        e = new_e[k]
        jj = e >> sb
        kept = mark[jj] == e
        new_kept[k] = kept
        if kept:
            mark[jj] = -2
    for k in range(m_old):
        e = old_e[k]
        jj = e >> sb
        if mark[jj] != -2:
            list_remove(jj, (i << sb) | (ncode - 1 - (e & cmask)), nb, nb_n)
        mark[jj] = -1
    for k in range(m):
        e = new_e[k]
        if not new_kept[k]:
            if not list_append(e >> sb, (i << sb) | (ncode - 1 - (e & cmask)), nb, nb_n):
                return -1
        nb[i, k] = e
    return m


@njit(**STEP)
def _relist_images(i, m_old, pt, nl, scr, box, nimg):
    """New list of i by the all-images scan (small boxes); as :func:`_relist_cells`, in O(m²)."""
    nb = nl.nb
    nb_n = nl.nb_n
    sb = nl.sb
    cmask = nl.cmask
    ncode = nl.ncode
    old_e = scr.old_e
    new_e = scr.new_e
    tmp_j = scr.tmp_j
    tmp_s = scr.tmp_s
    m = image_scan(i, pt.c, pt.rs, box, nimg, tmp_j, tmp_s)
    if m < 0:
        return -1
    for k in range(m):
        new_e[k] = (tmp_j[k] << sb) | image_code(tmp_s[k, 0], tmp_s[k, 1], tmp_s[k, 2], nl.mimg)
    # (i's own self-images are in new_e, written below)
    for k in range(m_old):
        e = old_e[k]
        jj = e >> sb
        if jj != i and not list_has(new_e, m, e):
            list_remove(jj, (i << sb) | (ncode - 1 - (e & cmask)), nb, nb_n)
    for k in range(m):
        e = new_e[k]
        jj = e >> sb
        if jj != i and not list_has(old_e, m_old, e):
            if not list_append(jj, (i << sb) | (ncode - 1 - (e & cmask)), nb, nb_n):
                return -1
        nb[i, k] = e
    return m


@njit(**STEP)
def shell_escape(i, t, sigma, skin, pt, nl, cells, scr, box, use_cells, nc, clen, nimg):
    """Rebuild i's neighbour shell at its position at ``t`` (mean-diameter scale ``sigma``).

    Only the neighbours that left or came change their lists: most persist
    when a shell moves by its skin.  A wrap into the box changes the image
    codes towards i, so it counts as a course change (``cnt``): the events
    others predicted with i go stale; without a wrap they stay valid.
    Returns False if a neighbour list overflowed.
    """
    P = pt.P
    m_old = nl.nb_n[i]
    for k in range(m_old):
        scr.old_e[k] = nl.nb[i, k]
    wrapped = _recentre(i, t, P, pt.c, box)
    pt.rs[i] = 0.5 * P[i, COL_A] * sigma + skin
    P[i, COL_RS] = pt.rs[i]
    if use_cells:
        m = _relist_cells(i, m_old, pt, nl, cells, scr, box, nc, clen)
    else:
        m = _relist_images(i, m_old, pt, nl, scr, box, nimg)
    if m < 0:
        return False
    nl.nb_n[i] = m
    if wrapped:
        pt.cnt[i] += 1  # image codes towards i changed
    return True


# ------------------------------------------------------------------ next-event prediction
@njit(**STEP)
def next_event(p, t, sig, gamma, pt, nl, buf):
    """The earliest event of particle p after ``t``: ``(tau, k)``, at ``t + tau``.

    ``k`` is the position in p's list of the neighbour it collides with, or
    −1 for the escape from its shell.  ``sig`` is σ at ``t``.  The
    neighbours' relative positions and velocities are first gathered into the
    contiguous buffers of ``buf``, so that the pair times are one branch-free
    loop that the compiler vectorises (about 1.5× faster at N = 10^4 than the
    pair-by-pair loop, bit-identical).
    """
    P = pt.P
    c = pt.c
    nb = nl.nb
    offs = nl.offs
    usb = np.uint64(nl.sb)
    ucmask = np.uint64(nl.cmask)
    bdx = buf.dx
    bdy = buf.dy
    bdz = buf.dz
    bvx = buf.dvx
    bvy = buf.dvy
    bvz = buf.dvz
    bhs = buf.hs
    btau = buf.tau
    bC = buf.C
    ap = P[p, COL_A]
    vp0 = P[p, COL_V]
    vp1 = P[p, COL_V + 1]
    vp2 = P[p, COL_V + 2]
    xp0 = P[p, COL_X] + vp0 * t
    xp1 = P[p, COL_X + 1] + vp1 * t
    xp2 = P[p, COL_X + 2] + vp2 * t
    best = escape_time(
        xp0 - c[p, 0], xp1 - c[p, 1], xp2 - c[p, 2], vp0, vp1, vp2, P[p, COL_RS] - 0.5 * ap * sig, 0.5 * ap * gamma
    )
    kbest = -1
    m = nl.nb_n[p]
    # gather the neighbours' relative data into contiguous buffers ...
    for k in range(m):
        e = np.uint64(np.uint32(nb[p, k]))  # unsigned: no index wrap-around
        jj = e >> usb
        code = e & ucmask
        # every load before the first store (the stores may alias P for the compiler,
        # which would otherwise load the velocities twice)
        xj0 = P[jj, COL_X]
        xj1 = P[jj, COL_X + 1]
        xj2 = P[jj, COL_X + 2]
        aj = P[jj, COL_A]
        vj0 = P[jj, COL_V]
        vj1 = P[jj, COL_V + 1]
        vj2 = P[jj, COL_V + 2]
        o0 = offs[code, 0]
        o1 = offs[code, 1]
        o2 = offs[code, 2]
        bdx[k] = xj0 + vj0 * t + o0 - xp0
        bdy[k] = xj1 + vj1 * t + o1 - xp1
        bdz[k] = xj2 + vj2 * t + o2 - xp2
        bvx[k] = vj0 - vp0
        bvy[k] = vj1 - vp1
        bvz[k] = vj2 - vp2
        bhs[k] = 0.5 * (ap + aj)
    # ... so that the pair times are one branch-free (vectorisable) loop
    for k in range(m):
        dx = bdx[k]
        dy = bdy[k]
        dz = bdz[k]
        dvx = bvx[k]
        dvy = bvy[k]
        dvz = bvz[k]
        hs = bhs[k]
        g = hs * gamma
        S = hs * sig
        C = dx * dx + dy * dy + dz * dz - S * S
        B = dx * dvx + dy * dvy + dz * dvz - S * g
        A = dvx * dvx + dvy * dvy + dvz * dvz - g * g
        disc = B * B - A * C
        tau = C / (math.sqrt(max(disc, 0.0)) - B)
        ok = (C > 0.0) & (disc >= 0.0) & ((B < 0.0) | (A < 0.0))
        btau[k] = tau if ok else INF
        bC[k] = C
    for k in range(m):
        tau = btau[k]
        if bC[k] <= 0.0:  # overlapping by round-off: pair_time's own rule
            hs = bhs[k]
            tau = pair_time(bdx[k], bdy[k], bdz[k], bvx[k], bvy[k], bvz[k], hs * sig, hs * gamma)
        if tau < best:
            best = tau
            kbest = k
    return best, kbest
