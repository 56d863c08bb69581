"""The Engine state object: exact continuation from its state, buffer growth, optional effects."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from relax_helpers import engine

from relax import _kernels_step as K
from relax.protocols import random_dilute


def dense(n=200, phi=0.6, seed=5):
    p = random_dilute(n, 0.3, seed)
    s = (0.3 / phi) ** (1 / 3)
    return p.positions * s, p.radii, p.box * s


def test_state_roundtrip_continues_bit_for_bit(rng):
    x, r, box = dense()
    kw = dict(
        mu=0.5,
        effects=("hertz", "local_damping"),
        effects__hertz__damping="restitution",
        effects__local_damping__alpha=0.5,
    )
    a = engine(x, r, box, **kw)
    a.step(500)
    state = a.state_arrays()
    a.step(700)
    b = engine(x, r, box, **kw)
    b.load_state(state)
    b.step(700)
    assert_allclose(b.x, a.x, rtol=0, atol=0)
    assert_allclose(b.w, a.w, rtol=0, atol=0)


def test_neighbour_buffer_grows_on_overflow():
    x, r, box = dense(300, 0.6)
    e = engine(x, r, box)
    e.nbj = np.zeros(8, np.int64)  # far too small: the kernel must report, the engine grow
    e.nbs = np.zeros((8, 3), np.int32)
    e.box_ref[:] = e.box * 2.0  # force a rebuild inside the kernel
    e.step(5)
    assert e.nbj.shape[0] >= e.start[-1] > 8


@pytest.mark.parametrize("model", ["constant", "spring"])
def test_gravity_walls_rolling_and_background_damping_settle(model):
    """A settling column with every optional effect: grains end at rest on the floor, inside the walls.

    g = 10^4 m/s² (a centrifuge) keeps the fall short in steps; the physics is the same.  Both
    rolling models (the spring keeps a rolling angle on the floor contacts too).
    """
    p = random_dilute(150, 0.15, seed=2, aspect_z=3.0, walls=True)
    e = engine(
        p.positions,
        p.radii,
        p.box,
        mu=0.5,
        effects=("gravity", "rolling", "background_damping"),
        effects__gravity__g=1e4,
        effects__rolling__mu_r=0.05,
        effects__rolling__model=model,
        effects__background_damping__translational=3000.0,
        effects__background_damping__rotational=3000.0,
        effects__hertz__damping="restitution",
        timestep__fraction=0.5,
    )
    assert not e.periodic[2]
    z0 = e.x[:, 2].mean()
    for _ in range(30):
        e.step(2000)
    assert np.all(np.isfinite(e.x))
    assert e.x[:, 2].mean() < 0.6 * z0
    assert e.x[:, 2].min() > 0.5 - 0.01 and e.x[:, 2].max() < e.box[2]
    assert e.stats[K.S_NWALL] > 10  # grains rest on the floor
    # the floor carries the weight: total wall force ≈ N m g once at rest
    weight = np.sum(e.mass) * e.prm[K.P_G]
    assert abs(e.f[:, 2].sum()) < 0.05 * weight
    # the wall contacts as written: the floor's normal forces carry the weight, no lid contact,
    # and the floor's friction forces stay within the Coulomb cone μ F_n
    e.evaluate()
    tab = e.wall_table()
    fn = tab["wall_fn"][:, 0, 2] / e.force_n
    assert abs(fn.sum() - weight) < 0.05 * weight
    assert not tab["wall_contact"][:, 1].any()
    ft = np.linalg.norm(tab["wall_ft"][:, 0], axis=1) / e.force_n
    assert np.all(ft <= 0.5 * fn * (1 + 1e-9))
    assert np.any(ft > 0)
    # and the floor's rolling torques stay within μ_r R F_n, at the cap where flagged
    mr = np.linalg.norm(tab["wall_rolling_torque"][:, 0], axis=1) / e.energy_j
    cap = 0.05 * e.R * fn
    assert np.all(mr <= cap * (1 + 1e-12)) and np.any(mr > 0)
    full = tab["wall_rolling_full"][:, 0]
    assert_allclose(mr[full], cap[full], rtol=1e-12)
