"""``relax.run`` and ``relax.advance``: drive a packing to static mechanical equilibrium as a scene prescribes.

:func:`advance` steps a :class:`relax.state.RelaxState` (made by :func:`relax.state.init`) until a
stop criterion; :func:`run` is the one-call form: ``init``, resume from a checkpoint if asked,
``advance``, ``to_packing``.

Stop criteria (all must hold, after ``stop.min_steps`` steps):

- max_i |F_i| / ⟨f_n⟩ < ``stop.force_tol`` (and the same for torques over
  ⟨f_n⟩⟨R⟩), F_i the net force on grain i, ⟨f_n⟩ the mean normal contact force;
- (E_kin / N) / (⟨f_n⟩ d̄) < ``stop.ke_tol``, d̄ the mean diameter, E_kin summed
  over grains in contact (a rattler without contacts flies freely in its cage);
- with the pressure servo: |P − P_target| / P_target < ``stop.pressure_tol``.

A run that reaches ``stop.max_steps`` or ``stop.max_wall_time`` first
returns with ``info["converged"] = False`` (the CLI then exits with status 3).

Step schedule.  The run advances in chunks of :data:`CHUNK_STEPS` steps whose
boundaries lie at multiples of :data:`CHUNK_STEPS` (and at ``max_steps``); the
stop criteria, the physical invariants, SIGINT/SIGTERM, progress lines and
checkpoints are handled only at those boundaries.  The wall clock decides only
*whether* a progress line or a checkpoint is written at a boundary (and the
``max_wall_time`` stop), never where the boundaries fall, so the result is a
function of the input and the scene alone, and a checkpoint resumed continues
the uninterrupted run bit for bit.  (With friction the boundaries change the
trajectory in its last bits: see :meth:`relax.engine.Engine.step`.)
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from pathlib import Path

from hardpack.packing import Packing
from hardpack.progress import ProgressPrinter, say

from .engine import Engine
from .state import CHUNK_STEPS, PHI_MAX, RelaxState, init, load_checkpoint, save_checkpoint, to_packing

__all__ = [
    "run",
    "advance",
    "init",
    "to_packing",
    "load_checkpoint",
    "RelaxState",
    "RunInterrupted",
    "ImpossibleRunError",
    "CHUNK_STEPS",
    "PHI_MAX",
]


class RunInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped :func:`run` at a chunk boundary (after writing the checkpoint, if any).

    Attributes
    ----------
    signum : int
        The signal (``signal.SIGINT`` or ``signal.SIGTERM``).
    checkpoint : str or None
        The checkpoint written, if the run had one.
    steps : int or None
        The step reached.
    """

    def __init__(self, signum: int, checkpoint=None, steps=None):
        self.signum = int(signum)
        self.checkpoint = None if checkpoint is None else str(checkpoint)
        self.steps = steps
        name = signal.Signals(self.signum).name
        where = f" at step {steps}" if steps is not None else ""
        saved = f"; state saved to {self.checkpoint} (continue with resume)" if self.checkpoint else ""
        super().__init__(f"interrupted by {name}{where}{saved}")


class ImpossibleRunError(ValueError):
    """A physical invariant broke while running (box below twice the neighbour cutoff, φ > PHI_MAX)."""


@contextlib.contextmanager
def _deferred_signals():
    """Hold SIGINT and SIGTERM until the caller looks (at a chunk boundary).

    Only signals with a Python handler are deferred (SIGINT by default; SIGTERM
    when the command installed one, as ``coordinon relax`` does); a SIGTERM with
    the default action still ends the process at once.  Only in the main thread
    (elsewhere signals cannot be handled).  Yields a list that receives the
    numbers of the signals that arrived.
    """
    pending: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield pending
        return
    saved = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        old = signal.getsignal(sig)
        if callable(old):
            saved[sig] = old
            signal.signal(sig, lambda signum, frame: pending.append(signum))
    try:
        yield pending
    finally:
        for sig, old in saved.items():
            signal.signal(sig, old)


def _check_invariants(engine: Engine, phi_max: float) -> None:
    """Stop a run that has left physics: box below twice the neighbour cutoff, or φ above ``phi_max``."""
    cut = 2.0 * float(engine.R.max()) + engine.skin
    lengths = engine.box[engine.periodic]
    if lengths.size and lengths.min() <= 2.0 * cut:
        raise ImpossibleRunError(
            f"relax: stopped at step {engine.steps}: the periodic box ({' x '.join(f'{b:.4g}' for b in engine.box)}) "
            f"has shrunk below twice the neighbour cutoff {cut:.4g} (2 R_max + skin) with {engine.n} grains, "
            "too few to hold the target pressure; use more grains (N >= 50) or check the material "
            "(e.g. material.shear_modulus given as a bare number in Pa)"
        )
    phi = engine.phi
    if not phi < phi_max:
        raise ImpossibleRunError(
            f"relax: stopped at step {engine.steps}: packing fraction {phi:.4g} exceeds {phi_max:.4g} (the densest "
            "sphere packing, 0.7405, plus the overlaps of soft contacts): the grains are being squeezed into "
            "each other; check material.shear_modulus against effects.pressure.target (a bare number is Pa: "
            "write '29 GPa')"
        )


def _trace_row(state: RelaxState, fr: float, ke_ratio: float) -> dict:
    """One chunk boundary of ``trace`` (see :func:`run`)."""
    engine = state.engine
    return {
        "steps": engine.steps,
        "wall_s": state.wall_time_s - state.wall_before_s,
        "phi": engine.phi,
        "P_pa": engine.pressure_red * state.scene.material.shear_modulus,
        "contacts_per_grain": 2.0 * engine.n_contacts / engine.n,
        "force_ratio": fr,
        "ke_ratio": ke_ratio,
        "stage": state.compression.stage,
    }


def _progress_line(state: RelaxState, fr: float, ke_ratio: float) -> str:
    engine = state.engine
    return (
        f"relax: step {engine.steps:>9d}  phi={engine.phi:.5f}  "
        f"P={engine.pressure_red * state.scene.material.shear_modulus:.4g} Pa  contacts={engine.n_contacts}  "
        f"F_res/<f>={fr:.2e}  KE={ke_ratio:.2e}  dt={engine.dt_red * engine.tau_s:.3g} s"
    )


def advance(
    state: RelaxState,
    *,
    max_steps: int | None = None,
    max_wall_time: float | None = None,
    checkpoint=None,
    progress: bool = True,
    trace: list | None = None,
) -> str:
    """Step ``state`` chunk by chunk until the stop criteria hold or a budget is spent.

    Parameters
    ----------
    state : RelaxState
        From :func:`relax.state.init` (and :func:`relax.state.load_checkpoint`); advanced in place.
    max_steps : int, optional
        Override ``stop.max_steps`` (the step count to stop at, counted from the start of the
        relaxation, not of this call).
    max_wall_time : float, optional
        Override ``stop.max_wall_time``, seconds (``math.inf``: none).
    checkpoint : path, optional
        Written at the first chunk boundary after each ``output.checkpoint_interval`` seconds,
        on SIGINT/SIGTERM and when the run stops unconverged; removed when it converges.
    progress : bool
        A progress line on stderr at the first chunk boundary after each ``output.progress_interval``.
    trace : list, optional
        One dict appended per chunk boundary (see :func:`run`).

    Returns
    -------
    str
        The stop reason, also in ``state.stop_reason`` (``state.converged`` says whether the
        criteria held): ``"converged"``, ``"max_steps"`` or ``"max_wall_time"``.

    Raises
    ------
    ValueError
        ``max_wall_time`` not > 0.
    ImpossibleRunError, RunInterrupted, FloatingPointError
        As for :func:`run`.
    """
    engine, stop, ctl = state.engine, state.stop, state.compression
    max_steps = int(stop.max_steps if max_steps is None else max_steps)
    max_wall = float(stop.max_wall_time if max_wall_time is None else max_wall_time)
    if not max_wall > 0:
        raise ValueError(f"max_wall_time = {max_wall_time!r}: must be a number of seconds > 0 (math.inf for none)")
    t0 = time.perf_counter()
    base = state.wall_time_s

    def clock() -> float:
        now = time.perf_counter()
        state.wall_time_s = base + now - t0
        return now

    shown = ProgressPrinter(stop.progress_interval, enabled=progress, start=t0)
    last_ck = t0
    converged, reason = False, "max_steps"
    with _deferred_signals() as pending:
        try:
            while True:
                # a chunk boundary: everything below reads the state and decides from it alone,
                # except the wall clock, which only says whether to print or checkpoint now
                fr, ke_ratio, perr, _ = state.measures()
                if trace is not None:
                    clock()
                    trace.append(_trace_row(state, fr, ke_ratio))
                static = fr < stop.force_tol and ke_ratio < stop.ke_tol
                if ctl.stage != "preload" and engine.steps >= stop.min_steps and static and perr < stop.pressure_tol:
                    converged, reason = True, "converged"
                    break
                if engine.steps >= max_steps:
                    reason = "max_steps"
                    break
                _check_invariants(engine, state.phi_max)
                if pending:
                    raise RunInterrupted(pending[0])
                now = clock()
                if state.wall_time_s > max_wall:
                    reason = "max_wall_time"
                    break
                if shown.due(now):
                    shown.print(_progress_line(state, fr, ke_ratio))
                if checkpoint is not None and now - last_ck >= stop.checkpoint_interval:
                    last_ck = now
                    save_checkpoint(state, checkpoint)
                ctl.update(engine, static)
                engine.step(min(CHUNK_STEPS - engine.steps % CHUNK_STEPS, max_steps - engine.steps))
        except KeyboardInterrupt as exc:
            # RunInterrupted comes at a chunk boundary; a bare KeyboardInterrupt (a handler of the
            # caller's raising) is treated the same way
            signum = exc.signum if isinstance(exc, RunInterrupted) else signal.SIGINT
            if checkpoint is not None:
                clock()
                save_checkpoint(state, checkpoint)
            raise RunInterrupted(signum, checkpoint, engine.steps) from None
    clock()
    state.converged, state.stop_reason = converged, reason
    if checkpoint is not None:
        if converged:
            Path(checkpoint).unlink(missing_ok=True)
        else:
            save_checkpoint(state, checkpoint)
    return reason


def run(
    scene,
    packing=None,
    *,
    mu: float | None = None,
    checkpoint=None,
    resume: bool = False,
    progress: bool = True,
    max_steps: int | None = None,
    source: str | None = None,
    threads: int | None = None,
    trace: list | None = None,
    max_wall_time: float | None = None,
) -> Packing:
    """Relax ``packing`` to static equilibrium under ``scene`` (:func:`init`, :func:`advance`, :func:`to_packing`).

    Parameters
    ----------
    scene : Scene or path
        A scene (or a TOML file read with :meth:`Scene.from_toml`).
    packing : Packing or path, optional
        The starting packing (length unit arbitrary; the mean radius is mapped
        to ``material.radius``).  Default: the scene's input file or random start.
    mu : float, optional
        Friction coefficient μ ≥ 0, overriding the scene (μ = 0: frictionless kernel).
    checkpoint : path, optional
        Checkpoint file (:mod:`relax.checkpoint`), written atomically at the first chunk boundary
        after each ``output.checkpoint_interval`` seconds, on SIGINT/SIGTERM and when the run
        stops unconverged; removed when the run converges.
    resume : bool
        Continue from ``checkpoint`` (same scene, μ, N and input packing, checked
        by fingerprint), bit for bit as the uninterrupted run.  A missing
        checkpoint is an error, not a fresh start.
    progress : bool
        A progress line on stderr at the first chunk boundary after each
        ``output.progress_interval`` seconds.
    max_steps : int, optional
        Override ``stop.max_steps`` (e.g. to simulate an interrupted run in tests).
        A multiple of :data:`CHUNK_STEPS` keeps the chunk grid of the
        uninterrupted run, so that resuming gives its bits.
    source : str, optional
        The packing's file name for messages (default: the path given, the
        scene's input file, or "random start").
    threads : int, optional
        Threads of the step kernel; default all cores of the process's affinity for
        N ≥ :data:`relax._threads.AUTO_MIN_GRAINS` grains, else 1; capped at numba's pool
        (``NUMBA_NUM_THREADS``).  The default also lets wall time choose, chunk by chunk,
        between those cores and one thread (:class:`relax._threads.ThreadTuner`: on a
        loaded machine two threads lose against one); a number given runs on that many.
        The results are the same bits for any number, so it is not part of the
        checkpoint's fingerprint: a run may resume with another number.
    trace : list, optional
        If given, one dict per chunk boundary is appended: ``steps``, ``wall_s`` (seconds in
        this process), ``phi``, ``P_pa``, ``contacts_per_grain`` (2 N_c / N, rattlers included),
        ``force_ratio``, ``ke_ratio``, ``stage`` (of :class:`relax.compression.Compression`) —
        where the steps of a run go (``benchmarks/bench_rlp_protocol.py``).
    max_wall_time : float, optional
        Override ``stop.max_wall_time`` in seconds (``math.inf``: no wall-clock stop, so
        only the deterministic ``max_steps`` can end an unconverged run; used by the
        N = 10⁴ sweep, whose runs may take longer than the scene's hour on a loaded machine).

    Returns
    -------
    Packing
        See :func:`relax.state.to_packing`: positions and box in the input length unit, the
        force network in ``contacts``, per-grain residuals and rattlers in ``particle_data``,
        and the ``info`` keys documented in docs/relax.md.

    Raises
    ------
    ValueError
        Bad input (NaN, μ < 0, box too small), before any work; a checkpoint
        that is missing, unreadable or made for another scene, μ, N or input.
    ImpossibleRunError
        (a ValueError) While running, at a chunk boundary: the periodic box
        shrank below twice the neighbour cutoff, or φ exceeds
        max(:data:`PHI_MAX`, φ_start + 0.02).
    RunInterrupted
        (a KeyboardInterrupt) SIGINT, or SIGTERM where the caller installed a
        Python handler for it, arrived; raised at the next chunk boundary
        after the checkpoint is written.
    FloatingPointError
        If the integration blows up (never happens within the stability bound).
    """
    state = init(scene, packing, mu=mu, threads=threads, source=source)
    if resume:
        if checkpoint is None:
            raise ValueError("resume: needs a checkpoint path")
        load_checkpoint(state, checkpoint, progress=progress)
    reason = advance(
        state, max_steps=max_steps, max_wall_time=max_wall_time, checkpoint=checkpoint, progress=progress, trace=trace
    )
    out = to_packing(state)
    say(
        f"relax: {reason} after {state.steps} steps, {state.wall_time_s:.1f} s: phi={out.packing_fraction:.5f} "
        f"Z={out.info['Z']:.4f} P={out.info['pressure']:.4g} Pa rattlers={out.info['n_rattlers']}",
        progress,
    )
    return out
