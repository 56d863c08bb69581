"""The LS kernel's particle table and the work arrays of one event window.

Particle table
--------------
``P`` is float64 (N, :data:`NCOL`), one row of 8 float64 (64 bytes, one cache
line) per particle, so that a prediction loads everything it needs about a
neighbour from one line.  Its columns, by name:

=============  ==========  ==========================================================
columns        name        meaning
=============  ==========  ==========================================================
0, 1, 2        ``COL_X``   x0: the position at window time 0 on the current course,
                           ``x(t) = x0 + v t`` (length)
3              ``COL_A``   relative diameter a_i: ``R_i(t) = a_i σ(t) / 2``
4, 5, 6        ``COL_V``   velocity (length/time)
7              ``COL_RS``  neighbour-shell radius (length); the cell helpers read the
                           same value from ``rs``
=============  ==========  ==========================================================

A vector quantity takes the columns ``COL_X + d`` (``COL_V + d``), d = 0, 1, 2.
The names are module constants, which numba compiles as literals: the code is
the same as with the bare numbers.

Work arrays
-----------
The kernel's other arrays travel in a few named tuples (numba compiles a field
access to a register read, so grouping costs nothing):

:class:`Particles`  ``P`` and the per-particle event state,
:class:`Lists`      the packed neighbour lists and their image code,
:class:`Cells`      the cell lists of shell centres,
:class:`Calendar`   the event calendar (:mod:`hardpack._ls_events`),
:class:`Scratch`    buffers of one shell escape,
:class:`Gather`     buffers of one prediction.

:func:`allocate` makes them, :func:`start_window` fills them at a window's
start and :func:`finish_window` writes positions and velocities back.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from ._ls_cells import build_lists, cell_index, cell_insert, image_code, image_scan
from ._ls_events import calendar_build, calendar_layout, lane_masks
from ._numba import JIT
from .geometry import wrap_coord

# ---- particle-table columns (the first of three for a vector)
COL_X = 0
COL_A = 3
COL_V = 4
COL_RS = 7
NCOL = 8

# ---- event record ev[i] = (entry, partner count): entry ≥ 0 is a collision with the packed
# neighbour entry j << sb | image code, predicted when j's course counter was the count
EV_PREDICT = -2
EV_ESCAPE = -1

#: ``P`` (N, NCOL) the particle table; ``c`` (N, 3) shell centres and ``rs`` (N,) shell radii;
#: ``cnt`` (N,) int32 course changes per particle (compared for equality only: a collision, or
#: a wrap into the box, which changes the image codes towards it); ``ev`` (N, 2) int32 the
#: pending event of each particle (see ``EV_*``).
Particles = namedtuple("Particles", ["P", "c", "rs", "cnt", "ev"])
#: ``nb`` (N, cap) int32 packed entries ``j << sb | code`` and ``nb_n`` (N,) their counts;
#: ``sb`` the shift and ``cmask`` the mask of the image code; ``ncode`` codes in all, for
#: images |s_d| ≤ ``mimg``; ``offs`` (ncode, 3) the image offsets s∘L by code.
Lists = namedtuple("Lists", ["nb", "nb_n", "sb", "cmask", "ncode", "mimg", "offs"])
#: Doubly linked cell lists of shell centres (:mod:`hardpack._ls_cells`).
Cells = namedtuple("Cells", ["head", "nxt", "prv", "cell_of"])
#: Tournament tree ``tkey``/``tid``, lane masks ``lm`` and leaf offset ``base``.
Calendar = namedtuple("Calendar", ["tkey", "tid", "lm", "base"])
#: One shell escape: the old and new entries of the particle's list (``old_e``, ``new_e``,
#: ``new_kept``), the per-particle ``mark`` of the cell mode, and the unpacked (j, s) of
#: the image scan (``tmp_j``, ``tmp_s``).
Scratch = namedtuple("Scratch", ["old_e", "new_e", "new_kept", "mark", "tmp_j", "tmp_s"])
#: One prediction: relative positions ``dx dy dz`` and velocities ``dvx dvy dvz`` of the
#: neighbours, half the diameter sums ``hs``, the pair times ``tau`` and the ``C`` terms.
Gather = namedtuple("Gather", ["dx", "dy", "dz", "dvx", "dvy", "dvz", "hs", "tau", "C"])


@njit(**JIT)
def wrap_row(i, x, box):
    """Wrap row i of ``x`` (N, 3) into [0, L) (LS's wrap, :func:`hardpack.geometry.wrap_coord`)."""
    for d in range(3):
        x[i, d] = wrap_coord(x[i, d], box[d])


@njit(**dict(JIT, inline="always"))
def allocate(n, box, cap, use_cells, nc, nimg):
    """The work arrays of a window of ``n`` particles (uninitialised where a window sets them).

    ``cap`` is the neighbour-list capacity per particle; ``use_cells``, ``nc``
    and ``nimg`` as in :class:`hardpack._ls_kernel.Search`.  Returns
    ``(Particles, Lists, Cells, Calendar, Scratch, Gather)``.
    """
    pt = Particles(
        np.empty((n, NCOL)), np.empty((n, 3)), np.empty(n), np.zeros(n, np.int32), np.empty((n, 2), np.int32)
    )
    # packed neighbour entries j << sb | image code: the fewest bits that hold every code
    mimg = 1 if use_cells else max(1, max(nimg[0], max(nimg[1], nimg[2])))
    bimg = 2 * mimg + 1
    ncode = bimg * bimg * bimg
    sb = 1
    while (1 << sb) < ncode:
        sb += 1
    offs = np.empty((ncode, 3))
    for sx in range(-mimg, mimg + 1):
        for sy in range(-mimg, mimg + 1):
            for sz in range(-mimg, mimg + 1):
                code = image_code(sx, sy, sz, mimg)
                offs[code, 0] = sx * box[0]
                offs[code, 1] = sy * box[1]
                offs[code, 2] = sz * box[2]
    nl = Lists(np.empty((n, cap), np.int32), np.zeros(n, np.int32), sb, (1 << sb) - 1, ncode, mimg, offs)
    cells = Cells(
        np.full(nc[0] * nc[1] * nc[2], -1, np.int32),
        np.full(n, -1, np.int32),
        np.full(n, -1, np.int32),
        np.full(n, -1, np.int32),
    )
    base, tsize = calendar_layout(n)
    cal = Calendar(np.full(tsize, math.inf), np.zeros(tsize, np.int32), lane_masks(), base)
    scr = Scratch(
        np.empty(cap, np.int32),
        np.empty(cap, np.int32),
        np.empty(cap, np.bool_),
        np.full(n if use_cells else 0, -1, np.int32),
        np.empty(cap, np.int32),
        np.empty((cap, 3), np.int8),
    )
    buf = Gather(
        np.empty(cap),
        np.empty(cap),
        np.empty(cap),
        np.empty(cap),
        np.empty(cap),
        np.empty(cap),
        np.empty(cap),
        np.empty(cap),
        np.empty(cap),
    )
    return pt, nl, cells, cal, scr, buf


@njit(**JIT)
def start_window(x, v, a, order, box, sigma0, skin, use_cells, nc, clen, nimg, pt, nl, cells, cal, scr):
    """Fill the table, build shells, cells and lists at t = 0, and give everyone a "predict" event.

    Row k of the table is the caller's particle ``order[k]``, its position
    wrapped into the box (``x`` itself is not changed).  With cells each pair
    of shells is tested once (``build_lists``); in a small box each particle
    scans all images.  Every particle starts with a "predict" event at t = 0,
    so that the event loop's one prediction site serves all.  Returns False
    if a neighbour list overflowed.
    """
    P = pt.P
    c = pt.c
    rs = pt.rs
    n = x.shape[0]
    for i in range(n):
        o = order[i]
        for d in range(3):
            xd = wrap_coord(x[o, d], box[d])
            P[i, COL_X + d] = xd
            P[i, COL_V + d] = v[o, d]
            c[i, d] = xd
        P[i, COL_A] = a[o]
        rs[i] = 0.5 * a[o] * sigma0 + skin
        P[i, COL_RS] = rs[i]
        if use_cells:
            cell_insert(i, cell_index(c, i, nc, clen), cells.head, cells.nxt, cells.prv, cells.cell_of)
    nb = nl.nb
    sb = nl.sb
    if use_cells:
        if not build_lists(c, rs, box, nc, clen, cells.head, cells.nxt, nb, nl.nb_n, sb, nl.mimg):
            return False
    else:
        tmp_j = scr.tmp_j
        tmp_s = scr.tmp_s
        for i in range(n):
            m = image_scan(i, c, rs, box, nimg, tmp_j, tmp_s)
            if m < 0:
                return False
            for k in range(m):
                nb[i, k] = (tmp_j[k] << sb) | image_code(tmp_s[k, 0], tmp_s[k, 1], tmp_s[k, 2], nl.mimg)
            nl.nb_n[i] = m
    for i in range(n):
        pt.ev[i, 0] = EV_PREDICT
        cal.tkey[cal.base + i] = 0.0
        cal.tid[cal.base + i] = i
    calendar_build(cal.tkey, cal.tid, cal.base)
    return True


@njit(**JIT)
def finish_window(x, v, order, P, t, box):
    """Write every particle's position at time ``t`` (wrapped) and velocity into ``x``, ``v``,
    row k of the table into the caller's row ``order[k]``."""
    for i in range(x.shape[0]):
        o = order[i]
        for d in range(3):
            x[o, d] = P[i, COL_X + d] + P[i, COL_V + d] * t
            v[o, d] = P[i, COL_V + d]
        wrap_row(o, x, box)
