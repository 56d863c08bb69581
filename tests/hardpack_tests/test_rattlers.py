import numpy as np
from numpy.testing import assert_allclose, assert_array_equal

from hardpack.rattlers import coordination, find_rattlers


def test_removal_cascades():
    # A chain 0-1-2-3 hanging off a K5 (nodes 4..8, 4 contacts each).  With k = 4 the chain
    # dies one link per sweep: 0 first, then 1, 2, and 3 (3 has one contact into the K5).
    k5 = [(a, b) for a in range(4, 9) for b in range(a + 1, 9)]
    chain = [(0, 1), (1, 2), (2, 3), (3, 4)]
    i, j = np.array(k5 + chain).T
    ratt = find_rattlers(9, i, j, 4)
    assert_array_equal(ratt, [True] * 4 + [False] * 5)
    z, counts = coordination(9, i, j, ratt)
    assert_allclose(z, 4.0)  # the K5 core: each node has 4 contacts
    assert_array_equal(counts[:4], 0)


def test_isostatic_core_survives_and_isolated_particle_is_a_rattler():
    k5 = [(a, b) for a in range(5) for b in range(a + 1, 5)]
    i, j = np.array(k5).T
    ratt = find_rattlers(6, i, j, 4)
    assert_array_equal(ratt, [False] * 5 + [True])


def test_everything_rattles():
    ratt = find_rattlers(3, np.array([0]), np.array([1]), 4)
    assert ratt.all()
    z, _ = coordination(3, np.array([0]), np.array([1]), ratt)
    assert np.isnan(z)
