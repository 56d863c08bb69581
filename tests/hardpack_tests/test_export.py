import numpy as np
import pytest
from conftest import lammps_run
from numpy.testing import assert_allclose, assert_array_equal

import hardpack
from hardpack import Packing
from hardpack.export import read_xyzd, write_lammps_data


def _packing(rng, n=30):
    return Packing(
        rng.uniform(0, 4, (n, 3)),
        rng.uniform(0.2, 0.4, n),
        [4.0, 4.5, 5.0],
        velocities=rng.normal(size=(n, 3)),
        info={"seed": 3},
    )


def _parse_lammps(path):
    lines = path.read_text().splitlines()
    n = int(next(l for l in lines if l.endswith(" atoms")).split()[0])
    lo_hi = [tuple(map(float, l.split()[:2])) for l in lines if l.split()[-1:] in (["xhi"], ["yhi"], ["zhi"])]
    start = lines.index("Atoms # sphere") + 2
    atoms = np.array([list(map(float, l.split())) for l in lines[start : start + n]])
    return n, lo_hi, atoms


def test_lammps_data_columns(tmp_path, rng):
    p = _packing(rng)
    path = tmp_path / "p.data"
    p.write(path, density=2500.0)
    n, lo_hi, atoms = _parse_lammps(path)
    assert n == p.n
    assert_allclose([hi for _, hi in lo_hi], p.box, rtol=0, atol=0)
    assert_array_equal(atoms[:, 0], np.arange(1, n + 1))  # atom-ID
    assert_array_equal(atoms[:, 1], 1)  # atom-type
    assert_array_equal(atoms[:, 2], 2 * p.radii)  # diameter (repr round-trips exactly)
    assert_array_equal(atoms[:, 3], 2500.0)  # density
    assert_array_equal(atoms[:, 4:7], p.positions)  # x y z
    assert "Velocities" in path.read_text()


def test_lammps_rejects_bad_density(tmp_path, rng):
    with pytest.raises(ValueError, match="density"):
        write_lammps_data(_packing(rng), tmp_path / "p.data", density=-1.0)


def test_lammps_read_data_accepts_it(tmp_path, rng):
    # the test extra installs lammps[mpi]: LAMMPS itself checks the file (in a child process)
    p = _packing(rng)
    path = tmp_path / "p.data"
    p.write(path)
    got = lammps_run(
        ["atom_style sphere", "boundary p p p", f"read_data {path}"],
        ["x", "id", "radius"],
        tmp_path,
        ("-log", "none", "-screen", "none"),
    )
    assert got["natoms"] == p.n
    order = np.argsort(got["id"])
    assert_allclose(got["x"][order], p.positions, atol=1e-12)
    assert_allclose(got["radius"][order], p.radii, rtol=1e-14)


def test_extxyz_round_trip_through_ase(tmp_path, rng):
    p = _packing(rng)
    path = tmp_path / "p.extxyz"
    p.write(path)
    q = hardpack.read(path)
    assert_allclose(q.positions, p.positions, atol=1e-7)
    assert_allclose(q.radii, p.radii, rtol=1e-7)
    assert_allclose(q.box, p.box)
    assert "radius" in path.read_text().splitlines()[1]


def test_to_ase_carries_radius_and_cell(rng):
    p = _packing(rng)
    atoms = p.to_ase()
    assert len(atoms) == p.n and all(atoms.pbc)
    assert_allclose(atoms.cell.lengths(), p.box)
    assert_array_equal(atoms.arrays["radius"], p.radii)
    assert Packing.from_ase(atoms).n == p.n


def test_from_ase_needs_radius_and_orthorhombic_cell(rng):
    from ase import Atoms

    with pytest.raises(ValueError, match="radius"):
        Packing.from_ase(Atoms("X2", positions=np.zeros((2, 3)), cell=[1, 1, 1], pbc=True))
    tilted = Atoms("X", positions=[[0, 0, 0]], cell=[[1, 0, 0], [0.5, 1, 0], [0, 0, 1]], pbc=True)
    tilted.new_array("radius", np.array([0.1]))
    with pytest.raises(ValueError, match="orthorhombic"):
        Packing.from_ase(tilted)


def test_read_xyzd_third_party_packing(validation_dir):
    # Baranov's packing-generation example (see tests/data/packing-generation-n10000/README.md):
    # N = 10000, L = 20.0823593086113, contact diameter 1 so phi ~= 0.6465.
    p = read_xyzd(validation_dir / "packing-generation-n10000" / "packing.xyzd", diameter=1.0)
    assert p.n == 10000
    assert_allclose(p.box, 20.0823593086113)
    assert_allclose(p.packing_fraction, 10000 * np.pi / 6 / 20.0823593086113**3, rtol=1e-14)
    assert abs(p.packing_fraction - 0.6465) < 5e-4
    i, j, gap, _ = hardpack.near_pairs(p.positions, p.radii, p.box, 1e-6)
    assert gap.min() > -1e-6  # README: the smallest centre distance is 1.0


def test_read_xyzd_bad_size(tmp_path):
    path = tmp_path / "x.xyzd"
    np.zeros(5).tofile(path)
    with pytest.raises(ValueError, match="multiple of 32"):
        read_xyzd(path, box=1.0)
