"""Mechanical Z and geometrical z, and rattlers (Section V of the paper).

- Mechanical coordination Z: contacts that carry force, per non-rattler.
  For a relaxed packing (a ``contacts`` table from :mod:`relax`) these are
  the listed contacts with |F_n| > ``force_tol``; for a hard-sphere packing
  they are the pairs with relative gap h_ij ≤ ``contact_tol``.  Rattlers
  (particles with fewer than ``min_contacts`` contacts with non-rattlers) are
  removed iteratively and excluded from the mean.
- Z_gz0 = g_z(0) of Eq. (dgz): every pair with h_ij ≤ contact_tol (overlaps
  included), averaged over *all* particles, rattlers included.  On relaxed
  packings Z − Z_gz0 shows how many geometric contacts carry no force or
  belong to rattlers.
- Geometrical coordination z = g_z(Δr) with Δr = 0.04 by default (Section V.A),
  bounded by Z ≤ z (Eq. (coord_low)) and z ≤ 2d = 6 (Eq. (coord1)) in the theory.

Rattler tolerance default: ``contact_tol = 1e-6`` in units of the pair
contact distance.  Its effect is measured in ``docs/analysis.md``.
"""

from __future__ import annotations

import math

import numpy as np

from ._checks import check_positive, need
from .gz import _pair_gaps, gz_from_gaps


def _check_tol(contact_tol):
    tol = float(contact_tol)
    if not math.isfinite(tol) or tol <= -1.0:
        raise ValueError(f"contact_tol: must be finite and > -1 (a relative gap), got {contact_tol!r}")
    return tol


def hard_sphere_contacts(packing, contact_tol: float = 1e-6):
    """Pairs with relative gap h_ij = (r_ij − R_i − R_j)/(R_i + R_j) ≤ ``contact_tol``.

    A negative ``contact_tol`` keeps only pairs overlapping by more than |contact_tol|.

    Returns
    -------
    i, j : ndarray of int64 (M,), i < j
    gap : ndarray (M,)
    """
    tol = _check_tol(contact_tol)
    i, j, gap = _pair_gaps(packing, tol)
    return i, j, gap


def force_contacts(packing, force_tol: float = 0.0):
    """Force-carrying contacts of a relaxed packing's ``contacts`` table.

    Parameters
    ----------
    packing : hardpack.Packing
        With ``contacts`` holding ``i``, ``j`` and, optionally, ``fn`` (M, 3)
        normal forces (any force unit).  Without ``fn`` every listed contact
        counts (the relax stage lists only force-carrying contacts).
    force_tol : float
        Contacts with |F_n| ≤ force_tol are dropped (same unit as ``fn``).

    Returns
    -------
    i, j : ndarray of int64 (M',)
    fmag : ndarray (M',) |F_n| (ones if ``fn`` is absent)

    Raises
    ------
    ValueError
        If a force is NaN or infinite (naming the first such contact), or a contact is i == j.
    """
    if packing.contacts is None:
        raise ValueError(
            "contacts: this packing has no contact table; relax it first (coordinon relax) or use hard_sphere_contacts"
        )
    c = packing.contacts
    i, j = c["i"], c["j"]
    if "fn" in c:
        fn = np.asarray(c["fn"], dtype=np.float64)
        if fn.ndim != 2 or fn.shape[1] != 3:
            raise ValueError(f"contacts['fn']: expected shape (M, 3), got {fn.shape}")
        fmag = np.linalg.norm(fn, axis=1)
        bad = np.flatnonzero(~np.isfinite(fmag))
        if bad.size:
            k = int(bad[0])
            raise ValueError(
                f"contacts['fn']: contact {k} (particles {int(i[k])} and {int(j[k])}) has a "
                f"non-finite normal force {fn[k].tolist()} ({bad.size} such contact(s)); the "
                "relaxation blew up or the file is damaged: relax the packing again"
            )
    else:
        fmag = np.ones(i.shape[0])
    keep = fmag > check_positive("force_tol", force_tol, allow_zero=True)
    if np.any(i == j):
        raise ValueError("contacts: a contact of a particle with itself (i == j) is listed")
    return i[keep], j[keep], fmag[keep]


def _rattlers_and_mean(n, i, j, min_contacts, given=None):
    from hardpack import coordination, find_rattlers

    ratt = np.asarray(given, dtype=bool) if given is not None else find_rattlers(n, i, j, min_contacts)
    mean, counts = coordination(n, i, j, ratt)
    return mean, counts, ratt


class Coordination:
    """Z (mechanical), Z_gz0 = g_z(0), z = g_z(Δr) and rattlers of one packing.

    Parameters
    ----------
    dr : float
        Δr of the geometrical coordination z = g_z(Δr) (paper: 0.04).
    contact_tol : float
        Relative gap counted as contact for hard spheres and in g_z(0)
        (> −1; negative values require an overlap).
    min_contacts : int
        Rattler rule: fewer contacts with non-rattlers than this → rattler
        (4 = d + 1, the usual rule for frictionless spheres).
    force_tol : float
        Contacts with |F_n| ≤ force_tol carry no force (force unit of the file).
    use_stored_rattlers : bool
        For relaxed packings, take ``particle_data['rattler']`` when present
        instead of recomputing rattlers from the force network.

    Attributes (after :meth:`compute`)
    ----------------------------------
    Z : float
        Mechanical coordination per non-rattler: from forces when the packing
        has a contact table, else from the contact tolerance.
    Z_source : str
        ``"forces"`` or ``"contact_tol"``.
    Z_hard : float
        Z from the contact tolerance, rattlers removed (always computed).
    Z_forces : float or None
        Z from the force network (None without contact table).
    Z_gz0 : float
        g_z(0), all particles.
    z : float
        g_z(dr).
    rattler : ndarray of bool (N,)
    n_rattlers : int
    counts : ndarray of int64 (N,)
        Mechanical contacts per particle (0 for rattlers).
    """

    def __init__(
        self,
        dr: float = 0.04,
        contact_tol: float = 1e-6,
        min_contacts: int = 4,
        force_tol: float = 0.0,
        use_stored_rattlers: bool = True,
    ):
        self.dr = check_positive("dr", dr, allow_zero=True)
        self.contact_tol = _check_tol(contact_tol)
        if int(min_contacts) != min_contacts or min_contacts < 0:
            raise ValueError(f"min_contacts: expected an integer >= 0, got {min_contacts!r}")
        self.min_contacts = int(min_contacts)
        self.force_tol = check_positive("force_tol", force_tol, allow_zero=True)
        self.use_stored_rattlers = bool(use_stored_rattlers)
        self._Z = None

    def __repr__(self) -> str:
        return (
            f"Coordination(dr={self.dr!r}, contact_tol={self.contact_tol!r}, min_contacts={self.min_contacts}, "
            f"force_tol={self.force_tol!r}, use_stored_rattlers={self.use_stored_rattlers})"
        )

    def compute(self, packing, pairs=None) -> Coordination:
        """Measure one packing.

        Parameters
        ----------
        packing : hardpack.Packing
        pairs : tuple (i, j, gap), optional
            All pairs with relative gap ≤ max(dr, contact_tol) from
            :func:`hardpack.near_pairs` (to share one neighbour search).
        """
        n = packing.n
        if pairs is None:
            pairs = _pair_gaps(packing, max(self.dr, self.contact_tol))
        elif len(pairs) != 3:
            raise ValueError("pairs: expected a tuple (i, j, gap) from hardpack.near_pairs")
        i, j, gap = pairs
        order = np.argsort(gap, kind="stable")
        sg = gap[order]
        self._Z_gz0 = float(gz_from_gaps(sg, n, 0.0, self.contact_tol))
        self._z = float(gz_from_gaps(sg, n, self.dr, self.contact_tol))
        touch = gap <= self.contact_tol
        zh, counts_h, ratt_h = _rattlers_and_mean(n, i[touch], j[touch], self.min_contacts)
        self._Z_hard = zh
        if packing.contacts is not None:
            fi, fj, _ = force_contacts(packing, self.force_tol)
            stored = packing.particle_data.get("rattler") if self.use_stored_rattlers else None
            if stored is not None and np.asarray(stored).shape != (n,):
                raise ValueError(f"particle_data['rattler']: expected shape ({n},), got {np.asarray(stored).shape}")
            zf, counts, ratt = _rattlers_and_mean(n, fi, fj, self.min_contacts, stored)
            self._Z_forces = zf
            self._Z, self._source = zf, "forces"
        else:
            self._Z_forces = None
            counts, ratt = counts_h, ratt_h
            self._Z, self._source = zh, "contact_tol"
        self._counts = counts
        self._rattler = ratt
        return self

    Z = property(lambda self: need(self, "_Z"))
    Z_source = property(lambda self: (need(self, "_Z"), self._source)[1])
    Z_hard = property(lambda self: (need(self, "_Z"), self._Z_hard)[1])
    Z_forces = property(lambda self: (need(self, "_Z"), self._Z_forces)[1])
    Z_gz0 = property(lambda self: (need(self, "_Z"), self._Z_gz0)[1])
    z = property(lambda self: (need(self, "_Z"), self._z)[1])
    rattler = property(lambda self: (need(self, "_Z"), self._rattler)[1])
    counts = property(lambda self: (need(self, "_Z"), self._counts)[1])

    @property
    def n_rattlers(self) -> int:
        return int(self.rattler.sum())

    @property
    def Z_minus_Z_gz0(self) -> float:
        """Z − g_z(0): the difference the brief asks to report."""
        return self.Z - self.Z_gz0
