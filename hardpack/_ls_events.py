"""Event calendar: an indexed binary min-heap with one entry per particle.

Each particle holds exactly one pending event (its earliest predicted
collision or neighbour-shell escape; Smallenburg's "single event" scheme),
so the heap has N entries and every update is O(log N).

Arrays
------
heap : int32 (N,)   particle ids in heap order; ``heap[0]`` has the earliest event.
where : int32 (N,)  position of each particle in ``heap``.
key : float64 (N,)  event time of each particle (the heap key).
"""

from __future__ import annotations

from numba import njit

from ._numba import JIT


@njit(**JIT)
def heap_sift_up(heap, where, key, pos):
    i = heap[pos]
    k = key[i]
    while pos > 0:
        parent = (pos - 1) >> 1
        p = heap[parent]
        if key[p] <= k:
            break
        heap[pos] = p
        where[p] = pos
        pos = parent
    heap[pos] = i
    where[i] = pos


@njit(**JIT)
def heap_sift_down(heap, where, key, pos):
    n = heap.shape[0]
    i = heap[pos]
    k = key[i]
    while True:
        child = 2 * pos + 1
        if child >= n:
            break
        c = heap[child]
        kc = key[c]
        r = child + 1
        if r < n:
            cr = heap[r]
            if key[cr] < kc:
                child = r
                c = cr
                kc = key[cr]
        if kc >= k:
            break
        heap[pos] = c
        where[c] = pos
        pos = child
    heap[pos] = i
    where[i] = pos


@njit(**JIT)
def heap_update(heap, where, key, i):
    """Restore heap order after ``key[i]`` changed."""
    pos = where[i]
    if pos > 0 and key[heap[(pos - 1) >> 1]] > key[i]:
        heap_sift_up(heap, where, key, pos)
    else:
        heap_sift_down(heap, where, key, pos)


@njit(**JIT)
def heap_build(heap, where, key):
    """Heapify all particles 0..N-1 by ``key`` (O(N))."""
    n = heap.shape[0]
    for i in range(n):
        heap[i] = i
        where[i] = i
    for pos in range((n >> 1) - 1, -1, -1):
        heap_sift_down(heap, where, key, pos)
