"""relax.compression: the RLP servo modes (schedule, hold, preload) stay stable and resume bit for bit."""

import dataclasses

import numpy as np
import pytest

from relax import driver
from relax.scene import Scene, SceneError

# a small dilute RLP start (random sequential addition, N = 120, phi = 0.3), mu = 1e6: the
# high-friction end of the line, where the loose structures of the study creep
BASE = {"stop.max_steps": 20_000}


def scene(n=120, **params):
    sc = Scene.from_toml("rlp-line").with_params(**{**BASE, **params})
    return dataclasses.replace(sc, n=n, seed=3).with_mu(1e6)


def finite(out):
    return all(np.all(np.isfinite(a)) for a in (out.positions, out.box, out.contacts["fn"], out.contacts["ft"]))


@pytest.mark.parametrize(
    "params, stages",
    [
        ({"protocol.fast_inertial_number": 1.0, "effects.pressure.max_inertial_number": 1.0}, {"servo"}),
        ({"protocol.fast_inertial_number": 0.1, "protocol.switch_pressure": 0.2}, {"servo"}),
        ({"protocol.compression": "hold", "protocol.fast_inertial_number": 0.1}, {"compress", "hold"}),
        ({"protocol.preload_pressure": 1e5, "protocol.fast_inertial_number": 0.1}, {"preload"}),
    ],
)
def test_modes_stay_finite_and_walk_their_stages(params, stages):
    # the fastest setting the scene allows (inertial number 1 all the way) included: a dense
    # inertial flow, but no blow-up; grains without contacts (rattlers) are among the 120
    trace = []
    out = driver.run(scene(**params), progress=False, trace=trace)
    assert finite(out)
    assert out.packing_fraction < driver.PHI_MAX
    seen = {t["stage"] for t in trace}
    assert stages <= seen, seen
    assert out.n == 120 and out.info["n_rattlers"] < out.n


def test_preload_resumes_bit_for_bit(tmp_path):
    # the preload's stage lives in the checkpoint: stop inside it, resume, compare with one run
    sc = scene(**{"protocol.preload_pressure": 1e5, "protocol.fast_inertial_number": 0.1})
    whole = driver.run(sc, progress=False, max_steps=12_000)
    ck = tmp_path / "c.ckpt.h5"
    driver.run(sc, progress=False, max_steps=6_000, checkpoint=ck)
    from relax.checkpoint import read_checkpoint

    assert read_checkpoint(ck)[1]["compression"]["stage"] == "preload"
    resumed = driver.run(sc, progress=False, max_steps=12_000, checkpoint=ck, resume=True)
    assert resumed.info["steps"] == whole.info["steps"] == 12_000
    np.testing.assert_array_equal(resumed.positions, whole.positions)
    np.testing.assert_array_equal(resumed.contacts["fn"], whole.contacts["fn"])
    np.testing.assert_array_equal(resumed.box, whole.box)


def test_bad_mode_settings_are_refused(tmp_path):
    from hardpack.builtin import resolve

    bad = tmp_path / "bad.toml"
    bad.write_text(
        resolve("scene", "rlp-line").read_text().replace("[protocol]\n", '[protocol]\ncompression = "squeeze"\n')
    )
    with pytest.raises(SceneError, match=r"bad.toml:\d+: protocol.compression"):
        Scene.from_toml(bad)
    with pytest.raises(ValueError, match="preload_pressure: needs protocol.compression = 'servo'"):
        driver.run(scene(**{"protocol.compression": "hold", "protocol.preload_pressure": 1e5}), progress=False)
    with pytest.raises(ValueError, match="preload_pressure: must exceed effects.pressure.target"):
        driver.run(scene(**{"protocol.preload_pressure": 1e3}), progress=False)


def test_two_grains_are_refused_before_work():
    with pytest.raises(ValueError, match="box"):
        driver.run(scene(n=2), progress=False)


def test_default_rlp_servo_is_the_engine_cap():
    # the default (plain servo, no schedule) leaves the kernel's own cap alone: bit-identical to
    # the same scene with the controller's keys written out at their defaults
    a = driver.run(scene(**{"stop.max_steps": 4_000}), progress=False)
    b = driver.run(
        scene(**{"stop.max_steps": 4_000, "protocol.compression": "servo", "protocol.fast_inertial_number": 0.0}),
        progress=False,
    )
    np.testing.assert_array_equal(a.positions, b.positions)
