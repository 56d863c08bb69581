"""Event calendar: an indexed binary min-heap with one entry per particle.

Each particle holds exactly one pending event (its earliest predicted
collision or neighbour-shell escape; Smallenburg's "single event" scheme),
so the heap has N entries and every update is O(log N).  The event times are
stored in heap order beside the particle ids, so that sifting compares
neighbouring entries of one array instead of looking each time up through
the particle id (about 10 % of the generator's time at N = 10^4).

Arrays
------
heap : int32 (N,)    particle ids in heap order; ``heap[0]`` has the earliest event.
hkey : float64 (N + 1,)  event time of ``heap[pos]`` (the heap key), in heap order;
                     ``hkey[N] = inf`` pads the missing right child of the last parent,
                     so that choosing the smaller child needs no branch (+3 % at N = 10^4).
where : int32 (N,)   position of each particle in ``heap``.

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


@njit(**JIT_HELPER)
def heap_set(heap, where, hkey, i, k):
    """Give particle ``i`` the event time ``k`` and restore heap order (O(log N))."""
    pos = np.uint64(where[i])
    n = np.uint64(heap.shape[0])
    if pos > U0 and hkey[(pos - U1) >> U1] > k:
        while pos > U0:                     # sift up
            parent = (pos - U1) >> U1
            kp = hkey[parent]
            if kp <= k:
                break
            p = heap[parent]
            hkey[pos] = kp
            heap[pos] = p
            where[np.uint64(p)] = pos
            pos = parent
    else:
        while True:                         # sift down; hkey[n] = inf pads a missing child
            child = U2 * pos + U1
            if child >= n:
                break
            kc = hkey[child]
            kr = hkey[child + U1]
            child += np.uint64(kr < kc)     # branch-free choice of the smaller child
            kc = min(kc, kr)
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
