"""compare.voronoi: exact periodic cells (freud) and Eq. (vor1)/(vor2) by quadrature."""

import math

import numpy as np
import pytest
from helpers import fcc
from numpy.testing import assert_allclose

from compare.voronoi import DODECAHEDRON_RATIO, Voronoi, VoronoiQuadrature, fibonacci_directions, kgamma_fit, kgamma_pdf
from hardpack import Packing


def test_fcc_cells_are_v_over_n():
    # FCC Voronoi cell: rhombic dodecahedron of volume a³/4 = V/N exactly; 12 faces.
    # The lattice has points at coordinate 0, i.e. on the box boundary.
    p = fcc(3, 1.3)
    v = Voronoi().compute(p)
    # float64 refinement: every vertex is degenerate (4 planes), still exact to round-off
    assert_allclose(v.volumes, p.volume / p.n, rtol=1e-14)
    assert np.all(v.neighbor_counts == 12)
    assert_allclose(v.reduced_volumes, 1.0 / p.packing_fraction, rtol=1e-6)


@pytest.mark.parametrize("eps", [1e-13, 1e-10, 1e-7])
def test_nearly_degenerate_fcc_cells_tile_the_box(rng, eps):
    # FCC displaced by eps (diameters): vertices split into near-coincident ones closer than the
    # refinement's length tolerance (1e-9 ℓ). Clipping edges keeps every cell closed: the volumes
    # sum to V to round-off (the vertex enumeration this replaced summed to V(1 + 2.5e-10) at
    # eps = 1e-10), and each cell stays within the displacement's first-order change of V/N.
    p = fcc(4, 1.0)
    q = Packing(p.positions + rng.normal(scale=eps, size=p.positions.shape), 0.99 * p.radii, p.box)
    v = Voronoi().compute(q)
    assert v.volumes.sum() == pytest.approx(q.volume, rel=1e-13)
    assert_allclose(v.volumes, p.volume / p.n, rtol=100 * eps + 1e-13)


def test_fcc_quadrature_and_ws():
    p = fcc(3, 1.0)
    q = VoronoiQuadrature(n_directions=3000).compute(p)
    assert_allclose(q.volumes, p.volume / p.n, rtol=2e-3)
    # direction average of w^s = W^vor/V_g − 1 = 1/φ − 1 for a monodisperse crystal
    assert q.ws_mean == pytest.approx(1.0 / p.packing_fraction - 1.0, rel=2e-3)
    # along any direction the FCC cell boundary lies between the inradius a/(2√2) and the
    # circumradius a/2, so W^s/V_g = (ρ/R)³ ∈ [1, (√2)³]
    assert np.all(q.ws_single >= -1e-12) and np.all(q.ws_single <= 2.0**1.5 - 1.0 + 1e-12)


def test_random_volumes_tile_box(rng):
    n, L = 500, 8.0
    p = Packing(rng.uniform(0, L, (n, 3)), rng.uniform(0.1, 0.3, n), L)
    v = Voronoi().compute(p)
    assert v.volumes.sum() == pytest.approx(p.volume, rel=1e-6)
    assert np.all(v.volumes > 0)
    # faces are listed from both sides: i→j with vector d, j→i with −d
    assert v.neighbor_i.size == v.neighbor_j.size == v.face_areas.size


def test_boundary_points_and_exact_L(rng):
    # points exactly on 0 and (after wrapping) at L: same cells as a shifted copy
    n, L = 60, 4.0
    pos = rng.uniform(0, L, (n, 3))
    pos[:5, 0] = 0.0
    pos[5:10, 1] = L  # wraps to 0
    pos[10:15, 2] = -1e-17  # wraps to 0 (np.mod would give L)
    p = Packing(pos, 0.1, L)
    v = Voronoi().compute(p)
    shift = np.array([0.37, 1.1, 2.9])
    v2 = Voronoi().compute(Packing(pos + shift, 0.1, L))
    assert v.volumes.sum() == pytest.approx(L**3, rel=1e-6)
    assert_allclose(v.volumes, v2.volumes, rtol=1e-6)


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_few_particles(n, rng):
    L = 3.0
    p = Packing(rng.uniform(0, L, (n, 3)), 0.2, L)
    v = Voronoi().compute(p)
    assert v.volumes.sum() == pytest.approx(L**3, rel=1e-6)
    q = VoronoiQuadrature(n_directions=4000).compute(p, voronoi=v)
    # faces through periodic images are distinct rows, so the quadrature sees every face
    assert_allclose(q.volumes, v.volumes, rtol=1e-2)
    if n == 1:
        assert v.volumes[0] == pytest.approx(L**3, rel=1e-9)


def test_coincident_points_rejected():
    # voro++ would terminate the whole process on duplicates: the check must come first
    p = Packing([[0.5, 0.5, 0.5], [0.5, 0.5, 0.5], [1.5, 1.5, 1.5], [0.2, 1.7, 1.1]], 0.1, 3.0)
    with pytest.raises(ValueError, match="particles 0 and 1 coincide"):
        Voronoi().compute(p)
    with pytest.raises(ValueError, match="coincide"):
        VoronoiQuadrature().compute(p)


@pytest.mark.parametrize("unit", [1.0, 1e-3, 1e4])
def test_nearly_coincident_points_stable(rng, unit):
    # 1e-4 mean spacings apart: accepted and the cells still tile the box, in any length unit
    # (voro++'s tolerances are absolute; lengths are scaled before freud sees them)
    n, L = 50, 4.0 * unit
    pos = rng.uniform(0, L, (n, 3))
    pos[1] = pos[0] + np.array([1e-4 * (L**3 / n) ** (1 / 3), 0, 0])
    v = Voronoi().compute(Packing(pos, 0.01 * unit, L))
    assert v.volumes.sum() == pytest.approx(L**3, rel=1e-6)
    assert np.all(v.volumes > 0)
    q = VoronoiQuadrature(800).compute(Packing(pos, 0.01 * unit, L), voronoi=v)
    assert np.all(np.isfinite(q.volumes))
    pos[1] = pos[0] + np.array([1e-7 * L, 0, 0])
    with pytest.raises(ValueError, match="particles 0 and 1 coincide"):
        Voronoi().compute(Packing(pos, 0.01 * unit, L))


def test_quadrature_converges_to_exact(rng):
    # Eq. (vor1) with K Fibonacci directions: the mean relative error of the cell volumes
    # falls like K^-p; the integrand ρ(ŝ)³ has kinks along cell edges, so p ≈ 1.2 is measured
    # (docs/analysis.md); assert p > 0.9 and a small error at K = 1600.
    n, L = 300, 7.0
    p = Packing(rng.uniform(0, L, (n, 3)), 0.3, L)
    v = Voronoi().compute(p)
    ks = np.array([50, 100, 200, 400, 800, 1600])
    errs = np.array([np.mean(np.abs(VoronoiQuadrature(k).compute(p, v).volumes / v.volumes - 1)) for k in ks])
    order = -np.polyfit(np.log(ks), np.log(errs), 1)[0]
    assert order > 0.9, (errs, order)
    assert np.all(np.diff(errs) < 0)
    assert errs[-1] < 1e-3


def test_cutoff_neighbours_agree_or_refuse(rng):
    n, L = 300, 7.0
    p = Packing(rng.uniform(0, L, (n, 3)), 0.3, L)
    v = Voronoi().compute(p)
    qv = VoronoiQuadrature(400).compute(p, v)
    qc = VoronoiQuadrature(400, neighbors="cutoff", cutoff=5.5).compute(p)
    assert_allclose(qc.volumes, qv.volumes, rtol=1e-10)
    with pytest.raises(ValueError, match="raise cutoff"):
        VoronoiQuadrature(400, neighbors="cutoff", cutoff=2.0).compute(p)


def test_fibonacci_directions():
    d, w = fibonacci_directions(500, seed=3)
    assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=1e-12)
    assert w.sum() == pytest.approx(4 * math.pi)
    # nearly uniform: first moments vanish, second moments are I/3
    assert_allclose(d.mean(axis=0), 0.0, atol=5e-3)
    assert_allclose(d.T @ d / len(d), np.eye(3) / 3, atol=5e-3)
    with pytest.raises(ValueError, match="n_directions"):
        fibonacci_directions(0)


def test_kgamma_fit_recovers_k(rng):
    k, vmin, vmean = 12.0, DODECAHEDRON_RATIO, 1.6
    x = rng.gamma(k, (vmean - vmin) / k, size=200_000) + vmin
    fit = kgamma_fit(x)
    assert fit["k"] == pytest.approx(k, rel=0.02)
    grid = np.linspace(vmin, 3.0, 20001)
    assert np.trapezoid(kgamma_pdf(grid, fit["k"], fit["v_mean"]), grid) == pytest.approx(1.0, rel=1e-3)
    assert DODECAHEDRON_RATIO * math.pi / 6 == pytest.approx(0.6938, abs=1e-4)  # Aste et al.: 0.694 d³


def test_properties_before_compute_and_repr():
    q = VoronoiQuadrature(123, seed=5)
    with pytest.raises(AttributeError, match="call compute"):
        q.volumes
    with pytest.raises(AttributeError, match="call compute"):
        Voronoi().volumes
    assert eval(repr(q)).n_directions == 123
    with pytest.raises(ValueError, match="neighbors"):
        VoronoiQuadrature(neighbors="all")


def test_chunked_kernels_agree(rng, monkeypatch):
    import compare.voronoi as vmod

    n, L = 100, 5.0
    p = Packing(rng.uniform(0, L, (n, 3)), 0.2, L)
    v1 = Voronoi().compute(p)
    q1 = VoronoiQuadrature(200).compute(p, v1)
    real = vmod._chunks
    monkeypatch.setattr(vmod, "_chunks", lambda start, size=20000: real(start, 7))
    v2 = Voronoi().compute(p)
    q2 = VoronoiQuadrature(200).compute(p, v2)
    assert_allclose(v2.volumes, v1.volumes, rtol=1e-14)
    assert_allclose(q2.volumes, q1.volumes, rtol=1e-14)


def test_voronoi_survives_a_lammps_loaded_before_it(tmp_path):
    # liblammps (loaded RTLD_GLOBAL by the lammps module) exports its own voro++, which shadows
    # freud's: freud's compute then dies with a segmentation fault (it did, run after
    # tests/relax_tests/test_relax_lammps.py). compare runs freud in a separate process then.
    # In a subprocess, so that this test process keeps freud's own voro++.
    import subprocess
    import sys
    from pathlib import Path

    tests = Path(__file__).resolve().parents[1]
    script = tmp_path / "shadow.py"
    script.write_text(
        f"import sys; sys.path[:0] = [{str(tests)!r}, {str(tests.parent)!r}]\n"
        "import numpy as np\n"
        "from conftest import load_lammps\n"
        "lmp = load_lammps().lammps(cmdargs=['-log', 'none', '-screen', 'none', '-nocite']); lmp.close()\n"
        "from compare._freud_cells import voro_shadowed\n"
        "assert voro_shadowed()\n"
        "from helpers import fcc\n"
        "from compare.voronoi import Voronoi\n"
        "p = fcc(4)\n"
        "v = Voronoi().compute(p)\n"
        "print(np.max(np.abs(v.volumes / (p.volume / p.n) - 1)), v.neighbor_counts.min(), v.neighbor_counts.max())\n"
    )
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    err, lo, hi = run.stdout.split()
    assert float(err) < 1e-14 and int(lo) == int(hi) == 12
