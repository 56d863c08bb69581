"""Lubachevsky–Stillinger jamming of hard spheres (event-driven MD with growing spheres).

Algorithm (Lubachevsky & Stillinger, J. Stat. Phys. 60, 561 (1990); Skoge,
Donev, Stillinger & Torquato, Phys. Rev. E 74, 041127 (2006)): spheres of unit
mass move ballistically in a periodic orthorhombic box while every diameter
grows as ``d_i(t) = a_i σ(t)``, ``dσ/dt = γ σ`` (γ = ``growth_rate``, per unit
time, with time in units of σ sqrt(m/kT)).  Collisions are found exactly
(quadratic with a growing contact distance, :mod:`hardpack._ls_collide`); at
a collision the normal relative velocity is reflected in the frame of the
growing surfaces, ``u_n' = 2 g − u_n`` with ``g = dS/dt``, so the pair
separates faster than it grows.  The growth heats the system; velocities are
rescaled to kT = 1 between windows of ~20 N collisions.  The reduced pressure
of each window is the collision virial

    p = PV/(NkT) = 1 + Σ_c r_ij·J_ij / (3 N kT Δt)

and the run stops when p reaches ``stop_pressure`` (jamming), when φ reaches
``target_phi``, or on a collision or wall-time budget.

The driver has one shape (jax-md/HOOMD style)::

    state = init(n=1000, seed=1)                  # an LSState (see hardpack._ls_state)
    run(state, growth_rate=0.02, stop_pressure=1e12)
    packing = to_packing(state)

and :func:`generate` does all three, with checkpointing.

The pieces live in private modules, re-exported here under their old names:
:mod:`hardpack._ls_params` (defaults, limits, the growth-rate check; the other
number checks are :func:`hardpack.validate.check_positive`),
:mod:`hardpack._ls_init` (:func:`init`, :func:`max_overlap`),
:mod:`hardpack._ls_run` (:func:`run`: window planning, the kernel call, commits, stops),
:mod:`hardpack._ls_state` (:class:`LSState`, checkpoints), and the numba event
kernel :mod:`hardpack._ls_kernel` with its steps (:mod:`hardpack._ls_steps`) and work
arrays (:mod:`hardpack._ls_table`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._ls_init import _images_pairs, _make_diameters, _min_relative_gap, init, max_overlap  # noqa: F401
from ._ls_params import (  # noqa: F401
    DEFAULT_GROWTH_RATE,
    EVENTS_PER_COLLISION,
    EVENTS_PER_SPHERE,
    FCC_PHI,
    MAX_GROWTH_RATE,
    MAX_N,
    OVERLAP_TOL,
    SKIN,
    STOP_REASONS,
    WINDOW_GROWTH,
    _check_count,
    _check_growth_rate,
)
from ._ls_run import _capacity, _cell_order, _grid, _kT, _Signals, run  # noqa: F401
from ._ls_state import LSState, load_state, save_state
from ._version import __version__
from .packing import Packing
from .validate import check_positive

__all__ = [
    "generate",
    "init",
    "run",
    "to_packing",
    "LSState",
    "save_state",
    "load_state",
    "STOP_REASONS",
    "DEFAULT_GROWTH_RATE",
    "max_overlap",
]


def to_packing(state: LSState, extra_info=None) -> Packing:
    """The current configuration as a :class:`Packing` in units of the mean diameter (= 1)."""
    s = state.sigma * float(state.diameters.mean())
    pos = state.positions / s
    box = state.box / s
    radii = 0.5 * state.diameters * state.sigma / s
    hist = np.asarray(state.pressure_history, dtype=np.float64).reshape(-1, 4)
    info = dict(generator="lubachevsky-stillinger", coordinon_version=__version__)
    info.update(state.params)
    info.update(
        collisions=int(state.collisions),
        wall_time_s=float(state.wall_time_s),
        reduced_pressure=float(hist[-1, 3]) if len(hist) else float("nan"),
        stop_reason=state.stop_reason,
        simulated_time=float(state.time),
        pressure_history=hist,
    )
    if extra_info:
        info.update(extra_info)
    pk = Packing(pos, radii, box, velocities=state.velocities, info=info)
    pk.info["max_overlap"] = max_overlap(pk.positions, pk.radii, pk.box)
    return pk


def generate(
    n=None,
    *,
    radii=None,
    positions=None,
    box=None,
    polydispersity=0.0,
    size_ratio=None,
    seed=0,
    phi_init=0.3,
    growth_rate=DEFAULT_GROWTH_RATE,
    stop_pressure=1e12,
    target_phi=None,
    max_collisions=None,
    max_time=None,
    checkpoint=None,
    checkpoint_interval=5.0,
    resume=False,
    progress=True,
    final_growth_rate=None,
    final_pressure=1e3,
) -> Packing:
    """Jam hard spheres with the Lubachevsky–Stillinger algorithm and return the :class:`Packing`.

    Parameters
    ----------
    n, radii, positions, box, polydispersity, size_ratio, seed, phi_init
        The start; see :func:`init`.
    growth_rate : float
        γ = d ln σ/dt in reduced time units (σ sqrt(m/kT)), in [0, :data:`MAX_GROWTH_RATE`];
        default :data:`DEFAULT_GROWTH_RATE`.  Smaller is slower and denser.
    stop_pressure : float
        Reduced pressure PV/(NkT) at which the packing counts as jammed (default 1e12).
    target_phi : float, optional
        Stop at this volume fraction instead (if reached before the pressure stop).
    max_collisions : int, optional
        Collision budget.
    max_time : float, optional
        Wall-clock budget in seconds.
    checkpoint : path, optional
        Checkpoint file, written atomically every ``checkpoint_interval`` s and on SIGINT/SIGTERM.
    resume : bool
        Continue from ``checkpoint`` (which must exist) instead of starting anew.
    progress : bool
        Progress lines on stderr every ~2 s.
    final_growth_rate, final_pressure : float
        Growth rate of the final approach to jamming, once p > ``final_pressure``
        (default: ``growth_rate`` throughout); see :func:`run`.

    Returns
    -------
    Packing
        Mean diameter 1; ``info`` holds the provenance keys listed in docs/generator.md
        (generator, seed, growth_rate, stop_pressure, target_phi, phi_init, polydispersity,
        collisions, wall_time_s, reduced_pressure, stop_reason, max_overlap, pressure_history).
    """
    gamma = _check_growth_rate("growth_rate", growth_rate)
    _check_growth_rate("final_growth_rate", final_growth_rate, allow_zero=False, allow_none=True)
    stop_p = check_positive("stop_pressure", stop_pressure, required=True)
    check_positive("final_pressure", final_pressure, required=True)
    if stop_p <= 1.0:
        raise ValueError(
            f"stop_pressure: the reduced pressure of any hard-sphere system exceeds 1; got {stop_pressure!r}"
        )
    if target_phi is not None:
        tp = check_positive("target_phi", target_phi)
        mono = radii is None and not polydispersity and size_ratio is None
        if tp >= 1.0 or (mono and tp > FCC_PHI):
            raise ValueError(
                f"target_phi: {target_phi!r} cannot be reached by "
                f"{'equal' if mono else ''} spheres (densest packing "
                f"{FCC_PHI:.6f} for equal spheres, always < 1); give a lower target"
            )
    if max_collisions is not None:
        if isinstance(max_collisions, bool) or int(max_collisions) != max_collisions or max_collisions < 0:
            raise ValueError(f"max_collisions: expected a non-negative integer, got {max_collisions!r}")
    check_positive("max_time", max_time, allow_none=True)
    check_positive("checkpoint_interval", checkpoint_interval, required=True)
    if resume:
        if checkpoint is None or not Path(checkpoint).exists():
            raise FileNotFoundError(f"resume: checkpoint {checkpoint!r} does not exist; run without resume")
        state = load_state(checkpoint)
    else:
        state = init(
            n,
            radii=radii,
            positions=positions,
            box=box,
            polydispersity=polydispersity,
            size_ratio=size_ratio,
            seed=seed,
            phi_init=phi_init,
        )
        if target_phi is not None and target_phi <= state.phi:
            raise ValueError(f"target_phi: {target_phi} is not above the starting φ={state.phi:.6f}")
    state.params.update(
        growth_rate=float(gamma),
        stop_pressure=float(stop_p),
        target_phi=None if target_phi is None else float(target_phi),
        final_growth_rate=float(gamma if final_growth_rate is None else final_growth_rate),
        final_pressure=float(final_pressure),
    )
    run(
        state,
        growth_rate=gamma,
        stop_pressure=stop_p,
        target_phi=target_phi,
        max_collisions=max_collisions,
        max_time=max_time,
        checkpoint=checkpoint,
        checkpoint_interval=checkpoint_interval,
        progress=progress,
        final_growth_rate=final_growth_rate,
        final_pressure=final_pressure,
    )
    return to_packing(state)
