"""FIRE velocity mixing (the ``fire`` effect), inlined into the step kernel (relax/_tpl_step.py).

Only step kernels generated with FIRE call it; an absent effect has no code there.
"""

import math

from numba import njit

from hardpack._numba import JIT_FAST
from relax._kernels_step import P_FIRE_A, P_FIRE_A0, P_FIRE_FA, P_FIRE_NMIN, P_FIRE_NPOS, S_FIRE_RESETS


@njit(inline="always", **JIT_FAST)
def fire_mix(v, w, f, tq, prm, stats, rot):
    """FIRE: mix the velocities toward the forces before a kick (Bitzek et al., PRL 97, 170201, 2006).

    With the power P = Σ F·v + Σ M·ω of the forces just evaluated: if P > 0,
    v ← (1 − a) v + a |v| F/|F| (and the same for ω with the torques, norms over all
    grains), and after more than ``n_min`` such steps in a row a ← a f_a; if P ≤ 0 the
    grains stop (v = ω = 0) and a returns to a_start.  The time step stays the
    kernel's (no FIRE time-step growth: it is already at a fraction of the stability
    bound).  A relaxation device, not dynamics: it sends the kinetic energy down the
    force field and takes it away when the motion turns uphill.  State a and the
    count of steps with P > 0 are ``prm[P_FIRE_A]``, ``prm[P_FIRE_NPOS]`` (so a
    checkpoint carries them); ``stats[S_FIRE_RESETS]`` counts the stops.  Serial
    sums in grain order, with PAR too (the same bits for any thread count).
    """
    n = v.shape[0]
    pw = 0.0
    vv = 0.0
    ff = 0.0
    ww = 0.0
    tt = 0.0
    for i in range(n):
        for d in range(3):
            pw += f[i, d] * v[i, d]
            vv += v[i, d] * v[i, d]
            ff += f[i, d] * f[i, d]
        if rot:
            for d in range(3):
                pw += tq[i, d] * w[i, d]
                ww += w[i, d] * w[i, d]
                tt += tq[i, d] * tq[i, d]
    a = prm[P_FIRE_A]
    if pw > 0.0:
        keep = 1.0 - a
        if ff > 0.0:
            cv = a * math.sqrt(vv / ff)
            for i in range(n):
                for d in range(3):
                    v[i, d] = keep * v[i, d] + cv * f[i, d]
        if rot and tt > 0.0:
            cw = a * math.sqrt(ww / tt)
            for i in range(n):
                for d in range(3):
                    w[i, d] = keep * w[i, d] + cw * tq[i, d]
        prm[P_FIRE_NPOS] += 1.0
        if prm[P_FIRE_NPOS] > prm[P_FIRE_NMIN]:
            prm[P_FIRE_A] = a * prm[P_FIRE_FA]
    else:
        for i in range(n):
            for d in range(3):
                v[i, d] = 0.0
        if rot:
            for i in range(n):
                for d in range(3):
                    w[i, d] = 0.0
        prm[P_FIRE_A] = prm[P_FIRE_A0]
        prm[P_FIRE_NPOS] = 0.0
        stats[S_FIRE_RESETS] += 1.0
