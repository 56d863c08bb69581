"""The two LLVM intrinsics of hardpack._intrinsics: they compile to their instructions and
change no value."""

import platform

import numpy as np
import pytest
from numba import njit

from hardpack._intrinsics import cycles, prefetch


@njit(cache=False)
def _prefetched_sum(a, order):
    for k in range(order.shape[0]):
        prefetch(a, order[k])
    s = 0.0
    for k in range(order.shape[0]):
        s += a[order[k], 1]
    return s


@njit(cache=False)
def _ticks():
    t0 = cycles()
    s = 0.0
    for k in range(1000):
        s += np.sqrt(k)
    return cycles() - t0, s


def test_prefetch_changes_no_value(rng):
    a = rng.random((5000, 8))
    order = rng.permutation(5000)
    expected = 0.0
    for k in order:  # the same summation order
        expected += a[k, 1]
    assert _prefetched_sum(a, order) == expected
    assert _prefetched_sum(a, order.astype(np.int32)) == expected  # any integer width
    view = a[::2, 2:]  # strided, not C-contiguous: column 1 of the view is a[::2, 3]
    rows = order[order < view.shape[0]]
    expected_view = 0.0
    for k in rows:
        expected_view += view[k, 1]
    assert _prefetched_sum(view, rows) == expected_view


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64 instruction names")
def test_intrinsics_compile_to_their_instructions(rng):
    _prefetched_sum(rng.random((10, 8)), np.arange(10))
    asm = _prefetched_sum.inspect_asm(_prefetched_sum.signatures[0])
    assert "prefetcht0" in asm
    _ticks()
    assert "rdtsc" in _ticks.inspect_asm(_ticks.signatures[0])


def test_cycles_advance():
    dt, s = _ticks()
    assert dt > 0 and s > 0
