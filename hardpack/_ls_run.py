"""The LS run loop: :func:`run` chains event windows of :func:`hardpack._ls_kernel.run_window`.

Each turn of the loop plans a window (its growth rate, end time and budgets:
:func:`_plan_window`), runs the kernel on cell-sorted particles, growing the
neighbour lists on overflow (:func:`_run_kernel`), commits the result to the
state (:func:`_commit_window`: pressure, thermostat, length rescale) and tests
the stop conditions; between windows it reports progress, answers SIGINT and
SIGTERM and writes checkpoints.  The final approach to jamming (a slower growth
rate, optionally quasi-static) is the small state machine :class:`_Approach`.
"""

from __future__ import annotations

import math
import signal
import threading
import time as _time
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from ._ls_params import (
    DEFAULT_GROWTH_RATE,
    EVENTS_PER_COLLISION,
    EVENTS_PER_SPHERE,
    SKIN,
    WINDOW_COLLISIONS_PER_SPHERE,
    WINDOW_GROWTH,
    WINDOW_MAX_COLLISIONS,
    WINDOW_MAX_PER_SPHERE,
    WINDOW_MIN_COLLISIONS,
    _check_growth_rate,
)
from ._ls_state import LSState, save_state
from .geometry import cell_counts, spatial_order
from .progress import ProgressPrinter
from .validate import check_positive


def _kT(v):
    return float(np.sum(v * v) / (3 * v.shape[0]))


def _grid(box, cell_min, n):
    """The kernel's cell grid for cells ≥ ``cell_min``: ``(use_cells, nc, clen, nimg)``."""
    nc = cell_counts(box, cell_min, max(27, 8 * n))  # never more cells than ~8 per particle
    clen = box / nc
    use_cells = bool(np.all(nc >= 3))
    nimg = np.ceil(cell_min / box).astype(np.int64) + 1
    return use_cells, nc, clen, nimg


def _cell_order(pos, box, nc):
    """Particle order by cell of a grid of ``nc`` cells (x-major), so that a window's
    kernel finds the data of neighbours close together in memory (about 5 % faster
    at N = 10^4); the kernel's results are put back in the caller's order."""
    return spatial_order(pos, box, nc, rule="length")


def _capacity(state, reach):
    rho = state.n / np.prod(state.box)
    est = rho * 4.0 / 3.0 * np.pi * reach**3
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
        if self.hit is not None:  # second Ctrl-C: stop now
            raise KeyboardInterrupt
        self.hit = signum

    def __exit__(self, *exc):
        for sig, h in self.old.items():
            signal.signal(sig, h)
        return False


@dataclass
class _Settings:
    """The fixed parameters of one :func:`run` call (validated)."""

    gamma: float
    gamma_final: float
    stop_p: float
    final_pressure: float
    target_phi: float | None
    duration: float | None
    max_collisions: int | None
    max_time: float | None
    jam_relax_windows: int
    jam_step: float
    wcoll: int  # collisions per window
    sim_time0: float  # state.time when the call began


class _Approach:
    """The final approach to jamming: on once p exceeds ``final_pressure`` (with growth).

    With ``jam_relax_windows > 0`` it alternates that many relaxation windows
    at fixed diameters with one growth step sized by the last relaxed pressure.
    """

    def __init__(self, s: _Settings, state: LSState):
        self.jam_mode = False
        self.relax_left = int(s.jam_relax_windows)
        self.p_relaxed = state.reduced_pressure

    def update(self, s: _Settings, state: LSState):
        """Enter the final approach when the last window's pressure is past ``final_pressure``."""
        p = state.reduced_pressure
        if s.gamma > 0 and p >= s.final_pressure and math.isfinite(p):
            self.jam_mode = True

    def after_window(self, s: _Settings, relax: bool, p: float):
        """Count a relaxation window (and keep its pressure), or restart the count after growth."""
        if self.jam_mode and s.jam_relax_windows > 0:
            if relax:
                self.relax_left -= 1
                self.p_relaxed = p
            else:
                self.relax_left = int(s.jam_relax_windows)


#: One window's plan: start scale ``sig0``; ``relax`` (fixed diameters); growth ``g_abs`` = dσ/dt
#: (length/time) at the relative rate ``gw``; end time ``t_end``; whether ``target_phi`` sets it
#: (``target_limited``); the collision ``budget`` and the event budget ``max_events``.
_Plan = namedtuple("_Plan", ["sig0", "relax", "g_abs", "gw", "t_end", "target_limited", "budget", "max_events"])


def _plan_window(state: LSState, s: _Settings, ap: _Approach) -> _Plan:
    """Window planning: the growth rate, end time and budgets of the next window."""
    n = state.n
    sig0 = state.sigma
    relax = False
    budget_w = s.wcoll
    gw = s.gamma_final if ap.jam_mode else s.gamma
    if s.gamma > 0 and ap.jam_mode and ap.relax_left > 0:
        relax = True  # fixed diameters: relax and measure p
        g_abs = 0.0
        t_end = math.inf
        budget_w = 10 * n
    else:
        g_abs = gw * sig0  # dσ/dt over this window
        t_end = math.inf if s.gamma == 0 else WINDOW_GROWTH / gw
        if s.gamma > 0 and ap.jam_mode and s.jam_relax_windows > 0:
            t_end = min(t_end, s.jam_step / (max(ap.p_relaxed, 1.0) * gw))
            budget_w = 1 << 62
    target_limited = False
    if s.target_phi is not None and not relax:
        sig_t = (s.target_phi / state.phi) ** (1.0 / 3.0) * sig0
        t_t = (sig_t - sig0) / g_abs
        if t_t <= t_end:
            t_end = t_t
            target_limited = True
    if s.duration is not None:
        t_end = min(t_end, s.duration - (state.time - s.sim_time0))
    budget = budget_w if s.max_collisions is None else min(budget_w, int(s.max_collisions) - state.collisions)
    # every window's work is bounded (signals are handled between windows), whatever counts
    max_events = EVENTS_PER_COLLISION * min(budget, s.wcoll) + EVENTS_PER_SPHERE * n
    return _Plan(sig0, relax, g_abs, gw, t_end, target_limited, budget, max_events)


def _run_kernel(state: LSState, plan: _Plan, amax: float):
    """Run the planned window on cell-sorted particles; double the list capacity on overflow.

    Returns ``(x, v, status, t_fin, ncoll, virial)`` with ``x``, ``v`` back in
    the state's particle order (the state itself is not changed, except its
    ``neighbour_capacity``).
    """
    from ._ls_kernel import OVERFLOW, Search, Window, run_window

    sig_end = plan.sig0 + (plan.g_abs * plan.t_end if math.isfinite(plan.t_end) else 0.0)
    rs_max = 0.5 * amax * sig_end + SKIN
    use_cells, nc, clen, nimg = _grid(state.box, 2.0 * rs_max * (1 + 1e-9), state.n)
    order = _cell_order(state.positions, state.box, nc)
    win = Window(float(plan.sig0), float(plan.g_abs), float(plan.t_end), int(plan.budget), int(plan.max_events))
    x = state.positions.copy()  # the kernel writes the window's end into these, in the state's order
    v = state.velocities.copy()
    a = np.ascontiguousarray(state.diameters, dtype=np.float64)
    while True:
        search = Search(SKIN, int(state.neighbour_capacity), use_cells, nc, clen, nimg)
        status, t_fin, ncoll, nesc, nstale, virial = run_window(x, v, a, order, state.box, win, search)
        if status != OVERFLOW:
            break
        state.neighbour_capacity *= 2
    return x, v, status, t_fin, ncoll, virial


def _commit_window(state: LSState, s: _Settings, plan: _Plan, x, v, t_fin, ncoll, virial, kT0) -> float:
    """Make the window's result the state; returns its reduced pressure.

    The pressure is the collision virial over the window (kT the mean of the
    start and the end); with growth the velocities are rescaled to kT = 1,
    and lengths are rescaled whenever σ drifts 1 % from 1.
    """
    kT1 = _kT(v)
    kT = 0.5 * (kT0 + kT1)
    p = 1.0 + virial / (3.0 * state.n * kT * t_fin) if t_fin > 0 else math.inf
    # commit the window (no interruption point between these lines)
    state.positions = x
    state.velocities = v
    state.sigma = plan.sig0 + plan.g_abs * t_fin
    state.time += t_fin
    state.collisions += int(ncoll)
    state.pressure_history.append([state.time, float(state.collisions), state.phi, p])
    if s.gamma > 0 and kT1 > 0:
        state.velocities *= math.sqrt(1.0 / kT1)
    if abs(state.sigma - 1.0) > 0.01:  # keep σ ≈ 1: rescale lengths
        sc = state.sigma
        state.positions = state.positions / sc
        state.box = state.box / sc
        state.sigma_start /= sc
        state.sigma = 1.0
        state.positions[state.positions >= state.box] = 0.0
    return p


def _stop_after_window(state: LSState, s: _Settings, ap: _Approach, plan: _Plan, status, p):
    """The stop reason after a committed window (the stop by target sets φ exactly), or None."""
    from ._ls_kernel import OK_TIME

    if p >= s.stop_p and (plan.relax or not ap.jam_mode or s.jam_relax_windows <= 0):
        grown = state.sigma / state.sigma_start - 1.0
        return "pressure" if grown > 1e-9 else "no_free_volume"
    if plan.target_limited and status == OK_TIME:
        state.sigma = (s.target_phi / state.phi) ** (1.0 / 3.0) * state.sigma  # exact target
        return "target_phi"
    if s.duration is not None and status == OK_TIME and state.time - s.sim_time0 >= s.duration * (1 - 1e-12):
        return "duration"
    return None


def _budget_stop(state: LSState, s: _Settings, elapsed):
    """The budget used up before a window (``elapsed``: wall seconds of this call), or None."""
    if s.max_collisions is not None and state.collisions >= s.max_collisions:
        return "max_collisions"
    if s.max_time is not None and elapsed >= s.max_time:
        return "max_time"
    if s.duration is not None and state.time - s.sim_time0 >= s.duration:
        return "duration"
    return None


def _stalled(state: LSState, plan: _Plan, t_fin, checkpoint) -> RuntimeError:
    """The error of a window that spent its event budget without a collision or any advance of time.

    The state is checkpointed first (if there is a checkpoint file).
    """
    if checkpoint is not None:
        save_state(state, checkpoint)
    return RuntimeError(
        f"LS event loop stalled: {plan.max_events} events at t = {t_fin!r} without a collision or any "
        f"advance of time (growth rate {plan.gw:g}, φ = {state.phi:.6f}, "
        f"p = {state.reduced_pressure:.4g}); the arithmetic of the event times broke down. "
        "Please report it with the command line"
        + (f"; the last state is in {checkpoint}." if checkpoint is not None else ".")
    )


class _Progress:
    """Progress lines on stderr, or a callback ``progress(state, rate)``, every ~2 s.

    When a line is due is :class:`hardpack.progress.ProgressPrinter`'s to say; ``rate`` is the
    collisions per wall second since the last line.
    """

    def __init__(self, progress, state: LSState, now):
        self.progress = progress
        self.printer = ProgressPrinter(2.0, enabled=bool(progress), start=now)
        self.coll = state.collisions

    def emit(self, state: LSState, now, force=False):
        if not self.progress:
            return
        since = now - self.printer.last
        if not self.printer.due(now, force=force):
            return
        rate = (state.collisions - self.coll) / max(since, 1e-9)
        if callable(self.progress):
            self.progress(state, rate)
        else:
            self.printer.print(
                f"LS: {state.collisions:>13,d} collisions  {rate:10.3e} coll/s  phi={state.phi:.6f}  "
                f"p={state.reduced_pressure:.4e}"
            )
        self.coll = state.collisions


def _settings(
    state: LSState,
    growth_rate,
    stop_pressure,
    target_phi,
    max_collisions,
    max_time,
    duration,
    window_collisions,
    final_growth_rate,
    final_pressure,
    jam_relax_windows,
    jam_step,
) -> _Settings:
    """Check the arguments of :func:`run` (naming the bad one) and collect them."""
    gamma = _check_growth_rate("growth_rate", growth_rate)
    stop_p = check_positive("stop_pressure", stop_pressure, required=True)
    gamma_final = (
        gamma
        if final_growth_rate is None
        else _check_growth_rate("final_growth_rate", final_growth_rate, allow_zero=False)
    )
    check_positive("final_pressure", final_pressure, required=True)
    if target_phi is not None:
        tp = check_positive("target_phi", target_phi)
        if tp <= state.phi:
            raise ValueError(f"target_phi: {tp} is not above the current φ={state.phi:.6f}; give a larger value")
        if gamma == 0:
            raise ValueError("target_phi: needs growth_rate > 0")
    if gamma == 0 and max_collisions is None and max_time is None and duration is None:
        raise ValueError(
            "growth_rate: 0 means the spheres never grow and never jam; give max_collisions, max_time or duration"
        )
    if max_collisions is not None and (int(max_collisions) != max_collisions or max_collisions < 0):
        raise ValueError(f"max_collisions: expected a non-negative integer, got {max_collisions!r}")
    n = state.n
    wcoll = int(
        window_collisions
        or min(
            max(WINDOW_COLLISIONS_PER_SPHERE * n, WINDOW_MIN_COLLISIONS),
            max(WINDOW_MAX_COLLISIONS, WINDOW_MAX_PER_SPHERE * n),
        )
    )
    return _Settings(
        gamma=gamma,
        gamma_final=gamma_final,
        stop_p=stop_p,
        final_pressure=final_pressure,
        target_phi=target_phi,
        duration=duration,
        max_collisions=max_collisions,
        max_time=max_time,
        jam_relax_windows=jam_relax_windows,
        jam_step=jam_step,
        wcoll=wcoll,
        sim_time0=state.time,
    )


def run(
    state: LSState,
    *,
    growth_rate=DEFAULT_GROWTH_RATE,
    stop_pressure=1e12,
    target_phi=None,
    max_collisions=None,
    max_time=None,
    duration=None,
    checkpoint=None,
    checkpoint_interval=5.0,
    progress=False,
    window_collisions=None,
    final_growth_rate=None,
    final_pressure=1e3,
    jam_relax_windows=0,
    jam_step=0.2,
) -> str:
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
        Collisions per window (default 20 N, at least 2·10^4, at most max(10^6, 4 N):
        ~2 s below N = 2.5·10^5; :data:`hardpack._ls_params.WINDOW_MAX_COLLISIONS`).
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
    s = _settings(
        state,
        growth_rate,
        stop_pressure,
        target_phi,
        max_collisions,
        max_time,
        duration,
        window_collisions,
        final_growth_rate,
        final_pressure,
        jam_relax_windows,
        jam_step,
    )
    from ._ls_kernel import EVENT_LIMIT, SELF_CONTACT

    t_wall0 = _time.perf_counter()
    wall_before = state.wall_time_s
    last_ckpt = t_wall0
    shown = _Progress(progress, state, t_wall0)
    amax = float(state.diameters.max())
    reason = None
    ap = _Approach(s, state)
    if not state.neighbour_capacity:
        state.neighbour_capacity = _capacity(state, amax * state.sigma + 2 * SKIN)
    with _Signals() as sigs:
        while True:
            reason = _budget_stop(state, s, _time.perf_counter() - t_wall0)
            if reason is not None:
                break
            ap.update(s, state)
            plan = _plan_window(state, s, ap)
            kT0 = _kT(state.velocities)
            x, v, status, t_fin, ncoll, virial = _run_kernel(state, plan, amax)
            if status == SELF_CONTACT:
                reason = "self_contact"
                break
            if status == EVENT_LIMIT and ncoll == 0 and not t_fin > 0:
                raise _stalled(state, plan, t_fin, checkpoint)
            p = _commit_window(state, s, plan, x, v, t_fin, ncoll, virial, kT0)
            ap.after_window(s, plan.relax, p)
            now = _time.perf_counter()
            state.wall_time_s = wall_before + (now - t_wall0)
            reason = _stop_after_window(state, s, ap, plan, status, p)
            if reason is not None:
                break
            shown.emit(state, now)
            if sigs.hit is not None:
                if checkpoint is not None:
                    save_state(state, checkpoint)
                raise KeyboardInterrupt
            if checkpoint is not None and now - last_ckpt >= checkpoint_interval:
                save_state(state, checkpoint)
                last_ckpt = now
    state.wall_time_s = wall_before + (_time.perf_counter() - t_wall0)
    state.stop_reason = reason
    shown.emit(state, _time.perf_counter(), force=True)
    return reason
