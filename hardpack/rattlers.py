"""Iterative rattler removal on a contact graph.

A rattler is a particle that cannot carry load: it has fewer than ``k``
contacts with non-rattlers.  Removing one can turn a neighbour into a rattler,
so removal is repeated until no particle changes (the usual rule for
frictionless jammed packings is ``k = 4``, i.e. d + 1 in three dimensions).
"""

from __future__ import annotations

import numpy as np


def find_rattlers(n: int, i: np.ndarray, j: np.ndarray, min_contacts: int = 4) -> np.ndarray:
    """Mark rattlers, removing them iteratively.

    Parameters
    ----------
    n : int
        Number of particles.
    i, j : ndarray of int, shape (M,)
        Contact pairs (each contact listed once).
    min_contacts : int
        A particle with fewer than this many contacts with non-rattlers is a
        rattler.

    Returns
    -------
    ndarray of bool, shape (n,)
        True for rattlers.
    """
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    rattler = np.zeros(n, dtype=bool)
    while True:
        live = ~(rattler[i] | rattler[j])
        counts = np.bincount(i[live], minlength=n) + np.bincount(j[live], minlength=n)
        new = (counts < min_contacts) & ~rattler
        if not new.any():
            return rattler
        rattler |= new


def coordination(n: int, i: np.ndarray, j: np.ndarray, rattler: np.ndarray | None = None):
    """Mean contacts per non-rattler and the per-particle counts.

    Parameters
    ----------
    n : int
    i, j : ndarray of int, shape (M,)
    rattler : ndarray of bool, shape (n,), optional
        Contacts touching a rattler are dropped and rattlers are excluded from
        the mean.  Without it, all particles count.

    Returns
    -------
    mean : float
        Σ_i z_i / N_nonrattler (nan if every particle is a rattler).
    counts : ndarray of int64, shape (n,)
    """
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    if rattler is None:
        rattler = np.zeros(n, dtype=bool)
    live = ~(rattler[i] | rattler[j])
    counts = np.bincount(i[live], minlength=n) + np.bincount(j[live], minlength=n)
    m = int((~rattler).sum())
    return (float(counts[~rattler].sum()) / m if m else float("nan")), counts
