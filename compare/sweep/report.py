"""The report of a sweep: :func:`compare.report.write_report` of the finished relaxations,
drawn from the analysis rows that the workers already wrote into the index.

Each worker analyses its packing (:func:`compare.analyze.analyze`) for its index row, so the
report does not analyse the files again: it takes those rows and computes only the arrays its
figures draw that the index does not hold (the g_z curves and the Voronoi volumes of the
histogram; see ``rows=`` of :func:`~compare.report.write_report`).  Rows without a full
analysis (``[analysis] enabled = false``, a custom analyzer) make it analyse the files as before.
"""

from __future__ import annotations

import math
from pathlib import Path


def report_rows(outdir: Path, rows) -> tuple[list[Path], list[dict] | None]:
    """The files of the finished relaxations and their analysis rows, ready for ``write_report``.

    Returns
    -------
    paths : list of Path
        ``<outdir>/<path>`` of every ``done`` or ``unconverged`` run that is not an LS run.
    analysed : list of dict or None
        Their ``analysis`` rows with ``file`` set to the path and null read back as NaN for
        the float keys (:data:`compare.analyze.FLOAT_KEYS`); None if any row lacks a key of
        :data:`compare.analyze.ROW_KEYS` (then the report analyses the files).
    """
    from compare.analyze import FLOAT_KEYS, ROW_KEYS

    paths, analysed = [], []
    for r in rows:
        if r["status"] not in ("done", "unconverged") or r["kind"] == "ls":
            continue
        path = Path(outdir) / r["path"]
        paths.append(path)
        a = r.get("analysis") or {}
        if analysed is not None and all(k in a for k in ROW_KEYS if k != "file"):
            row = {k: (math.nan if v is None and k in FLOAT_KEYS else v) for k, v in a.items()}
            row["file"] = str(path)
            analysed.append(row)
        else:
            analysed = None
    return paths, analysed


def draw_report(outdir: Path, rows, prog, analysis_options: dict):
    """The compare report of the finished relaxations; (folder, None) or (None, error text)."""
    try:
        from compare.report import write_report
    except ImportError as exc:
        prog.event(f"report skipped: compare.report is not available ({exc})")
        return None, None
    paths, analysed = report_rows(outdir, rows)
    if not paths:
        return None, None
    dest = outdir / "report"
    dest.mkdir(exist_ok=True)
    try:
        write_report(paths, dest, rows=analysed, progress=prog.enabled, **analysis_options)
        if analysed is not None:
            from compare.sweep.summary import write_summary

            write_summary(dest, rows)  # mean ± s.e. over seeds per (N, line, μ)
    except Exception as exc:
        text = f"{type(exc).__name__}: {exc}"
        prog.event(f"report FAILED: {text}")
        return None, text
    prog.event(f"report written to {dest}")
    return dest, None
