"""The relaxer's time-step kernel, compiled once per effect set.

:func:`make_chunk` returns an ``@njit`` function specialised by compile-time
constants (FRIC, ROLL, ...).  Its source is the template ``relax/_tpl_step.py``;
:mod:`relax._kernels_codegen` writes one module per effect set from it, whose
flags are module globals.  numba freezes globals as constants and removes the
dead branches, so a frictionless kernel contains no tangential-history or
rotation code at all, and because each specialisation lives in a real file,
numba caches it: every effect set is compiled once per machine (and numba
version) and then loaded from the cache by every later process.

Integrator: leapfrog (symplectic Euler with forces at integer steps,
velocities at half steps), time step adapted every step to a fraction of the
Gershgorin bound on the stiffest grain's frequency:
ω_i² ≤ Σ_c k_c (1/m_i + 1/√(m_i m_j)), k_c = k_n (+ 3.5 k_t with friction,
3.5 = 1 + m R²/I for solid spheres).  dt = fraction · 2/max_i ω_i, capped by
``dt_max``.  ``fraction = 1`` is the stability limit of the linearised,
undamped network.

Parameter vector ``prm`` (float64) and statistics ``stats`` (float64) use the
index constants below.
"""

from __future__ import annotations

# prm indices
P_ESTAR, P_G8, P_MU, P_DAMP, P_XT, P_MUR, P_GBG, P_GROT, P_ALPHA, P_PT, P_EDOT, P_GAIN, P_G, \
    P_FRAC, P_DTMAX, P_SKIN, P_DT, P_TIME, P_PENDING, P_WEPS = range(20)
N_PRM = 20
# stats indices
S_P, S_SUMFN, S_NC, S_OM2, S_NBUILD, S_MAXOV, S_EDOT, S_KE, S_STEPS, S_NEED, S_NWALL = range(11)
N_STATS = 11

OK, OVERFLOW, NONFINITE = 0, 1, 2


def make_chunk(fric: bool, roll: bool, dmode: int, bg: bool, local: bool, servo: bool, grav: bool,
               par: bool = False):
    """The chunk kernel for one effect set (generated, imported and cached on first use).

    Parameters
    ----------
    fric, roll, bg, local, servo, grav : bool
        Friction (Mindlin + Coulomb), rolling resistance, background damping,
        Cundall local damping, pressure servo, gravity with z walls.
    dmode : int
        Normal damping: 0 none, 1 viscous (η = γ m*), 2 restitution / 3 tsuji
        (η = c √(m* k_n), c in ``prm[P_DAMP]``).
    par : bool
        The multi-threaded kernel (numba ``prange``; threads as set by
        ``numba.set_num_threads``): the same results bit for bit as the serial one,
        for any number of threads (docs/relax.md, "Threads").  Its ``chunk`` takes
        one more argument, ``nblk``, the number of blocks (threads) of the pair loop.

    Returns
    -------
    callable
        ``chunk(x, v, w, f, tq, R, inv_m, inv_I, box, box_ref, xref, periodic,
        start, nbj, nbs, hist, prm, stats, nsteps, record, rec_fn, rec_ft,
        rec_ov, rec_slide, rec_on, stiff, hw, rec_w) -> int`` (status ``OK``,
        ``OVERFLOW`` or ``NONFINITE``).  See :func:`relax.run` for the arrays.
    """
    from ._kernels_codegen import kernel_module

    return kernel_module("step", fric=fric, roll=roll, dmode=dmode, bg=bg, local=local, servo=servo,
                         grav=grav, par=par).chunk
