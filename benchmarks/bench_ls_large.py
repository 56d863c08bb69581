"""LS generator at large N (issue 15, item 2): cost per collision and memory, N = 10^4 … 10^6.

For each N, in a fresh process (so that its peak RSS is its own): the monodisperse fluid is
compressed from φ = 0.30 to 0.50 at growth rate 0.1, equilibrated for 5 N collisions, then
``--collisions`` collisions at φ = 0.50 without growth are timed.  Recorded: collisions per CPU
second of that last run (``time.process_time``) and per wall second, the compression's rate,
and ``ru_maxrss`` of the process.  ``--window`` sets the collisions per event window as a
multiple of N (default: the generator's own rule, ``min(max(20 N, 20000), max(10^6, 4 N))``).
What a user compares with: the same code at N = 10^4 (goals: cost per collision within 1.5× at
N = 10^5 and within 2× at 10^6), and a C event-driven code (Smallenburg's EDMD) for which the
issue measured the same 2× loss from N = 10^4 to 10^5.

    .venv/bin/python benchmarks/bench_ls_large.py [--sizes 1e4,1e5,1e6] [--collisions 2e7] [--window 20]
        [--out results/ls_large.json]
    .venv/bin/python benchmarks/bench_ls_large.py --jams 1e5 [--growth 0.02] --out results/ls_jams_n1e5.json

``--jams N`` instead jams N spheres at the default growth rate with hardpack and then with
spheropack (the PyPI package's C++ core, stop at p = 10^12), each in a fresh process one after
the other: wall and CPU time, collisions, φ, p, Z − 6 and peak RSS of each (what a user of
spheropack compares with).

Writes the JSON (``--out``, relative to benchmarks/) and prints a table.  About 1, 1 and 6 minutes of one
core for N = 10^4, 10^5 and 10^6.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))
from _machine import machine  # noqa: E402


def child(n: int, collisions: int, window: float | None) -> None:
    import resource

    from bench_ls import fluid_rate

    wc = None if window is None else int(window * n)
    r = fluid_rate(n=n, phi=0.5, collisions=collisions, seed=1, equilibrate=5, window_collisions=wc)
    comp = r["compression"]
    row = {
        "N": n,
        "phi": r["phi"],
        "window_collisions": wc,
        "collisions": r["collisions"],
        "coll_per_cpu_s": r["coll_per_s"],
        "coll_per_wall_s": r["coll_per_wall_s"],
        "cpu_s": r["cpu_s"],
        "compression": comp,
        "compression_coll_per_cpu_s": comp["collisions"] / comp["cpu_s"],
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    print(json.dumps(row))


def _in_child(*args) -> dict:
    """Run this script with ``args`` in a fresh process; its last stdout line (JSON) with the load
    average before and after.  A failing child's stderr is printed before the error."""
    load = list(os.getloadavg())
    proc = subprocess.run([sys.executable, __file__, *map(str, args)], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr)
        proc.check_returncode()
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    row["load_before"], row["load_after"] = load, list(os.getloadavg())
    return row


def jam_child(code: str, n: int, growth: float) -> None:
    import resource

    from bench_ls import jam, jam_spheropack

    row = jam(n, growth) if code == "hardpack" else jam_spheropack(n, growth)
    row["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps(row))


def jams(n: int, growth: float) -> list:
    """Rows of a hardpack and a spheropack jam of ``n`` spheres, each in its own process."""
    rows = []
    for code in ("hardpack", "spheropack"):
        row = _in_child("--jam-child", code, n, growth)
        rows.append(row)
        print(
            f"{row['code']:>18s}  N={n}  growth {growth}: {row['wall_s']:.1f} s wall, {row['cpu_s']:.1f} s CPU, "
            f"{row['collisions']:.3e} collisions ({row['coll_per_s']:.3e}/CPU-s), φ={row['phi']:.5f}, "
            f"p={row['p']:.2e}, Z-6={row['Z_minus_6']:.3f}, peak RSS {row['peak_rss_mib']:.0f} MiB, load {row['load_before'][0]:.1f}",
            flush=True,
        )
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e4,1e5,1e6")
    ap.add_argument("--collisions", default="2e7", help="timed collisions per size")
    ap.add_argument("--window", type=float, default=None, help="collisions per window, in units of N")
    ap.add_argument("--out", default="results/ls_large.json", help="result file, relative to benchmarks/")
    ap.add_argument("--jams", type=float, default=None, help="jam this N with hardpack and spheropack instead")
    ap.add_argument("--growth", type=float, default=0.02, help="growth rate of --jams (the generator's default)")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    ap.add_argument("--jam-child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.jam_child:
        code, n, g = args.jam_child
        jam_child(code, int(n), float(g))
        return 0
    if args.child:
        n, k, w = args.child
        child(int(n), int(k), None if w == "none" else float(w))
        return 0
    info = machine()
    if args.jams is not None:
        rows = jams(int(args.jams), args.growth)
        _write(HERE / args.out, {"machine": info, "jams": rows})
        return 0
    rows = []
    for n in (int(float(x)) for x in args.sizes.split(",")):
        w = "none" if args.window is None else args.window
        row = _in_child("--child", n, int(float(args.collisions)), w)
        rows.append(row)
        print(
            f"N={n:>8d}  fluid φ=0.50: {row['coll_per_cpu_s']:.3e} coll/CPU-s "
            f"({row['collisions']} collisions), compression 0.30→0.50: {row['compression_coll_per_cpu_s']:.3e} "
            f"coll/CPU-s, peak RSS {row['peak_rss_mib']:.0f} MiB, load {row['load_before'][0]:.1f}",
            flush=True,
        )
    base = rows[0]["coll_per_cpu_s"]
    for r in rows:
        print(f"N={r['N']:>8d}  cost per collision / N={rows[0]['N']}: {base / r['coll_per_cpu_s']:.2f}")
    _write(HERE / args.out, {"machine": info, "rows": rows})
    return 0


def _write(res: Path, doc: dict) -> None:
    from hardpack.atomic import atomic_path

    doc["machine"]["loadavg_after"] = list(os.getloadavg())
    with atomic_path(res, suffix=".json") as tmp:
        Path(tmp).write_text(json.dumps(doc, indent=1))
    print(f"wrote {res}")


if __name__ == "__main__":
    sys.exit(main())
