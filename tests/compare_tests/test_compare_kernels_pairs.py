"""compare._kernels_pairs through compare.gz.scan_pairs: the fused g_z pair scan against
the reference (hardpack.near_pairs + sorted gaps), bit for bit, and independent of threads."""

import math

import numba
import numpy as np
import pytest

from compare.gz import GZ, gz_from_counts, gz_from_gaps, scan_pairs
from hardpack import Packing, near_pairs
from hardpack.neighbors import naive_near_pairs

TOL = 1e-6


def lattice_fcc(n_cells, radius=None):
    """FCC crystal, n_cells³ cubic cells of side 1 (touching spheres unless ``radius`` is given)."""
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    g = np.array([[i, j, k] for i in range(n_cells) for j in range(n_cells) for k in range(n_cells)], float)
    r = 1.0 / (2.0 * math.sqrt(2.0)) if radius is None else radius
    return Packing((g[:, None] + basis[None]).reshape(-1, 3), r, float(n_cells))


def random_packing(rng, n, box, r_lo, r_hi):
    box = np.asarray(box, float)
    return Packing(rng.uniform(0, 1, (n, 3)) * box, rng.uniform(r_lo, r_hi, n), box)


def reference(p, max_gap, near_gap, dr):
    """hardpack.near_pairs, then the sorted-gap counts of gz_from_gaps."""
    i, j, gap, _ = near_pairs(p.positions, p.radii, p.box, max_gap)
    sg = np.sort(gap)
    hi = np.searchsorted(sg, dr + TOL, side="right")
    lo = np.searchsorted(sg, dr - 1.0, side="left")
    keep = gap <= near_gap
    return hi, lo, i[keep], j[keep], gap[keep], sg


def assert_same(p, max_gap=1.2 + 2 * TOL, near_gap=0.04, dr=np.linspace(0.0, 1.2, 601)):
    hi, lo, i, j, gap, sg = reference(p, max_gap, near_gap, dr)
    s = scan_pairs(p.positions, p.radii, p.box, max_gap, near_gap, dr + TOL, dr - 1.0)
    assert np.array_equal(s.hi, hi) and np.array_equal(s.lo, lo)
    assert np.array_equal(s.i, i) and np.array_equal(s.j, j)
    assert np.array_equal(s.gap, gap)  # the same bits, not just close
    assert s.n_pairs == sg.size and (s.min_gap == sg[0] if sg.size else s.min_gap == math.inf)
    assert np.array_equal(gz_from_counts(s.hi, s.lo, p.n, dr), gz_from_gaps(sg, p.n, dr, TOL))
    return s


def test_jammed_like_random_polydisperse(rng):
    # dense random, 2:1 radius spread, non-cubic box with 3+ cells in every direction
    p = random_packing(rng, 3000, [14.0, 15.5, 13.0], 0.25, 0.5)
    s = assert_same(p)
    assert s.i.size > 0 and np.all(s.i < s.j)


def test_fcc_degenerate_distances():
    # every nearest-neighbour gap is the same number: exact ties with the grid thresholds at Δr = 0
    p = lattice_fcc(5)
    s = assert_same(p)
    assert s.i.size == 6 * p.n  # 12 touching neighbours, each pair once
    assert_same(lattice_fcc(5, radius=0.35), max_gap=0.5, near_gap=0.2, dr=np.linspace(0, 0.49, 50))


@pytest.mark.parametrize("box", [[4.9, 4.9, 4.9], [4.6, 7.0, 9.5]])
def test_small_boxes_two_cells(rng, box):
    # box just over twice the reach 2(1 + 1.2)·R_max: 2 cells per direction (each neighbour cell once)
    p = random_packing(rng, 120, box, 0.2, 0.5)
    assert_same(p, max_gap=1.2 + 2 * TOL)
    assert_same(p, max_gap=0.3, near_gap=0.3, dr=np.linspace(0.0, 0.3, 31))


def test_naive_reference_and_too_small_box(rng):
    p = random_packing(rng, 80, [6.0, 6.0, 6.0], 0.3, 0.45)
    s = scan_pairs(p.positions, p.radii, p.box, 0.2, 0.2, [0.2], [-0.8])
    i, j, g = naive_near_pairs(p.positions, p.radii, p.box, 0.2)
    assert np.array_equal(s.i, i) and np.array_equal(s.j, j)
    np.testing.assert_allclose(s.gap, g, rtol=0, atol=1e-14)  # naive sums r² in another order
    with pytest.raises(ValueError, match="more than half the smallest box length"):
        scan_pairs(p.positions, p.radii, p.box, 3.0, 0.04, [0.0], [-1.0])
    with pytest.raises(ValueError, match="non-decreasing"):
        scan_pairs(p.positions, p.radii, p.box, 0.2, 0.04, [0.1, 0.0], [0.0, 0.0])


def test_thread_count_does_not_change_results(rng):
    p = random_packing(rng, 4000, [15.0, 15.0, 15.0], 0.3, 0.5)
    dr = np.linspace(0.0, 1.2, 601)
    old = numba.get_num_threads()
    out = []
    try:
        for t in (1, numba.config.NUMBA_NUM_THREADS):
            numba.set_num_threads(t)
            out.append(scan_pairs(p.positions, p.radii, p.box, 1.2 + 2 * TOL, 0.04, dr + TOL, dr - 1.0))
    finally:
        numba.set_num_threads(old)
    a, b = out
    for name in ("hi", "lo", "i", "j", "gap"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert (a.n_pairs, a.min_gap) == (b.n_pairs, b.min_gap)


def test_gz_from_counts_and_exact_at(rng):
    p = random_packing(rng, 1500, [11.0, 11.0, 11.0], 0.3, 0.45)
    g = GZ(dr_max=1.0, n_points=101, contact_tol=TOL)
    dr = np.linspace(0.0, g.dr_max, g.n_points)
    s = scan_pairs(p.positions, p.radii, p.box, 1.0 + 2 * TOL, 0.04, dr + TOL, dr - 1.0)
    a = GZ(dr_max=1.0, n_points=101, contact_tol=TOL).compute(p, counts=(s.hi, s.lo))
    b = GZ(dr_max=1.0, n_points=101, contact_tol=TOL).compute(p)
    assert np.array_equal(a.gz, b.gz)
    assert a.at(0.0371) == b.at(0.0371)  # off the grid: gaps recomputed on demand
    with pytest.raises(ValueError, match="shape"):
        GZ(n_points=11).compute(p, counts=(s.hi, s.lo))
