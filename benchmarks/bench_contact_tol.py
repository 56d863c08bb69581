"""Effect of the hard-sphere contact tolerance on Z, g_z(0) and rattlers (docs/analysis.md).

Inputs: the third-party jammed packing (N = 10000, φ = 0.6465, force-biased algorithm,
tests/data/packing-generation-n10000) and every data_small/*.h5 present
(LS packings from hardpack, when they exist).
Run:  .venv/bin/python benchmarks/bench_contact_tol.py
Writes benchmarks/results/contact_tol.json and prints a table.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _machine import machine  # noqa: E402

from compare.coordination import Coordination, hard_sphere_contacts  # noqa: E402
from hardpack import read  # noqa: E402
from hardpack.export import read_xyzd  # noqa: E402

VALIDATION = HERE.parent / "tests" / "data" / "packing-generation-n10000" / "packing.xyzd"
TOLS = (1e-12, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 4e-2)


def main():
    info = machine()
    inputs = [("validation N=10000", read_xyzd(VALIDATION, diameter=1.0))]
    for path in sorted((HERE.parent / "data_small").glob("*.h5")):
        if path.name.endswith(".ckpt.h5"):
            continue  # LS checkpoints of runs still in progress
        try:
            inputs.append((path.name, read(path)))
        except (OSError, ValueError) as exc:
            print(f"# skipped {path.name}: {exc}", file=sys.stderr)
    rows = []
    for name, p in inputs:
        t = time.perf_counter()
        pairs = hard_sphere_contacts(p, contact_tol=max(TOLS))
        for tol in TOLS:
            c = Coordination(contact_tol=tol, dr=0.04).compute(p, pairs=pairs)
            rows.append(
                {
                    "input": name,
                    "N": p.n,
                    "phi": p.packing_fraction,
                    "contact_tol": tol,
                    "Z": c.Z,
                    "Z_gz0": c.Z_gz0,
                    "n_rattlers": c.n_rattlers,
                    "rattler_fraction": c.n_rattlers / p.n,
                }
            )
        rows[-1]["time_s_all_tols"] = time.perf_counter() - t
    print(f"machine: {info['platform']}, {info['cpu_count']} cores, load {info['loadavg_1_5_15']}")
    print("input | contact_tol | Z (non-rattlers) | g_z(0) | rattlers")
    for r in rows:
        print(f"{r['input']} | {r['contact_tol']:.0e} | {r['Z']:.4f} | {r['Z_gz0']:.4f} | {r['n_rattlers']}")
    out = HERE / "results" / "contact_tol.json"
    from hardpack.atomic import atomic_path

    with atomic_path(out, suffix=".json") as tmp:
        Path(tmp).write_text(json.dumps({"machine": info, "rows": rows}, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
