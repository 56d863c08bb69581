"""Markdown tables from benchmarks/results/rlp_protocol.json (bench_rlp_protocol.py).

    python benchmarks/rlp_protocol_tables.py [--phases] [--prefix NAME ...]

Rows are grouped over seeds (name without the _s<seed> suffix): mean ± s.e. where there are several.
Wall time is the run's own time from the first time step to the end (compilation and the random
start excluded); CPU s is the whole worker process (kernel loading included), on the shared 2-core
machine under the load given in the JSON (5-min load average at the end of the run).
"""

import argparse
import json
import math
import re
from collections import defaultdict
from pathlib import Path

OUT = Path(__file__).resolve().parent / "results" / "rlp_protocol.json"


def ms(xs, fmt):
    if len(xs) == 1:
        return format(xs[0], fmt)
    m = sum(xs) / len(xs)
    se = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1) / len(xs))
    return f"{format(m, fmt)} ± {format(se, fmt)}"


def run_wall(r):
    tr = r["trace"]
    return tr[-1]["wall_s"] - tr[0]["wall_s"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--phases", action="store_true")
    ap.add_argument("--prefix", nargs="*", default=None)
    a = ap.parse_args()
    res = {k: v for k, v in json.loads(OUT.read_text()).items() if "error" not in v}
    groups = defaultdict(list)
    for k, r in res.items():
        if a.prefix and not any(k.startswith(p) for p in a.prefix):
            continue
        groups[re.sub(r"_s\d+$", "", k)].append(r)
    if a.phases:
        print(
            "| run | μ | N | seeds | dilute steps (wall s) | approach steps (wall s) | creep steps (wall s) "
            "| φ at z = 3 | φ at P_t first | φ final |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|")
        for g, rs in sorted(groups.items()):
            cells = []
            for ph in ("dilute", "approach", "creep"):
                cells.append(
                    ms([r["phases"][ph]["steps"] for r in rs], ".0f")
                    + " ("
                    + ms([r["phases"][ph]["wall_s"] for r in rs], ".0f")
                    + ")"
                )
            print(
                f"| {g} | {rs[0]['mu']:g} | {rs[0]['n']} | {','.join(str(r['seed']) for r in rs)} | "
                + " | ".join(cells)
                + f" | {ms([r['phases']['phi_z3'] for r in rs], '.4f')} | "
                f"{ms([r['phases']['phi_first_target'] for r in rs], '.4f')} | {ms([r['phi'] for r in rs], '.4f')} |"
            )
        return
    print("| run | μ | N | seeds | φ | Z | rattlers | steps | run wall s | CPU s | static | load |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for g, rs in sorted(groups.items()):
        st = sum(r["static"] for r in rs)
        print(
            f"| {g} | {rs[0]['mu']:g} | {rs[0]['n']} | {','.join(str(r['seed']) for r in rs)} | "
            f"{ms([r['phi'] for r in rs], '.4f')} | {ms([r['Z'] for r in rs], '.3f')} | "
            f"{ms([r['n_rattlers'] for r in rs], '.0f')} | {ms([r['steps'] for r in rs], '.0f')} | "
            f"{ms([run_wall(r) for r in rs], '.0f')} | {ms([r['cpu_s'] for r in rs], '.0f')} | {st}/{len(rs)} | "
            f"{ms([r['machine']['loadavg_1_5_15'][1] for r in rs], '.1f')} |"
        )
        for r in rs:
            for d in r.get("decompress", []):
                print(
                    f"| ↳ s{r['seed']} P_t = {d['P_target_pa']:g} Pa | | | | {d['phi']:.5f} | {d['Z']:.3f} | "
                    f"{d['n_rattlers']} | {d['steps']} | {d['wall_s']:.0f} | | {'yes' if d['converged'] else 'no'} | |"
                )


if __name__ == "__main__":
    main()
