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
    analyze(p, progress=False) if p.n <= 20000 else None    # warm-up (numba cache, imports)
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

        sp = spheropack.Packing(positions=p.positions, radii=p.radii,
                                container=spheropack.Box(p.box.tolist(), periodic=True), status="target",
                                density=p.packing_fraction, reduced_pressure=0.0, n_collisions=0, n_events=0,
                                sim_time=0.0, wall_time=0.0, min_gap=0.0, shrink_factor=1.0, seed=0,
                                growth_rate=0.0)
        t, ratt = timed(lambda: A.rattlers(sp, tol=1e-6, method="contacts"))
        row["spheropack_rattlers_s"] = t
        row["spheropack_n_rattlers"] = int(ratt.sum())
        t, _ = timed(lambda: A.radial_distribution(sp, r_max=2.2 * p.mean_diameter, bins=600))
        row["spheropack_rdf_s"] = t
        row["spheropack"] = spheropack.__version__
    except ImportError as exc:
        row["spheropack"] = f"not installed ({exc})"
    return row


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="only N = 10^4")
    args = ap.parse_args()
    info = machine()
    rows = []
    for name, p in inputs(args.quick):
        print(f"# {name}: N={p.n} ...", file=sys.stderr, flush=True)
        rows.append(bench(name, p))
    info["loadavg_after"] = list(__import__("os").getloadavg())
    cols = ["input", "N", "phi", "analyze_total_s", "analyze_gz_s", "analyze_rattlers_s", "analyze_voronoi_s",
            "analyze_ws_s", "freud_voronoi_s", "freud_rdf_s", "spheropack_rattlers_s", "spheropack_rdf_s"]
    print(f"machine: {info['platform']}, {info['cpu_count']} cores, load {info['loadavg_1_5_15']} "
          "(timings on one thread)")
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
