"""relax.run: the output contract, the RCP and RLP lines, hard cases and bad input."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import relax
from hardpack import read
from hardpack.packing import Packing

ROOT = Path(__file__).resolve().parents[2]
RCP = ROOT / "scenes" / "rcp-line.toml"
RLP = ROOT / "scenes" / "rlp-line.toml"


@pytest.fixture(scope="session")
def jammed_1000():
    """The shipped LS packing data_small/ls_n1000_s1.h5 (N = 1000, φ ≈ 0.641, geometric z ≈ 6).

    If it is missing (a checkout without data), the same packing is made with
    ``hardpack.generate(n=1000, seed=1)``.
    """
    shipped = ROOT / "data_small" / "ls_n1000_s1.h5"
    if shipped.is_file():
        return read(shipped)
    import hardpack

    return hardpack.generate(n=1000, seed=1, progress=False)


def test_output_contract(jammed_1000):
    out = relax.run(RCP, jammed_1000, mu=0.5, progress=False)
    c = out.contacts
    m = c["i"].shape[0]
    assert c["i"].dtype == np.int64 and c["j"].dtype == np.int64
    assert c["shift"].shape == (m, 3) and c["shift"].dtype == np.int32
    assert c["fn"].shape == (m, 3) and c["ft"].shape == (m, 3) and c["sliding"].dtype == bool
    assert np.all(c["overlap"] > 0)
    assert out.contacts_attrs["mu"] == 0.5 and out.contacts_attrs["force_unit"] == "N"
    for key in ("rattler", "force_residual", "torque_residual", "z_mech"):
        assert out.particle_data[key].shape[0] == out.n
    info = out.info
    for key in (
        "stage",
        "scene",
        "protocol",
        "mu",
        "Z",
        "n_rattlers",
        "rattler_rule",
        "pressure",
        "stress",
        "converged",
        "steps",
        "wall_time_s",
        "ke_per_grain",
        "max_unbalanced_force_ratio",
        "length_scale_m",
    ):
        assert key in info, key
    assert info["stage"] == "relax" and info["protocol"] == "rcp" and info["converged"]
    assert info["stress"].shape == (3, 3)
    # contact geometry agrees with the positions: |x_j + shift L - x_i| = R_i + R_j - overlap
    rij = out.positions[c["j"]] + c["shift"] * out.box - out.positions[c["i"]]
    assert_allclose(np.linalg.norm(rij, axis=1), out.radii[c["i"]] + out.radii[c["j"]] - c["overlap"], rtol=1e-12)
    # normal forces point from i to j, tangential forces are perpendicular and obey Coulomb
    nhat = rij / np.linalg.norm(rij, axis=1)[:, None]
    fn = np.linalg.norm(c["fn"], axis=1)
    assert_allclose(np.einsum("ij,ij->i", c["fn"], nhat), fn, rtol=1e-9)
    assert np.all(np.abs(np.einsum("ij,ij->i", c["ft"], nhat)) <= 1e-9 * fn)
    assert np.all(np.linalg.norm(c["ft"], axis=1) <= 0.5 * fn * (1 + 1e-9))
    # the pressure reached the target; stress is symmetric to the force-balance tolerance
    assert abs(info["pressure"] - 1e4) / 1e4 < 0.011
    assert_allclose(info["stress"], info["stress"].T, atol=0.02 * info["pressure"])
    # equilibrium: residual forces small against the mean contact force
    assert np.max(np.linalg.norm(out.particle_data["force_residual"], axis=1)) < 1e-3 * fn.mean()
    # z_mech counts force-carrying contacts; Z excludes rattlers
    assert out.particle_data["z_mech"].sum() == 2 * m
    assert info["length_scale_m"] == pytest.approx(50e-6 / jammed_1000.radii.mean())


def test_rcp_line_small(jammed_1000):
    """RCP line: μ = 0 gives Z = 6.0 ± 0.15, μ = 1 gives Z ≤ 4.7, φ changes by < 0.01."""
    r0 = relax.run(RCP, jammed_1000, mu=0.0, progress=False)
    r1 = relax.run(RCP, jammed_1000, mu=1.0, progress=False)
    assert r0.info["converged"] and r1.info["converged"]
    assert abs(r0.info["Z"] - 6.0) <= 0.15
    assert r1.info["Z"] <= 4.7
    assert abs(r0.packing_fraction - r1.packing_fraction) < 0.01
    assert r0.info["rattler_min_contacts"] == 4 and r1.info["rattler_min_contacts"] == 2


def test_rlp_small_high_friction():
    """RLP line at μ = 1 (N = 300, faster compression for the default suite): φ ≤ 0.60, Z ≤ 4.7."""
    sc = relax.Scene.from_toml(RLP).with_params(input__n=300, effects__pressure__max_inertial_number=3e-3)
    sc = dataclasses.replace(sc, n=300)
    r = relax.run(sc, None, mu=1.0, progress=False)
    assert r.n == 300 and r.info["converged"]
    assert r.packing_fraction <= 0.60
    assert r.info["Z"] <= 4.7


def test_nan_input_rejected_before_work(jammed_1000):
    p = jammed_1000.copy()
    p.positions[7, 1] = np.nan
    with pytest.raises(ValueError, match="positions.*NaN"):
        relax.run(RCP, p, mu=0.1, progress=False)
    with pytest.raises(ValueError, match="mu"):
        relax.run(RCP, jammed_1000, mu=-1.0, progress=False)


def test_hard_cases_stay_finite(jammed_1000, rng):
    """μ = 1e6, overlaps from 1e-7 to 5 % of a diameter, a grain with no contacts: no NaN, no blow-up."""
    p = jammed_1000
    # inflate grains by log-uniform factors 1e-7 .. 5 %: overlaps from ~1e-7 to > 5 % of a diameter;
    # shrink grain 0 so that it has no contact at all
    radii = p.radii * (1.0 + 10.0 ** rng.uniform(-7, math.log10(0.05), p.n))
    radii[0] *= 0.3
    squeezed = Packing(p.positions, radii, p.box)
    from hardpack.neighbors import near_pairs

    i, j, gap, _ = near_pairs(squeezed.positions, squeezed.radii, squeezed.box, 0.0)
    assert gap.min() < -0.04 and np.any((gap < 0) & (gap > -1e-6))
    # initial Hertz energy, J: Σ (8/15) E* √R* δ^{5/2} with lengths in metres
    ell = 50e-6 / squeezed.radii.mean()
    sig = squeezed.radii[i] + squeezed.radii[j]
    rstar = squeezed.radii[i] * squeezed.radii[j] / sig * ell
    u0 = np.sum(8 / 15 * (29e9 / 0.8) * np.sqrt(rstar) * (-gap * sig * ell) ** 2.5)
    sc = relax.Scene.from_toml(RCP).with_params(protocol__unjam_dphi=0.0, stop__max_steps=20000)
    out = relax.run(sc, squeezed, mu=1e6, progress=False)
    assert np.all(np.isfinite(out.positions)) and np.all(np.isfinite(out.contacts["fn"]))
    # no energy blow-up: the kinetic energy left is a small part of the elastic energy released
    assert out.info["ke_per_grain"] * out.n < 0.01 * u0
    assert out.particle_data["z_mech"][0] == 0 and out.particle_data["rattler"][0]
    assert not np.any(out.contacts["sliding"])  # μ = 1e6: nothing slides
    # overlaps relax toward the target pressure instead of growing
    assert out.contacts["overlap"].max() < 0.05


def test_random_start_is_the_scene_default():
    sc = relax.Scene.from_toml(RLP)
    p = relax.protocols.starting_packing(sc) if hasattr(relax, "protocols") else None
    from relax.protocols import starting_packing

    p = starting_packing(sc)
    assert p.n == 1000 and abs(p.packing_fraction - 0.30) < 1e-12


# ----------------------------------------------------------------- slow: the full lines
@pytest.mark.slow
@pytest.mark.parametrize("name", ["ls_n1000_s1.h5", "ls_n2000_s2.h5"])
def test_rcp_line_series(name):
    """RCP line on the shipped LS packings: Z(0) = 6.0 ± 0.15, Z(1) ≤ 4.7, Z falls with μ, φ spread < 0.01."""
    p = read(ROOT / "data_small" / name)
    mus = [0.0, 0.01, 0.1, 1.0, 10.0]
    runs = [relax.run(RCP, p, mu=mu, progress=False) for mu in mus]
    Z = np.array([r.info["Z"] for r in runs])
    phi = np.array([r.packing_fraction for r in runs])
    assert all(r.info["converged"] for r in runs)
    assert abs(Z[0] - 6.0) <= 0.15
    assert Z[mus.index(1.0)] <= 4.7
    assert np.all(np.diff(Z) < 0.05)  # non-increasing up to the ±0.05 sample noise
    assert Z[-1] < Z[0] - 1.5
    assert phi.max() - phi.min() < 0.01


@pytest.mark.slow
def test_rlp_line_series():
    """RLP line, N = 1000 (scene default): Z and φ fall with μ; at μ = 1 the packing is static
    (the scene's force, kinetic-energy and pressure criteria) with Z ≤ 4.3, near the G-line Z = 4,
    and φ at least 0.05 below the RCP line (issue 13; measured Z = 4.10, φ = 0.566)."""
    from compare.theory import PHI_RCP

    mus = [0.0, 0.1, 1.0]
    runs = [relax.run(RLP, None, mu=mu, progress=False) for mu in mus]
    Z = np.array([r.info["Z"] for r in runs])
    phi = np.array([r.packing_fraction for r in runs])
    assert all(r.info["converged"] for r in runs)
    assert np.all(np.diff(Z) < 0) and np.all(np.diff(phi) < 0)
    last = runs[-1].info
    assert last["max_unbalanced_force_ratio"] < 1e-3 and abs(last["pressure"] / 1e4 - 1.0) < 0.01
    assert Z[-1] <= 4.3 and phi[-1] <= PHI_RCP - 0.05


@pytest.mark.slow
def test_rlp_line_rolling_is_static_and_looser_than_hertz_mindlin():
    """The rolling-spring RLP scene, N = 1000 (its default), μ = 1: static at the scene's criteria
    (forces *and* torques: a rolling moment is held, not flipped) and looser than the experiments'
    φ = 0.555 (Onoda & Liniger) with Z ≈ 4 (measured 2026-12-17: φ = 0.5447, Z = 3.966, 224 800 steps;
    the N = 1000 seed scatter of φ is ±0.004, so 0.555 is 2.5 of it away; docs/rlp-protocol.md §6)."""
    r = relax.run(ROOT / "scenes" / "rlp-line-rolling.toml", None, mu=1.0, progress=False)
    info = r.info
    assert info["converged"] and info["max_unbalanced_force_ratio"] < 1e-3
    assert abs(info["pressure"] / 1e4 - 1.0) < 0.01
    assert r.packing_fraction <= 0.555
    assert 3.7 <= info["Z"] <= 4.2


def test_result_does_not_depend_on_the_clock(tmp_path, monkeypatch, capsys):
    """The same run with a clock that races (every reading 0.25 s later) and a progress line and a
    checkpoint at every chunk boundary gives the bits of a run that prints and checkpoints nothing:
    the chunk boundaries are fixed step counts (before the fix the chunk length followed the clock)."""
    sc = relax.Scene.from_toml(RCP).with_params(output__progress_interval=1e9, output__checkpoint_interval=1e9)
    ls300 = ROOT / "data_small" / "ls_n300_s1.h5"
    quiet = relax.run(sc, ls300, mu=0.1, progress=False)
    ticks = iter(range(10**9))
    monkeypatch.setattr(relax.driver.time, "perf_counter", lambda: 0.25 * next(ticks))
    busy = relax.run(
        sc.with_params(output__progress_interval=1e-9, output__checkpoint_interval=1e-9),
        ls300,
        mu=0.1,
        progress=True,
        checkpoint=tmp_path / "b.ckpt.h5",
    )
    monkeypatch.undo()
    assert capsys.readouterr().err.count("relax: step") > 10
    assert quiet.info["converged"] and busy.info["converged"]
    assert quiet.info["steps"] == busy.info["steps"] and quiet.info["steps"] % relax.driver.CHUNK_STEPS == 0
    for name in ("positions", "velocities", "box"):
        assert np.array_equal(getattr(quiet, name), getattr(busy, name)), name
    for key in ("i", "j", "fn", "ft", "overlap"):
        assert np.array_equal(quiet.contacts[key], busy.contacts[key]), key


def test_runaway_compression_of_two_grains_is_stopped():
    """N = 2 under the pressure servo: the box shrinks without bound (before the fix: 3·10^6 steps,
    φ = 4.9 written); now the run stops when the box is below twice the neighbour cutoff."""
    two = Packing(np.array([[0.6, 0.6, 0.6], [1.8, 1.8, 1.8]]), np.array([0.5, 0.5]), np.full(3, 2.5))
    with pytest.raises(relax.driver.ImpossibleRunError, match="box.*below twice the neighbour cutoff"):
        relax.run(RCP, two, mu=0.1, progress=False)


def test_squeezing_beyond_the_densest_packing_is_stopped():
    """A modulus of 29 Pa (given with its unit, so only warned about when read from a scene) against a
    10 kPa target squeezes the grains into each other: stopped at φ > 0.75 instead of writing φ = 47."""
    from relax.material import Material

    soft = dataclasses.replace(relax.Scene.from_toml(RCP), material=Material(29.0, 0.2, 50e-6, 2500.0))
    with pytest.raises(relax.driver.ImpossibleRunError, match="packing fraction .* exceeds 0.75"):
        relax.run(soft, ROOT / "data_small" / "ls_n300_s1.h5", mu=0.1, progress=False)


def test_deeply_overlapping_input_is_refused_before_work():
    """Spheres overlapping by 70 % of a diameter: refused by _validate_packing (hardpack's check,
    tolerance 10 % of the smaller diameter), naming the pair, before any step."""
    p = read(ROOT / "data_small" / "ls_n300_s1.h5")
    pos = p.positions.copy()
    pos[1] = pos[0] + [0.3 * 2 * p.radii[0], 0.0, 0.0]
    with pytest.raises(ValueError, match=r"input packing: spheres 0 and 1 overlap by 0\.7 of the smaller diameter"):
        relax.run(RCP, Packing(pos, p.radii, p.box), mu=0.1, progress=False)


def test_bad_input_messages_name_the_file(tmp_path, jammed_1000):
    """`relax` errors about the input name the packing file (before: 'input packing: ...' or, for
    N = 0, numpy's 'zero-size array to reduction operation')."""
    p = jammed_1000.copy()
    p.positions[7, 1] = np.nan
    with pytest.raises(ValueError, match=r"^nan\.h5: positions contains NaN"):
        relax.run(RCP, p, mu=0.1, progress=False, source="nan.h5")
    path = tmp_path / "nan.h5"
    p.write(path)
    with pytest.raises(ValueError, match=rf"^{path}: positions"):
        relax.run(RCP, path, mu=0.1, progress=False)
    empty = Packing(np.zeros((0, 3)), np.zeros(0), np.ones(3))
    with pytest.raises(ValueError, match="no grains"):
        relax.run(RCP, empty, mu=0.1, progress=False, source="empty.h5")


def test_init_advance_to_packing_gives_the_bits_of_run():
    """The driver shape of the LS generator: relax.init -> relax.advance -> relax.to_packing is
    relax.run, bit for bit; advancing in two calls (the first stopped on the chunk grid) gives the
    bits of one call, with no checkpoint in between."""
    ls300 = ROOT / "data_small" / "ls_n300_s1.h5"
    whole = relax.run(RCP, ls300, mu=0.1, progress=False, max_steps=2000)
    state = relax.init(RCP, ls300, mu=0.1)
    assert isinstance(state, relax.RelaxState) and state.steps == 0 and state.mu == 0.1 and state.n == 300
    assert state.stop_reason is None and state.source == str(ls300)
    assert relax.advance(state, max_steps=1000, progress=False) == "max_steps" and state.steps == 1000
    reason = relax.advance(state, max_steps=2000, progress=False)
    assert reason == state.stop_reason == whole.info["stop_reason"] and state.converged == whole.info["converged"]
    out = relax.to_packing(state)
    assert out.info["steps"] == whole.info["steps"] and out.info["stop_reason"] == reason
    for name in ("positions", "velocities", "box", "radii"):
        assert np.array_equal(getattr(out, name), getattr(whole, name)), name
    for key in ("i", "j", "shift", "fn", "ft", "overlap", "sliding"):
        assert np.array_equal(out.contacts[key], whole.contacts[key]), key
    for key in ("Z", "phi", "pressure", "max_unbalanced_force_ratio", "ke_per_grain"):
        assert out.info[key] == whole.info[key], key
    with pytest.raises(ValueError, match="max_wall_time = 0: must be a number of seconds > 0"):
        relax.advance(state, max_wall_time=0, progress=False)


def test_run_takes_explicit_keywords():
    """relax.run is relax.driver.run, whose keywords are spelled out (no **kwargs): a misspelt
    keyword fails at the call, and the sweep file's [relax] options are checked against them."""
    import inspect

    import relax.driver

    assert relax.run is relax.driver.run
    params = inspect.signature(relax.run).parameters
    assert not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    assert {
        "mu",
        "checkpoint",
        "resume",
        "progress",
        "max_steps",
        "source",
        "threads",
        "trace",
        "max_wall_time",
    } <= set(params)
    with pytest.raises(TypeError, match="max_stepz"):
        relax.run(RCP, None, max_stepz=10)
