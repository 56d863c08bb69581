"""Neighbour-shell search: cell grid against the all-images scan, and list symmetry."""

import numpy as np
import pytest

from hardpack._ls_cells import build_lists, cell_index, cell_insert, cell_scan, image_scan
from hardpack.generator import _grid

MIMG, SB = 1, 5  # the kernel's image range and code bits in the cell mode


def build(c, rs, box, use_cells, nc, clen, nimg, cap=256):
    """Every particle's (j, s) set by the cell scan (packed entries) or the all-images scan."""
    n = c.shape[0]
    head = np.full(int(np.prod(nc)), -1, np.int32)
    nxt = np.full(n, -1, np.int32)
    prv = np.full(n, -1, np.int32)
    cell_of = np.full(n, -1, np.int32)
    if use_cells:
        for i in range(n):
            cell_insert(i, cell_index(c, i, nc, clen), head, nxt, prv, cell_of)
    out = []
    for i in range(n):
        if use_cells:
            oe = np.empty((1, cap), np.int32)
            m = cell_scan(i, c, rs, box, nc, clen, head, nxt, SB, MIMG, oe[0])
            assert m >= 0
            out.append(unpack(oe, np.array([m], np.int32), SB, MIMG)[0])
        else:
            oj = np.empty(cap, np.int32)
            os_ = np.empty((cap, 3), np.int8)
            m = image_scan(i, c, rs, box, nimg, oj, os_)
            assert m >= 0
            out.append({(int(oj[k]), tuple(int(s) for s in os_[k])) for k in range(m)})
    return out


def test_cells_match_all_images_and_are_symmetric(rng):
    n = 400
    box = np.array([9.0, 10.0, 11.0])
    c = rng.random((n, 3)) * box
    rs = rng.uniform(0.4, 0.8, n)
    use, nc, clen, nimg = _grid(box, 2 * rs.max(), n)
    assert use
    fast = build(c, rs, box, True, nc, clen, nimg)
    slow = build(c, rs, box, False, nc, clen, np.array([1, 1, 1]))
    assert fast == slow
    for i, nb in enumerate(fast):
        for j, s in nb:
            assert (i, tuple(-x for x in s)) in fast[j]


def test_scans_report_overflow(rng):
    c = rng.random((50, 3)) * 3.0
    rs = np.full(50, 0.8)
    box = np.full(3, 3.0)
    use, nc, clen, nimg = _grid(box, 1.6, 50)
    oj = np.empty(4, np.int32)
    os_ = np.empty((4, 3), np.int8)
    assert image_scan(0, c, rs, box, nimg, oj, os_) == -1
    box = np.full(3, 9.0)
    c = rng.random((400, 3)) * box
    rs = np.full(400, 0.8)
    use, nc, clen, nimg = _grid(box, 1.6, 400)
    assert use
    head = np.full(int(np.prod(nc)), -1, np.int32)
    nxt = np.full(400, -1, np.int32)
    prv = np.full(400, -1, np.int32)
    cell_of = np.full(400, -1, np.int32)
    for i in range(400):
        cell_insert(i, cell_index(c, i, nc, clen), head, nxt, prv, cell_of)
    assert cell_scan(0, c, rs, box, nc, clen, head, nxt, SB, MIMG, np.empty(2, np.int32)) == -1


def unpack(nb, nb_n, sb, mimg):
    """Packed lists → sets of (j, s)."""
    b = 2 * mimg + 1
    out = []
    for i in range(nb.shape[0]):
        s = set()
        for k in range(nb_n[i]):
            e = int(nb[i, k])
            code = e & ((1 << sb) - 1)
            sx, rem = divmod(code, b * b)
            sy, sz = divmod(rem, b)
            s.add((e >> sb, (sx - mimg, sy - mimg, sz - mimg)))
        out.append(s)
    return out


@pytest.mark.parametrize(
    "box, n",
    [
        ((9.0, 10.0, 11.0), 400),  # 5+ cells per direction
        ((4.6, 4.7, 9.0), 120),
    ],
)  # 3 cells in x and y: wrapped pairs
def test_build_lists_gives_every_pair_once_on_both_sides(rng, box, n):
    """The window-start build (each pair of shells tested once, entered in both lists) equals a
    per-particle search, with no duplicate entries."""
    box = np.array(box)
    c = rng.random((n, 3)) * box
    rs = rng.uniform(0.4, 0.75, n)
    use, nc, clen, nimg = _grid(box, 2 * rs.max(), n)
    assert use
    if box[0] < 5:
        assert nc[0] == nc[1] == 3
    per_particle = build(c, rs, box, True, nc, clen, nimg)
    head = np.full(int(np.prod(nc)), -1, np.int32)
    nxt = np.full(n, -1, np.int32)
    prv = np.full(n, -1, np.int32)
    cell_of = np.full(n, -1, np.int32)
    for i in range(n):
        cell_insert(i, cell_index(c, i, nc, clen), head, nxt, prv, cell_of)
    mimg, sb = 1, 5
    nb = np.empty((n, 256), np.int32)
    nb_n = np.zeros(n, np.int32)
    assert build_lists(c, rs, box, nc, clen, head, nxt, nb, nb_n, sb, mimg)
    assert unpack(nb, nb_n, sb, mimg) == per_particle
    assert nb_n.sum() == sum(len(s) for s in per_particle)  # no entry twice
    small = np.empty((n, 2), np.int32)  # a full list is reported
    assert not build_lists(c, rs, box, nc, clen, head, nxt, small, np.zeros(n, np.int32), sb, mimg)
