"""Shared helpers for the relax tests (not a test module)."""

import math

import numpy as np

from relax import _kernels_step as K
from relax.engine import Engine
from relax.material import Material

MAT = Material()
ESTAR = MAT.effective_young_reduced
GSTAR = MAT.effective_shear_reduced


def params(**kw):
    """Scene-style parameter dict (SI) with no damping unless asked."""
    p = {
        "effects.hertz.damping": "none",
        "effects.hertz.restitution": 0.5,
        "timestep.fraction": 0.2,
        "protocol.skin": 0.1,
        "effects.friction.tangential_damping": 1.0,
    }
    p.update({k.replace("__", "."): v for k, v in kw.items()})
    return p


def engine(positions, radii, box, effects=("hertz",), mu=0.0, **kw):
    eff = frozenset(effects) | {"hertz"}
    if mu > 0:
        eff = eff | {"friction"}
    return Engine(
        np.asarray(positions, float), np.asarray(radii, float), np.asarray(box, float), eff, params(**kw), MAT, 1e-4, mu
    )


def hertz_force(delta, r1=0.5, r2=0.5):
    """Closed-form Hertz force (reduced units): (4/3) E* sqrt(R*) delta^(3/2)."""
    rstar = r1 * r2 / (r1 + r2)
    return 4.0 / 3.0 * ESTAR * math.sqrt(rstar) * delta**1.5


def elastic_energy(eng):
    """Σ (8/15) E* √R* δ^{5/2} over contacts (reduced units), from a fresh evaluation."""
    t = eng.evaluate()
    rstar = eng.R[t["i"]] * eng.R[t["j"]] / (eng.R[t["i"]] + eng.R[t["j"]])
    return float(np.sum(8.0 / 15.0 * ESTAR * np.sqrt(rstar) * t["overlap"] ** 2.5))


def binary_restitution(damping, e_in, v, max_steps=400000):
    """Measured restitution of a head-on collision of two equal grains (R = 0.5, reduced units).

    The grains start 1e-9 apart and approach at relative speed ``v``; returns the relative
    rebound speed over ``v`` once they have touched and separated again.
    """
    pos = [[5.0, 5.0, 5.0], [5.0, 5.0, 6.0 + 1e-9]]
    e = engine(
        pos,
        [0.5, 0.5],
        [10.0] * 3,
        timestep__fraction=0.02,
        effects__hertz__damping=damping,
        effects__hertz__restitution=e_in,
    )
    e.v[0] = [0, 0, v / 2]
    e.v[1] = [0, 0, -v / 2]
    touched = False
    for _ in range(max_steps):
        e.step(1)
        gap = 1.0 - (e.x[1, 2] - e.x[0, 2])
        touched |= gap > 0
        if touched and gap <= 0:
            return (e.v[1, 2] - e.v[0, 2]) / v
    raise AssertionError("the grains did not separate")


def assert_resumes_bit_for_bit(scene, tmp_path, steps=3_000, split=1_400):
    """Run ``scene`` for ``steps`` in one go, and again checkpointed at ``split`` and resumed to
    ``steps``: positions, velocities and tangential forces must be the same bits.  Returns the
    checkpoint path (for tests that go on to refuse it)."""
    from relax import driver

    whole = driver.run(scene, progress=False, max_steps=steps)
    ck = tmp_path / "c.ckpt.h5"
    driver.run(scene, progress=False, max_steps=split, checkpoint=ck)
    resumed = driver.run(scene, progress=False, max_steps=steps, checkpoint=ck, resume=True)
    assert resumed.info["steps"] == whole.info["steps"] == steps
    np.testing.assert_array_equal(resumed.positions, whole.positions)
    np.testing.assert_array_equal(resumed.velocities, whole.velocities)
    np.testing.assert_array_equal(resumed.contacts["ft"], whole.contacts["ft"])
    return ck


def turn(e, spin, dt, steps=1, then_rest=False):
    """Evaluate ``e``'s forces ``steps`` times with grain 0 spinning at ``spin`` and a tangential
    increment of ``dt`` each (``step(0)``: no integration, so every other spin stays as it is),
    then, with ``then_rest``, once more with all spins stopped.  Returns ``e``."""
    for _ in range(steps):
        e.w[0] = spin
        e.prm[K.P_PENDING] = dt
        e.step(0)
    if then_rest:
        e.w[:] = 0.0
        e.prm[K.P_PENDING] = dt
        e.step(0)
    return e
