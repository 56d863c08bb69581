"""One table row per packing: everything the paper predicts, measured.

:func:`analyze` shares one neighbour search between g_z (Eq. (dgz)), the
coordination numbers and the rattlers, then computes the exact Voronoi cells
(freud) and Eq. (vor1)/(vor2) by quadrature, and places the packing in the
phase diagram (Eq. (partition)).
"""

from __future__ import annotations

import math
import time
import warnings
from pathlib import Path

import numpy as np

from . import theory
from ._checks import as_packing, check_distinct, check_positive
from ._progress import Progress
from ._threads import threaded
from .coordination import Coordination, force_contacts
from .gz import GZ

#: Relative radius spread std(R)/mean(R) above which a packing counts as polydisperse.
POLY_TOL = 1e-3


class NoContactsWarning(UserWarning):
    """A packing has no contacts at the analysis' contact tolerance: every sphere is a rattler."""


#: Keys of the row returned by :func:`analyze`, in table order.
ROW_KEYS = (
    "file",
    "N",
    "phi",
    "polydispersity",
    "Z",
    "Z_source",
    "Z_gz0",
    "Z_minus_Z_gz0",
    "Z_hard",
    "Z_forces",
    "z",
    "n_rattlers",
    "ws_mean",
    "ws_theory",
    "vvor_mean",
    "vvor_reduced_mean",
    "vquad_rel_err",
    "k_gamma",
    "mu",
    "protocol",
    "X_estimate",
    "phi_theory_z",
    "dr",
    "contact_tol",
    "h_z",
)
#: Keys of the row that always hold a float (NaN or ±inf when undefined, never None).  In a row
#: read back from JSON, where NaN and ±inf may have become null (a sweep index), null there means NaN.
FLOAT_KEYS = (
    "phi",
    "polydispersity",
    "Z",
    "Z_gz0",
    "Z_minus_Z_gz0",
    "Z_hard",
    "z",
    "ws_mean",
    "ws_theory",
    "vvor_mean",
    "vvor_reduced_mean",
    "vquad_rel_err",
    "k_gamma",
    "X_estimate",
    "phi_theory_z",
    "dr",
    "contact_tol",
    "h_z",
)


@threaded
def analyze(
    packing,
    *,
    dr: float = 0.04,
    contact_tol: float = 1e-6,
    dr_max: float = 1.2,
    n_directions: int = 400,
    min_contacts: int = 4,
    force_tol: float = 0.0,
    h_z: float = theory.H_Z_DEFAULT,
    seed: int | None = 0,
    progress: bool = True,
    details: bool = False,
    threads: int | None = None,
):
    """Measure one packing.

    Parameters
    ----------
    packing : hardpack.Packing or path
    dr : float
        Δr of the geometrical coordination z = g_z(Δr), Eq. (dgz) (paper: 0.04).
    contact_tol : float
        Relative gap counted as a contact for hard spheres (and in g_z(0)).
    dr_max : float
        Largest Δr of the g_z curve (the box must exceed 2 (1 + dr_max) σ_max).
    n_directions : int
        Quadrature directions for Eq. (vor1) (accuracy/time table in docs/analysis.md).
    min_contacts : int
        Rattler rule (fewer contacts with non-rattlers → rattler).
    force_tol : float
        Force threshold of the contact table (force unit of the file).
    h_z : float
        Constant of Eq. (g) used for the compactivity estimate.
    seed : int or None
        Seed of the direction set.
    progress : bool
        Progress lines on stderr for long analyses.
    details : bool
        Also return the arrays behind the row (for reports).
    threads : int or None
        Threads of the parallel stages (numba kernels, freud); None: every core of the
        process's affinity.  The results are the same bits for any number.

    Returns
    -------
    row : dict
        Keys :data:`ROW_KEYS` plus ``timings`` (seconds per stage).  ``Z`` is
        the mechanical coordination (forces if the packing has a contact
        table, else contact tolerance; rattlers excluded); ``Z_gz0`` = g_z(0)
        over all particles; ``z`` = g_z(dr); ``ws_mean`` = ⟨w^s⟩ of Eq. (vor2);
        ``ws_theory`` = 2√3/z (Eq. (hamil)); ``vvor_mean`` mean exact Voronoi
        volume (length³); ``k_gamma`` Aste's k (nan for polydisperse packings,
        std(R)/mean(R) > 1e-3, where the law's v_min does not hold); ``X_estimate`` compactivity
        (units of V_g) from (Z, φ); ``mu``/``protocol`` copied from ``info``.
    details : dict, only if ``details=True``
        ``gz`` (:class:`GZ`), ``coordination``, ``voronoi``, ``quadrature`` objects.

    Raises
    ------
    ValueError
        Before any work: a bad parameter, N < 2, coincident centres, spheres overlapping
        deeper than :data:`hardpack.neighbors.MAX_INPUT_OVERLAP` of the smaller diameter, or a
        non-finite contact force (the message names the contact).
    """
    from .voronoi import Voronoi, VoronoiQuadrature, kgamma_fit  # numba, freud: only when used

    name = str(packing) if not hasattr(packing, "positions") else packing.info.get("source", "")
    p = as_packing(packing)
    for key, val in (("dr", dr), ("contact_tol", contact_tol)):
        check_positive(key, val, allow_zero=True)
    check_positive("dr_max", dr_max)
    if dr > dr_max:
        raise ValueError(f"dr: {dr} exceeds dr_max={dr_max}; raise dr_max")
    if p.n < 2:
        raise ValueError(f"packing: N={p.n}; analysis needs at least 2 particles")
    # every parameter is validated here, before any work
    coord = Coordination(dr=dr, contact_tol=contact_tol, min_contacts=min_contacts, force_tol=force_tol)
    quad = VoronoiQuadrature(n_directions=n_directions, seed=seed, progress=progress)
    theory._check_h(h_z)
    check_distinct(p)
    from hardpack.neighbors import check_overlaps

    check_overlaps(p.positions, p.radii, p.box, what=name or "packing")  # docs/file-format.md: tolerance
    if p.contacts is not None:
        try:
            force_contacts(p, force_tol)  # a NaN force is an error here, not a dropped contact
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}" if name else str(exc)) from None
    prog = Progress(f"analyze {Path(name).name or 'packing'}", enabled=progress)
    timings = {}

    t = time.perf_counter()
    from .gz import scan_pairs

    reach = max(dr_max, dr, contact_tol) + contact_tol
    gz = GZ(dr_max=dr_max, contact_tol=contact_tol)
    grid = np.linspace(0.0, gz.dr_max, gz.n_points)  # GZ's own grid, the same call
    try:
        # one parallel pass: gaps counted into the grid, only the near pairs kept (docs/analysis.md)
        scan = scan_pairs(p.positions, p.radii, p.box, reach, max(dr, contact_tol), grid + contact_tol, grid - 1.0)
    except ValueError as exc:
        raise ValueError(
            f"dr_max: {exc} (g_z up to dr_max={dr_max} needs a box wider than "
            f"2(1 + dr_max) contact distances; pass a smaller dr_max)"
        ) from None
    gz.compute(p, counts=(scan.hi, scan.lo))
    timings["gz"] = time.perf_counter() - t
    prog.say("g_z done")

    t = time.perf_counter()
    coord.compute(p, pairs=(scan.i, scan.j, scan.gap))
    timings["rattlers"] = time.perf_counter() - t
    prog.say("coordination done")
    notes = []
    if coord.n_rattlers == p.n:
        notes.append(_no_contacts_message(name, coord, scan.n_pairs, scan.min_gap, contact_tol, min_contacts))
        warnings.warn(notes[-1], NoContactsWarning, stacklevel=3)  # past the @threaded wrapper

    t = time.perf_counter()
    prog.say("Voronoi cells (freud) ...")
    vor = Voronoi(progress=progress).compute(p)
    timings["voronoi"] = time.perf_counter() - t
    prog.say("Voronoi cells done")

    t = time.perf_counter()
    quad.compute(p, voronoi=vor)
    timings["ws"] = time.perf_counter() - t
    prog.say("Eq. (vor1) quadrature done")

    vred = vor.reduced_volumes
    poly = float(p.radii.std() / p.radii.mean())
    # Aste's k-Gamma law with the dodecahedron minimum v_min holds for equal spheres only: with
    # unequal radii centre-Voronoi cells go below v_min (measured: 0.85 V_g at 10 % spread)
    kg = kgamma_fit(vred) if poly <= POLY_TOL else {"k": float("nan")}
    Z = coord.Z
    phi = p.packing_fraction
    z = coord.z
    row = {
        "file": name,
        "N": p.n,
        "phi": phi,
        "polydispersity": poly,
        "Z": Z,
        "Z_source": coord.Z_source,
        "Z_gz0": coord.Z_gz0,
        "Z_minus_Z_gz0": coord.Z_minus_Z_gz0,
        "Z_hard": coord.Z_hard,
        "Z_forces": coord.Z_forces,
        "z": z,
        "n_rattlers": coord.n_rattlers,
        "ws_mean": quad.ws_mean,
        "ws_theory": theory.TWO_SQRT3 / z if z > 0 else float("inf"),
        "vvor_mean": float(vor.volumes.mean()),
        "vvor_reduced_mean": float(vred.mean()),
        "vquad_rel_err": float(np.mean(np.abs(quad.volumes / vor.volumes - 1.0))),
        "k_gamma": kg["k"],
        "mu": _scalar(p.info.get("mu", p.contacts_attrs.get("mu"))),
        "protocol": p.info.get("protocol"),
        "X_estimate": (theory.estimate_compactivity(Z, phi, h_z) if math.isfinite(Z) else float("nan")),
        "phi_theory_z": theory.phi_of_z(z) if z > 0 else float("nan"),
        "dr": float(dr),
        "contact_tol": float(contact_tol),
        "h_z": float(h_z),
        "timings": timings,
        "warnings": notes,
    }
    if details:
        return row, {"gz": gz, "coordination": coord, "voronoi": vor, "quadrature": quad, "packing": p}
    return row


def _no_contacts_message(name, coord, n_pairs, smallest, contact_tol, min_contacts) -> str:
    """Why every sphere of a packing came out a rattler, and what to change."""
    where = f"{Path(name).name}: " if name else ""
    if coord.Z_source == "forces":
        return (
            f"{where}every sphere is a rattler: no sphere has {min_contacts} force-carrying contacts in the "
            "file's contact table, so Z is undefined; is the packing relaxed under a load?"
        )
    if n_pairs == 0:
        return (
            f"{where}every sphere is a rattler and no two spheres are within the g_z range: no contact "
            f"at the contact tolerance {contact_tol:g}, so Z is undefined"
        )
    tip = (
        f"if the stored radii are smaller than the contact radii (as in some other codes' files), rescale them, "
        f"or count such gaps as contacts with --contact-tol {_round_up(smallest * 1.01)}"
        if smallest > contact_tol
        else "lower --min-contacts or check the contact tolerance"
    )
    return (
        f"{where}every sphere is a rattler: no sphere has {min_contacts} contacts at the contact tolerance "
        f"(relative gap <= {contact_tol:g}), so Z is undefined. The smallest relative gap between two spheres is "
        f"{smallest:.3g}; {tip}"
    )


def _round_up(x: float) -> str:
    """``x`` rounded up to two significant digits, as text (a tolerance to suggest)."""
    e = math.floor(math.log10(x)) - 1
    return f"{math.ceil(x / 10.0**e) * 10.0**e:.2g}"


def json_safe(obj):
    """A copy of a row (or any nested dict/list) valid as strict JSON: nan → None, ±inf → "inf"/"-inf"."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj


def _scalar(v):
    if v is None:
        return None
    if isinstance(v, np.generic):
        return v.item()
    return v


def format_table(
    rows,
    keys=(
        "file",
        "N",
        "phi",
        "Z",
        "Z_gz0",
        "z",
        "n_rattlers",
        "ws_mean",
        "ws_theory",
        "vvor_mean",
        "k_gamma",
        "mu",
        "protocol",
        "X_estimate",
    ),
) -> str:
    """A fixed-width text table of :func:`analyze` rows (one line per packing)."""

    def fmt(v):
        if v is None:
            return "-"
        if isinstance(v, float):
            return f"{v:.5g}"
        return str(v)

    cells = [[fmt(r.get(k)) if k != "file" else (Path(str(r.get(k))).name or "-") for k in keys] for r in rows]
    widths = [max(len(k), *(len(c[n]) for c in cells)) for n, k in enumerate(keys)]
    head = "  ".join(k.ljust(w) for k, w in zip(keys, widths))
    lines = [head, "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(cell, widths)) for cell in cells]
    return "\n".join(lines)
