"""Template of the pair-contact force loop (see relax._kernels_codegen; relax._kernels_pairs documents it).

This module is the source from which :func:`relax._kernels_codegen.kernel_module`
writes one module per combination of the flags below; the flags are module
globals, which numba freezes as compile-time constants, so the code of an
absent effect is removed at compile time.  Imported as it is, it is the
frictionless, undamped, non-recording loop.

``pair_forces`` is documented in :func:`relax._kernels_pairs.make_pair_forces`.
Its named steps: :func:`pair_law`, the contact law of one list entry, which the
multi-threaded loop (``relax/_tpl_ppairs.py``) imports from here, so that both
loops evaluate one law; :func:`wall_law`, the floor and lid of a scene with
gravity, called by the step kernel; and :func:`normal_eta`, the normal damping
coefficient of both.
"""

# ---- effect flags (begin): relax._kernels_codegen replaces this block ----
FRIC = False
ROLL = False
RSPR = 0
DMODE = 0
REC = False
# ---- effect flags (end) ----

import math  # noqa: E402

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from hardpack._numba import JIT_FAST  # noqa: E402
from relax._kernels_pairs import ONE, THREE, TWO, coulomb_cap, rolling_spring_cap  # noqa: E402

ROT = FRIC or ROLL
#: RSPR: rolling stiffness k_r = RSTIFF μ_r² R*² k_n (Ai, Chen, Rotter & Ooi, Powder Technol. 206,
#: 269 (2011), Eq. 11, after Iwashita & Oda 1998), k_n = dF_n/dδ of the Hertz contact
RSTIFF = 2.25


@njit(inline="always", **JIT_FAST)
def normal_eta(cdamp, m, kn):
    """Normal damping coefficient η of the law DMODE: 0 none, 1 viscous η = c m*,
    2 restitution / 3 tsuji η = c √(m* k_n) (``cdamp`` = c, ``m`` = m*, ``kn`` = dF_n/dδ)."""
    if DMODE == 1:
        return cdamp * m
    if DMODE >= 2:
        return cdamp * math.sqrt(m * kn)
    return 0.0


@njit(inline="always", **JIT_FAST)
def grain_row(i3, x, v, w):
    """Grain i's position, velocity and spin (zeros without rotation), hoisted out of its row."""
    wi0 = 0.0
    wi1 = 0.0
    wi2 = 0.0
    if ROT:
        wi0 = w[i3]
        wi1 = w[i3 + ONE]
        wi2 = w[i3 + TWO]
    return x[i3], x[i3 + ONE], x[i3 + TWO], v[i3], v[i3 + ONE], v[i3 + TWO], wi0, wi1, wi2


@njit(inline="always", **JIT_FAST)
def pair_gap(k3, j3, xi0, xi1, xi2, x, nbs, box):
    """Separation x_j + shift·L − x_i of the list entry at k3 = 3k (j3 = 3j) and its square."""
    dx0 = x[j3] + nbs[k3] * box[0] - xi0
    dx1 = x[j3 + ONE] + nbs[k3 + ONE] * box[1] - xi1
    dx2 = x[j3 + TWO] + nbs[k3 + TWO] * box[2] - xi2
    return dx0, dx1, dx2, dx0 * dx0 + dx1 * dx1 + dx2 * dx2


@njit(inline="always", **JIT_FAST)
def forget_history(k3, hist):
    """FRIC: a pair apart loses its tangential spring (written only if it had one); RSPR: and its
    rolling spring (an entry's history is ``hist[6k:6k+6]`` then, ``hist[3k:3k+3]`` otherwise)."""
    if FRIC:
        kh = k3 + k3 if RSPR else k3
        if hist[kh] != 0.0 or hist[kh + ONE] != 0.0 or hist[kh + TWO] != 0.0:
            hist[kh] = 0.0
            hist[kh + ONE] = 0.0
            hist[kh + TWO] = 0.0
        if RSPR:
            kr = kh + THREE
            if hist[kr] != 0.0 or hist[kr + ONE] != 0.0 or hist[kr + TWO] != 0.0:
                hist[kr] = 0.0
                hist[kr + ONE] = 0.0
                hist[kr + TWO] = 0.0


@njit(inline="always", **JIT_FAST)
def advanced_history(hist, kh, n0, n1, n2, u0, u1, u2, hdt):
    """A contact's history vector ``hist[kh:kh+3]`` (Mindlin ξ, rolling angle θ_r) one step on:
    carried into the tangent plane of the current normal n, its length kept (the projection
    ξ_p = ξ − (ξ·n) n scaled by |ξ|/|ξ_p| = (1 − h_n²/|ξ|²)^(−1/2) ≈ 1 + h_n²/(2|ξ|²), to
    O(h_n⁴)), plus its rate ``u`` (tangential) times ``hdt``.  Returned, not written back."""
    h0 = hist[kh]
    h1 = hist[kh + ONE]
    h2 = hist[kh + TWO]
    hm2 = h0 * h0 + h1 * h1 + h2 * h2
    if hm2 > 0.0:
        hn = h0 * n0 + h1 * n1 + h2 * n2
        sc = 1.0 + 0.5 * hn * hn / hm2
        h0 = (h0 - hn * n0) * sc
        h1 = (h1 - hn * n1) * sc
        h2 = (h2 - hn * n2) * sc
    return h0 + u0 * hdt, h1 + u1 * hdt, h2 + u2 * hdt


@njit(inline="always", **JIT_FAST)
def pair_law(k3, j3, dx0, dx1, dx2, r2, Ri, Rj, sig, vi0, vi1, vi2, wi0, wi1, wi2, mi_inv, mj_inv, v, w, hist, law):
    """The contact law of a list entry (i, j) in contact (r² < σ²): Hertz normal force, normal
    damping, Mindlin spring with Coulomb cap (FRIC), rolling resistance (ROLL).  Inlined into
    both pair loops, after their :func:`pair_gap` test (straight-line code, no early return:
    the loop keeps the control flow and the registers of a hand-inlined law).

    Parameters
    ----------
    k3, j3 : np.uint64
        3k and 3j: the entry's history ``hist[k3:k3+3]`` (RSPR: ``hist[2 k3:2 k3+6]``, the
        tangential then the rolling spring), grain j's components.
    dx0, dx1, dx2, r2 : float
        The separation from :func:`pair_gap`.
    Ri, Rj, sig : float
        Radii and σ = R_i + R_j.
    vi0, vi1, vi2, wi0, wi1, wi2, mi_inv, mj_inv : float
        Grain i's velocity, spin (0 without rotation) and 1/m (hoisted out of the row), 1/m_j.
    v, w, hist : ndarray
        Flat arrays of the pair loop (one by one: an array written through a tuple inside a
        parallel loop was not written back).
    law : relax._kernels_step.PairLaw

    Returns
    -------
    tuple
        ``(fi0, fi1, fi2, t0, t1, t2, m0, m1, m2, kk, fn, r, ov, ft0, ft1, ft2, n0, n1, n2, delta,
        slide, rfull)``: the force on i; n × F_t (the friction torque per unit radius, on i and on j);
        the rolling torque on j (on i: minus it); the stiffness k_c of the Gershgorin bound;
        F_n; the centre distance; δ/σ; and, for the recording loop, F_t on i, the unit normal
        (from i to j), δ, the Coulomb flag and the rolling flag (|M_r| = μ_r R* F_n).  Writes the
        entry's tangential history (and, with RSPR, its rolling history).

    Notes
    -----
    ROLL without RSPR: the constant torque |M_r| = μ_r R* F_n against the relative spin
    ω_i − ω_j (tangential part), floored at ``weps``.  With RSPR: the elastic–plastic
    rolling spring (Ai et al. 2011, model type C): the rolling
    angle θ_r += (ω_i − ω_j)_t dt, carried in the tangent plane like the Mindlin
    displacement; the torque on j is k_r θ_r, with k_r = RSTIFF μ_r² R*² k_n, and
    |k_r θ_r| ≤ μ_r R* F_n (θ_r is cut back to the cap when it exceeds it).  Unlike the
    constant torque it can hold a static rolling moment.  RSPR = 2 adds type C's dashpot
    C_r (ω_i − ω_j)_t on j while the spring is below its cap (none at the cap, Ai et al.'s
    f = 0), with C_r = η_r · 2 √(I_r k_r), I_r = [1/(I_i + m_i R_i²) + 1/(I_j + m_j R_j²)]⁻¹;
    the spin's share of the Gershgorin bound is then multiplied by (√(1 + η_r²) + η_r)², the
    leapfrog limit ω dt < 2 (√(1 + η_r²) − η_r) of a damped oscillator.
    """
    estar, g8, mu, cdamp, xt, mur, weps, etar, rbound, hdt = law
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    m0 = 0.0
    m1 = 0.0
    m2 = 0.0
    ft0 = 0.0
    ft1 = 0.0
    ft2 = 0.0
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
    rfull = False
    kh = k3 + k3 if RSPR else k3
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
        h0, h1, h2 = advanced_history(hist, kh, n0, n1, n2, vt0, vt1, vt2, hdt)
        etat = xt * eta
        ft0 = -kt * h0 - etat * vt0
        ft1 = -kt * h1 - etat * vt1
        ft2 = -kt * h2 - etat * vt2
        slide, ft0, ft1, ft2, h0, h1, h2 = coulomb_cap(ft0, ft1, ft2, h0, h1, h2, vt0, vt1, vt2, etat, kt, mu * fn)
        hist[kh] = h0
        hist[kh + ONE] = h1
        hist[kh + TWO] = h2
        fi0 += ft0
        fi1 += ft1
        fi2 += ft2
        # n x ft: the torque R_i n x ft on i and R_j n x ft on j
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
        if RSPR:
            kr3 = kh + THREE
            r0, r1, r2_ = advanced_history(hist, kr3, n0, n1, n2, q0, q1, q2, hdt)
            krs = RSTIFF * mur * mur * rstar * rstar * kn
            if RSPR == 2:  # the dashpot widens the bound: ω dt < 2 (√(1 + η_r²) − η_r) (leapfrog)
                kk += 2.5 * RSTIFF * mur * mur * kn * rbound
            else:
                kk += 2.5 * RSTIFF * mur * mur * kn  # k_r/I_i ≤ 2.5 k_r/(m_i R*²): the spin's share of the bound
            m0 = krs * r0
            m1 = krs * r1
            m2 = krs * r2_
            # fully mobilised: the torque at the cap, the angle cut back with it
            rfull, m0, m1, m2, r0, r1, r2_ = rolling_spring_cap(m0, m1, m2, r0, r1, r2_, mur * rstar * fn)
            hist[kr3] = r0
            hist[kr3 + ONE] = r1
            hist[kr3 + TWO] = r2_
            if RSPR == 2 and not rfull:
                # the dashpot, C_r (ω_i − ω_j)_t on j, while the spring is elastic (Ai et al.'s f = 0):
                # C_r = η_r 2 √(I_r k_r), 1/I_r = 1/(I_i + m_i R_i²) + 1/(I_j + m_j R_j²), I = 0.4 m R²
                ir = 1.4 / (mi_inv / (Ri * Ri) + mj_inv / (Rj * Rj))
                cr = 2.0 * etar * math.sqrt(ir * krs)
                m0 += cr * q0
                m1 += cr * q1
                m2 += cr * q2
        else:
            qm = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
            rfull = qm >= weps  # the torque at its full size μ_r R* F_n (below weps it is scaled down)
            if qm < weps:
                qm = weps
            mr = mur * rstar * fn / qm
            m0 = mr * q0
            m1 = mr * q1
            m2 = mr * q2
    return fi0, fi1, fi2, t0, t1, t2, m0, m1, m2, kk, fn, r, ov, ft0, ft1, ft2, n0, n1, n2, delta, slide, rfull


@njit(**JIT_FAST)
def pair_forces(m, g, nl, law, rec):
    """Contact forces of the half list (a hot kernel; the law is :func:`pair_law`, inlined).

    Parameters
    ----------
    m : relax._kernels_step.Motion
        With ``x, v, w, f, tq`` flattened (``x.reshape(-1)``: grain i at 3i, 3i+1, 3i+2);
        ``f``, ``tq`` (if grains rotate) and ``stiff`` are overwritten with the pair
        forces, torques and Gershgorin row sums.
    g : relax._kernels_step.Grains
    nl : relax._kernels_step.NeighbourList
        With ``nbs`` and ``hist`` flattened; ``hist`` is updated.
    law : relax._kernels_step.PairLaw
    rec : relax._kernels_step.Records
        With ``fn``, ``ft`` flattened; written if REC, else not touched.

    Returns
    -------
    tuple
        ``(virial, sum_fn, n_contacts, max_overlap, max_omega2)``: Σ F_n r, Σ F_n, the
        number of contacts, the largest δ/σ and max_i ω_i² (the row sums' maximum).
    """
    x, v, w, f, tq, stiff, _, box = m
    R, inv_m, sq_inv_m, _ = g
    start, nbj, nbs, hist, _, _, _ = nl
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
        xi0, xi1, xi2, vi0, vi1, vi2, wi0, wi1, wi2 = grain_row(i3, x, v, w)
        Ri = R[i]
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
            dx0, dx1, dx2, r2 = pair_gap(k3, j3, xi0, xi1, xi2, x, nbs, box)
            Rj = R[j]
            sig = Ri + Rj
            if r2 >= sig * sig:
                forget_history(k3, hist)
                if REC:
                    rec.on[k] = False
                continue
            mj_inv = inv_m[j]
            law_out = pair_law(
                k3, j3, dx0, dx1, dx2, r2, Ri, Rj, sig, vi0, vi1, vi2, wi0, wi1, wi2, mi_inv, mj_inv, v, w, hist, law
            )
            (fi0, fi1, fi2, t0, t1, t2, m0, m1, m2, kk, fn, r, ov) = law_out[:13]
            (ft0, ft1, ft2, n0, n1, n2, delta, slide, rfull) = law_out[13:]
            if ov > maxov:
                maxov = ov
            if FRIC:
                ta0 += Ri * t0
                ta1 += Ri * t1
                ta2 += Ri * t2
                tq[j3] += Rj * t0
                tq[j3 + ONE] += Rj * t1
                tq[j3 + TWO] += Rj * t2
            if ROLL:
                ta0 -= m0
                ta1 -= m1
                ta2 -= m2
                tq[j3] += m0
                tq[j3 + ONE] += m1
                tq[j3 + TWO] += m2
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
                rec.on[k] = True
                rec.fn[k3] = fn * n0
                rec.fn[k3 + ONE] = fn * n1
                rec.fn[k3 + TWO] = fn * n2
                rec.ov[k] = delta
                rec.slide[k] = slide
                if FRIC:
                    rec.ft[k3] = -ft0
                    rec.ft[k3 + ONE] = -ft1
                    rec.ft[k3 + TWO] = -ft2
                if ROLL:
                    rec.mr[k3] = m0
                    rec.mr[k3 + ONE] = m1
                    rec.mr[k3 + TWO] = m2
                    rec.rfull[k] = rfull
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


@njit(inline="always", **JIT_FAST)
def wall_law(g, m, law, grav_g, rec_w, rec):
    """The step kernel's wall law (with GRAV): gravity and the flat walls z = 0 (side 0, normal +z
    into the grain) and z = L_z (side 1, −z).

    Hertz with R* = R_i (a wall of the grains' material); with friction a Mindlin spring
    on the wall contact (history ``m.hw[i, side, :2]`` in the xy plane); with rolling
    resistance a torque against the grain's spin in the xy plane (RSPR: the rolling spring,
    its angle in ``m.hw[i, side, 2:]``; RSPR = 2: and its dashpot).  Adds to the pair
    loop's ``f``, ``tq`` and ``stiff``; with ``rec`` writes ``rec_w`` (ROLL: columns 6–9, s, a_x,
    a_y with the rolling torque on the grain −s (a_x, a_y), and the flag |M_r| = μ_r R F_n).  Returns the
    number of wall contacts.
    """
    x, v, w, f, tq, stiff, hw, box = m
    R = g.R
    inv_m = g.inv_m
    estar, g8, mu, cdamp, xt, mur, weps, etar, rbound, hdt = law
    nwall = 0
    lz = box[2]
    for i in range(x.shape[0]):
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
                if RSPR:
                    hw[i, side, 2] = 0.0
                    hw[i, side, 3] = 0.0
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
                slide, ft0, ft1, _, h0, h1, _ = coulomb_cap(ft0, ft1, 0.0, h0, h1, 0.0, u0, u1, 0.0, etat, kt, mu * fn)
                hw[i, side, 0] = h0
                hw[i, side, 1] = h1
                f[i, 0] += ft0
                f[i, 1] += ft1
                # torque r_c × F_t = −R_i n̂ × F_t
                tq[i, 0] += Ri * sgn * ft1
                tq[i, 1] -= Ri * sgn * ft0
            if ROLL:
                # rolling resistance against the (non-spinning) wall: the law between grains with
                # R* = R_i and the normal ±z, so the relative spin's tangential part is (ω_x, ω_y)
                q0 = w[i, 0]
                q1 = w[i, 1]
                if RSPR:
                    # the rolling spring: θ_r += ω_t dt, torque −k_r θ_r on the grain, |k_r θ_r| ≤ μ_r R F_n
                    r0 = hw[i, side, 2] + q0 * hdt
                    r1 = hw[i, side, 3] + q1 * hdt
                    krs = RSTIFF * mur * mur * Ri * Ri * kn
                    if RSPR == 2:
                        kk += 2.5 * RSTIFF * mur * mur * kn * rbound
                    else:
                        kk += 2.5 * RSTIFF * mur * mur * kn  # k_r/I_i ≤ 2.5 k_r/(m_i R_i²)
                    full, m0, m1, _, r0, r1, _ = rolling_spring_cap(krs * r0, krs * r1, 0.0, r0, r1, 0.0, mur * Ri * fn)
                    hw[i, side, 2] = r0
                    hw[i, side, 3] = r1
                    if RSPR == 2 and not full:
                        # the dashpot against the wall (of infinite mass): I_r = I_i + m_i R_i² = 1.4 m_i R_i²
                        cr = 2.0 * etar * math.sqrt(1.4 * mi * Ri * Ri * krs)
                        m0 += cr * q0
                        m1 += cr * q1
                    tq[i, 0] -= m0
                    tq[i, 1] -= m1
                    if rec:
                        rec_w[i, side, 6] = 1.0
                        rec_w[i, side, 7] = m0
                        rec_w[i, side, 8] = m1
                        rec_w[i, side, 9] = 1.0 if full else 0.0
                else:
                    qm = math.sqrt(q0 * q0 + q1 * q1)
                    full = qm >= weps
                    if qm < weps:
                        qm = weps
                    mr = mur * Ri * fn / qm
                    tq[i, 0] -= mr * q0
                    tq[i, 1] -= mr * q1
                    if rec:
                        # the factors, not the products: a second use of mr * q would keep the
                        # compiler from fusing it into the torque update (and change the bits)
                        rec_w[i, side, 6] = mr
                        rec_w[i, side, 7] = q0
                        rec_w[i, side, 8] = q1
                        rec_w[i, side, 9] = 1.0 if full else 0.0
            stiff[i] += 2.0 * kk * inv_m[i]
            nwall += 1
            if rec:
                rec_w[i, side, 0] = 1.0
                rec_w[i, side, 1] = delta
                rec_w[i, side, 2] = fn
                rec_w[i, side, 3] = ft0
                rec_w[i, side, 4] = ft1
                rec_w[i, side, 5] = 1.0 if slide else 0.0
    return nwall
