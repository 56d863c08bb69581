"""The elastic–plastic rolling spring (``effects.rolling.model = "spring"``, relax/_tpl_pairs.py).

Law (Ai, Chen, Rotter & Ooi 2011, type C without the dashpot): the rolling angle θ_r of a contact
grows by (ω_i − ω_j)_t dt, the torque on j is k_r θ_r (on i: minus it) with
k_r = 2.25 μ_r² R*² k_n, and |k_r θ_r| ≤ μ_r R* F_n.  The tests take the torque of a pair with the
spring minus that of the same pair without rolling resistance (the Mindlin torque is the same in
both), so they check the rolling part alone against the closed form.
"""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from relax_helpers import ESTAR, assert_resumes_bit_for_bit, engine, hertz_force, turn

import hardpack
from relax import _kernels_step as K
from relax import driver
from relax.scene import Scene

BOX = [10.0, 10.0, 10.0]
DELTA, MU_R, DT = 1e-3, 0.1, 0.5
RSTAR = 0.25


def _pair(model="spring", mu=0.3, **kw):
    pos = [[5.0, 5.0, 5.0], [5.0, 5.0, 6.0 - DELTA]]  # n = +z from grain 0 to grain 1
    if model is None:
        return engine(pos, [0.5, 0.5], BOX, effects=("friction",), mu=mu, **kw)
    return engine(
        pos,
        [0.5, 0.5],
        BOX,
        effects=("friction", "rolling"),
        mu=mu,
        effects__rolling__mu_r=MU_R,
        effects__rolling__model=model,
        **kw,
    )


def _rolling_torque(spin, steps=1, then_rest=False):
    """Torque on grain 0 from rolling alone after ``steps`` increments of dt at spin ``spin`` of grain 0."""
    out = []
    for model in ("spring", None):
        e = _pair(model)
        delta = 1.0 - (e.x[1, 2] - e.x[0, 2])
        turn(e, spin, DT, steps, then_rest)  # grain 1 stays at rest: step(0) does not integrate
        out.append((e.tq.copy(), e))
    (tq_s, es), (tq_f, _) = out
    return tq_s - tq_f, es, delta


def _kr(delta):
    kn = 2.0 * ESTAR * math.sqrt(RSTAR * delta)
    return 2.25 * MU_R**2 * RSTAR**2 * kn


def test_spring_torque_is_k_r_times_the_rolling_angle():
    u = 1e-7  # rad/τ: k_r u dt ≪ μ_r R* F_n (elastic)
    dtq, e, delta = _rolling_torque([u, 0.0, 0.0])
    m = _kr(delta) * u * DT
    assert m < 1e-3 * MU_R * RSTAR * hertz_force(delta)
    assert_allclose(dtq[0], [-m, 0, 0], rtol=1e-9, atol=1e-12 * m)
    assert_allclose(dtq[1], [m, 0, 0], rtol=1e-9, atol=1e-12 * m)
    # the angle is stored after the Mindlin displacement: columns 3..5 of the entry
    assert e.hist.shape[1] == 6
    assert_allclose(e.hist[0, 3:], [u * DT, 0, 0], rtol=1e-12)


def test_spring_holds_its_torque_at_rest():
    """What the constant-torque law cannot do: with the spins stopped the moment stays."""
    u = 1e-7
    dtq, _, delta = _rolling_torque([u, 0.0, 0.0], steps=3, then_rest=True)
    m = _kr(delta) * 3 * u * DT
    assert_allclose(dtq[0], [-m, 0, 0], rtol=1e-9)
    # the constant-torque law at rest: no moment (its direction follows the spin, which is zero)
    e = _pair("constant")
    e.w[0] = [u, 0, 0]
    e.prm[K.P_PENDING] = DT
    e.step(0)
    e.w[:] = 0.0
    e.step(0)
    f = _pair(None)
    f.w[0] = [u, 0, 0]
    f.prm[K.P_PENDING] = DT
    f.step(0)
    f.w[:] = 0.0
    f.step(0)
    assert_allclose(e.tq - f.tq, 0.0, atol=1e-20)


def test_spring_is_capped_at_mu_r_r_star_f_n():
    u = 1.0  # k_r u dt ≫ μ_r R* F_n: fully mobilised
    dtq, e, delta = _rolling_torque([0.0, u, 0.0], steps=2)
    cap = MU_R * RSTAR * hertz_force(delta)
    assert _kr(delta) * u * DT > 10 * cap
    assert_allclose(dtq[0], [0, -cap, 0], rtol=1e-9)
    assert_allclose(e.hist[0, 3:], [0, cap / _kr(delta), 0], rtol=1e-9)  # the angle cut back with it


def test_spin_about_the_normal_is_not_resisted():
    dtq, e, _ = _rolling_torque([0.0, 0.0, 1e-3])
    assert_allclose(dtq, 0.0, atol=1e-20)
    assert_allclose(e.hist[0, 3:], 0.0, atol=1e-20)


def test_angle_is_forgotten_when_the_pair_opens():
    e = _pair("spring")
    e.w[0] = [1e-7, 0, 0]
    e.prm[K.P_PENDING] = DT
    e.step(0)
    assert np.any(e.hist[0, 3:] != 0.0)
    e.x[1, 2] += 0.01  # apart (still in the list: skin 0.1)
    e.step(0)
    assert np.all(e.hist[0] == 0.0)


def test_spring_model_needs_friction():
    pos, r = [[5.0, 5.0, 5.0], [5.0, 5.0, 6.0]], [0.5, 0.5]
    with pytest.raises(ValueError, match=r"effects.rolling.model = 'spring' needs an \[effects.friction\]"):
        engine(pos, r, BOX, effects=("rolling",), effects__rolling__model="spring")


def _rlp(n=120, mu=1e6, mu_r=1.0, **params):
    # the rlp-line scene with the rolling spring, N = 120
    sc = Scene.from_toml("rlp-line")
    roll = {"effects.rolling.mu_r": mu_r, "effects.rolling.model": "spring"}
    sc = dataclasses.replace(sc, n=n, seed=3, effects=sc.effects | {"rolling"}, params={**sc.params, **roll})
    return sc.with_params(**{"stop.max_steps": 20_000, **params}).with_mu(mu)


def test_mu_zero_keeps_the_history_beside_the_spring():
    sc = _rlp(mu=0.0)
    assert "friction" in sc.effects and sc.mu == 0.0
    out = driver.run(sc, progress=False, max_steps=600)
    assert np.all(out.contacts["ft"] == 0.0)  # a zero Coulomb cap: no tangential force


@pytest.mark.parametrize(
    "mu, params",
    [
        (1e6, {}),  # μ = 10⁶, μ_r = 1, grains without contacts (rattlers) among the 120
        (1e6, {"protocol.fast_inertial_number": 1.0, "effects.pressure.max_inertial_number": 1.0}),  # fastest
    ],
)
def test_spring_rlp_hard_cases_stay_finite(mu, params):
    out = driver.run(_rlp(mu=mu, **params), progress=False)
    for arr in (out.positions, out.box, out.contacts["fn"], out.contacts["ft"]):
        assert np.all(np.isfinite(arr))
    assert 0.3 < out.packing_fraction < driver.PHI_MAX


def test_two_grains_without_contact_stay_at_rest():
    e = engine(
        [[2.0, 2.0, 2.0], [7.0, 7.0, 7.0]],
        [0.5, 0.5],
        BOX,
        effects=("rolling",),
        mu=1e6,
        effects__rolling__mu_r=1.0,
        effects__rolling__model="spring",
    )
    e.step(100)
    assert np.all(e.f == 0.0) and np.all(e.tq == 0.0) and np.all(e.x == [[2.0, 2.0, 2.0], [7.0, 7.0, 7.0]])


def test_spring_resumes_bit_for_bit(tmp_path):
    sc = _rlp(mu=1.0, mu_r=0.1)
    ck = assert_resumes_bit_for_bit(sc, tmp_path)
    # a checkpoint of the constant-torque model is refused in words (by the scene's fingerprint,
    # and by the engine itself for a state handed to it directly)
    const = dataclasses.replace(sc, params={**sc.params, "effects.rolling.model": "constant"})
    with pytest.raises(ValueError, match="checkpoint was written for another scene"):
        driver.run(const, progress=False, max_steps=3_000, checkpoint=ck, resume=True)
    with pytest.raises(ValueError, match="another rolling resistance model"):
        _pair("constant").load_state(_pair("spring").state_arrays())


def test_two_threads_give_the_serial_bits():
    sc = _rlp(n=400, mu=1.0, mu_r=0.1)
    one = driver.run(sc, progress=False, max_steps=2_000, threads=1)
    two = driver.run(sc, progress=False, max_steps=2_000, threads=2)
    for a, b in ((one.positions, two.positions), (one.velocities, two.velocities)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(one.contacts["fn"], two.contacts["fn"])


def test_contact_table_carries_the_rolling_torques(tmp_path):
    """The file's contact table holds each contact's rolling torque: with the tangential forces'
    lever arms it balances every grain's torque residual, and no torque exceeds its cap."""
    sc = _rlp(n=200, mu=1.0, mu_r=0.1, **{"effects.pressure.max_inertial_number": 0.1})
    driver.run(sc, progress=False, max_steps=8000).write(tmp_path / "p.h5")
    p = hardpack.read(tmp_path / "p.h5")
    c, ell = p.contacts, p.info["length_scale_m"]
    i, j, fn, ft, mr = c["i"], c["j"], c["fn"], c["ft"], c["rolling_torque"]
    rij = (p.positions[j] + c["shift"] * p.box - p.positions[i]) * ell
    n = rij / np.linalg.norm(rij, axis=1)[:, None]
    r = p.radii * ell
    # torque on j: (−R_j n) × F_t(on j) + M_r; on i: (R_i n) × (−F_t) − M_r
    lever = np.cross(n, ft)
    tq = np.zeros((p.n, 3))
    np.add.at(tq, j, -r[j, None] * lever + mr)
    np.add.at(tq, i, -r[i, None] * lever - mr)
    cap = MU_R * r[i] * r[j] / (r[i] + r[j]) * np.linalg.norm(fn, axis=1)
    full = c["rolling_full"]
    assert 0.1 < full.mean() < 0.9  # both kinds of contact are in the table
    assert_allclose(tq, p.particle_data["torque_residual"], rtol=0, atol=1e-9 * cap.mean())
    m = np.linalg.norm(mr, axis=1)
    assert np.all(m <= cap * (1 + 1e-12))
    assert_allclose(m[full], cap[full], rtol=1e-12)
    assert p.info["rolling_full_fraction"] == full.mean()
    # an absent effect writes nothing
    assert "rolling_torque" not in _pair(None).evaluate()
