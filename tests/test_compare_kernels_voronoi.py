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
    start = np.array([0, 6, 9], dtype=np.int64)        # particle 1 has only three planes: open cell
    allv = np.vstack([v, np.eye(3) * 2])
    dist = np.linalg.norm(allv, axis=1)
    k = 20000
    g = np.random.default_rng(1).normal(size=(k, 3))
    dirs = g / np.linalg.norm(g, axis=1)[:, None]
    vol, reach = cell_volumes(start, allv / dist[:, None], 0.5 * dist, dirs, np.full(k, 4 * np.pi / k))
    assert abs(vol[0] - 8.0) < 0.2                     # Monte-Carlo directions: ~1 % error
    assert reach[0] <= np.sqrt(3) + 1e-12              # farthest point of the cube: its corner
    assert np.isinf(vol[1])                            # the kernel flags an unbounded cell


def test_halfspace_volumes_match_qhull(rng):
    from hardpack import Packing
    from compare._kernels_voronoi import halfspace_volumes
    from compare.voronoi import Voronoi, _csr_from_pairs, naive_halfspace_volumes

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
