"""Benchmark of the Lubachevsky–Stillinger generator (issue 2), with spheropack side by side.

Measures, on one core:
1. collisions/s of the monodisperse hard-sphere fluid at φ = 0.50, N = 10^4 (no growth);
2. wall time, collisions, final φ and p to jam N = 10^3 and 10^4 from φ = 0.3 at growth
   rates 1e-1, 1e-2 (and 1e-3 for N = 10^3; N = 10^4 at 0.02 (the default) and 1e-3 and N = 10^5
   with --big);
3. peak memory (ru_maxrss of a child process) for N = 10^5;
4. the same jams with the PyPI package ``spheropack`` (stop at p = 1e12), if it imports;
5. with --accuracy: final φ and Z − 6 (non-rattlers, gap < 1e3/p) versus growth rate and
   stop pressure, N = 1000 (the docs/generator.md table).

Rates are per CPU second of this process (``time.process_time``), so that a shared machine does
not hide the code's own speed; wall times are recorded too.  Prints a table and writes JSON to benchmarks/results/ls.json.  The default invocation takes
about 5 CPU minutes (16 min wall on a shared, busy 2-core machine); --quick skips N = 10^4 jams; --big adds the long cases.

    .venv/bin/python benchmarks/bench_ls.py [--quick] [--big] [--accuracy] [--no-spheropack]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import hardpack  # noqa: E402
from hardpack import generator as G  # noqa: E402


def fluid_rate(n=10_000, phi=0.50, collisions=5_000_000, seed=1, equilibrate=20, window_collisions=None):
    """Collisions per CPU second of the hard-sphere fluid at ``phi`` (no growth).

    The fluid is compressed from φ = 0.30 at growth rate 0.1 (timed too: ``compression``),
    equilibrated for ``equilibrate`` × N collisions, then ``collisions`` are timed.
    ``window_collisions`` is passed to the generator (None: its own rule).
    """
    st = G.init(n, seed=seed)
    t0, c_0 = time.perf_counter(), time.process_time()
    G.run(st, growth_rate=0.1, target_phi=phi, window_collisions=window_collisions)
    comp = dict(collisions=st.collisions, cpu_s=time.process_time() - c_0, wall_s=time.perf_counter() - t0)
    G.run(st, growth_rate=0.0, max_collisions=st.collisions + equilibrate * n, window_collisions=window_collisions)
    c0 = st.collisions
    t0, c_0 = time.perf_counter(), time.process_time()
    G.run(st, growth_rate=0.0, max_collisions=c0 + collisions, window_collisions=window_collisions)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c_0
    return dict(
        N=n,
        phi=phi,
        collisions=st.collisions - c0,
        wall_s=dt,
        cpu_s=cpu,
        coll_per_s=(st.collisions - c0) / cpu,
        coll_per_wall_s=(st.collisions - c0) / dt,
        compression=comp,
    )


def z_minus_6(pk, p):
    gap = min(1e-2, 1e3 / p)
    i, j, _, _ = hardpack.near_pairs(pk.positions, pk.radii, pk.box, gap)
    ratt = hardpack.find_rattlers(pk.n, i, j, 4)
    z, _ = hardpack.coordination(pk.n, i, j, ratt)
    return z - 6.0, int(ratt.sum())


def jam(n, gamma, seed=1, final=None):
    t0, c0 = time.perf_counter(), time.process_time()
    pk = G.generate(n, seed=seed, growth_rate=gamma, final_growth_rate=final, progress=False)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    dz, nr = z_minus_6(pk, pk.info["reduced_pressure"])
    return dict(
        code="hardpack",
        N=n,
        growth_rate=gamma,
        final_growth_rate=final,
        wall_s=dt,
        cpu_s=cpu,
        collisions=pk.info["collisions"],
        coll_per_s=pk.info["collisions"] / cpu,
        phi=pk.phi,
        p=pk.info["reduced_pressure"],
        stop=pk.info["stop_reason"],
        Z_minus_6=dz,
        rattlers=nr,
        max_overlap=pk.info["max_overlap"],
    )


def jam_spheropack(n, gamma, seed=1):
    import spheropack
    from spheropack import stop

    t0, c0 = time.perf_counter(), time.process_time()
    r = spheropack.pack(n, density="max", growth_rate=gamma, stop=[stop.Pressure(1e12)], seed=seed)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    L = np.asarray(r.container.lengths, float)
    pk = hardpack.Packing(np.mod(r.positions, L), r.radii, L)
    dz, nr = z_minus_6(pk, max(r.reduced_pressure, 1.0))
    return dict(
        code=f"spheropack {spheropack.__version__}",
        N=n,
        growth_rate=gamma,
        wall_s=dt,
        cpu_s=cpu,
        collisions=int(r.n_collisions),
        coll_per_s=r.n_collisions / cpu,
        phi=float(r.density),
        p=float(r.reduced_pressure),
        stop=r.status,
        Z_minus_6=dz,
        rattlers=nr,
    )


def peak_memory(n):
    code = (
        "import resource,sys; sys.path.insert(0, %r); from hardpack import generator as G; "
        "st=G.init(%d, seed=1); G.run(st, growth_rate=0.1, target_phi=0.5); "
        "G.run(st, growth_rate=0.0, max_collisions=st.collisions+2000000); "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    ) % (str(ROOT), n)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    kb = int(out.stdout.strip().splitlines()[-1])
    # baseline: the same interpreter with every generator kernel loaded (a tiny jam), so that the
    # increment is the generator's own O(N) memory, not numba loading its cached machine code
    base = subprocess.run(
        [
            sys.executable,
            "-c",
            "import resource,sys; sys.path.insert(0, %r); "
            "from hardpack import generator as G; G.generate(50, seed=1, progress=False); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)" % str(ROOT),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    kb0 = int(base.stdout.strip().splitlines()[-1])
    return dict(
        N=n,
        peak_rss_MiB=kb / 1024,
        baseline_rss_MiB=kb0 / 1024,
        increment_MiB=(kb - kb0) / 1024,
        wall_s=time.perf_counter() - t0,
    )


def accuracy_table(n=1000, seed=1):
    rows = []
    for gamma, final in [(0.1, None), (0.02, None), (0.002, None), (0.02, 0.002)]:
        st = G.init(n, seed=seed)
        t0 = time.process_time()
        for sp in (1e6, 1e9, 1e12):
            G.run(st, growth_rate=gamma, stop_pressure=sp, final_growth_rate=final)
            pk = G.to_packing(st)
            dz, nr = z_minus_6(pk, st.reduced_pressure)
            rows.append(
                dict(
                    N=n,
                    growth_rate=gamma,
                    final_growth_rate=final,
                    stop_pressure=sp,
                    phi=pk.phi,
                    p=st.reduced_pressure,
                    Z_minus_6=dz,
                    rattlers=nr,
                    collisions=st.collisions,
                    cpu_s=time.process_time() - t0,
                )
            )
            print(
                f"  accuracy: γ={gamma} final={final} p≥{sp:.0e}: φ={pk.phi:.5f} Z−6={dz:+.3f} "
                f"coll={st.collisions:.3e} cpu={rows[-1]['cpu_s']:.1f}s",
                flush=True,
            )
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the N=10^4 jams")
    ap.add_argument("--big", action="store_true", help="add N=10^4 at 0.02 and 1e-3 and N=10^5 jams (long)")
    ap.add_argument("--accuracy", action="store_true", help="the accuracy-versus-time table (N=1000)")
    ap.add_argument("--no-spheropack", action="store_true")
    ap.add_argument("--output", default=str(ROOT / "benchmarks" / "results" / "ls.json"))
    args = ap.parse_args(argv)

    res = dict(
        machine=dict(
            platform=platform.platform(),
            python=sys.version.split()[0],
            cpu_count=os.cpu_count(),
            load_avg=os.getloadavg(),
        ),
        hardpack_version=hardpack.__version__,
        jams=[],
        notes=[],
    )
    G.generate(50, seed=1, progress=False)  # compile (cached) outside the timings
    print("fluid φ=0.50, N=10^4 ...", flush=True)
    res["fluid"] = fluid_rate()
    print(f"  {res['fluid']['coll_per_s']:.3e} collisions per CPU second", flush=True)
    cases = [(1000, 0.1), (1000, 0.01), (1000, 0.001)]
    if not args.quick:
        cases += [(10_000, 0.1), (10_000, 0.01)]
    if args.big:
        cases += [(10_000, 0.02), (10_000, 0.001), (100_000, 0.1), (100_000, 0.01)]
    else:
        res["notes"].append("N=10^4 at 1e-3 and N=10^5 jams not run by default (use --big)")
    for n, g in cases:
        r = jam(n, g)
        res["jams"].append(r)
        print(
            f"  hardpack N={n} γ={g}: cpu {r['cpu_s']:.1f}s wall {r['wall_s']:.1f}s coll={r['collisions']:.3e} φ={r['phi']:.5f} "
            f"p={r['p']:.2e} Z−6={r['Z_minus_6']:+.3f}",
            flush=True,
        )
    if not args.no_spheropack:
        try:
            import spheropack  # noqa: F401

            sp_cases = [(1000, 0.1), (1000, 0.01)] + ([] if args.quick else [(10_000, 0.1)])
            if args.big:
                sp_cases += [(10_000, 0.02)]
            for n, g in sp_cases:
                r = jam_spheropack(n, g)
                res["jams"].append(r)
                print(
                    f"  {r['code']} N={n} γ={g}: cpu {r['cpu_s']:.1f}s wall {r['wall_s']:.1f}s coll={r['collisions']:.3e} "
                    f"φ={r['phi']:.5f} p={r['p']:.2e} Z−6={r['Z_minus_6']:+.3f}",
                    flush=True,
                )
        except ImportError as exc:
            res["notes"].append(f"spheropack not importable: {exc}")
    print("peak memory N=10^5 ...", flush=True)
    res["memory"] = peak_memory(100_000)
    if args.accuracy:
        res["accuracy"] = accuracy_table()
    print()
    print(
        f"fluid φ=0.50 N=10^4: {res['fluid']['coll_per_s']:.3e} collisions per CPU second "
        f"({res['fluid']['coll_per_wall_s']:.3e} per wall second; load average {os.getloadavg()[0]:.1f})"
    )
    print(
        f"{'code':18s} {'N':>7s} {'γ':>7s} {'cpu s':>8s} {'collisions':>11s} {'coll/s':>9s} "
        f"{'φ':>8s} {'p':>9s} {'Z−6':>7s}"
    )
    for r in res["jams"]:
        print(
            f"{r['code']:18s} {r['N']:7d} {r['growth_rate']:7.0e} {r['cpu_s']:8.1f} {r['collisions']:11.3e} "
            f"{r['coll_per_s']:9.2e} {r['phi']:8.5f} {r['p']:9.2e} {r['Z_minus_6']:+7.3f}"
        )
    m = res["memory"]
    print(f"peak RSS N=10^5: {m['peak_rss_MiB']:.0f} MiB (interpreter+numba baseline {m['baseline_rss_MiB']:.0f} MiB)")
    for note in res["notes"]:
        print("note:", note)
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    Path(args.output).write_text(json.dumps(res, indent=1, default=float))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
