"""The state of one relaxation and its life cycle: :func:`init` → :func:`relax.driver.advance` → :func:`to_packing`.

The same driver shape as the LS generator (``hardpack.generator.init / run /
to_packing``)::

    state = relax.init("scenes/rcp-line.toml", "jammed.h5", mu=0.1)    # a RelaxState
    relax.advance(state, checkpoint="out.h5.ckpt.h5")                 # to a stop criterion
    packing = relax.to_packing(state)                                 # the force network

and ``relax.run(scene, packing, ...)`` does all three (resuming from a checkpoint
with :func:`load_checkpoint` between the first two).  A :class:`RelaxState`
holds the :class:`~relax.engine.Engine` (every array, reduced units), the
compression controller, the stop rule read from the scene, and what the
output's provenance and the checkpoint's fingerprint need of the input.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from hardpack.packing import Packing
from hardpack.progress import say

from ._threads import resolve_threads
from .checkpoint import fingerprint, packing_digest, read_checkpoint, write_checkpoint
from .compression import Compression
from .contacts import mechanical_coordination, stress_tensor
from .engine import Engine
from .protocols import starting_packing, unjam
from .scene import Scene

#: Steps per chunk: stop criteria, invariants, signals, progress and checkpoints are handled
#: every CHUNK_STEPS steps (at step counts that are multiples of it).  Part of the checkpoint
#: fingerprint, since the chunk boundaries enter the frictional trajectory.
CHUNK_STEPS = 200
#: Largest packing fraction a run may reach: above the densest sphere packing (0.7405) plus the
#: overlaps of soft contacts at sane pressures.  A run beyond it compresses without bound.
PHI_MAX = 0.75
#: Scene keys left out of the checkpoint fingerprint: they change when and how a run stops or
#: reports, not its trajectory, so a run may resume with other budgets and intervals.
_FP_EXCLUDE = ("stop.", "output.")


@dataclass(frozen=True)
class StopRule:
    """When a run stops and how often it reports (the scene's ``[stop]`` and ``[output]`` keys).

    Attributes
    ----------
    force_tol, ke_tol, pressure_tol : float
        The stop criteria (dimensionless; docs/relax.md "Stop criteria").
    min_steps, max_steps : int
        No stop before ``min_steps``; an unconverged stop at ``max_steps``.
    max_wall_time : float
        An unconverged stop after this many seconds (wall clock, checkpointed runs included).
    checkpoint_interval, progress_interval : float
        Seconds between checkpoints and between progress lines (at the next chunk boundary).
    """

    force_tol: float
    ke_tol: float
    pressure_tol: float
    min_steps: int
    max_steps: int
    max_wall_time: float
    checkpoint_interval: float
    progress_interval: float

    @classmethod
    def from_params(cls, params: dict) -> StopRule:
        """The rule of a scene's parameters (``Scene.params``, SI)."""
        return cls(
            force_tol=float(params["stop.force_tol"]),
            ke_tol=float(params["stop.ke_tol"]),
            pressure_tol=float(params["stop.pressure_tol"]),
            min_steps=int(params["stop.min_steps"]),
            max_steps=int(params["stop.max_steps"]),
            max_wall_time=float(params["stop.max_wall_time"]),
            checkpoint_interval=float(params["output.checkpoint_interval"]),
            progress_interval=float(params["output.progress_interval"]),
        )


@dataclass
class RelaxState:
    """One relaxation: the engine and everything the driver decides from.

    Attributes
    ----------
    scene : Scene
        The scene, μ applied.
    packing : Packing
        The input packing as given (its provenance is copied into the output's).
    source : str
        The input's name in messages (a file name, "random start" or "input packing").
    engine : Engine
        Arrays and kernel, reduced units, grains in the engine's spatial order.
    compression : Compression
        The servo's cap and stage (part of the checkpoint).
    stop : StopRule
    length_scale_m : float
        Metres per length unit of the input.
    phi_input : float
        Packing fraction of the input, before any unjamming.
    phi_max : float
        A run beyond this packing fraction has left physics (max(PHI_MAX, φ_start + 0.02)).
    dbar : float
        Mean diameter, length unit (the kinetic-energy criterion's scale).
    input_digest, fingerprint : str
        Hashes a checkpoint must match to be resumed (input packing; scene, μ, N, chunk, input).
    wall_time_s : float
        Seconds spent in :func:`init` and :func:`relax.driver.advance`, those of a resumed
        checkpoint included.
    wall_before_s : float
        The part of ``wall_time_s`` spent before the checkpoint resumed (0 for a fresh run).
    converged : bool
        The last :func:`relax.driver.advance` stopped on the stop criteria.
    stop_reason : str or None
        ``"converged"``, ``"max_steps"`` or ``"max_wall_time"``; None before any advance.
    """

    scene: Scene
    packing: Packing
    source: str
    engine: Engine
    compression: Compression
    stop: StopRule
    length_scale_m: float
    phi_input: float
    phi_max: float
    dbar: float
    input_digest: str
    fingerprint: str
    wall_time_s: float = 0.0
    wall_before_s: float = 0.0
    converged: bool = False
    stop_reason: str | None = None

    @property
    def mu(self) -> float:
        return self.scene.mu

    @property
    def n(self) -> int:
        return self.engine.n

    @property
    def steps(self) -> int:
        return self.engine.steps

    @property
    def pressure_target_red(self) -> float:
        """The target pressure (reduced, G); a preload stage's servo target is not it."""
        return self.compression.pt

    def measures(self) -> tuple[float, float, float, float]:
        """The stop criteria's measures at the last force evaluation.

        Returns
        -------
        force_ratio : float
            max_i |F_i| / ⟨f_n⟩ (and the torque analogue).
        ke_ratio : float
            (E_kin / N) / (⟨f_n⟩ d̄), grains in contact only (inf without contacts).
        pressure_error : float
            |P − P_t| / P_t with the servo, else 0.
        ke : float
            E_kin / N, reduced units.
        """
        engine = self.engine
        fr = engine.force_ratio()
        mf = engine.mean_fn_red
        ke = engine.kinetic_energy_red(in_contact_only=True) / engine.n
        ke_ratio = ke / (mf * self.dbar) if mf > 0 else math.inf
        pt = self.pressure_target_red
        perr = abs(engine.pressure_red - pt) / pt if engine.servo else 0.0
        return fr, ke_ratio, perr, ke

    def header(self) -> dict:
        """The checkpoint's JSON header (scalars; ``wall_time_s`` as of now).  ``phi`` and
        ``pressure_pa`` are the run's state for progress lines; resuming does not read them."""
        return {
            "fingerprint": self.fingerprint,
            "input_digest": self.input_digest,
            "chunk_steps": CHUNK_STEPS,
            "scene": self.scene.path,
            "mu": self.mu,
            "n": self.n,
            "steps": self.engine.steps,
            "compression": self.compression.state(),
            "wall_time_s": self.wall_time_s,
            "phi": self.engine.phi,
            "pressure_pa": self.engine.pressure_red * self.scene.material.shear_modulus,
        }


def _validate_packing(packing: Packing, skin_rel: float) -> None:
    for name, arr in (("positions", packing.positions), ("radii", packing.radii), ("box", packing.box)):
        if not np.all(np.isfinite(arr)):
            bad = np.flatnonzero(~np.isfinite(np.asarray(arr).reshape(len(arr), -1)).all(axis=1))
            raise ValueError(
                f"input packing: {name} contains NaN or inf (first at index {int(bad[0])}); "
                "fix or remove those grains before relaxing"
            )
    if np.any(packing.radii <= 0):
        raise ValueError("input packing: radii must be > 0")
    cut = 2.0 * float(packing.radii.max()) * (1.0 + skin_rel) + 2.0 * skin_rel * float(packing.radii.mean())
    if packing.box.min() <= 2.0 * cut:
        raise ValueError(
            f"input packing: the smallest box length {packing.box.min():.4g} must exceed twice the "
            f"neighbour cutoff {cut:.4g} (2 R_max + skin); use more grains or a smaller protocol.skin"
        )
    from hardpack.neighbors import check_overlaps

    check_overlaps(packing.positions, packing.radii, packing.box, what="input packing")  # > 10 % refused


def _input(scene: Scene, packing, source: str | None) -> tuple[Packing, str]:
    """The starting packing (given, read from a path, or the scene's) and its name, validated."""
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
        _validate_packing(packing, float(scene.params.get("protocol.skin", 0.1)))
    except ValueError as exc:  # name the file: "input packing: ..." -> "<file>: ..."
        msg = str(exc)
        raise ValueError(f"{source}: {msg.removeprefix('input packing: ')}") from None
    return packing, source


def init(
    scene, packing=None, *, mu: float | None = None, threads: int | None = None, source: str | None = None
) -> RelaxState:
    """Set up a relaxation: read and check the input, build the engine, at step 0.

    Parameters
    ----------
    scene : Scene or path
        A scene (or a TOML file read with :meth:`Scene.from_toml`).
    packing : Packing or path, optional
        The starting packing (length unit arbitrary; the mean radius is mapped to
        ``material.radius``).  Default: the scene's input file or random start.
    mu : float, optional
        Friction coefficient μ ≥ 0, overriding the scene (μ = 0: frictionless kernel).
    threads : int, optional
        Threads of the step kernel (see :func:`relax.driver.run`); any number gives the same bits.
        None: up to all cores, one thread or all chosen chunk by chunk by measured speed
        (:class:`relax._threads.ThreadTuner`).
    source : str, optional
        The packing's name in messages (default: the path given, the scene's input file, or
        "random start").

    Returns
    -------
    RelaxState
        At step 0: an RCP scene's packing unjammed, a ``protocol.shake`` given its random
        velocities (which :func:`load_checkpoint` replaces with the checkpoint's).

    Raises
    ------
    ValueError
        Bad input (NaN, no grains, μ < 0, box too small, overlaps beyond 10 %, compression
        settings that contradict each other), naming the input.
    """
    t0 = time.perf_counter()
    if not isinstance(scene, Scene):
        scene = Scene.from_toml(scene)
    if mu is not None:
        scene = scene.with_mu(mu)
    params = scene.params
    packing, source = _input(scene, packing, source)
    mat = scene.material
    length_scale = mat.length_scale_m(float(packing.radii.mean()))
    positions, box = packing.positions.copy(), packing.box.copy()
    if scene.protocol == "rcp":
        positions, box = unjam(positions, box, packing.radii, float(params["protocol.unjam_dphi"]))
    engine = Engine(
        positions,
        packing.radii,
        box,
        scene.effects,
        params,
        mat,
        length_scale,
        scene.mu,
        sort=True,
        threads=resolve_threads(threads, packing.n),
        adapt_threads=threads is None,
    )
    shake = float(params.get("protocol.shake", 0.0))
    if shake > 0 and engine.servo:
        # RCP-line unjamming: random velocities, rms shake * sqrt(P_target / rho) per component
        rng = np.random.default_rng(scene.seed)
        vel = rng.normal(size=engine.v.shape) * shake * math.sqrt(engine.pressure_target_red)
        engine.v[:] = vel - vel.mean(axis=0)
    stop = StopRule.from_params(params)
    dbar = 2.0 * float(engine.R.mean())
    digest = packing_digest(packing.positions, packing.radii, packing.box)
    fp = fingerprint(
        {k: v for k, v in params.items() if not k.startswith(_FP_EXCLUDE)},
        scene.mu,
        engine.n,
        inputs=f"{digest}|chunk={CHUNK_STEPS}",
    )
    return RelaxState(
        scene=scene,
        packing=packing,
        source=source,
        engine=engine,
        compression=Compression(scene, engine, dbar, stop.pressure_tol),
        stop=stop,
        length_scale_m=length_scale,
        phi_input=packing.packing_fraction,
        phi_max=max(PHI_MAX, engine.phi + 0.02),  # from the start state, the same on resume
        dbar=dbar,
        input_digest=digest,
        fingerprint=fp,
        wall_time_s=time.perf_counter() - t0,
    )


def load_checkpoint(state: RelaxState, checkpoint, *, progress: bool = False) -> RelaxState:
    """Continue ``state`` (fresh from :func:`init`) from a checkpoint: the run goes on bit for bit.

    Parameters
    ----------
    state : RelaxState
        As :func:`init` returned it, with the scene, μ and input the checkpoint was made from.
    checkpoint : path
    progress : bool
        Say "resumed from ..." on stderr.

    Returns
    -------
    RelaxState
        ``state`` itself, at the checkpoint's step.

    Raises
    ------
    FileNotFoundError
        No checkpoint there.
    ValueError
        A checkpoint that is unreadable, of an older version, or made for another input
        packing, scene, μ or N (by fingerprint); each message names the file and the fix.
    """
    arrays, header = read_checkpoint(checkpoint)
    digest, fp = state.input_digest, state.fingerprint
    if header.get("input_digest") not in (None, digest):
        raise ValueError(
            f"{checkpoint}: checkpoint was made from another input packing (digest "
            f"{header.get('input_digest')} != {digest} of this input); resume with the input "
            "it was made from, or delete it / drop --resume to start afresh"
        )
    if header.get("fingerprint") != fp:
        raise ValueError(
            f"{checkpoint}: checkpoint was written for another scene, μ, N or coordinon version "
            f"(fingerprint {header.get('fingerprint')} != {fp}); delete it or drop --resume"
        )
    try:
        state.engine.load_state(arrays)
    except (KeyError, ValueError) as exc:
        raise ValueError(f"{checkpoint}: cannot resume from it ({exc}); delete it or drop --resume") from None
    state.wall_before_s = float(header.get("wall_time_s", 0.0))
    state.wall_time_s += state.wall_before_s
    state.compression.restore(header.get("compression"))
    say(f"relax: resumed from {checkpoint} at step {state.engine.steps}", progress)
    return state


def save_checkpoint(state: RelaxState, checkpoint) -> None:
    """Write the state to ``checkpoint`` atomically (:mod:`relax.checkpoint`)."""
    write_checkpoint(checkpoint, state.engine.state_arrays(), state.header())


def to_packing(state: RelaxState) -> Packing:
    """The relaxed packing with its force network and provenance.

    Evaluates the forces once more on wrapped positions (with friction an extra chunk
    boundary: a run advanced after it no longer gives an uninterrupted run's bits).

    Returns
    -------
    Packing
        Positions and box in the input length unit (``info["length_scale_m"]`` metres per
        unit), the force network in ``contacts`` (``i, j, shift, overlap, fn, ft, sliding``),
        ``particle_data`` (``rattler``, ``force_residual`` N, ``torque_residual`` N·m,
        ``z_mech``; with gravity walls the ``wall_*`` columns) and the ``info`` keys
        documented in docs/relax.md.
    """
    scene, engine, mu, n = state.scene, state.engine, state.mu, state.engine.n
    fr, _, _, ke = state.measures()
    length_scale = state.length_scale_m
    table = engine.evaluate()
    k = scene.rattler_min_contacts(mu)
    Z, rattler, z_mech = mechanical_coordination(n, table["i"], table["j"], k)
    vol_m3 = float(np.prod(engine.box)) * length_scale**3
    stress = stress_tensor(table["rij"] * length_scale, table["fn"], table["ft"], vol_m3)
    back = engine.to_input_order
    force_res = back(engine.f * engine.force_n)
    torque_res = back(engine.tq * engine.force_n * length_scale) if engine.rot else np.zeros((n, 3))
    info = {}
    for key, value in state.packing.info.items():
        info[key if key.startswith("input_") else f"input_{key}"] = value
    info.update(
        {
            "stage": "relax",
            "scene": str(scene.path) if scene.path else scene.name,
            "scene_name": scene.name,
            "protocol": scene.protocol,
            "mu": float(mu),
            "effects": sorted(engine.effects if mu > 0 else set(engine.effects) - {"friction"}),
            "Z": float(Z),
            "n_rattlers": int(rattler.sum()),
            "rattler_rule": f"iterative: fewer than {k} force-carrying contacts with non-rattlers",
            "rattler_min_contacts": int(k),
            "pressure": float(np.trace(stress) / 3.0),
            "stress": stress,
            "target_pressure": float(scene.params.get("effects.pressure.target", float("nan"))),
            "converged": bool(state.converged),
            "stop_reason": state.stop_reason,
            "steps": int(engine.steps),
            "wall_time_s": float(state.wall_time_s),
            "threads": int(engine.threads),
            # the steps this process ran on more than one thread (threads=None: as the tuner chose)
            "steps_multithreaded": int(engine.steps_multithreaded),
            "ke_per_grain": float(ke * engine.energy_j),
            "max_unbalanced_force_ratio": float(fr),
            "length_scale_m": float(length_scale),
            "time_unit_s": float(engine.tau_s),
            "simulated_time_s": float(engine.time_red * engine.tau_s),
            "phi": float(engine.phi),
            "phi_input": float(state.phi_input),
            "n_contacts": int(table["i"].shape[0]),
            "sliding_fraction": float(table["sliding"].mean()) if table["i"].shape[0] else 0.0,
            **(
                {"rolling_full_fraction": float(table["rolling_full"].mean()) if table["i"].shape[0] else 0.0}
                if "rolling_full" in table
                else {}
            ),
            "shear_modulus_pa": scene.material.shear_modulus,
            "poisson_ratio": scene.material.poisson_ratio,
            "density_kg_m3": scene.material.density,
            "grain_radius_m": scene.material.radius,
        }
    )
    columns = ("i", "j", "shift", "overlap", "fn", "ft", "sliding", "rolling_torque", "rolling_full")
    contacts = {key: table[key] for key in columns if key in table}
    pdata = {"rattler": rattler, "force_residual": force_res, "torque_residual": torque_res, "z_mech": z_mech}
    if engine.grav:  # floor and lid contacts, per grain (the contact table holds grain pairs only)
        pdata.update(engine.wall_table())
        info["n_wall_contacts"] = int(pdata["wall_contact"].sum())
    info.update(state.compression.info(scene.material.shear_modulus))
    pos = back(engine.x)
    if engine.grav:
        pos[:, 2] = np.clip(pos[:, 2], 0.0, np.nextafter(engine.box[2], 0.0))
    vel = back(engine.v) * (1.0 / engine.tau_s)
    return Packing(
        pos,
        back(engine.R),
        engine.box,
        velocities=vel,
        info=info,
        particle_data=pdata,
        contacts=contacts,
        contacts_attrs={
            "mu": float(mu),
            "force_unit": "N",
            "overlap_unit": "input length unit",
            "convention": "fn, ft: force on j from i; x_j + shift*L - x_i = r_ij",
        },
    )
