"""Benchmark ``compare.analyze`` at N = 10^4 and N ≈ 10^5, stage by stage, beside freud and spheropack.

Targets (issue 4): analyze on N = 10^4 in < 5 s on one core, N = 10^5 in < 60 s.
Inputs:
- N = 10000: the third-party jammed packing in tests/data/packing-generation-n10000
  (force-biased algorithm, φ = 0.6465, contact diameter 1);
- N = 80000: that packing replicated 2×2×2 (still jammed: the same periodic structure);
- N = 108000: a perturbed FCC lattice (30³ cells, radii shrunk to φ = 0.64, Gaussian
  displacements of 0.04 diameters) — not jammed, used only for timing.
What a user would compare with: freud's own Voronoi (single precision, no float64 refinement)
and RDF, and spheropack's contacts/rattlers/radial distribution on the same positions.

Run:  .venv/bin/python benchmarks/bench_analyze.py [--quick]
Writes benchmarks/results/analyze.json and prints a table.

Scaling (issue 15, item 3: N = 10^6 in < 60 s on all cores):
      .venv/bin/python benchmarks/bench_analyze.py --scaling [--sizes 1e4,1e5,1e6] [--threads 1,2]
      .venv/bin/python benchmarks/bench_analyze.py --big          # only N = 10^6, threads 1 and 2
Each (N, threads) runs in a fresh process (peak RSS of that process alone): the validation
packing tiled 1×1×1, 5×2×1 and 5×5×4 (N = 10^4, 10^5, 10^6; still jammed: the same periodic
structure), written to a temporary .h5 and read by ``analyze(path, threads=T)`` after a warm-up
on N = 10^4 (numba cache, imports).  Recorded: stage times, wall, CPU seconds of the process (all
threads), peak RSS, load averages before/after, and beside it freud's own Voronoi and RDF
(r_max = 2.2 diameters, 600 bins) on the same points with the same thread count.
Writes benchmarks/results/analyze_scaling.json.
      .venv/bin/python benchmarks/bench_analyze.py --profile 1e6 [--threads 1]
CPU and wall seconds of each piece of analyze (the same calls, one after the other) at one size;
writes benchmarks/results/analyze_profile.json.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _machine import machine, one_core  # noqa: E402

if not {"--scaling", "--big", "--child", "--profile"} & set(sys.argv):
    one_core()

from hardpack import Packing  # noqa: E402
from hardpack.export import read_xyzd  # noqa: E402

VALIDATION = HERE.parent / "tests" / "data" / "packing-generation-n10000" / "packing.xyzd"


def inputs(quick):
    base = read_xyzd(VALIDATION, diameter=1.0)
    out = [("validation jammed", base)]
    if quick:
        return out
    L = base.box
    shifts = np.array([[a, b, c] for a in range(2) for b in range(2) for c in range(2)], float) * L
    rep = Packing((base.positions[None] + shifts[:, None]).reshape(-1, 3), np.tile(base.radii, 8), 2 * L)
    out.append(("validation 2x2x2 jammed", rep))
    n = 30
    cell = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    g = np.array([[i, j, k] for i in range(n) for j in range(n) for k in range(n)], float)
    a = 1.0
    pos = ((g[:, None] + cell[None]) * a).reshape(-1, 3)
    r_touch = a / (2 * math.sqrt(2))
    r = r_touch * (0.64 / (math.pi / (3 * math.sqrt(2)))) ** (1 / 3)
    rng = np.random.default_rng(1)
    pos += rng.normal(scale=0.04 * 2 * r, size=pos.shape)
    out.append(("perturbed FCC", Packing(pos, r, n * a)))
    return out


def timed(fn, repeat=1):
    best = math.inf
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def bench(name, p):
    import freud

    from compare.analyze import analyze

    row = {"input": name, "N": p.n, "phi": p.packing_fraction}
    analyze(p, progress=False) if p.n <= 20000 else None  # warm-up (numba cache, imports)
    t, res = timed(lambda: analyze(p, progress=False))
    row["analyze_total_s"] = t
    row.update({f"analyze_{k}_s": v for k, v in res["timings"].items()})
    row["Z"], row["z"], row["n_rattlers"] = res["Z"], res["z"], res["n_rattlers"]

    box = freud.box.Box(*p.box)
    pts = box.wrap(p.positions - p.box / 2)
    t, vor = timed(lambda: freud.locality.Voronoi().compute((box, pts)))
    row["freud_voronoi_s"] = t
    row["freud_voronoi_sum_rel_err"] = float(abs(np.sum(vor.volumes, dtype=np.float64) / p.volume - 1))
    rdf = freud.density.RDF(bins=600, r_max=2.2 * p.mean_diameter)
    t, _ = timed(lambda: rdf.compute((box, pts), reset=True))
    row["freud_rdf_s"] = t
    try:
        import spheropack
        from spheropack import analysis as A

        sp = spheropack.Packing(
            positions=p.positions,
            radii=p.radii,
            container=spheropack.Box(p.box.tolist(), periodic=True),
            status="target",
            density=p.packing_fraction,
            reduced_pressure=0.0,
            n_collisions=0,
            n_events=0,
            sim_time=0.0,
            wall_time=0.0,
            min_gap=0.0,
            shrink_factor=1.0,
            seed=0,
            growth_rate=0.0,
        )
        t, ratt = timed(lambda: A.rattlers(sp, tol=1e-6, method="contacts"))
        row["spheropack_rattlers_s"] = t
        row["spheropack_n_rattlers"] = int(ratt.sum())
        t, _ = timed(lambda: A.radial_distribution(sp, r_max=2.2 * p.mean_diameter, bins=600))
        row["spheropack_rdf_s"] = t
        row["spheropack"] = spheropack.__version__
    except ImportError as exc:
        row["spheropack"] = f"not installed ({exc})"
    return row


TILES = {10_000: (1, 1, 1), 100_000: (5, 2, 1), 1_000_000: (5, 5, 4)}


def tiled(tiles):
    """The validation packing repeated ``tiles`` = (a, b, c) times along x, y, z."""
    base = read_xyzd(VALIDATION, diameter=1.0)
    sh = np.array([[a, b, c] for a in range(tiles[0]) for b in range(tiles[1]) for c in range(tiles[2])], float)
    sh *= base.box
    return Packing(
        (base.positions[None] + sh[:, None]).reshape(-1, 3),
        np.tile(base.radii, len(sh)),
        base.box * np.array(tiles, float),
    )


def child(path, threads):
    """One (N, threads) measurement in this process; prints one JSON line."""
    import os
    import resource

    t0, c0 = time.perf_counter(), time.process_time()
    import freud

    from compare.analyze import analyze

    analyze(tiled((1, 1, 1)), progress=False, threads=threads)  # warm-up: imports, numba cache
    row = {"threads": threads, "warmup_wall_s": time.perf_counter() - t0, "load_before": list(os.getloadavg())}
    t, c = time.perf_counter(), time.process_time()
    res = analyze(path, progress=False, threads=threads)
    row["analyze_wall_s"] = time.perf_counter() - t
    row["analyze_cpu_s"] = time.process_time() - c
    row.update({f"{k}_s": v for k, v in res["timings"].items()})
    row["N"], row["Z"], row["z"], row["ws_mean"] = res["N"], res["Z"], res["z"], res["ws_mean"]
    row["peak_rss_gib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    from hardpack import read

    p = read(path)
    freud.parallel.set_num_threads(threads)
    box = freud.box.Box(*p.box)
    pts = box.wrap(p.positions - p.box / 2)
    for key, fn in (
        ("freud_voronoi", lambda: freud.locality.Voronoi().compute((box, pts))),
        ("freud_rdf", lambda: freud.density.RDF(bins=600, r_max=2.2 * p.mean_diameter).compute((box, pts))),
    ):
        t, c = time.perf_counter(), time.process_time()
        fn()
        row[f"{key}_wall_s"], row[f"{key}_cpu_s"] = time.perf_counter() - t, time.process_time() - c
    row["load_after"] = list(os.getloadavg())
    row["process_wall_s"] = time.perf_counter() - t0
    row["process_cpu_s"] = time.process_time() - c0
    print(json.dumps(row), flush=True)


def profile(n, threads):
    """CPU and wall seconds of the pieces of ``analyze`` at size n (same calls, in order)."""
    import os

    import freud
    import numba

    from compare import _kernels_voronoi as K
    from compare import voronoi as V
    from compare.coordination import Coordination
    from compare.gz import scan_pairs
    from hardpack.neighbors import check_overlaps

    numba.set_num_threads(threads)
    freud.parallel.set_num_threads(threads)
    p = tiled(TILES[n])
    out = {"N": p.n, "threads": threads, "load_before": list(os.getloadavg()), "pieces": {}}

    def piece(name, fn):
        t, c = time.perf_counter(), time.process_time()
        r = fn()
        out["pieces"][name] = {"wall_s": time.perf_counter() - t, "cpu_s": time.process_time() - c}
        print(
            f"{name:34s} wall {out['pieces'][name]['wall_s']:7.2f}  CPU {out['pieces'][name]['cpu_s']:7.2f}", flush=True
        )
        return r

    small = tiled((1, 1, 1))  # warm-up: numba cache
    scan_pairs(small.positions, small.radii, small.box, 0.1, 0.04, [0.0], [-1.0])
    piece("overlap check (hardpack)", lambda: check_overlaps(p.positions, p.radii, p.box))
    dr = np.linspace(0.0, 1.2, 601)
    s = piece(
        "pair scan (g_z + near pairs)",
        lambda: scan_pairs(p.positions, p.radii, p.box, 1.2 + 2e-6, 0.04, dr + 1e-6, dr - 1.0),
    )
    piece("coordination + rattlers", lambda: Coordination().compute(p, pairs=(s.i, s.j, s.gap)))
    box, pts, ell = V._freud_box_points(p)
    vor = freud.locality.Voronoi()
    piece("freud Voronoi (voro++)", lambda: vor.compute((box, pts)))
    nl = vor.nlist
    i, j = piece(
        "freud neighbour list to int64",
        lambda: (np.array(nl.query_point_indices, dtype=np.int64), np.array(nl.point_indices, dtype=np.int64)),
    )
    vec = piece("face vectors (float64)", lambda: K.face_vectors(p.positions, p.box, i, j, np.asarray(nl.vectors), ell))
    start, perm = piece("CSR order", lambda: K.csr_order(p.n, i))
    unit, off = piece("CSR rows", lambda: K.plane_rows(vec, perm))

    def reverse():
        row = np.empty_like(perm)
        row[perm] = np.arange(row.size)
        rs, rp = K.csr_order(p.n, j)
        return rs, row[rp]

    rs, rr = piece("reversed face index", reverse)
    piece("float64 refinement", lambda: K.halfspace_volumes_both(start, unit, off, rs, rr, 1e-9 * ell))
    dirs, w = V.fibonacci_directions(400, 0)
    piece("Eq. (vor1) quadrature, K = 400", lambda: K.cell_volumes(start, unit, off, dirs, w))
    out["load_after"] = list(os.getloadavg())
    res = HERE / "results" / "analyze_profile.json"
    from hardpack.atomic import atomic_path

    with atomic_path(res, suffix=".json") as tmp:
        Path(tmp).write_text(json.dumps({"machine": machine(), **out}, indent=1))
    print(f"wrote {res}")


def scaling(sizes, threads):
    import subprocess
    import tempfile

    info = machine()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = Path(tmp) / f"tiled_{n}.h5"
            tiled(TILES[n]).write(path)
            for t in threads:
                print(f"# N={n} threads={t} ...", file=sys.stderr, flush=True)
                out = subprocess.run(
                    [sys.executable, __file__, "--child", str(path), str(t)], check=True, capture_output=True, text=True
                ).stdout
                rows.append(json.loads(out.strip().splitlines()[-1]))
                r = rows[-1]
                print(
                    f"N={r['N']} threads={t}: analyze {r['analyze_wall_s']:.1f} s wall, {r['analyze_cpu_s']:.1f} s "
                    f"CPU (gz {r['gz_s']:.2f}, rattlers {r['rattlers_s']:.2f}, voronoi {r['voronoi_s']:.1f}, "
                    f"ws {r['ws_s']:.1f}); peak RSS {r['peak_rss_gib']:.2f} GiB; freud Voronoi "
                    f"{r['freud_voronoi_wall_s']:.1f} s, RDF {r['freud_rdf_wall_s']:.1f} s; load "
                    f"{r['load_before'][0]:.1f}/{r['load_after'][0]:.1f}",
                    flush=True,
                )
    info["loadavg_after"] = list(__import__("os").getloadavg())
    out = HERE / "results" / "analyze_scaling.json"
    out.parent.mkdir(exist_ok=True)
    from hardpack.atomic import atomic_path

    with atomic_path(out, suffix=".json") as tmp:
        Path(tmp).write_text(json.dumps({"machine": info, "rows": rows}, indent=1))
    print(f"wrote {out}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="only N = 10^4")
    ap.add_argument("--scaling", action="store_true", help="N × threads table, one process per entry")
    ap.add_argument("--big", action="store_true", help="the scaling table at N = 10^6 only")
    ap.add_argument("--sizes", default="1e4,1e5,1e6", help="for --scaling: sizes among 1e4, 1e5, 1e6")
    ap.add_argument("--threads", default="1,2", help="for --scaling/--big: thread counts")
    ap.add_argument("--profile", metavar="N", help="pieces of analyze at N (1e4, 1e5 or 1e6)")
    ap.add_argument("--child", nargs=2, metavar=("PATH", "THREADS"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args.child[0], int(args.child[1]))
    if args.profile:
        return profile(int(float(args.profile)), int(args.threads.split(",")[0]))
    if args.scaling or args.big:
        sizes = [1_000_000] if args.big else [int(float(x)) for x in args.sizes.split(",")]
        return scaling(sizes, [int(x) for x in args.threads.split(",")])
    info = machine()
    rows = []
    for name, p in inputs(args.quick):
        print(f"# {name}: N={p.n} ...", file=sys.stderr, flush=True)
        rows.append(bench(name, p))
    info["loadavg_after"] = list(__import__("os").getloadavg())
    cols = [
        "input",
        "N",
        "phi",
        "analyze_total_s",
        "analyze_gz_s",
        "analyze_rattlers_s",
        "analyze_voronoi_s",
        "analyze_ws_s",
        "freud_voronoi_s",
        "freud_rdf_s",
        "spheropack_rattlers_s",
        "spheropack_rdf_s",
    ]
    print(
        f"machine: {info['platform']}, {info['cpu_count']} cores, load {info['loadavg_1_5_15']} (timings on one thread)"
    )
    print(" | ".join(cols))
    for r in rows:
        print(" | ".join(f"{r.get(c):.3g}" if isinstance(r.get(c), float) else str(r.get(c)) for c in cols))
    out = HERE / "results" / "analyze.json"
    out.parent.mkdir(exist_ok=True)
    from hardpack.atomic import atomic_path

    with atomic_path(out, suffix=".json") as tmp:
        Path(tmp).write_text(json.dumps({"machine": info, "threads": 1, "rows": rows}, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
