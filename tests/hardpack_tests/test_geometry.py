"""hardpack.geometry: the shared primitives give, bit for bit, what each caller's own copy gave.

The references below are the implementations the primitives replaced (LS start, relaxer
start, the two spatial sorts, the three wraps, the cell grids), with their formulas as they
were (only early loop exits dropped, which change no result); inputs include values on and
one rounding step either side of cell and box edges.
"""

# ruff: noqa: NPY002  (the references use numba's legacy generator, as the code they stand for did)

import math
import subprocess
import sys

import numpy as np
import pytest
from numba import njit

from hardpack import geometry as G
from hardpack._ls_place import rsa_place as ls_rsa_place
from relax._kernels_init import rsa_fill


# ------------------------------------------------------------------ references (the replaced code)
@njit
def ref_ls_rsa(radii, box, seed, max_trials):
    np.random.seed(seed)
    n = radii.shape[0]
    pos = np.zeros((n, 3))
    order = np.argsort(-radii, kind="mergesort")
    dmax = 2.0 * radii.max()
    nc = np.empty(3, np.int64)
    clen = np.empty(3)
    for d in range(3):
        k = int(math.floor(box[d] / dmax))
        k = min(max(k, 1), 512)
        nc[d] = k
        clen[d] = box[d] / k
    use_cells = nc[0] >= 3 and nc[1] >= 3 and nc[2] >= 3
    head = np.full(nc[0] * nc[1] * nc[2], -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    placed = 0
    for q in range(n):
        i = order[q]
        ri = radii[i]
        ok = False
        for _ in range(max_trials):
            px = np.random.random() * box[0]
            py = np.random.random() * box[1]
            pz = np.random.random() * box[2]
            free = True
            if use_cells:
                cx = min(int(px / clen[0]), nc[0] - 1)
                cy = min(int(py / clen[1]), nc[1] - 1)
                cz = min(int(pz / clen[2]), nc[2] - 1)
                for ddx in range(-1, 2):
                    for ddy in range(-1, 2):
                        for ddz in range(-1, 2):
                            x = (cx + ddx) % nc[0]
                            y = (cy + ddy) % nc[1]
                            z = (cz + ddz) % nc[2]
                            j = head[(x * nc[1] + y) * nc[2] + z]
                            while j >= 0:
                                dx = pos[j, 0] - px
                                dy = pos[j, 1] - py
                                dz = pos[j, 2] - pz
                                dx -= box[0] * round(dx / box[0])
                                dy -= box[1] * round(dy / box[1])
                                dz -= box[2] * round(dz / box[2])
                                s = radii[j] + ri
                                if dx * dx + dy * dy + dz * dz < s * s:
                                    free = False
                                j = nxt[j]
            else:
                for qq in range(q):
                    j = order[qq]
                    s = radii[j] + ri
                    for sx in range(-2, 3):
                        for sy in range(-2, 3):
                            for sz in range(-2, 3):
                                dx = pos[j, 0] + sx * box[0] - px
                                dy = pos[j, 1] + sy * box[1] - py
                                dz = pos[j, 2] + sz * box[2] - pz
                                if dx * dx + dy * dy + dz * dz < s * s:
                                    free = False
                if 2.0 * ri >= box.min():
                    free = False
            if free:
                ok = True
                pos[i, 0] = px
                pos[i, 1] = py
                pos[i, 2] = pz
                if use_cells:
                    cell = (min(int(px / clen[0]), nc[0] - 1) * nc[1] + min(int(py / clen[1]), nc[1] - 1)) * nc[
                        2
                    ] + min(int(pz / clen[2]), nc[2] - 1)
                    nxt[i] = head[cell]
                    head[cell] = i
                break
        if not ok:
            return pos, placed
        placed += 1
    return pos, placed


@njit
def _ref_overlaps(j, placed, out, p, R, box, periodic):
    d2 = 0.0
    for d in range(3):
        dd = out[j, d] - p[d]
        if periodic[d]:
            dd -= box[d] * np.round(dd / box[d])
        d2 += dd * dd
    s = R[j] + R[placed]
    return d2 < s * s


@njit
def ref_rsa_fill(R, box, periodic, zlo, zhi, seed, max_attempts, out):
    np.random.seed(seed)
    n = R.shape[0]
    cut = 2.0 * R.max()
    nc = np.empty(3, np.int64)
    for d in range(3):
        nc[d] = max(1, int(box[d] / cut))
    head = np.full(nc[0] * nc[1] * nc[2], -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    placed = 0
    attempts = 0
    p = np.empty(3)
    c = np.empty(3, np.int64)
    small = nc[0] < 3 or nc[1] < 3 or nc[2] < 3
    while placed < n and attempts < max_attempts:
        attempts += 1
        for d in range(3):
            if periodic[d]:
                p[d] = np.random.random() * box[d]
            else:
                p[d] = zlo + np.random.random() * (zhi - zlo)
            c[d] = min(nc[d] - 1, max(0, int(p[d] / box[d] * nc[d])))
        ok = True
        if small:
            for j in range(placed):
                if _ref_overlaps(j, placed, out, p, R, box, periodic):
                    ok = False
        else:
            for a in range(-1, 2):
                for b in range(-1, 2):
                    for e in range(-1, 2):
                        ce = c[2] + e
                        if (not periodic[2]) and (ce < 0 or ce >= nc[2]):
                            continue
                        j = head[(((c[0] + a) % nc[0]) * nc[1] + (c[1] + b) % nc[1]) * nc[2] + ce % nc[2]]
                        while j >= 0:
                            if _ref_overlaps(j, placed, out, p, R, box, periodic):
                                ok = False
                            j = nxt[j]
        if ok:
            for d in range(3):
                out[placed, d] = p[d]
            cc = (c[0] * nc[1] + c[1]) * nc[2] + c[2]
            nxt[placed] = head[cc]
            head[cc] = placed
            placed += 1
    return placed


@njit
def ref_ls_wrap(x, box):
    for i in range(x.shape[0]):
        for d in range(3):
            L = box[d]
            if x[i, d] < 0.0 or x[i, d] >= L:
                x[i, d] -= L * math.floor(x[i, d] / L)
                if x[i, d] >= L or x[i, d] < 0.0:
                    x[i, d] = 0.0


@njit
def ref_relax_wrap(x, box, periodic, out):
    for i in range(x.shape[0]):
        for d in range(3):
            v = x[i, d]
            if periodic[d]:
                L = box[d]
                v = v - L * np.floor(v / L)
                if v >= L:
                    v = 0.0
            out[i, d] = v


@njit
def apply_wrap_coord(x, box):
    for i in range(x.shape[0]):
        for d in range(3):
            x[i, d] = G.wrap_coord(x[i, d], box[d])


def ref_relax_order(positions, radii, box):
    d = 2.0 * float(np.max(radii))
    nc = np.maximum(1, (np.asarray(box) / d).astype(np.int64))
    c = np.clip((np.mod(positions, box) / box * nc).astype(np.int64), 0, nc - 1)
    key = (c[:, 0] * nc[1] + c[:, 1]) * nc[2] + c[:, 2]
    return np.argsort(key, kind="stable").astype(np.int64)


def ref_ls_grid(box, cell_min, n):
    nc = np.maximum(np.floor(box / cell_min).astype(np.int64), 1)
    while np.prod(nc) > max(27, 8 * n):
        nc = np.maximum(nc // 2, 1)
    return nc


def ref_ls_order(pos, box, nc):
    g = np.minimum((pos / (box / nc)).astype(np.int64), nc - 1)
    key = (g[:, 0] * nc[1] + g[:, 1]) * nc[2] + g[:, 2]
    return np.argsort(key, kind="stable")


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def edge_positions(box, nc, rng, n_random=2000):
    """Random positions plus coordinates on every cell edge and one rounding step either side."""
    cols = []
    for d in range(3):
        edges = np.arange(nc[d] + 1) * (box[d] / nc[d])
        edges = np.concatenate([edges, edges * (1.0 / nc[d]) * nc[d]])
        near = np.concatenate([edges, np.nextafter(edges, -np.inf), np.nextafter(edges, np.inf)])
        near = np.clip(near, 0.0, np.nextafter(box[d], 0.0))
        cols.append(np.concatenate([rng.uniform(0, box[d], n_random), rng.permutation(np.resize(near, n_random))]))
    return np.stack(cols, axis=1)


# ------------------------------------------------------------------ random sequential addition
@pytest.mark.parametrize(
    "n, phi, trials, poly",
    [
        (400, 0.30, 100000, True),  # cells
        (3, 0.15, 100000, False),  # under three cells wide: every image tested
        (8, 0.05, 100000, True),
        (200, 0.50, 2000, False),  # beyond jamming: stops early
    ],
)
def test_ls_rsa_matches_reference(n, phi, trials, poly, rng):
    radii = rng.uniform(0.3, 0.7, n) if poly else np.full(n, 0.5)
    box = np.array([1.0, 1.3, 0.8]) * (np.pi * 4 / 3 * np.sum(radii**3) / 0.3 / 1.04) ** (1 / 3)
    box *= (0.3 / phi) ** (1 / 3)
    pos, placed = ls_rsa_place(radii, box, 7, trials)
    ref, ref_placed = ref_ls_rsa(radii, box, 7, trials)
    assert placed == ref_placed
    np.testing.assert_array_equal(bits(pos), bits(ref))


@pytest.mark.parametrize(
    "n, phi, walls, budget",
    [
        (400, 0.30, False, 10**7),
        (400, 0.30, True, 10**7),
        (5, 0.10, False, 10**7),  # small box: nearest image of every grain
        (5, 0.05, True, 10**7),
        (300, 0.42, True, 3000),  # budget runs out
    ],
)
def test_relax_rsa_matches_reference(n, phi, walls, budget):
    radius = 0.5
    vol = n * 4.0 / 3.0 * math.pi * radius**3 / phi
    lx = (vol / 1.5) ** (1.0 / 3.0)
    box = np.array([lx, lx, 1.5 * lx])
    R = np.full(n, radius)
    periodic = np.array([True, True, not walls])
    zlo, zhi = (radius, box[2] - radius) if walls else (0.0, box[2])
    out, ref = np.zeros((n, 3)), np.zeros((n, 3))
    placed = rsa_fill(R, box, periodic, zlo, zhi, 3, budget, out)
    assert placed == ref_rsa_fill(R, box, periodic, zlo, zhi, 3, budget, ref)
    np.testing.assert_array_equal(bits(out), bits(ref))
    if walls:
        assert out[:placed, 2].min() >= zlo and out[:placed, 2].max() <= zhi


def test_rsa_place_rejects_an_unknown_rule():
    with pytest.raises(ValueError, match="rule"):
        G.rsa_place(np.full(4, 0.5), np.full(3, 5.0), seed=1, rule="round")


# ------------------------------------------------------------------ spatial sorts and grids
def test_relax_spatial_order_matches_reference(rng):
    from relax.engine import spatial_order

    radii = rng.uniform(0.4, 0.5, 4000)
    box = np.array([13.0, 17.3, 9.1])
    nc = np.maximum(1, (box / (2 * radii.max())).astype(np.int64))
    pos = edge_positions(box, nc, rng)
    pos[:50] += box * rng.integers(-3, 4, (50, 3))  # unwrapped grains
    pos[50:60] = -1e-17  # np.mod gives L: clamped into the last cell
    np.testing.assert_array_equal(spatial_order(pos, radii, box), ref_relax_order(pos, radii, box))


def test_ls_spatial_order_matches_reference(rng):
    box = np.array([11.0, 7.7, 9.3]) * 1.01
    nc = G.cell_counts(box, 1.0 * (1 + 1e-9), max(27, 8 * 4000))
    pos = edge_positions(box, nc, rng)
    order = G.spatial_order(pos, box, nc, rule="length")
    np.testing.assert_array_equal(order, ref_ls_order(pos, box, nc))
    # the two rules do differ on some edge: why each caller names its own
    frac = G.cell_coords(pos, box, nc, "fraction")
    assert np.any(frac != G.cell_coords(pos, box, nc, "length"))


@pytest.mark.parametrize("n", [10, 300, 10**4])
def test_cell_counts_match_ls_grid(n, rng):
    for _ in range(20):
        box = rng.uniform(2.0, 60.0, 3)
        cell = rng.uniform(0.9, 1.5)
        np.testing.assert_array_equal(G.cell_counts(box, cell, max(27, 8 * n)), ref_ls_grid(box, cell, n))
        nb = G.grid_counts(box, cell, G.NO_CAP)
        np.testing.assert_array_equal(nb, G.cell_counts(box, cell))
        assert np.all(G.grid_counts(box, cell, 4) <= 4)


def test_cell_list_bins_by_the_fraction_rule(rng):
    box = np.array([10.0, 7.0, 5.0])
    nc = G.grid_counts(box, 1.1, G.NO_CAP)
    x = edge_positions(box, nc, rng, 500)
    x[0] = [-1e-300, 10.0, 5.0]  # clamped into the edge cells
    head, nxt, cidx = G.cell_list(x, box, nc)
    np.testing.assert_array_equal(cidx, G.cell_coords(x, box, nc, "fraction"))
    seen = np.zeros(x.shape[0], int)
    for c, j in enumerate(head):
        while j >= 0:
            assert (cidx[j, 0] * nc[1] + cidx[j, 1]) * nc[2] + cidx[j, 2] == c
            seen[j] += 1
            j = nxt[j]
    assert np.all(seen == 1)


# ------------------------------------------------------------------ wraps
def wrap_inputs(box, rng):
    L = box[0]
    special = [
        -1e-17,
        -0.0,
        0.0,
        L,
        np.nextafter(L, 0),
        np.nextafter(L, 2 * L),
        -L,
        -3 * L - 1e-15,
        2 * L,
        7 * L + 1e-13,
        -1e-300,
        1e5 * L + 0.3,
        -np.nextafter(L, 0),
    ]
    x = np.concatenate([rng.uniform(-3 * L, 4 * L, 3000), special])
    return np.stack([x, x[::-1] * (box[1] / L), rng.permutation(x) * (box[2] / L)], axis=1)


def test_wrap_coord_is_the_ls_wrap(rng):
    box = np.array([3.7, 1.0, 10.0 / 3.0])
    x = wrap_inputs(box, rng)
    a, b = x.copy(), x.copy()
    apply_wrap_coord(a, box)
    ref_ls_wrap(b, box)
    np.testing.assert_array_equal(bits(a), bits(b))
    assert np.all((a >= 0) & (a < box))


def test_wrap_into_is_the_relax_wrap(rng):
    box = np.array([3.7, 1.0, 10.0 / 3.0])
    x = wrap_inputs(box, rng)
    for periodic in ([True, True, True], [True, False, True]):
        periodic = np.array(periodic)
        ref, out, par = np.empty_like(x), np.empty_like(x), np.empty_like(x)
        ref_relax_wrap(x, box, periodic, ref)
        G.wrap_into(x, box, periodic, out)
        G.wrap_into_par(x, box, periodic, par)
        # Equal to the reference formula up to the rounding of L * floor(v / L): numba compiles a
        # kernel the first time it is called, and when that first call comes from a kernel built
        # with JIT_FAST (relax's chunk) the subtraction is fused into one multiply-add, and that
        # machine code is what the cache keeps.  The difference is below ε|v| (the product's
        # rounding); relax uses the wrapped copy only to bin grains into cells for its neighbour
        # list, whose skin absorbs it, and its runs are bit-identical across thread counts
        # (tests/relax_tests/test_relax_threads.py, benchmarks/bit_identity.py).
        tol = 4 * np.finfo(float).eps * np.abs(x).max()
        for got in (out, par):
            np.testing.assert_allclose(got, ref, rtol=0, atol=tol)
            assert np.all(got[:, periodic] >= 0) and np.all(got[:, periodic] < box[periodic])
        inside = np.all((x >= 0) & (x < box), axis=1)  # every axis inside [0, L)
        np.testing.assert_array_equal(out[inside], x[inside])  # nothing to wrap: the same values


def test_numpy_wrap_and_minimum_image(rng):
    box = np.array([1.0, 2.0, 3.0])
    p = G.wrap(np.array([[-1e-17, 2.0, 3.0 + 1e-12]]), box)
    assert np.all(p >= 0) and np.all(p < box)
    dr = rng.uniform(-10, 10, (100, 3))
    m = G.minimum_image(dr, box)
    assert np.all(np.abs(m) <= box / 2)
    from hardpack import box as B

    assert B.wrap is G.wrap and B.minimum_image is G.minimum_image


def test_importing_hardpack_does_not_load_numba():
    code = (
        "import sys, hardpack, hardpack.geometry, hardpack.box; "
        "assert 'numba' not in sys.modules; hardpack.geometry.wrap_coord; assert 'numba' in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# ------------------------------------------------------------------ Python-side helpers
TOML = """\
top = 1
sweep.n = [100]

[relax]
options = {max_stepz = 10, "b" = 2}
rcp_scene = 'a.toml'

[ effects.hertz ]  # a comment
damping = "restitution"

[effects.friction]
mu.value = 0.5

[[runs]]
n = 3
"""


@pytest.mark.parametrize(
    "dotted, anywhere, line",
    [
        ("top", False, 1),
        ("sweep.n", False, 2),  # dotted key at the top level
        ("relax", False, 4),
        ("relax.options", False, 5),
        ("relax.options.max_stepz", False, 5),  # inside an inline table
        ("relax.options.b", False, 5),
        ("relax.rcp_scene", False, 6),
        ("effects", False, 8),  # a table made of sub-tables: its first header
        ("effects.hertz", False, 8),
        ("effects.hertz.damping", False, 9),
        ("effects.friction.mu", False, 12),  # mu.value = ...
        ("runs.n", False, 15),
        ("relax.damping", False, None),  # in another table: not found ...
        ("relax.damping", True, 9),  # ... unless any table will do
        ("nosuch", True, None),
    ],
)
def test_toml_line(dotted, anywhere, line):
    from hardpack.validate import toml_line

    assert toml_line(TOML, dotted, anywhere=anywhere) == line


def test_check_positive():
    from hardpack.validate import check_positive

    assert check_positive("x", "2.5") == 2.5
    assert check_positive("x", 0, allow_zero=True) == 0.0
    assert check_positive("x", None, allow_none=True) is None
    for bad, err in (
        (0, ValueError),
        (-1, ValueError),
        (np.nan, ValueError),
        (np.inf, ValueError),
        ("a", TypeError),
        (None, TypeError),
    ):
        with pytest.raises(err, match="x: "):
            check_positive("x", bad)


@pytest.mark.parametrize("rule", ["fraction", "length"])
def test_counting_sort_equals_the_stable_key_sort(rule, rng, monkeypatch):
    """``spatial_order``'s counting sort gives the stable argsort of the cell keys, ties in input
    order, also for coordinates outside the box (clamped) and many particles per cell."""
    box = np.array([5.0, 6.5, 4.2])
    nc = np.array([4, 7, 3])
    pos = rng.uniform(-1.0, 1.0, (3000, 3)) * box * 1.2  # outside [0, L) on both sides
    pos[:200] = pos[0]  # ties
    got = G.spatial_order(pos, box, nc, rule)
    monkeypatch.setattr(G, "MAX_SORT_CELLS", 0)  # the key sort
    np.testing.assert_array_equal(got, G.spatial_order(pos, box, nc, rule))
    where = np.argsort(got)  # the slot of each input particle
    np.testing.assert_array_equal(np.diff(where[:200]), 1)  # the ties sit together, in input order
