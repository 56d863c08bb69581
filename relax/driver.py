"""``relax.run`` (this module: ``relax.driver``): drive a packing to static mechanical equilibrium as a scene prescribes.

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
import math
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from hardpack.packing import Packing

from . import _kernels_step as K
from .checkpoint import fingerprint, packing_digest, read_checkpoint, write_checkpoint
from .contacts import mechanical_coordination, stress_tensor
from ._threads import resolve_threads
from .compression import Compression
from .engine import Engine
from .protocols import starting_packing, unjam
from .scene import Scene

_FP_EXCLUDE = ("stop.", "output.")

#: Steps per chunk: stop criteria, invariants, signals, progress and checkpoints are handled
#: every CHUNK_STEPS steps (at step counts that are multiples of it).  Part of the checkpoint
#: fingerprint, since the chunk boundaries enter the frictional trajectory.
CHUNK_STEPS = 200
#: Largest packing fraction a run may reach: above the densest sphere packing (0.7405) plus the
#: overlaps of soft contacts at sane pressures.  A run beyond it compresses without bound.
PHI_MAX = 0.75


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
            "(e.g. material.shear_modulus given as a bare number in Pa)")
    phi = engine.phi
    if not phi < phi_max:
        raise ImpossibleRunError(
            f"relax: stopped at step {engine.steps}: packing fraction {phi:.4g} exceeds {phi_max:.4g} (the densest "
            "sphere packing, 0.7405, plus the overlaps of soft contacts): the grains are being squeezed into "
            "each other; check material.shear_modulus against effects.pressure.target (a bare number is Pa: "
            "write '29 GPa')")


def _validate_packing(packing: Packing, skin_rel: float) -> None:
    for name, arr in (("positions", packing.positions), ("radii", packing.radii), ("box", packing.box)):
        if not np.all(np.isfinite(arr)):
            bad = np.flatnonzero(~np.isfinite(np.asarray(arr).reshape(len(arr), -1)).all(axis=1))
            raise ValueError(f"input packing: {name} contains NaN or inf (first at index {int(bad[0])}); "
                             "fix or remove those grains before relaxing")
    if np.any(packing.radii <= 0):
        raise ValueError("input packing: radii must be > 0")
    cut = 2.0 * float(packing.radii.max()) * (1.0 + skin_rel) + 2.0 * skin_rel * float(packing.radii.mean())
    if packing.box.min() <= 2.0 * cut:
        raise ValueError(f"input packing: the smallest box length {packing.box.min():.4g} must exceed twice the "
                         f"neighbour cutoff {cut:.4g} (2 R_max + skin); use more grains or a smaller protocol.skin")
    from hardpack.neighbors import check_overlaps
    check_overlaps(packing.positions, packing.radii, packing.box, what="input packing")  # > 10 % refused


def _say(msg: str, progress: bool) -> None:
    if progress:
        print(msg, file=sys.stderr, flush=True)


def run(scene, packing=None, *, mu: float | None = None, checkpoint=None, resume: bool = False,
        progress: bool = True, max_steps: int | None = None, source: str | None = None,
        threads: int | None = None, trace: list | None = None,
        max_wall_time: float | None = None) -> Packing:
    """Relax ``packing`` to static equilibrium under ``scene``.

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
        Checkpoint file, written atomically at the first chunk boundary after
        each ``output.checkpoint_interval`` seconds, on SIGINT/SIGTERM and when
        the run stops unconverged; removed when the run converges.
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
    max_wall_time : float, optional
        Override ``stop.max_wall_time`` in seconds (``math.inf``: no wall-clock stop, so
        only the deterministic ``max_steps`` can end an unconverged run; used by the
        N = 10⁴ sweep, whose runs may take longer than the scene's hour on a loaded machine).
    source : str, optional
        The packing's file name for messages (default: the path given, the
        scene's input file, or "random start").
    threads : int, optional
        Threads of the step kernel; default all cores of the process's affinity for
        N ≥ :data:`relax._threads.AUTO_MIN_GRAINS` grains, else 1; capped at numba's pool
        (``NUMBA_NUM_THREADS``).  The results are the same bits for any number, so it is
        not part of the checkpoint's fingerprint: a run may resume with another number.
    trace : list, optional
        If given, one dict per chunk boundary is appended: ``steps``, ``wall_s``, ``phi``,
        ``P_pa``, ``contacts_per_grain`` (2 N_c / N, rattlers included), ``force_ratio``,
        ``ke_ratio``, ``stage`` (of :class:`relax.compression.Compression`) — where the steps
        of a run go (``benchmarks/bench_rlp_protocol.py``).

    Returns
    -------
    Packing
        Positions and box in the input length unit (``info["length_scale_m"]``
        metres per unit), the force network in ``contacts`` (``i, j, shift,
        overlap, fn, ft, sliding``), ``particle_data`` (``rattler``,
        ``force_residual`` N, ``torque_residual`` N·m, ``z_mech``) and the
        ``info`` keys documented in docs/relax.md.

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
    t_start = time.perf_counter()
    if not isinstance(scene, Scene):
        scene = Scene.from_toml(scene)
    if mu is not None:
        scene = scene.with_mu(mu)
    mu = scene.mu
    params = scene.params
    if packing is None:
        source = source or scene.input_packing or "random start"
        packing = starting_packing(scene)
    elif not isinstance(packing, Packing):
        from hardpack import read
        source = source or str(packing)
        packing = read(packing)
    source = source or "input packing"
    if packing.n == 0:
        raise ValueError(f"{source}: the packing has no grains (N = 0); nothing to relax")
    try:
        _validate_packing(packing, float(params.get("protocol.skin", 0.1)))
    except ValueError as exc:   # name the file: "input packing: ..." -> "<file>: ..."
        msg = str(exc)
        raise ValueError(f"{source}: {msg.removeprefix('input packing: ')}") from None
    mat = scene.material
    length_scale = mat.length_scale_m(float(packing.radii.mean()))
    positions, box = packing.positions.copy(), packing.box.copy()
    phi_input = packing.packing_fraction
    if scene.protocol == "rcp":
        positions, box = unjam(positions, box, packing.radii, float(params["protocol.unjam_dphi"]))
    engine = Engine(positions, packing.radii, box, scene.effects, params, mat, length_scale, mu, sort=True,
                    threads=resolve_threads(threads, packing.n))
    shake = float(params.get("protocol.shake", 0.0))
    if shake > 0 and engine.servo and not resume:
        # RCP-line unjamming: random velocities, rms shake * sqrt(P_target / rho) per component
        rng = np.random.default_rng(scene.seed)
        vel = rng.normal(size=engine.v.shape) * shake * math.sqrt(engine.prm[K.P_PT])
        engine.v[:] = vel - vel.mean(axis=0)
    n = engine.n
    phi_max = max(PHI_MAX, engine.phi + 0.02)     # from the start state, the same on resume
    digest = packing_digest(packing.positions, packing.radii, packing.box)
    fp = fingerprint({k: v for k, v in params.items() if not k.startswith(_FP_EXCLUDE)}, mu, n,
                     inputs=f"{digest}|chunk={CHUNK_STEPS}")
    spent_before = 0.0
    resumed_compression = None
    if resume:
        if checkpoint is None:
            raise ValueError("resume: needs a checkpoint path")
        arrays, header = read_checkpoint(checkpoint)
        if header.get("input_digest") not in (None, digest):
            raise ValueError(f"{checkpoint}: checkpoint was made from another input packing (digest "
                             f"{header.get('input_digest')} != {digest} of this input); resume with the input "
                             "it was made from, or delete it / drop --resume to start afresh")
        if header.get("fingerprint") != fp:
            raise ValueError(f"{checkpoint}: checkpoint was written for another scene, μ, N or coordinon version "
                             f"(fingerprint {header.get('fingerprint')} != {fp}); delete it or drop --resume")
        try:
            engine.load_state(arrays)
        except (KeyError, ValueError) as exc:
            raise ValueError(f"{checkpoint}: cannot resume from it ({exc}); delete it or drop --resume") from None
        spent_before = float(header.get("wall_time_s", 0.0))
        resumed_compression = header.get("compression")
        _say(f"relax: resumed from {checkpoint} at step {engine.steps}", progress)

    force_tol = float(params["stop.force_tol"])
    ke_tol = float(params["stop.ke_tol"])
    p_tol = float(params["stop.pressure_tol"])
    max_steps = int(params["stop.max_steps"] if max_steps is None else max_steps)
    min_steps = int(params["stop.min_steps"])
    max_wall = float(params["stop.max_wall_time"] if max_wall_time is None else max_wall_time)
    if not max_wall > 0:
        raise ValueError(f"max_wall_time = {max_wall_time!r}: must be a number of seconds > 0 (math.inf for none)")
    ck_every = float(params["output.checkpoint_interval"])
    pr_every = float(params["output.progress_interval"])
    p_target = engine.prm[K.P_PT]
    dbar = 2.0 * float(engine.R.mean())
    ctl = Compression(scene, engine, dbar, p_tol)
    if resume:
        ctl.restore(resumed_compression)
    if engine.servo:
        p_target = ctl.pt  # a preload stage's prm holds the preload pressure, not the target

    def header():
        return {"fingerprint": fp, "input_digest": digest, "chunk_steps": CHUNK_STEPS, "scene": scene.path,
                "mu": mu, "n": n, "steps": engine.steps, "compression": ctl.state(),
                "wall_time_s": spent_before + time.perf_counter() - t_start}

    def measures():
        fr = engine.force_ratio()
        mf = engine.mean_fn_red
        ke = engine.kinetic_energy_red(in_contact_only=True) / n
        ke_ratio = ke / (mf * dbar) if mf > 0 else math.inf
        perr = abs(engine.pressure_red - p_target) / p_target if engine.servo else 0.0
        return fr, ke_ratio, perr, ke

    last_pr = last_ck = time.perf_counter()
    converged = False
    reason = "max_steps"
    with _deferred_signals() as pending:
        try:
            while True:
                # a chunk boundary: everything below reads the state and decides from it alone,
                # except the wall clock, which only says whether to print or checkpoint now
                fr, ke_ratio, perr, _ = measures()
                if trace is not None:
                    trace.append({"steps": engine.steps, "wall_s": time.perf_counter() - t_start, "phi": engine.phi,
                                  "P_pa": engine.pressure_red * mat.shear_modulus,
                                  "contacts_per_grain": 2.0 * float(engine.stats[K.S_NC]) / n,
                                  "force_ratio": fr, "ke_ratio": ke_ratio, "stage": ctl.stage})
                if ctl.stage != "preload" and engine.steps >= min_steps and fr < force_tol and ke_ratio < ke_tol and perr < p_tol:
                    converged, reason = True, "converged"
                    break
                if engine.steps >= max_steps:
                    reason = "max_steps"
                    break
                _check_invariants(engine, phi_max)
                if pending:
                    raise RunInterrupted(pending[0])
                now = time.perf_counter()
                if spent_before + now - t_start > max_wall:
                    reason = "max_wall_time"
                    break
                if now - last_pr >= pr_every:
                    last_pr = now
                    _say(f"relax: step {engine.steps:>9d}  phi={engine.phi:.5f}  "
                         f"P={engine.pressure_red * mat.shear_modulus:.4g} Pa  contacts={int(engine.stats[K.S_NC])}  "
                         f"F_res/<f>={fr:.2e}  KE={ke_ratio:.2e}  dt={engine.prm[K.P_DT] * engine.tau_s:.3g} s",
                         progress)
                if checkpoint is not None and now - last_ck >= ck_every:
                    last_ck = now
                    write_checkpoint(checkpoint, engine.state_arrays(), header())
                ctl.update(engine, fr < force_tol and ke_ratio < ke_tol)
                engine.step(min(CHUNK_STEPS - engine.steps % CHUNK_STEPS, max_steps - engine.steps))
        except KeyboardInterrupt as exc:
            # RunInterrupted comes at a chunk boundary; a bare KeyboardInterrupt (a handler of the
            # caller's raising) is treated the same way
            signum = exc.signum if isinstance(exc, RunInterrupted) else signal.SIGINT
            if checkpoint is not None:
                write_checkpoint(checkpoint, engine.state_arrays(), header())
            raise RunInterrupted(signum, checkpoint, engine.steps) from None
    if checkpoint is not None:
        if converged:
            Path(checkpoint).unlink(missing_ok=True)
        else:
            write_checkpoint(checkpoint, engine.state_arrays(), header())
    fr, ke_ratio, perr, ke = measures()
    wall = spent_before + time.perf_counter() - t_start
    out = _result(scene, packing, engine, mu, converged, reason, fr, ke, wall, length_scale, phi_input)
    out.info.update(ctl.info(mat.shear_modulus))
    _say(f"relax: {reason} after {engine.steps} steps, {wall:.1f} s: phi={out.packing_fraction:.5f} "
         f"Z={out.info['Z']:.4f} P={out.info['pressure']:.4g} Pa rattlers={out.info['n_rattlers']}", progress)
    return out


def _result(scene, packing, engine: Engine, mu, converged, reason, fr, ke, wall, length_scale, phi_input):
    table = engine.evaluate()
    n = engine.n
    k = scene.rattler_min_contacts(mu)
    Z, rattler, z_mech = mechanical_coordination(n, table["i"], table["j"], k)
    vol_m3 = float(np.prod(engine.box)) * length_scale ** 3
    stress = stress_tensor(table["rij"] * length_scale, table["fn"], table["ft"], vol_m3)
    pressure = float(np.trace(stress) / 3.0)
    back = engine.to_input_order
    force_res = back(engine.f * engine.force_n)
    torque_res = back(engine.tq * engine.force_n * length_scale) if engine.rot else np.zeros((n, 3))
    info = {}
    for key, value in packing.info.items():
        info[key if key.startswith("input_") else f"input_{key}"] = value
    info.update({
        "stage": "relax", "scene": str(scene.path) if scene.path else scene.name, "scene_name": scene.name,
        "protocol": scene.protocol, "mu": float(mu), "effects": sorted(engine.effects if mu > 0 else
                                                                      set(engine.effects) - {"friction"}),
        "Z": float(Z), "n_rattlers": int(rattler.sum()),
        "rattler_rule": f"iterative: fewer than {k} force-carrying contacts with non-rattlers",
        "rattler_min_contacts": int(k),
        "pressure": pressure, "stress": stress,
        "target_pressure": float(scene.params.get("effects.pressure.target", float("nan"))),
        "converged": bool(converged), "stop_reason": reason, "steps": int(engine.steps),
        "wall_time_s": float(wall), "threads": int(engine.threads), "ke_per_grain": float(ke * engine.energy_j),
        "max_unbalanced_force_ratio": float(fr), "length_scale_m": float(length_scale),
        "time_unit_s": float(engine.tau_s), "simulated_time_s": float(engine.prm[K.P_TIME] * engine.tau_s),
        "phi": float(engine.phi), "phi_input": float(phi_input), "n_contacts": int(table["i"].shape[0]),
        "sliding_fraction": float(table["sliding"].mean()) if table["i"].shape[0] else 0.0,
        "shear_modulus_pa": scene.material.shear_modulus, "poisson_ratio": scene.material.poisson_ratio,
        "density_kg_m3": scene.material.density, "grain_radius_m": scene.material.radius,
    })
    contacts = {key: table[key] for key in ("i", "j", "shift", "overlap", "fn", "ft", "sliding")}
    pdata = {"rattler": rattler, "force_residual": force_res, "torque_residual": torque_res, "z_mech": z_mech}
    if engine.grav:  # floor and lid contacts, per grain (the contact table holds grain pairs only)
        pdata.update(engine.wall_table())
        info["n_wall_contacts"] = int(pdata["wall_contact"].sum())
    pos = back(engine.x)
    if engine.grav:
        pos[:, 2] = np.clip(pos[:, 2], 0.0, np.nextafter(engine.box[2], 0.0))
    vel = back(engine.v) * (1.0 / engine.tau_s)
    return Packing(pos, back(engine.R), engine.box, velocities=vel, info=info,
                   particle_data=pdata,
                   contacts=contacts, contacts_attrs={"mu": float(mu), "force_unit": "N",
                                                      "overlap_unit": "input length unit",
                                                      "convention": "fn, ft: force on j from i; "
                                                                    "x_j + shift*L - x_i = r_ij"})
