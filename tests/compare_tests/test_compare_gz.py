"""compare.gz: Eq. (dgz) against a literal implementation, FCC shells, polydisperse generalisation."""

import math

import numpy as np
import pytest
from helpers import fcc
from numpy.testing import assert_allclose

from compare.gz import GZ, gz_from_gaps
from hardpack import Packing
from hardpack.box import minimum_image


def naive_gz_mono(packing, dr):
    """Eq. (dgz) literally: (1/N)(R²/r²) Σ_i Σ_j≠i Θ(r_ij/(r−R) − 1) Θ((r+R)/r_ij − 1), r = R(1 + 2Δr).

    Θ(0) = 1 (touching pairs count); r = R (Δr = 0) makes the first Θ always 1.
    """
    R = packing.radii[0]
    r = R * (1 + 2 * dr)
    n = packing.n
    total = 0
    for i in range(n):
        d = minimum_image(packing.positions - packing.positions[i], packing.box)
        rij = np.linalg.norm(d, axis=1)
        rij = rij[np.arange(n) != i]
        first = np.ones_like(rij, bool) if r == R else rij / (r - R) - 1 >= 0
        second = (r + R) / rij - 1 >= -1e-12
        total += np.sum(first & second)
    return (R / r) ** 2 * total / n


def test_matches_literal_equation(rng):
    n, L = 120, 6.0
    p = Packing(rng.uniform(0, L, (n, 3)), 0.4, L)
    gz = GZ(dr_max=1.2, n_points=13, contact_tol=0.0).compute(p)
    want = [naive_gz_mono(p, d) for d in gz.dr]
    assert_allclose(gz.gz, want, rtol=1e-12)


def test_fcc_shells():
    # FCC with touching spheres: neighbour shells at r/σ = 1, √2, √3, 2 with 12, 6, 24, 12 members.
    # With h = r/σ − 1, (1 + 2Δr)² g_z counts shells with Δr − 1 ≤ h ≤ Δr.
    p = fcc(4, 1.0)
    gz = GZ(dr_max=1.2, n_points=1201).compute(p)
    count = np.rint(gz.gz * (1 + 2 * gz.dr) ** 2)
    s2, s3 = math.sqrt(2) - 1, math.sqrt(3) - 1
    d = gz.dr
    expect = np.select([d < s2, d < s3, d < 1.0], [12, 18, 42], 42)  # above Δr = 1 the first shell leaves
    edge = (np.abs(d - s2) < 1e-9) | (np.abs(d - s3) < 1e-9) | (np.abs(d - 1.0) < 1e-9)
    count, expect = count[~edge], expect[~edge]
    assert_allclose(count, expect)
    assert gz.at(0.0) == pytest.approx(12.0)
    assert gz.at(0.04) == pytest.approx(12.0 / 1.08**2)


def test_polydisperse_reduces_and_scales(rng):
    n, L = 150, 6.0
    pos = rng.uniform(0, L, (n, 3))
    radii = rng.uniform(0.2, 0.4, n)
    p = Packing(pos, radii, L)
    g1 = GZ(dr_max=1.0, n_points=21).compute(p).gz
    # unit-agnostic: scaling every length leaves g_z unchanged
    g2 = GZ(dr_max=1.0, n_points=21).compute(Packing(pos * 3.7, radii * 3.7, L * 3.7)).gz
    assert_allclose(g1, g2, rtol=1e-12)
    # brute force with the documented rule Δr − 1 ≤ (r_ij − σ_ij)/σ_ij ≤ Δr
    cnt = []
    for dr in np.linspace(0, 1.0, 21):
        c = 0
        for i in range(n):
            d = np.linalg.norm(minimum_image(pos - pos[i], np.full(3, L)), axis=1)
            s = radii + radii[i]
            h = (d - s) / s
            h[i] = np.inf
            c += np.sum((h >= dr - 1) & (h <= dr))
        cnt.append(c / n / (1 + 2 * dr) ** 2)
    assert_allclose(g1, cnt, rtol=1e-12)


def test_contact_tolerance_counts_near_contacts():
    gaps = np.sort(np.array([1e-9, 5e-7, 2e-6, 0.03]))
    assert gz_from_gaps(gaps, 4, 0.0, 1e-6) == pytest.approx(2 * 2 / 4)
    assert gz_from_gaps(gaps, 4, 0.0, 0.0) == 0.0


def test_errors_and_repr():
    g = GZ(dr_max=0.5, n_points=11, contact_tol=1e-7)
    with pytest.raises(AttributeError, match="call compute"):
        g.gz
    assert repr(eval(repr(g))) == repr(g)
    with pytest.raises(ValueError, match="n_points"):
        GZ(n_points=1)
    with pytest.raises(ValueError, match="dr_max"):
        GZ(dr_max=-1)
    small = Packing([[0, 0, 0], [1, 1, 1]], 0.5, 3.0)
    with pytest.raises(ValueError, match="box"):
        GZ(dr_max=1.2).compute(small)
    g.compute(fcc(3))
    with pytest.raises(ValueError, match="dr"):
        g.at(0.8)
