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
from relax_helpers import ESTAR, engine

from relax import _kernels_step as K


def ball_on_floor(mu, v0=1e-6, mu_r=None):
    R = 0.5
    m = 4.0 / 3.0 * math.pi * R**3
    effects = ("hertz", "friction", "gravity") + (() if mu_r is None else ("rolling",))
    kw = {} if mu_r is None else {"effects__rolling__mu_r": mu_r}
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


@pytest.mark.parametrize("mu_r", [0.002, 0.01])
def test_rolling_resistance_at_the_floor_decelerates_at_five_sevenths_mu_r_g(mu_r):
    v0 = 1e-6
    e, g, R = ball_on_floor(1.0, v0, mu_r=mu_r)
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
