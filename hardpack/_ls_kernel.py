"""The event loop of the Lubachevsky–Stillinger generator (one window).

A *window* starts from a synchronised state (every particle at time 0, the
time origin of the window), builds neighbour shells, lists and the event
calendar from scratch, processes events until the window's end time or its
collision budget, and synchronises every particle again.  The Python driver
(:mod:`hardpack.generator`) chains windows, rescales velocities to hold kT
between them and resets the time origin, so that per-window times stay small
and accurate near jamming.

Positions are never advanced one by one: particle i stores ``x0`` with
``x_i(t) = x0_i + v_i t`` inside the window (rewritten at each of its
collisions, and at a shell escape only if i is wrapped back into the box, so
that x(t) is continuous).  Windows are short (near jamming a
window lasts ~1e-10 time units) and the time origin is reset at each one, so
``v t`` stays small and no precision is lost.

Each particle holds one pending event (Smallenburg's "single event" scheme):
a collision with one neighbour, the escape from its neighbour shell, or, at
the start of a window, "predict" (no event known yet).  After any event the
next events of the particles involved are predicted at one place in the loop
and moved in the calendar; a collision predicted with a partner that has
changed course since (its counter ``cnt`` moved: a collision, or a wrap into
the box, which changes the image codes towards it) is stale and is predicted
again when it comes up.  A shell escape without a wrap leaves the particle's
trajectory untouched, so the events that others predicted with it stay valid.
The hot loop calls no function that takes arrays except the calendar update
and, on shell escapes, the cell and list helpers:
such calls cost more than the arithmetic here, and the helpers are compiled
without reference counting (``JIT_HELPER``) so that passing an array costs no
atomic increments.  On a shell escape only the neighbours that left or came
update their lists; most neighbours persist when a shell moves by its skin.
In the cell mode a neighbour appears at most once in a list, so the old and
new lists are compared through a per-particle mark array in O(m) instead of
O(m²) (+6 % for the whole kernel at N = 10^4, bit-identical).
Neighbour-list entries are packed int32 ``j << sb | code`` (image code of
:func:`hardpack._ls_cells.image_code`, 5 bits in the cell mode), which keeps
a particle's list in one cache line and limits N to 2^26 − 1
(``hardpack.generator.MAX_N``).
A prediction first gathers the neighbours' relative positions and velocities
into small contiguous buffers and then computes all pair times in one
branch-free loop that the compiler vectorises (bit-identical results, about
1.5× faster at N = 10^4 than the pair-by-pair loop).  The gather loads a
neighbour's whole row before its first store: the compiler must assume that
the buffer stores alias ``P`` and would otherwise load velocities twice.

Status codes returned by :func:`run_window`:
0 the end time was reached, 1 the collision budget was used up,
2 a neighbour list overflowed (grow ``cap`` and repeat the window from the
same input), 3 a sphere touched its own periodic image (box too small),
4 the event budget ``max_events`` was used up (every event counts: collisions,
shell escapes, stale predictions).  The event budget bounds the work of one
call whatever the input, so that the Python driver regains control (and its
signal handlers run) within a bounded time even when no collision counts,
e.g. when event times underflow to 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._ls_cells import (build_lists, cell_index, cell_insert, cell_remove, cell_scan, image_code, image_scan,
                        list_append, list_has, list_remove)
from ._ls_collide import escape_time, pair_time
from ._ls_events import ROOT, calendar_build, calendar_layout, calendar_set, lane_masks
from ._numba import JIT

OK_TIME = 0
OK_COLLISIONS = 1
OVERFLOW = 2
SELF_CONTACT = 3
EVENT_LIMIT = 4

INF = math.inf
# event record ev[i] = (entry, partner count): entry ≥ 0 is a collision with the packed
# neighbour entry j << sb | image code, predicted when j's collision counter was the count
EV_PREDICT = -2
EV_ESCAPE = -1


@njit(**JIT)
def _wrap(i, x, box):
    for d in range(3):
        L = box[d]
        if x[i, d] < 0.0 or x[i, d] >= L:
            x[i, d] -= L * math.floor(x[i, d] / L)
            if x[i, d] >= L or x[i, d] < 0.0:
                x[i, d] = 0.0


@njit(**JIT)
def run_window(x, v, a, box, sigma0, gamma, t_end, max_coll, skin, cap, use_cells, nc, clen, nimg, max_events):
    """Run events from time 0 until ``t_end``, ``max_coll`` collisions or ``max_events`` events.

    Parameters
    ----------
    x : float64 (N, 3)
        Positions at time 0, wrapped into [0, L); overwritten with the
        positions at the window's final time, wrapped.
    v : float64 (N, 3)
        Velocities; overwritten.
    a : float64 (N,)
        Diameters relative to the mean-diameter scale: R_i(t) = a_i σ(t) / 2.
    box : float64 (3,)
        Box lengths.
    sigma0, gamma : float
        σ(t) = sigma0 + gamma t: mean-diameter scale and its growth (length/time).
    t_end : float
        Window end time (may be inf when ``gamma == 0``).
    max_coll : int
        Collision budget of the window.
    skin : float
        Shell radius minus sphere radius at each shell build (length).
    cap : int
        Neighbour-list capacity per particle.
    use_cells : bool
        Cell grid (≥ 3 cells per direction, cells ≥ twice the largest shell
        radius reached before ``t_end``) or the all-images scan.
    nc : int64 (3,), clen : float64 (3,)
        Cells per direction and their lengths.
    nimg : int64 (3,)
        Images to scan per direction in the small-box mode.
    max_events : int
        Event budget of the window (collisions, shell escapes and stale
        events together); the driver gives
        ``EVENTS_PER_COLLISION × max_coll + EVENTS_PER_SPHERE × N``
        (:mod:`hardpack.generator`).

    Returns
    -------
    status : int
        See the module docstring.
    t_final : float
        Time reached (every particle synchronised to it).
    ncoll, nesc, nstale : int
        Collisions, shell escapes and stale (invalidated) events processed.
    virial : float
        Σ over collisions of r_ij · J_ij (impulse J with unit masses): the
        collision virial of the window, for p = 1 + virial / (3 N kT t_final).
    """
    n = x.shape[0]
    P = np.empty((n, 8))
    c = np.empty((n, 3))
    rs = np.empty(n)
    cnt = np.zeros(n, np.int32)     # per-particle course changes (equality tests only)
    # packed neighbour entries j << sb | image code, and the image offsets s∘L by code
    mimg = 1 if use_cells else max(1, max(nimg[0], max(nimg[1], nimg[2])))
    bimg = 2 * mimg + 1
    ncode = bimg * bimg * bimg
    sb = 1
    while (1 << sb) < ncode:
        sb += 1
    cmask = (1 << sb) - 1
    nb = np.empty((n, cap), np.int32)
    nb_n = np.zeros(n, np.int32)
    ncell = nc[0] * nc[1] * nc[2]
    head = np.full(ncell, -1, np.int32)
    nxt = np.full(n, -1, np.int32)
    prv = np.full(n, -1, np.int32)
    cell_of = np.full(n, -1, np.int32)
    base, tsize = calendar_layout(n)
    tkey = np.full(tsize, INF)
    tid = np.zeros(tsize, np.int32)
    lm = lane_masks()
    ev = np.empty((n, 2), np.int32)
    tmp_j = np.empty(cap, np.int32)
    tmp_s = np.empty((cap, 3), np.int8)
    old_e = np.empty(cap, np.int32)
    new_e = np.empty(cap, np.int32)
    new_kept = np.empty(cap, np.bool_)
    mark = np.full(n if use_cells else 0, -1, np.int32)
    bdx = np.empty(cap)
    bdy = np.empty(cap)
    bdz = np.empty(cap)
    bvx = np.empty(cap)
    bvy = np.empty(cap)
    bvz = np.empty(cap)
    bhs = np.empty(cap)
    btau = np.empty(cap)
    bC = np.empty(cap)
    L0 = box[0]
    L1 = box[1]
    L2 = box[2]
    offs = np.empty((ncode, 3))
    for sx in range(-mimg, mimg + 1):
        for sy in range(-mimg, mimg + 1):
            for sz in range(-mimg, mimg + 1):
                code = image_code(sx, sy, sz, mimg)
                offs[code, 0] = sx * L0
                offs[code, 1] = sy * L1
                offs[code, 2] = sz * L2

    # ---- build shells, cells and lists at t = 0 (with cells: each pair tested once,
    # build_lists; in a small box: the all-images scan per particle); every particle starts with a
    # "predict" event at t = 0, so the one prediction site below serves all.
    for i in range(n):
        _wrap(i, x, box)
        for d in range(3):
            P[i, d] = x[i, d]
            P[i, 4 + d] = v[i, d]
            c[i, d] = x[i, d]
        P[i, 3] = a[i]
        rs[i] = 0.5 * a[i] * sigma0 + skin
        P[i, 7] = rs[i]
        if use_cells:
            cell_insert(i, cell_index(c, i, nc, clen), head, nxt, prv, cell_of)
    if use_cells:
        if not build_lists(c, rs, box, nc, clen, head, nxt, nb, nb_n, sb, mimg):
            return OVERFLOW, 0.0, 0, 0, 0, 0.0
    else:
        for i in range(n):
            m = image_scan(i, c, rs, box, nimg, tmp_j, tmp_s)
            if m < 0:
                return OVERFLOW, 0.0, 0, 0, 0, 0.0
            for k in range(m):
                nb[i, k] = (tmp_j[k] << sb) | image_code(tmp_s[k, 0], tmp_s[k, 1], tmp_s[k, 2], mimg)
            nb_n[i] = m
    for i in range(n):
        ev[i, 0] = EV_PREDICT
        tkey[base + i] = 0.0
        tid[base + i] = i
    calendar_build(tkey, tid, base)

    usb = np.uint64(sb)
    ucmask = np.uint64(cmask)
    ncoll = 0
    nesc = 0
    nstale = 0
    virial = 0.0
    t = 0.0
    status = OK_TIME
    nev = 0
    while True:
        i = tid[ROOT]
        te = tkey[ROOT]
        if te > t_end:
            t = t_end
            status = OK_TIME
            break
        if ncoll >= max_coll:
            status = OK_COLLISIONS
            break
        if nev >= max_events:
            status = EVENT_LIMIT
            break
        nev += 1
        t = te
        npred = 1
        j = -1
        et = ev[i, 0]
        if et >= 0:
            j = et >> sb
            if cnt[j] != ev[i, 1]:
                nstale += 1          # partner changed course since the prediction
                j = -1
            elif j == i:
                status = SELF_CONTACT
                break
            else:
                npred = 2
                xi0 = P[i, 0] + P[i, 4] * t
                xi1 = P[i, 1] + P[i, 5] * t
                xi2 = P[i, 2] + P[i, 6] * t
                xj0 = P[j, 0] + P[j, 4] * t
                xj1 = P[j, 1] + P[j, 5] * t
                xj2 = P[j, 2] + P[j, 6] * t
                code = et & cmask
                dx = xj0 + offs[code, 0] - xi0
                dy = xj1 + offs[code, 1] - xi1
                dz = xj2 + offs[code, 2] - xi2
                r = math.sqrt(dx * dx + dy * dy + dz * dz)
                nx = dx / r
                ny = dy / r
                nz = dz / r
                un = (P[j, 4] - P[i, 4]) * nx + (P[j, 5] - P[i, 5]) * ny + (P[j, 6] - P[i, 6]) * nz
                hs = 0.5 * (P[i, 3] + P[j, 3])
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
                if dl > 0.0:
                    h = 0.5 * dl
                    P[i, 4] -= h * nx
                    P[i, 5] -= h * ny
                    P[i, 6] -= h * nz
                    P[j, 4] += h * nx
                    P[j, 5] += h * ny
                    P[j, 6] += h * nz
                    # keep x(t) = x0 + v t continuous
                    P[i, 0] = xi0 - P[i, 4] * t
                    P[i, 1] = xi1 - P[i, 5] * t
                    P[i, 2] = xi2 - P[i, 6] * t
                    P[j, 0] = xj0 - P[j, 4] * t
                    P[j, 1] = xj1 - P[j, 5] * t
                    P[j, 2] = xj2 - P[j, 6] * t
                    virial += r * h
                    ncoll += 1
                cnt[i] += 1
                cnt[j] += 1
        elif et == EV_ESCAPE:
            # shell escape: rebuild i's shell at its current position
            nesc += 1
            m_old = nb_n[i]
            for k in range(m_old):
                old_e[k] = nb[i, k]
            # the new shell centre is i's position; i's trajectory (x0, v) is rewritten only
            # if it left the box, and only then do the events predicted with i go stale
            wrapped = False
            for d in range(3):
                L = box[d]
                xd = P[i, d] + P[i, 4 + d] * t
                if xd < 0.0 or xd >= L:
                    xd -= L * math.floor(xd / L)
                    if xd >= L or xd < 0.0:
                        xd = 0.0
                    P[i, d] = xd - P[i, 4 + d] * t
                    wrapped = True
                c[i, d] = xd
            rs[i] = 0.5 * P[i, 3] * (sigma0 + gamma * t) + skin
            P[i, 7] = rs[i]
            # only the neighbours that left or came change their lists
            if use_cells:
                cell_remove(i, head, nxt, prv, cell_of)
                cell_insert(i, cell_index(c, i, nc, clen), head, nxt, prv, cell_of)
                m = cell_scan(i, c, rs, box, nc, clen, head, nxt, sb, mimg, new_e)
                if m < 0:
                    return OVERFLOW, t, ncoll, nesc, nstale, virial
                # in the cell mode a neighbour appears once (cells ≥ the largest shell pair
                # reach, ≥ 3 per direction), so a per-particle mark finds old ∩ new in O(m)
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
                            return OVERFLOW, t, ncoll, nesc, nstale, virial
                    nb[i, k] = e
            else:
                m = image_scan(i, c, rs, box, nimg, tmp_j, tmp_s)
                if m < 0:
                    return OVERFLOW, t, ncoll, nesc, nstale, virial
                for k in range(m):
                    new_e[k] = (tmp_j[k] << sb) | image_code(tmp_s[k, 0], tmp_s[k, 1], tmp_s[k, 2], mimg)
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
                            return OVERFLOW, t, ncoll, nesc, nstale, virial
                    nb[i, k] = e
            nb_n[i] = m
            if wrapped:
                cnt[i] += 1     # image codes towards i changed

        # ---- predict the next event of i (and of j after a collision), the one
        # prediction site of the kernel, and move it in the calendar
        sig = sigma0 + gamma * t
        for q in range(npred):
            p = i if q == 0 else j
            ap = P[p, 3]
            vp0 = P[p, 4]
            vp1 = P[p, 5]
            vp2 = P[p, 6]
            xp0 = P[p, 0] + vp0 * t
            xp1 = P[p, 1] + vp1 * t
            xp2 = P[p, 2] + vp2 * t
            best = escape_time(xp0 - c[p, 0], xp1 - c[p, 1], xp2 - c[p, 2], vp0, vp1, vp2,
                               P[p, 7] - 0.5 * ap * sig, 0.5 * ap * gamma)
            kbest = -1
            m = nb_n[p]
            # gather the neighbours' relative data into contiguous buffers ...
            for k in range(m):
                e = np.uint64(np.uint32(nb[p, k]))      # unsigned: no index wrap-around
                jj = e >> usb
                code = e & ucmask
                # every load before the first store (the stores may alias P for the compiler)
                xj0 = P[jj, 0]
                xj1 = P[jj, 1]
                xj2 = P[jj, 2]
                aj = P[jj, 3]
                vj0 = P[jj, 4]
                vj1 = P[jj, 5]
                vj2 = P[jj, 6]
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
                if bC[k] <= 0.0:   # overlapping by round-off: pair_time's own rule
                    hs = bhs[k]
                    tau = pair_time(bdx[k], bdy[k], bdz[k], bvx[k], bvy[k], bvz[k], hs * sig, hs * gamma)
                if tau < best:
                    best = tau
                    kbest = k
            if kbest >= 0:
                e = nb[p, kbest]
                jj = e >> sb
                ev[p, 0] = e
                ev[p, 1] = cnt[jj]
            else:
                ev[p, 0] = EV_ESCAPE
            calendar_set(tkey, tid, lm, p, t + best, base)

    for i in range(n):
        for d in range(3):
            x[i, d] = P[i, d] + P[i, 4 + d] * t
            v[i, d] = P[i, 4 + d]
        _wrap(i, x, box)
    return status, t, ncoll, nesc, nstale, virial
