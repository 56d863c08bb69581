"""Gravity walls with friction: a ball slid along the floor without spin ends up rolling.

Classical result (e.g. Goldstein; billiard balls): a solid sphere launched with speed v0 and
no spin on a flat floor with Coulomb friction μ decelerates at μg while it slides, spins up
at 5μg/(2R), and rolls without slipping from t* = 2 v0/(7 μ g) on, at v = (5/7) v0 and
ω R = v.  The final state does not depend on μ; the sliding phase does.

With rolling resistance (constant torque μ_r R F_n against the spin) a ball that rolls without
slipping decelerates at (5/7) μ_r g: I dω/dt = −μ_r R m g − R F_x and m dv/dt = F_x with
v = ω R give dv/dt = −μ_r g R² m / (I + m R²) = −(5/7) μ_r g.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from relax_helpers import ESTAR, engine, turn

from relax import _kernels_step as K


def ball_on_floor(mu, v0=1e-6, mu_r=None, model="constant"):
    R = 0.5
    m = 4.0 / 3.0 * math.pi * R**3
    effects = ("hertz", "friction", "gravity") + (() if mu_r is None else ("rolling",))
    kw = {} if mu_r is None else {"effects__rolling__mu_r": mu_r, "effects__rolling__model": model}
    e = engine(
        [[2.0, 2.0, R]],
        [R],
        [4.0, 4.0, 4.0],
        effects=effects,
        mu=mu,
        effects__gravity__g=9.81,
        effects__hertz__damping="restitution",
        timestep__fraction=0.2,
        **kw,
    )
    g = e.prm[K.P_G]
    # start at the static overlap under gravity: (4/3) E* √R δ^{3/2} = m g
    delta = (m * g / (4.0 / 3.0 * ESTAR * math.sqrt(R))) ** (2.0 / 3.0)
    e.x[0, 2] = R - delta
    e.xref[0] = e.x[0]
    e.v[0] = [v0, 0.0, 0.0]
    return e, g, R


@pytest.mark.parametrize("mu", [0.2, 1.0])
def test_sliding_ball_ends_rolling_at_five_sevenths(mu):
    v0 = 1e-6
    e, g, R = ball_on_floor(mu, v0)
    t_star = 2.0 * v0 / (7.0 * mu * g)
    # sliding phase: v = v0 − μ g t, ω = 5 μ g t / (2R)
    t_half = 0.5 * t_star
    while e.prm[K.P_TIME] < t_half:
        e.step(1)
    t = e.prm[K.P_TIME]
    assert_allclose(e.v[0, 0], v0 - mu * g * t, rtol=1e-2)
    assert_allclose(e.w[0, 1] * R, 2.5 * mu * g * t, rtol=2e-2)
    # rolling phase
    while e.prm[K.P_TIME] < 3.0 * t_star:
        e.step(10)
    assert_allclose(e.v[0, 0], 5.0 / 7.0 * v0, rtol=1e-2)
    assert abs(e.v[0, 0] - R * e.w[0, 1]) < 1e-3 * v0  # no slip
    assert abs(e.v[0, 1]) < 1e-12 and abs(e.w[0, 0]) < 1e-12  # the motion stays in the x–z plane
    e.evaluate()
    tab = e.wall_table()
    assert tab["wall_contact"][0].tolist() == [True, False]
    assert not tab["wall_sliding"][0, 0]


@pytest.mark.parametrize("mu_r, model", [(0.002, "constant"), (0.01, "constant"), (0.05, "spring")])
def test_rolling_resistance_at_the_floor_decelerates_at_five_sevenths_mu_r_g(mu_r, model):
    """The rolling spring, once fully mobilised (within ~10⁻⁴ of the stopping time here), acts as
    the constant torque: the same deceleration."""
    v0 = 1e-6
    e, g, R = ball_on_floor(1.0, v0, mu_r=mu_r, model=model)
    e.w[0] = [0.0, v0 / R, 0.0]  # rolling without slip from the start
    t_stop = v0 / (5.0 / 7.0 * mu_r * g)
    while e.prm[K.P_TIME] < 0.5 * t_stop:
        e.step(10)
    t = e.prm[K.P_TIME]
    assert_allclose(e.v[0, 0], v0 - 5.0 / 7.0 * mu_r * g * t, rtol=2e-2)
    assert abs(e.v[0, 0] - R * e.w[0, 1]) < 1e-2 * v0  # still rolling, not sliding


def test_frictionless_wall_lets_the_ball_slide_on():
    v0 = 1e-6
    e, g, R = ball_on_floor(0.0, v0)
    e.step(2000)
    assert_allclose(e.v[0, 0], v0, rtol=1e-9)


def test_wall_history_survives_a_checkpoint():
    """state_arrays/load_state carry the wall springs: a restored run continues bit for bit."""
    a, g, R = ball_on_floor(0.5)
    a.step(30)
    assert np.any(a.hw != 0.0)
    b, _, _ = ball_on_floor(0.5)
    b.load_state(a.state_arrays())
    a.step(50)
    b.step(50)
    np.testing.assert_array_equal(a.v, b.v)
    np.testing.assert_array_equal(a.w, b.w)
    np.testing.assert_array_equal(a.hw, b.hw)


def test_rolling_spring_at_the_floor_is_k_r_times_the_angle_and_holds_at_rest():
    """The wall's rolling spring: torque −k_r θ_r on the grain, k_r = 2.25 μ_r² R² k_n (R* = R for a
    wall), kept when the spin stops; capped at μ_r R F_n.  Measured as the torque with the spring
    minus that of the same ball without rolling resistance (the Mindlin part is the same)."""
    mu_r, dt, R = 0.1, 0.5, 0.5

    def torque(model, spin, then_rest=False, steps=1):
        e, g, _ = ball_on_floor(0.5, 0.0, mu_r=None if model is None else mu_r, model=model or "constant")
        e.v[:] = 0.0
        turn(e, spin, dt, steps, then_rest)
        return e.tq[0].copy(), e

    _, e = torque(None, [0.0, 0.0, 0.0])
    delta = R - e.x[0, 2]
    kn = 2.0 * ESTAR * math.sqrt(R * delta)
    kr = 2.25 * mu_r**2 * R**2 * kn
    cap = mu_r * R * (4.0 / 3.0 * ESTAR * math.sqrt(R) * delta**1.5)
    u = 1e-10  # elastic: k_r u dt ≪ cap
    for rest in (False, True):
        ts, es = torque("spring", [u, 0.0, 0.0], then_rest=rest, steps=2)
        tf, _ = torque(None, [u, 0.0, 0.0], then_rest=rest, steps=2)
        m = kr * 2 * u * dt
        assert m < 1e-3 * cap
        assert_allclose(ts - tf, [-m, 0.0, 0.0], rtol=1e-9, atol=1e-12 * m)
        assert es.hw.shape == (1, 2, 4)
        assert_allclose(es.hw[0, 0, 2:], [2 * u * dt, 0.0], rtol=1e-12)
    # fully mobilised: the torque at the cap, the angle cut back to cap / k_r
    ts, es = torque("spring", [0.0, 1.0, 0.0], steps=2)
    tf, _ = torque(None, [0.0, 1.0, 0.0], steps=2)
    assert_allclose(ts - tf, [0.0, -cap, 0.0], rtol=1e-9)
    assert_allclose(es.hw[0, 0, 2:], [0.0, cap / kr], rtol=1e-9)
    # as written: the floor's rolling torque on the grain, at the cap (a recorded step that turns it on)
    es.prm[K.P_PENDING] = dt
    es.step(0, record=True)
    tab = es.wall_table()
    assert_allclose(tab["wall_rolling_torque"][0, 0] / es.energy_j, [0.0, -cap, 0.0], rtol=1e-9)
    assert tab["wall_rolling_full"][0].tolist() == [True, False]
    # the lid is not touched: its angle stays zero
    assert np.all(es.hw[0, 1] == 0.0)


def test_wall_rolling_angle_survives_a_checkpoint_and_refuses_the_other_model():
    a, _, R = ball_on_floor(0.5, mu_r=0.1, model="spring")
    a.w[0] = [0.0, 2e-6 / R, 0.0]
    a.step(30)
    assert np.any(a.hw[0, 0, 2:] != 0.0)
    b, _, _ = ball_on_floor(0.5, mu_r=0.1, model="spring")
    b.load_state(a.state_arrays())
    a.step(50)
    b.step(50)
    np.testing.assert_array_equal(a.w, b.w)
    np.testing.assert_array_equal(a.hw, b.hw)
    with pytest.raises(ValueError, match="another rolling resistance model"):
        ball_on_floor(0.5, mu_r=0.1, model="constant")[0].load_state(a.state_arrays())
