"""The time-step kernel: closed-form Hertz and Mindlin, conservation laws, damping, stability."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from relax_helpers import ESTAR, GSTAR, binary_restitution, elastic_energy, engine, hertz_force

from relax import _kernels_step as K
from relax.protocols import random_dilute

BOX = [10.0, 10.0, 10.0]


def two_grains(delta, **kw):
    pos = [[5.0, 5.0, 5.0], [5.0, 5.0, 6.0 - delta]]  # n = +z from 0 to 1
    return engine(pos, [0.5, 0.5], BOX, **kw)


@pytest.mark.parametrize("delta", [1e-7, 1e-4, 1e-2])
def test_two_grain_hertz_force_matches_closed_form(delta):
    e = two_grains(delta)
    delta = 1.0 - (e.x[1, 2] - e.x[0, 2])  # the overlap as represented in float64
    expected = hertz_force(delta)
    assert_allclose(e.f[1], [0, 0, expected], rtol=1e-9, atol=1e-14 * expected)
    assert_allclose(e.f[0], -e.f[1], rtol=0, atol=1e-15 * expected)
    # pressure from the contact virial: f r / (3 V)
    assert_allclose(e.pressure_red, expected * (1.0 - delta) / (3 * 1000.0), rtol=1e-12)


def test_three_grain_triangle_forces():
    delta = 1e-3
    s = 1.0 - delta
    c = np.array([5.0, 5.0, 5.0])
    pos = [c + [0, 0, 0], c + [s, 0, 0], c + [s / 2, s * math.sqrt(3) / 2, 0]]
    e = engine(pos, [0.5] * 3, BOX)
    centroid = np.mean(pos, axis=0)
    for k in range(3):
        out = (np.array(pos[k]) - centroid) / np.linalg.norm(np.array(pos[k]) - centroid)
        f3 = math.sqrt(3) * hertz_force(delta)
        assert_allclose(e.f[k], f3 * out, rtol=1e-9, atol=1e-12 * f3)
    assert_allclose(e.f.sum(axis=0), 0.0, atol=1e-15)


def test_two_grain_mindlin_stiffness_and_coulomb_cap():
    delta, mu, dt = 1e-3, 0.3, 0.5
    e = two_grains(delta, mu=mu)
    kt = 8.0 * GSTAR * math.sqrt(0.25 * delta)
    u = 1e-6  # small tangential velocity of grain 0 along x: elastic (stick) regime
    e.v[0] = [u, 0, 0]
    e.prm[K.P_PENDING] = dt
    e.step(0)
    assert_allclose(e.f[0, 0], -kt * u * dt, rtol=1e-9)  # F_t = -k_t ξ, ξ = u dt
    assert_allclose(e.f[0, 2], -hertz_force(delta), rtol=1e-9)
    assert_allclose(e.tq[0], [0, 0.5 * (-kt * u * dt), 0], rtol=1e-9)  # τ = R n × F_t, n = +z
    assert_allclose(e.tq[1], e.tq[0], rtol=1e-12)
    # a rotation of grain 1 about y with the same contact speed gives the same history increment
    e2 = two_grains(delta, mu=mu)
    e2.w[1] = [0, u / 0.5, 0]  # (R_j w_j) × n = u x̂
    e2.prm[K.P_PENDING] = dt
    e2.step(0)
    assert_allclose(e2.f[0, 0], -kt * u * dt, rtol=1e-9)
    # large slip: the force is capped at mu F_n and the contact slides
    e.v[0] = [1.0, 0, 0]
    e.prm[K.P_PENDING] = dt
    t = e.evaluate()
    e.prm[K.P_PENDING] = dt
    e.step(0, record=True)
    on = np.flatnonzero(e.rec_on)
    assert e.rec_slide[on].all()
    assert_allclose(np.linalg.norm(e.f[0, :2]), mu * hertz_force(delta), rtol=1e-9)
    assert t["i"].shape[0] == 1


def test_head_on_collision_matches_hertz_closed_form():
    """Undamped Hertz collision: δ_max = (15 m* v²/(16 E* √R*))^{2/5}, t_c = 2.868 (m*²/(R* E*² v))^{1/5}."""
    v = 1e-3
    pos = [[5.0, 5.0, 5.0], [5.0, 5.0, 6.0 + 1e-6]]
    e = engine(pos, [0.5, 0.5], BOX, timestep__fraction=0.02)
    e.v[0] = [0, 0, v / 2]
    e.v[1] = [0, 0, -v / 2]
    m = 4 / 3 * math.pi * 0.125
    mstar = m / 2
    rstar = 0.25
    dmax_th = (15 * mstar * v * v / (16 * ESTAR * math.sqrt(rstar))) ** 0.4
    tc_th = 2.868 * (mstar**2 / (rstar * ESTAR**2 * v)) ** 0.2
    dmax, t_in, t_out, t = 0.0, None, None, 0.0
    for _ in range(200000):
        e.step(1)
        t = e.prm[K.P_TIME]
        gap = 1.0 - (e.x[1, 2] - e.x[0, 2])
        if gap > 0 and t_in is None:
            t_in = t
        if t_in is not None and gap <= 0 and t_out is None and t > t_in:
            t_out = t
            break
        dmax = max(dmax, gap)
    assert_allclose(dmax, dmax_th, rtol=2e-3)
    assert_allclose(t_out - t_in, tc_th, rtol=1e-2)
    # elastic: the grains separate with the approach speed
    assert_allclose(e.v[1, 2] - e.v[0, 2], v, rtol=2e-3)


def test_restitution_damping_is_speed_independent():
    """Hertz with η ∝ √(m* k_n) gives a restitution coefficient independent of impact speed."""
    es = [binary_restitution("restitution", 0.5, v) for v in (1e-4, 1e-2)]
    # speed independence up to the time discretisation (dt differs relative to the contact time)
    assert_allclose(es[0], es[1], rtol=1e-2)
    assert 0.4 < es[0] < 0.6


def _dense_random(n=300, phi=0.55, seed=2):
    p = random_dilute(n, 0.3, seed)
    s = (0.3 / phi) ** (1 / 3)
    return p.positions * s, p.radii, p.box * s


def test_momentum_conserved_to_roundoff_without_damping(rng):
    x, r, box = _dense_random(300, 0.62)
    e = engine(x, r, box, mu=0.5, timestep__fraction=0.3)
    e.v[:] = rng.normal(size=e.v.shape) * 1e-3
    e.w[:] = rng.normal(size=e.w.shape) * 1e-3
    p0 = (e.mass[:, None] * e.v).sum(axis=0)
    scale = float(np.sum(e.mass[:, None] * np.abs(e.v)))
    e.step(3000)
    assert e.stats[K.S_NC] > 100
    p1 = (e.mass[:, None] * e.v).sum(axis=0)
    assert_allclose(p1, p0, rtol=0, atol=1e-13 * scale)


def test_energy_conserved_without_damping_and_decreasing_with_damping(rng):
    x, r, box = _dense_random()
    e = engine(x, r, box, timestep__fraction=0.1)
    e0 = e.kinetic_energy_red() + elastic_energy(e)
    for _ in range(20):
        e.step(100)
    e1 = e.kinetic_energy_red() + elastic_energy(e)
    assert abs(e1 - e0) / e0 < 2e-3
    # with damping (restitution + friction + local damping), the energy sampled every 50 steps only falls
    ed = engine(
        x,
        r,
        box,
        mu=0.5,
        timestep__fraction=0.3,
        effects=("hertz", "local_damping"),
        effects__hertz__damping="restitution",
        effects__local_damping__alpha=0.3,
    )
    energies = []
    for _ in range(60):
        ed.step(50)
        energies.append(ed.kinetic_energy_red() + elastic_energy(ed))
    energies = np.array(energies)
    assert energies[-1] < 0.5 * energies[0]
    assert np.all(np.diff(energies) <= 1e-9 * energies[0]), np.diff(energies).max() / energies[0]


def test_frictionless_kernel_has_no_rotation_or_history():
    x, r, box = _dense_random(100, 0.5)
    e0 = engine(x, r, box)
    e1 = engine(x, r, box, mu=0.5)
    assert e0.w.size == 0 and e0.hist.size == 0 and e0.tq.size == 0
    assert e1.w.shape == (100, 3) and e1.hist.shape[0] == e1.nbj.shape[0]
    assert e0.kernel is not e1.kernel
    assert K.make_chunk(False, False, False, 0, False, False, False, False) is e0.kernel


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_stable_at_the_stability_limit(mu, rng):
    """fraction = 1 (the Gershgorin bound) with overlaps up to 5 % of a diameter: bounded energy, no NaN."""
    x, r, box = _dense_random(300, 0.62)
    e = engine(x, r, box, mu=mu, timestep__fraction=1.0)
    assert e.stats[K.S_MAXOV] > 0.03
    u0 = elastic_energy(e)
    for _ in range(10):
        e.step(200)
        tot = e.kinetic_energy_red() + elastic_energy(e)
        assert np.isfinite(tot) and tot < 1.5 * u0
    assert np.all(np.isfinite(e.x))


def test_rolling_resistance_torque_closed_form():
    """Constant-torque rolling resistance: |M_r| = μ_r R* F_n against the relative rolling rate."""
    delta, mu_r = 1e-3, 0.05
    e = two_grains(delta, effects=("hertz", "rolling"), effects__rolling__mu_r=mu_r)
    assert e.w.shape == (2, 3) and e.hist.size == 0  # rolling rotates grains but stores no history
    e.w[0] = [1e-3, 0, 0]  # rolling about x (n = z)
    e.step(0)
    m = mu_r * 0.25 * hertz_force(delta)
    assert_allclose(e.tq[0], [-m, 0, 0], rtol=1e-9)
    assert_allclose(e.tq[1], [m, 0, 0], rtol=1e-9)
    # spinning about the normal is not resisted by this model
    e.w[0] = [0, 0, 1e-3]
    e.step(0)
    assert_allclose(e.tq[0], 0.0, atol=1e-15)
