"""Event calendar: an indexed 4-ary min-heap with one entry per particle.

Each particle holds exactly one pending event (its earliest predicted
collision or neighbour-shell escape; Smallenburg's "single event" scheme),
so the heap has N entries and every update is O(log N).  The event times are
stored in heap order beside the particle ids, so that sifting compares
neighbouring entries of one array instead of looking each time up through
the particle id (about 10 % of the generator's time at N = 10^4).

Why 4-ary: an update of the earliest event (the commonest one) sifts a key
from the root down to near the bottom, one dependent load per level.  Four
children per node halve the levels (7 instead of 14 at N = 10^4); the four
keys of a node's children are adjacent (one cache line, or two), and
the smallest of them is found without branches.  Measured against the binary
heap at N = 10^4 (φ = 0.5 fluid): +6 to +10 % for the whole generator.  The
order of exactly equal event times differs from a binary heap's, so results
match the binary-heap kernel statistically, not bit for bit.

Arrays
------
heap : int32 (N,)        particle ids in heap order; ``heap[0]`` has the earliest event;
                         the children of position p are 4p + 1 … 4p + 4.
hkey : float64 (N + 3,)  event time of ``heap[pos]`` (the heap key), in heap order;
                         ``hkey[N:] = inf`` pads the missing children of the last parent,
                         so that choosing the smallest child needs no bounds test.
where : int32 (N,)       position of each particle in ``heap``.

Any permutation of the particles with equal keys is a valid heap, so a
calendar starts as ``heap = where = arange(N)`` with ``hkey[:N] = 0``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._numba import JIT_HELPER


# unsigned constants: numba wraps negative signed indices (a select and the array's length
# kept live per access); uint64 indices skip that (+6 % for the whole kernel at N = 10^4).
# A uint64 mixed with a signed int is promoted to float, hence these.
U0 = np.uint64(0)
U1 = np.uint64(1)
U2 = np.uint64(2)
U3 = np.uint64(3)
U4 = np.uint64(4)
PAD = 3                     # inf entries after the last key (see the module docstring)


@njit(**JIT_HELPER)
def heap_set(heap, where, hkey, i, k):
    """Give particle ``i`` the event time ``k`` and restore heap order (O(log N))."""
    pos = np.uint64(where[i])
    n = np.uint64(heap.shape[0])
    if pos > U0 and hkey[(pos - U1) >> U2] > k:
        while pos > U0:                     # sift up
            parent = (pos - U1) >> U2
            kp = hkey[parent]
            if kp <= k:
                break
            p = heap[parent]
            hkey[pos] = kp
            heap[pos] = p
            where[np.uint64(p)] = pos
            pos = parent
    else:
        while True:                         # sift down
            c0 = U4 * pos + U1
            if c0 >= n:
                break
            # the smallest of the four children, first one on ties, without branches
            k0 = hkey[c0]
            k1 = hkey[c0 + U1]
            k2 = hkey[c0 + U2]
            k3 = hkey[c0 + U3]
            ca = c0 + np.uint64(k1 < k0)
            ka = min(k0, k1)
            cb = c0 + U2 + np.uint64(k3 < k2)
            kb = min(k2, k3)
            child = cb if kb < ka else ca
            kc = min(ka, kb)
            if kc >= k:
                break
            c = heap[child]
            hkey[pos] = kc
            heap[pos] = c
            where[np.uint64(c)] = pos
            pos = child
    hkey[pos] = k
    heap[pos] = i
    where[i] = pos
