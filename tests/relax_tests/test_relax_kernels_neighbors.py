"""Neighbour lists against the brute-force reference."""

import numpy as np
import pytest

from hardpack.neighbors import naive_near_pairs
from relax._kernels_neighbors import build_half_list, remap_history, wrap_into


@pytest.mark.parametrize("n, L", [(200, 8.0), (30, 2.9)])  # cells, and the brute-force fallback
def test_half_list_matches_brute_force(rng, n, L):
    x = rng.random((n, 3)) * L
    R = rng.uniform(0.3, 0.5, n)
    box = np.full(3, L)
    periodic = np.array([True, True, True])
    skin = 0.1
    st = np.zeros(n + 1, np.int64)
    nbj = np.zeros(n * n, np.int64)
    nbs = np.zeros((n * n, 3), np.int32)
    m = build_half_list(x, R, box, periodic, skin, st, nbj, nbs)
    rows = np.repeat(np.arange(n), np.diff(st))
    got = set(zip(rows.tolist(), nbj[:m].tolist()))
    i, j, _ = naive_near_pairs(x, R, box, skin, relative=False)
    assert got == set(zip(i.tolist(), j.tolist()))
    sep = x[nbj[:m]] + nbs[:m] * box - x[rows]
    d = np.linalg.norm(sep, axis=1)
    assert np.all(d < R[rows] + R[nbj[:m]] + skin)


def test_overflow_reports_needed_size(rng):
    n = 100
    x = rng.random((n, 3)) * 5.0
    R = np.full(n, 0.5)
    st = np.zeros(n + 1, np.int64)
    need = build_half_list(
        x, R, np.full(3, 5.0), np.ones(3, bool), 0.1, st, np.zeros(3, np.int64), np.zeros((3, 3), np.int32)
    )
    assert need > 3


def test_history_follows_pairs():
    st_old = np.array([0, 2, 2, 2])
    j_old = np.array([1, 2])
    h_old = np.array([[1.0, 0, 0], [2.0, 0, 0]])
    st_new = np.array([0, 1, 2, 2])
    j_new = np.array([2, 2])
    h_new = np.full((2, 3), 9.0)
    remap_history(st_old, j_old, h_old, st_new, j_new, h_new)
    assert h_new.tolist() == [[2.0, 0, 0], [0, 0, 0]]


def test_wrap_respects_nonperiodic_axis():
    x = np.array([[-0.5, 10.5, -0.1]])
    out = np.empty_like(x)
    wrap_into(x, np.full(3, 10.0), np.array([True, True, False]), out)
    assert out.tolist() == [[9.5, 0.5, -0.1]]
