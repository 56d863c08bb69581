"""The rolling spring's dashpot (``effects.rolling.damping`` = η_r, relax/_tpl_pairs.py).

Law (Ai, Chen, Rotter & Ooi 2011, type C): beside the spring torque k_r θ_r, a viscous torque
C_r (ω_i − ω_j)_t on j (on i: minus it) while the spring is below its cap μ_r R* F_n, none at the
cap (their f = 0); C_r = η_r · 2 √(I_r k_r), 1/I_r = 1/(I_i + m_i R_i²) + 1/(I_j + m_j R_j²)
(a wall: I_r = I_i + m_i R_i²).  The tests check the torque against that closed form and the
free rolling oscillation of a ball on the floor against the damped oscillator it makes:
(I + m R²) θ̈ = −k_r θ − C_r θ̇, i.e. damping ratio η_r exactly, since I_r = I + m R² there.
"""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from relax_helpers import ESTAR, assert_resumes_bit_for_bit, engine, hertz_force, turn

from relax import _kernels_step as K
from relax import driver
from relax.scene import Scene, SceneError

MU_R, DT, R = 0.1, 0.5, 0.5
M = 4.0 / 3.0 * math.pi * R**3
# one kernel for all the engine tests: friction, rolling spring, gravity (the pair sits mid-box)
EFFECTS = ("hertz", "friction", "rolling", "gravity")


def _engine(pos, eta, mu_r=MU_R):
    return engine(
        pos,
        [R] * len(pos),
        [4.0, 4.0, 4.0],
        effects=EFFECTS,
        mu=0.5,
        effects__gravity__g=9.81,
        effects__hertz__damping="restitution",
        timestep__fraction=0.2,
        effects__rolling__mu_r=mu_r,
        effects__rolling__model="spring",
        effects__rolling__damping=eta,
    )


def _ball(eta, v0=0.0):
    """A ball resting on the floor at its static overlap under gravity; returns it, δ and k_r."""
    e = _engine([[2.0, 2.0, R]], eta)
    delta = (M * e.prm[K.P_G] / (4.0 / 3.0 * ESTAR * math.sqrt(R))) ** (2.0 / 3.0)
    e.x[0, 2] = R - delta
    e.xref[0] = e.x[0]
    e.v[0] = [v0, 0.0, 0.0]
    e.w[0] = [0.0, v0 / R, 0.0]  # rolling without slip
    kn = 2.0 * ESTAR * math.sqrt(R * delta)
    return e, delta, 2.25 * MU_R**2 * R**2 * kn


def _pair_torque(eta, spin, steps=1):
    """Torques after ``steps`` increments of DT with grain 0 spinning at ``spin`` (no integration)."""
    e = _engine([[2.0, 2.0, 1.5], [2.0, 2.0, 2.5 - 1e-3]], eta)  # n = +z from grain 0 to grain 1
    turn(e, spin, DT, steps)
    return e.tq.copy(), e


def test_eta_zero_is_the_spring_kernel_and_eta_positive_the_dashpot_one():
    """η_r = 0 compiles no dashpot code: the spring's own kernel (an absent effect costs nothing)."""
    assert _ball(0.0)[0].rspr == 1
    e = _ball(0.3)[0]
    assert e.rspr == 2 and e.prm[K.P_ETAR] == 0.3


def test_pair_dashpot_is_c_r_times_the_relative_spin_below_the_cap():
    u = 1e-7  # rad/τ: elastic, k_r u dt ≪ μ_r R* F_n
    eta = 0.3
    tq_d, e = _pair_torque(eta, [u, 0.0, 0.0])
    tq_s, _ = _pair_torque(0.0, [u, 0.0, 0.0])
    delta = 1.0 - (e.x[1, 2] - e.x[0, 2])
    rstar = R / 2.0
    kr = 2.25 * MU_R**2 * rstar**2 * 2.0 * ESTAR * math.sqrt(rstar * delta)
    i_r = 1.0 / (2.0 / (1.4 * M * R**2))  # equal grains: I_r = 0.7 m R²
    c = eta * 2.0 * math.sqrt(i_r * kr) * u
    assert kr * u * DT < 1e-3 * MU_R * rstar * hertz_force(delta)
    assert_allclose(tq_d[0] - tq_s[0], [-c, 0.0, 0.0], rtol=1e-9, atol=1e-12 * c)
    assert_allclose(tq_d[1] - tq_s[1], [c, 0.0, 0.0], rtol=1e-9, atol=1e-12 * c)
    # the angle is the spring's: the dashpot keeps no history
    assert_allclose(e.hist[0, 3:], [u * DT, 0.0, 0.0], rtol=1e-12)


def test_pair_dashpot_is_off_at_the_cap():
    """Fully mobilised, the torque is the cap μ_r R* F_n alone (Ai et al.'s f = 0)."""
    tq_d, e = _pair_torque(1.0, [0.0, 1.0, 0.0], steps=2)
    tq_s, _ = _pair_torque(0.0, [0.0, 1.0, 0.0], steps=2)
    np.testing.assert_array_equal(tq_d, tq_s)
    np.testing.assert_array_equal(e.evaluate()["rolling_full"], [True])


def test_wall_dashpot_is_c_r_times_the_spin():
    u, eta = 1e-10, 0.5
    e, _, kr = _ball(eta)
    f, _, _ = _ball(0.0)
    for x in (e, f):
        x.v[:] = 0.0
        x.w[:] = 0.0
        turn(x, [u, 0.0, 0.0], DT)
    c = eta * 2.0 * math.sqrt(1.4 * M * R**2 * kr) * u  # a wall: I_r = I + m R²
    assert_allclose(e.tq[0] - f.tq[0], [-c, 0.0, 0.0], rtol=1e-9, atol=1e-12 * c)


@pytest.mark.parametrize("eta", [0.1, 0.3])
def test_free_rolling_oscillation_decays_at_the_damping_ratio(eta):
    """A ball rolling on the floor on its rolling spring is the oscillator (I + m R²) θ̈ = −k_r θ
    − C_r θ̇, of damping ratio η_r: successive extremes of its spin fall by exp(−π η_r/√(1 − η_r²))
    and come every half damped period π/(ω_r √(1 − η_r²)), ω_r² = k_r/(I + m R²).  The ball without
    the dashpot is the control: its normal and tangential dashpots take 0.12 % per half period,
    removed from the measured decrement.  Measured: η_r within 2 % (the Mindlin spring lets the
    contact point slip a little, so the ball does not roll exactly); the tolerance is 4 %."""
    v0 = 1e-11  # elastic: the spring stays below 1 % of its cap

    def extremes(e, t_end):
        t, w = [], []
        while e.prm[K.P_TIME] < t_end:
            e.step(5)
            t.append(e.prm[K.P_TIME])
            w.append(e.w[0, 1])
        a = np.abs(w)
        k = [i for i in range(1, len(a) - 1) if a[i] >= a[i - 1] and a[i] > a[i + 1]]
        return np.array(t)[k], a[k]

    e, delta, kr = _ball(eta, v0)
    wr = math.sqrt(kr / (1.4 * M * R**2))
    period = 2.0 * math.pi / wr
    assert kr * v0 / (R * wr) < 1e-2 * MU_R * R * M * e.prm[K.P_G]  # k_r θ_max ≪ the cap
    t, a = extremes(e, 3.0 * period)
    t0, a0 = extremes(_ball(0.0, v0)[0], 3.0 * period)
    assert len(a) >= 5 and len(a0) >= 5
    decrement = np.mean(np.log(a[:-1] / a[1:])) - np.mean(np.log(a0[:-1] / a0[1:]))
    measured = decrement / math.sqrt(math.pi**2 + decrement**2)  # inverts π η/√(1 − η²)
    assert_allclose(measured, eta, rtol=0.04)
    assert_allclose(np.mean(np.diff(t)), 0.5 * period / math.sqrt(1.0 - eta**2), rtol=0.02)


def _rlp(n=120, mu=1e6, mu_r=1.0, eta=1.0, **params):
    sc = Scene.from_toml("rlp-line")
    roll = {"effects.rolling.mu_r": mu_r, "effects.rolling.model": "spring", "effects.rolling.damping": eta}
    sc = dataclasses.replace(sc, n=n, seed=3, effects=sc.effects | {"rolling"}, params={**sc.params, **roll})
    return sc.with_params(**{"stop.max_steps": 20_000, **params}).with_mu(mu)


def test_critical_dashpot_at_the_hard_cases_stays_finite():
    """η_r = 1 (critical), μ = 10⁶, μ_r = 1 (the spin's share dominates the stability bound), the
    fastest compression: finite, and a packing."""
    sc = _rlp(**{"protocol.fast_inertial_number": 1.0, "effects.pressure.max_inertial_number": 1.0})
    out = driver.run(sc, progress=False)
    for arr in (out.positions, out.box, out.contacts["fn"], out.contacts["ft"], out.contacts["rolling_torque"]):
        assert np.all(np.isfinite(arr))
    assert 0.3 < out.packing_fraction < driver.PHI_MAX


def test_dashpot_resumes_bit_for_bit(tmp_path):
    assert_resumes_bit_for_bit(_rlp(mu=1.0, mu_r=0.1, eta=0.3), tmp_path)


def test_checkpoint_from_before_the_dashpot_slot_resumes():
    """A checkpoint's ``prm`` of the older length (no P_ETAR) loads, the new slot from the scene."""
    a, _, _ = _ball(0.0, 1e-9)
    a.step(20)
    s = a.state_arrays()
    s["prm"] = s["prm"][: K.N_PRM_BEFORE_ETAR]
    b, _, _ = _ball(0.0)
    b.load_state(s)
    a.step(30)
    b.step(30)
    np.testing.assert_array_equal(a.prm, b.prm)
    np.testing.assert_array_equal(a.w, b.w)


def test_bad_dashpot_settings_are_refused_in_words(tmp_path):
    path = tmp_path / "s.toml"
    text = """
[scene]
protocol = "rlp"
[input]
n = 50
phi = 0.3
[effects.friction]
mu = 1.0
[effects.rolling]
mu_r = 0.1
{extra}
[effects.local_damping]
[effects.pressure]
target = "10 kPa"
"""
    path.write_text(text.format(extra='model = "spring"\ndamping = 0.3'))
    assert Scene.from_toml(path).params["effects.rolling.damping"] == 0.3
    path.write_text(text.format(extra="damping = 0.3"))  # the constant-torque model
    with pytest.raises(SceneError, match=r"effects\.rolling\.damping.*spring"):
        Scene.from_toml(path)
    path.write_text(text.format(extra='model = "spring"\ndamping = 1.5'))
    with pytest.raises(SceneError, match=r"effects\.rolling\.damping.*out of range"):
        Scene.from_toml(path)
    # the engine refuses it too, for parameters that did not come through a scene file
    with pytest.raises(ValueError, match="model = 'spring'"):
        engine(
            [[1.0, 1.0, 1.0]],
            [R],
            [4.0] * 3,
            effects=("friction", "rolling"),
            mu=0.5,
            effects__rolling__mu_r=0.1,
            effects__rolling__damping=0.3,
        )


@pytest.mark.slow
def test_two_threads_give_the_serial_bits_with_the_dashpot():
    """The threaded pair loop passes η_r and the bound's factor flat (relax/_tpl_ppairs.py): the
    same bits as the serial loop.  Slow: it compiles the threaded kernel of this effect set."""
    sc = _rlp(n=400, mu=1.0, mu_r=0.1, eta=0.3)
    one = driver.run(sc, progress=False, max_steps=2_000, threads=1)
    two = driver.run(sc, progress=False, max_steps=2_000, threads=2)
    assert one.info["steps_multithreaded"] == 0 and two.info["steps_multithreaded"] > 0
    for a, b in ((one.positions, two.positions), (one.velocities, two.velocities)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(one.contacts["rolling_torque"], two.contacts["rolling_torque"])
