"""The relaxer's pair-contact force loop, compiled once per effect set.

:func:`make_pair_forces` returns an ``@njit`` function specialised, like the
step kernel of :mod:`relax._kernels_step`, by closure constants: friction
(Mindlin spring + Coulomb cap), rolling resistance, the normal damping law, and whether the contact data of this step
are recorded.  The step kernel calls the non-recording version on every step
and the recording one only on the last step of a chunk, so the hot loop holds
no record branch.

Indexing.  The per-grain and per-contact vectors arrive flattened
(``x.reshape(-1)``: grain i's components at ``3i, 3i+1, 3i+2``) and are
indexed with unsigned integers.  Numba wraps negative signed indices, which
keeps every array's length live in a register and adds a select per access;
with a dozen arrays in the loop that spilled the integer registers.  Flat
arrays and ``np.uint64`` indices removed the spills: the frictional step went
+28 % at N = 10⁴ and +33 % at N = 10³ (docs/relax.md, "Speed").  Mixing
``np.uint64`` with Python ints promotes to float in numba, hence the unsigned
constants ``ONE``, ``TWO``, ``THREE``.

Units are the relaxer's reduced units (:mod:`relax.units`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hardpack._numba import JIT_FAST

ONE = np.uint64(1)
TWO = np.uint64(2)
THREE = np.uint64(3)

_CACHE: dict = {}


@njit(inline="always", **JIT_FAST)
def coulomb_cap(ft0, ft1, ft2, h0, h1, h2, vt0, vt1, vt2, etat, kt, cap_t):
    """Coulomb cap of a Mindlin contact: if |F_t| > μF_n (``cap_t``), scale F_t to the cap and
    reset the spring ξ so that F_t = −k_t ξ − η_t v_t holds again (LAMMPS' convention).

    Returns ``(sliding, ft0, ft1, ft2, h0, h1, h2)``; a wall contact passes its two
    in-plane components and zeros for the third.
    """
    ftm2 = ft0 * ft0 + ft1 * ft1 + ft2 * ft2
    if ftm2 > cap_t * cap_t:
        sc = cap_t / math.sqrt(ftm2)
        ft0 *= sc
        ft1 *= sc
        ft2 *= sc
        ik = 1.0 / kt
        return (True, ft0, ft1, ft2, -(ft0 + etat * vt0) * ik, -(ft1 + etat * vt1) * ik,
                -(ft2 + etat * vt2) * ik)
    return False, ft0, ft1, ft2, h0, h1, h2


def make_normal_eta(dmode: int):
    """Normal damping coefficient η(c, m*, k_n) for one damping law.

    Parameters
    ----------
    dmode : int
        0 none, 1 viscous (η = c m*), 2 restitution / 3 tsuji (η = c √(m* k_n),
        Tsuji's form with ``c`` = α(e)·√(2/3)).

    Returns
    -------
    callable
        An inlined ``@njit`` function; the laws not chosen are not compiled.
    """
    DMODE = int(dmode)

    @njit(inline="always", **JIT_FAST)
    def normal_eta(cdamp, m, kn):
        if DMODE == 1:
            return cdamp * m
        if DMODE >= 2:
            return cdamp * math.sqrt(m * kn)
        return 0.0

    return normal_eta


def make_pair_forces(fric: bool, roll: bool, dmode: int, rec: bool):
    """Build (or fetch) the pair-force loop for one effect set.

    Parameters
    ----------
    fric, roll : bool
        Friction (Mindlin + Coulomb, tangential history in ``hist``) and
        rolling resistance.  Without either, rotations are not touched.
    dmode : int
        Normal damping law, see :func:`make_normal_eta`.
    rec : bool
        Write each contact's forces, overlap and sliding flag into the
        ``rec_*`` arrays.

    Returns
    -------
    callable
        ``pair_forces(x, v, w, f, tq, R, inv_m, sq_inv_m, box, start, nbj,
        nbs, hist, stiff, rec_fn, rec_ft, rec_ov, rec_slide, rec_on, estar,
        g8, mu, cdamp, xt, mur, weps, hdt) -> (virial, sum_fn, n_contacts, max_overlap,
        max_omega2)``.  ``x, v, w, f, tq,
        nbs, hist, rec_fn, rec_ft`` are the flattened (·, 3) arrays of
        :func:`relax._kernels_step.make_chunk`; ``f``, ``tq`` and ``stiff``
        are overwritten with the pair forces, torques and Gershgorin row sums
        (ω² bound per grain).  Returned: the virial Σ F_n r, Σ F_n, the number
        of contacts, the largest overlap δ/σ and max_i ω_i².
    """
    key = (bool(fric), bool(roll), int(dmode), bool(rec))
    if key in _CACHE:
        return _CACHE[key]
    FRIC, ROLL, DMODE, REC = key
    ROT = FRIC or ROLL
    normal_eta = make_normal_eta(DMODE)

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

    _CACHE[key] = pair_forces
    return pair_forces
