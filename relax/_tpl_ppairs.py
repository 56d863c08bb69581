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
  block) is evaluated first, in ``cross_pass`` (in parallel over equal shares of
  whole rows: with 2 blocks every cross pair is a row of block 0), and its results
  are stored.  Since every row of an earlier block comes before every row of j's
  block, the cross pairs into j are the first terms of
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

The contact law is the serial loop's own ``pair_gap``, ``forget_history`` and ``pair_law``, imported from the serial
loop's generated module of the same flags and inlined here; what differs is only the
order of the accumulations, which follows the serial loop's (``tests/relax_tests/test_relax_threads.py``
compares the two kernels bit for bit on every effect set).  The kernels' arguments are the
named tuples of :mod:`relax._kernels_step` and :class:`relax._kernels_pairs.CrossPairs`,
:class:`relax._kernels_pairs.PairScratch`; inside a parallel function their arrays are
unpacked into locals before the ``prange`` loop (an array written through a tuple inside a
parallel loop was not written back).
"""

# ---- effect flags (begin): relax._kernels_codegen replaces this block ----
FRIC = False
ROLL = False
RSPR = 0
DMODE = 0
# ---- effect flags (end) ----

import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

from hardpack._intrinsics import cycles  # noqa: E402
from hardpack._numba import JIT, JIT_FAST  # noqa: E402
from relax._kernels_codegen import kernel_module  # noqa: E402
from relax._kernels_pairs import ONE, THREE, TWO, PairScratch, cross_structure  # noqa: E402, F401 (re-exported)

ROT = FRIC or ROLL
JIT_PAR = dict(JIT_FAST, parallel=True)
_pairs_module = kernel_module("pairs", fric=FRIC, roll=ROLL, rspr=RSPR, dmode=DMODE, rec=False)
grain_row = _pairs_module.grain_row
pair_gap = _pairs_module.pair_gap
forget_history = _pairs_module.forget_history
pair_law = _pairs_module.pair_law


@njit(**JIT_PAR)
def cross_pass(
    x,
    v,
    w,
    R,
    inv_m,
    sq_inv_m,
    box,
    nbj,
    nbs,
    hist,
    estar,
    g8,
    mu,
    cdamp,
    xt,
    mur,
    weps,
    etar,
    rbound,
    hdt,
    csplit,
    ck,
    crow,
    con,
    cf,
    ct,
    cm,
    cs,
    bov,
    tcyc,
):
    """Evaluate the cross pairs into the scratch slots, in parallel over the shares ``csplit``
    (:func:`relax._kernels_pairs.even_rows`: equal numbers of slots, whole rows each).

    Flat arguments on purpose (the one kernel here without the named tuples): given its arrays
    through ``Motion``/``Grains``/``NeighbourList`` tuples, the same inlined :func:`pair_law`
    compiled to other multiply-add contractions than in the serial loop, and 1640 of 3132 cross
    contacts of an N = 2000 packing got |F_n| one ulp off (found by the slow thread tests with
    raw engines, whose unsorted grains make half the pairs cross pairs; passing only the law's
    scalars flat did not help, passing the arrays flat did).  ``block_pass`` gives the serial
    bits with the tuples.
    """
    law = (estar, g8, mu, cdamp, xt, mur, weps, etar, rbound, hdt)
    nblk = csplit.shape[0] - 1
    for b in prange(nblk):
        tick = cycles()
        maxov = 0.0
        c0 = csplit[b]
        cend = csplit[b + 1]
        while c0 < cend:
            # one row's cross pairs, as an inner loop with the row's values hoisted out of it, as in
            # the serial loop: the compiler then fuses the same multiply-adds (R_i ω_i stays a product)
            ii = crow[c0]
            c1 = c0
            while c1 < cend and crow[c1] == ii:
                c1 += 1
            i = np.uint64(ii)
            i3 = THREE * i
            xi0, xi1, xi2, vi0, vi1, vi2, wi0, wi1, wi2 = grain_row(i3, x, v, w)
            Ri = R[i]
            mi_inv = inv_m[i]
            sqi = sq_inv_m[i]
            for c in range(c0, c1):
                k = ck[c]
                j = np.uint64(nbj[k])
                j3 = THREE * j
                k3 = THREE * np.uint64(k)
                dx0, dx1, dx2, r2 = pair_gap(k3, j3, xi0, xi1, xi2, x, nbs, box)
                Rj = R[j]
                sig = Ri + Rj
                if r2 >= sig * sig:
                    forget_history(k3, hist)
                    con[c] = False
                    continue
                con[c] = True
                (fi0, fi1, fi2, t0, t1, t2, m0, m1, m2, kk, fn, r, ov, _a, _b, _c, _e, _g, _h, _d, _sl, _rf) = pair_law(
                    k3,
                    j3,
                    dx0,
                    dx1,
                    dx2,
                    r2,
                    Ri,
                    Rj,
                    sig,
                    vi0,
                    vi1,
                    vi2,
                    wi0,
                    wi1,
                    wi2,
                    mi_inv,
                    inv_m[j],
                    v,
                    w,
                    hist,
                    law,
                )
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
        tcyc[b] += cycles() - tick


@njit(inline="always", **JIT_FAST)
def start_from_cross(lo, hi, R, inv_m, f, tq, stiff, inc_start, inc_c, con, cf, ct, cm, cs):
    """Set the sums (force, torque, row sum) of grains lo:hi to their incoming cross pairs,
    the first terms of their serial sums, in increasing list index."""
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


@njit(inline="always", **JIT_FAST)
def stored_cross(c, cf, ct, cm, cs):
    """The stored results of cross slot c: ``(fi0, fi1, fi2, t0, t1, t2, m0, m1, m2, kk, fn, r, sqm)``
    as :func:`pair_law` returned them (zeros for an absent effect), and √(1/m_i) √(1/m_j)."""
    c3 = THREE * np.uint64(c)
    c4 = np.uint64(4) * np.uint64(c)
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
    return (
        cf[c3],
        cf[c3 + ONE],
        cf[c3 + TWO],
        t0,
        t1,
        t2,
        m0,
        m1,
        m2,
        cs[c4],
        cs[c4 + ONE],
        cs[c4 + TWO],
        cs[c4 + THREE],
    )


@njit(**JIT_PAR)
def block_pass(m, g, nl, law, cross, work, want_sums, tcyc):
    """The rows of every block, in parallel over blocks (a hot kernel).

    Each block starts its grains from their incoming cross pairs (:func:`start_from_cross`),
    then runs its rows in order as the serial loop does: a pair inside the block is
    evaluated here (:func:`pair_law`), a cross pair is read back from the scratch
    (:func:`stored_cross`) at its place in the row sums.

    Parameters
    ----------
    m, g, nl, law :
        As :func:`relax._kernels_pairs.make_pair_forces` (flat arrays); ``m.f``, ``m.tq`` and
        ``m.stiff`` are overwritten, ``nl.hist`` is updated.
    cross : relax._kernels_pairs.CrossPairs
    work : relax._kernels_pairs.PairScratch
        The cross slots filled by :func:`cross_pass`; this writes the per-block results
        ``bres`` (virial, Σ F_n, max δ/σ, max ω²), ``bint`` (contacts, stored (F_n, r) pairs)
        and, for blocks ≥ 1 with ``want_sums``, their contacts' (F_n, r) in ``pfn``, ``pr``.
    want_sums : bool
        Compute the virial chain (else the blocks' virial and Σ F_n stay 0).
    tcyc : (nblk,) float64
        Time-stamp-counter ticks of each block added (:func:`hardpack._intrinsics.cycles`), by
        which the engine balances the split; they decide nothing computed here.
    """
    x, v, w, f, tq, stiff, _, box = m
    R, inv_m, sq_inv_m, _ = g
    start, nbj, nbs, hist, _, _, _ = nl
    blk, cstart, _, _, inc_start, inc_c, _ = cross
    con, cf, ct, cm, cs, pfn, pr, bres, bint, _ = work
    nblk = blk.shape[0] - 1
    for b in prange(nblk):
        tick = cycles()
        lo = blk[b]
        hi = blk[b + 1]
        start_from_cross(lo, hi, R, inv_m, f, tq, stiff, inc_start, inc_c, con, cf, ct, cm, cs)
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
            xi0, xi1, xi2, vi0, vi1, vi2, wi0, wi1, wi2 = grain_row(i3, x, v, w)
            Ri = R[i]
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
                    fi0, fi1, fi2, t0, t1, t2, m0, m1, m2, kk, fn, r, sqm = stored_cross(c, cf, ct, cm, cs)
                else:
                    j3 = THREE * j
                    k3 = THREE * np.uint64(k)
                    dx0, dx1, dx2, r2 = pair_gap(k3, j3, xi0, xi1, xi2, x, nbs, box)
                    Rj = R[j]
                    sig = Ri + Rj
                    if r2 >= sig * sig:
                        forget_history(k3, hist)
                        continue
                    mj_inv = inv_m[j]
                    (fi0, fi1, fi2, t0, t1, t2, m0, m1, m2, kk, fn, r, ov, _a, _b, _c, _e, _g, _h, _d, _sl, _rf) = (
                        pair_law(
                            k3,
                            j3,
                            dx0,
                            dx1,
                            dx2,
                            r2,
                            Ri,
                            Rj,
                            sig,
                            vi0,
                            vi1,
                            vi2,
                            wi0,
                            wi1,
                            wi2,
                            mi_inv,
                            mj_inv,
                            v,
                            w,
                            hist,
                            law,
                        )
                    )
                    if ov > maxov:
                        maxov = ov
                    if FRIC:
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
                    stiff[j] += kk * (mj_inv + sqm)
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
        tcyc[b] += cycles() - tick


@njit(**JIT_FAST)
def pair_forces(m, g, nl, law, cross, work, want_sums, tcyc):
    """The serial ``pair_forces`` (non-recording) on ``cross.blk.shape[0] - 1`` blocks run in parallel:
    the same arguments but the records, the same results bit for bit; plus the block structure of
    :func:`cross_structure`, the scratch of :func:`work_arrays` and ``want_sums``: when False the
    virial and Σ F_n returned are 0 (not needed at this step); ``tcyc`` (nblk,) gets each block's
    time-stamp-counter ticks added (:func:`block_pass`)."""
    con, cf, ct, cm, cs, _, _, _, _, bov = work
    estar, g8, mu, cdamp, xt, mur, weps, etar, rbound, hdt = law
    # flat: see cross_pass
    cross_pass(
        m.x,
        m.v,
        m.w,
        g.R,
        g.inv_m,
        g.sq_inv_m,
        m.box,
        nl.nbj,
        nl.nbs,
        nl.hist,
        estar,
        g8,
        mu,
        cdamp,
        xt,
        mur,
        weps,
        etar,
        rbound,
        hdt,
        cross.csplit,
        cross.ck,
        cross.crow,
        con,
        cf,
        ct,
        cm,
        cs,
        bov,
        tcyc,
    )
    block_pass(m, g, nl, law, cross, work, want_sums, tcyc)
    blk = cross.blk
    start = nl.start
    bres = work.bres
    bint = work.bint
    bov = work.bov
    pfn = work.pfn
    pr = work.pr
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
    """Scratch of :func:`pair_forces` for ``ncross`` cross slots and a list capacity ``cap``
    (:class:`relax._kernels_pairs.PairScratch`; an absent effect's arrays are empty)."""
    nrot = ncross if ROT else 0
    return PairScratch(
        np.zeros(ncross, np.bool_),
        np.zeros(3 * ncross),
        np.zeros(3 * nrot if FRIC else 0),
        np.zeros(3 * nrot if ROLL else 0),
        np.zeros(4 * ncross),
        np.zeros(cap),
        np.zeros(cap),
        np.zeros((nblk, 4)),
        np.zeros((nblk, 2), np.int64),
        np.zeros(nblk),
    )
