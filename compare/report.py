"""A self-contained HTML report with PNG figures (matplotlib Agg, pyvista off-screen).

``write_report(inputs, outdir)`` analyses every packing (:func:`compare.analyze.analyze`;
with ``rows=`` it takes those rows instead, e.g. a sweep's index, and computes only the
g_z curves and Voronoi volumes the figures draw) and writes into ``outdir``:

- ``phase_diagram.png`` — the triangle (RCP line, RLP line, G-line), iso-compactivity
  lines of Eq. (partition) and the measured (Z, φ) coloured by μ;
- ``gz.png`` — g_z(Δr) of Eq. (dgz), one panel per protocol (RCP / RLP / other);
- ``coordination_mu.png`` — z and Z versus μ;
- ``voronoi_hist.png`` — reduced Voronoi volumes with the k-Gamma fit;
- ``ws.png`` — ⟨w^s⟩ (Eq. (vor2)) versus 2√3/z (Eq. (hamil));
- ``snapshot_<k>.png`` — pyvista snapshots (spheres coloured by Z, rattlers grey,
  force chains when a contact table exists);
- ``index.html`` — the figures and the table; relative links only, opens without a server;
- ``table.json`` — the rows.

Every file is written atomically.
"""

from __future__ import annotations

import html
import inspect
import json
import math
from pathlib import Path

import numpy as np

from . import theory
from ._progress import Progress
from .analyze import ROW_KEYS, analyze, json_safe

#: Iso-compactivity lines drawn in the phase diagram (units of V_g).
ISO_X = (0.002, 0.005, 0.01, 0.02, 0.05, math.inf)
#: Packings drawn in the Voronoi-volume histogram (the first ones given).
HIST_MAX = 6


def _figure(w=6.0, h=4.5):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path):
    from hardpack.atomic import atomic_path

    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    return Path(path).name


def plot_phase_diagram(rows, path, h_z: float = theory.H_Z_DEFAULT):
    """Phase diagram in the (Z, φ) plane with measured points coloured by μ."""
    fig = _figure()
    ax = fig.add_subplot()
    Zs = np.linspace(theory.Z_MIN, theory.Z_MAX, 81)
    tri = theory.triangle()
    ax.fill(tri[:, 0], tri[:, 1], color="gold", alpha=0.25, label="theory triangle")
    ax.plot(Zs, theory.phi_of_z(Zs), "k-", lw=1.5, label="RLP line φ = Z/(Z+2√3)")
    ax.plot([4, 6], [theory.PHI_RCP] * 2, "k--", lw=1.5, label=f"RCP line φ = {theory.PHI_RCP:.4f}")
    ax.plot([4, 4], [theory.PHI_RLP, theory.PHI_RCP], "k:", lw=1.5, label="G-line Z = 4")
    cmap = __import__("matplotlib").colormaps["coolwarm"]
    for n, X in enumerate(ISO_X):
        ax.plot(
            Zs[:-1],
            theory.phi_iso_x(Zs[:-1], X, h_z),
            color=cmap(n / max(1, len(ISO_X) - 1)),
            lw=0.8,
            label=f"X = {X:g}" if math.isfinite(X) else "X = ∞",
        )
    Z = np.array([r["Z"] for r in rows], float)
    phi = np.array([r["phi"] for r in rows], float)
    mu = np.array([np.nan if r.get("mu") is None else float(r["mu"]) for r in rows])
    has = np.isfinite(mu)
    if has.any():
        # μ spans decades (0, 1e-3 ... 1e6 for "∞"): colour by log10 μ, with μ = 0 drawn a
        # decade below the smallest positive μ (and said so on the colour bar).
        positive = mu[has & (mu > 0)]
        floor = positive.min() / 10.0 if positive.size else 1e-3
        cval = np.log10(np.where(mu > 0, mu, floor))
        vmin, vmax = float(np.nanmin(cval[has])), float(np.nanmax(cval[has]))
        protocol = np.array([str(r.get("protocol") or "") for r in rows])
        sc = None
        for name, marker in (("rcp", "o"), ("rlp", "^"), ("", "D")):
            sel = has & ((protocol == name) if name else ~np.isin(protocol, ["rcp", "rlp"]))
            if sel.any():
                sc = ax.scatter(
                    Z[sel],
                    phi[sel],
                    c=cval[sel],
                    vmin=vmin,
                    vmax=vmax + (vmin == vmax),
                    cmap="viridis",
                    marker=marker,
                    edgecolor="k",
                    zorder=5,
                    s=40,
                    label={"rcp": "RCP-line runs", "rlp": "RLP-line runs"}.get(name, "other runs"),
                )
        fig.colorbar(sc, ax=ax, label=f"log10 μ  (μ = 0 drawn at {np.log10(floor):g})")
    if (~has).any():
        ax.scatter(Z[~has], phi[~has], c="grey", marker="s", edgecolor="k", zorder=5, s=40, label="no μ (hard spheres)")
    ax.set_xlabel("mechanical coordination Z")
    ax.set_ylabel("packing fraction φ")
    ax.set_title(f"Phase diagram (iso-X lines with h_z = {h_z:g})")
    lo = min(theory.PHI_RLP, np.nanmin(phi) if phi.size else 1) - 0.01
    hi = max(theory.PHI_RCP, np.nanmax(phi) if phi.size else 0) + 0.01
    ax.set_ylim(lo, hi)
    ax.set_xlim(3.8, max(6.2, np.nanmax(Z) + 0.1 if Z.size else 6.2))
    ax.legend(fontsize=6, loc="lower right")
    return _save(fig, path)


def plot_gz(curves, path):
    """g_z(Δr) per packing, one panel per protocol."""
    groups = {}
    for label, protocol, dr, gz in curves:
        groups.setdefault(protocol or "other", []).append((label, dr, gz))
    names = sorted(groups)
    fig = _figure(5.0 * len(names), 4.0)
    for k, name in enumerate(names):
        ax = fig.add_subplot(1, len(names), k + 1)
        for label, dr, gz in groups[name]:
            ax.plot(dr, gz, lw=1, label=label)
        ax.axvline(0.04, color="grey", ls=":", lw=1)
        ax.set_xlabel("Δr = (r − R)/(2R)")
        ax.set_ylabel("g_z(Δr)")
        ax.set_title({"rcp": "RCP line", "rlp": "RLP line"}.get(name, name))
        ax.legend(fontsize=6)
    return _save(fig, path)


def plot_coordination_mu(rows, path):
    """z and Z versus μ, one line per protocol (or versus packing index when no μ is known).

    μ spans decades and includes 0, so the axis is symmetric-log with its linear
    part below the smallest positive μ; runs without μ (hard spheres) are left out
    of a μ plot, and a plot with no μ at all falls back to the packing index.
    """
    fig = _figure()
    ax = fig.add_subplot()
    mu = np.array([np.nan if r.get("mu") is None else float(r["mu"]) for r in rows])
    known = np.isfinite(mu)
    protocol = np.array([str(r.get("protocol") or "other") for r in rows])
    if known.any():
        groups = [(name, known & (protocol == name)) for name in sorted(set(protocol[known]))]
        x = mu
    else:
        groups = [("", np.ones(len(rows), bool))]
        x = np.arange(len(rows), dtype=float)
    styles = {"rcp": "-", "rlp": "--"}
    for name, sel in groups:
        idx = np.flatnonzero(sel)[np.argsort(x[sel], kind="stable")]
        tag = {"rcp": "RCP line", "rlp": "RLP line"}.get(name, name)
        tag = f" ({tag})" if tag else ""
        ls = styles.get(name, "-")
        for key, marker, color, what in (
            ("z", "o", "C0", "z = g_z(0.04)"),
            ("Z", "s", "C1", "Z (mechanical)"),
            ("Z_gz0", "^", "C2", "g_z(0)"),
        ):
            ax.plot(
                x[idx],
                np.array([rows[k][key] for k in idx], float),
                marker=marker,
                ls=ls,
                color=color,
                label=what + tag,
                ms=5,
                mfc="white" if name == "rlp" else color,
            )
    ax.axhline(6, color="grey", lw=0.8)
    ax.axhline(4, color="grey", lw=0.8)
    if known.any():
        positive = mu[known & (mu > 0)]
        ax.set_xscale("symlog", linthresh=float(positive.min()) if positive.size else 1e-2)
        ax.set_xlim(left=0.0)
        ax.set_xlabel("friction μ (symmetric log axis; μ = 0 at the left edge)")
    else:
        ax.set_xlabel("packing (no μ recorded)")
    ax.set_ylabel("coordination")
    ax.legend(fontsize=6, ncol=2)
    return _save(fig, path)


def plot_voronoi_hist(vols, path):
    """Histogram of reduced Voronoi volumes with the k-Gamma fit (Aste et al. 2007)."""
    from .voronoi import kgamma_fit, kgamma_pdf

    fig = _figure()
    ax = fig.add_subplot()
    for label, v in vols[:HIST_MAX]:
        fit = kgamma_fit(v)
        counts, edges, _ = ax.hist(v, bins=60, density=True, histtype="step", label=f"{label}")
        x = np.linspace(edges[0], edges[-1], 300)
        ax.plot(
            x, kgamma_pdf(x, fit["k"], fit["v_mean"], fit["v_min"]), "--", lw=1, label=f"k-Gamma, k = {fit['k']:.2f}"
        )
    ax.set_xlabel("Voronoi volume / grain volume")
    ax.set_ylabel("probability density")
    ax.legend(fontsize=6)
    return _save(fig, path)


def plot_ws(rows, path):
    """⟨w^s⟩ measured versus the mean-field 2√3/z of Eq. (hamil)."""
    fig = _figure(4.5, 4.5)
    ax = fig.add_subplot()
    x = np.array([r["ws_theory"] for r in rows], float)
    y = np.array([r["ws_mean"] for r in rows], float)
    ax.scatter(x, y, edgecolor="k", zorder=3)
    lim = [min(x.min(), y.min()) * 0.95, max(x.max(), y.max()) * 1.05]
    ax.plot(lim, lim, "k--", lw=1, label="⟨w^s⟩ = 2√3/z")
    ax.set_xlabel("2√3 / z")
    ax.set_ylabel("⟨w^s⟩ measured")
    ax.legend(fontsize=8)
    return _save(fig, path)


def _label(row, k):
    name = Path(str(row.get("file") or f"packing {k}")).name or f"packing {k}"
    if row.get("mu") is not None:
        name += f" (μ={row['mu']:g})"
    return name


def _analyze_default(name: str):
    """The default of a keyword argument of :func:`compare.analyze.analyze` (``dr_max``, ...)."""
    from .analyze import analyze as analyze_fn

    return inspect.signature(analyze_fn).parameters[name].default


def _figure_arrays(inputs, rows, n_snapshots: int, progress: bool, analyze_kwargs: dict, prog):
    """g_z curves (every input), Voronoi volumes (the first :data:`HIST_MAX`) and the packings of
    the snapshots, for packings whose rows are known: the same arrays :func:`analyze` computes,
    without the rest of the analysis (coordination, rattlers, Eq. (vor1) quadrature)."""
    from ._checks import as_packing
    from .gz import GZ
    from .voronoi import Voronoi

    dr_max = analyze_kwargs.get("dr_max", _analyze_default("dr_max"))
    contact_tol = analyze_kwargs.get("contact_tol", _analyze_default("contact_tol"))
    curves, vols, packings = [], [], []
    for k, (item, row) in enumerate(zip(inputs, rows)):
        p = as_packing(item)
        label = _label(row, k)
        gz = GZ(dr_max=dr_max, contact_tol=contact_tol).compute(p)
        curves.append((label, row.get("protocol"), gz.dr, gz.gz))
        if k < HIST_MAX:
            vols.append((label, Voronoi(progress=progress).compute(p).reduced_volumes))
        if k < n_snapshots:
            packings.append(p)
        prog.say(f"g_z and Voronoi volumes {k + 1}/{len(inputs)}", force=True)
    return curves, vols, packings


def _html_page(rows, figs, snap_html, h_z: float) -> str:
    """The text of ``index.html``: the settings, the table of rows, the figures and the snapshots."""
    table_keys = [k for k in ROW_KEYS if k not in ("dr", "contact_tol", "h_z")]
    head = "".join(f"<th>{html.escape(k)}</th>" for k in table_keys)
    body = []
    for r in rows:
        cells = []
        for key in table_keys:
            v = r.get(key)
            if key == "file":
                v = Path(str(v)).name if v else "-"
            cells.append(
                f"<td>{html.escape(f'{v:.5g}' if isinstance(v, float) else ('-' if v is None else str(v)))}</td>"
            )
        body.append("<tr>" + "".join(cells) + "</tr>")
    fig_html = "\n".join(
        f"<section><h2>{html.escape(t)}</h2><img src='{f}' alt='{html.escape(t)}'><p>{html.escape(c)}</p></section>"
        for t, f, c in figs
    )
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>coordinon report</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:auto}} img{{max-width:100%}}
table{{border-collapse:collapse;font-size:12px}} td,th{{border:1px solid #ccc;padding:2px 4px}}
.warn{{color:#a00}}</style></head><body>
<h1>coordinon report: {len(rows)} packing(s)</h1>
<p>Theory: Song, Wang &amp; Makse, "Theory of random packings". φ_RCP = {theory.PHI_RCP:.6f},
φ_RLP = {theory.PHI_RLP:.6f}. Settings: Δr = {rows[0]["dr"]:g}, contact tolerance = {rows[0]["contact_tol"]:g}
(relative gap), h_z = {h_z:g}.</p>
<h2>Table</h2><table><tr>{head}</tr>
{"".join(body)}
</table>
{fig_html}
<section><h2>Snapshots</h2>{"".join(snap_html) or "<p>none</p>"}</section>
</body></html>
"""


def write_report(
    inputs,
    outdir,
    *,
    rows=None,
    snapshots: bool = True,
    max_snapshots: int = 4,
    progress: bool = True,
    h_z: float = theory.H_Z_DEFAULT,
    snapshot_size=(600, 600),
    **analyze_kwargs,
):
    """Analyse packings and write ``outdir/index.html`` with figures.

    Parameters
    ----------
    inputs : sequence of hardpack.Packing or paths
    outdir : str or os.PathLike
        Created if missing.
    rows : sequence of dict, optional
        The :func:`compare.analyze.analyze` rows of ``inputs`` (one per input, same
        order, made with the same ``analyze_kwargs`` and ``h_z``), e.g. from a sweep
        index.  The packings are then not analysed again: only the g_z curves (every
        input) and the Voronoi volumes (the first :data:`HIST_MAX`) the figures draw
        are computed, and the packings of the snapshots read.
    snapshots : bool
        Render pyvista snapshots of the first ``max_snapshots`` packings.  If
        rendering cannot start the report says why (the system library
        needed) instead of failing.
    h_z : float
        Constant of Eq. (g) for the iso-X lines and X estimates.
    **analyze_kwargs
        Passed to :func:`compare.analyze.analyze` (``dr``, ``contact_tol``, ...).

    Returns
    -------
    pathlib.Path of ``index.html``.
    """
    from hardpack.atomic import atomic_path

    inputs = list(inputs)
    if not inputs:
        raise ValueError("inputs: no packings given; pass one or more packing files")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    prog = Progress("report", enabled=progress)
    if rows is not None:
        rows = [dict(r) for r in rows]
        if len(rows) != len(inputs):
            raise ValueError(f"rows: {len(rows)} rows for {len(inputs)} inputs; give one row per input")
        curves, vols, packings = _figure_arrays(
            inputs, rows, max_snapshots if snapshots else 0, progress, analyze_kwargs, prog
        )
    else:
        rows, curves, vols, packings = [], [], [], []
        for k, item in enumerate(inputs):
            row, det = analyze(item, details=True, progress=progress, h_z=h_z, **analyze_kwargs)
            rows.append(row)
            label = _label(row, k)
            curves.append((label, row.get("protocol"), det["gz"].dr, det["gz"].gz))
            vols.append((label, det["voronoi"].reduced_volumes))
            packings.append(det["packing"])
            prog.say(f"analysed {k + 1}/{len(inputs)}", force=True)
    figs = [
        (
            "Phase diagram",
            plot_phase_diagram(rows, outdir / "phase_diagram.png", h_z),
            "RCP line, RLP line and G-line bound the theory's triangle; coloured lines are iso-compactivity "
            "lines φ(Z; X) from Eq. (partition) with g(z) = h_z^z (Eq. (g)); points are the packings.",
        ),
        (
            "g_z(Δr)",
            plot_gz(curves, outdir / "gz.png"),
            "Eq. (dgz); g_z(0) is the mechanical Z, g_z(0.04) the geometrical z (dotted line).",
        ),
        (
            "Coordination versus friction",
            plot_coordination_mu(rows, outdir / "coordination_mu.png"),
            "Geometrical z, mechanical Z (rattlers excluded) and g_z(0) (all particles).",
        ),
        (
            "Voronoi volumes",
            plot_voronoi_hist(vols, outdir / "voronoi_hist.png"),
            "Exact periodic Voronoi cells (freud/voro++) in units of the grain volume, with the k-Gamma "
            "fit of Aste et al. (2007).",
        ),
        (
            "Mean-field volume law",
            plot_ws(rows, outdir / "ws.png"),
            "Measured ⟨w^s⟩ (Eq. (vor2), average over particles and directions) versus 2√3/z (Eq. (hamil)).",
        ),
    ]
    snap_html = []
    if snapshots:
        from .render import RenderError, render

        for k, p in enumerate(packings[:max_snapshots]):
            name = f"snapshot_{k}.png"
            try:
                render(
                    p,
                    outdir / name,
                    color="Z",
                    forces=p.contacts is not None and "fn" in p.contacts,
                    window_size=snapshot_size,
                )
            except RenderError as exc:
                snap_html.append(f"<p class='warn'>Snapshots skipped: {html.escape(str(exc))}</p>")
                break
            snap_html.append(
                f"<figure><img src='{name}' alt='snapshot {k}'><figcaption>"
                f"{html.escape(_label(rows[k], k))}: spheres coloured by contacts Z_i, "
                "rattlers grey, force chains as tubes ∝ |F| (relaxed packings).</figcaption></figure>"
            )
            prog.say(f"snapshot {k + 1}")
    doc = _html_page(rows, figs, snap_html, h_z)
    index = outdir / "index.html"
    with atomic_path(index, suffix=".html") as tmp:
        Path(tmp).write_text(doc, encoding="utf-8")
    with atomic_path(outdir / "table.json", suffix=".json") as tmp:
        Path(tmp).write_text(json.dumps(json_safe(rows), indent=1, allow_nan=False), encoding="utf-8")
    return index
