"""Event times and the collision rule for growing hard spheres (numba kernels).

All kernels take scalars only.  Units: lengths in the generator's internal
unit (about one mean diameter), time in units where m = kT = 1.

Growing spheres (Lubachevsky & Stillinger 1990; Skoge, Donev, Stillinger &
Torquato, Phys. Rev. E 74, 041127 (2006)): the contact distance of a pair is
``S(t) = S + g t`` with ``g = (a_i + a_j)/2 · dσ/dt``.  A collision is the
first ``τ > 0`` with ``|dr + dv τ| = S + g τ``, the smaller root of

    A τ² + 2 B τ + C = 0,   A = dv² − g²,  B = dr·dv − S g,  C = dr² − S².

It is computed as ``τ = C / (−B + sqrt(B² − A C))``, which has no
cancellation for the approaching root.
"""

from __future__ import annotations

import math

from numba import njit

from ._numba import JIT

INF = math.inf


@njit(**JIT)
def pair_time(dx, dy, dz, dvx, dvy, dvz, S, g):
    """Time until two growing spheres touch, ``inf`` if never.

    Parameters
    ----------
    dx, dy, dz : float
        Separation r_j − r_i at the current time (length).
    dvx, dvy, dvz : float
        Relative velocity v_j − v_i (length/time).
    S : float
        Contact distance R_i + R_j now (length).
    g : float
        Its growth rate dS/dt (length/time), ≥ 0.

    Returns
    -------
    float
        τ ≥ 0.  A pair that already overlaps by round-off gets ``0`` if it
        approaches, and otherwise the instant it stops separating (``−B/A``),
        so round-off overlaps are pushed apart instead of growing.
    """
    C = dx * dx + dy * dy + dz * dz - S * S
    B = dx * dvx + dy * dvy + dz * dvz - S * g
    A = dvx * dvx + dvy * dvy + dvz * dvz - g * g
    if C <= 0.0:
        if B < 0.0:
            return 0.0
        if A < 0.0:
            return -B / A
        return INF
    if B >= 0.0 and A >= 0.0:
        return INF
    disc = B * B - A * C
    if disc < 0.0:
        return INF
    return C / (-B + math.sqrt(disc))


@njit(**JIT)
def escape_time(dx, dy, dz, vx, vy, vz, D, g):
    """Time until a growing sphere touches the wall of its neighbour shell.

    The shell is a fixed sphere; ``d = r_i − c_i`` is the offset from its
    centre and ``D = R_shell − R_i`` the room left now, shrinking at ``g``
    (the sphere's radius growth rate).  Solves ``|d + v τ| = D − g τ``
    (root ``τ = −C / (B + sqrt(B² − A C))`` with ``A = v² − g²``,
    ``B = d·v + D g``, ``C = d² − D² < 0``).  Returns 0 if the sphere is
    already at the wall.
    """
    if D <= 0.0:
        return 0.0
    C = dx * dx + dy * dy + dz * dz - D * D
    if C >= 0.0:
        return 0.0
    B = dx * vx + dy * vy + dz * vz + D * g
    A = vx * vx + vy * vy + vz * vz - g * g
    disc = B * B - A * C
    if disc < 0.0:
        disc = 0.0
    den = B + math.sqrt(disc)
    if den <= 0.0:
        if g > 0.0:
            return D / g
        return INF
    return -C / den
