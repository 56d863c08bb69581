"""Template of the relaxer's chunk kernel (see relax._kernels_codegen; relax._kernels_step documents it).

:func:`relax._kernels_codegen.kernel_module` writes one module per combination
of the flags below from this file; the flags are module globals, which numba
freezes as compile-time constants, so the code of an absent effect is removed
at compile time (no branch, no memory).  Imported as it is, it is the kernel of
the bare Hertz effect set.  ``chunk`` (documented below and in
:func:`relax._kernels_step.make_chunk`) runs the named steps defined before it,
each inlined; the contact laws (pair and wall) are in ``relax/_tpl_pairs.py``.
"""

# ---- effect flags (begin): relax._kernels_codegen replaces this block ----
FRIC = False
ROLL = False
RSPR = 0
DMODE = 0
BG = False
LOCAL = False
SERVO = False
GRAV = False
FIRE = False
PAR = False
# ---- effect flags (end) ----

import math  # noqa: E402

import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

from hardpack._intrinsics import cycles  # noqa: E402
from hardpack._numba import JIT_FAST  # noqa: E402
from relax._kernels_codegen import kernel_module  # noqa: E402
from relax._kernels_fire import fire_mix  # noqa: E402
from relax._kernels_neighbors import (  # noqa: E402
    build_half_list,
    build_half_list_par,
    remap_history,
    remap_history_par,
    wrap_into,
    wrap_into_par,
)
from relax._kernels_step import (  # noqa: E402
    NONFINITE,
    OK,
    OVERFLOW,
    P_ALPHA,
    P_DAMP,
    P_DT,
    P_DTMAX,
    P_EDOT,
    P_ESTAR,
    P_ETAR,
    P_FRAC,
    P_G,
    P_G8,
    P_GAIN,
    P_GBG,
    P_GROT,
    P_MU,
    P_MUR,
    P_PENDING,
    P_PT,
    P_SKIN,
    P_TIME,
    P_WEPS,
    P_XT,
    S_EDOT,
    S_KE,
    S_MAXOV,
    S_NBUILD,
    S_NC,
    S_NEED,
    S_NWALL,
    S_OM2,
    S_P,
    S_STEPS,
    S_SUMFN,
    Motion,
    NeighbourList,
    PairLaw,
    Records,
)

ROT = FRIC or ROLL
_pairs_module = kernel_module("pairs", fric=FRIC, roll=ROLL, rspr=RSPR, dmode=DMODE, rec=False)
wall_law = _pairs_module.wall_law
pairs = _pairs_module.pair_forces
pairs_rec = kernel_module("pairs", fric=FRIC, roll=ROLL, rspr=RSPR, dmode=DMODE, rec=True).pair_forces
if PAR:
    # the multi-threaded pair loop (relax/_tpl_ppairs.py): the serial loop's results, bit for bit
    _ppairs_module = kernel_module("ppairs", fric=FRIC, roll=ROLL, rspr=RSPR, dmode=DMODE)
    ppairs = _ppairs_module.pair_forces
    cross_structure = _ppairs_module.cross_structure
    work_arrays = _ppairs_module.work_arrays
else:
    ppairs = cross_structure = work_arrays = None


@njit(inline="always", **JIT_FAST)
def kick(u, force, inv_mass, dt, alpha, gdamp):
    """One velocity component (or spin component) after a kick of dt: Cundall local
    damping of the force (LOCAL), then background damping at rate gdamp (BG)."""
    if LOCAL:
        if u > 0.0:
            force -= alpha * abs(force)
        elif u < 0.0:
            force += alpha * abs(force)
    u = u + force * inv_mass * dt
    if BG:
        u = u / (1.0 + gdamp * dt)
    return u


@njit(inline="always", **JIT_FAST)
def kick_drift_grain(i, x, v, w, f, tq, inv_m, inv_I, dt, alpha, gbg, grot, ke):
    """Kick grain i's v (and ω) by dt, drift its x; returns ``ke`` plus its 2 × KE terms.

    The one integration body of the serial :func:`kick_drift` and of each thread's block in
    :func:`kick_drift_par`: the same operations in the same order, hence the same bits."""
    im = inv_m[i]
    for d in range(3):
        vv = kick(v[i, d], f[i, d], im, dt, alpha, gbg)
        v[i, d] = vv
        x[i, d] += vv * dt
        ke += vv * vv / im
    if ROT:
        iI = inv_I[i]
        for d in range(3):
            ww = kick(w[i, d], tq[i, d], iI, dt, alpha, grot)
            w[i, d] = ww
            ke += ww * ww / iI
    return ke


@njit(parallel=True, **JIT_FAST)
def max_displacement2_par(x, xref, sc0, sc1, sc2):
    """PAR: max_i |x_i − xref_i·sc|² (the list's rebuild test) on numba's threads (a max: same value)."""
    dmax2 = 0.0
    for i in prange(x.shape[0]):
        d0 = x[i, 0] - xref[i, 0] * sc0
        d1 = x[i, 1] - xref[i, 1] * sc1
        d2 = x[i, 2] - xref[i, 2] * sc2
        dmax2 = max(dmax2, d0 * d0 + d1 * d1 + d2 * d2)
    return dmax2


@njit(parallel=True, **JIT_FAST)
def scale_par(x, sc, xref, box, box_ref):
    """PAR: x *= sc (the servo's affine strain) on numba's threads; returns the next step's
    :func:`max_displacement2_par` (with the box scaled by sc), saving a parallel region."""
    sc0 = (box[0] * sc) / box_ref[0]
    sc1 = (box[1] * sc) / box_ref[1]
    sc2 = (box[2] * sc) / box_ref[2]
    dmax2 = 0.0
    for i in prange(x.shape[0]):
        x[i, 0] *= sc
        x[i, 1] *= sc
        x[i, 2] *= sc
        d0 = x[i, 0] - xref[i, 0] * sc0
        d1 = x[i, 1] - xref[i, 1] * sc1
        d2 = x[i, 2] - xref[i, 2] * sc2
        dmax2 = max(dmax2, d0 * d0 + d1 * d1 + d2 * d2)
    return dmax2


@njit(parallel=True, **JIT_FAST)
def kick_drift_par(x, v, w, f, tq, inv_m, inv_I, dt, alpha, gbg, grot, xref, box, box_ref, blk, tcyc):
    """PAR: the serial kick and drift, grain by grain on numba's threads (the same values), each
    thread on the grains of its block of the pair loop (``blk``; their forces are in its cache),
    adding its time-stamp-counter ticks to ``tcyc[b]``.

    Returns the kinetic energy (×2) summed in the threads' order, for the finiteness
    check only (the statistic is :func:`kinetic_serial`'s sum), and, without the servo
    (which moves the grains once more), the next step's :func:`max_displacement2_par`."""
    nblk = blk.shape[0] - 1
    ke = 0.0
    dmax2 = 0.0
    sc0 = box[0] / box_ref[0]
    sc1 = box[1] / box_ref[1]
    sc2 = box[2] / box_ref[2]
    for b in prange(nblk):
        tick = cycles()
        keb = 0.0
        dmb = 0.0
        for i in range(blk[b], blk[b + 1]):
            keb = kick_drift_grain(i, x, v, w, f, tq, inv_m, inv_I, dt, alpha, gbg, grot, keb)
            if not SERVO:
                d0 = x[i, 0] - xref[i, 0] * sc0
                d1 = x[i, 1] - xref[i, 1] * sc1
                d2 = x[i, 2] - xref[i, 2] * sc2
                dmb = max(dmb, d0 * d0 + d1 * d1 + d2 * d2)
        ke += keb
        dmax2 = max(dmax2, dmb)
        tcyc[b] += cycles() - tick
    return ke, dmax2


@njit(**JIT_FAST)
def kinetic_serial(v, w, inv_m, inv_I):
    """Twice the kinetic energy summed in the serial kick loop's order (the same bits)."""
    ke = 0.0
    for i in range(v.shape[0]):
        im = inv_m[i]
        for d in range(3):
            vv = v[i, d]
            ke += vv * vv / im
        if ROT:
            iI = inv_I[i]
            for d in range(3):
                ww = w[i, d]
                ke += ww * ww / iI
    return ke


# ------------------------------------------------------------------ the steps of a chunk
# Each is inlined into ``chunk`` (numba IR inlining): the compiled code is the one of a
# single function, so the compiler contracts the same multiply-adds as before the split
# (the bits and the speed do not change).


@njit(inline="always", **JIT_FAST)
def list_is_stale(m, nl, sig_max, skin, dmax2_next):
    """Neighbour-list check: True if some pair not in the list may have come into contact.

    A pair's separation at the build was at least σ_max + skin (scaled by the smallest box
    strain since); each grain has moved by at most √dmax2 from its strained reference
    position.  PAR: ``dmax2_next`` ≥ 0 is the maximum already computed by the previous
    step's last parallel loop.
    """
    x = m.x
    xref = nl.xref
    sc0 = m.box[0] / nl.box_ref[0]
    sc1 = m.box[1] / nl.box_ref[1]
    sc2 = m.box[2] / nl.box_ref[2]
    smin = min(sc0, min(sc1, sc2))
    dmax2 = 0.0
    if PAR:
        dmax2 = dmax2_next if dmax2_next >= 0.0 else max_displacement2_par(x, xref, sc0, sc1, sc2)
    else:
        for i in range(x.shape[0]):
            d0 = x[i, 0] - xref[i, 0] * sc0
            d1 = x[i, 1] - xref[i, 1] * sc1
            d2 = x[i, 2] - xref[i, 2] * sc2
            dd = d0 * d0 + d1 * d1 + d2 * d2
            if dd > dmax2:
                dmax2 = dd
    return smin * (sig_max + skin) - 2.0 * math.sqrt(dmax2) < sig_max


@njit(inline="always", **JIT_FAST)
def rebuild_list(g, m, nl, skin):
    """Wrap the positions and rebuild the list in place, remapping the tangential history.

    Returns the number of entries the new list needs; if that exceeds the capacity nothing
    is changed (the caller returns ``OVERFLOW`` and the engine grows the buffers).
    """
    x = m.x
    n = x.shape[0]
    xw = np.empty_like(x)
    cap = nl.nbj.shape[0]
    st2 = np.empty(n + 1, np.int64)
    j2 = np.empty(cap, np.int64)
    s2 = np.empty((cap, 3), np.int32)
    if PAR:
        wrap_into_par(x, m.box, nl.periodic, xw)
        need = build_half_list_par(xw, g.R, m.box, nl.periodic, skin, st2, j2, s2)
    else:
        wrap_into(x, m.box, nl.periodic, xw)
        need = build_half_list(xw, g.R, m.box, nl.periodic, skin, st2, j2, s2)
    if need > cap:
        return need
    if FRIC:
        h2 = np.empty((cap, nl.hist.shape[1]))
        if PAR:
            remap_history_par(nl.start, nl.nbj, nl.hist, st2, j2, h2)
        else:
            remap_history(nl.start, nl.nbj, nl.hist, st2, j2, h2)
        nl.hist[:need] = h2[:need]
    nl.start[:] = st2
    nl.nbj[:need] = j2[:need]
    nl.nbs[:need] = s2[:need]
    x[:] = xw
    nl.xref[:] = xw
    nl.box_ref[:] = m.box
    return need


@njit(inline="always", **JIT_FAST)
def kick_drift(g, m, dt, alpha, gbg, grot):
    """Serial integration: the leapfrog kick of v (and ω) by dt, then the drift of x; returns 2 × KE."""
    x, v, w, f, tq = m.x, m.v, m.w, m.f, m.tq
    inv_m = g.inv_m
    inv_I = g.inv_I
    ke = 0.0
    for i in range(x.shape[0]):
        ke = kick_drift_grain(i, x, v, w, f, tq, inv_m, inv_I, dt, alpha, gbg, grot, ke)
    return ke


@njit(inline="always", **JIT_FAST)
def time_step(om2, frac, dt_max):
    """The next time step: ``frac`` of the stability bound 2/max_i ω_i, capped at ``dt_max`` (τ)."""
    if om2 > 0.0:
        dt = frac * 2.0 / math.sqrt(om2)
        if dt > dt_max:
            dt = dt_max
    else:
        dt = dt_max
    return dt


@njit(inline="always", **JIT_FAST)
def servo_strain(m, nl, P, prm, dt):
    """SERVO: strain positions and box by 1 + ε̇ dt, ε̇ = ε̇_max · clip(gain (P − P_t)/P_t, ±1)
    (> 0 expands).  Returns ε̇ and, PAR, the next step's rebuild-test maximum (else −1)."""
    ptarget = prm[P_PT]
    err = prm[P_GAIN] * (P - ptarget) / ptarget
    if err > 1.0:
        err = 1.0
    elif err < -1.0:
        err = -1.0
    edot = prm[P_EDOT] * err
    sc = 1.0 + edot * dt
    x = m.x
    box = m.box
    dmax2_next = -1.0
    if PAR:
        dmax2_next = scale_par(x, sc, nl.xref, box, nl.box_ref)
    else:
        for i in range(x.shape[0]):
            x[i, 0] *= sc
            x[i, 1] *= sc
            x[i, 2] *= sc
    box[0] *= sc
    box[1] *= sc
    box[2] *= sc
    return edot, dmax2_next


@njit(inline="always", **JIT_FAST)
def store_stats(stats, P, sumfn, ncont, om2, maxov, nwall):
    """The statistics of a force evaluation (the ``S_*`` slots)."""
    stats[S_P] = P
    stats[S_SUMFN] = sumfn
    stats[S_NC] = ncont
    stats[S_OM2] = om2
    stats[S_MAXOV] = maxov
    stats[S_NWALL] = nwall


@njit(**JIT_FAST)
def chunk(grains, motion, nlist, prm, stats, records, nsteps, record, split=None, tcyc=None):
    """Advance ``nsteps`` leapfrog steps (a hot kernel; its steps are the inlined functions above).

    Evaluates the forces at the start (with the pending tangential increment
    ``prm[P_PENDING]``) and after every step, so the state returned carries the forces
    of its positions.  Each step: neighbour-list check (and rebuild), contact forces
    (pair law, then the wall law and gravity), the time step from the Gershgorin bound,
    kick and drift, the servo's affine strain.

    Parameters
    ----------
    grains : relax._kernels_step.Grains
    motion : relax._kernels_step.Motion
        Updated in place (positions, velocities, spins, forces, box, wall history).
    nlist : relax._kernels_step.NeighbourList
        Rebuilt in place when stale; its capacity is never changed here.
    prm : ndarray (N_PRM,) float64
        Parameters (the ``P_*`` slots); the kernel writes ``P_DT``, ``P_TIME``, ``P_PENDING``.
    stats : ndarray (N_STATS,) float64
        Statistics of the last force evaluation (the ``S_*`` slots), ``S_STEPS`` counts steps.
    records : relax._kernels_step.Records
        Written at the last force evaluation if ``record`` (capacity-sized arrays).
    nsteps : int
    record : bool
    split : ndarray (nblk+1,) float64
        PAR only: the blocks (one per thread) of the pair loop and of the integration, as
        fractions of N (:func:`relax._kernels_pairs.cross_structure`); any split gives the same bits.
    tcyc : ndarray (nblk,) float64
        PAR only: each block's time-stamp-counter ticks are added here (the engine balances
        ``split`` by them between calls: wall time moves the split, never a result).

    Returns
    -------
    int
        ``OK``; ``OVERFLOW`` if a rebuild needs more than the list's capacity
        (``stats[S_NEED]`` entries; the state is that of a step boundary and the call
        can be repeated after growing); ``NONFINITE`` on a non-finite velocity.
    """
    x, v, w, f, tq, stiff, hw, box = motion
    R = grains.R
    n = x.shape[0]
    # the law's scalars; the others are read where used (the kernel writes only P_DT, P_TIME, P_PENDING)
    estar, g8, mu, cdamp = prm[P_ESTAR], prm[P_G8], prm[P_MU], prm[P_DAMP]
    xt, mur, weps = prm[P_XT], prm[P_MUR], prm[P_WEPS]
    etar = prm[P_ETAR]
    rbound = 1.0
    if RSPR == 2:
        rbound = (math.sqrt(1.0 + etar * etar) + etar) ** 2
    skin = prm[P_SKIN]
    dt = prm[P_DT]
    rmax = 0.0
    for i in range(n):
        if R[i] > rmax:
            rmax = R[i]
    sig_max = 2.0 * rmax
    if PAR:
        # PAR: the pair loop's blocks and cross pairs (rebuilt with the list) and its scratch
        nblk = split.shape[0] - 1
        cross = cross_structure(nlist.start, nlist.nbj, split)
        work = work_arrays(cross.ck.shape[0], nlist.nbj.shape[0], nblk)
    dmax2_next = -1.0  # PAR: the rebuild test's maximum, computed in the previous step's last loop
    for s in range(nsteps + 1):
        # ---------------------------------------------- neighbour list
        if list_is_stale(motion, nlist, sig_max, skin, dmax2_next):
            need = rebuild_list(grains, motion, nlist, skin)
            if need > nlist.nbj.shape[0]:
                stats[S_NEED] = need
                prm[P_DT] = dt
                return OVERFLOW
            stats[S_NBUILD] += 1
            if PAR:
                cross = cross_structure(nlist.start, nlist.nbj, split)
                work = work_arrays(cross.ck.shape[0], nlist.nbj.shape[0], nblk)
        # ---------------------------------------------------- forces
        law = PairLaw(estar, g8, mu, cdamp, xt, mur, weps, etar, rbound, prm[P_PENDING])
        prm[P_PENDING] = 0.0
        rec = record and s == nsteps
        # flat views for the pair loop (see relax._kernels_pairs)
        fm = Motion(x.reshape(-1), v.reshape(-1), w.reshape(-1), f.reshape(-1), tq.reshape(-1), stiff, hw, box)
        fl = NeighbourList(
            nlist.start,
            nlist.nbj,
            nlist.nbs.reshape(-1),
            nlist.hist.reshape(-1),
            nlist.xref,
            nlist.box_ref,
            nlist.periodic,
        )
        if rec:
            fr = Records(
                records.fn.reshape(-1),
                records.ft.reshape(-1),
                records.ov,
                records.slide,
                records.on,
                records.wall,
                records.mr.reshape(-1),
                records.rfull,
            )
            vir, sumfn, ncont, maxov, om2 = pairs_rec(fm, grains, fl, law, fr)
        elif PAR:
            # the virial and Σ F_n (a serial chain) only where they are used: by the servo, and as
            # statistics after the last evaluation of the chunk (recording uses the serial loop)
            want = SERVO or s == nsteps
            vir, sumfn, ncont, maxov, om2 = ppairs(fm, grains, fl, law, cross, work, want, tcyc)
        else:
            vir, sumfn, ncont, maxov, om2 = pairs(fm, grains, fl, law, records)
        nwall = 0
        if GRAV:
            nwall = wall_law(grains, motion, law, prm[P_G], records.wall, rec)
            for i in range(n):
                if stiff[i] > om2:
                    om2 = stiff[i]
        P = vir / (3.0 * (box[0] * box[1] * box[2]))
        store_stats(stats, P, sumfn, ncont, om2, maxov, nwall)
        if s == nsteps:
            break
        if FIRE:
            # once per step, on the forces at the current positions (a chunk's last evaluation
            # breaks above, and the next chunk mixes after re-evaluating them)
            fire_mix(v, w, f, tq, prm, stats, ROT)
        # ----------------------------------- time step, kick and drift
        dt = time_step(om2, prm[P_FRAC], prm[P_DTMAX])
        if PAR:
            ke, dmax2_next = kick_drift_par(
                x,
                v,
                w,
                f,
                tq,
                grains.inv_m,
                grains.inv_I,
                dt,
                prm[P_ALPHA],
                prm[P_GBG],
                prm[P_GROT],
                nlist.xref,
                box,
                nlist.box_ref,
                cross.blk,
                tcyc,
            )
            if s == nsteps - 1 and math.isfinite(ke):
                ke = kinetic_serial(v, w, grains.inv_m, grains.inv_I)  # the statistic: the serial loop's sum
        else:
            ke = kick_drift(grains, motion, dt, prm[P_ALPHA], prm[P_GBG], prm[P_GROT])
        if not math.isfinite(ke):
            prm[P_DT] = dt
            return NONFINITE
        stats[S_KE] = 0.5 * ke
        if SERVO:
            edot, dmax2_next = servo_strain(motion, nlist, P, prm, dt)
            stats[S_EDOT] = edot
        prm[P_PENDING] = dt
        prm[P_TIME] += dt
        stats[S_STEPS] += 1
    prm[P_DT] = dt
    return OK
