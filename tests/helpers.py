"""Shared helpers for the tests (not a test module): a crystal whose answers are known exactly."""

import math

import numpy as np

from hardpack import Packing

#: The four sites of the conventional FCC cell, in units of the cubic lattice constant.
FCC_BASIS = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])


def fcc_positions(n_cells: int, a: float = 1.0) -> np.ndarray:
    """Centres of an FCC crystal of ``n_cells``³ cubic cells of side ``a``, shape (4 n_cells³, 3).

    Cells in x-major order (z fastest), the four :data:`FCC_BASIS` sites within each cell; every
    centre lies in [0, n_cells·a).
    """
    g = np.array([[i, j, k] for i in range(n_cells) for j in range(n_cells) for k in range(n_cells)])
    return ((g[:, None, :] + FCC_BASIS[None]) * a).reshape(-1, 3)


def fcc(n_cells: int = 4, a: float = 1.0, radius: float | None = None, **kwargs) -> Packing:
    """The FCC crystal in its periodic cube of side ``n_cells·a``, as a :class:`hardpack.Packing`.

    The default radius a/(2√2) makes nearest neighbours touch: 12 contacts per sphere,
    φ = π/(3√2) ≈ 0.7405, every Voronoi cell a rhombic dodecahedron of volume a³/4.
    ``kwargs`` go to :class:`hardpack.Packing` (e.g. ``info``).
    """
    r = a / (2.0 * math.sqrt(2.0)) if radius is None else radius
    return Packing(fcc_positions(n_cells, a), r, n_cells * a, **kwargs)
