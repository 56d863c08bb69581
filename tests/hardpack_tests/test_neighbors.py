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


# ------------------------------------------------------------------ the input overlap check
def test_check_overlaps_tolerance_and_message():
    """Deeper than MAX_INPUT_OVERLAP (10 %) of the smaller diameter is refused; shallower is accepted."""
    from hardpack.neighbors import MAX_INPUT_OVERLAP, check_overlaps

    box = np.full(3, 10.0)
    radii = np.array([0.5, 0.25, 0.5])
    for depth, ok in ((0.0, True), (0.05, True), (0.099, True), (0.101, False), (0.7, False)):
        # sphere 1 (diameter 0.5, the smaller) overlaps sphere 0 by depth × 0.5
        pos = np.array([[2.0, 2.0, 2.0], [2.0 + 0.75 - depth * 0.5, 2.0, 2.0], [6.0, 6.0, 6.0]])
        if ok:
            assert check_overlaps(pos, radii, box) == pytest.approx(depth, abs=1e-12)
        else:
            with pytest.raises(
                ValueError,
                match=rf"f\.h5: spheres 0 and 1 overlap by {depth:.3g} of the "
                rf"smaller diameter \(1 pair\(s\) beyond the tolerance 0\.1\)",
            ):
                check_overlaps(pos, radii, box, what="f.h5")
    assert MAX_INPUT_OVERLAP == 0.1


def test_check_overlaps_small_box_and_own_image():
    from hardpack.neighbors import check_overlaps

    # a box narrower than two diameters (near_pairs refuses it): brute force over pairs
    pos = np.array([[0.2, 0.2, 0.2], [0.9, 0.2, 0.2]])
    assert check_overlaps(pos, np.array([0.3, 0.3]), np.full(3, 1.5)) == 0.0
    with pytest.raises(ValueError, match="spheres 0 and 1 overlap by 0.3 "):
        check_overlaps(pos, np.array([0.5, 0.5]), np.full(3, 1.5))
    # a sphere wider than the box touches its own image
    with pytest.raises(ValueError, match="sphere 0 overlaps its own periodic image"):
        check_overlaps(pos[:1], np.array([0.6]), np.full(3, 1.0))


def test_check_overlaps_accepts_shipped_and_relaxed_packings(data_small):
    """LS packings (≤ 1e-15) and relaxed ones (≈ 2e-4 at 10 kPa) are far inside the tolerance."""
    from pathlib import Path

    import hardpack
    from hardpack.neighbors import check_overlaps

    relaxed = Path(__file__).resolve().parents[2] / "docs" / "paper-sweep" / "packings" / "rcp_n1000_s1_mu1.h5"
    for path, bound in ((data_small / "ls_n300_s1.h5", 1e-12), (relaxed, 1e-3)):
        p = hardpack.read(path)
        assert check_overlaps(p.positions, p.radii, p.box) < bound
