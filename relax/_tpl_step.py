"""Template of the relaxer's chunk kernel (see relax._kernels_codegen; relax._kernels_step documents it).

:func:`relax._kernels_codegen.kernel_module` writes one module per combination
of the flags below from this file; the flags are module globals, which numba
freezes as compile-time constants, so the code of an absent effect is removed
at compile time (no branch, no memory).  Imported as it is, it is the kernel of
the bare Hertz effect set.  ``chunk`` is documented in
:func:`relax._kernels_step.make_chunk`.
"""

# ---- effect flags (begin): relax._kernels_codegen replaces this block ----
FRIC = False
ROLL = False
DMODE = 0
BG = False
LOCAL = False
SERVO = False
GRAV = False
PAR = False
# ---- effect flags (end) ----

import math  # noqa: E402

import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

from hardpack._numba import JIT_FAST  # noqa: E402
from relax._kernels_codegen import kernel_module  # noqa: E402
from relax._kernels_neighbors import (build_half_list, build_half_list_par, remap_history,  # noqa: E402
                                      remap_history_par, wrap_into, wrap_into_par)
from relax._kernels_pairs import coulomb_cap  # noqa: E402
from relax._kernels_step import (NONFINITE, OK, OVERFLOW, P_ALPHA, P_DAMP, P_DT, P_DTMAX,  # noqa: E402
                                 P_EDOT, P_ESTAR, P_FRAC, P_G, P_G8, P_GAIN, P_GBG, P_GROT, P_MU, P_MUR,
                                 P_PENDING, P_PT, P_SKIN, P_TIME, P_WEPS, P_XT, S_EDOT, S_KE, S_MAXOV,
                                 S_NBUILD, S_NC, S_NEED, S_NWALL, S_OM2, S_P, S_STEPS, S_SUMFN)

ROT = FRIC or ROLL
_pairs_module = kernel_module("pairs", fric=FRIC, roll=ROLL, dmode=DMODE, rec=False)
normal_eta = _pairs_module.normal_eta
pairs = _pairs_module.pair_forces
pairs_rec = kernel_module("pairs", fric=FRIC, roll=ROLL, dmode=DMODE, rec=True).pair_forces
if PAR:
    # the multi-threaded pair loop (relax/_tpl_ppairs.py): the serial loop's results, bit for bit
    _ppairs_module = kernel_module("ppairs", fric=FRIC, roll=ROLL, dmode=DMODE)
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
def kick_drift_par(x, v, w, f, tq, inv_m, inv_I, dt, alpha, gbg, grot, xref, box, box_ref):
    """PAR: the serial kick and drift, grain by grain on numba's threads (the same values).

    Returns the kinetic energy (×2) summed in the threads' order, for the finiteness
    check only (the statistic is :func:`kinetic_serial`'s sum), and, without the servo
    (which moves the grains once more), the next step's :func:`max_displacement2_par`."""
    n = x.shape[0]
    ke = 0.0
    dmax2 = 0.0
    sc0 = box[0] / box_ref[0]
    sc1 = box[1] / box_ref[1]
    sc2 = box[2] / box_ref[2]
    for i in prange(n):
        im = inv_m[i]
        kei = 0.0
        for d in range(3):
            vv = kick(v[i, d], f[i, d], im, dt, alpha, gbg)
            v[i, d] = vv
            x[i, d] += vv * dt
            kei += vv * vv / im
        if ROT:
            iI = inv_I[i]
            for d in range(3):
                ww = kick(w[i, d], tq[i, d], iI, dt, alpha, grot)
                w[i, d] = ww
                kei += ww * ww / iI
        ke += kei
        if not SERVO:
            d0 = x[i, 0] - xref[i, 0] * sc0
            d1 = x[i, 1] - xref[i, 1] * sc1
            d2 = x[i, 2] - xref[i, 2] * sc2
            dmax2 = max(dmax2, d0 * d0 + d1 * d1 + d2 * d2)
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


@njit(**JIT_FAST)
def chunk(x, v, w, f, tq, R, inv_m, inv_I, box, box_ref, xref, periodic,
          start, nbj, nbs, hist, prm, stats, nsteps, record, rec_fn, rec_ft, rec_ov, rec_slide, rec_on,
          stiff, hw, rec_w, nblk=1):
    n = x.shape[0]
    estar = prm[P_ESTAR]
    g8 = prm[P_G8]
    mu = prm[P_MU]
    cdamp = prm[P_DAMP]
    xt = prm[P_XT]
    mur = prm[P_MUR]
    gbg = prm[P_GBG]
    grot = prm[P_GROT]
    alpha = prm[P_ALPHA]
    ptarget = prm[P_PT]
    edot_max = prm[P_EDOT]
    gain = prm[P_GAIN]
    grav_g = prm[P_G]
    frac = prm[P_FRAC]
    dt_max = prm[P_DTMAX]
    skin = prm[P_SKIN]
    weps = prm[P_WEPS]
    dt = prm[P_DT]
    rmax = 0.0
    for i in range(n):
        if R[i] > rmax:
            rmax = R[i]
    sig_max = 2.0 * rmax
    P = 0.0
    edot = 0.0
    sq_inv_m = np.sqrt(inv_m)
    if PAR:
        # PAR: the pair loop's blocks and cross pairs (rebuilt with the list) and its scratch
        nblk = max(1, min(nblk, n))
        blk, cstart, ck, crow, inc_start, inc_c = cross_structure(start, nbj, nblk)
        work = work_arrays(ck.shape[0], nbj.shape[0], nblk)
    dmax2_next = -1.0   # PAR: the rebuild test's maximum, computed in the previous step's last loop
    for s in range(nsteps + 1):
        # ---------------------------------------------- neighbour list
        sc0 = box[0] / box_ref[0]
        sc1 = box[1] / box_ref[1]
        sc2 = box[2] / box_ref[2]
        smin = min(sc0, min(sc1, sc2))
        dmax2 = 0.0
        if PAR:
            dmax2 = dmax2_next if dmax2_next >= 0.0 else max_displacement2_par(x, xref, sc0, sc1, sc2)
        else:
            for i in range(n):
                d0 = x[i, 0] - xref[i, 0] * sc0
                d1 = x[i, 1] - xref[i, 1] * sc1
                d2 = x[i, 2] - xref[i, 2] * sc2
                dd = d0 * d0 + d1 * d1 + d2 * d2
                if dd > dmax2:
                    dmax2 = dd
        if smin * (sig_max + skin) - 2.0 * math.sqrt(dmax2) < sig_max:
            xw = np.empty_like(x)
            cap = nbj.shape[0]
            st2 = np.empty(n + 1, np.int64)
            j2 = np.empty(cap, np.int64)
            s2 = np.empty((cap, 3), np.int32)
            if PAR:
                wrap_into_par(x, box, periodic, xw)
                need = build_half_list_par(xw, R, box, periodic, skin, st2, j2, s2)
            else:
                wrap_into(x, box, periodic, xw)
                need = build_half_list(xw, R, box, periodic, skin, st2, j2, s2)
            if need > cap:
                stats[S_NEED] = need
                prm[P_DT] = dt
                return OVERFLOW
            if FRIC:
                h2 = np.empty((cap, 3))
                if PAR:
                    remap_history_par(start, nbj, hist, st2, j2, h2)
                else:
                    remap_history(start, nbj, hist, st2, j2, h2)
                hist[:need] = h2[:need]
            start[:] = st2
            nbj[:need] = j2[:need]
            nbs[:need] = s2[:need]
            x[:] = xw
            xref[:] = xw
            box_ref[:] = box
            stats[S_NBUILD] += 1
            if PAR:
                blk, cstart, ck, crow, inc_start, inc_c = cross_structure(start, nbj, nblk)
                work = work_arrays(ck.shape[0], nbj.shape[0], nblk)
        # ---------------------------------------------------- forces
        hdt = prm[P_PENDING]
        prm[P_PENDING] = 0.0
        rec = record and s == nsteps
        # flat views for the pair loop (see relax._kernels_pairs)
        flat = (x.reshape(-1), v.reshape(-1), w.reshape(-1), f.reshape(-1), tq.reshape(-1),
                R, inv_m, sq_inv_m, box, start, nbj, nbs.reshape(-1), hist.reshape(-1), stiff,
                rec_fn.reshape(-1), rec_ft.reshape(-1), rec_ov, rec_slide, rec_on,
                estar, g8, mu, cdamp, xt, mur, weps, hdt)
        if rec:
            vir, sumfn, ncont, maxov, om2 = pairs_rec(*flat)
        elif PAR:
            # the virial and Σ F_n (a serial chain) only where they are used: by the servo, and as
            # statistics after the last evaluation of the chunk (recording uses the serial loop)
            want = SERVO or s == nsteps
            vir, sumfn, ncont, maxov, om2 = ppairs(*flat, blk, cstart, ck, crow, inc_start, inc_c, work, want)
        else:
            vir, sumfn, ncont, maxov, om2 = pairs(*flat)
        nwall = 0
        if GRAV:
            # flat walls z = 0 (side 0, normal +z into the grain) and z = L_z (side 1, −z):
            # Hertz with R* = R_i (a wall of the grains' material), with friction a
            # Mindlin spring on the wall contact (history hw[i, side] in the xy plane),
            # with rolling resistance a torque against the grain's spin in the xy plane
            lz = box[2]
            for i in range(n):
                mi = 1.0 / inv_m[i]
                f[i, 2] -= mi * grav_g
                Ri = R[i]
                z = x[i, 2]
                for side in range(2):
                    if side == 0:
                        delta = Ri - z
                        sgn = 1.0
                    else:
                        delta = z + Ri - lz
                        sgn = -1.0
                    if delta <= 0.0:
                        if FRIC:
                            hw[i, side, 0] = 0.0
                            hw[i, side, 1] = 0.0
                        if rec:
                            rec_w[i, side, 0] = 0.0
                        continue
                    sq = math.sqrt(Ri * delta)
                    kn = 2.0 * estar * sq
                    fn = (2.0 / 3.0) * kn * delta
                    eta = normal_eta(cdamp, mi, kn)
                    if DMODE != 0:
                        fn -= eta * v[i, 2] * sgn
                        if fn < 0.0:
                            fn = 0.0
                    f[i, 2] += sgn * fn
                    kk = kn
                    slide = False
                    ft0 = 0.0
                    ft1 = 0.0
                    if FRIC:
                        kt = g8 * sq
                        kk += 3.5 * kt
                        # velocity of the grain's contact point r_c = −R_i n̂ (n̂ = sgn ẑ):
                        # u = v − R_i ω × n̂, tangential part (x, y)
                        u0 = v[i, 0] - Ri * w[i, 1] * sgn
                        u1 = v[i, 1] + Ri * w[i, 0] * sgn
                        h0 = hw[i, side, 0] + u0 * hdt
                        h1 = hw[i, side, 1] + u1 * hdt
                        etat = xt * eta
                        ft0 = -kt * h0 - etat * u0
                        ft1 = -kt * h1 - etat * u1
                        slide, ft0, ft1, _, h0, h1, _ = coulomb_cap(ft0, ft1, 0.0, h0, h1, 0.0, u0, u1, 0.0,
                                                                    etat, kt, mu * fn)
                        hw[i, side, 0] = h0
                        hw[i, side, 1] = h1
                        f[i, 0] += ft0
                        f[i, 1] += ft1
                        # torque r_c × F_t = −R_i n̂ × F_t
                        tq[i, 0] += Ri * sgn * ft1
                        tq[i, 1] -= Ri * sgn * ft0
                    if ROLL:
                        # rolling resistance against the (non-spinning) wall: the same
                        # constant-torque law as between grains, R* = R_i, normal ±z
                        q0 = w[i, 0]
                        q1 = w[i, 1]
                        qm = math.sqrt(q0 * q0 + q1 * q1)
                        if qm < weps:
                            qm = weps
                        mr = mur * Ri * fn / qm
                        tq[i, 0] -= mr * q0
                        tq[i, 1] -= mr * q1
                    stiff[i] += 2.0 * kk * inv_m[i]
                    nwall += 1
                    if rec:
                        rec_w[i, side, 0] = 1.0
                        rec_w[i, side, 1] = delta
                        rec_w[i, side, 2] = fn
                        rec_w[i, side, 3] = ft0
                        rec_w[i, side, 4] = ft1
                        rec_w[i, side, 5] = 1.0 if slide else 0.0
        V = box[0] * box[1] * box[2]
        P = vir / (3.0 * V)
        if GRAV:
            for i in range(n):
                if stiff[i] > om2:
                    om2 = stiff[i]
        stats[S_P] = P
        stats[S_SUMFN] = sumfn
        stats[S_NC] = ncont
        stats[S_OM2] = om2
        stats[S_MAXOV] = maxov
        stats[S_NWALL] = nwall
        if s == nsteps:
            break
        # ------------------------------------------------- time step
        if om2 > 0.0:
            dt = frac * 2.0 / math.sqrt(om2)
            if dt > dt_max:
                dt = dt_max
        else:
            dt = dt_max
        # --------------------------------------------- kick and drift
        if PAR:
            ke, dmax2_next = kick_drift_par(x, v, w, f, tq, inv_m, inv_I, dt, alpha, gbg, grot, xref, box,
                                            box_ref)
            if s == nsteps - 1 and math.isfinite(ke):
                ke = kinetic_serial(v, w, inv_m, inv_I)   # the statistic: the serial loop's sum
        else:
            ke = 0.0
            for i in range(n):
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
        if not math.isfinite(ke):
            prm[P_DT] = dt
            return NONFINITE
        stats[S_KE] = 0.5 * ke
        if SERVO:
            err = gain * (P - ptarget) / ptarget
            if err > 1.0:
                err = 1.0
            elif err < -1.0:
                err = -1.0
            edot = edot_max * err
            sc = 1.0 + edot * dt
            if PAR:
                dmax2_next = scale_par(x, sc, xref, box, box_ref)
            else:
                for i in range(n):
                    x[i, 0] *= sc
                    x[i, 1] *= sc
                    x[i, 2] *= sc
            box[0] *= sc
            box[1] *= sc
            box[2] *= sc
            stats[S_EDOT] = edot
        prm[P_PENDING] = dt
        prm[P_TIME] += dt
        stats[S_STEPS] += 1
    prm[P_DT] = dt
    return OK
