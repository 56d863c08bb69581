"""The multi-threaded relax kernel (relax/_tpl_ppairs.py, PAR in relax/_tpl_step.py) against the serial one.

Claim under test: for any number of threads (and of blocks of the pair loop) the results are
the serial kernel's bit for bit -- positions, velocities, spins, forces, tangential history,
statistics, the servo's box -- so a run may resume with another thread count.  The default
suite runs the RCP-line scene (pressure servo, local damping, restitution damping) on the
shipped N = 2000 packing at mu = 0 and mu = 0.5; the other effect sets (rolling, Tsuji damping,
background damping, FIRE, gravity walls) are `slow` (each compiles its own parallel kernel, ~1 min).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from relax_helpers import engine as make_engine

import relax
from hardpack import read
from relax import _threads
from relax.engine import Engine

pytestmark = pytest.mark.skipif(_threads.numba_pool() < 2, reason="numba's thread pool has one thread")

ENGINE_ARRAYS = ("x", "v", "w", "f", "tq", "hist", "hw", "stiff", "stats", "prm", "box", "start")


def _scene():
    # the RCP line unjammed by dphi = 2e-4 instead of 5e-3, so that the grains touch again within
    # 2000 steps (about 5900 contacts at mu = 0, 4700 at mu = 0.5, some sliding)
    from hardpack.builtin import resolve

    return relax.Scene.from_toml(resolve("scene", "rcp-line")).with_params(protocol__unjam_dphi=2e-4)


def _assert_same_result(a, b):
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.velocities, b.velocities)
    assert np.array_equal(a.box, b.box)
    for key in ("i", "j", "shift", "overlap", "fn", "ft", "sliding"):
        assert np.array_equal(a.contacts[key], b.contacts[key]), key
    for key in ("force_residual", "torque_residual"):
        assert np.array_equal(a.particle_data[key], b.particle_data[key]), key
    for key in ("Z", "pressure", "steps", "phi", "ke_per_grain", "max_unbalanced_force_ratio", "simulated_time_s"):
        assert np.array_equal(a.info[key], b.info[key], equal_nan=True), key


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_two_threads_give_the_serial_bits_on_the_rcp_line(data_small, mu):
    # N = 2000, 2000 steps of re-jamming under the servo: neighbour-list rebuilds, the servo's
    # virial every step, (with mu) Coulomb sliding and history remapping
    packing = read(data_small / "ls_n2000_s2.h5")
    scene = _scene()
    one = relax.run(scene, packing.copy(), mu=mu, progress=False, max_steps=2000, threads=1)
    two = relax.run(scene, packing.copy(), mu=mu, progress=False, max_steps=2000, threads=2)
    assert one.info["threads"] == 1 and two.info["threads"] == 2
    assert two.info["steps"] == 2000 and two.info["n_contacts"] > 3000
    _assert_same_result(one, two)


def test_block_count_does_not_change_the_bits(data_small, monkeypatch):
    # 7 blocks on 2 threads: more cross pairs, blocks of unequal work; still the serial bits
    packing = read(data_small / "ls_n2000_s2.h5")
    scene = _scene()
    one = relax.run(scene, packing.copy(), mu=0.5, progress=False, max_steps=600, threads=1)
    original = Engine.set_threads

    def seven_blocks(self, threads, adapt=False):
        original(self, threads, adapt)
        if self.threads > 1:
            self.blocks = 7
            self._reset_split()

    monkeypatch.setattr(Engine, "set_threads", seven_blocks)
    seven = relax.run(scene, packing.copy(), mu=0.5, progress=False, max_steps=600, threads=2)
    _assert_same_result(one, seven)


class _Alternating(_threads.ThreadTuner):
    """A tuner that ignores the clock: 2, 1, 1, 2, 2, 1, 1, ... threads, call after call."""

    def choose(self):
        self.calls += 1
        return self.threads if (self.calls // 2) % 2 == 0 else 1


def test_threads_chosen_call_by_call_give_the_serial_bits(data_small, monkeypatch):
    # threads=None with the tuner: each chunk on 1 or 2 threads (here forced to alternate), the
    # serial bits at every switch
    packing = read(data_small / "ls_n2000_s2.h5")
    scene = _scene()
    one = relax.run(scene, packing.copy(), mu=0.5, progress=False, max_steps=2000, threads=1)
    monkeypatch.setattr(_threads, "AUTO_MIN_GRAINS", 1000)
    monkeypatch.setattr(_threads, "ThreadTuner", _Alternating)
    auto = relax.run(scene, packing.copy(), mu=0.5, progress=False, max_steps=2000, threads=None)
    assert auto.info["threads"] == 2
    assert 0 < auto.info["steps_multithreaded"] < 2000
    assert one.info["steps_multithreaded"] == 0
    _assert_same_result(one, auto)


def test_uneven_split_gives_the_serial_bits(data_small, monkeypatch):
    # the balancer may move the block boundary anywhere: a 10 % / 90 % split, held fixed
    packing = read(data_small / "ls_n2000_s2.h5")
    scene = _scene()
    one = relax.run(scene, packing.copy(), mu=0.5, progress=False, max_steps=600, threads=1)

    def lopsided(self):
        self.split = np.array([0.0, 0.1, 1.0])[: self.blocks + 1] if self.blocks == 2 else self.split
        self.tcyc[:] = 0.0

    monkeypatch.setattr(Engine, "_balance", lopsided)
    uneven = relax.run(scene, packing.copy(), mu=0.5, progress=False, max_steps=600, threads=2)
    _assert_same_result(one, uneven)


def test_balance_gives_the_slower_thread_fewer_grains():
    # ticks of one call: block 1 took twice as long for the same share -> it gets less, damped
    e = make_engine(np.random.default_rng(0).random((40, 3)) * 5.0, np.full(40, 0.3), np.full(3, 5.0))
    e.blocks = 2
    e._reset_split()
    e.tcyc[:] = [1.0e6, 2.0e6]
    e._balance()
    # speeds 0.5 / 1e6 and 0.25 / 1e6 ask for 2/3 and 1/3; half-way from 1/2: 7/12 and 5/12
    np.testing.assert_allclose(e.split, [0.0, 7.0 / 12.0, 1.0], rtol=1e-12)
    assert np.all(e.tcyc == 0.0)
    e.tcyc[:] = [1.0e6, 0.0]  # a block without ticks (empty or not run): the split stays
    e._balance()
    np.testing.assert_allclose(e.split, [0.0, 7.0 / 12.0, 1.0], rtol=1e-12)
    for _ in range(60):  # a stalled thread: its share shrinks to the floor (a quarter of 1/2, renormalised)
        e.tcyc[:] = [1.0, 1.0e12]
        e._balance()
    # fixed point of w = 0.125 / (1 - w/2 + 0.125): w = 1.125 - sqrt(1.125^2 - 0.25)
    assert 1.0 - e.split[1] == pytest.approx(1.125 - math.sqrt(1.125**2 - 0.25), rel=1e-6)


def test_resume_with_another_thread_count_is_bit_for_bit(data_small, tmp_path):
    # the thread count is not in the checkpoint's fingerprint: 2 threads to step 800, then 1
    packing = read(data_small / "ls_n2000_s2.h5")
    scene = _scene()
    ref = relax.run(scene, packing.copy(), mu=0.5, progress=False, max_steps=1600, threads=1)
    ck = tmp_path / "run.ckpt.npz"
    relax.run(scene, packing.copy(), mu=0.5, progress=False, max_steps=800, threads=2, checkpoint=ck)
    assert ck.is_file()
    resumed = relax.run(
        scene, packing.copy(), mu=0.5, progress=False, max_steps=1600, threads=1, checkpoint=ck, resume=True
    )
    _assert_same_result(ref, resumed)


def test_parallel_neighbour_list_is_the_serial_list(data_small):
    from relax._kernels_neighbors import build_half_list, build_half_list_par

    p = read(data_small / "ls_n2000_s2.h5")
    x = np.mod(p.positions, p.box)
    periodic = np.array([True, True, True])
    out = []
    for build in (build_half_list, build_half_list_par):
        st = np.zeros(p.n + 1, np.int64)
        nbj = np.zeros(20 * p.n, np.int64)
        nbs = np.zeros((20 * p.n, 3), np.int32)
        need = build(x, p.radii, p.box, periodic, 0.1, st, nbj, nbs)
        out.append((need, st, nbj[:need], nbs[:need]))
    assert out[0][0] == out[1][0] > 4 * p.n
    for a, b in zip(out[0][1:], out[1][1:]):
        assert np.array_equal(a, b)
    # too small a buffer: both report the same need
    st = np.zeros(p.n + 1, np.int64)
    assert (
        build_half_list_par(x, p.radii, p.box, periodic, 0.1, st, np.zeros(10, np.int64), np.zeros((10, 3), np.int32))
        == out[0][0]
    )


def test_resolve_threads_default_and_validation(monkeypatch):
    monkeypatch.setattr(_threads, "available_cores", lambda: 2)
    assert _threads.resolve_threads(None, 100) == 1  # small runs: one thread
    assert _threads.resolve_threads(None, _threads.AUTO_MIN_GRAINS) == min(2, _threads.numba_pool())
    assert _threads.resolve_threads(1, 10**6) == 1
    assert _threads.resolve_threads(10**6, 10**6) == _threads.numba_pool()  # capped at numba's pool
    assert _threads.resolve_threads(np.int64(2), 10) == 2
    for bad in (0, -1, 1.5, "2", True):
        with pytest.raises(ValueError, match="threads"):
            _threads.resolve_threads(bad, 10)


def _engine_pair(effects, mu, positions, radii, box, **kw):
    a = make_engine(positions, radii, box, effects=effects, mu=mu, **kw)
    b = make_engine(positions, radii, box, effects=effects, mu=mu, **kw)
    b.set_threads(2)
    return a, b


def _assert_same_engines(a, b):
    for name in ENGINE_ARRAYS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    ta, tb = a.evaluate(), b.evaluate()
    for key in ta:
        assert np.array_equal(ta[key], tb[key]), key


@pytest.mark.slow
@pytest.mark.parametrize(
    "effects, mu, kw",
    [
        (
            ("rolling", "background_damping"),
            0.5,
            dict(
                effects__hertz__damping="tsuji",
                effects__rolling__mu_r=0.05,
                effects__background_damping__translational=1e4,
                effects__background_damping__rotational=1e4,
            ),
        ),
        (
            ("rolling",),
            0.0,
            dict(effects__hertz__damping="viscous", effects__hertz__gamma=1e5, effects__rolling__mu_r=0.05),
        ),
        # the rolling spring: its angle is per-entry history, written once by the block that owns the pair
        (
            ("rolling", "local_damping"),
            0.5,
            dict(
                effects__hertz__damping="restitution",
                effects__rolling__mu_r=0.05,
                effects__rolling__model="spring",
                effects__local_damping__alpha=0.7,
            ),
        ),
        # FIRE's sums run serially in grain order in the threaded kernel too
        (
            ("fire", "local_damping"),
            0.5,
            dict(effects__hertz__damping="restitution", effects__local_damping__alpha=0.7),
        ),
    ],
)
def test_other_effect_sets_give_the_serial_bits(data_small, effects, mu, kw):
    p = read(data_small / "ls_n2000_s2.h5")
    rng = np.random.default_rng(3)
    a, b = _engine_pair(effects, mu, p.positions, p.radii * 1.002, p.box, **kw)
    v = rng.normal(size=a.v.shape) * 1e-4
    a.v[:] = v
    b.v[:] = v
    for _ in range(10):
        a.step(300)
        b.step(300)
    _assert_same_engines(a, b)


@pytest.mark.slow
def test_gravity_walls_give_the_serial_bits():
    rng = np.random.default_rng(5)
    n = 3000
    box = np.array([14.0, 14.0, 20.0])
    # a loose random stack (jittered lattice) falling onto the floor
    g = np.stack(np.meshgrid(np.arange(13), np.arange(13), np.arange(18), indexing="ij"), -1).reshape(-1, 3)
    pos = (g[:n] + 0.55 + rng.uniform(-0.03, 0.03, size=(n, 3))).astype(float)
    radii = np.full(n, 0.5)
    kw = dict(effects__gravity__g=9.81, effects__rolling__mu_r=0.02, effects__local_damping__alpha=0.3)
    a, b = _engine_pair(("gravity", "rolling", "local_damping"), 0.5, pos, radii, box, **kw)
    for _ in range(10):
        a.step(300)
        b.step(300)
    assert a.stats[10] > 0 and a.stats[2] > 0  # wall and grain contacts by now (S_NWALL, S_NC)
    _assert_same_engines(a, b)


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_cross_pairs_of_an_unsorted_packing_give_the_serial_bits(data_small, mu):
    # the pair loops themselves, serial and threaded (2 blocks), on the same state of an engine
    # built from raw, unsorted grains: half of all contacts are then cross pairs (a cross pass that
    # compiled its pair law differently put |F_n| one ulp off on half of them, 2026-12-16)
    from relax import _kernels_step as K
    from relax._kernels_codegen import kernel_module

    p = read(data_small / "ls_n2000_s2.h5")
    e = make_engine(p.positions, p.radii * 1.002, p.box, mu=mu, effects__hertz__damping="restitution")
    e.v[:] = np.random.default_rng(3).normal(size=e.v.shape) * 1e-4
    if e.rot:
        e.w[:] = np.random.default_rng(4).normal(size=e.w.shape) * 1e-4
        e.step(5)  # tangential springs in the history
    fric = bool(e.fric)
    keys = (K.P_ESTAR, K.P_G8, K.P_MU, K.P_DAMP, K.P_XT, K.P_MUR, K.P_WEPS, K.P_ETAR)
    law = K.PairLaw(*[float(e.prm[i]) for i in keys], 1.0, 0.0)  # rbound 1: no dashpot
    out = []
    for threaded in (False, True):
        f, tq, stiff, hist = np.zeros_like(e.f), np.zeros_like(e.tq), np.zeros(e.n), e.hist.copy()
        m = K.Motion(
            e.x.reshape(-1), e.v.reshape(-1), e.w.reshape(-1), f.reshape(-1), tq.reshape(-1), stiff, e.hw, e.box
        )
        nl = K.NeighbourList(e.start, e.nbj, e.nbs.reshape(-1), hist.reshape(-1), e.xref, e.box_ref, e.periodic)
        g = K.Grains(e.R, e.inv_m, e.sq_inv_m, e.inv_I)
        if threaded:
            par = kernel_module("ppairs", fric=fric, roll=False, rspr=False, dmode=2)
            cross = par.cross_structure(e.start, e.nbj, np.array([0.0, 0.5, 1.0]))
            assert cross.ck.shape[0] > 0.3 * e.start[-1]  # many cross pairs
            with _threads.numba_threads(2):
                sums = par.pair_forces(
                    m, g, nl, law, cross, par.work_arrays(cross.ck.shape[0], e.nbj.shape[0], 2), True, np.zeros(2)
                )
        else:
            z1, zb = np.zeros(0), np.zeros(0, np.bool_)
            empty = K.Records(z1, z1, z1, zb, zb, e.rec_w, z1, zb)
            sums = kernel_module("pairs", fric=fric, roll=False, rspr=False, dmode=2, rec=False).pair_forces(
                m, g, nl, law, empty
            )
        out.append((f, tq, stiff, hist, sums))
    (f1, t1, s1, h1, r1), (f2, t2, s2, h2, r2) = out
    assert np.array_equal(f1, f2) and np.array_equal(s1, s2) and np.array_equal(h1, h2) and r1 == r2
    if e.rot:
        assert np.array_equal(t1, t2)
