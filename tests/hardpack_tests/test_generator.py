"""Lubachevsky–Stillinger generator: input checks, near-jamming stability, physics.

Literature values
-----------------
Carnahan–Starling equation of state of the hard-sphere fluid,
p = PV/(NkT) = (1 + φ + φ² − φ³)/(1 − φ)³ (Carnahan & Starling, J. Chem.
Phys. 51, 635 (1969)); accurate to ~0.1 % against simulation up to φ ≈ 0.5.
Random close packing of equal spheres by fast LS compression: φ_J ≈ 0.64,
isostatic Z = 6 among non-rattlers (Skoge et al., PRE 74, 041127 (2006);
Donev et al., PRE 71, 011105 (2005)).
"""

import math
import time

import numpy as np
import pytest
from helpers import fcc_positions

import hardpack
from hardpack import generator as G


def z_nonrattlers(pk, gap=1e-9):
    i, j, _, _ = hardpack.near_pairs(pk.positions, pk.radii, pk.box, gap)
    ratt = hardpack.find_rattlers(pk.n, i, j, 4)
    z, _ = hardpack.coordination(pk.n, i, j, ratt)
    return z, int(ratt.sum())


def carnahan_starling(phi):
    return (1 + phi + phi**2 - phi**3) / (1 - phi) ** 3


def fcc(cells, d=1.0):
    """Touching spheres of diameter d on the FCC lattice: (positions, radii, box) arrays."""
    a = d * math.sqrt(2.0)
    pts = fcc_positions(cells, a)
    return pts, np.full(len(pts), 0.5 * d), np.full(3, cells * a)


# ------------------------------------------------------------ input checks
@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if any placement or event kernel is reached."""
    import hardpack._ls_kernel as K
    import hardpack._ls_place as P

    def boom(*a, **k):
        raise AssertionError("work started before the input was validated")

    monkeypatch.setattr(K, "run_window", boom)
    monkeypatch.setattr(P, "rsa_place", boom)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(n=1), "n"),
        (dict(n=G.MAX_N + 1), "n"),
        (dict(radii=[0.5, np.nan, 0.5]), "radii"),
        (dict(radii=[0.5, -0.1, 0.5]), "radii"),
        (dict(radii=[0.5, 0.0, 0.5]), "radii"),
        (dict(n=100, target_phi=0.75), "target_phi"),
        (dict(n=100, target_phi=1.2, polydispersity=0.1), "target_phi"),
        (dict(n=100, stop_pressure=0.5), "stop_pressure"),
        (dict(n=100, growth_rate=-1.0), "growth_rate"),
        (dict(n=100, growth_rate=float("nan")), "growth_rate"),
        (dict(n=100, growth_rate=1e200), r"growth_rate: 1e\+200 is outside the allowed range \[0, 100\]"),
        (dict(n=100, growth_rate=1e300), "growth_rate"),
        (dict(n=100, final_growth_rate=1e200), r"final_growth_rate: .*\(0, 100\]"),
        (dict(n=100, final_pressure=float("nan")), "final_pressure"),
        (dict(n=100, phi_init=0.5), "phi_init"),
        (dict(n=100, polydispersity=1.5), "polydispersity"),
    ],
)
def test_bad_input_is_rejected_before_work(no_work, kwargs, field):
    with pytest.raises(ValueError, match=field):
        G.generate(progress=False, **kwargs)


def test_nan_and_overlapping_positions_rejected(no_work):
    pos = np.array([[1.0, 1, 1], [2.5, 1, 1], [4.0, 1, 1]])
    box = [6.0, 6.0, 6.0]
    bad = pos.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="positions: particle 1"):
        G.generate(radii=[0.5] * 3, positions=bad, box=box, progress=False)
    over = pos.copy()
    over[1, 0] = 1.9  # 0.9 apart, diameters 1
    with pytest.raises(ValueError, match="overlap"):
        G.generate(radii=[0.5] * 3, positions=over, box=box, progress=False)


# ------------------------------------------------------- near-jamming runs
def test_jams_to_1e12_without_overlap():
    pk = G.generate(300, seed=4, growth_rate=0.05, progress=False)
    info = pk.info
    assert info["stop_reason"] == "pressure"
    assert info["reduced_pressure"] >= 1e12
    assert info["max_overlap"] < 1e-9
    assert 0.62 < pk.phi < 0.66
    for key in (
        "generator",
        "coordinon_version",
        "seed",
        "growth_rate",
        "stop_pressure",
        "target_phi",
        "phi_init",
        "polydispersity",
        "collisions",
        "wall_time_s",
        "reduced_pressure",
        "stop_reason",
        "max_overlap",
        "pressure_history",
    ):
        assert key in info, key
    assert info["generator"] == "lubachevsky-stillinger"
    h = info["pressure_history"]
    assert h.ndim == 2 and h.shape[1] == 4 and np.all(np.diff(h[:, 1]) >= 0)
    assert abs(pk.mean_diameter - 1.0) < 1e-12


def test_size_ratio_1_to_5():
    pk = G.generate(120, size_ratio=5.0, seed=2, growth_rate=0.05, progress=False)
    assert sorted(set(np.round(pk.radii / pk.radii.min(), 9))) == [1.0, 5.0]
    assert pk.info["stop_reason"] == "pressure"
    assert pk.info["max_overlap"] < 1e-9


@pytest.mark.parametrize("n", [2, 3, 5, 16, 64])
def test_small_n_jams(n):
    pk = G.generate(n, seed=1, growth_rate=0.05, progress=False, max_time=60)
    assert pk.info["stop_reason"] in ("pressure", "self_contact")
    assert pk.info["max_overlap"] < 1e-9


@pytest.mark.slow
def test_n10000_jams():
    pk = G.generate(10000, seed=1, progress=False)
    assert pk.info["stop_reason"] == "pressure"
    assert pk.info["max_overlap"] < 1e-9
    assert 0.63 < pk.phi < 0.65


def test_spheres_starting_in_contact(rng):
    """Dimers of exactly touching spheres, and a touching chain, jam without overlap."""
    L = 8.0
    centres = (np.array(list(np.ndindex(4, 4, 4))) + 0.5) * (L / 4)  # 64 sites, 2 apart
    dirs = rng.normal(size=(64, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    pos = np.concatenate([centres - 0.5 * dirs, centres + 0.5 * dirs])  # each pair at distance 1 = σ
    pk = G.generate(radii=np.full(128, 0.5), positions=pos, box=L, seed=1, growth_rate=0.05, progress=False)
    assert pk.info["stop_reason"] == "pressure"
    assert pk.info["max_overlap"] < 1e-9


def test_fcc_without_free_volume_stops_clearly():
    pos, radii, box = fcc(3)
    assert hardpack.Packing(pos, radii, box).phi == pytest.approx(math.pi / math.sqrt(18), rel=1e-12)
    t0 = time.perf_counter()
    pk = G.generate(radii=radii, positions=pos, box=box, seed=1, progress=False)
    assert time.perf_counter() - t0 < 60
    assert pk.info["stop_reason"] == "no_free_volume"
    assert pk.info["max_overlap"] < 1e-9
    assert pk.phi == pytest.approx(math.pi / math.sqrt(18), rel=1e-6)


# ----------------------------------------------------------------- physics
@pytest.fixture(scope="module")
def fluid045():
    st = G.init(1000, seed=5)
    G.run(st, growth_rate=0.1, target_phi=0.45)
    G.run(st, growth_rate=0.0, max_collisions=st.collisions + 100_000)  # equilibrate
    return st


def test_momentum_and_energy_conserved_without_growth(fluid045):
    st = fluid045
    p0 = st.velocities.sum(axis=0)
    e0 = 0.5 * np.sum(st.velocities**2)
    c0 = st.collisions
    G.run(st, growth_rate=0.0, max_collisions=c0 + 200_000)
    assert st.collisions - c0 == 200_000
    dp = np.abs(st.velocities.sum(axis=0) - p0).max()
    assert dp < 1e-11 * st.n  # round-off only: unit masses, equal and opposite kicks
    e1 = 0.5 * np.sum(st.velocities**2)
    assert abs(e1 - e0) / e0 < 1e-10


def _measured_pressure(st, collisions):
    c0 = st.collisions
    k0 = len(st.pressure_history)
    t0 = st.time
    G.run(st, growth_rate=0.0, max_collisions=c0 + collisions)
    h = np.asarray(st.pressure_history[k0:])
    dt = np.diff(np.concatenate([[t0], h[:, 0]]))
    return float(np.sum(h[:, 3] * dt) / np.sum(dt))  # time-weighted mean


def test_carnahan_starling_at_045(fluid045):
    p = _measured_pressure(fluid045, 600_000)
    assert p == pytest.approx(carnahan_starling(0.45), rel=0.01)


def test_carnahan_starling_at_030():
    st = G.init(1000, seed=6, phi_init=0.30)
    G.run(st, growth_rate=0.0, max_collisions=50_000)  # equilibrate the RSA start
    p = _measured_pressure(st, 400_000)
    assert p == pytest.approx(carnahan_starling(0.30), rel=0.01)


@pytest.mark.slow
def test_n2000_fast_compression_is_random_close_packed():
    """Issue 2 item 6: N=2000 at growth rate 0.01 (final approach 10x slower) jams at 0.630–0.650, Z = 6 ± 0.1."""
    pk = G.generate(2000, seed=2, growth_rate=0.01, final_growth_rate=0.001, progress=False)
    assert pk.info["stop_reason"] == "pressure"
    assert 0.630 <= pk.phi <= 0.650
    z, _ = z_nonrattlers(pk)
    assert z == pytest.approx(6.0, abs=0.10)


def test_slow_final_approach_is_near_isostatic():
    """Default-suite version of the N=2000 check: N=500 (Z noisier, ±0.15), 10x slower final approach.

    The constant-rate run of the same start stays hypostatic (Z − 6 ≈ −0.4, docs/generator.md),
    so this fails if the final-approach switch or the contact physics regress.
    """
    pk = G.generate(500, seed=2, growth_rate=0.02, final_growth_rate=0.002, progress=False)
    assert pk.info["stop_reason"] == "pressure"
    assert 0.630 <= pk.phi <= 0.650
    z, nr = z_nonrattlers(pk)
    assert z == pytest.approx(6.0, abs=0.15)
    assert nr < 0.05 * pk.n


def test_shipped_n2000_packing_is_random_close_packed(data_small):
    """The same facts for the shipped N=2000 packing (made by the CLI, see data_small/README.md)."""
    pk = hardpack.read(data_small / "ls_n2000_s2.h5")
    assert pk.n == 2000 and pk.info["growth_rate"] >= 0.01
    assert pk.info["stop_reason"] == "pressure" and pk.info["reduced_pressure"] >= 1e12
    assert 0.630 <= pk.phi <= 0.650
    z, _ = z_nonrattlers(pk)
    assert z == pytest.approx(6.0, abs=0.10)
    assert pk.info["max_overlap"] < 1e-9


def test_faster_growth_gives_looser_packing():
    """φ_J decreases with the growth rate (Skoge et al. 2006, Fig. 1), N=400."""
    fast = G.generate(400, seed=3, growth_rate=1.0, stop_pressure=1e6, progress=False)
    slow = G.generate(400, seed=3, growth_rate=0.01, stop_pressure=1e6, progress=False)
    assert fast.phi < slow.phi - 0.01


# ------------------------------------------------------- driver and state
def test_state_shapes_and_checkpoint_roundtrip_is_exact(tmp_path):
    st = G.init(300, seed=7, polydispersity=0.1)
    assert st.positions.shape == (300, 3) and st.velocities.shape == (300, 3)
    assert st.diameters.shape == (300,) and st.box.shape == (3,)
    assert st.diameters.mean() == pytest.approx(1.0)
    assert np.abs(st.velocities.sum(axis=0)).max() < 1e-12
    assert st.phi == pytest.approx(0.3)
    assert G.run(st, growth_rate=0.05, max_collisions=30_000) == "max_collisions"
    path = tmp_path / "s.ckpt.h5"
    G.save_state(st, path)
    back = G.load_state(path)
    for key in ("positions", "velocities", "diameters", "box"):
        np.testing.assert_array_equal(getattr(back, key), getattr(st, key))
    assert (back.sigma, back.time, back.collisions) == (st.sigma, st.time, st.collisions)
    # continuing the loaded state is the same trajectory as continuing the original
    G.run(st, growth_rate=0.05, max_collisions=60_000)
    G.run(back, growth_rate=0.05, max_collisions=60_000)
    np.testing.assert_array_equal(back.positions, st.positions)
    assert back.collisions == st.collisions == 60_000


def test_target_phi_stops_exactly():
    pk = G.generate(400, seed=2, target_phi=0.55, growth_rate=0.05, progress=False)
    assert pk.info["stop_reason"] == "target_phi"
    assert pk.phi == pytest.approx(0.55, rel=1e-9)
    assert pk.info["max_overlap"] < 1e-9


def test_given_radii_and_size_distribution():
    r = np.linspace(0.4, 0.6, 200)
    pk = G.generate(radii=r, seed=1, max_collisions=20_000, progress=False)
    assert pk.info["stop_reason"] == "max_collisions"
    np.testing.assert_allclose(np.sort(pk.radii) / pk.radii.mean(), np.sort(r) / r.mean(), rtol=1e-12)
    poly = G.init(2000, seed=1, polydispersity=0.1)
    assert np.std(poly.diameters) / np.mean(poly.diameters) == pytest.approx(0.1, rel=0.1)
