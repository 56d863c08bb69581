"""Benchmark of the relax kernels against LAMMPS (same packing, same contact law, one core).

Usage::

    .venv/bin/python benchmarks/bench_relax.py            # step cost, N = 10^3 and 10^4
    .venv/bin/python benchmarks/bench_relax.py --long     # + wall time to force balance, N = 10^4, μ = 0.1
    .venv/bin/python benchmarks/bench_relax.py --quick    # N = 10^3 only, fewer steps
    .venv/bin/python benchmarks/bench_relax.py --force-balance-only   # only the --long part
    .venv/bin/python benchmarks/bench_relax.py --threads       # threads 1 and 2 beside LAMMPS mpirun -np 1/2
    .venv/bin/python benchmarks/bench_relax.py --tuner         # threads=None's tuner, quiet and loaded
    .venv/bin/python benchmarks/bench_relax.py --rolling       # step cost of each rolling model, N = 10^4
    .venv/bin/python benchmarks/bench_relax.py --packing big.h5 --steps 100 -o results/relax_n1e6.json
                                                               # relax alone on any packing file

What it measures
----------------
1. Particle-steps per second (N × steps / CPU time of the process; the
   machine is shared, so CPU time is the robust measure -- wall-clock rates
   are recorded too) of a dense packing at
   φ ≈ 0.64: an LS packing (data_small/ls_n1000_s1.h5 for N = 10^3;
   ``hardpack.generate(n=10000, seed=1)`` for N = 10^4) with every radius
   inflated by 0.1 % so that ~6 contacts per grain carry force, zero start
   velocity, no background damping, Hertz with Tsuji damping (e = 0.5),
   Mindlin friction μ = 0.5 (or μ = 0), glass-bead material, the same fixed
   time step in both codes.
   - relax: the kernel compiled for the effect set {hertz, friction} or {hertz};
   - LAMMPS ``pair_style granular`` ``hertz/material E e ν tangential mindlin
     NULL 1.0 μ damping tsuji`` with ``fix nve/sphere`` (μ = 0: ``tangential
     linear_nohistory 1.0 0``);
   - LAMMPS legacy ``pair_style gran/hertz/history`` (k_n = 4/3 E*, k_t = 2/7 k_n).
   A user compares relax with LAMMPS at the same N and μ; the reference on this
   machine class is LAMMPS ≈ 3.5e6 (granular, μ = 0.5), ≈ 7e6 (legacy).
2. ``--long``: wall time for relax.run to reach static equilibrium for N = 10^4
   on the RCP line (from the LS packing) and the RLP line (random start), μ = 0.1.

3. ``--threads``: the multi-threaded kernel (docs/relax.md, "Threads") at N = 10^4
   (the vendored packing-generation packing, tests/data) and N = 10^5 (data_small's
   LS N = 1000 packing tiled 5 x 5 x 4), mu = 0 and 0.5, radii x 1.001 as above: relax
   with 1 and 2 threads alternating in one process (segments of the same engines, the
   median rate of each), LAMMPS (granular and legacy) under ``mpirun -np 1`` and
   ``-np 2``.  Rates are per **wall** second here (threads are about wall time); CPU
   seconds are in the JSON.  Written to ``benchmarks/results/relax_threads.json`` (``-o`` another
   file; ``--no-lammps`` relax alone; ``--packing FILE`` the same table on any packing, e.g. the
   N = 10^6 LS jam).  Every row also carries the machine's own 2-thread gain
   in the same minutes (``ceiling``: a compute-bound ``prange`` loop with no memory traffic,
   timed on 1 and 2 threads in each round), the bound that relax's gain is judged against on a
   shared or virtual machine; ``ceiling_throughput`` is the same with independent vector
   multiply-adds, which (unlike the latency-bound chain) feel a busy hyperthread beside a vCPU.
4. ``--tuner``: ``threads=None`` (one thread or two, chosen call by call from wall time) beside
   fixed 1 and 2 threads at N = 10^4, μ = 0 and 0.5, on the quiet machine and beside a busy
   process the script starts (``benchmarks/results/relax_thread_tuner.json``).

5. ``--rolling``: the step cost of each rolling-resistance model on the N = 10^4 packing of
   ``--threads`` (μ = 0.5, μ_r = 0.03, one thread): none, the constant torque, the spring, the
   spring with its dashpot (η_r = 0.3), each its own compiled kernel, in alternating segments;
   per CPU second, with the ratio to the kernel without rolling resistance
   (``benchmarks/results/relax_rolling.json``).  A user compares what each effect costs.

Results: a table on stdout and ``benchmarks/results/relax.json`` (with the
machine, its load average -- other jobs share this 2-core machine -- and the
compile time of the kernels).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

if "--threads" not in sys.argv and "--tuner" not in sys.argv:
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
from _machine import machine  # noqa: E402  (benchmarks/_machine.py: the machine record of every benchmark JSON)

from hardpack import read  # noqa: E402
from hardpack.atomic import atomic_path  # noqa: E402
from hardpack.export import write_lammps_data  # noqa: E402
from hardpack.packing import Packing  # noqa: E402
from relax.material import Material  # noqa: E402

MAT = Material()
E_RESTITUTION = 0.5


def packing(n: int) -> Packing:
    if n == 1000:
        p = read(ROOT / "data_small" / "ls_n1000_s1.h5")
    else:
        cache = Path(tempfile.gettempdir()) / f"coordinon_bench_ls_n{n}_s1.h5"
        if cache.is_file():
            p = read(cache)
        else:
            import hardpack

            print(f"# making the LS packing N={n} (hardpack.generate, seed 1) ...", file=sys.stderr)
            p = hardpack.generate(n=n, seed=1, progress=False)
            p.write(cache)
    return Packing(p.positions, p.radii * 1.001, p.box)


def _bench_engine(
    p: Packing, mu: float, dt_red: float, threads: int = 1, adapt: bool = False, rolling: dict | None = None
):
    """The benchmarks' engine: Tsuji-damped Hertz (+ Mindlin at μ > 0; + rolling resistance with the
    ``rolling`` parameters), at the fixed time step ``dt_red``."""
    from relax import _kernels_step as K
    from relax.engine import Engine

    eff = frozenset({"hertz", "friction"} if mu > 0 else {"hertz"}) | ({"rolling"} if rolling else set())
    params = {
        "effects.hertz.damping": "tsuji",
        "effects.hertz.restitution": E_RESTITUTION,
        "effects.friction.tangential_damping": 1.0,
        "timestep.fraction": 0.5,
        "protocol.skin": 0.1,
        **(rolling or {}),
    }
    ell = MAT.length_scale_m(float(p.radii.mean()))
    e = Engine(p.positions, p.radii, p.box, eff, params, MAT, ell, mu, sort=True, threads=threads, adapt_threads=adapt)
    e.prm[K.P_DTMAX] = dt_red
    e.prm[K.P_FRAC] = 1e6
    return e


def _ceiling_kernel():
    """A compute-bound ``prange`` loop (a dependent chain of square roots per element, no memory
    traffic): what numba's threads give on this machine when nothing in the code limits them."""
    from numba import njit, prange

    @njit(parallel=True, cache=True)
    def chain(a, reps):
        out = np.empty_like(a)
        for i in prange(a.shape[0]):
            s = a[i]
            for _ in range(reps):
                s = np.sqrt(s * 1.0000001 + 1.0)
            out[i] = s
        return out

    return chain


def _throughput_kernel():
    """A throughput-bound ``prange`` loop: independent vector multiply-adds on a 4 KB array per
    element of the loop (L1-resident, no memory traffic).  Unlike the square-root chain, which
    leaves a core's execution units idle, it slows down when a vCPU shares its physical core
    with a busy hyperthread of another tenant (seen here: one vCPU 1.8x slower than the other)."""
    from numba import njit, prange

    @njit(parallel=True, fastmath=True, cache=True)
    def fma(a, reps):
        out = np.empty(a.shape[0])
        for t in prange(a.shape[0]):
            x = a[t].copy()
            for _ in range(reps):
                for k in range(x.shape[0]):
                    x[k] = x[k] * 0.999999 + 1e-7
            out[t] = x.sum()
        return out

    return fma


def machine_ceiling_segment(threads: int, chain=None, kind: str = "latency") -> float:
    """Wall seconds of one fixed amount of ceiling work (≈ 0.2 s on one core) on ``threads``:
    :func:`_ceiling_kernel` (``kind="latency"``) or :func:`_throughput_kernel` (``"throughput"``)."""
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        if kind == "latency":
            chain = chain or _ceiling_kernel()
            a = np.linspace(0.5, 1.5, 100_000)
            chain(a, 2)
            t0 = time.perf_counter()
            chain(a, 400)
        else:
            chain = chain or _throughput_kernel()
            a = np.random.default_rng(0).random((4, 512))
            chain(a, 2)
            t0 = time.perf_counter()
            chain(a, 1_000_000)
        return time.perf_counter() - t0
    finally:
        numba.set_num_threads(old)


def vcpu_probe(fma=None) -> dict:
    """Seconds of one thread of :func:`_throughput_kernel` work pinned to each core of the affinity in turn.

    On this VM the two vCPUs are not equally fast (one ran 0.066 s, the other 0.12-0.20 s, which
    one changing from minute to minute); every row carries this probe so that its threads gain
    can be read against the machine's state.  The main thread's affinity is restored afterwards.
    """
    import numba

    fma = fma or _throughput_kernel()
    cores = sorted(os.sched_getaffinity(0))
    a = np.random.default_rng(0).random((1, 512))
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    out = {}
    try:
        for c in cores:
            os.sched_setaffinity(0, {c})
            fma(a, 2)
            t0 = time.perf_counter()
            fma(a, 1_000_000)
            out[str(c)] = time.perf_counter() - t0
    finally:
        os.sched_setaffinity(0, set(cores))
        numba.set_num_threads(old)
    return out


def bench_relax_threads(p: Packing, mu: float, steps: int, dt_red: float, threads=(1, 2), reps: int = 3):
    """Engines with each thread count, stepped in alternating segments; median rates per wall and CPU s.

    Each round also times :func:`machine_ceiling_segment` on 1 and 2 threads, so that every row
    carries the 2-thread gain the machine itself gave in the same minutes (``ceiling``): on a
    shared or virtual machine a second core is not always a whole core.
    """
    from relax import _kernels_step as K

    engines = {}
    for th in threads:
        t0 = time.perf_counter()
        engines[th] = _bench_engine(p, mu, dt_red, th)
        engines[th].step(10)
        engines[th].init_s = time.perf_counter() - t0
    seg = {th: [] for th in threads}
    chain = _ceiling_kernel()
    fma = _throughput_kernel()
    ceil = {th: [] for th in threads}
    ceil_t = {th: [] for th in threads}
    probes = []
    for _ in range(reps):
        for th, e in engines.items():
            t0, c0 = time.perf_counter(), time.process_time()
            e.step(steps)
            seg[th].append((time.perf_counter() - t0, time.process_time() - c0, os.getloadavg()[0]))
        for th in threads:
            ceil[th].append(machine_ceiling_segment(th, chain))
            ceil_t[th].append(machine_ceiling_segment(th, fma, "throughput"))
        probes.append(vcpu_probe(fma))
    ref = engines[threads[0]]
    out = {
        "ceiling": {
            "segments_wall_s": ceil,
            # the machine's own 2-thread gain: median over the rounds of (1-thread time / 2-thread time)
            "gain": float(np.median([a / b for a, b in zip(ceil[threads[0]], ceil[threads[-1]])])),
        },
        # the same with the throughput-bound loop (sensitive to a busy hyperthread beside a vCPU)
        # one thread pinned to each core, once per round (s; equal cores give equal times)
        "vcpu_probe_s": probes,
        "ceiling_throughput": {
            "segments_wall_s": ceil_t,
            "gain": float(np.median([a / b for a, b in zip(ceil_t[threads[0]], ceil_t[threads[-1]])])),
        },
    }
    for th, e in engines.items():
        walls = sorted(w for w, _, _ in seg[th])
        cpus = sorted(c for _, c, _ in seg[th])
        out[th] = {
            "particle_steps_per_wall_s": p.n * steps / walls[len(walls) // 2],
            "particle_steps_per_cpu_s": p.n * steps / cpus[len(cpus) // 2],
            "segments_wall_cpu_load": seg[th],
            "steps_per_segment": steps,
            "threads": e.threads,
            "init_incl_compile_s": e.init_s,
            "contacts": int(e.stats[K.S_NC]),
            "rebuilds": int(e.stats[K.S_NBUILD]),
            "bit_identical_to_threads_1": bool(
                all(np.array_equal(getattr(e, a), getattr(ref, a)) for a in ("x", "v", "w", "f", "tq", "hist", "stats"))
            ),
        }
    return out


def bench_relax(p: Packing, mu: float, steps: int, dt_red: float):
    from relax import _kernels_step as K
    from relax.engine import Engine

    eff = frozenset({"hertz", "friction"} if mu > 0 else {"hertz"})
    params = {
        "effects.hertz.damping": "tsuji",
        "effects.hertz.restitution": E_RESTITUTION,
        "effects.friction.tangential_damping": 1.0,
        "timestep.fraction": 0.5,
        "protocol.skin": 0.1,
    }
    ell = MAT.length_scale_m(float(p.radii.mean()))
    t0 = time.perf_counter()
    e = Engine(p.positions, p.radii, p.box, eff, params, MAT, ell, mu, sort=True)
    t_init = time.perf_counter() - t0
    # fixed time step: dt_max = dt and a fraction so large that the cap always applies
    e.prm[K.P_DTMAX] = dt_red
    e.prm[K.P_FRAC] = 1e6
    e.step(10)
    t0, c0 = time.perf_counter(), time.process_time()
    e.step(steps)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {
        "particle_steps_per_s": p.n * steps / cpu,
        "particle_steps_per_wall_s": p.n * steps / wall,
        "wall_s": wall,
        "cpu_s": cpu,
        "steps": steps,
        "init_incl_compile_s": t_init,
        "contacts": int(e.stats[K.S_NC]),
        "rebuilds": int(e.stats[K.S_NBUILD]),
    }


def _load_lammps():
    venv_lib = Path(sys.prefix) / "lib"
    for name in ("libmpi.so.12", "libmpi.so"):
        if (venv_lib / name).is_file():  # the PyPI 'lammps' wheel links the mpich wheel's libmpi
            ctypes.CDLL(str(venv_lib / name), mode=ctypes.RTLD_GLOBAL)
            break
    import lammps

    return lammps


def bench_lammps(p: Packing, mu: float, steps: int, dt_s: float, style: str):
    try:
        lammps = _load_lammps()
    except Exception as exc:  # noqa: BLE001
        return {"error": f"LAMMPS unavailable: {type(exc).__name__}: {exc}"}
    ell = MAT.length_scale_m(float(p.radii.mean()))
    si = Packing(p.positions * ell, p.radii * ell, p.box * ell)
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "p.data"
        write_lammps_data(si, data, density=MAT.density)
        lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        cmds = lammps_commands(data, mu, dt_s, style, 2 * float(si.radii.mean()))
        for c in cmds:
            lmp.command(c)
        t0, c0 = time.perf_counter(), time.process_time()
        lmp.command(f"run {steps}")
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        natoms = lmp.get_natoms()
        lmp.close()
    return {
        "particle_steps_per_s": natoms * steps / cpu,
        "particle_steps_per_wall_s": natoms * steps / wall,
        "wall_s": wall,
        "cpu_s": cpu,
        "steps": steps,
        "version": str(lammps.__version__) if hasattr(lammps, "__version__") else "?",
    }


def lammps_commands(data: Path, mu: float, dt_s: float, style: str, d: float) -> list[str]:
    E = MAT.young_modulus
    nu = MAT.poisson_ratio
    estar = E / (2 * (1 - nu * nu))
    cmds = [
        "units si",
        "atom_style sphere",
        "boundary p p p",
        "comm_modify vel yes",
        f"read_data {data}",
        f"neighbor {0.1 * d!r} bin",
        "neigh_modify delay 0 every 1 check yes",
    ]
    if style == "granular":
        tang = f"tangential mindlin NULL 1.0 {mu}" if mu > 0 else "tangential linear_nohistory 1.0 0.0"
        cmds += [
            "pair_style granular",
            f"pair_coeff * * hertz/material {E!r} {E_RESTITUTION} {nu} {tang} damping tsuji",
        ]
    else:
        kn = 4.0 / 3.0 * estar
        gamma_n = 1e5  # 1/s: mild viscous normal damping (m_eff γ_n v_n), of little effect on cost
        cmds += [
            f"pair_style gran/hertz/history {kn!r} {2.0 / 7.0 * kn!r} {gamma_n!r} {0.5 * gamma_n!r} {mu} 1",
            "pair_coeff * *",
        ]
    return cmds + ["fix 1 all nve/sphere", f"timestep {dt_s!r}", "thermo 0", "run 10"]


def lammps_worker(argv) -> int:
    """``--lammps-worker DATA MU STEPS DT STYLE D``: one LAMMPS run (under mpirun); rank 0 prints JSON."""
    data, mu, steps, dt_s, style, d = argv[0], float(argv[1]), int(argv[2]), float(argv[3]), argv[4], float(argv[5])
    lammps = _load_lammps()
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    for c in lammps_commands(Path(data), mu, dt_s, style, d):
        lmp.command(c)
    t0, c0 = time.perf_counter(), time.process_time()
    lmp.command(f"run {steps}")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    natoms = lmp.get_natoms()
    rank = lmp.extract_setting("world_rank")
    nprocs = lmp.extract_setting("world_size")
    lmp.close()
    if rank == 0:
        print(
            "LAMMPS-RESULT "
            + json.dumps(
                {
                    "particle_steps_per_wall_s": natoms * steps / wall,
                    "wall_s": wall,
                    "cpu_s_rank0": cpu,
                    "steps": steps,
                    "np": nprocs,
                }
            ),
            flush=True,
        )
    return 0


def bench_lammps_mpi(p: Packing, mu: float, steps: int, dt_s: float, style: str, nprocs: int):
    """LAMMPS under ``mpirun -np nprocs`` (the mpich wheel's mpirun in the venv)."""
    mpirun = Path(sys.prefix) / "bin" / "mpirun"
    if not mpirun.is_file():
        return {"error": f"no {mpirun}"}
    ell = MAT.length_scale_m(float(p.radii.mean()))
    si = Packing(p.positions * ell, p.radii * ell, p.box * ell)
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "p.data"
        write_lammps_data(si, data, density=MAT.density)
        cmd = [
            str(mpirun),
            "-np",
            str(nprocs),
            sys.executable,
            __file__,
            "--lammps-worker",
            str(data),
            repr(mu),
            str(steps),
            repr(dt_s),
            style,
            repr(2 * float(si.radii.mean())),
        ]
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    for line in run.stdout.splitlines():
        if line.startswith("LAMMPS-RESULT "):
            return json.loads(line.split(" ", 1)[1])
    return {"error": f"mpirun exit {run.returncode}: {run.stderr[-500:]}"}


def bench_tuner(n: int = 10000, mu: float = 0.5, calls: int = 20, reps: int = 3) -> dict:
    """``threads=None``'s tuner beside fixed 1 and 2 threads, on a quiet machine and beside a busy process.

    Three engines (1 thread, 2 threads, 2 threads with :class:`relax._threads.ThreadTuner`)
    step in alternating segments of ``calls`` calls of 200 steps (the driver's chunk); the
    second half of the rows runs with a busy-loop process started by this script (another
    job on one of the cores).  Per segment: wall seconds, particle-steps per wall second, and
    the steps the tuner ran on 2 threads.  Fresh engines per condition, so the tuner's
    start-up calls are in the numbers.
    """
    p = threads_packing(n)
    dt_red = time_step_red(p)
    configs = {"1 thread": (1, False), "2 threads": (2, False), "tuner": (2, True)}
    out = {"N": n, "phi": p.packing_fraction, "mu": mu, "calls_per_segment": calls, "steps_per_call": 200}
    for load in ("quiet", "busy process beside"):
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if load != "quiet" else None
        try:
            engines = {k: _bench_engine(p, mu, dt_red, th, adapt) for k, (th, adapt) in configs.items()}
            for e in engines.values():
                e.step(10)
            seg = {k: [] for k in engines}
            for _ in range(reps):
                for k, e in engines.items():
                    mt0 = e.steps_multithreaded
                    t0 = time.perf_counter()
                    for _c in range(calls):
                        e.step(200)
                    wall = time.perf_counter() - t0
                    seg[k].append(
                        {
                            "wall_s": wall,
                            "particle_steps_per_wall_s": n * calls * 200 / wall,
                            "steps_on_2_threads": int(e.steps_multithreaded - mt0),
                            "loadavg_1": os.getloadavg()[0],
                        }
                    )
            ref = engines["1 thread"]
            out[load] = {
                k: {
                    "segments": v,
                    "median_particle_steps_per_wall_s": float(np.median([x["particle_steps_per_wall_s"] for x in v])),
                    "share_on_2_threads": sum(x["steps_on_2_threads"] for x in v) / (reps * calls * 200),
                    "bit_identical_to_1_thread": bool(
                        all(np.array_equal(getattr(engines[k], a), getattr(ref, a)) for a in ("x", "v", "f", "hist"))
                    ),
                }
                for k, v in seg.items()
            }
        finally:
            if hog is not None:
                hog.kill()
                hog.wait()
        r = out[load]
        print(
            f"N={n} mu={mu} {load:20s} "
            + "  ".join(
                f"{k} {r[k]['median_particle_steps_per_wall_s']:.3g} ({r[k]['share_on_2_threads']:.0%} on 2 thr.)"
                for k in r
            )
            + f"  particle-steps/wall s, load {os.getloadavg()[0]:.1f}",
            flush=True,
        )
    return out


def _wait_env() -> dict:
    """libgomp's wait settings in the environment (relax sets ``GOMP_SPINCOUNT`` where neither is set)."""
    return {k: os.environ.get(k) for k in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}


def threads_packing(n: int, given: Packing | None = None) -> Packing:
    """The packing of the ``--threads`` table at ``n`` (radii × 1.001), or ``given`` (radii × 1.001)."""
    if given is not None:
        p = given
    elif n == 10000:
        from hardpack.export import read_xyzd

        p = read_xyzd(ROOT / "tests" / "data" / "packing-generation-n10000" / "packing.xyzd", diameter=1.0)
    elif n == 100000:
        q = read(ROOT / "data_small" / "ls_n1000_s1.h5")
        reps = np.array([5, 5, 4])
        offs = np.stack(np.meshgrid(*[np.arange(r) for r in reps], indexing="ij"), -1).reshape(-1, 3)
        pos = (np.mod(q.positions, q.box)[None] + (offs * q.box)[:, None]).reshape(-1, 3)
        p = Packing(pos, np.tile(q.radii, len(offs)), q.box * reps)
    else:
        raise ValueError(f"--threads: N = {n}: only 10000 and 100000")
    return Packing(p.positions, p.radii * 1.001, p.box)


def mu_rows(n: int, p: Packing, timings, line) -> list[dict]:
    """One row per μ in (0, 0.5) at the common fixed time step of ``p``, each printed as it is done.

    Parameters
    ----------
    n : int
        The size asked for (the row's ``N``).
    p : Packing
        Its packing (radii already inflated).
    timings : callable
        ``timings(mu, dt_red, dt_s)`` -> dict of the timings (relax, LAMMPS), merged into the row
        between ``dt_s`` and ``loadavg_1``; ``dt_red`` in τ, ``dt_s`` in s.
    line : callable
        ``line(row)`` -> the table line printed for the row.

    Returns
    -------
    list of dict
        Keys ``N, phi, mu, dt_s``, those of ``timings``, ``loadavg_1``.
    """
    dt_red = time_step_red(p)
    dt_s = dt_red * MAT.time_unit_s(MAT.length_scale_m(float(p.radii.mean())))
    rows = []
    for mu in (0.0, 0.5):
        timed = timings(mu, dt_red, dt_s)
        row = {"N": n, "phi": p.packing_fraction, "mu": mu, "dt_s": dt_s, **timed, "loadavg_1": os.getloadavg()[0]}
        rows.append(row)
        print(line(row), flush=True)
    return rows


def _probe_text(probes: list) -> str:
    """The median seconds of :func:`vcpu_probe` per core, "a / b"."""
    return " / ".join(f"{np.median([q[c] for q in probes]):.3f}" for c in probes[0])


def threads_table(sizes, reps: int, lammps: bool = True, given: Packing | None = None) -> dict:
    f = lambda d: f"{d['particle_steps_per_wall_s']:.3g}" if "particle_steps_per_wall_s" in d else "n/a"  # noqa: E731

    def line(row):
        r, lmp = row["relax"], row["lammps"]
        return (
            f"N={row['N']:6d} mu={row['mu']:3.1f}  relax 1 thread {f(r[1]):>9}  2 threads {f(r[2]):>9} "
            f"(x{r[2]['particle_steps_per_wall_s'] / r[1]['particle_steps_per_wall_s']:.2f}; machine ceiling "
            f"x{r['ceiling']['gain']:.2f} latency / x{r['ceiling_throughput']['gain']:.2f} throughput; one thread "
            f"pinned per core {_probe_text(r['vcpu_probe_s'])} s; bits equal {r[2]['bit_identical_to_threads_1']})  "
            f"LAMMPS granular np1 {f(lmp['granular_np1'])} "
            f"np2 {f(lmp['granular_np2'])}  legacy np1 {f(lmp['legacy_np1'])} np2 {f(lmp['legacy_np2'])}  "
            f"particle-steps/wall s (load {os.getloadavg()[0]:.1f})"
        )

    rows = []
    for n in sizes:
        p = threads_packing(n, given)
        steps = max(100, int(2e7 / n))

        def timings(mu, dt_red, dt_s, p=p, steps=steps):
            r = bench_relax_threads(p, mu, steps, dt_red, reps=reps)
            lmp = {
                f"{style}_np{k}": {} if not lammps else bench_lammps_mpi(p, mu, steps, dt_s, style, k)
                for style in ("granular", "legacy")
                for k in (1, 2)
            }
            return {"relax": r, "lammps": lmp}

        rows += mu_rows(n, p, timings, line)
    return {"rows": rows}


def time_step_red(p: Packing) -> float:
    """A common fixed time step: 0.2 × 2/ω with ω² = 12 k_n/m at the 0.1 % overlap (reduced units)."""
    estar = MAT.effective_young_reduced
    r = float(p.radii.mean())
    delta = 0.002 * r
    kn = 2 * estar * math.sqrt(r / 2 * delta) * (1 + 3.5 * 8 * MAT.effective_shear_reduced / (2 * estar))
    m = 4 / 3 * math.pi * r**3
    return 0.2 * 2 / math.sqrt(12 * kn / m)


def force_balance(n: int, mu: float):
    import relax

    out = {}
    big = packing(n)
    ls = Packing(big.positions, big.radii / 1.001, big.box)
    for line, scene, pk in (
        ("rcp", ROOT / "scenes" / "rcp-line.toml", ls),
        ("rlp", ROOT / "scenes" / "rlp-line.toml", None),
    ):
        sc = relax.Scene.from_toml(scene)
        if pk is None:
            import dataclasses

            sc = dataclasses.replace(sc.with_params(input__n=n), n=n)
        t0, c0 = time.perf_counter(), time.process_time()
        # no wall-clock stop: the scene's 1 h would let the machine's load decide where a long run ends
        r = relax.run(sc, pk, mu=mu, progress=True, max_wall_time=math.inf)
        out[line] = {
            "N": n,
            "mu": mu,
            "wall_s": time.perf_counter() - t0,
            "cpu_s": time.process_time() - c0,
            "steps": r.info["steps"],
            "converged": r.info["converged"],
            "phi": r.packing_fraction,
            "Z": r.info["Z"],
            "loadavg_1_end": os.getloadavg()[0],
        }
        print(f"force balance {line} N={n} mu={mu}: {out[line]}", file=sys.stderr)
    return out


#: ``--rolling``: the rolling-resistance variants, each its own compiled kernel (an absent one has no code)
ROLLING_VARIANTS = (
    ("no rolling", {}),
    ("constant torque", {"effects.rolling.model": "constant"}),
    ("spring", {"effects.rolling.model": "spring"}),
    ("spring + dashpot 0.3", {"effects.rolling.model": "spring", "effects.rolling.damping": 0.3}),
)


def bench_rolling(n: int = 10000, mu: float = 0.5, mu_r: float = 0.03, steps: int = 400, reps: int = 5) -> dict:
    """Step cost of each rolling model on one packing (one thread): the segments alternate between
    the variants, ``reps`` rounds; the median particle-steps per CPU second of each, and its ratio to
    the kernel without rolling resistance."""
    p = threads_packing(n)
    dt_red = time_step_red(p)
    engines = {}
    for name, extra in ROLLING_VARIANTS:
        t0 = time.perf_counter()
        e = _bench_engine(p, mu, dt_red, rolling={"effects.rolling.mu_r": mu_r, **extra} if extra else None)
        e.step(10)  # compiles (or loads) the kernel
        engines[name] = (e, time.perf_counter() - t0)
    rates = {name: [] for name in engines}
    loads = []
    for _ in range(reps):
        for name, (e, _) in engines.items():
            c0 = time.process_time()
            e.step(steps)
            rates[name].append(n * steps / (time.process_time() - c0))
        loads.append(os.getloadavg()[0])
    base = float(np.median(rates["no rolling"]))
    rows = [
        {
            "variant": name,
            "particle_steps_per_cpu_s": float(np.median(r)),
            "all": r,
            "vs_no_rolling": float(np.median(r)) / base,
            "init_incl_compile_s": engines[name][1],
            "rspr": int(engines[name][0].rspr),
        }
        for name, r in rates.items()
    ]
    for row in rows:
        print(
            f"N={n} mu={mu} {row['variant']:>22}: {row['particle_steps_per_cpu_s']:.3g} particle-steps/CPU-s "
            f"({row['vs_no_rolling']:.3f}x of no rolling)"
        )
    return {"N": n, "phi": p.phi, "mu": mu, "mu_r": mu_r, "steps": steps, "reps": reps, "load": loads, "rows": rows}


def _write_json(res: dict, out: Path) -> None:
    """Write the results ``res`` to ``out`` atomically and say so."""
    with atomic_path(out) as tmp:
        Path(tmp).write_text(json.dumps(res, indent=1, default=float))
    print(f"wrote {out}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="N = 10^3 only, fewer steps")
    ap.add_argument("--long", action="store_true", help="also the wall time to force balance, N = 10^4, μ = 0.1")
    ap.add_argument(
        "--force-balance-only",
        action="store_true",
        help="only the wall time to force balance (N = 10^4, μ = 0.1), written to "
        "benchmarks/results/relax_force_balance.json",
    )
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument(
        "--threads",
        action="store_true",
        help="threads 1 and 2 at N = 10^4 and 10^5 beside LAMMPS mpirun -np 1 and 2 "
        "(benchmarks/results/relax_threads.json)",
    )
    ap.add_argument("--sizes", default="10000,100000", help="with --threads: the N values")
    ap.add_argument("--reps", type=int, default=3, help="with --threads: alternating segments per thread count")
    ap.add_argument("--no-lammps", action="store_true", help="with --threads: relax (and the machine ceiling) only")
    ap.add_argument("-o", "--output", type=Path, default=None, help="with --threads: the JSON file to write")
    ap.add_argument(
        "--tuner",
        action="store_true",
        help="threads=None's tuner beside fixed 1 and 2 threads, quiet and beside a busy process, N = 10^4 "
        "(benchmarks/results/relax_thread_tuner.json, or -o)",
    )
    ap.add_argument(
        "--packing",
        type=Path,
        default=None,
        help="relax alone on this packing file (radii x 1.001, μ = 0 and 0.5, the process's threads), "
        "e.g. an N = 10^6 jam; written to -o.  With --threads: the threads table (and LAMMPS) on this "
        "packing instead of --sizes",
    )
    ap.add_argument(
        "--rolling",
        action="store_true",
        help="the step cost of each rolling-resistance model (none, constant, spring, spring + dashpot), "
        "N = 10^4, μ = 0.5, one thread (benchmarks/results/relax_rolling.json, or -o)",
    )
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--lammps-worker":
        return lammps_worker(argv[1:])
    args = ap.parse_args(argv)
    if args.rolling:
        res = {"machine_start": machine(), **bench_rolling(), "machine_end": machine()}
        _write_json(res, args.output or ROOT / "benchmarks" / "results" / "relax_rolling.json")
        return 0
    if args.packing is not None and not args.threads:
        src = read(args.packing)
        p = Packing(src.positions, src.radii * 1.001, src.box)
        res = {"machine_start": machine(), "packing": str(args.packing), "N": p.n, "phi": p.phi, "rows": []}
        for mu in (0.0, 0.5):
            row = {"mu": mu, **bench_relax(p, mu, args.steps or 100, time_step_red(p))}
            row["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
            row["load"] = list(os.getloadavg())
            res["rows"].append(row)
            print(f"N={p.n} mu={mu}: {row['particle_steps_per_s']:.3g} particle-steps/CPU-s, load {row['load'][0]:.1f}")
        res["machine_end"] = machine()
        _write_json(res, args.output or ROOT / "benchmarks" / "results" / "relax_packing.json")
        return 0
    if args.tuner:
        res = {"machine_start": machine(), "wait_policy_env": _wait_env()}
        res["rows"] = [bench_tuner(10000, mu) for mu in (0.0, 0.5)]
        res["wait_policy_used"] = _wait_env()
        res["machine_end"] = machine()
        out = args.output or ROOT / "benchmarks" / "results" / "relax_thread_tuner.json"
        _write_json(res, out)
        return 0
    if args.threads:
        res = {
            "machine_start": machine(),
            "wait_policy_env": _wait_env(),
            "note": "rates per wall second; relax 1 and 2 threads alternate in one process; LAMMPS under "
            "mpirun -np 1 / 2; the machine is shared (see loadavg per segment)",
        }
        given = None if args.packing is None else read(args.packing)
        if given is not None:
            res["packing"] = str(args.packing)
        sizes = [given.n] if given is not None else [int(s) for s in args.sizes.split(",")]
        res.update(threads_table(sizes, args.reps, lammps=not args.no_lammps, given=given))
        res["wait_policy_used"] = _wait_env()  # relax sets GOMP_SPINCOUNT if neither is set
        res["machine_end"] = machine()
        out = args.output or ROOT / "benchmarks" / "results" / "relax_threads.json"
        _write_json(res, out)
        return 0
    if args.force_balance_only:
        res = {"machine_start": machine(), "force_balance": force_balance(10000, 0.1), "machine_end": machine()}
        out = ROOT / "benchmarks" / "results" / "relax_force_balance.json"
        _write_json(res, out)
        return 0
    sizes = [1000] if args.quick else [1000, 10000]
    rows = []
    res = {
        "machine_start": machine(),
        "material": MAT.__dict__,
        "note": "one core; the machine is shared with other jobs (see loadavg); fixed common time step",
    }
    fmt = lambda d: f"{d['particle_steps_per_s']:.3g}" if "particle_steps_per_s" in d else "n/a"  # noqa: E731

    def line(row):
        return (
            f"N={row['N']:6d} phi={row['phi']:.3f} mu={row['mu']:3.1f}  relax {fmt(row['relax']):>9}  "
            f"LAMMPS granular {fmt(row['lammps_granular']):>9}  legacy {fmt(row['lammps_legacy']):>9}  "
            f"particle-steps/s  (load {os.getloadavg()[0]:.1f})"
        )

    for n in sizes:
        p = packing(n)
        steps = args.steps or (2000 if args.quick else max(500, int(4e7 / n / 4)))

        def timings(mu, dt_red, dt_s, p=p, steps=steps):
            return {
                "relax": bench_relax(p, mu, steps, dt_red),
                "lammps_granular": bench_lammps(p, mu, steps, dt_s, "granular"),
                "lammps_legacy": bench_lammps(p, mu, steps, dt_s, "legacy"),
            }

        rows += mu_rows(n, p, timings, line)
    for n in sizes:
        a = [r for r in rows if r["N"] == n]
        ratio = a[1]["relax"]["cpu_s"] / a[0]["relax"]["cpu_s"]
        print(f"N={n}: frictional / frictionless step cost (relax) = {ratio:.2f}")
    res["step_cost"] = rows
    if args.long:
        res["force_balance"] = force_balance(10000, 0.1)
    res["machine_end"] = machine()
    out = ROOT / "benchmarks" / "results" / "relax.json"
    out.parent.mkdir(exist_ok=True)
    _write_json(res, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
