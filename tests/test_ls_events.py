"""The indexed binary heap of the event calendar against a sort."""

import numpy as np

from hardpack._ls_events import heap_build, heap_update


def check_heap(heap, where, key):
    n = heap.shape[0]
    for pos in range(n):
        assert where[heap[pos]] == pos
        for c in (2 * pos + 1, 2 * pos + 2):
            if c < n:
                assert key[heap[pos]] <= key[heap[c]]


def test_heap_build_and_updates(rng):
    n = 257
    key = rng.random(n)
    heap = np.empty(n, np.int32)
    where = np.empty(n, np.int32)
    heap_build(heap, where, key)
    check_heap(heap, where, key)
    for _ in range(2000):
        i = int(rng.integers(n))
        key[i] = rng.random() * (1.0 if rng.random() < 0.5 else 10.0)
        heap_update(heap, where, key, i)
        assert key[heap[0]] == key.min()
    check_heap(heap, where, key)
