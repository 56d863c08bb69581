"""compare._kernels_voronoi against a brute-force ray/plane reference."""

import numpy as np
from numpy.testing import assert_allclose

from compare._kernels_voronoi import cell_volumes, ray_lengths


def naive_ray(vectors, s):
    """min over j with ŝ·r_ij > 0 of r_ij / (2 ŝ·r̂_ij) — Eq. (vor1) written literally."""
    best = np.inf
    for v in vectors:
        r = np.linalg.norm(v)
        c = s @ v / r
        if c > 0:
            best = min(best, r / (2 * c))
    return best


def test_ray_lengths_match_naive(rng):
    n, m = 7, 20
    vecs = [rng.normal(size=(m, 3)) for _ in range(n)]
    start = np.arange(0, (n + 1) * m, m, dtype=np.int64)
    allv = np.concatenate(vecs)
    dist = np.linalg.norm(allv, axis=1)
    unit = allv / dist[:, None]
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    got = ray_lengths(start, unit, 0.5 * dist, dirs)
    want = [naive_ray(vecs[i], dirs[i]) for i in range(n)]
    assert_allclose(got, want, rtol=1e-14)


def test_cube_cell_volume_and_open_cell():
    # six neighbours at ±e_k (distance 2): the cell is the cube [-1, 1]³, volume 8
    v = np.vstack([np.eye(3) * 2, -np.eye(3) * 2])
    start = np.array([0, 6, 9], dtype=np.int64)  # particle 1 has only three planes: open cell
    allv = np.vstack([v, np.eye(3) * 2])
    dist = np.linalg.norm(allv, axis=1)
    k = 20000
    g = np.random.default_rng(1).normal(size=(k, 3))
    dirs = g / np.linalg.norm(g, axis=1)[:, None]
    vol, reach = cell_volumes(start, allv / dist[:, None], 0.5 * dist, dirs, np.full(k, 4 * np.pi / k))
    assert abs(vol[0] - 8.0) < 0.2  # Monte-Carlo directions: ~1 % error
    assert reach[0] <= np.sqrt(3) + 1e-12  # farthest point of the cube: its corner
    assert np.isinf(vol[1])  # the kernel flags an unbounded cell


def test_halfspace_volumes_match_qhull(rng):
    from compare._kernels_voronoi import halfspace_volumes
    from compare.voronoi import Voronoi, _csr_from_pairs, naive_halfspace_volumes
    from hardpack import Packing

    n, L = 200, 5.0
    p = Packing(rng.uniform(0, L, (n, 3)), 0.2, L)
    v = Voronoi(refine=False).compute(p)
    i, vec = v.neighbor_i, v.neighbor_vectors
    start, unit, off = _csr_from_pairs(n, i, vec)
    got = halfspace_volumes(start, unit, off, 1e-9)
    assert_allclose(got, naive_halfspace_volumes(n, i, vec), rtol=1e-11)
    # a repeated plane is skipped, not counted twice
    start2, unit2, off2 = _csr_from_pairs(n, np.concatenate([i, i[:1]]), np.vstack([vec, vec[:1]]))
    assert_allclose(halfspace_volumes(start2, unit2, off2, 1e-9), got, rtol=1e-11)
    # too few planes: flagged
    assert np.isnan(halfspace_volumes(np.array([0, 3]), unit[:3], off[:3], 1e-9)[0])


def _planes(rng, n=400):
    from compare.voronoi import Voronoi
    from hardpack import Packing

    p = Packing(rng.uniform(0, 7, (n, 3)), 0.3, 7.0)
    return p, Voronoi(refine=False).compute(p)


def test_parallel_kernels_equal_serial_references_bit_for_bit(rng):
    # the direction-vectorised, parallel quadrature and the two-sided refinement give the same bits
    # as the serial kernels on the explicit arrays they replace
    from compare._kernels_voronoi import (
        csr_order,
        halfspace_volumes,
        halfspace_volumes_both,
        naive_cell_volumes,
        plane_rows,
    )
    from compare.voronoi import _csr_from_pairs, fibonacci_directions

    p, vor = _planes(rng)
    i, j, vec = vor.neighbor_i, vor.neighbor_j, vor.neighbor_vectors
    start, unit, off = _csr_from_pairs(p.n, i, vec)
    dist = np.sqrt(np.einsum("ij,ij->i", vec, vec))
    order = np.argsort(i, kind="stable")
    assert np.array_equal(unit, vec[order] / dist[order, None]) and np.array_equal(off, 0.5 * dist[order])
    dirs, w = fibonacci_directions(400, seed=3)
    for got, ref in zip(cell_volumes(start, unit, off, dirs, w), naive_cell_volumes(start, unit, off, dirs, w)):
        assert np.array_equal(got, ref)
    s2, u2, o2 = _csr_from_pairs(p.n, np.concatenate([i, j]), np.concatenate([vec, -vec]))
    _, perm = csr_order(p.n, i)
    row = np.empty_like(perm)
    row[perm] = np.arange(row.size)
    rstart, rperm = csr_order(p.n, j)
    assert np.array_equal(rperm, np.argsort(j, kind="stable"))
    both = halfspace_volumes_both(start, unit, off, rstart, row[rperm], 1e-9)
    assert np.array_equal(both, halfspace_volumes(s2, u2, o2, 1e-9))
    assert_allclose(both.sum(), p.volume, rtol=1e-10)
    assert np.array_equal(plane_rows(vec, perm)[0], unit)


def test_face_vectors_match_numpy(rng):
    from compare._kernels_voronoi import face_vectors

    p, vor = _planes(rng, 200)
    i, j = vor.neighbor_i, vor.neighbor_j
    raw = (vor.neighbor_vectors + rng.normal(scale=1e-6, size=vor.neighbor_vectors.shape)).astype(np.float32)
    d0 = p.positions[j] - p.positions[i]
    want = d0 + p.box * np.round((np.array(raw, dtype=np.float64) * 1.25 - d0) / p.box)
    assert np.array_equal(face_vectors(p.positions, p.box, i, j, raw, 1.25), want)
