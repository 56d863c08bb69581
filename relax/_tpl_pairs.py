"""Template of the pair-contact force loop (see relax._kernels_codegen; relax._kernels_pairs documents it).

This module is the source from which :func:`relax._kernels_codegen.kernel_module`
writes one module per combination of the flags below; the flags are module
globals, which numba freezes as compile-time constants, so the code of an
absent effect is removed at compile time.  Imported as it is, it is the
frictionless, undamped, non-recording loop.

``pair_forces`` is documented in :func:`relax._kernels_pairs.make_pair_forces`;
``normal_eta`` is the normal damping coefficient η(c, m*, k_n) of the law
``DMODE`` (0 none, 1 viscous η = c m*, 2 restitution / 3 tsuji η = c √(m* k_n)).
"""

# ---- effect flags (begin): relax._kernels_codegen replaces this block ----
FRIC = False
ROLL = False
DMODE = 0
REC = False
# ---- effect flags (end) ----

import math  # noqa: E402

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from hardpack._numba import JIT_FAST  # noqa: E402
from relax._kernels_pairs import ONE, THREE, TWO, coulomb_cap  # noqa: E402

ROT = FRIC or ROLL


@njit(inline="always", **JIT_FAST)
def normal_eta(cdamp, m, kn):
    if DMODE == 1:
        return cdamp * m
    if DMODE >= 2:
        return cdamp * math.sqrt(m * kn)
    return 0.0


@njit(**JIT_FAST)
def pair_forces(x, v, w, f, tq, R, inv_m, sq_inv_m, box, start, nbj, nbs, hist, stiff,
                rec_fn, rec_ft, rec_ov, rec_slide, rec_on, estar, g8, mu, cdamp, xt, mur, weps,
                hdt):
    n = R.shape[0]
    f[:] = 0.0
    if ROT:
        tq[:] = 0.0
    stiff[:] = 0.0
    vir = 0.0
    sumfn = 0.0
    ncont = 0
    maxov = 0.0
    om2 = 0.0
    for ii in range(n):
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
        # accumulators for grain i (written once per i)
        fa0 = 0.0
        fa1 = 0.0
        fa2 = 0.0
        ta0 = 0.0
        ta1 = 0.0
        ta2 = 0.0
        sa = 0.0
        for k in range(start[i], start[ii + 1]):
            j = np.uint64(nbj[k])
            j3 = THREE * j
            k3 = THREE * np.uint64(k)
            dx0 = x[j3] + nbs[k3] * box[0] - xi0
            dx1 = x[j3 + ONE] + nbs[k3 + ONE] * box[1] - xi1
            dx2 = x[j3 + TWO] + nbs[k3 + TWO] * box[2] - xi2
            r2 = dx0 * dx0 + dx1 * dx1 + dx2 * dx2
            Rj = R[j]
            sig = Ri + Rj
            if r2 >= sig * sig:
                if FRIC:
                    if hist[k3] != 0.0 or hist[k3 + ONE] != 0.0 or hist[k3 + TWO] != 0.0:
                        hist[k3] = 0.0
                        hist[k3 + ONE] = 0.0
                        hist[k3 + TWO] = 0.0
                if REC:
                    rec_on[k] = False
                continue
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
            if ov > maxov:
                maxov = ov
            mj_inv = inv_m[j]
            mstar = 1.0 / (mi_inv + mj_inv)
            # relative velocity v_i - v_j (+ rotation), normal part
            u0 = vi0 - v[j3]
            u1 = vi1 - v[j3 + ONE]
            u2 = vi2 - v[j3 + TWO]
            eta = normal_eta(cdamp, mstar, kn)
            if DMODE != 0:
                vn_approach = u0 * n0 + u1 * n1 + u2 * n2
                fn = fn + eta * vn_approach
                if fn < 0.0:
                    fn = 0.0
            # normal force on i: -fn n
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
                # u += a x n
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
                    # project into the tangent plane and restore the length:
                    # |ξ|²/|ξ_p|² = hm2/(hm2 - hn²), sqrt ≈ 1 + hn²/(2 hm2) to O(hn⁴)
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
                # torques: R_i n x ft on i, R_j n x ft on j
                t0 = n1 * ft2 - n2 * ft1
                t1 = n2 * ft0 - n0 * ft2
                t2 = n0 * ft1 - n1 * ft0
                ta0 += Ri * t0
                ta1 += Ri * t1
                ta2 += Ri * t2
                tq[j3] += Rj * t0
                tq[j3 + ONE] += Rj * t1
                tq[j3 + TWO] += Rj * t2
                if REC:
                    rec_ft[k3] = -ft0
                    rec_ft[k3 + ONE] = -ft1
                    rec_ft[k3 + TWO] = -ft2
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
                ta0 -= mr * q0
                ta1 -= mr * q1
                ta2 -= mr * q2
                tq[j3] += mr * q0
                tq[j3 + ONE] += mr * q1
                tq[j3 + TWO] += mr * q2
            fa0 += fi0
            fa1 += fi1
            fa2 += fi2
            f[j3] -= fi0
            f[j3 + ONE] -= fi1
            f[j3 + TWO] -= fi2
            sqm = sqi * sq_inv_m[j]
            sa += kk * (mi_inv + sqm)
            stiff[j] += kk * (mj_inv + sqm)
            vir += fn * r
            sumfn += fn
            ncont += 1
            if REC:
                rec_on[k] = True
                rec_fn[k3] = fn * n0
                rec_fn[k3 + ONE] = fn * n1
                rec_fn[k3 + TWO] = fn * n2
                rec_ov[k] = delta
                rec_slide[k] = slide
        f[i3] += fa0
        f[i3 + ONE] += fa1
        f[i3 + TWO] += fa2
        # half list: rows > i only touch j > i, so stiff[i] is final here
        si = stiff[i] + sa
        stiff[i] = si
        if si > om2:
            om2 = si
        if ROT:
            tq[i3] += ta0
            tq[i3 + ONE] += ta1
            tq[i3 + TWO] += ta2

    return vir, sumfn, ncont, maxov, om2
