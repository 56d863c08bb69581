"""Force-network measures: mechanical coordination with the rattler rule, stress and pressure.

Rattler rule (documented in docs/relax.md): a grain is a rattler if it has
fewer than ``k`` force-carrying contacts (overlap > 0) with non-rattlers;
removal is iterated until nothing changes (:func:`hardpack.find_rattlers`).
The default ``k`` is 4 = d + 1 for μ = 0 (a frictionless grain needs d + 1
contacts to be stable) and 2 for μ > 0 (a frictional grain can be held by
fewer); scenes set ``output.rattler_min_contacts`` to choose.  The mechanical
coordination number is Z = Σ_i z_i / N_nr over non-rattlers, counting only
contacts between non-rattlers (the paper's Z, Sec. V).
"""

from __future__ import annotations

import numpy as np

from hardpack.rattlers import coordination, find_rattlers


def mechanical_coordination(n: int, i: np.ndarray, j: np.ndarray, min_contacts: int):
    """Z of the force network with iterative rattler removal.

    Parameters
    ----------
    n : int
    i, j : ndarray of int64, shape (M,)
        Force-carrying contacts (each once).
    min_contacts : int
        Rattler threshold k.

    Returns
    -------
    Z : float
        Mean force-carrying contacts per non-rattler (nan if all are rattlers).
    rattler : ndarray of bool, shape (n,)
    z_mech : ndarray of int64, shape (n,)
        Force-carrying contacts per grain, all contacts counted (rattlers included).
    """
    rattler = find_rattlers(n, i, j, min_contacts=min_contacts)
    Z, _ = coordination(n, i, j, rattler)
    z_all = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    return Z, rattler, z_all.astype(np.int64)


def stress_tensor(rij: np.ndarray, fn: np.ndarray, ft: np.ndarray, volume: float) -> np.ndarray:
    """Contact (Love–Weber) stress σ_ab = (1/V) Σ_c r_a F_b, compression positive.

    Parameters
    ----------
    rij : ndarray (M, 3)
        Branch vectors from i to j, m.
    fn, ft : ndarray (M, 3)
        Normal and tangential force on j from i, N.
    volume : float
        Box volume, m³.

    Returns
    -------
    ndarray (3, 3)
        Stress, Pa.  The pressure is tr(σ)/3.
    """
    F = fn + ft
    return np.einsum("ca,cb->ab", rij, F) / volume
