"""What accuracy costs in time: Eq. (vor1) quadrature error versus number of directions K,
and freud's single-precision cells versus the float64 refinement.

Input: the third-party jammed packing (N = 10000, φ = 0.6465) in
tests/data/packing-generation-n10000 and an FCC crystal (N = 4000).
Reference: exact cells (freud topology, float64 half-space intersection).
Run:  .venv/bin/python benchmarks/bench_voronoi_accuracy.py
Writes benchmarks/results/voronoi_accuracy.json and prints two tables.
"""

from __future__ import annotations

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

from compare.voronoi import Voronoi, VoronoiQuadrature  # noqa: E402
from hardpack import Packing  # noqa: E402
from hardpack.export import read_xyzd  # noqa: E402

VALIDATION = HERE.parent / "tests" / "data" / "packing-generation-n10000" / "packing.xyzd"


def fcc(n):
    cell = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    g = np.array([[i, j, k] for i in range(n) for j in range(n) for k in range(n)], float)
    return Packing((g[:, None] + cell[None]).reshape(-1, 3), 1 / (2 * math.sqrt(2)), float(n))


def main():
    info = machine()
    p = read_xyzd(VALIDATION, diameter=1.0)
    exact = Voronoi().compute(p)
    VoronoiQuadrature(50).compute(p, exact)  # compile / load cache
    quad_rows = []
    for k in (25, 50, 100, 200, 400, 800, 1600, 3200, 6400):
        t = time.perf_counter()
        q = VoronoiQuadrature(k).compute(p, exact)
        dt = time.perf_counter() - t
        rel = np.abs(q.volumes / exact.volumes - 1)
        quad_rows.append(
            {
                "K": k,
                "time_s": dt,
                "mean_rel_err": float(rel.mean()),
                "max_rel_err": float(rel.max()),
                "ws_mean_err": float(abs(q.ws_mean - (exact.reduced_volumes.mean() - 1))),
            }
        )
    ks = np.array([r["K"] for r in quad_rows], float)
    errs = np.array([r["mean_rel_err"] for r in quad_rows])
    order = float(-np.polyfit(np.log(ks), np.log(errs), 1)[0])

    prec_rows = []
    for name, pk in (("validation jammed N=10000", p), ("FCC N=4000", fcc(10))):
        for refine in (False, True):
            t = time.perf_counter()
            v = Voronoi(refine=refine).compute(pk)
            dt = time.perf_counter() - t
            row = {
                "input": name,
                "refine": refine,
                "time_s": dt,
                "sum_rel_err": float(abs(v.volumes.sum() / pk.volume - 1)),
            }
            if name.startswith("FCC"):
                row["max_rel_err_vs_V_over_N"] = float(np.abs(v.volumes / (pk.volume / pk.n) - 1).max())
            else:
                row["max_rel_dev_vs_refined"] = float(np.abs(v.volumes / exact.volumes - 1).max())
            prec_rows.append(row)
    info["loadavg_after"] = list(__import__("os").getloadavg())
    print(f"machine: {info['platform']}, {info['cpu_count']} cores, load {info['loadavg_1_5_15']} (one thread)")
    print("Eq. (vor1) quadrature on the N=10000 jammed packing (reference: exact cells)")
    print("K | time_s | mean_rel_err | max_rel_err | ws_mean_err")
    for r in quad_rows:
        print(
            f"{r['K']} | {r['time_s']:.3f} | {r['mean_rel_err']:.2e} | {r['max_rel_err']:.2e} | {r['ws_mean_err']:.1e}"
        )
    print(f"fitted order: error ~ K^-{order:.2f}")
    print("exact cells: freud single precision versus float64 refinement")
    for r in prec_rows:
        print(r)
    out = HERE / "results" / "voronoi_accuracy.json"
    from hardpack.atomic import atomic_path

    with atomic_path(out, suffix=".json") as tmp:
        Path(tmp).write_text(
            json.dumps({"machine": info, "quadrature": quad_rows, "order": order, "precision": prec_rows}, indent=1)
        )
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
