"""The FIRE effect (relax/_tpl_step.py: fire_mix) against a numpy reference, and its hard cases.

FIRE (Bitzek et al., PRL 97, 170201, 2006) mixes the velocities toward the forces before every
kick and stops the grains when the power F·v turns negative.  The reference below applies the
same rule in numpy between single steps of a kernel without it; the two differ only by the
order and fusion of the float sums (F·v, |v|, |F|), so they agree to rounding.
"""

import dataclasses
import math

import numpy as np
import pytest
from relax_helpers import assert_resumes_bit_for_bit
from relax_helpers import engine as make_engine

from hardpack.builtin import resolve
from relax import _kernels_step as K
from relax import driver
from relax.scene import Scene, SceneError


def _compressed_random(n=64, phi=0.60, seed=4):
    # grains placed at random and overlapping (no start from an equilibrium): strong forces,
    # so the power turns negative a few times within 1000 steps (3 resets)
    rng = np.random.default_rng(seed)
    L = (n * math.pi / 6.0 / phi) ** (1.0 / 3.0)
    return rng.uniform(0.0, L, size=(n, 3)), np.full(n, 0.5), np.full(3, L)


def _reference_mix(e, state, a0=0.1, fa=0.99, nmin=5):
    """FIRE's rule in numpy on engine ``e`` (translation only: mu = 0), ``state`` = [a, npos, resets]."""
    v, f = e.v, e.f
    pw = float(np.sum(f * v))
    if pw > 0.0:
        a = state[0]
        ff = float(np.sum(f * f))
        if ff > 0.0:
            v[:] = (1.0 - a) * v + (a * math.sqrt(float(np.sum(v * v)) / ff)) * f
        state[1] += 1
        if state[1] > nmin:
            state[0] = a * fa
    else:
        v[:] = 0.0
        state[0], state[1] = a0, 0
        state[2] += 1


def test_fire_kernel_follows_the_numpy_rule():
    pos, radii, box = _compressed_random()
    fire = make_engine(pos, radii, box, effects=("fire",))
    plain = make_engine(pos, radii, box, effects=())
    assert fire.prm[K.P_FIRE_A] == 0.1 and fire.prm[K.P_FIRE_NMIN] == 5
    state = [0.1, 0, 0]
    for _ in range(1000):
        # the kernel mixes after each force evaluation and before the kick; so does the reference
        _reference_mix(plain, state)
        plain.step(1)
        fire.step(1)
    resets = int(fire.stats[K.S_FIRE_RESETS])
    assert resets == state[2] and resets >= 3  # the rule took the uphill branch, the same times
    assert fire.prm[K.P_FIRE_A] == pytest.approx(state[0], rel=1e-12)
    # measured: 1.1e-14 apart after 1000 steps (coordinates ~ 4); the sums' last bits, amplified
    np.testing.assert_allclose(fire.x, plain.x, rtol=0, atol=1e-11)
    np.testing.assert_allclose(fire.v, plain.v, rtol=1e-6, atol=1e-12 * np.abs(plain.v).max())


def test_fire_removes_kinetic_energy_on_an_uphill_step():
    # two grains pushed together by their velocities: F·v < 0 at the first evaluation, so FIRE
    # stops them before the kick (an undamped kernel would let them approach further)
    pos = [[5.0, 5.0, 5.0], [5.0, 5.0, 5.99]]
    e = make_engine(pos, [0.5, 0.5], [10.0] * 3, effects=("fire",))
    e.v[0] = [0.0, 0.0, 1e-3]
    e.v[1] = [0.0, 0.0, -1e-3]
    e.step(1)
    assert e.stats[K.S_FIRE_RESETS] == 1
    # after the reset the kick alone moves them: apart (v_z of grain 1 > 0)
    assert e.v[1, 2] > 0.0 > e.v[0, 2]


def _rlp(n=120, **params):
    # the rlp-line scene with [effects.fire] (its defaults, then ``params``), N = 120, mu = 1e6
    sc = Scene.from_toml("rlp-line")
    fire = {"effects.fire.alpha_start": 0.1, "effects.fire.f_alpha": 0.99, "effects.fire.n_min": 5}
    sc = dataclasses.replace(sc, n=n, seed=3, effects=sc.effects | {"fire"}, params={**fire, **sc.params})
    return sc.with_params(**{"stop.max_steps": 20_000, **params}).with_mu(1e6)


@pytest.mark.parametrize(
    "params",
    [
        {},  # mu = 1e6, grains without contacts (rattlers) among the 120
        {"protocol.fast_inertial_number": 1.0, "effects.pressure.max_inertial_number": 1.0},  # fastest setting
        # extreme mixing (v = |v| F/|F| every step): a crawl, still dilute (phi 0.37) at the step cap
        {"effects.fire.alpha_start": 1.0, "effects.fire.f_alpha": 1.0, "effects.fire.n_min": 0},
    ],
)
def test_fire_rlp_hard_cases_stay_finite(params):
    out = driver.run(_rlp(**params), progress=False)
    for arr in (out.positions, out.box, out.contacts["fn"], out.contacts["ft"]):
        assert np.all(np.isfinite(arr))
    assert 0.3 < out.packing_fraction < driver.PHI_MAX
    if out.info["converged"]:
        assert out.info["n_rattlers"] < out.n  # a force network carries the load


def test_fire_resumes_bit_for_bit(tmp_path):
    # FIRE's a and its step count live in prm, so a checkpoint carries them
    assert_resumes_bit_for_bit(_rlp(), tmp_path)


@pytest.mark.parametrize("key, bad", [("alpha_start", 0.0), ("f_alpha", 1.5), ("n_min", -1)])
def test_bad_fire_settings_are_refused(tmp_path, key, bad):
    text = resolve("scene", "rlp-line").read_text().replace("[effects.fire]", "[effects.old_fire]")
    path = tmp_path / f"bad_{key}.toml"
    path.write_text(text.split("[effects.old_fire]")[0] + f"\n[effects.fire]\n{key} = {bad}\n")
    with pytest.raises(SceneError, match=f"effects.fire.{key}"):
        Scene.from_toml(path)


def test_checkpoint_of_an_older_parameter_layout_is_refused(tmp_path):
    # the FIRE slots lengthened prm (20 -> 25 entries): an older checkpoint must be refused in words
    from relax.checkpoint import read_checkpoint, write_checkpoint

    sc = _rlp()
    ck = tmp_path / "c.ckpt.h5"
    driver.run(sc, progress=False, max_steps=400, checkpoint=ck)
    arrays, header = read_checkpoint(ck)
    arrays["prm"] = arrays["prm"][:20]
    write_checkpoint(ck, arrays, header)
    with pytest.raises(ValueError, match="prm of 20 entries, written by another coordinon version"):
        driver.run(sc, progress=False, max_steps=800, checkpoint=ck, resume=True)
