"""compare.coordination: Z, g_z(0), z and rattlers; the third-party contact-count table."""

import math

import numpy as np
import pytest
from helpers import fcc

from compare.coordination import Coordination, force_contacts, hard_sphere_contacts
from hardpack import Packing, find_rattlers, near_pairs
from hardpack.export import read_xyzd


@pytest.fixture(scope="module")
def baranov(validation_dir):
    folder = validation_dir / "packing-generation-n10000"
    # README: the stored d = 0.999191402262141 is not the contact diameter; D = 1.
    return read_xyzd(folder / "packing.xyzd", diameter=1.0), folder


def test_fcc_twelve_neighbours():
    c = Coordination().compute(fcc(3))
    assert c.Z == pytest.approx(12.0)
    assert c.Z_gz0 == pytest.approx(12.0)
    assert c.z == pytest.approx(12.0 / 1.08**2)  # Eq. (dgz) normalisation (R/r)² at Δr = 0.04
    assert c.n_rattlers == 0
    assert np.all(c.counts == 12)
    assert c.Z_source == "contact_tol"


def test_reproduces_packing_generation_contact_table(baranov):
    """Source: VasiliBaranov/packing-generation example (Zenodo 10.5281/zenodo.580324),
    tests/data/packing-generation-n10000/contraction_energies.txt, rows with order 0:
    pairs with centre distance ≤ d_stored/ratio, rattlers (< 4 contacts) removed recursively;
    columns: total contacts Σ z_i over non-rattlers, number of non-rattlers, contacts per non-rattler.
    Every row must be reproduced exactly (integers) / to print precision (ratio column)."""
    p, folder = baranov
    d_stored = 0.999191402262141
    table = np.loadtxt(folder / "contraction_energies.txt")
    table = table[table[:, 1] == 0]
    assert table.shape[0] > 400
    i, j, gap = hard_sphere_contacts(p, contact_tol=0.041)
    for ratio, _, total, nonratt, per in table:
        tol = d_stored / ratio - 1.0  # D = 1: distance ≤ d/ratio  ⇔  relative gap ≤ d/ratio − 1
        c = Coordination(contact_tol=tol).compute(p, pairs=(i, j, gap))
        assert int(c.counts[~c.rattler].sum()) == int(total), ratio
        assert p.n - c.n_rattlers == int(nonratt), ratio
        if nonratt:
            assert c.Z == pytest.approx(per, abs=6e-6), ratio
        else:
            assert math.isnan(c.Z)


def test_relaxed_packing_from_forces():
    # synthetic relaxed packing: FCC geometry, contact table lists all 12 neighbours,
    # a third of them carry zero normal force
    p = fcc(3)
    i, j, gap, rij = near_pairs(p.positions, p.radii, p.box, 1e-9)
    fn = np.zeros((i.size, 3))
    carries = (i + j) % 3 != 0
    fn[carries] = rij[carries] / np.linalg.norm(rij[carries], axis=1)[:, None] * 2.5
    q = Packing(
        p.positions, p.radii, p.box, contacts={"i": i, "j": j, "fn": fn, "shift": np.zeros((i.size, 3), np.int64)}
    )
    c = Coordination(force_tol=1e-12).compute(q)
    fi, fj = i[carries], j[carries]
    ratt = find_rattlers(p.n, fi, fj, 4)
    counts = np.bincount(fi[~(ratt[fi] | ratt[fj])], minlength=p.n) + np.bincount(
        fj[~(ratt[fi] | ratt[fj])], minlength=p.n
    )
    assert c.Z_source == "forces"
    assert c.Z == pytest.approx(counts[~ratt].sum() / (~ratt).sum())
    assert c.Z < 12.0
    assert c.Z_gz0 == pytest.approx(12.0)  # geometry: all 12 still touch
    assert c.Z_minus_Z_gz0 == pytest.approx(c.Z - 12.0)
    assert c.Z_hard == pytest.approx(12.0)
    # stored rattler flags take precedence
    flags = np.zeros(p.n, bool)
    flags[:5] = True
    q.particle_data["rattler"] = flags
    c2 = Coordination(force_tol=1e-12).compute(q)
    assert c2.n_rattlers == 5
    assert np.all(c2.counts[:5] == 0)


def test_force_contacts_errors():
    p = fcc(2)
    with pytest.raises(ValueError, match="no contact table"):
        force_contacts(p)
    q = Packing(p.positions, p.radii, p.box, contacts={"i": [0], "j": [1], "fn": np.ones((1, 2))})
    with pytest.raises(ValueError, match=r"contacts\['fn'\]"):
        force_contacts(q)
    q = Packing(p.positions, p.radii, p.box, contacts={"i": [0], "j": [0]})
    with pytest.raises(ValueError, match="itself"):
        force_contacts(q)


def test_tolerance_effect_is_monotone(baranov):
    # more tolerance → more contacts → fewer rattlers and larger Z (monotone by construction of the
    # contact graph: adding edges can only remove rattlers)
    p, _ = baranov
    i, j, gap = hard_sphere_contacts(p, contact_tol=1e-2)
    zs, nr = [], []
    for tol in (1e-9, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2):
        c = Coordination(contact_tol=tol).compute(p, pairs=(i, j, gap))
        zs.append(c.Z_gz0)
        nr.append(c.n_rattlers)
    assert np.all(np.diff(zs) >= 0) and np.all(np.diff(nr) <= 0)


def test_parameters_validated_and_repr():
    with pytest.raises(ValueError, match="contact_tol"):
        Coordination(contact_tol=-1.0)
    with pytest.raises(ValueError, match="min_contacts"):
        Coordination(min_contacts=2.5)
    c = Coordination(dr=0.05, contact_tol=1e-7, min_contacts=3)
    assert repr(eval(repr(c))) == repr(c)
    with pytest.raises(AttributeError, match="call compute"):
        c.Z
