import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from hardpack.neighbors import naive_near_pairs, near_pairs


@pytest.mark.parametrize("relative", [True, False])
def test_matches_brute_force_polydisperse(rng, relative):
    n = 300
    box = np.array([6.0, 7.0, 8.0])
    pos = rng.uniform(0, 1, (n, 3)) * box
    radii = rng.uniform(0.2, 0.6, n)
    i, j, gap, rij = near_pairs(pos, radii, box, 0.1, relative=relative)
    ni, nj, ngap = naive_near_pairs(pos, radii, box, 0.1, relative=relative)
    assert_array_equal(i, ni)
    assert_array_equal(j, nj)
    assert_allclose(gap, ngap, rtol=1e-12, atol=1e-14)
    assert np.all(i < j)


def test_pair_across_the_boundary():
    box = np.array([10.0, 10.0, 10.0])
    pos = np.array([[0.01, 5, 5], [9.99 - 1.0, 5, 5]])  # centre distance 1.02 through x = 0
    i, j, gap, rij = near_pairs(pos, np.array([0.5, 0.5]), box, 0.05)
    assert_array_equal(i, [0]) and assert_array_equal(j, [1])
    assert_allclose(gap, [0.02], rtol=1e-12)
    assert_allclose(rij, [[-1.02, 0, 0]], atol=1e-12)


def test_box_too_small_is_a_clear_error():
    with pytest.raises(ValueError, match="more than half the smallest box length"):
        near_pairs(np.zeros((2, 3)), np.array([1.0, 1.0]), np.array([3.0, 3.0, 3.0]), 0.1)


def test_fewer_than_two_particles():
    i, j, gap, rij = near_pairs(np.zeros((1, 3)), np.array([0.5]), np.array([5.0, 5.0, 5.0]), 0.1)
    assert i.size == j.size == gap.size == 0 and rij.shape == (0, 3)
