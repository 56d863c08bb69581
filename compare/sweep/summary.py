"""Seed averages of a sweep: mean ± standard error per (N, line, μ), from the index rows.

The workers' analysis rows (:func:`compare.analyze.analyze`, one per run) are grouped by
(N, protocol, μ) and averaged over the seeds: for each quantity the mean and the standard error
s.e. = s / √n (s the sample standard deviation, ddof = 1; NaN for a single seed).  The report
of a sweep writes the result as ``summary.md`` and ``summary.json``;
``python -m compare.sweep.summary runs/<sweep>/index.jsonl`` prints the table of any index.

The columns are the paper's: φ, Z (force-carrying contacts of non-rattlers), g_z(0),
z = g_z(0.04) (Eq. dgz), the rattler count, ⟨w^s⟩ / (2√3/z) (Eq. vor2 against the mean-field
volume function of Eq. hamil) and φ_theory(Z) = Z / (Z + 2√3) (the RLP line of Eq. hamil with
1/φ = w + 1), plus the runs' wall time.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from compare.theory import TWO_SQRT3

#: (column, description) of the averaged quantities, in table order
COLUMNS = (
    ("phi", "φ"),
    ("Z", "Z (forces)"),
    ("Z_gz0", "g_z(0)"),
    ("z", "z = g_z(0.04)"),
    ("n_rattlers", "rattlers"),
    ("ws_ratio", "⟨w^s⟩ / (2√3/z)"),
    ("phi_theory_Z", "φ_theory(Z)"),
    ("wall_s", "wall s"),
)


def _quantities(row: dict) -> dict | None:
    """The averaged quantities of one index row, or None if it has no analysis."""
    a = row.get("analysis") or {}
    if a.get("phi") is None:
        return None
    z_mech, ws, ws_th = a.get("Z"), a.get("ws_mean"), a.get("ws_theory")
    return {
        "phi": a["phi"],
        "Z": z_mech,
        "Z_gz0": a.get("Z_gz0"),
        "z": a.get("z"),
        "n_rattlers": a.get("n_rattlers"),
        "ws_ratio": None if ws is None or not ws_th else ws / ws_th,
        "phi_theory_Z": None if z_mech is None else z_mech / (z_mech + TWO_SQRT3),
        "wall_s": row.get("wall_s"),
    }


def mean_se(values) -> tuple[float, float]:
    """Mean and standard error (s / √n, ddof = 1) of the finite values; NaN where undefined."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return math.nan, math.nan
    if v.size == 1:
        return float(v[0]), math.nan
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(v.size))


def seed_summary(rows) -> list[dict]:
    """Mean ± s.e. over seeds for each (N, protocol, μ) of the finished relaxations.

    Parameters
    ----------
    rows : iterable of dict
        Index rows (``index.jsonl``); LS runs, failed runs and rows without analysis are skipped.

    Returns
    -------
    list of dict
        One dict per group, sorted by N, protocol and μ (``"inf"`` last): ``n``, ``protocol``,
        ``mu`` (the label), ``seeds`` (list), ``converged`` (how many of them), and for each
        column of :data:`COLUMNS` the keys ``<column>`` (mean) and ``<column>_se``.
    """
    groups: dict[tuple, list] = {}
    for r in rows:
        if r.get("kind") == "ls" or r.get("status") not in ("done", "unconverged"):
            continue
        q = _quantities(r)
        if q is None:
            continue
        mu = r.get("mu")
        if mu is None:
            label = "scene"  # the scene's own μ (a sweep always sets one; other indexes may not)
        elif mu == "inf" or (isinstance(mu, float) and math.isinf(mu)):
            label = "inf"
        else:
            label = format(float(mu), "g")
        groups.setdefault((r.get("n"), r["kind"], label), []).append((r, q))

    def order(item):
        (n, proto, label), _ = item
        mu = {"inf": math.inf, "scene": -1.0}.get(label)
        return (n or 0, proto, float(label) if mu is None else mu)

    out = []
    for (n, proto, mu), members in sorted(groups.items(), key=order):
        entry = {
            "n": n,
            "protocol": proto,
            "mu": mu,
            "seeds": sorted(r.get("seed") for r, _ in members if r.get("seed") is not None),
            "converged": sum(1 for r, _ in members if r.get("converged")),
        }
        for col, _ in COLUMNS:
            entry[col], entry[col + "_se"] = mean_se(q[col] for _, q in members)
        out.append(entry)
    return out


def _fmt(mean: float, se: float, digits: int) -> str:
    if not math.isfinite(mean):
        return "–"
    text = f"{mean:.{digits}f}"
    return text if not math.isfinite(se) else f"{text} ± {se:.{digits}f}"


#: decimals printed per column
_DIGITS = {"phi": 4, "Z": 3, "Z_gz0": 2, "z": 3, "n_rattlers": 0, "ws_ratio": 3, "phi_theory_Z": 4, "wall_s": 0}


def markdown(summary: list[dict]) -> str:
    """The summary as a Markdown table (mean ± s.e.; μ = ∞ written as ∞)."""
    head = ["N", "line", "μ", "seeds (converged)"] + [label for _, label in COLUMNS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in summary:
        mu = "∞" if e["mu"] == "inf" else e["mu"]
        cells = [str(e["n"]), e["protocol"].upper(), mu, f"{len(e['seeds'])} ({e['converged']})"]
        cells += [_fmt(e[c], e[c + "_se"], _DIGITS[c]) for c, _ in COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_summary(dest: Path, rows) -> list[dict]:
    """Write ``summary.md`` and ``summary.json`` into ``dest``; returns the summary."""
    from hardpack.atomic import atomic_path

    summary = seed_summary(rows)
    dest = Path(dest)
    for name, text in (
        ("summary.md", markdown(summary)),
        ("summary.json", json.dumps(summary, indent=1, allow_nan=True) + "\n"),
    ):
        with atomic_path(dest / name) as tmp:
            Path(tmp).write_text(text, encoding="utf-8")
    return summary


def read_index(path) -> list[dict]:
    """The rows of an ``index.jsonl`` (one JSON object per line)."""
    with open(path, encoding="utf-8") as fh:
        return [json.loads(line) for line in fh if line.strip()]


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m compare.sweep.summary runs/<sweep>/index.jsonl", file=sys.stderr)
        return 2
    print(markdown(seed_summary(read_index(args[0]))), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
