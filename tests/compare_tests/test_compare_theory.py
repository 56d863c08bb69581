"""compare.theory: closed forms, Eq. (partition), iso-X limits, compactivity estimate."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from compare import theory as t


def test_closed_forms():
    # φ_RCP = 6/(6 + 2√3), φ_RLP = 4/(4 + 2√3) (paper, Section II); numerical values 0.634, 0.536
    assert t.PHI_RCP == pytest.approx(0.6339746, abs=1e-7)
    assert t.PHI_RLP == pytest.approx(0.5358984, abs=1e-7)
    assert t.phi_of_z(6) == pytest.approx(t.PHI_RCP, rel=1e-15)
    assert t.phi_of_z(4) == pytest.approx(t.PHI_RLP, rel=1e-15)
    z = np.linspace(3, 7, 9)
    assert_allclose(t.z_of_phi(t.phi_of_z(z)), z, rtol=1e-13)
    # 1/φ = w + 1 with Eq. (hamil)
    assert_allclose(1 / t.phi_of_z(z), t.w_of_z(z) + 1, rtol=1e-14)
    assert_allclose(t.density_of_states(np.array([4.0, 5.0]), 0.1), [1e-4, 1e-5], rtol=1e-12)


@pytest.mark.parametrize("Z", [4.0, 4.7, 5.5])
@pytest.mark.parametrize("X", [0.003, 0.03, 0.3, 3.0, math.inf, -0.05])
def test_mean_w_matches_adaptive_quadrature(Z, X):
    beta = 0.0 if math.isinf(X) else 1 / X
    lnh = math.log(1e-3)
    Lmax = max(-beta * t.TWO_SQRT3 / z + z * lnh for z in np.linspace(Z, 6, 2001))
    f = lambda z: math.exp(-beta * t.TWO_SQRT3 / z + z * lnh - Lmax)  # noqa: E731
    num = quad(lambda z: t.TWO_SQRT3 / z * f(z), Z, 6, epsabs=0, epsrel=1e-12, limit=500)[0]
    den = quad(f, Z, 6, epsabs=0, epsrel=1e-12, limit=500)[0]
    assert t.mean_w(Z, X) == pytest.approx(num / den, rel=1e-10)
    lz = t.partition_function(Z, X, log=True)
    assert lz == pytest.approx(math.log(den) + Lmax, rel=1e-10, abs=1e-10)


def test_limits_of_iso_x_lines():
    Zs = np.linspace(4, 5.9, 8)
    # X → 0⁺: the RCP line φ = φ_RCP for every Z (stable for tiny X: no overflow)
    for X in (1e-6, 1e-9, 1e-12):
        assert_allclose(t.phi_iso_x(Zs, X), t.PHI_RCP, rtol=10 * X + 1e-12)
    # X → ∞ with h_z → 0: the RLP line Z/(Z + 2√3).  For g(z) = h^z the X = ∞ weight is
    # exponential on [Z, 6] with mean excess ⟨z⟩ − Z ≤ 1/ln(1/h); check that bound.
    for h in (1e-3, 1e-8, 1e-30):
        phi = t.phi_iso_x(Zs, math.inf, h_z=h)
        dz = 1 / math.log(1 / h)
        assert np.all(phi >= t.phi_of_z(Zs) - 1e-14)
        assert np.all(phi <= t.phi_of_z(Zs + dz) + 1e-14)
    # finite h: the RLP line is reached for X → 0⁻ (Section V.A)
    assert_allclose(t.phi_iso_x(Zs, -1e-9, h_z=0.5), t.phi_of_z(Zs), rtol=1e-6)
    # Z = 6: the integration range shrinks to a point, φ = φ_RCP
    assert t.phi_iso_x(6.0, 0.1) == pytest.approx(t.PHI_RCP)


def test_iso_x_lines_are_ordered():
    Zs = np.linspace(4, 5.8, 10)
    lines = [t.phi_iso_x(Zs, X) for X in (0.001, 0.01, 0.05, 0.2, math.inf)]
    for hi, lo in zip(lines[:-1], lines[1:]):
        assert np.all(hi > lo)  # φ decreases as X grows (d⟨w⟩/dβ = −Var w < 0)
    for line in lines:
        assert np.all(line <= t.PHI_RCP) and np.all(line >= t.phi_of_z(Zs))


@pytest.mark.parametrize("Z,X", [(4.0, 0.01), (4.5, 0.002), (5.2, 0.1), (4.2, -0.3), (5.0, 2.0)])
def test_estimate_compactivity_inverts(Z, X):
    phi = t.phi_iso_x(Z, X)
    assert t.estimate_compactivity(Z, phi) == pytest.approx(X, rel=1e-6)


def test_estimate_outside_triangle():
    assert t.estimate_compactivity(5.0, 0.64) == 0.0
    est = t.estimate_compactivity(5.0, t.phi_of_z(5.0) - 1e-3)
    assert est == 0.0 and math.copysign(1, est) < 0
    assert math.isnan(t.estimate_compactivity(6.5, 0.6))
    assert math.isnan(t.estimate_compactivity(float("nan"), 0.6))


def test_triangle_and_errors():
    tri = t.triangle(n_points=33)
    assert tri.shape == (34, 2)
    assert_allclose(tri[[0, 32, 33]], [[4, t.PHI_RLP], [6, t.PHI_RCP], [4, t.PHI_RCP]], rtol=1e-15)
    # the lower edge is the RLP line itself, not its chord
    assert_allclose(tri[:33, 1], tri[:33, 0] / (tri[:33, 0] + 2 * np.sqrt(3)), rtol=1e-15)
    with pytest.raises(ValueError, match="n_points"):
        t.triangle(1)
    with pytest.raises(ValueError, match="Z"):
        t.phi_iso_x(7.0, 1.0)
    with pytest.raises(ValueError, match="h_z"):
        t.mean_w(5.0, 1.0, h_z=0.0)
    with pytest.raises(ValueError, match="X"):
        t.mean_w(5.0, 0.0)
