"""The event loop of the Lubachevsky–Stillinger generator (one window).

A *window* starts from a synchronised state (every particle at time 0, the
time origin of the window), builds neighbour shells, lists and the event
calendar from scratch, processes events until the window's end time or its
collision budget, and synchronises every particle again.  The Python driver
(:mod:`hardpack.generator`) chains windows, rescales velocities to hold kT
between them and resets the time origin, so that per-window times stay small
and accurate near jamming.

Positions are never advanced one by one: particle i stores ``x0`` with
``x_i(t) = x0_i + v_i t`` inside the window (rewritten at each of its
collisions, and at a shell escape only if i is wrapped back into the box, so
that x(t) is continuous).  Windows are short (near jamming a
window lasts ~1e-10 time units) and the time origin is reset at each one, so
``v t`` stays small and no precision is lost.

Each particle holds one pending event (Smallenburg's "single event" scheme):
a collision with one neighbour, the escape from its neighbour shell, or, at
the start of a window, "predict" (no event known yet).  After any event the
next events of the particles involved are predicted at one place in the loop
and moved in the calendar; a collision predicted with a partner that has
changed course since (its counter ``cnt`` moved: a collision, or a wrap into
the box, which changes the image codes towards it) is stale and is predicted
again when it comes up.  A shell escape without a wrap leaves the particle's
trajectory untouched, so the events that others predicted with it stay valid.
As soon as the loop knows the particles it will predict (i, and j after a
collision), it prefetches their neighbours' rows, counters and calendar paths
(``warm``): past the L2 cache the misses of a prediction then overlap the work
before it instead of following one another.  Once i's new event is in the
calendar, the calendar's runner-up (the earliest particle other than i) is
usually the next event's (81 %), and its first lines are prefetched too
(``ahead``), so that they arrive during j's prediction.
The hot loop calls no function that takes arrays except the calendar update
and, on shell escapes, the cell and list helpers:
such calls cost more than the arithmetic here, and the helpers are compiled
without reference counting (``JIT_HELPER``) so that passing an array costs no
atomic increments.  On a shell escape only the neighbours that left or came
update their lists; most neighbours persist when a shell moves by its skin.
In the cell mode a neighbour appears at most once in a list, so the old and
new lists are compared through a per-particle mark array in O(m) instead of
O(m²) (+6 % for the whole kernel at N = 10^4, bit-identical).
Neighbour-list entries are packed int32 ``j << sb | code`` (image code of
:func:`hardpack._ls_cells.image_code`, 5 bits in the cell mode), which keeps
a particle's list in one cache line and limits N to 2^26 − 1
(``hardpack.generator.MAX_N``).
A prediction first gathers the neighbours' relative positions and velocities
into small contiguous buffers and then computes all pair times in one
branch-free loop that the compiler vectorises (bit-identical results, about
1.5× faster at N = 10^4 than the pair-by-pair loop).  The gather loads a
neighbour's whole row before its first store: the compiler must assume that
the buffer stores alias ``P`` and would otherwise load velocities twice.

Layout: :func:`run_window` allocates the work arrays (named tuples of
:mod:`hardpack._ls_table`, which also names the columns of the particle table
``P``), starts the window and runs :func:`event_loop`, whose steps (collision
update, shell escape, next-event prediction) are in :mod:`hardpack._ls_steps`.

Status codes returned by :func:`run_window`:
0 the end time was reached, 1 the collision budget was used up,
2 a neighbour list overflowed (grow ``cap`` and repeat the window from the
same input), 3 a sphere touched its own periodic image (box too small),
4 the event budget ``max_events`` was used up (every event counts: collisions,
shell escapes, stale predictions).  The event budget bounds the work of one
call whatever the input, so that the Python driver regains control (and its
signal handlers run) within a bounded time even when no collision counts,
e.g. when event times underflow to 0.
"""

from __future__ import annotations

from collections import namedtuple

from numba import njit

from ._ls_events import ROOT, calendar_set
from ._ls_steps import ahead, collide, next_event, shell_escape, warm
from ._ls_table import EV_ESCAPE, EV_PREDICT, NCOL, allocate, finish_window, start_window  # noqa: F401
from ._numba import JIT, JIT_HELPER

OK_TIME = 0
OK_COLLISIONS = 1
OVERFLOW = 2
SELF_CONTACT = 3
EVENT_LIMIT = 4

#: What one window runs: ``σ(t) = sigma0 + gamma t`` (mean-diameter scale, length, and its
#: growth, length/time), the end time ``t_end`` (may be inf when ``gamma == 0``), the collision
#: budget ``max_coll`` and the event budget ``max_events`` (collisions, shell escapes and stale
#: events together; the driver gives ``EVENTS_PER_COLLISION × max_coll + EVENTS_PER_SPHERE × N``,
#: :mod:`hardpack.generator`).
Window = namedtuple("Window", ["sigma0", "gamma", "t_end", "max_coll", "max_events"])
#: How neighbours are found: ``skin`` (shell radius minus sphere radius at each shell build,
#: length), ``cap`` (neighbour-list capacity per particle), ``use_cells`` (the cell grid: ≥ 3
#: cells per direction, cells ≥ twice the largest shell radius reached before ``t_end``; else
#: the all-images scan), ``nc`` int64 (3,) and ``clen`` float64 (3,) the cells per direction
#: and their lengths, ``nimg`` int64 (3,) the images to scan per direction in the small-box mode.
Search = namedtuple("Search", ["skin", "cap", "use_cells", "nc", "clen", "nimg"])


@njit(**JIT)
def run_window(x, v, a, order, box, win, search):
    """Run events from time 0 until ``win.t_end``, ``win.max_coll`` collisions or ``win.max_events`` events.

    Parameters
    ----------
    x : float64 (N, 3)
        Positions at time 0; overwritten with the positions at the window's
        final time, wrapped into [0, L).  Left as it was if the status is
        OVERFLOW, so that the caller can repeat the window with a larger ``cap``.
    v : float64 (N, 3)
        Velocities; overwritten (not on OVERFLOW).
    a : float64 (N,)
        Diameters relative to the mean-diameter scale: R_i(t) = a_i σ(t) / 2.
    order : int64 (N,)
        The kernel's particle order: its k-th particle is the caller's
        ``order[k]`` (the driver passes the cell order, so that neighbours sit
        close together in memory).  The results come back in the caller's order.
    box : float64 (3,)
        Box lengths.
    win : Window
        Growth law and budgets of the window.
    search : Search
        Neighbour shells, lists and cell grid.

    Returns
    -------
    status : int
        See the module docstring.
    t_final : float
        Time reached (every particle synchronised to it).
    ncoll, nesc, nstale : int
        Collisions, shell escapes and stale (invalidated) events processed.
    virial : float
        Σ over collisions of r_ij · J_ij (impulse J with unit masses): the
        collision virial of the window, for p = 1 + virial / (3 N kT t_final).
    """
    pt, nl, cells, cal, scr, buf = allocate(x.shape[0], box, search.cap, search.use_cells, search.nc, search.nimg)
    if not start_window(
        x,
        v,
        a,
        order,
        box,
        win.sigma0,
        search.skin,
        search.use_cells,
        search.nc,
        search.clen,
        search.nimg,
        pt,
        nl,
        cells,
        cal,
        scr,
    ):
        return OVERFLOW, 0.0, 0, 0, 0, 0.0
    status, t, ncoll, nesc, nstale, virial = event_loop(win, search, box, pt, nl, cells, cal, scr, buf)
    if status != OVERFLOW:
        finish_window(x, v, order, pt.P, t, box)
    return status, t, ncoll, nesc, nstale, virial


@njit(**JIT_HELPER)
def event_loop(win, search, box, pt, nl, cells, cal, scr, buf):
    """The event loop of :func:`run_window` on its work arrays (:mod:`hardpack._ls_table`).

    The documented hot kernel of the generator.  Compiled without reference
    counting (``JIT_HELPER``): it allocates nothing, and the steps inlined
    into it pass arrays around without atomic increments.  Returns
    ``(status, t, ncoll, nesc, nstale, virial)`` as :func:`run_window`.
    """
    # Tell the compiler the row lengths of the table and of the image offsets: after this test
    # it knows them as constants, so that a row index is a shift (as for an array allocated
    # here), not a multiplication by a value that must be kept in a register.
    if pt.P.shape[1] != NCOL or nl.offs.shape[1] != 3:
        return OVERFLOW, 0.0, 0, 0, 0, 0.0
    sigma0 = win.sigma0
    gamma = win.gamma
    t_end = win.t_end
    max_coll = win.max_coll
    max_events = win.max_events
    ev = pt.ev
    cnt = pt.cnt
    tkey = cal.tkey
    tid = cal.tid
    sb = nl.sb
    ncoll = 0
    nesc = 0
    nstale = 0
    virial = 0.0
    t = 0.0
    status = OK_TIME
    nev = 0
    while True:
        # ---- the earliest event, unless a budget or the end time comes first
        i = tid[ROOT]
        te = tkey[ROOT]
        if te > t_end:
            t = t_end
            status = OK_TIME
            break
        if ncoll >= max_coll:
            status = OK_COLLISIONS
            break
        if nev >= max_events:
            status = EVENT_LIMIT
            break
        nev += 1
        t = te
        npred = 1
        j = -1
        e = ev[i, 0]
        warm(i, pt, nl, cal)
        if e >= 0:
            # ---- a collision with the neighbour entry e, unless j changed course since
            j = e >> sb
            warm(j, pt, nl, cal)
            if cnt[j] != ev[i, 1]:
                nstale += 1
                j = -1
            elif j == i:
                status = SELF_CONTACT
                break
            else:
                npred = 2
                bounced, w = collide(pt.P, i, j, e & nl.cmask, nl.offs, t, sigma0, gamma)
                if bounced:
                    virial += w
                    ncoll += 1
                cnt[i] += 1
                cnt[j] += 1
        elif e == EV_ESCAPE:
            # ---- a shell escape: a new shell around i's position
            nesc += 1
            if not shell_escape(
                i,
                t,
                sigma0 + gamma * t,
                search.skin,
                pt,
                nl,
                cells,
                scr,
                box,
                search.use_cells,
                search.nc,
                search.clen,
                search.nimg,
            ):
                return OVERFLOW, t, ncoll, nesc, nstale, virial
        # ---- predict the next event of i (and of j after a collision), the one
        # prediction site of the kernel, and move it in the calendar
        sig = sigma0 + gamma * t
        for q in range(npred):
            p = i if q == 0 else j
            tau, k = next_event(p, t, sig, gamma, pt, nl, buf)
            if k >= 0:
                e = nl.nb[p, k]
                ev[p, 0] = e
                ev[p, 1] = cnt[e >> sb]
            else:
                ev[p, 0] = EV_ESCAPE
            r = calendar_set(tkey, tid, cal.lm, p, t + tau, cal.base)
            if q == 0:
                # the runner-up owns the next event unless a new event of i or j comes first:
                # start its loads now, so that they overlap j's prediction
                ahead(r, pt, nl, cal)
    return status, t, ncoll, nesc, nstale, virial
