"""The relaxer's state object and stepping (jax-md/HOOMD style: state + step).

:class:`Engine` holds every array of a running relaxation in reduced units
(see :mod:`relax.material`): positions in the input packing's length unit,
masses in ρℓ³, forces in Gℓ², time in τ = ℓ√(ρ/G).  ``Engine.step(n)`` advances
n time steps with the kernel compiled for the scene's effect set;
``Engine.evaluate()`` returns the per-contact force network (built by
:mod:`relax._engine_tables`).  Checkpointing is "write the state" (:mod:`relax.checkpoint`).

Array shapes (N grains, M neighbour-list capacity)
--------------------------------------------------
x, v, f : (N, 3)            positions, velocities, net contact (+gravity) force
w, tq   : (N, 3) or (0, 3)  angular velocity and torque (only if grains rotate)
hist    : (M, 3), (M, 6) or (0, 3)  Mindlin tangential displacement (only with friction), then
          the rolling angle (rolling model "spring")
hw      : (N, 2, 2), (N, 2, 4) or (0, 2, 2)  the same for the floor and lid contacts (friction with
          gravity walls): the Mindlin displacement (x, y), then the rolling angle (x, y; model "spring")
"""

from __future__ import annotations

import math
import time

import numpy as np

from . import _engine_tables
from . import _kernels_step as K
from ._engine_prm import parameter_vector
from ._kernels_neighbors import build_half_list, remap_history, wrap_into
from .effects import NORMAL_DAMPING, rolling_dashpot, rolling_spring, rotates


def spatial_order(positions, radii, box) -> np.ndarray:
    """A permutation that sorts grains by cell (cells about one diameter wide, x slowest).

    :func:`hardpack.geometry.spatial_order` with the neighbour list's "fraction" cell rule.
    """
    from hardpack import geometry

    box = np.asarray(box, dtype=np.float64)
    nc = geometry.cell_counts(box, 2.0 * float(np.max(radii)))
    # np.mod, not geometry.wrap: a coordinate a rounding step below 0 comes out as L and is
    # clamped into the last cell (wrap would put it into cell 0); this order is the one of
    # earlier versions, and with it every relaxation's bits
    return geometry.spatial_order(np.mod(positions, box), box, nc, rule="fraction")


class Engine:
    """Arrays and kernel of one relaxation.

    Parameters
    ----------
    positions : ndarray (N, 3)
        Length unit of the input packing.
    radii : ndarray (N,)
    box : ndarray (3,)
    effects : frozenset of str
    params : dict
        Scene parameters in SI (``Scene.params``) plus ``mu``.
    material : relax.material.Material
    length_scale_m : float
        Metres per length unit.
    threads : int
        Threads of the step kernel (≥ 1, within numba's pool; see :mod:`relax._threads`).
        1 runs the serial kernel; more run the multi-threaded one, whose results are the
        serial kernel's bit for bit, so the number is not part of the state.
    adapt_threads : bool
        With ``threads`` ≥ 2: choose one thread or ``threads`` call by call from the measured
        wall time per step (:class:`relax._threads.ThreadTuner`; same bits either way).
    """

    def __init__(
        self,
        positions,
        radii,
        box,
        effects,
        params,
        material,
        length_scale_m,
        mu: float,
        sort: bool = False,
        threads: int = 1,
        adapt_threads: bool = False,
    ):
        self.effects = frozenset(effects)
        n = positions.shape[0]
        # optional spatial ordering of the grains (cells of one diameter, like LAMMPS' atom sorting):
        # neighbours sit close in memory, which matters from N ~ 10^4 on.  ``order[k]`` is the
        # input index of internal grain k; outputs are mapped back with :meth:`to_input_order`.
        self.order = spatial_order(positions, radii, box) if sort else np.arange(n)
        positions = np.asarray(positions)[self.order]
        radii = np.asarray(radii)[self.order]
        self.roll = "rolling" in self.effects
        #: the rolling resistance: 1 the elastic–plastic spring (a rolling angle per contact),
        #: 2 the spring with its dashpot, 0 neither
        dashpot = rolling_dashpot(self.effects, params)
        self.rspr = (2 if dashpot else 1) if rolling_spring(self.effects, params) else 0
        # the spring model keeps the tangential history even at μ = 0 (a zero Coulomb cap)
        self.fric = "friction" in self.effects and (mu > 0 or self.rspr)
        #: history columns per list entry: Mindlin displacement (3), and the rolling angle (3)
        self.hist_width = 6 if self.rspr else 3
        self.rot = rotates(self.effects) and (self.fric or self.roll)
        self.grav = "gravity" in self.effects
        self.servo = "pressure" in self.effects
        self.n = n
        self.material = material
        self.length_scale_m = float(length_scale_m)
        self.tau_s = material.time_unit_s(self.length_scale_m)
        self.force_n = material.force_unit_n(self.length_scale_m)
        self.stress_pa = material.shear_modulus
        self.energy_j = self.force_n * self.length_scale_m
        self.mu = float(mu)
        self.R = np.ascontiguousarray(radii, dtype=np.float64)
        mass = 4.0 / 3.0 * math.pi * self.R**3
        self.mass = mass
        self.inv_m = 1.0 / mass
        self.sq_inv_m = np.sqrt(self.inv_m)  # for the Gershgorin row sums of the pair loop
        self.x = np.ascontiguousarray(positions, dtype=np.float64).copy()
        self.v = np.zeros((n, 3))
        self.f = np.zeros((n, 3))
        self.stiff = np.zeros(n)
        if self.rot:
            self.w = np.zeros((n, 3))
            self.tq = np.zeros((n, 3))
            self.inv_I = 1.0 / (0.4 * mass * self.R**2)
        else:  # a frictionless scene stores and integrates no rotations
            self.w = np.zeros((0, 3))
            self.tq = np.zeros((0, 3))
            self.inv_I = np.zeros(0)
        self.box = np.array(box, dtype=np.float64)
        self.box_ref = self.box.copy()
        self.xref = self.x.copy()
        self.periodic = np.array([True, True, not self.grav])
        self.skin = float(params.get("protocol.skin", 0.1)) * 2.0 * float(self.R.mean())
        cap = max(16, int(8 * n))
        self.start = np.zeros(n + 1, np.int64)
        self.nbj = np.zeros(cap, np.int64)
        self.nbs = np.zeros((cap, 3), np.int32)
        self.hist = np.zeros((cap, self.hist_width)) if self.fric else np.zeros((0, 3))
        self.hw = np.zeros((n, 2, 4 if self.rspr else 2)) if (self.fric and self.grav) else np.zeros((0, 2, 2))
        self.stats = np.zeros(K.N_STATS)
        self.prm = parameter_vector(self, params)
        self.threads = 1
        self._kernel_args = (
            self.fric,
            self.roll,
            self.rspr,
            NORMAL_DAMPING[params.get("effects.hertz.damping", "none")],
            "background_damping" in self.effects,
            "local_damping" in self.effects,
            self.servo,
            self.grav,
            "fire" in self.effects,
        )
        self.set_threads(threads, adapt=adapt_threads)
        self.steps = 0
        #: steps this engine ran on more than one thread
        self.steps_multithreaded = 0
        self.rebuild()
        self._empty3 = np.zeros((0, 3))
        self._empty1 = np.zeros(0)
        self._emptyb = np.zeros(0, np.bool_)
        self._emptyw = np.zeros((0, 2, 6))
        self.rec_w = self._emptyw
        self.step(0)

    def set_threads(self, threads: int, adapt: bool = False) -> None:
        """Run the following steps on ``threads`` threads (1: the serial kernel); the results do not change.

        With ``adapt`` (and ``threads`` ≥ 2) each call of :meth:`step` runs on one thread or
        ``threads``, whichever the :class:`relax._threads.ThreadTuner` measured faster.
        """
        if isinstance(threads, bool) or int(threads) != threads or threads < 1:
            raise ValueError(f"threads: expected an integer >= 1, got {threads!r}")
        from ._threads import ThreadTuner, numba_pool

        threads = min(int(threads), numba_pool())
        self.threads = threads
        #: blocks of the multi-threaded pair loop (one per thread; any number gives the same bits)
        self.blocks = threads
        self.kernel = K.make_chunk(*self._kernel_args, par=threads > 1)
        #: with ``adapt``: the tuner choosing the threads of each call (else None)
        self.tuner = ThreadTuner(threads) if adapt and threads > 1 else None
        self._reset_split()

    def _reset_split(self) -> None:
        """Equal blocks for the multi-threaded kernel (``split``: fractions of N; ``tcyc``: ticks per block)."""
        #: the multi-threaded kernel's blocks, as fractions of N, balanced between calls (:meth:`_balance`)
        self.split = np.arange(self.blocks + 1) / self.blocks
        self.tcyc = np.zeros(self.blocks)

    def _balance(self) -> None:
        """Move the block boundaries so that every block takes the same time on its thread.

        A thread's block gets the fraction of N its measured speed (fraction / ticks, the
        kernel's time-stamp counts of the call just made) asks for, half-way from the old one
        (damping), at least a quarter of an equal share.  Threads are not equally fast on a
        shared or virtual machine: one vCPU of this 2-core VM ran a compute loop 1.8× slower than
        the other, the slower one changing from minute to minute, and on a workstation P and E
        cores differ.  Any split gives the same bits (every sum keeps the serial order whatever
        the blocks: see ``relax/_tpl_ppairs.py``), so the clock moves the boundaries and nothing else.
        """
        t = self.tcyc
        if t.shape[0] < 2 or not np.all(t > 0):
            t[:] = 0.0
            return
        width = np.diff(self.split)
        speed = width / t
        new = 0.5 * width + 0.5 * speed / speed.sum()
        new = np.maximum(new, 0.25 / t.shape[0])
        new /= new.sum()
        split = np.zeros(t.shape[0] + 1)
        split[1:] = np.cumsum(new)
        split[-1] = 1.0
        self.split = split
        t[:] = 0.0

    # --------------------------------------------------------------- lists
    def rebuild(self) -> None:
        """Wrap positions and rebuild the neighbour list, keeping tangential history."""
        xw = np.empty_like(self.x)
        wrap_into(self.x, self.box, self.periodic, xw)
        while True:
            cap = self.nbj.shape[0]
            st = np.zeros(self.n + 1, np.int64)
            j2 = np.zeros(cap, np.int64)
            s2 = np.zeros((cap, 3), np.int32)
            need = build_half_list(xw, self.R, self.box, self.periodic, self.skin, st, j2, s2)
            if need <= cap:
                break
            self._grow(int(need * 1.3) + 16)
        if self.fric:
            h2 = np.zeros((cap, self.hist_width))
            remap_history(self.start, self.nbj, self.hist, st, j2, h2)
            self.hist = h2
        self.start, self.nbj, self.nbs = st, j2, s2
        self.x[:] = xw
        self.xref[:] = xw
        self.box_ref[:] = self.box

    def _grow(self, cap: int) -> None:
        m = self.nbj.shape[0]
        nbj = np.zeros(cap, np.int64)
        nbs = np.zeros((cap, 3), np.int32)
        nbj[:m] = self.nbj
        nbs[:m] = self.nbs
        self.nbj, self.nbs = nbj, nbs
        if self.fric:
            h = np.zeros((cap, self.hist_width))
            h[:m] = self.hist
            self.hist = h

    # ---------------------------------------------------------------- step
    def step(self, nsteps: int, record: bool = False):
        """Advance ``nsteps`` time steps; with ``record`` fill the contact table at the end.

        One call is one *chunk*: the kernel evaluates the forces at the start
        of the chunk (with a zero tangential increment) and after every step,
        so a chunk boundary evaluates the forces of the same state twice.  For
        frictionless grains the second evaluation gives the same bits; with
        friction it projects the tangential springs onto the tangent plane once
        more (an approximate, not idempotent, projection) and re-applies the
        Coulomb cap, which changes the history in its last bits.  The
        trajectory therefore depends on where the chunk boundaries fall, and
        :func:`relax.run` places them at fixed step counts.

        Raises
        ------
        FloatingPointError
            If a non-finite velocity appears (a blow-up); the state is then
            not written anywhere.
        """
        done0 = self.stats[K.S_STEPS]
        target = done0 + nsteps
        threads = self.tuner.choose() if self.tuner is not None else self.threads
        kernel = self.kernel if threads == self.threads else K.make_chunk(*self._kernel_args, par=threads > 1)
        t0 = time.perf_counter()
        while True:
            remaining = int(target - self.stats[K.S_STEPS])
            if record:
                cap = self.nbj.shape[0]
                self.rec_fn = np.zeros((cap, 3))
                self.rec_ft = np.zeros((cap, 3))
                self.rec_ov = np.zeros(cap)
                self.rec_slide = np.zeros(cap, np.bool_)
                self.rec_on = np.zeros(cap, np.bool_)
                self.rec_w = np.zeros((self.n, 2, 10 if self.roll else 6)) if self.grav else self._emptyw
                self.rec_mr = np.zeros((cap, 3)) if self.roll else self._empty3
                self.rec_rfull = np.zeros(cap, np.bool_) if self.roll else self._emptyb
                rec = K.Records(
                    self.rec_fn,
                    self.rec_ft,
                    self.rec_ov,
                    self.rec_slide,
                    self.rec_on,
                    self.rec_w,
                    self.rec_mr,
                    self.rec_rfull,
                )
            else:
                e3, e1, eb = self._empty3, self._empty1, self._emptyb
                rec = K.Records(e3, e3, e1, eb, eb, self._emptyw, e3, eb)
            # the tuples are made per call: a rebuild or an overflow replaces the list's arrays
            args = (
                K.Grains(self.R, self.inv_m, self.sq_inv_m, self.inv_I),
                K.Motion(self.x, self.v, self.w, self.f, self.tq, self.stiff, self.hw, self.box),
                K.NeighbourList(self.start, self.nbj, self.nbs, self.hist, self.xref, self.box_ref, self.periodic),
                self.prm,
                self.stats,
                rec,
                remaining,
                record,
            )
            if threads > 1:
                from ._threads import numba_threads

                with numba_threads(threads):
                    code = kernel(*args, self.split, self.tcyc)
                if code == K.OK:
                    self._balance()
            else:
                code = kernel(*args)
            if code == K.OK:
                done = int(self.stats[K.S_STEPS] - done0)
                if threads > 1:
                    self.steps_multithreaded += done
                if self.tuner is not None:
                    # wall time chooses the threads of later calls, never what they compute (same bits)
                    self.tuner.report(threads, time.perf_counter() - t0, done)
                break
            if code == K.OVERFLOW:
                self._grow(int(self.stats[K.S_NEED] * 1.3) + 16)
                continue
            raise FloatingPointError(
                f"relax: non-finite velocity at step {int(self.stats[K.S_STEPS])} (time step {self.dt_red:.3g} τ); "
                "lower timestep.fraction or add damping"
            )
        self.steps = int(self.stats[K.S_STEPS])

    # ----------------------------------------------- driver-facing properties
    # Named access to the kernel's parameter vector ``prm`` and statistics ``stats`` (the slots of
    # relax._kernels_step): the driver, the compression controller, tests and benchmarks use these,
    # never the slot indices.  Reduced units (relax.units): time τ, stress G, length ℓ.
    @property
    def pressure_target_red(self) -> float:
        """Target pressure P_t of the servo (reduced, G); the controller changes it between stages."""
        return float(self.prm[K.P_PT])

    @pressure_target_red.setter
    def pressure_target_red(self, value: float) -> None:
        self.prm[K.P_PT] = value

    @property
    def strain_rate_cap_red(self) -> float:
        """Cap ε̇_max of the servo's strain rate |ε̇| (reduced, 1/τ); set by the compression controller."""
        return float(self.prm[K.P_EDOT])

    @strain_rate_cap_red.setter
    def strain_rate_cap_red(self, value: float) -> None:
        self.prm[K.P_EDOT] = value

    @property
    def dt_red(self) -> float:
        """The time step of the last step (reduced, τ): the Gershgorin bound times the fraction, capped."""
        return float(self.prm[K.P_DT])

    @property
    def dt_max_red(self) -> float:
        """Cap of the adaptive time step (reduced, τ)."""
        return float(self.prm[K.P_DTMAX])

    @dt_max_red.setter
    def dt_max_red(self, value: float) -> None:
        self.prm[K.P_DTMAX] = value

    @property
    def timestep_fraction(self) -> float:
        """The time step as a fraction of the stability bound 2/max_i ω_i (dimensionless)."""
        return float(self.prm[K.P_FRAC])

    @timestep_fraction.setter
    def timestep_fraction(self, value: float) -> None:
        self.prm[K.P_FRAC] = value

    @property
    def pending_dt_red(self) -> float:
        """The time step whose tangential increment the next force evaluation applies (reduced, τ; 0 at a start)."""
        return float(self.prm[K.P_PENDING])

    @pending_dt_red.setter
    def pending_dt_red(self, value: float) -> None:
        self.prm[K.P_PENDING] = value

    @property
    def time_red(self) -> float:
        """Simulated time since the start (reduced, τ; times ``tau_s`` for seconds)."""
        return float(self.prm[K.P_TIME])

    @property
    def gravity_red(self) -> float:
        """Gravitational acceleration g (reduced, ℓ/τ²; 0 without gravity)."""
        return float(self.prm[K.P_G])

    @property
    def n_contacts(self) -> int:
        """Grain-grain contacts at the last force evaluation (wall contacts not counted)."""
        return int(self.stats[K.S_NC])

    @property
    def n_wall_contacts(self) -> int:
        """Grain-wall contacts (floor and lid) at the last force evaluation (0 without gravity)."""
        return int(self.stats[K.S_NWALL])

    @property
    def n_rebuilds(self) -> int:
        """Neighbour-list rebuilds inside the kernel since the start (Python-side rebuilds not counted)."""
        return int(self.stats[K.S_NBUILD])

    @property
    def max_overlap(self) -> float:
        """Largest relative overlap δ/(R_i + R_j) at the last force evaluation (dimensionless)."""
        return float(self.stats[K.S_MAXOV])

    @property
    def strain_rate_red(self) -> float:
        """The servo's strain rate ε̇ of the last step (reduced, 1/τ; > 0 expands the box)."""
        return float(self.stats[K.S_EDOT])

    # ------------------------------------------------------------ measures
    @property
    def pressure_red(self) -> float:
        """Contact pressure Σ F_n r / (3V) at the last force evaluation (reduced, G)."""
        return float(self.stats[K.S_P])

    @property
    def mean_fn_red(self) -> float:
        nc = self.stats[K.S_NC]
        return float(self.stats[K.S_SUMFN] / nc) if nc > 0 else 0.0

    def kinetic_energy_red(self, in_contact_only: bool = False) -> float:
        """Kinetic energy (translation + rotation), reduced units.

        With ``in_contact_only`` only grains touching something at the last
        force evaluation count: a rattler without contacts flies freely through
        its cage and carries no information about static equilibrium.
        """
        sel = (self.stiff > 0.0) if in_contact_only else slice(None)
        ke = 0.5 * float(np.sum(self.mass[sel, None] * self.v[sel] ** 2))
        if self.rot:
            ke += 0.5 * float(np.sum((1.0 / self.inv_I)[sel, None] * self.w[sel] ** 2))
        return ke

    def force_ratio(self) -> float:
        """max_i |F_i| / ⟨f_n⟩ (and the torque analogue max_i |τ_i| / (⟨f_n⟩ ⟨R⟩)); inf without contacts."""
        mf = self.mean_fn_red
        if mf <= 0.0:
            return math.inf
        r = float(np.sqrt(np.max(np.einsum("ij,ij->i", self.f, self.f)))) / mf
        if self.rot:
            t = float(np.sqrt(np.max(np.einsum("ij,ij->i", self.tq, self.tq)))) / (mf * float(self.R.mean()))
            r = max(r, t)
        return r

    @property
    def phi(self) -> float:
        return float(4.0 / 3.0 * math.pi * np.sum(self.R**3) / np.prod(self.box))

    def evaluate(self) -> dict:
        """Rebuild the list on wrapped positions, evaluate forces and return the contact table.

        Returns
        -------
        dict
            ``i, j`` (int64), ``shift`` (M,3 int32; x_j + shift·L − x_i is the
            separation), ``overlap`` (M, length unit), ``fn`` (M,3, N: normal
            force on j from i), ``ft`` (M,3, N: tangential force on j from i),
            ``sliding`` (M, bool), ``rij`` (M,3, length unit).
        """
        self.rebuild()
        self.step(0, record=True)
        return _engine_tables.contact_table(self)

    def wall_table(self) -> dict:
        """Per-grain contacts with the gravity walls at the last :meth:`evaluate` (input order).

        Column 0 of each array is the floor (z = 0), column 1 the lid (z = L_z).

        Returns
        -------
        dict
            ``wall_contact`` (N, 2) bool, ``wall_overlap`` (N, 2, length unit),
            ``wall_fn`` and ``wall_ft`` (N, 2, 3, N: normal and tangential force on
            the grain from the wall), ``wall_sliding`` (N, 2) bool (|F_t| = μ F_n); with
            rolling resistance ``wall_rolling_torque`` (N, 2, 3, N·m, on the grain) and
            ``wall_rolling_full`` (N, 2) bool (|M_r| = μ_r R F_n).

        Raises
        ------
        ValueError
            Without gravity walls, or before the first :meth:`evaluate`.
        """
        return _engine_tables.wall_table(self)

    def to_input_order(self, arr: np.ndarray) -> np.ndarray:
        """Per-grain array (internal order) -> input order."""
        out = np.empty_like(arr)
        out[self.order] = arr
        return out

    # --------------------------------------------------------- state i/o
    def state_arrays(self) -> dict:
        """Everything needed to continue exactly (for checkpoints): the neighbour list is kept as is.

        Besides the integrated state (positions, velocities, spins, box, tangential
        history, neighbour list, ``prm`` with the pending half step and ``stats``,
        whose ``S_STEPS`` is the step count) this holds the forces, torques and
        Gershgorin row sums of the last force evaluation: the stop criteria read
        them at a chunk boundary, and recomputing them would need another force
        evaluation, which with friction changes the tangential history in its
        last bits (see :meth:`step`).
        """
        m = int(self.start[-1])
        out = {
            "x": self.x,
            "v": self.v,
            "w": self.w,
            "box": self.box,
            "prm": self.prm,
            "stats": self.stats,
            "box_ref": self.box_ref,
            "xref": self.xref,
            "start": self.start,
            "nbj": self.nbj[:m],
            "nbs": self.nbs[:m],
            "f": self.f,
            "tq": self.tq,
            "stiff": self.stiff,
        }
        if self.fric:
            out["hist"] = self.hist[:m]
        if self.hw.shape[0]:
            out["hw"] = self.hw
        return {k: np.array(v) for k, v in out.items()}

    def load_state(self, s: dict) -> None:
        """Restore :meth:`state_arrays` output (same N and effect set); the run continues exactly."""
        if s["x"].shape != self.x.shape:
            raise ValueError(f"checkpoint: has {s['x'].shape[0]} grains, the run has {self.n}")
        if self.fric != ("hist" in s):
            raise ValueError("checkpoint: written with another friction setting")
        if self.fric and s["hist"].shape[1] != self.hist_width:
            raise ValueError("checkpoint: written with another rolling resistance model (effects.rolling.model)")
        missing = [k for k in ("f", "tq", "stiff") if k not in s]
        if missing:
            raise ValueError(
                f"checkpoint: no {', '.join(missing)} (written by an older coordinon version); "
                "delete it and run without resume"
            )
        prm = s["prm"]
        if prm.shape == (K.N_PRM_BEFORE_ETAR,):  # written before the rolling dashpot's slot (appended)
            prm = np.concatenate([prm, self.prm[K.N_PRM_BEFORE_ETAR :]])
        s = {**s, "prm": prm}
        for name in ("prm", "stats"):  # their lengths change with the kernels' slots
            if s[name].shape != getattr(self, name).shape:
                raise ValueError(
                    f"checkpoint: {name} of {s[name].shape[0]} entries, written by another coordinon version"
                )
        for name in ("x", "v", "box", "prm", "stats", "box_ref", "xref", "f", "stiff"):
            getattr(self, name)[:] = s[name]
        if self.rot:
            self.w[:] = s["w"]
            self.tq[:] = s["tq"]
        m = s["nbj"].shape[0]
        cap = max(self.nbj.shape[0], m + 16)
        self.start = np.array(s["start"], np.int64)
        self.nbj = np.zeros(cap, np.int64)
        self.nbj[:m] = s["nbj"]
        self.nbs = np.zeros((cap, 3), np.int32)
        self.nbs[:m] = s["nbs"]
        if self.fric:
            self.hist = np.zeros((cap, self.hist_width))
            self.hist[:m] = s["hist"]
        if self.hw.shape[0]:
            if s["hw"].shape != self.hw.shape:
                raise ValueError(
                    "checkpoint: wall history written with another rolling resistance model (effects.rolling.model)"
                )
            self.hw[:] = s["hw"]
        self.steps = int(self.stats[K.S_STEPS])
