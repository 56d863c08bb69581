"""One event window of the LS kernel against brute force over all pairs and images."""

import math

import numpy as np
import pytest

from hardpack._ls_collide import pair_time
from hardpack._ls_kernel import OK_COLLISIONS, Search, Window, run_window
from hardpack.generator import SKIN, _capacity, _grid, init


def naive_first_collision(x, v, a, box, sigma, gamma):
    """Earliest collision over every pair and periodic image (O(N²), reference)."""
    n = x.shape[0]
    best = math.inf
    for i in range(n):
        for j in range(i + 1, n):
            for s in np.ndindex(3, 3, 3):
                shift = (np.array(s) - 1) * box
                dr = x[j] + shift - x[i]
                hs = 0.5 * (a[i] + a[j])
                best = min(best, pair_time(*dr, *(v[j] - v[i]), hs * sigma, hs * gamma))
    return best


@pytest.mark.parametrize("n, gamma, size_ratio", [(40, 0.0, None), (60, 0.3, None), (50, 0.1, 2.0)])
def test_first_event_is_the_earliest_pair_collision(n, gamma, size_ratio):
    st = init(n, seed=3, size_ratio=size_ratio, phi_init=0.3)
    ref = naive_first_collision(st.positions, st.velocities, st.diameters, st.box, st.sigma, gamma)
    rs_max = 0.5 * st.diameters.max() * st.sigma * 1.1 + SKIN
    use, nc, clen, nimg = _grid(st.box, 2 * rs_max, n)
    cap = _capacity(st, st.diameters.max() + 2 * SKIN) * 4
    x, v = st.positions.copy(), st.velocities.copy()
    status, t, ncoll, nesc, nstale, vir = run_window(
        x,
        v,
        st.diameters,
        np.arange(st.n),
        st.box,
        Window(st.sigma, gamma, 0.1 / max(gamma, 1e-9), 1, 1 << 40),
        Search(SKIN, cap, use, nc, clen, nimg),
    )
    assert status == OK_COLLISIONS and ncoll == 1
    assert t == pytest.approx(ref, rel=1e-9)


def test_small_box_image_scan_runs_without_overlaps():
    """A 3-sphere box (all-images scan) runs without overlaps."""
    st = init(3, seed=1, phi_init=0.2)
    use, nc, clen, nimg = _grid(st.box, 2 * (0.6 + SKIN), 3)
    assert not use
    x, v = st.positions.copy(), st.velocities.copy()
    status, t, ncoll, *_ = run_window(
        x,
        v,
        st.diameters,
        np.arange(st.n),
        st.box,
        Window(st.sigma, 0.0, math.inf, 2000, 1 << 40),
        Search(SKIN, 64, use, nc, clen, nimg),
    )
    assert ncoll == 2000
    from hardpack.generator import max_overlap

    assert max_overlap(x, 0.5 * st.diameters, st.box) < 1e-12


def test_window_work_is_bounded_by_the_event_budget():
    """A growth rate whose square overflows (γ = 1e200) makes every event time 0 or NaN: no
    collision ever counts, and before the event budget the kernel looped forever (signals
    unanswered).  With ``max_events`` it returns EVENT_LIMIT after that many events."""
    from hardpack._ls_kernel import EVENT_LIMIT

    st = init(50, seed=1)
    gamma = 1e200
    rs_max = 0.5 * st.diameters.max() * st.sigma * 1.01 + SKIN
    use, nc, clen, nimg = _grid(st.box, 2 * rs_max, st.n)
    cap = _capacity(st, st.diameters.max() + 2 * SKIN)
    x, v = st.positions.copy(), st.velocities.copy()
    status, t, ncoll, nesc, nstale, _ = run_window(
        x,
        v,
        st.diameters,
        np.arange(st.n),
        st.box,
        Window(st.sigma, gamma, 0.01 / gamma, 20000, 2000),
        Search(SKIN, cap, use, nc, clen, nimg),
    )
    assert status == EVENT_LIMIT
    assert ncoll + nesc + nstale <= 2000 and ncoll < 20000


def test_window_order_is_only_a_storage_order():
    """``run_window(..., order)`` equals the window run on arrays permuted by ``order`` beforehand,
    with the results put back: the kernel reads and writes through the permutation, bit for bit
    (the driver passes the cell order without copying the particles into it)."""
    st = init(400, seed=5, size_ratio=1.5, phi_init=0.35)
    rs_max = 0.5 * st.diameters.max() * st.sigma * 1.05 + SKIN
    use, nc, clen, nimg = _grid(st.box, 2 * rs_max, st.n)
    assert use
    cap = _capacity(st, st.diameters.max() + 2 * SKIN) * 2
    win = Window(st.sigma, 0.05, 0.5, 20000, 1 << 40)
    search = Search(SKIN, cap, use, nc, clen, nimg)
    order = np.random.default_rng(2).permutation(st.n)
    x, v = st.positions.copy(), st.velocities.copy()
    got = run_window(x, v, st.diameters, order, st.box, win, search)
    xs, vs = st.positions[order], st.velocities[order]
    ref = run_window(xs, vs, st.diameters[order], np.arange(st.n), st.box, win, search)
    assert got[0] == ref[0] and got[2] == ref[2] > 1000
    np.testing.assert_array_equal(x[order], xs)
    np.testing.assert_array_equal(v[order], vs)
