"""Exact event times for growing spheres against brute-force root finding."""

import math

import numpy as np
import pytest

from hardpack._ls_collide import escape_time, pair_time


def naive_first_contact(dr, dv, S, g, t_max=50.0, steps=200_000):
    """First τ in [0, t_max] with |dr + dv τ| ≤ S + g τ, by scanning and bisection (reference)."""
    f = lambda t: np.linalg.norm(dr + dv * t) - (S + g * t)
    ts = np.linspace(0.0, t_max, steps)
    vals = np.linalg.norm(dr[None, :] + dv[None, :] * ts[:, None], axis=1) - (S + g * ts)
    idx = np.flatnonzero(vals <= 0)
    if idx.size == 0:
        return math.inf
    k = idx[0]
    if k == 0:
        return 0.0
    lo, hi = ts[k - 1], ts[k]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) > 0:
            lo = mid
        else:
            hi = mid
    return hi


@pytest.mark.parametrize("g", [0.0, 0.05, 0.5])
def test_pair_time_matches_bisection(rng, g):
    for _ in range(60):
        dr = rng.normal(size=3)
        dr *= rng.uniform(1.05, 3.0) / np.linalg.norm(dr)
        dv = rng.normal(size=3)
        S = 1.0
        tau = pair_time(*dr, *dv, S, g)
        ref = naive_first_contact(dr, dv, S, g)
        if math.isinf(ref):
            assert math.isinf(tau) or tau > 50.0
        else:
            assert tau == pytest.approx(ref, rel=1e-6, abs=1e-9)
            # at τ the spheres touch exactly
            assert np.linalg.norm(dr + dv * tau) == pytest.approx(S + g * tau, rel=1e-12)


def test_pair_time_separating_and_grazing():
    assert math.isinf(pair_time(2.0, 0, 0, 1.0, 0, 0, 1.0, 0.0))  # moving apart, no growth
    assert pair_time(2.0, 0, 0, 1.0, 0, 0, 1.0, 2.0) > 0  # growth catches up
    assert math.isinf(pair_time(2.0, 0, 0, 0, 1.0, 0, 1.0, 0.0))  # passes by at distance 2
    # round-off overlap, approaching: collide now
    assert pair_time(1.0 - 1e-15, 0, 0, -1.0, 0, 0, 1.0, 0.0) == 0.0


def test_escape_time_reaches_shell_wall(rng):
    for _ in range(50):
        d = rng.normal(size=3) * 0.05
        v = rng.normal(size=3)
        D, g = 0.25, rng.uniform(0, 0.3)
        tau = escape_time(*d, *v, D, g)
        assert 0 < tau < math.inf
        assert np.linalg.norm(d + v * tau) == pytest.approx(D - g * tau, abs=1e-12)
    # a sphere at rest escapes only by growing: τ = D/g for d = 0
    assert escape_time(0, 0, 0, 0, 0, 0, 0.25, 0.5) == pytest.approx(0.5)
