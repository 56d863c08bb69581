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

Arguments.  The kernel's arrays travel in four named tuples, :class:`Grains`,
:class:`Motion`, :class:`NeighbourList` and :class:`Records` (numba types a
named tuple by its fields, so a tuple costs nothing in the compiled code and
the cache keys on the field types).  The parameter vector ``prm`` (float64)
and the statistics ``stats`` (float64) stay flat vectors indexed by the
constants below, because the kernel writes some of them and a checkpoint
stores them as they are; code outside the kernels reads them through
:class:`relax.engine.Engine`'s properties.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# prm indices
(
    P_ESTAR,
    P_G8,
    P_MU,
    P_DAMP,
    P_XT,
    P_MUR,
    P_GBG,
    P_GROT,
    P_ALPHA,
    P_PT,
    P_EDOT,
    P_GAIN,
    P_G,
    P_FRAC,
    P_DTMAX,
    P_SKIN,
    P_DT,
    P_TIME,
    P_PENDING,
    P_WEPS,
    P_FIRE_A0,
    P_FIRE_FA,
    P_FIRE_NMIN,
    P_FIRE_A,
    P_FIRE_NPOS,
    P_ETAR,
) = range(26)
N_PRM = 26
#: the prm length of the checkpoints written before P_ETAR (:meth:`relax.engine.Engine.load_state`)
N_PRM_BEFORE_ETAR = 25
# stats indices
S_P, S_SUMFN, S_NC, S_OM2, S_NBUILD, S_MAXOV, S_EDOT, S_KE, S_STEPS, S_NEED, S_NWALL, S_FIRE_RESETS = range(12)
N_STATS = 12

OK, OVERFLOW, NONFINITE = 0, 1, 2


class Grains(NamedTuple):
    """Per-grain constants (internal order; reduced units, :mod:`relax.units`)."""

    R: np.ndarray  #: (N,) radii (ℓ)
    inv_m: np.ndarray  #: (N,) 1/m (1/(ρℓ³))
    sq_inv_m: np.ndarray  #: (N,) √(1/m), for the Gershgorin row sums
    inv_I: np.ndarray  #: (N,) 1/I, or (0,) when grains do not rotate


class Motion(NamedTuple):
    """The integrated state and the last force evaluation (the step kernel writes every field)."""

    x: np.ndarray  #: (N, 3) positions (ℓ), unwrapped between list builds
    v: np.ndarray  #: (N, 3) velocities (ℓ/τ), at the half step
    w: np.ndarray  #: (N, 3) or (0, 3) angular velocities (1/τ)
    f: np.ndarray  #: (N, 3) net force (Gℓ²): contacts, walls, gravity
    tq: np.ndarray  #: (N, 3) or (0, 3) torques (Gℓ³)
    stiff: np.ndarray  #: (N,) Gershgorin row sums, a bound on ω_i² (1/τ²); > 0 iff grain i touches something
    hw: np.ndarray  #: (N, 2, 2) or (0, 2, 2) Mindlin displacement of the floor and lid contacts (ℓ); RSPR: (N, 2, 4),
    #: then their rolling angle (rad)
    box: np.ndarray  #: (3,) box lengths (ℓ); the servo strains it


class NeighbourList(NamedTuple):
    """The half list in CSR form (:mod:`relax._kernels_neighbors`) and the state it was built at."""

    start: np.ndarray  #: (N+1,) int64, grain i's entries are start[i]:start[i+1]
    nbj: np.ndarray  #: (M,) int64 neighbour j > i of each entry (M: the capacity)
    nbs: np.ndarray  #: (M, 3) int32 periodic image of j: x_j + nbs·L − x_i is the separation
    hist: np.ndarray  #: (M, 3) or (0, 3) Mindlin displacement per entry (ℓ); (M, 6): then the rolling angle (rad)
    xref: np.ndarray  #: (N, 3) positions at the last build (ℓ), for the rebuild test
    box_ref: np.ndarray  #: (3,) box at the last build (ℓ)
    periodic: np.ndarray  #: (3,) bool, periodic axes (z is walled under gravity)


class Records(NamedTuple):
    """The contact table written by the last force evaluation of a recording chunk (else (0, ·) arrays)."""

    fn: np.ndarray  #: (M, 3) normal force on j from i (Gℓ²)
    ft: np.ndarray  #: (M, 3) tangential force on j from i (Gℓ²)
    ov: np.ndarray  #: (M,) overlap δ (ℓ)
    slide: np.ndarray  #: (M,) bool, |F_t| at the Coulomb cap
    on: np.ndarray  #: (M,) bool, entry in contact
    wall: np.ndarray  #: (N, 2, 6) floor and lid: (in contact, δ, F_n, F_t,x, F_t,y, sliding), or (0, 2, 6);
    #: with rolling (N, 2, 10): then s, a_x, a_y (the rolling torque on the grain is −s (a_x, a_y), Gℓ³), cap flag
    mr: np.ndarray  #: (M, 3) rolling torque on j from i (Gℓ³; on i: minus it), or (0, 3) without rolling
    rfull: np.ndarray  #: (M,) bool, |M_r| = μ_r R* F_n (rolling fully mobilised), or (0,) without rolling


class PairLaw(NamedTuple):
    """Scalars of the contact law (reduced units), assembled by the step kernel before each force evaluation."""

    estar: float  #: E* (G)
    g8: float  #: 8 G* (G): k_t = 8 G* √(R* δ)
    mu: float  #: sliding friction coefficient
    cdamp: float  #: normal damping coefficient c of the law DMODE (see :func:`make_chunk`)
    xt: float  #: tangential damping η_t / η_n
    mur: float  #: rolling friction coefficient μ_r
    weps: float  #: floor of |ω_rel| in the rolling torque's direction (1/τ)
    etar: float  #: RSPR = 2: the rolling dashpot's damping ratio η_r (C_r = η_r · 2 √(I_r k_r))
    rbound: float  #: RSPR = 2: (√(1 + η_r²) + η_r)², the dashpot's factor on the spin's stiffness bound
    hdt: float  #: time step of the tangential increment (τ; 0 at the first evaluation of a chunk)


def make_chunk(
    fric: bool,
    roll: bool,
    rspr: int,
    dmode: int,
    bg: bool,
    local: bool,
    servo: bool,
    grav: bool,
    fire: bool = False,
    par: bool = False,
):
    """The chunk kernel for one effect set (generated, imported and cached on first use).

    Parameters
    ----------
    fric, roll, bg, local, servo, grav : bool
        Friction (Mindlin + Coulomb), rolling resistance, background damping,
        Cundall local damping, pressure servo, gravity with z walls.
    rspr : int
        With ``roll``: 1 the elastic–plastic rolling spring (a rolling angle per list entry,
        ``hist`` of 6 columns) instead of the constant rolling torque; 2 the spring with its
        dashpot (Ai et al. 2011, type C; ``prm[P_ETAR]`` = η_r); 0 neither.
    fire : bool
        FIRE velocity mixing before every kick (Bitzek et al. 2006, at the kernel's own time step;
        ``relax/_tpl_step.py: fire_mix``).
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
        ``chunk(grains, motion, nlist, prm, stats, records, nsteps, record[, nblk]) -> int``
        (status ``OK``, ``OVERFLOW`` or ``NONFINITE``), documented in the template
        ``relax/_tpl_step.py``; the tuples are :class:`Grains`, :class:`Motion`,
        :class:`NeighbourList` and :class:`Records`.
    """
    from ._kernels_codegen import kernel_module

    return kernel_module(
        "step",
        fric=fric,
        roll=roll,
        rspr=rspr,
        dmode=dmode,
        bg=bg,
        local=local,
        servo=servo,
        grav=grav,
        fire=fire,
        par=par,
    ).chunk
