"""Template of the multi-threaded pair-contact loop (see relax._kernels_codegen and relax._kernels_ppairs).

Same flags and same contact law as ``relax/_tpl_pairs.py`` (the serial loop); this
one runs the half list on several threads and gives the serial loop's results bit
for bit, for any number of threads.  How (the grains are split into ``nblk``
contiguous index blocks, one per thread; rows of a half list hold j > i):

- the serial loop accumulates into every per-grain sum (force, torque, stiffness
  row sum) in a fixed order: first the pairs (i', j) with i' < j in increasing list
  index, each subtracting its force from f[j], then grain j's own row, summed in a
  register and added once.  Within one block, a thread running the block's rows in
  order performs exactly these operations for every pair whose two grains lie in
  the block;
- a pair whose j lies in a later block (a *cross* pair; j > i, so never an earlier
  block) is evaluated first, in ``cross_pass`` (in parallel, one thread per block of
  its row), and its results are stored.  Since every row of an earlier block comes
  before every row of j's block, the cross pairs into j are the first terms of
  f[j]'s serial sum: ``block_pass`` starts each grain of its block from the sum of
  its incoming cross pairs (in increasing list index, from the CSR built by
  ``cross_structure``), then runs the block's rows in order, reading the stored
  results of its rows' cross pairs at their place in the row sums;
- recording (the contact table) is not done here: the step kernel records with the serial
  loop, which gives the same bits;
- every pair is evaluated once (its tangential history written once), and every
  float sum sees the serial loop's operands in the serial loop's order, so the
  rounding is the same.  The maxima (overlap, ω²) and the contact count do not
  depend on the order.  The virial Σ F_n r and Σ F_n are one serial chain over all
  contacts: block 0 sums its rows inline; the other blocks store their contacts'
  (F_n, r) in order and the chain continues over them serially after the blocks
  (only when ``want_sums``: every step under the pressure servo, else only at the
  last evaluation of a chunk, where they become statistics).

The contact law (:func:`contact`) is the serial loop's, line for line; a change to
one template must be made to the other (``tests/test_relax_threads.py`` compares the
two kernels bit for bit on every effect set).
"""

# ---- effect flags (begin): relax._kernels_codegen replaces this block ----
FRIC = False
ROLL = False
DMODE = 0
# ---- effect flags (end) ----

import math  # noqa: E402

import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

from hardpack._numba import JIT, JIT_FAST  # noqa: E402
from relax._kernels_pairs import ONE, THREE, TWO, coulomb_cap  # noqa: E402

ROT = FRIC or ROLL
JIT_PAR = dict(JIT_FAST, parallel=True)


@njit(inline="always", **JIT_FAST)
def normal_eta(cdamp, m, kn):
    if DMODE == 1:
        return cdamp * m
    if DMODE >= 2:
        return cdamp * math.sqrt(m * kn)
    return 0.0


@njit(inline="always", **JIT_FAST)
def contact(k, j, xi0, xi1, xi2, Ri, vi0, vi1, vi2, wi0, wi1, wi2, mi_inv, x, v, w, R, inv_m, box, nbs,
            hist, law):
    """One list entry k = (i, j): the serial loop's contact law (``relax/_tpl_pairs.py``).

    ``law`` = (estar, g8, mu, cdamp, xt, mur, weps, hdt) (a tuple: CPython passes a call of
    more than 30 arguments as ``*args``, which numba cannot inline.  Arrays go one by one:
    written through a tuple of arrays inside a parallel loop, they were not written back).
    No record version: the step kernel records with the serial loop (the same bits).

    Writes the tangential history of entry k.  Returns ``(on, fi0, fi1,
    fi2, t0, t1, t2, m0, m1, m2, kk, fn, r, ov)``: in contact; force on i; n × F_t
    (friction torque per unit radius); rolling torque on j (on i: minus it); the
    stiffness k_c; F_n, the distance and δ/σ.
    """
    estar, g8, mu, cdamp, xt, mur, weps, hdt = law
    j3 = THREE * j
    k3 = THREE * np.uint64(k)
    dx0 = x[j3] + nbs[k3] * box[0] - xi0
    dx1 = x[j3 + ONE] + nbs[k3 + ONE] * box[1] - xi1
    dx2 = x[j3 + TWO] + nbs[k3 + TWO] * box[2] - xi2
    r2 = dx0 * dx0 + dx1 * dx1 + dx2 * dx2
    Rj = R[j]
    sig = Ri + Rj
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    m0 = 0.0
    m1 = 0.0
    m2 = 0.0
    if r2 >= sig * sig:
        if FRIC:
            if hist[k3] != 0.0 or hist[k3 + ONE] != 0.0 or hist[k3 + TWO] != 0.0:
                hist[k3] = 0.0
                hist[k3 + ONE] = 0.0
                hist[k3 + TWO] = 0.0
        return False, 0.0, 0.0, 0.0, t0, t1, t2, m0, m1, m2, 0.0, 0.0, 0.0, 0.0
    r = math.sqrt(r2)
    inv_r = 1.0 / r
    n0 = dx0 * inv_r
    n1 = dx1 * inv_r
    n2 = dx2 * inv_r
    delta = sig - r
    rstar = Ri * Rj / sig
    sq = math.sqrt(rstar * delta)
    kn = 2.0 * estar * sq
    fn = (2.0 / 3.0) * kn * delta
    ov = delta / sig
    mj_inv = inv_m[j]
    mstar = 1.0 / (mi_inv + mj_inv)
    u0 = vi0 - v[j3]
    u1 = vi1 - v[j3 + ONE]
    u2 = vi2 - v[j3 + TWO]
    eta = normal_eta(cdamp, mstar, kn)
    if DMODE != 0:
        vn_approach = u0 * n0 + u1 * n1 + u2 * n2
        fn = fn + eta * vn_approach
        if fn < 0.0:
            fn = 0.0
    fi0 = -fn * n0
    fi1 = -fn * n1
    fi2 = -fn * n2
    kk = kn
    slide = False
    if FRIC:
        kt = g8 * sq
        kk += 3.5 * kt
        a0 = Ri * wi0 + Rj * w[j3]
        a1 = Ri * wi1 + Rj * w[j3 + ONE]
        a2 = Ri * wi2 + Rj * w[j3 + TWO]
        c0 = u0 + a1 * n2 - a2 * n1
        c1 = u1 + a2 * n0 - a0 * n2
        c2 = u2 + a0 * n1 - a1 * n0
        cn = c0 * n0 + c1 * n1 + c2 * n2
        vt0 = c0 - cn * n0
        vt1 = c1 - cn * n1
        vt2 = c2 - cn * n2
        h0 = hist[k3]
        h1 = hist[k3 + ONE]
        h2 = hist[k3 + TWO]
        hm2 = h0 * h0 + h1 * h1 + h2 * h2
        if hm2 > 0.0:
            hn = h0 * n0 + h1 * n1 + h2 * n2
            sc = 1.0 + 0.5 * hn * hn / hm2
            h0 = (h0 - hn * n0) * sc
            h1 = (h1 - hn * n1) * sc
            h2 = (h2 - hn * n2) * sc
        h0 += vt0 * hdt
        h1 += vt1 * hdt
        h2 += vt2 * hdt
        etat = xt * eta
        ft0 = -kt * h0 - etat * vt0
        ft1 = -kt * h1 - etat * vt1
        ft2 = -kt * h2 - etat * vt2
        slide, ft0, ft1, ft2, h0, h1, h2 = coulomb_cap(ft0, ft1, ft2, h0, h1, h2, vt0, vt1, vt2,
                                                       etat, kt, mu * fn)
        hist[k3] = h0
        hist[k3 + ONE] = h1
        hist[k3 + TWO] = h2
        fi0 += ft0
        fi1 += ft1
        fi2 += ft2
        t0 = n1 * ft2 - n2 * ft1
        t1 = n2 * ft0 - n0 * ft2
        t2 = n0 * ft1 - n1 * ft0
    if ROLL:
        q0 = wi0 - w[j3]
        q1 = wi1 - w[j3 + ONE]
        q2 = wi2 - w[j3 + TWO]
        qn = q0 * n0 + q1 * n1 + q2 * n2
        q0 -= qn * n0
        q1 -= qn * n1
        q2 -= qn * n2
        qm = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        if qm < weps:
            qm = weps
        mr = mur * rstar * fn / qm
        m0 = mr * q0
        m1 = mr * q1
        m2 = mr * q2
    return True, fi0, fi1, fi2, t0, t1, t2, m0, m1, m2, kk, fn, r, ov


@njit(**JIT)
def cross_structure(start, nbj, nblk):
    """Blocks and cross pairs of a half list for ``nblk`` threads (see the module docstring).

    Returns
    -------
    blk : (nblk+1,) int64, block b holds grains blk[b]:blk[b+1] (equal counts).
    cstart : (nblk+1,) int64, the cross pairs of block b's rows are slots cstart[b]:cstart[b+1].
    ck, crow : (C,) int64, list entry and row grain of each cross slot (increasing entry).
    inc_start : (N+1,) int64, inc_c : (C,) int64, the cross slots into each grain, increasing.
    """
    n = start.shape[0] - 1
    blk = np.empty(nblk + 1, np.int64)
    for b in range(nblk + 1):
        blk[b] = (b * n) // nblk
    cstart = np.zeros(nblk + 1, np.int64)
    for b in range(nblk):
        hi = blk[b + 1]
        c = 0
        for k in range(start[blk[b]], start[hi]):
            if nbj[k] >= hi:
                c += 1
        cstart[b + 1] = cstart[b] + c
    nc = cstart[nblk]
    ck = np.empty(nc, np.int64)
    crow = np.empty(nc, np.int64)
    inc_start = np.zeros(n + 1, np.int64)
    for b in range(nblk):
        hi = blk[b + 1]
        c = cstart[b]
        for i in range(blk[b], hi):
            for k in range(start[i], start[i + 1]):
                j = nbj[k]
                if j >= hi:
                    ck[c] = k
                    crow[c] = i
                    inc_start[j + 1] += 1
                    c += 1
    for i in range(n):
        inc_start[i + 1] += inc_start[i]
    fill = inc_start[:n].copy()
    inc_c = np.empty(nc, np.int64)
    for c in range(nc):
        j = nbj[ck[c]]
        inc_c[fill[j]] = c
        fill[j] += 1
    return blk, cstart, ck, crow, inc_start, inc_c


@njit(**JIT_PAR)
def cross_pass(x, v, w, R, inv_m, sq_inv_m, box, nbj, nbs, hist, estar, g8, mu, cdamp, xt, mur, weps, hdt, cstart, ck, crow, con, cf, ct, cm, cs, bov):
    """Evaluate the cross pairs of every block (in parallel over blocks) into the slot arrays."""
    nblk = cstart.shape[0] - 1
    law = (estar, g8, mu, cdamp, xt, mur, weps, hdt)
    for b in prange(nblk):
        maxov = 0.0
        c0 = cstart[b]
        cend = cstart[b + 1]
        while c0 < cend:
            # one row's cross pairs, as an inner loop with the row's values hoisted out of it, as in
            # the serial loop: the compiler then fuses the same multiply-adds (R_i ω_i stays a product)
            ii = crow[c0]
            c1 = c0
            while c1 < cend and crow[c1] == ii:
                c1 += 1
            i = np.uint64(ii)
            i3 = THREE * i
            xi0 = x[i3]
            xi1 = x[i3 + ONE]
            xi2 = x[i3 + TWO]
            Ri = R[i]
            vi0 = v[i3]
            vi1 = v[i3 + ONE]
            vi2 = v[i3 + TWO]
            wi0 = 0.0
            wi1 = 0.0
            wi2 = 0.0
            if ROT:
                wi0 = w[i3]
                wi1 = w[i3 + ONE]
                wi2 = w[i3 + TWO]
            mi_inv = inv_m[i]
            sqi = sq_inv_m[i]
            for c in range(c0, c1):
                k = ck[c]
                j = np.uint64(nbj[k])
                on, fi0, fi1, fi2, t0, t1, t2, m0, m1, m2, kk, fn, r, ov = contact(
                    k, j, xi0, xi1, xi2, Ri, vi0, vi1, vi2, wi0, wi1, wi2, mi_inv, x, v, w, R, inv_m, box,
                    nbs, hist, law)
                con[c] = on
                if not on:
                    continue
                if ov > maxov:
                    maxov = ov
                c3 = THREE * np.uint64(c)
                cf[c3] = fi0
                cf[c3 + ONE] = fi1
                cf[c3 + TWO] = fi2
                if FRIC:
                    ct[c3] = t0
                    ct[c3 + ONE] = t1
                    ct[c3 + TWO] = t2
                if ROLL:
                    cm[c3] = m0
                    cm[c3 + ONE] = m1
                    cm[c3 + TWO] = m2
                c4 = np.uint64(4) * np.uint64(c)
                cs[c4] = kk
                cs[c4 + ONE] = fn
                cs[c4 + TWO] = r
                # stored, not recomputed: a product used once may be fused into the next sum, and the
                # serial loop's (used twice) is not
                cs[c4 + THREE] = sqi * sq_inv_m[j]
            c0 = c1
        bov[b] = maxov


@njit(**JIT_PAR)
def block_pass(x, v, w, f, tq, R, inv_m, sq_inv_m, box, start, nbj, nbs, hist, stiff, estar, g8, mu, cdamp, xt, mur, weps, hdt,
               blk, cstart, crow, inc_start, inc_c, con, cf, ct, cm, cs, pfn, pr, want_sums, bres, bint):
    """The rows of every block (in parallel over blocks), starting from the incoming cross pairs."""
    nblk = blk.shape[0] - 1
    law = (estar, g8, mu, cdamp, xt, mur, weps, hdt)
    for b in prange(nblk):
        lo = blk[b]
        hi = blk[b + 1]
        # grains of this block start from their incoming cross pairs (the first terms of their sums)
        for p in range(lo, hi):
            pp = np.uint64(p)
            p3 = THREE * pp
            Rp = R[pp]
            mp = inv_m[pp]
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            q0 = 0.0
            q1 = 0.0
            q2 = 0.0
            st = 0.0
            for q in range(inc_start[p], inc_start[p + 1]):
                c = inc_c[q]
                if not con[c]:
                    continue
                c3 = THREE * np.uint64(c)
                if FRIC:
                    q0 += Rp * ct[c3]
                    q1 += Rp * ct[c3 + ONE]
                    q2 += Rp * ct[c3 + TWO]
                if ROLL:
                    q0 += cm[c3]
                    q1 += cm[c3 + ONE]
                    q2 += cm[c3 + TWO]
                a0 -= cf[c3]
                a1 -= cf[c3 + ONE]
                a2 -= cf[c3 + TWO]
                c4 = np.uint64(4) * np.uint64(c)
                st += cs[c4] * (mp + cs[c4 + THREE])
            f[p3] = a0
            f[p3 + ONE] = a1
            f[p3 + TWO] = a2
            if ROT:
                tq[p3] = q0
                tq[p3 + ONE] = q1
                tq[p3 + TWO] = q2
            stiff[pp] = st
        vir = 0.0
        sumfn = 0.0
        ncont = 0
        maxov = 0.0
        om2 = 0.0
        cpos = cstart[b]
        qpos = start[lo]
        q0pos = qpos
        for ii in range(lo, hi):
            i = np.uint64(ii)
            i3 = THREE * i
            xi0 = x[i3]
            xi1 = x[i3 + ONE]
            xi2 = x[i3 + TWO]
            Ri = R[i]
            vi0 = v[i3]
            vi1 = v[i3 + ONE]
            vi2 = v[i3 + TWO]
            wi0 = 0.0
            wi1 = 0.0
            wi2 = 0.0
            if ROT:
                wi0 = w[i3]
                wi1 = w[i3 + ONE]
                wi2 = w[i3 + TWO]
            mi_inv = inv_m[i]
            sqi = sq_inv_m[i]
            fa0 = 0.0
            fa1 = 0.0
            fa2 = 0.0
            ta0 = 0.0
            ta1 = 0.0
            ta2 = 0.0
            sa = 0.0
            for k in range(start[i], start[ii + 1]):
                j = np.uint64(nbj[k])
                if nbj[k] >= hi:
                    # a cross pair: evaluated by cross_pass, read back at its place in the row sums
                    c = cpos
                    cpos += 1
                    if not con[c]:
                        continue
                    c3 = THREE * np.uint64(c)
                    c4 = np.uint64(4) * np.uint64(c)
                    fi0 = cf[c3]
                    fi1 = cf[c3 + ONE]
                    fi2 = cf[c3 + TWO]
                    t0 = 0.0
                    t1 = 0.0
                    t2 = 0.0
                    m0 = 0.0
                    m1 = 0.0
                    m2 = 0.0
                    if FRIC:
                        t0 = ct[c3]
                        t1 = ct[c3 + ONE]
                        t2 = ct[c3 + TWO]
                    if ROLL:
                        m0 = cm[c3]
                        m1 = cm[c3 + ONE]
                        m2 = cm[c3 + TWO]
                    kk = cs[c4]
                    fn = cs[c4 + ONE]
                    r = cs[c4 + TWO]
                    sqm = cs[c4 + THREE]
                else:
                    on, fi0, fi1, fi2, t0, t1, t2, m0, m1, m2, kk, fn, r, ov = contact(
                        k, j, xi0, xi1, xi2, Ri, vi0, vi1, vi2, wi0, wi1, wi2, mi_inv, x, v, w, R, inv_m, box,
                        nbs, hist, law)
                    if not on:
                        continue
                    if ov > maxov:
                        maxov = ov
                    j3 = THREE * j
                    if FRIC:
                        Rj = R[j]
                        tq[j3] += Rj * t0
                        tq[j3 + ONE] += Rj * t1
                        tq[j3 + TWO] += Rj * t2
                    if ROLL:
                        tq[j3] += m0
                        tq[j3 + ONE] += m1
                        tq[j3 + TWO] += m2
                    f[j3] -= fi0
                    f[j3 + ONE] -= fi1
                    f[j3 + TWO] -= fi2
                    sqm = sqi * sq_inv_m[j]
                    stiff[j] += kk * (inv_m[j] + sqm)
                if FRIC:
                    ta0 += Ri * t0
                    ta1 += Ri * t1
                    ta2 += Ri * t2
                if ROLL:
                    ta0 -= m0
                    ta1 -= m1
                    ta2 -= m2
                fa0 += fi0
                fa1 += fi1
                fa2 += fi2
                sa += kk * (mi_inv + sqm)
                if want_sums:
                    if b == 0:
                        vir += fn * r
                        sumfn += fn
                    else:
                        pfn[qpos] = fn
                        pr[qpos] = r
                        qpos += 1
                ncont += 1
            f[i3] += fa0
            f[i3 + ONE] += fa1
            f[i3 + TWO] += fa2
            si = stiff[i] + sa
            stiff[i] = si
            if si > om2:
                om2 = si
            if ROT:
                tq[i3] += ta0
                tq[i3 + ONE] += ta1
                tq[i3 + TWO] += ta2
        bres[b, 0] = vir
        bres[b, 1] = sumfn
        bres[b, 2] = maxov
        bres[b, 3] = om2
        bint[b, 0] = ncont
        bint[b, 1] = qpos - q0pos


@njit(**JIT_FAST)
def pair_forces(x, v, w, f, tq, R, inv_m, sq_inv_m, box, start, nbj, nbs, hist, stiff,
                rec_fn, rec_ft, rec_ov, rec_slide, rec_on, estar, g8, mu, cdamp, xt, mur, weps,
                hdt, blk, cstart, ck, crow, inc_start, inc_c, work, want_sums):
    """The serial ``pair_forces`` (non-recording) on ``blk.shape[0] - 1`` blocks run in parallel:
    the same arguments (the ``rec_*`` arrays are not used) and the same results, bit for bit,
    plus the block structure of :func:`cross_structure`, the scratch of :func:`work_arrays`
    and ``want_sums``: when False the virial and Σ F_n returned are 0 (not needed at this step)."""
    con, cf, ct, cm, cs, pfn, pr, bres, bint, bov = work
    cross_pass(x, v, w, R, inv_m, sq_inv_m, box, nbj, nbs, hist, estar, g8, mu, cdamp, xt, mur, weps, hdt, cstart, ck, crow, con, cf, ct, cm, cs, bov)
    block_pass(x, v, w, f, tq, R, inv_m, sq_inv_m, box, start, nbj, nbs, hist, stiff, estar, g8, mu, cdamp, xt, mur, weps, hdt,
               blk, cstart, crow, inc_start, inc_c, con, cf, ct, cm, cs, pfn, pr, want_sums, bres, bint)
    nblk = blk.shape[0] - 1
    vir = bres[0, 0]
    sumfn = bres[0, 1]
    ncont = 0
    maxov = 0.0
    om2 = 0.0
    for b in range(nblk):
        ncont += bint[b, 0]
        if bres[b, 2] > maxov:
            maxov = bres[b, 2]
        if bov[b] > maxov:
            maxov = bov[b]
        if bres[b, 3] > om2:
            om2 = bres[b, 3]
        if want_sums and b > 0:
            q0 = start[blk[b]]
            for q in range(q0, q0 + bint[b, 1]):
                vir += pfn[q] * pr[q]
                sumfn += pfn[q]
    return vir, sumfn, ncont, maxov, om2


@njit(**JIT)
def work_arrays(ncross, cap, nblk):
    """Scratch of :func:`pair_forces` for ``ncross`` cross slots and a list capacity ``cap``:
    per cross slot the contact flag, the force on i (3), n × F_t (3, friction), the rolling
    torque (3, rolling) and (k_c, F_n, r, √(1/m_i) √(1/m_j)); per list entry (F_n, r) for the
    virial chain of blocks ≥ 1; per block the partial results."""
    nrot = ncross if ROT else 0
    return (np.zeros(ncross, np.bool_), np.zeros(3 * ncross), np.zeros(3 * nrot if FRIC else 0),
            np.zeros(3 * nrot if ROLL else 0), np.zeros(4 * ncross), np.zeros(cap), np.zeros(cap),
            np.zeros((nblk, 4)), np.zeros((nblk, 2), np.int64), np.zeros(nblk))
