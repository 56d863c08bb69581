"""Speed of two source trees, alternating: the LS fluid and the relax step (issue 14's "no speed lost").

Each measurement runs in a fresh process with ``PYTHONPATH`` set to one tree (its own numba
cache, warmed first), using that tree's own ``benchmarks/bench_ls.py: fluid_rate`` (monodisperse
hard-sphere fluid, N = 10⁴, φ = 0.50, no growth) and ``benchmarks/bench_relax.py: bench_relax``
(N = 10⁴ LS packing, μ = 0.5, Tsuji damping, fixed time step, one core); the trees alternate
A, B, A, B, ... so that a drift of the machine's speed falls on both.  A user comparing a
refactor with its parent compares these two columns; the ratio B/A is what the issue bounds
(within 3 %).

    python benchmarks/speed_before_after.py --before /path/to/old/tree --after . --reps 5

Prints a table (medians, spread, load) and writes ``benchmarks/results/speed_before_after.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _machine import machine  # noqa: E402

CHILD = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1] + "/benchmarks")
what = sys.argv[2]
if what == "ls":
    import bench_ls
    r = bench_ls.fluid_rate(collisions=int(sys.argv[3]))
    print(json.dumps({"rate": r["coll_per_s"], "cpu_s": r["cpu_s"]}))
else:
    import bench_relax
    p = bench_relax.packing(10_000)
    r = bench_relax.bench_relax(p, 0.5, int(sys.argv[3]), bench_relax.time_step_red(p))
    print(json.dumps({"rate": r["particle_steps_per_s"], "cpu_s": r["cpu_s"], "contacts": r["contacts"]}))
"""


def measure(tree: Path, what: str, amount: int, cache: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache), NUMBA_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(tree), what, str(amount)],
        env=env,
        cwd=tree,
        capture_output=True,
        text=True,
        check=True,
    )
    rec = json.loads(out.stdout.strip().splitlines()[-1])
    rec["load"] = os.getloadavg()[0]
    return rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--before", type=Path, required=True, help="the old source tree (a git worktree)")
    ap.add_argument("--after", type=Path, default=HERE.parent, help="the new source tree (default: this one)")
    ap.add_argument("--reps", type=int, default=5, help="alternating pairs per benchmark")
    ap.add_argument("--collisions", type=int, default=5_000_000, help="LS fluid collisions per measurement")
    ap.add_argument("--steps", type=int, default=1000, help="relax steps per measurement")
    ap.add_argument("--output", type=Path, default=HERE / "results" / "speed_before_after.json")
    args = ap.parse_args(argv)
    trees = {"before": args.before.resolve(), "after": args.after.resolve()}
    caches = {k: Path(f"/tmp/coordinon_speed_{k}_numba") for k in trees}
    res = {"machine": machine(), "trees": {k: str(v) for k, v in trees.items()}, "runs": {}}
    for what, amount in (("ls", args.collisions), ("relax", args.steps)):
        for k in trees:  # warm-up: compile into each tree's cache, not timed
            measure(trees[k], what, max(amount // 10, 1), caches[k])
        runs = {k: [] for k in trees}
        for rep in range(args.reps):
            for k in trees:
                runs[k].append(measure(trees[k], what, amount, caches[k]))
            print(
                f"{what} rep {rep + 1}: before {runs['before'][-1]['rate']:.4g}  after {runs['after'][-1]['rate']:.4g}"
                f"  (load {runs['after'][-1]['load']:.2f})",
                flush=True,
            )
        res["runs"][what] = runs
    print()
    print("| benchmark | unit | before (median) | after (median) | after/before | load |")
    print("|---|---|---|---|---|---|")
    summary = {}
    for what, unit in (("ls", "collisions / CPU s"), ("relax", "particle-steps / CPU s")):
        b = [r["rate"] for r in res["runs"][what]["before"]]
        a = [r["rate"] for r in res["runs"][what]["after"]]
        loads = [r["load"] for k in trees for r in res["runs"][what][k]]
        ratio = statistics.median(a) / statistics.median(b)
        summary[what] = {"before_median": statistics.median(b), "after_median": statistics.median(a), "ratio": ratio}
        print(
            f"| {what} | {unit} | {statistics.median(b):.4g} ({min(b):.3g}–{max(b):.3g}) | "
            f"{statistics.median(a):.4g} ({min(a):.3g}–{max(a):.3g}) | {ratio:.3f} | {min(loads):.1f}–{max(loads):.1f} |"
        )
    res["summary"] = summary
    res["finished"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    args.output.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.output.with_suffix(".tmp")
    tmp.write_text(json.dumps(res, indent=1))
    tmp.replace(args.output)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
