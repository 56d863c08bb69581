"""Mechanical coordination with the rattler rule, and the contact stress."""

import numpy as np
from numpy.testing import assert_allclose

from relax.contacts import mechanical_coordination, stress_tensor


def test_rattler_rule_iterates():
    # a tetrahedron-rich core: grains 0..4 fully connected (4 contacts each), grain 5 hangs on 0 and 1,
    # grain 6 hangs on 5 only
    core = [(a, b) for a in range(5) for b in range(a + 1, 5)]
    pairs = core + [(0, 5), (1, 5), (5, 6)]
    i = np.array([p[0] for p in pairs])
    j = np.array([p[1] for p in pairs])
    Z4, r4, z = mechanical_coordination(7, i, j, 4)
    assert r4.tolist() == [False] * 5 + [True, True]
    assert Z4 == 4.0
    assert z.tolist() == [5, 5, 4, 4, 4, 3, 1]
    Z2, r2, _ = mechanical_coordination(7, i, j, 2)
    # with k = 2: grain 6 (one contact) is a rattler, grain 5 then keeps 2 contacts and stays
    assert r2.tolist() == [False] * 6 + [True]
    assert_allclose(Z2, (2 * len(core) + 4) / 6)


def test_stress_of_a_compressed_pair_chain():
    # one contact along x between grains at distance r, repulsive force F on j: σ_xx = r F / V
    rij = np.array([[2.0, 0.0, 0.0]])
    fn = np.array([[3.0, 0.0, 0.0]])
    ft = np.array([[0.0, 0.5, 0.0]])
    s = stress_tensor(rij, fn, ft, volume=10.0)
    assert_allclose(s, [[0.6, 0.1, 0], [0, 0, 0], [0, 0, 0]])
    assert_allclose(np.trace(s) / 3, 0.2)
