"""The indexed 4-ary heap of the event calendar against a sort."""

import numpy as np
import pytest

from hardpack._ls_events import PAD, heap_set


def check_heap(heap, where, hkey, key):
    n = heap.shape[0]
    assert np.all(hkey[n:] == np.inf)          # the pad stays in place
    for pos in range(n):
        assert where[heap[pos]] == pos
        assert hkey[pos] == key[heap[pos]]
        for c in range(4 * pos + 1, 4 * pos + 5):
            if c < n:
                assert hkey[pos] <= hkey[c]


@pytest.mark.parametrize("n", [257, 258, 259, 260])   # the last parent with 4, 1, 2 and 3 children
def test_heap_set_keeps_order_and_minimum(rng, n):
    key = np.zeros(n)                      # the calendar's start: every key 0, identity order
    heap = np.arange(n, dtype=np.int32)
    where = np.arange(n, dtype=np.int32)
    hkey = np.zeros(n + PAD)
    hkey[n:] = np.inf                      # the pad after the last entry
    check_heap(heap, where, hkey, key)
    for step in range(3000):
        # first give every particle a key (as the generator's "predict" events do), then
        # move random particles up (earlier) and down (later)
        i = int(heap[0]) if step < n else int(rng.integers(n))
        key[i] = rng.random() * (1.0 if rng.random() < 0.5 else 10.0)
        heap_set(heap, where, hkey, i, key[i])
        assert hkey[0] == key.min()
        assert key[heap[0]] == key.min()
    check_heap(heap, where, hkey, key)
    # popping in heap order gives the keys sorted
    out = []
    for _ in range(n):
        out.append(hkey[0])
        heap_set(heap, where, hkey, int(heap[0]), np.inf)
    np.testing.assert_array_equal(out, np.sort(key))
