"""The 4-ary tournament tree of the event calendar against a plain minimum and a sort."""

import numpy as np
import pytest

from hardpack._ls_events import ROOT, calendar_build, calendar_layout, calendar_set, lane_masks


def check_tree(tkey, tid, base, key):
    """Every leaf holds its key, every internal node the minimum of its children."""
    n = key.shape[0]
    np.testing.assert_array_equal(tkey[base : base + n], key)
    np.testing.assert_array_equal(tid[base : base + n], np.arange(n))
    assert np.all(tkey[base + n :] == np.inf)
    for q in range(ROOT, base):
        c = 4 * q - 8
        if c < tkey.shape[0]:
            assert tkey[q] == tkey[c : c + 4].min()
            if np.isfinite(tkey[q]):  # (an all-inf subtree has no winner)
                assert tkey[base + tid[q]] == tkey[q]  # the winner's own leaf holds the key


def new_calendar(key):
    n = key.shape[0]
    base, size = calendar_layout(n)
    tkey = np.full(size, np.inf)
    tid = np.zeros(size, np.int32)
    tkey[base : base + n] = key
    tid[base : base + n] = np.arange(n)
    calendar_build(tkey, tid, base)
    return tkey, tid, base


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 16, 17, 257, 258, 259, 260, 1100])
def test_calendar_keeps_the_minimum(rng, n):
    # the calendar's start: every key 0
    key = np.zeros(n)
    tkey, tid, base = new_calendar(key)
    lm = lane_masks()
    check_tree(tkey, tid, base, key)
    assert tkey[ROOT] == 0.0
    for step in range(3000):
        # first give every particle a key (as the generator's "predict" events do), then
        # move random particles earlier and later, with repeated keys for ties
        i = int(tid[ROOT]) if step < n else int(rng.integers(n))
        key[i] = rng.integers(20) * 0.5 if rng.random() < 0.3 else rng.random() * 10.0
        calendar_set(tkey, tid, lm, i, key[i], base)
        assert tkey[ROOT] == key.min()
        assert key[tid[ROOT]] == key.min()
    check_tree(tkey, tid, base, key)
    # popping the root gives the keys sorted
    out = []
    for _ in range(n):
        out.append(tkey[ROOT])
        calendar_set(tkey, tid, lm, int(tid[ROOT]), np.inf, base)
    np.testing.assert_array_equal(out, np.sort(key))


def test_calendar_layout_is_compact():
    # levels are contiguous and the leaves end at the next multiple of 4 after n
    for n, base in [(1, 3), (2, 4), (4, 4), (5, 8), (16, 8), (17, 24), (10_000, 5464)]:
        b, size = calendar_layout(n)
        assert b == base
        assert size == base + 4 * ((n + 3) // 4)


@pytest.mark.parametrize("n", [1, 2, 5, 17, 260, 1100])
def test_calendar_set_returns_the_runner_up(rng, n):
    # the returned particle holds the earliest key among all others (i excluded), the key a
    # plain minimum over the other leaves gives; on ties any particle with that key will do
    key = rng.random(n) * 10.0
    tkey, tid, base = new_calendar(key)
    lm = lane_masks()
    for step in range(2000):
        i = int(tid[ROOT]) if step % 2 else int(rng.integers(n))
        key[i] = rng.integers(20) * 0.5 if rng.random() < 0.3 else rng.random() * 10.0
        r = calendar_set(tkey, tid, lm, i, key[i], base)
        others = np.delete(key, i)
        if n == 1:
            assert r == i
        else:
            assert r != i and 0 <= r < n
            assert key[r] == others.min()
