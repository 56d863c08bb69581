"""compare: analysis of packings and the theory of random packings (Song, Wang, Makse).

Public API (imported on first use, so that ``coordinon`` starts without numba/freud)
----------------------------------------------------------------------------------
analyze, format_table, ROW_KEYS
    One table row per packing (:mod:`compare.analyze`).
GZ
    g_z(Δr) of Eq. (dgz) (:mod:`compare.gz`).
Coordination
    Mechanical Z, g_z(0), geometrical z and rattlers (:mod:`compare.coordination`).
Voronoi, VoronoiQuadrature, kgamma_fit
    Exact cells (freud + float64) and Eq. (vor1)/(vor2) by quadrature (:mod:`compare.voronoi`).
theory
    Closed forms, Eq. (partition), iso-X lines, compactivity estimate (:mod:`compare.theory`).
write_report, render
    HTML report and pyvista snapshots.
"""

import importlib

# The function shadows the submodule name on purpose (``from compare import analyze`` is the
# function; the module stays reachable as ``importlib.import_module("compare.analyze")``).
# compare.analyze imports only numpy at load time, so this keeps ``coordinon`` start-up light.
from .analyze import ROW_KEYS, analyze, format_table

_LAZY = {
    "GZ": ("gz", "GZ"),
    "Coordination": ("coordination", "Coordination"),
    "Voronoi": ("voronoi", "Voronoi"),
    "VoronoiQuadrature": ("voronoi", "VoronoiQuadrature"),
    "kgamma_fit": ("voronoi", "kgamma_fit"),
    "write_report": ("report", "write_report"),
    "render": ("render", "render"),
}

__all__ = sorted(_LAZY) + ["theory", "analyze", "format_table", "ROW_KEYS"]


def __getattr__(name):
    if name == "theory":
        return importlib.import_module(".theory", __name__)
    if name in _LAZY:
        module, attr = _LAZY[name]
        return getattr(importlib.import_module(f".{module}", __name__), attr)
    raise AttributeError(f"module 'compare' has no attribute {name!r}")
