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
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time as _time
from pathlib import Path

import numpy as np

from ._ls_state import LSState, load_state, save_state
from ._version import __version__
from .box import as_box
from .packing import Packing

__all__ = ["generate", "init", "run", "to_packing", "LSState", "save_state", "load_state",
           "STOP_REASONS", "DEFAULT_GROWTH_RATE", "max_overlap"]

#: Default growth rate γ = d ln σ / dt.  Chosen from the tables in docs/generator.md: at 0.02
#: (spheropack's default too) equal spheres jam at φ ≈ 0.641 (random close packing) and N=10^4
#: takes ~50 CPU seconds; faster rates give looser packings (0.625 at 0.1), slower ones start to
#: order (0.652 at 0.001).  The contact network of constant-rate growth is hypostatic
#: (Z ≈ 5.6 among non-rattlers); pass ``final_growth_rate=growth_rate/10`` for Z within 0.1 of 6.
DEFAULT_GROWTH_RATE = 0.02

#: Why a run stopped.
STOP_REASONS = {
    "pressure": "the reduced pressure reached stop_pressure (jammed)",
    "target_phi": "the volume fraction reached target_phi",
    "max_collisions": "the collision budget max_collisions was used up",
    "max_time": "the wall-clock budget max_time (seconds) was used up",
    "duration": "the simulated-time budget of a run() call was used up",
    "no_free_volume": "the pressure diverged before the spheres could grow at all "
                      "(the start had no free volume, e.g. touching FCC)",
    "self_contact": "a sphere touched its own periodic image (box too small for that sphere)",
}

FCC_PHI = math.pi / math.sqrt(18.0)
MAX_N = (1 << 26) - 1      # packed neighbour entries: index << 5 | image code in an int32
SKIN = 0.25                # shell radius − sphere radius, in mean diameters
WINDOW_GROWTH = 0.01       # largest relative growth of σ in one window
OVERLAP_TOL = 1e-10        # input overlaps below this (relative to the pair's contact distance) are round-off
#: Largest accepted growth rate γ (also for ``final_growth_rate``).  Above γ ≈ 10 a sphere moves
#: less than 1e-3 of a diameter while σ grows by 1 %: the compression is athermal and φ_J no
#: longer depends on γ (measured at N = 50: φ = 0.631, 0.625, 0.626 at γ = 10, 1e3, 1e10), so
#: faster rates buy nothing; far above (γ² overflows float64 near 1e154) the event times
#: become 0 or NaN and the event loop cannot advance.
MAX_GROWTH_RATE = 100.0
#: Events (collisions, shell escapes, stale predictions) per window allowed per collision of the
#: window's budget, plus per sphere: a window stays bounded even if the collisions stop counting.
#: Normal windows use ≤ 2.1 events per collision (measured: N = 50–1000, γ = 0.002–100).
EVENTS_PER_COLLISION = 16
EVENTS_PER_SPHERE = 1000


# ---------------------------------------------------------------- validation
def _check_finite_positive(name, value, allow_zero=False, allow_none=True):
    if value is None:
        if allow_none:
            return None
        raise ValueError(f"{name}: required")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name}: must be a finite number {'≥' if allow_zero else '>'} 0, got {value!r}")
    return v


def _check_growth_rate(name, value, allow_zero=True, allow_none=False):
    """A growth rate: a finite number in [0, MAX_GROWTH_RATE] (``name`` in the message)."""
    if value is None:
        return _check_finite_positive(name, value, allow_none=allow_none)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a number, got {value!r}") from None
    if not (0.0 <= v <= MAX_GROWTH_RATE) or (v == 0.0 and not allow_zero):   # NaN fails the first test
        lo = "[0" if allow_zero else "(0"
        raise ValueError(f"{name}: {value!r} is outside the allowed range {lo}, {MAX_GROWTH_RATE:g}] (per "
                         "reduced time unit); above ~10 the compression is athermal and the packing no longer "
                         "depends on the rate, and far above it the event times overflow; give a rate ≤ "
                         f"{MAX_GROWTH_RATE:g} (default {DEFAULT_GROWTH_RATE})")
    return v


def _check_count(name, n):
    """The number of spheres must be 2 … MAX_N (field ``name`` in the message)."""
    if n < 2:
        raise ValueError(f"{name}: need at least 2 spheres, got {n}")
    if n > MAX_N:
        raise ValueError(f"{name}: at most {MAX_N:,d} spheres (the kernel packs a sphere index and an "
                         f"image code into one int32 neighbour entry), got {n:,d}")


def _images_pairs(pos, radii, box, max_gap_abs):
    """All (i, j, gap) with gap ≤ max_gap_abs over every periodic image (small boxes; O(N²))."""
    n = pos.shape[0]
    rmax = radii.max()
    k = np.ceil((2 * rmax + max(max_gap_abs, 0)) / box).astype(int)
    shifts = np.array(np.meshgrid(*[np.arange(-kk, kk + 1) for kk in k], indexing="ij")).reshape(3, -1).T
    out = []
    for i in range(n):
        d = pos[None, i:, :] - pos[i][None, None, :]                # (1, n-i, 3)
        d = d + (shifts * box)[:, None, :]                            # (S, n-i, 3)
        dist = np.sqrt(np.einsum("sjk,sjk->sj", d, d))
        gap = dist - (radii[i] + radii[i:])[None, :]
        self_zero = np.all(shifts == 0, axis=1)
        gap[self_zero, 0] = np.inf
        jj = np.nonzero(gap <= max_gap_abs)
        for s_idx, jrel in zip(*jj):
            out.append((i, i + jrel, gap[s_idx, jrel]))
    return out


def _min_relative_gap(pos, radii, box):
    """Smallest (r − S)/S over all pairs (and images); +inf if no pair is within reach."""
    from .neighbors import near_pairs
    try:
        _, _, gap, _ = near_pairs(pos, radii, box, 0.0, relative=True)
        return float(gap.min()) if gap.size else math.inf
    except ValueError:
        pairs = _images_pairs(pos, radii, box, 2 * radii.max())
        best = math.inf
        for i, j, g in pairs:
            best = min(best, g / (radii[i] + radii[j]))
        return best


def max_overlap(positions, radii, box) -> float:
    """Largest overlap ``(R_i + R_j) − r_ij`` over all pairs, divided by the mean diameter (≥ 0)."""
    g = _min_relative_gap(np.asarray(positions, float), np.asarray(radii, float), as_box(box))
    if not math.isfinite(g) or g >= 0:
        return 0.0
    # relative gap × contact distance / mean diameter; bound with the largest contact distance
    from .neighbors import near_pairs
    pos = np.asarray(positions, float)
    r = np.asarray(radii, float)
    b = as_box(box)
    try:
        _, _, gap, _ = near_pairs(pos, r, b, 0.0, relative=False)
        worst = -float(gap.min())
    except ValueError:
        worst = -min(gg for _, _, gg in _images_pairs(pos, r, b, 0.0))
    return max(worst, 0.0) / (2.0 * float(r.mean()))


def _make_diameters(n, radii, polydispersity, size_ratio, rng):
    """Relative diameters a_i with mean 1 (and the absolute scale if radii were given)."""
    if radii is not None:
        r = np.asarray(radii, dtype=np.float64)
        if r.ndim == 0:
            if n is None:
                raise ValueError("radii: a scalar radius needs n")
            r = np.full(int(n), float(r))
        if r.ndim != 1:
            raise ValueError(f"radii: expected shape (N,), got {r.shape}")
        if n is not None and r.shape[0] != int(n):
            raise ValueError(f"radii: has {r.shape[0]} entries but n={n}; pass one of them or make them agree")
        if not np.all(np.isfinite(r)):
            bad = int(np.flatnonzero(~np.isfinite(r))[0])
            raise ValueError(f"radii: particle {bad} has radius {r[bad]!r}; radii must be finite numbers")
        if np.any(r <= 0):
            bad = int(np.flatnonzero(r <= 0)[0])
            raise ValueError(f"radii: particle {bad} has radius {r[bad]!r}; radii must be > 0")
        if polydispersity or size_ratio is not None:
            raise ValueError("radii: give either radii or polydispersity/size_ratio, not both")
        return r * 2.0 / (2.0 * r.mean()), 2.0 * float(r.mean())
    if n is None:
        raise ValueError("n: give the number of spheres (n ≥ 2) or a radii array")
    if isinstance(n, bool) or int(n) != n:
        raise TypeError(f"n: expected an integer, got {n!r}")
    n = int(n)
    _check_count("n", n)
    if size_ratio is not None:
        sr = _check_finite_positive("size_ratio", size_ratio)
        if sr < 1:
            raise ValueError(f"size_ratio: the large/small diameter ratio must be ≥ 1, got {size_ratio!r}")
        if polydispersity:
            raise ValueError("size_ratio: give either size_ratio (binary 50:50 mixture) or polydispersity")
        d = np.ones(n)
        d[: n // 2] = sr
        rng.shuffle(d)
    elif polydispersity:
        pd = _check_finite_positive("polydispersity", polydispersity, allow_zero=True)
        if pd >= 1:
            raise ValueError(f"polydispersity: std/mean of the diameters must be < 1, got {polydispersity!r}")
        # log-normal diameters with mean 1 and std pd (always positive)
        s2 = math.log1p(pd * pd)
        d = rng.lognormal(-0.5 * s2, math.sqrt(s2), n)
    else:
        d = np.ones(n)
    return d / d.mean(), None


def init(n=None, *, radii=None, positions=None, box=None, polydispersity=0.0, size_ratio=None,
         seed=0, phi_init=0.3) -> LSState:
    """Build the starting state: sizes, non-overlapping positions and Maxwell velocities at kT = 1.

    Parameters
    ----------
    n : int, optional
        Number of spheres (≥ 2).  Not needed when ``radii`` is an array.
    radii : array_like (N,) or float, optional
        Sphere radii.  With ``positions`` and ``box`` they are absolute (the
        start is exactly that configuration); otherwise only their ratios
        matter and the box is sized for ``phi_init``.
    positions : array_like (N, 3), optional
        Starting centres (needs ``radii`` and ``box``).  Must not overlap.
    box : float or (3,), optional
        Box lengths.  Without ``positions``: the box shape (scaled to reach
        ``phi_init``); default a cube.
    polydispersity : float
        Standard deviation / mean of log-normal diameters (0 = monodisperse).
    size_ratio : float, optional
        Binary 50:50 mixture of diameters 1 : ``size_ratio``.
    seed : int
        Seed for sizes, positions (random sequential addition) and velocities.
    phi_init : float
        Starting volume fraction when positions are generated (≤ 0.35).

    Raises
    ------
    ValueError
        Before any work, for NaN or non-positive radii, NaN positions,
        overlapping input, n < 2, or an unreachable ``phi_init``.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise TypeError(f"seed: expected a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    a, dscale = _make_diameters(n, radii, polydispersity, size_ratio, rng)
    n = a.shape[0]
    _check_count("radii", n)
    if positions is not None:
        if radii is None or box is None:
            raise ValueError("positions: a given start needs radii and box as well")
        pos = np.asarray(positions, dtype=np.float64)
        if pos.shape != (n, 3):
            raise ValueError(f"positions: expected shape ({n}, 3), got {pos.shape}")
        if not np.all(np.isfinite(pos)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(pos), axis=1))[0])
            raise ValueError(f"positions: particle {bad} has a non-finite coordinate {pos[bad].tolist()}; "
                             "fix or remove it")
        L = as_box(box)
        r_abs = np.asarray(radii, dtype=np.float64) * np.ones(n)
        if 2 * r_abs.max() >= L.min():
            raise ValueError(f"box: the largest sphere (diameter {2 * r_abs.max():.4g}) does not fit in the "
                             f"smallest box length {L.min():.4g} without touching its own image")
        pos = np.mod(pos, L)
        pos[pos >= L] = 0.0
        gmin = _min_relative_gap(pos, r_abs, L)
        if gmin < -OVERLAP_TOL:
            raise ValueError(f"positions: spheres overlap (smallest gap {gmin:.3e} of a contact distance); "
                             "give non-overlapping spheres (touching is allowed)")
        # internal units: mean diameter 1
        pos = pos / dscale
        L = L / dscale
        phi0 = float(np.pi / 6 * np.sum(a ** 3) / np.prod(L))
        phi_init_used = phi0
    else:
        pi = _check_finite_positive("phi_init", phi_init)
        if pi > 0.35:
            raise ValueError(f"phi_init: random sequential addition cannot reach {phi_init!r} reliably; "
                             "use phi_init ≤ 0.35 (the generator compresses from there)")
        shape = np.ones(3) if box is None else as_box(box) / as_box(box).max()
        vol = np.pi / 6 * np.sum(a ** 3) / pi
        L = shape * (vol / np.prod(shape)) ** (1.0 / 3.0)
        if a.max() >= L.min():
            raise ValueError(f"phi_init: at {pi} the largest sphere does not fit in the box without touching "
                             f"its own image; use more spheres, a smaller size ratio, or a lower phi_init")
        from ._ls_place import rsa_place
        pos, placed = rsa_place(0.5 * a, L, int(seed) % (2 ** 31), 200000)
        if placed < n:
            raise ValueError(f"phi_init: random insertion placed only {placed} of {n} spheres at φ={pi}; "
                             "use a lower phi_init")
        phi_init_used = pi
    vel = rng.standard_normal((n, 3))
    vel -= vel.mean(axis=0)
    vel *= math.sqrt(3 * n / max(np.sum(vel * vel), 1e-300))
    params = dict(seed=int(seed), polydispersity=float(polydispersity or 0.0),
                  size_ratio=None if size_ratio is None else float(size_ratio), phi_init=float(phi_init_used))
    return LSState(positions=pos, velocities=vel, diameters=a, box=np.asarray(L, float), sigma=1.0,
                   params=params, sigma_start=1.0)


# ------------------------------------------------------------------- running
def _kT(v):
    return float(np.sum(v * v) / (3 * v.shape[0]))


def _grid(box, cell_min, n):
    nc = np.maximum(np.floor(box / cell_min).astype(np.int64), 1)
    # never more cells than ~8 per particle
    while np.prod(nc) > max(27, 8 * n):
        nc = np.maximum(nc // 2, 1)
    clen = box / nc
    use_cells = bool(np.all(nc >= 3))
    nimg = np.ceil(cell_min / box).astype(np.int64) + 1
    return use_cells, nc, clen, nimg


def _cell_order(pos, box, nc):
    """Particle order by cell of a grid of ``nc`` cells (x-major), so that a window's
    kernel finds the data of neighbours close together in memory (about 5 % faster
    at N = 10^4); the kernel's results are put back in the caller's order."""
    g = np.minimum((pos / (box / nc)).astype(np.int64), nc - 1)
    key = (g[:, 0] * nc[1] + g[:, 1]) * nc[2] + g[:, 2]
    if np.prod(nc) <= 1 << 16:
        key = key.astype(np.uint16)      # numpy's stable sort is a radix sort for 16-bit keys
    return np.argsort(key, kind="stable")


def _capacity(state, reach):
    rho = state.n / np.prod(state.box)
    est = rho * 4.0 / 3.0 * np.pi * reach ** 3
    return int(min(max(1.6 * est + 24, 32), 1 << 20))


class _Signals:
    """Turn SIGINT/SIGTERM into a flag checked between windows (main thread only)."""

    def __init__(self):
        self.hit = None
        self.old = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.old[sig] = signal.signal(sig, self._handler)
        return self

    def _handler(self, signum, frame):
        if self.hit is not None:      # second Ctrl-C: stop now
            raise KeyboardInterrupt
        self.hit = signum

    def __exit__(self, *exc):
        for sig, h in self.old.items():
            signal.signal(sig, h)
        return False


def run(state: LSState, *, growth_rate=DEFAULT_GROWTH_RATE, stop_pressure=1e12, target_phi=None,
        max_collisions=None, max_time=None, duration=None, checkpoint=None, checkpoint_interval=5.0,
        progress=False, window_collisions=None, final_growth_rate=None, final_pressure=1e3,
        jam_relax_windows=0, jam_step=0.2) -> str:
    """Advance ``state`` until a stop condition; return the stop reason (also ``state.stop_reason``).

    Parameters
    ----------
    state : LSState
        Modified in place.
    growth_rate : float
        γ = d ln σ / dt in [0, :data:`MAX_GROWTH_RATE`] (per reduced time unit
        σ sqrt(m/kT)).  0 runs plain hard-sphere NVE dynamics (then give a budget).
    stop_pressure : float
        Stop when the reduced pressure PV/(NkT) of a window reaches this.
    target_phi : float, optional
        Stop exactly when φ reaches this (must exceed the current φ).
    max_collisions : int, optional
        Collision budget counted from the start of the state (``state.collisions``).
    max_time : float, optional
        Wall-clock budget of this call, seconds.
    duration : float, optional
        Simulated-time budget of this call (reduced units).
    checkpoint : path, optional
        Write the state there every ``checkpoint_interval`` seconds, and on
        SIGINT/SIGTERM (then KeyboardInterrupt is raised).
    progress : bool or callable
        True prints a line (collisions/s, φ, p) to stderr every ~2 s; a
        callable gets ``(state, rate)`` instead.
    window_collisions : int, optional
        Collisions per window (default 20 N, at least 2·10^4, at most 10^6: ~2 s).
    final_growth_rate : float, optional
        Growth rate once the reduced pressure exceeds ``final_pressure``
        (default: ``growth_rate``).  The contact network is frozen in during
        the final approach: constant-rate growth at γ = 0.02 leaves it
        hypostatic (Z ≈ 5.6 among non-rattlers), a ten times slower final
        approach gives Z ≈ 5.94 (docs/generator.md, "what accuracy costs").
    final_pressure : float
        Reduced pressure at which the final approach begins (default 1e3).
    jam_relax_windows, jam_step : int, float
        Optional quasi-static final approach (off by default): once in the
        final approach, alternate ``jam_relax_windows`` windows of 10
        collisions per sphere at fixed diameters (energy conserved; only their
        pressure is compared with ``stop_pressure``) with one growth step that
        grows σ by the fraction ``jam_step / p`` (≈ ``jam_step`` of the
        remaining gap, since 1 − φ/φ_J ≈ 3/p).

    Returns
    -------
    str
        A key of :data:`STOP_REASONS`.

    Raises
    ------
    ValueError, TypeError
        Before any work, for a parameter out of range (naming it).
    KeyboardInterrupt
        On SIGINT/SIGTERM, after the window in progress (the state is checkpointed first).
    RuntimeError
        If a window spends its whole event budget without a collision or any advance of time
        (the event arithmetic broke down; not seen with validated parameters).
    """
    from ._ls_kernel import EVENT_LIMIT, OK_TIME, OVERFLOW, SELF_CONTACT, run_window

    gamma = _check_growth_rate("growth_rate", growth_rate)
    stop_p = _check_finite_positive("stop_pressure", stop_pressure, allow_none=False)
    gamma_final = gamma if final_growth_rate is None else _check_growth_rate("final_growth_rate",
                                                                             final_growth_rate, allow_zero=False)
    _check_finite_positive("final_pressure", final_pressure, allow_none=False)
    if target_phi is not None:
        tp = _check_finite_positive("target_phi", target_phi)
        if tp <= state.phi:
            raise ValueError(f"target_phi: {tp} is not above the current φ={state.phi:.6f}; give a larger value")
        if gamma == 0:
            raise ValueError("target_phi: needs growth_rate > 0")
    if gamma == 0 and max_collisions is None and max_time is None and duration is None:
        raise ValueError("growth_rate: 0 means the spheres never grow and never jam; "
                         "give max_collisions, max_time or duration")
    if max_collisions is not None and (int(max_collisions) != max_collisions or max_collisions < 0):
        raise ValueError(f"max_collisions: expected a non-negative integer, got {max_collisions!r}")
    n = state.n
    wcoll = int(window_collisions or min(max(20 * n, 20000), 1_000_000))
    t_wall0 = _time.perf_counter()
    wall_before = state.wall_time_s
    last_progress = t_wall0
    last_ckpt = t_wall0
    coll_at_progress = state.collisions
    sim_time0 = state.time
    amax = float(state.diameters.max())
    reason = None
    jam_mode = False
    relax_left = int(jam_relax_windows)
    p_relaxed = state.reduced_pressure
    if not state.neighbour_capacity:
        state.neighbour_capacity = _capacity(state, amax * state.sigma + 2 * SKIN)

    def emit_progress(now, force=False):
        nonlocal last_progress, coll_at_progress
        if not progress or (not force and now - last_progress < 2.0):
            return
        rate = (state.collisions - coll_at_progress) / max(now - last_progress, 1e-9)
        if callable(progress):
            progress(state, rate)
        else:
            print(f"LS: {state.collisions:>13,d} collisions  {rate:10.3e} coll/s  phi={state.phi:.6f}  "
                  f"p={state.reduced_pressure:.4e}", file=sys.stderr, flush=True)
        last_progress = now
        coll_at_progress = state.collisions

    with _Signals() as sigs:
        while True:
            now = _time.perf_counter()
            if max_collisions is not None and state.collisions >= max_collisions:
                reason = "max_collisions"
                break
            if max_time is not None and now - t_wall0 >= max_time:
                reason = "max_time"
                break
            if duration is not None and state.time - sim_time0 >= duration:
                reason = "duration"
                break
            sig0 = state.sigma
            relax = False
            budget_w = wcoll
            if gamma > 0 and state.reduced_pressure >= final_pressure and math.isfinite(state.reduced_pressure):
                jam_mode = True
            if gamma > 0 and jam_mode and relax_left > 0:
                relax = True                            # fixed diameters: relax and measure p
                g_abs = 0.0
                t_end = math.inf
                budget_w = 10 * n
            else:
                gw = gamma_final if jam_mode else gamma
                g_abs = gw * sig0                      # dσ/dt over this window
                t_end = math.inf if gamma == 0 else WINDOW_GROWTH / gw
                if gamma > 0 and jam_mode and jam_relax_windows > 0:
                    t_end = min(t_end, jam_step / (max(p_relaxed, 1.0) * gw))
                    budget_w = 1 << 62
            target_limited = False
            if target_phi is not None and not relax:
                sig_t = (target_phi / state.phi) ** (1.0 / 3.0) * sig0
                t_t = (sig_t - sig0) / g_abs
                if t_t <= t_end:
                    t_end = t_t
                    target_limited = True
            if duration is not None:
                t_end = min(t_end, duration - (state.time - sim_time0))
            budget = budget_w if max_collisions is None else min(budget_w, int(max_collisions) - state.collisions)
            # every window's work is bounded (signals are handled between windows), whatever counts
            max_events = EVENTS_PER_COLLISION * min(budget, wcoll) + EVENTS_PER_SPHERE * n
            sig_end = sig0 + (g_abs * t_end if math.isfinite(t_end) else 0.0)
            rs_max = 0.5 * amax * sig_end + SKIN
            use_cells, nc, clen, nimg = _grid(state.box, 2.0 * rs_max * (1 + 1e-9), n)
            kT0 = _kT(state.velocities)
            order = _cell_order(state.positions, state.box, nc)
            while True:
                x = state.positions[order]
                v = state.velocities[order]
                status, t_fin, ncoll, nesc, nstale, virial = run_window(
                    x, v, state.diameters[order], state.box, sig0, g_abs, t_end, budget, SKIN,
                    state.neighbour_capacity, use_cells, nc, clen, nimg, max_events)
                if status != OVERFLOW:
                    break
                state.neighbour_capacity *= 2
            x[order] = x.copy()                 # back to the caller's particle order
            v[order] = v.copy()
            if status == SELF_CONTACT:
                reason = "self_contact"
                break
            if status == EVENT_LIMIT and ncoll == 0 and not t_fin > 0:
                if checkpoint is not None:
                    save_state(state, checkpoint)
                raise RuntimeError(
                    f"LS event loop stalled: {max_events} events at t = {t_fin!r} without a collision or any "
                    f"advance of time (growth rate {gamma_final if jam_mode else gamma:g}, φ = {state.phi:.6f}, "
                    f"p = {state.reduced_pressure:.4g}); the arithmetic of the event times broke down. "
                    "Please report it with the command line"
                    + (f"; the last state is in {checkpoint}." if checkpoint is not None else "."))
            kT1 = _kT(v)
            kT = 0.5 * (kT0 + kT1)
            p = 1.0 + virial / (3.0 * n * kT * t_fin) if t_fin > 0 else math.inf
            # commit the window (no interruption point between these lines)
            state.positions = x
            state.velocities = v
            state.sigma = sig0 + g_abs * t_fin
            state.time += t_fin
            state.collisions += int(ncoll)
            state.pressure_history.append([state.time, float(state.collisions), state.phi, p])
            if gamma > 0 and kT1 > 0:
                state.velocities *= math.sqrt(1.0 / kT1)
            if jam_mode and jam_relax_windows > 0:
                if relax:
                    relax_left -= 1
                    p_relaxed = p
                else:
                    relax_left = int(jam_relax_windows)
            if abs(state.sigma - 1.0) > 0.01:              # keep σ ≈ 1: rescale lengths
                s = state.sigma
                state.positions = state.positions / s
                state.box = state.box / s
                state.sigma_start /= s
                state.sigma = 1.0
                state.positions[state.positions >= state.box] = 0.0
            now = _time.perf_counter()
            state.wall_time_s = wall_before + (now - t_wall0)
            if p >= stop_p and (relax or not jam_mode or jam_relax_windows <= 0):
                grown = state.sigma / state.sigma_start - 1.0
                reason = "pressure" if grown > 1e-9 else "no_free_volume"
                break
            if target_limited and status == OK_TIME:
                state.sigma = (target_phi / state.phi) ** (1.0 / 3.0) * state.sigma  # exact target
                reason = "target_phi"
                break
            if duration is not None and status == OK_TIME and state.time - sim_time0 >= duration * (1 - 1e-12):
                reason = "duration"
                break
            emit_progress(now)
            if sigs.hit is not None:
                if checkpoint is not None:
                    save_state(state, checkpoint)
                raise KeyboardInterrupt
            if checkpoint is not None and now - last_ckpt >= checkpoint_interval:
                save_state(state, checkpoint)
                last_ckpt = now
    state.wall_time_s = wall_before + (_time.perf_counter() - t_wall0)
    state.stop_reason = reason
    emit_progress(_time.perf_counter(), force=True)
    return reason


def to_packing(state: LSState, extra_info=None) -> Packing:
    """The current configuration as a :class:`Packing` in units of the mean diameter (= 1)."""
    s = state.sigma * float(state.diameters.mean())
    pos = state.positions / s
    box = state.box / s
    radii = 0.5 * state.diameters * state.sigma / s
    hist = np.asarray(state.pressure_history, dtype=np.float64).reshape(-1, 4)
    info = dict(generator="lubachevsky-stillinger", coordinon_version=__version__)
    info.update(state.params)
    info.update(collisions=int(state.collisions), wall_time_s=float(state.wall_time_s),
                reduced_pressure=float(hist[-1, 3]) if len(hist) else float("nan"),
                stop_reason=state.stop_reason, simulated_time=float(state.time),
                pressure_history=hist)
    if extra_info:
        info.update(extra_info)
    pk = Packing(pos, radii, box, velocities=state.velocities, info=info)
    pk.info["max_overlap"] = max_overlap(pk.positions, pk.radii, pk.box)
    return pk


def generate(n=None, *, radii=None, positions=None, box=None, polydispersity=0.0, size_ratio=None,
             seed=0, phi_init=0.3, growth_rate=DEFAULT_GROWTH_RATE, stop_pressure=1e12, target_phi=None,
             max_collisions=None, max_time=None, checkpoint=None, checkpoint_interval=5.0, resume=False,
             progress=True, final_growth_rate=None, final_pressure=1e3) -> Packing:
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
    stop_p = _check_finite_positive("stop_pressure", stop_pressure, allow_none=False)
    _check_finite_positive("final_pressure", final_pressure, allow_none=False)
    if stop_p <= 1.0:
        raise ValueError(f"stop_pressure: the reduced pressure of any hard-sphere system exceeds 1; got {stop_pressure!r}")
    if target_phi is not None:
        tp = _check_finite_positive("target_phi", target_phi)
        mono = radii is None and not polydispersity and size_ratio is None
        if tp >= 1.0 or (mono and tp > FCC_PHI):
            raise ValueError(f"target_phi: {target_phi!r} cannot be reached by "
                             f"{'equal' if mono else ''} spheres (densest packing "
                             f"{FCC_PHI:.6f} for equal spheres, always < 1); give a lower target")
    if max_collisions is not None:
        if isinstance(max_collisions, bool) or int(max_collisions) != max_collisions or max_collisions < 0:
            raise ValueError(f"max_collisions: expected a non-negative integer, got {max_collisions!r}")
    _check_finite_positive("max_time", max_time)
    _check_finite_positive("checkpoint_interval", checkpoint_interval, allow_none=False)
    if resume:
        if checkpoint is None or not Path(checkpoint).exists():
            raise FileNotFoundError(f"resume: checkpoint {checkpoint!r} does not exist; run without resume")
        state = load_state(checkpoint)
    else:
        state = init(n, radii=radii, positions=positions, box=box, polydispersity=polydispersity,
                     size_ratio=size_ratio, seed=seed, phi_init=phi_init)
        if target_phi is not None and target_phi <= state.phi:
            raise ValueError(f"target_phi: {target_phi} is not above the starting φ={state.phi:.6f}")
    state.params.update(growth_rate=float(gamma), stop_pressure=float(stop_p),
                        target_phi=None if target_phi is None else float(target_phi),
                        final_growth_rate=float(gamma if final_growth_rate is None else final_growth_rate),
                        final_pressure=float(final_pressure))
    run(state, growth_rate=gamma, stop_pressure=stop_p, target_phi=target_phi, max_collisions=max_collisions,
        max_time=max_time, checkpoint=checkpoint, checkpoint_interval=checkpoint_interval, progress=progress,
        final_growth_rate=final_growth_rate, final_pressure=final_pressure)
    return to_packing(state)
