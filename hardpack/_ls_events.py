"""Event calendar: a 4-ary tournament tree with one leaf per particle.

Each particle holds exactly one pending event (its earliest predicted
collision or neighbour-shell escape; Smallenburg's "single event" scheme),
so the calendar has N leaves and every update is O(log N).  Every internal
node holds the earliest event time of its subtree and the particle that has
it, so the next event is at the root.

Why a tournament tree and not a heap: updating a leaf walks a path fixed by
the particle's index (leaf to root), so the loads of each level's siblings do
not wait on the comparisons of the level below, and the walk has no
data-dependent branch.  A heap's sift-down chooses its path as it goes: one
dependent load and an unpredictable branch per level.  Four children per node
give 7 levels at N = 10^4; the four keys of a sibling group are one 32-byte
block.  Measured on the φ = 0.5 fluid at N = 10^4 (whole generator): +3 to
+5 % over the indexed 4-ary heap it replaced, +1 % over a binary tournament
tree; at N = 10^5 +3 %.

Layout
------
Node ``q`` has the children ``4 q − 8 … 4 q − 5``; the root is node 3 (its
group 0…3 holds only the root), so every group of siblings starts at a
multiple of 4.  Levels are contiguous: level 0 is [3, 4), level 1 is [4, 8),
level 2 is [8, 24), and level l + 1 starts at ``4 s_l − 8``.  Leaf i is node
``base + i``; unused leaves and nodes hold ``inf``.

tkey : float64 (size,)   earliest event time in the node's subtree.
tid : int32 (size,)      the particle that has it (at a leaf: the leaf's particle).
lm : float64 (16,)       lane masks: ``lm[4 l + l'] = inf if l == l' else -inf``, so that
                         ``max(key, lm[4 l + l'])`` drops a node's own (stale) key from its
                         group without a branch.

Equal event times are ordered deterministically (the same event sequence
gives the same order), but not by particle index.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._numba import JIT, JIT_HELPER

INF = math.inf
ROOT = 3
# unsigned constants: numba wraps negative signed indices (a select and the array's length
# kept live per access); uint64 indices skip that.  A uint64 mixed with a signed int is
# promoted to float, hence these.
_U1 = np.uint64(1)
_U2 = np.uint64(2)
_U3 = np.uint64(3)
_UROOT = np.uint64(ROOT)


@njit(**JIT_HELPER)
def calendar_layout(n):
    """``(base, size)`` of the tree for ``n`` particles: leaf i is node ``base + i``."""
    base = ROOT
    cap = 1
    while cap < n:
        base = 4 * base - 8
        cap *= 4
    return base, base + 4 * ((n + 3) // 4)


@njit(**JIT)
def lane_masks():
    """The 16 lane masks ``lm`` (see the module docstring); allocates, so plain ``JIT``."""
    lm = np.full(16, -INF)
    for q in range(4):
        lm[5 * q] = INF
    return lm


@njit(**JIT_HELPER)
def calendar_build(tkey, tid, base):
    """Fill every internal node from the leaves (``tkey[base:]``, ``tid[base:]``); O(N)."""
    size = tkey.shape[0]
    for q in range(base - 1, ROOT - 1, -1):
        c = 4 * q - 8
        if c >= size:
            tkey[q] = INF
            tid[q] = 0
            continue
        b = c
        for k in range(c + 1, c + 4):
            if tkey[k] < tkey[b]:
                b = k
        tkey[q] = tkey[b]
        tid[q] = tid[b]


@njit(**JIT_HELPER)
def _pick(ka, ia, kb, ib):
    """The earlier of two (key, id) entries, the first on ties, without a branch.

    The id is selected through an integer mask: numba/LLVM turns ``a if c
    else b`` on ids into a branch, which mispredicts half the time here.
    """
    m = -np.int64(kb < ka)
    return min(ka, kb), ia ^ ((ia ^ ib) & m)


@njit(**JIT_HELPER)
def calendar_set(tkey, tid, lm, i, k, base):
    """Give particle ``i`` the event time ``k`` and update its path to the root (O(log N)).

    Branch-free: per level, the earliest of the three siblings (the node's
    own lane masked to inf by ``lm``) is found off the critical path, and the
    path's winner is compared with it once.

    Returns the *runner-up*: the particle with the earliest event other than
    ``i`` (``i`` itself if every other key is inf).  The siblings along i's
    path cover every other leaf, so this costs one more comparison per level.
    It is the next event's particle unless i's new event comes first, which
    lets the event loop prefetch for the next event while it still works on
    this one.
    """
    pos = np.uint64(base) + np.uint64(i)
    kw = k
    iw = np.int64(i)
    kr = INF
    ir = np.int64(i)
    while pos != _UROOT:
        g = pos & ~_U3
        lo = (pos & _U3) << _U2
        # load the group before writing this node (its old key is masked below)
        k0, k1, k2, k3 = tkey[g], tkey[g + _U1], tkey[g + _U2], tkey[g + _U3]
        i0, i1, i2, i3 = (np.int64(tid[g]), np.int64(tid[g + _U1]), np.int64(tid[g + _U2]), np.int64(tid[g + _U3]))
        tkey[pos] = kw
        tid[pos] = iw
        k0 = max(k0, lm[lo])
        k1 = max(k1, lm[lo + _U1])
        k2 = max(k2, lm[lo + _U2])
        k3 = max(k3, lm[lo + _U3])
        ka, ia = _pick(k0, i0, k1, i1)
        kb, ib = _pick(k2, i2, k3, i3)
        ks, isib = _pick(ka, ia, kb, ib)
        kw, iw = _pick(kw, iw, ks, isib)
        kr, ir = _pick(kr, ir, ks, isib)
        pos = (pos >> _U2) + _U2
    tkey[ROOT] = kw
    tid[ROOT] = iw
    return ir
