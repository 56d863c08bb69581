"""What accuracy costs in time (relax): Z and φ error versus force-balance tolerance and time step.

Runs the RCP-line scene on data_small/ls_n1000_s1.h5 (N = 1000, φ_LS = 0.641) at
μ = 0.1 and μ = 1 with ``stop.force_tol`` ∈ {1e-1, 1e-2, 1e-3, 1e-4} (at the
default time-step fraction 0.5) and ``timestep.fraction`` ∈ {0.25, 0.5, 0.75, 1.0}
(at force_tol 1e-3), each capped at 200 000 steps.  The reference is force_tol = 1e-5 with fraction 0.25.
Errors are |Z − Z_ref| and |φ − φ_ref|; wall time is the relax.run wall time
(machine shared with other jobs: see the load average in the JSON).

Prints a table and writes ``benchmarks/results/relax_accuracy.json``.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import relax  # noqa: E402
from hardpack import read  # noqa: E402
from hardpack.atomic import atomic_path  # noqa: E402

MAX_STEPS = 200_000  # a run that has not converged by then is reported as such


def one(scene, p, mu, tol, frac):
    sc = scene.with_params(stop__force_tol=tol, timestep__fraction=frac)
    t0 = time.perf_counter()
    c0 = time.process_time()
    r = relax.run(sc, p, mu=mu, progress=False, max_steps=MAX_STEPS, max_wall_time=math.inf)
    return {
        "mu": mu,
        "force_tol": tol,
        "fraction": frac,
        "Z": r.info["Z"],
        "phi": r.packing_fraction,
        "steps": r.info["steps"],
        "wall_s": time.perf_counter() - t0,
        "cpu_s": time.process_time() - c0,
        "converged": r.info["converged"],
        "loadavg_1": os.getloadavg()[0],
    }


def main() -> int:
    scene = relax.Scene.from_toml(ROOT / "scenes" / "rcp-line.toml")
    p = read(ROOT / "data_small" / "ls_n1000_s1.h5")
    rows = []
    for mu in (0.1, 1.0):
        ref = one(scene, p, mu, 1e-5, 0.25)
        ref["reference"] = True
        rows.append(ref)
        cases = [(t, 0.5) for t in (1e-1, 1e-2, 1e-3, 1e-4)] + [(1e-3, f) for f in (0.25, 0.75, 1.0)]
        for tol, frac in cases:
            r = one(scene, p, mu, tol, frac)
            r["dZ"] = abs(r["Z"] - ref["Z"])
            r["dphi"] = abs(r["phi"] - ref["phi"])
            rows.append(r)
            print(
                f"mu={mu:<4} force_tol={tol:<6g} fraction={frac:<5} Z={r['Z']:.4f} |dZ|={r['dZ']:.4f} "
                f"phi={r['phi']:.5f} |dphi|={r['dphi']:.2e} steps={r['steps']:>7d} conv={r['converged']!s:5} wall={r['wall_s']:6.1f} s "
                f"cpu={r['cpu_s']:6.1f} s",
                flush=True,
            )
        print(
            f"mu={mu:<4} reference (force_tol=1e-5, fraction=0.25): Z={ref['Z']:.4f} phi={ref['phi']:.5f} "
            f"steps={ref['steps']} wall={ref['wall_s']:.1f} s",
            flush=True,
        )
    out = ROOT / "benchmarks" / "results" / "relax_accuracy.json"
    res = {
        "N": p.n,
        "phi_input": p.packing_fraction,
        "scene": "scenes/rcp-line.toml",
        "rows": rows,
        "machine": {
            "platform": platform.platform(),
            "cpu_count": os.cpu_count(),
            "loadavg_1_5_15": list(os.getloadavg()),
        },
    }
    with atomic_path(out) as tmp:
        Path(tmp).write_text(json.dumps(res, indent=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
