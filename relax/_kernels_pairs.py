"""The relaxer's pair-contact force loop, compiled once per effect set.

:func:`make_pair_forces` returns an ``@njit`` function specialised, like the
step kernel of :mod:`relax._kernels_step`, by compile-time constants: friction
(Mindlin spring + Coulomb cap), rolling resistance, the normal damping law, and
whether the contact data of this step are recorded.  The loop's source is the
template ``relax/_tpl_pairs.py``; :mod:`relax._kernels_codegen` writes one module
per flag combination from it, so numba caches each specialisation across
processes (closures, the former way, were recompiled by every process).  The
step kernel calls the non-recording version on every step and the recording one
only on the last step of a chunk, so the hot loop holds no record branch.

Indexing.  The per-grain and per-contact vectors arrive flattened
(``x.reshape(-1)``: grain i's components at ``3i, 3i+1, 3i+2``) and are
indexed with unsigned integers.  Numba wraps negative signed indices, which
keeps every array's length live in a register and adds a select per access;
with a dozen arrays in the loop that spilled the integer registers.  Flat
arrays and ``np.uint64`` indices removed the spills: the frictional step went
+28 % at N = 10⁴ and +33 % at N = 10³ (docs/relax.md, "Speed").  Mixing
``np.uint64`` with Python ints promotes to float in numba, hence the unsigned
constants ``ONE``, ``TWO``, ``THREE``.

Units are the relaxer's reduced units (:mod:`relax.units`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from hardpack._numba import JIT, JIT_FAST

ONE = np.uint64(1)
TWO = np.uint64(2)
THREE = np.uint64(3)


class CrossPairs(NamedTuple):
    """Blocks and cross pairs of the multi-threaded pair loop (``relax/_tpl_ppairs.py``), rebuilt with the list."""

    blk: np.ndarray  #: (nblk+1,) int64, block b holds grains blk[b]:blk[b+1] (fractions ``split`` of N)
    cstart: np.ndarray  #: (nblk+1,) int64, the cross pairs of block b's rows are slots cstart[b]:cstart[b+1]
    ck: np.ndarray  #: (C,) int64, list entry of each cross slot (increasing)
    crow: np.ndarray  #: (C,) int64, row grain i of each cross slot
    inc_start: np.ndarray  #: (N+1,) int64, CSR of the cross slots into each grain j ...
    inc_c: np.ndarray  #: (C,) int64, ... the slots, increasing
    csplit: np.ndarray  #: (nblk+1,) int64, cross_pass's share b: slots csplit[b]:csplit[b+1] (≈ C/nblk, whole rows)


class PairScratch(NamedTuple):
    """Scratch of the multi-threaded pair loop: results of the cross pairs and of the blocks."""

    on: np.ndarray  #: (C,) bool, cross slot in contact
    force: np.ndarray  #: (3C,) force on i
    ftorque: np.ndarray  #: (3C,) n × F_t (friction), else (0,)
    rtorque: np.ndarray  #: (3C,) rolling torque on j (rolling), else (0,)
    scalars: np.ndarray  #: (4C,) k_c, F_n, r, √(1/m_i) √(1/m_j)
    pfn: np.ndarray  #: (M,) F_n of the contacts of blocks ≥ 1, in order, for the virial chain
    pr: np.ndarray  #: (M,) their centre distances
    bres: np.ndarray  #: (nblk, 4) per block: virial, Σ F_n, max δ/σ, max ω²
    bint: np.ndarray  #: (nblk, 2) int64 per block: contacts, (F_n, r) pairs stored
    bov: np.ndarray  #: (nblk,) max δ/σ of each block's cross pairs


@njit(**JIT)
def cross_structure(start, nbj, split):
    """Blocks and cross pairs of a half list for ``nblk`` threads (see ``relax/_tpl_ppairs.py``'s docstring).

    Parameters
    ----------
    start, nbj : ndarray
        The half list (CSR rows; neighbours j > i).
    split : (nblk+1,) float64
        Block boundaries as fractions of N, non-decreasing from 0 to 1 (b / nblk at first, then as
        the engine balanced them): block b holds grains floor(split[b] N) to floor(split[b+1] N) - 1,
        and the cross pass's share b about that fraction of the cross pairs.  Any split gives the
        same bits.

    Returns
    -------
    relax._kernels_pairs.CrossPairs
    """
    n = start.shape[0] - 1
    nblk = split.shape[0] - 1
    blk = np.empty(nblk + 1, np.int64)
    blk[0] = 0
    for b in range(1, nblk):
        blk[b] = min(n, max(blk[b - 1], int(split[b] * n)))
    blk[nblk] = n
    cstart = np.zeros(nblk + 1, np.int64)
    for b in range(nblk):
        hi = blk[b + 1]
        c = 0
        for k in range(start[blk[b]], start[hi]):
            if nbj[k] >= hi:
                c += 1
        cstart[b + 1] = cstart[b] + c
    nc = cstart[nblk]
    ck = np.empty(nc, np.int64)
    crow = np.empty(nc, np.int64)
    inc_start = np.zeros(n + 1, np.int64)
    for b in range(nblk):
        hi = blk[b + 1]
        c = cstart[b]
        for i in range(blk[b], hi):
            for k in range(start[i], start[i + 1]):
                j = nbj[k]
                if j >= hi:
                    ck[c] = k
                    crow[c] = i
                    inc_start[j + 1] += 1
                    c += 1
    for i in range(n):
        inc_start[i + 1] += inc_start[i]
    fill = inc_start[:n].copy()
    inc_c = np.empty(nc, np.int64)
    for c in range(nc):
        j = nbj[ck[c]]
        inc_c[fill[j]] = c
        fill[j] += 1
    return CrossPairs(blk, cstart, ck, crow, inc_start, inc_c, even_rows(crow, split))


@njit(**JIT)
def even_rows(crow, split):
    """Split the cross slots into shares of about the fractions ``split``, each ending at a row boundary.

    With a half list all cross pairs are rows of earlier blocks than their j (with 2 blocks: all
    in block 0), so splitting ``cross_pass`` by block left the last thread idle; evaluated in any
    split the pairs give the same bits (each is evaluated once, from its own inputs, a whole row
    at a time as in the serial loop).  Share b runs on the thread of block b, so it gets that
    block's fraction (the split the engine balanced to that thread's speed).

    Parameters
    ----------
    crow : (C,) int64
        Row grain of each cross slot (non-decreasing).
    split : (nparts+1,) float64
        Fractions from 0 to 1 (:func:`cross_structure`).

    Returns
    -------
    (nparts+1,) int64
        Slot boundaries, from 0 to C, non-decreasing; a boundary inside a row moves to the row's end.
    """
    nc = crow.shape[0]
    nparts = split.shape[0] - 1
    out = np.empty(nparts + 1, np.int64)
    out[0] = 0
    for b in range(1, nparts):
        c = min(nc, max(out[b - 1], int(split[b] * nc)))
        while c > 0 and c < nc and crow[c] == crow[c - 1]:
            c += 1
        out[b] = c
    out[nparts] = nc
    return out


@njit(inline="always", **JIT_FAST)
def coulomb_cap(ft0, ft1, ft2, h0, h1, h2, vt0, vt1, vt2, etat, kt, cap_t):
    """Coulomb cap of a Mindlin contact: if |F_t| > μF_n (``cap_t``), scale F_t to the cap and
    reset the spring ξ so that F_t = −k_t ξ − η_t v_t holds again (LAMMPS' convention).

    Returns ``(sliding, ft0, ft1, ft2, h0, h1, h2)``; a wall contact passes its two
    in-plane components and zeros for the third.
    """
    ftm2 = ft0 * ft0 + ft1 * ft1 + ft2 * ft2
    if ftm2 > cap_t * cap_t:
        sc = cap_t / math.sqrt(ftm2)
        ft0 *= sc
        ft1 *= sc
        ft2 *= sc
        ik = 1.0 / kt
        return (True, ft0, ft1, ft2, -(ft0 + etat * vt0) * ik, -(ft1 + etat * vt1) * ik, -(ft2 + etat * vt2) * ik)
    return False, ft0, ft1, ft2, h0, h1, h2


@njit(inline="always", **JIT_FAST)
def rolling_spring_cap(m0, m1, m2, r0, r1, r2, mcap):
    """Plastic limit of the rolling spring: if |M_r| > μ_r R* F_n (``mcap``), cut the torque
    (m0, m1, m2) = k_r θ_r and the rolling angle (r0, r1, r2) back to the cap together.

    Returns ``(full, m0, m1, m2, r0, r1, r2)``; a wall contact passes its two in-plane
    components and zeros for the third, as for :func:`coulomb_cap`.
    """
    mm2 = m0 * m0 + m1 * m1 + m2 * m2
    if mm2 > mcap * mcap:
        c = mcap / math.sqrt(mm2)
        return True, m0 * c, m1 * c, m2 * c, r0 * c, r1 * c, r2 * c
    return False, m0, m1, m2, r0, r1, r2


def make_pair_forces(fric: bool, roll: bool, dmode: int, rec: bool, rspr: int = 0):
    """Build (or fetch) the pair-force loop for one effect set.

    Parameters
    ----------
    fric, roll : bool
        Friction (Mindlin + Coulomb, tangential history in ``hist``) and
        rolling resistance.  Without either, rotations are not touched.
    rspr : int
        With ``roll``: 1 the elastic–plastic rolling spring (``hist`` of 6 columns per entry),
        2 the spring with its dashpot; 0 neither.
    dmode : int
        Normal damping law: 0 none, 1 viscous (η = c m*), 2 restitution / 3 tsuji
        (η = c √(m* k_n), Tsuji's form with ``c`` = α(e)·√(2/3)); ``c`` is ``cdamp``.
    rec : bool
        Write each contact's forces, overlap and sliding flag into the
        ``rec_*`` arrays.

    Returns
    -------
    callable
        ``pair_forces(motion, grains, nlist, law, records) -> (virial, sum_fn,
        n_contacts, max_overlap, max_omega2)`` with the named tuples of
        :mod:`relax._kernels_step`, their (·, 3) arrays flattened; ``f``, ``tq``
        and ``stiff`` are overwritten with the pair forces, torques and Gershgorin
        row sums (ω² bound per grain).  Returned: the virial Σ F_n r, Σ F_n, the
        number of contacts, the largest overlap δ/σ and max_i ω_i².  Documented in
        the template ``relax/_tpl_pairs.py``.
    """
    from ._kernels_codegen import kernel_module

    return kernel_module("pairs", fric=fric, roll=roll, rspr=rspr, dmode=dmode, rec=rec).pair_forces
