"""freud's Voronoi tessellation, run in a child process when another voro++ shadows freud's.

freud's ``_locality`` extension carries its own copy of voro++ as weak C++ template symbols,
resolved by the dynamic loader at first call.  A library loaded earlier with ``RTLD_GLOBAL``
that exports the same symbols takes their place: the PyPI ``lammps`` module loads
``liblammps.so`` that way, and its VORONOI package holds another voro++ (189 of freud's voro
symbols, measured on lammps 2024 and freud 3.4).  freud then runs LAMMPS's voro++ on its own
data structures and the process dies with a segmentation fault (reproduced: a LAMMPS
instance, then ``Voronoi().compute`` of an FCC crystal).  :func:`tessellate` detects the
shadowing (the symbols resolve in the process's global scope) and then computes the cells in
a fresh Python process (``sys.executable``, arrays through ``.npy`` files in a temporary
directory; not ``multiprocessing``, whose ``spawn`` re-runs the caller's main script), where
freud binds to its own copy; otherwise in this process.
"""

from __future__ import annotations

import ctypes

import numpy as np

#: voro++ symbols that freud 3.4 defines and liblammps also exports (a sample; any one found in
#: the global scope means freud's calls may bind to another copy).
_PROBE = (
    "_ZN4voro12voro_computeINS_14container_polyEE11corner_testINS_11voronoicellEEEbRT_dddddd",
    "_ZN4voro12voro_computeINS_14container_polyEE11edge_x_testINS_11voronoicellEEEbRT_dddddd",
)


def voro_shadowed() -> bool:
    """True if a library in the process's global symbol scope exports voro++ symbols."""
    try:
        scope = ctypes.CDLL(None)
    except (OSError, TypeError):  # no dlopen(NULL) here (Windows): nothing shadows freud through it
        return False
    return any(hasattr(scope, name) for name in _PROBE)


def _cells(box_lengths, pts):
    """freud's faces and volumes of ``pts`` in a periodic box centred on the origin (numpy arrays)."""
    import freud

    vor = freud.locality.Voronoi()
    vor.compute((freud.box.Box(*box_lengths), pts))
    nl = vor.nlist
    return (
        np.array(nl.query_point_indices, dtype=np.int64),
        np.array(nl.point_indices, dtype=np.int64),
        np.array(nl.vectors),
        np.array(nl.weights, dtype=np.float64),
        np.array(vor.volumes, dtype=np.float64),
    )


def tessellate(box_lengths, pts):
    """``(i, j, vectors, weights, volumes)`` of freud's Voronoi cells, safe against a shadowed voro++.

    Parameters
    ----------
    box_lengths : float64 (3,)
        Box lengths (freud's units).
    pts : (N, 3)
        Points in [−L/2, L/2).

    Returns
    -------
    i, j : int64 (M,)
        Face pairs (cell i, neighbour j), in freud's order.
    vectors : (M, 3)
        freud's vectors from i to the image of j (single precision as freud gives them).
    weights : float64 (M,)
        Face areas.
    volumes : float64 (N,)
        freud's cell volumes.
    """
    if not voro_shadowed():
        return _cells(box_lengths, pts)
    import os
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory(prefix="coordinon-voronoi-") as tmp:
        np.save(os.path.join(tmp, "box.npy"), np.asarray(box_lengths, dtype=np.float64))
        np.save(os.path.join(tmp, "pts.npy"), np.asarray(pts))
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        code = "import sys; from compare._freud_cells import _child; _child(sys.argv[1])"
        run = subprocess.run([sys.executable, "-c", code, tmp], env=env, capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(
                "Voronoi: another library in this process (e.g. LAMMPS's Python module) exports "
                "voro++ symbols that shadow freud's, and freud's tessellation in a separate process "
                f"failed (exit status {run.returncode}): {run.stderr.strip()[-2000:]}"
            )
        with np.load(os.path.join(tmp, "cells.npz")) as f:
            return tuple(f[k] for k in ("i", "j", "vectors", "weights", "volumes"))


def _child(tmp):
    """Entry point of the separate process of :func:`tessellate`: read, tessellate, write.

    The caller reads ``cells.npz`` only after this process exited with status 0.
    """
    import os

    box = np.load(os.path.join(tmp, "box.npy"))
    pts = np.load(os.path.join(tmp, "pts.npy"))
    i, j, vec, w, vol = _cells(box, pts)
    np.savez(os.path.join(tmp, "cells.npz"), i=i, j=j, vectors=vec, weights=w, volumes=vol)
